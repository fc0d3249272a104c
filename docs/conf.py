"""Sphinx configuration of the documentation site (``make docs``; warnings are errors).

Sphinx with MyST rather than MkDocs: the code's docstrings are written in reStructuredText
roles (``:func:``, ``:mod:``, double back-quoted literals), which autodoc renders and links
as written, and the command reference comes from the argument parser itself
(sphinx-argparse). The pages generated from the code and the data (catalog columns,
scenario keys, baselines, benchmarks) are written by ``_ext/generated.py`` at each build.
"""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(Path(__file__).parent / "_ext"))

project = "cubesat-ep-sizing"
author = "the cubesat-ep-sizing developers"
extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.napoleon",
    "sphinxarg.ext",
    "generated",
]
source_suffix = {".md": "markdown", ".rst": "restructuredtext"}
exclude_patterns = ["_build", "generated/*.md"]
myst_enable_extensions = ["colon_fence"]
myst_heading_anchors = 3
autodoc_default_options = {"members": True, "undoc-members": False}
autodoc_typehints = "none"  # the signatures say it; the docstrings say what and why
napoleon_google_docstring = True
napoleon_numpy_docstring = False
napoleon_use_ivar = True  # "Attributes:" as fields of the class, not a second entry per dataclass field
html_theme = "furo"
html_title = "cubesat-ep-sizing"
suppress_warnings = ["myst.xref_missing"]
