"""Mutated catalog folders and scenario files for the input contract (a fixed-seed generator).

Each case copies ``data/`` and applies one fault a person or a bad export can make to one
file: a cell replaced by a hostile value, a cell or column removed, a row duplicated or
cut short, an extra cell, the header renamed, bytes that are not UTF-8, a NUL, the file
truncated, emptied or removed; in a scenario: a value replaced (NaN, inf, a huge or tiny
number, a string, a date that does not exist), a key removed or misspelt, a section
duplicated, the TOML broken. :func:`run_case` runs ``sizing catalog check`` on it in this
process and returns the exit code and what was printed; the contract (tests/test_fuzz.py,
bench/fuzz.py) is exit 0 or 2, never a traceback, and an exit 2 that names the file.
"""

from __future__ import annotations

import csv
import io
import random
import shutil
from dataclasses import dataclass
from pathlib import Path

HOSTILE = [
    "",
    "nan",
    "NaN",
    "inf",
    "-inf",
    "1e308",
    "-1e308",
    "1e-300",
    "0",
    "-1",
    "-0.0",
    "abc",
    "1,5",
    "10 W",
    "0x10",
    "1e",
    "true",
    "None",
    "  ",
    "é",
    "\u00a0",
    "9" * 400,
    "2027-02-30",
    '"',
    "1/0",
]
TOML_VALUES = [
    "nan",
    "inf",
    "-inf",
    "1e308",
    "1e-300",
    "-1",
    "0",
    '"abc"',
    "true",
    "[]",
    "{}",
    '"2027-02-30"',
    "2027-02-30",
    "1979-05-27T07:32:00Z",
    '"CAT"',
    '"nope"',
    "99999999999999999999",
    "-0.0",
]


@dataclass(frozen=True)
class Case:
    index: int
    file: str
    fault: str


def _csv_rows(text: str) -> list[list[str]]:
    return list(csv.reader(io.StringIO(text)))


def _csv_text(rows: list[list[str]]) -> str:
    out = io.StringIO()
    csv.writer(out, lineterminator="\n").writerows(rows)
    return out.getvalue()


def _mutate_csv(rng: random.Random, path: Path) -> str:
    raw = path.read_bytes()
    rows = _csv_rows(raw.decode("utf-8"))
    kind = rng.choice(
        [
            "cell",
            "cell",
            "cell",
            "drop_cell",
            "extra_cell",
            "drop_column",
            "dup_row",
            "rename_header",
            "latin1",
            "random_bytes",
            "nul",
            "truncate",
            "empty",
            "header_only",
            "missing",
            "blank_lines",
        ]
    )
    r = rng.randrange(1, len(rows)) if len(rows) > 1 else 0
    c = rng.randrange(len(rows[0]))
    if kind == "cell" and len(rows) > 1:
        value = rng.choice(HOSTILE)
        rows[r][c] = value
        path.write_text(_csv_text(rows))
        return f"{rows[0][c]} of row {r} = {value!r}"
    if kind == "drop_cell" and len(rows) > 1:
        del rows[r][c]
        path.write_text(_csv_text(rows))
        return f"row {r} lost cell {c}"
    if kind == "extra_cell" and len(rows) > 1:
        rows[r].append("extra")
        path.write_text(_csv_text(rows))
        return f"row {r} has an extra cell"
    if kind == "drop_column":
        for row in rows:
            if c < len(row):
                del row[c]
        path.write_text(_csv_text(rows))
        return f"column {c} removed"
    if kind == "dup_row" and len(rows) > 1:
        rows.insert(r, list(rows[r]))
        path.write_text(_csv_text(rows))
        return f"row {r} duplicated"
    if kind == "rename_header":
        rows[0][c] = rows[0][c].upper() + "_x"
        path.write_text(_csv_text(rows))
        return f"header {c} renamed"
    if kind == "latin1":
        path.write_bytes(raw + "café,1\n".encode("latin-1"))
        return "latin-1 bytes"
    if kind == "random_bytes":
        cut = rng.randrange(len(raw))
        path.write_bytes(raw[:cut] + bytes(rng.randrange(256) for _ in range(8)) + raw[cut:])
        return f"random bytes at {cut}"
    if kind == "nul":
        cut = rng.randrange(len(raw))
        path.write_bytes(raw[:cut] + b"\0" + raw[cut:])
        return f"NUL at {cut}"
    if kind == "truncate":
        cut = rng.randrange(len(raw))
        path.write_bytes(raw[:cut])
        return f"truncated at {cut}"
    if kind == "empty":
        path.write_bytes(b"")
        return "emptied"
    if kind == "header_only":
        path.write_text(_csv_text(rows[:1]))
        return "header only"
    if kind == "missing":
        path.unlink()
        return "removed"
    path.write_text(_csv_text(rows).replace("\n", "\n\n", 3))
    return "blank lines"


def _mutate_toml(rng: random.Random, path: Path) -> str:
    lines = path.read_text().splitlines()
    assigns = [i for i, line in enumerate(lines) if "=" in line and not line.lstrip().startswith("#")]
    kind = rng.choice(["value", "value", "value", "value", "drop_key", "misspell", "dup_section", "broken", "latin1"])
    i = rng.choice(assigns)
    key = lines[i].split("=", 1)[0].strip()
    if kind == "value":
        v = rng.choice(TOML_VALUES)
        lines[i] = f"{key} = {v}"
        path.write_text("\n".join(lines) + "\n")
        return f"{key} = {v}"
    if kind == "drop_key":
        del lines[i]
        path.write_text("\n".join(lines) + "\n")
        return f"{key} removed"
    if kind == "misspell":
        lines[i] = lines[i].replace(key, key + "x", 1)
        path.write_text("\n".join(lines) + "\n")
        return f"{key} misspelt"
    if kind == "dup_section":
        sections = [line for line in lines if line.startswith("[")]
        lines.append(sections[0] if sections else "[orbit]")
        path.write_text("\n".join(lines) + "\n")
        return "section duplicated"
    if kind == "broken":
        lines[i] = lines[i].replace("=", "", 1)
        path.write_text("\n".join(lines) + "\n")
        return f"{key} without '='"
    path.write_bytes(path.read_bytes() + "# café\n".encode("latin-1"))
    return "latin-1 bytes"


def make_case(rng: random.Random, index: int, data: Path, dst: Path) -> Case:
    """Copy ``data`` to ``dst`` and break one of its files."""
    # not the stored transfers: megabytes that `catalog check` never reads and no case breaks
    shutil.copytree(data, dst, ignore=shutil.ignore_patterns("transfers"))
    files = sorted(p for p in dst.glob("*.csv")) + sorted((dst / "scenarios").glob("*.toml"))
    target = rng.choice(files)
    fault = _mutate_csv(rng, target) if target.suffix == ".csv" else _mutate_toml(rng, target)
    return Case(index, str(target.relative_to(dst)), fault)


def run_case(folder: Path) -> tuple[int, str, str]:
    """``sizing catalog check FOLDER`` in this process: (exit code, stdout, stderr). An
    exception escaping the command is re-raised (a traceback breaks the contract)."""
    import contextlib

    from sizing.cli import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(["catalog", "check", str(folder)])
    return code, out.getvalue(), err.getvalue()


def contract_breaks(case: Case, code: int, out: str, err: str) -> str | None:
    """Why a case breaks the contract, or None."""
    text = out + err
    if code not in (0, 2):
        return f"exit {code}"
    if "Traceback" in text:
        return "a traceback"
    name = Path(case.file).name
    if code == 2 and name not in text:
        return f"exit 2 without naming {name}"
    return None
