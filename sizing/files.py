"""Reading the user's TOML files and putting written folders in place atomically."""

from __future__ import annotations

import os
import re
import shutil
import sys
from pathlib import Path

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

from sizing.errors import InputError, InputIssue


def read_toml(path: str | Path, what: str) -> tuple[str, dict]:
    """The text and the parsed table of a TOML file (``what``: "a scenario", "a sweep").

    Raises:
        InputError: missing file, or invalid TOML (with its line).
    """
    path = Path(path)
    if not path.is_file():
        raise InputError([InputIssue(str(path), None, None, f"missing file: expected {what} (TOML)")])
    text = path.read_text(encoding="utf-8")
    try:
        return text, tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        m = re.search(r"line (\d+)", str(exc))
        raise InputError([InputIssue(str(path), int(m.group(1)) if m else None, None,
                                     f"invalid TOML: {exc}")]) from None


def swap_into_place(staging: Path, final: Path) -> Path:
    """Rename a fully written folder ``staging`` to ``final``, replacing what was there:
    the old one is moved aside first and removed only after the rename, so a reader sees
    the old folder or the new one, never a half-written one."""
    old = None
    if final.exists():
        old = final.parent / f".old-{final.name}-{os.getpid()}"
        os.rename(final, old)
    os.rename(staging, final)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)
    return final
