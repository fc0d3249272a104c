"""The README and the documentation: short enough to read, links that lead somewhere, and
examples that run (every TOML example loads, every Python example runs)."""

from __future__ import annotations

import re
import shutil
from pathlib import Path

import pytest

from tests.conftest import DATA, in_background

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
PAGES = sorted(p for p in DOCS.rglob("*.md") if "_build" not in p.parts and "generated" not in p.parts)
_FENCE = re.compile(r"^```(\w+)\n(.*?)^```", re.M | re.S)
_LINK = re.compile(r"\]\(([^)\s]+)\)")


def blocks(lang: str) -> list[tuple[Path, str]]:
    """Every fenced ``lang`` block of the README and the documentation pages."""
    out = []
    for page in [ROOT / "README.md", *PAGES]:
        out += [(page, m.group(2)) for m in _FENCE.finditer(page.read_text()) if m.group(1) == lang]
    return out


def _anchor(heading: str) -> str:
    """A heading's anchor as GitHub and MyST make it."""
    text = re.sub(r"[^\w\- ]", "", heading.strip().lower())
    return text.replace(" ", "-")


def run_python_examples(pages: tuple[str, ...]) -> list[str]:
    """Run every Python block of ``pages`` in a folder of its own that holds the catalog folder
    ``data`` (what a block writes stays there); the failures, one line each."""
    import contextlib
    import io
    import os
    import tempfile

    failed = []
    here = os.getcwd()
    work = tempfile.mkdtemp(prefix="sizing-docs-")
    os.symlink(DATA.resolve(), Path(work, "data"))
    os.chdir(work)
    try:
        for page in pages:
            for i, m in enumerate(m for m in _FENCE.finditer(Path(page).read_text()) if m.group(1) == "python"):
                try:
                    with contextlib.redirect_stdout(io.StringIO()):
                        exec(compile(m.group(2), f"{page} block {i + 1}", "exec"), {"__name__": "__docs__"})
                except Exception as exc:  # noqa: BLE001 - each failure is reported, not raised
                    failed.append(f"{Path(page).name} block {i + 1}: {type(exc).__name__}: {exc}")
    finally:
        os.chdir(here)
        shutil.rmtree(work, ignore_errors=True)
    return failed


PYTHON_PAGES = tuple(sorted({str(page) for page, _ in blocks("python")}))
in_background("docs python examples", run_python_examples, PYTHON_PAGES, late=True)


@pytest.mark.unit
def test_the_readme_fits_a_newcomers_reading():
    text = (ROOT / "README.md").read_text()
    assert len(text.splitlines()) <= 200
    for needed in ("make report", "make test", "docs/guide/catalogs.md", "docs/guide/scenarios.md"):
        assert needed in text
    assert not re.search(r"\bissue \d+", text, re.I)


@pytest.mark.unit
def test_every_relative_link_of_the_readme_and_the_docs_leads_to_a_file_and_heading():
    broken = []
    for page in [ROOT / "README.md", *PAGES]:
        for target in _LINK.findall(page.read_text()):
            if re.match(r"^[a-z]+:", target) or target.startswith("#"):
                continue
            path, _, anchor = target.partition("#")
            dest = (page.parent / path).resolve()
            if not dest.exists():
                broken.append(f"{page.relative_to(ROOT)}: {target}")
            elif anchor and dest.suffix == ".md":
                heads = {_anchor(h) for h in re.findall(r"^#+ (.+)$", dest.read_text(), re.M)}
                if anchor not in heads:
                    broken.append(f"{page.relative_to(ROOT)}: {target} (no such heading)")
    assert not broken, broken


@pytest.mark.unit
def test_every_toml_example_of_the_docs_loads(tmp_path, catalog):
    """A scenario, sweep or uncertainty example is read by the same loader as a file of
    ``data/``; none is refused."""
    from sizing.scenario import load_scenario
    from sizing.sweep import load_sweep
    from sizing.uncertainty import load_uncertainty

    folder = tmp_path / "data"
    shutil.copytree(DATA, folder, ignore=shutil.ignore_patterns("transfers"))
    seen = {"scenario": 0, "sweep": 0, "uncertainty": 0}
    for i, (page, text) in enumerate(blocks("toml")):
        path = folder / "scenarios" / f"docs-example-{i}.toml"
        if "[uncertainty]" in text:
            path = tmp_path / f"uncertainty-{i}.toml"
            path.write_text(text)
            load_uncertainty(path, catalog, folder)
            seen["uncertainty"] += 1
        elif "[[axis]]" in text:
            path = tmp_path / f"sweep-{i}.toml"
            path.write_text(text)
            load_sweep(path, catalog, folder)
            seen["sweep"] += 1
        else:
            path.write_text(text)
            load_scenario(path, catalog)
            seen["scenario"] += 1
    assert all(seen.values()), seen


@pytest.mark.unit
def test_every_python_example_of_the_docs_runs(background):
    assert PYTHON_PAGES, "no Python example in the docs"
    failed = background("docs python examples")
    assert not failed, failed
