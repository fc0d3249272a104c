"""CasADi functions compiled to machine code by the system's C compiler, cached on disk.

CasADi evaluates an ``SX`` function in its virtual machine; the same function generated as C
and compiled runs 4-5 times faster (the lunar segment's Hessian: 0.32 s against 0.06 s over
11,700 segments). :func:`native` generates one C file for a list of functions, compiles it
once per machine into a shared library named by the hash of its code, and loads each
function from it (``casadi.external``): the same operations in the same order (no FMA
contraction), so the values are the same to the last bit. Without a C compiler, or if it
fails, the functions are returned as they are, which changes the speed and nothing else.
"""

from __future__ import annotations

import functools
import hashlib
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import casadi as ca

FLAGS = ("-O2", "-ffp-contract=off", "-fPIC", "-shared")
"""Compiler flags: optimized, without fused multiply-adds (IEEE results as the VM's)."""


def cache_folder() -> Path:
    """Where the libraries are kept: ``$SIZING_NATIVE_CACHE``, else ``~/.cache/sizing/native``."""
    given = os.environ.get("SIZING_NATIVE_CACHE")
    return Path(given) if given else Path.home() / ".cache" / "sizing" / "native"


def compiler() -> str | None:
    """The C compiler used (``$CC``, else ``cc`` or ``gcc`` on the path), or None."""
    for name in (os.environ.get("CC"), "cc", "gcc"):
        if name and shutil.which(name):
            return shutil.which(name)
    return None


@functools.lru_cache(maxsize=None)
def _library(source: str) -> str | None:
    """The compiled library of C ``source`` (built at most once per machine), or None."""
    cc = compiler()
    if cc is None:
        return None
    key = hashlib.sha256((source + " ".join(FLAGS) + ca.__version__).encode()).hexdigest()[:20]
    folder = cache_folder()
    lib = folder / f"casadi-{key}.so"
    if lib.exists():
        return str(lib)
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory(dir=folder) as tmp:
            src, out = Path(tmp) / "functions.c", Path(tmp) / "functions.so"
            src.write_text(source)
            subprocess.run([cc, *FLAGS, str(src), "-o", str(out), "-lm"], check=True, capture_output=True, timeout=600)
            os.replace(out, lib)  # atomic: a process building the same library at once loses nothing
    except (OSError, subprocess.SubprocessError):
        return None
    return str(lib)


def native(functions: list[ca.Function]) -> list[ca.Function]:
    """``functions`` loaded from one compiled library (module docstring), or themselves."""
    with tempfile.TemporaryDirectory() as tmp:
        gen = ca.CodeGenerator("functions.c", {"with_header": False})
        for f in functions:
            gen.add(f)
        gen.generate(tmp + os.sep)
        source = (Path(tmp) / "functions.c").read_text()
    lib = _library(source)
    if lib is None:
        return list(functions)
    return [ca.external(f.name(), lib) for f in functions]
