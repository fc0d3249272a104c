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
    return _command(["catalog", "check", str(folder)])


def _command(argv: list[str]) -> tuple[int, str, str]:
    """``sizing ARGV`` in this process: (exit code, stdout, stderr)."""
    import contextlib

    from sizing.cli import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(argv)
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


# --------------------------------------------------------------------------- magnitudes

MAGNITUDES = (0.0, 1e-300, 1e308, -1e308)
"""Values tried on every numeric key besides its own edges."""


@dataclass(frozen=True)
class Magnitude:
    """One numeric scenario key set to one value: ``section.key = value``."""

    scenario: str
    section: str
    key: str
    value: float | int

    def toml(self) -> str:
        v = self.value
        return str(v) if isinstance(v, int) else repr(float(v))


def magnitude_cases(scenario: str, sections: tuple[str, ...], extra: dict[str, tuple] | None = None) -> list[Magnitude]:
    """Every numeric key of ``sections`` at and beyond its edges (its bounds, a step past
    each, :data:`MAGNITUDES`) and any ``extra`` values by ``section.key`` (a thruster's
    power limits): the values a person or a sweep can write."""
    import dataclasses

    from sizing.scenario import SECTIONS

    out = []
    for sec in sections:
        for f in dataclasses.fields(SECTIONS[sec]):
            m = f.metadata
            if not m or m["kind"] not in ("float", "int"):
                continue
            values = list(MAGNITUDES)
            for edge in (m["lo"], m["hi"]):
                if edge is not None:
                    values += [edge, edge - max(1.0, abs(edge)) * 1e-6, edge + max(1.0, abs(edge)) * 1e-6]
            values += list((extra or {}).get(f"{sec}.{f.name}", ()))
            if m["kind"] == "int":
                values = [int(v) for v in values if abs(v) < 2**62] + [2**63]
            for v in dict.fromkeys(values):
                out.append(Magnitude(scenario, sec, f.name, v))
    return out


def write_magnitude(data: Path, dst: Path, case: Magnitude) -> None:
    """Copy ``data`` to ``dst`` (without its stored transfers) with ``case`` set in its scenario."""
    import re

    shutil.copytree(data, dst, ignore=shutil.ignore_patterns("transfers"))
    path = dst / "scenarios" / f"{case.scenario}.toml"
    lines, current, done = path.read_text().splitlines(), None, False
    out = []
    for line in lines:
        head = re.match(r"^\[([^\]]+)\]", line.strip())
        if head:
            if current == case.section and not done:
                out.append(f"{case.key} = {case.toml()}")
                done = True
            current = head.group(1).strip()
        elif current == case.section and re.match(rf"^{case.key}\s*=", line.strip()):
            line, done = f"{case.key} = {case.toml()}", True
        out.append(line)
    if not done:
        if current != case.section:
            out.append(f"[{case.section}]")
        out.append(f"{case.key} = {case.toml()}")
    path.write_text("\n".join(out) + "\n")


def run_solve(folder: Path, scenario: str) -> tuple[int, str, str]:
    """``sizing solve SCENARIO --catalog FOLDER --format json`` in this process."""
    return _command(["solve", scenario, "--catalog", str(folder), "--format", "json"])


def solve_breaks(case: Magnitude, code: int, out: str, err: str) -> str | None:
    """Why a solve of a magnitude case breaks the contract (exit 0, 1 or 2, no traceback;
    exit 2 names the key; exit 0 gives a status whose binding constraints agree), or None."""
    import json

    if code not in (0, 1, 2):
        return f"exit {code}"
    if "Traceback" in out + err:
        return "a traceback"
    if code == 2:
        return None if f"{case.section}.{case.key}" in err else "exit 2 without naming the key"
    if code == 1:
        last = [line for line in err.splitlines() if line.strip()]
        doc = json.loads(out) if out.strip() else {}
        return None if doc.get("message") or last else "exit 1 without a reason"
    doc = json.loads(out)
    status, binding = doc.get("status"), doc.get("binding") or []
    if status == "optimal" and binding:
        return f"optimal with binding constraints {[b['constraint'] for b in binding]}"
    if status == "infeasible" and not (binding or doc.get("message")):
        return "infeasible without a binding constraint or a reason"
    if status not in ("optimal", "infeasible"):
        return f"exit 0 with status {status!r}"
    return None


ESCAPE_SECTIONS = ("orbit", "vehicle", "strategy", "power", "objective", "radiation")
"""The sections an escape study reads (its solver limits aside)."""

CAT_POWER = {"strategy.power_W": (2.9, 3.0, 300.0, 300.1)}
"""The CAT thruster's power range, its edges and a step past each (data/thrusters.csv)."""

REPORTED = (
    Magnitude("escape-spiral-10w", "strategy", "power_W", 1e308),
    Magnitude("escape-spiral-10w", "strategy", "power_W", 1e12),
    Magnitude("escape-spiral-10w", "strategy", "power_W", 5000.0),
    Magnitude("escape-spiral-10w", "orbit", "target_radius_km", 1e308),
    Magnitude("escape-spiral-10w", "orbit", "target_radius_km", 1.0),
    Magnitude("escape-spiral-10w", "orbit", "altitude_km", 1e6),
    Magnitude("escape-spiral-10w", "strategy", "pointing_error_deg", 89.0),
    Magnitude("escape-spiral-10w", "vehicle", "m0_kg", 1e-6),
    Magnitude("escape-battery-25wh", "vehicle", "bus_battery_Wh", 1e308),
    Magnitude("escape-battery-25wh", "vehicle", "propellant_kg", 500.0),
    Magnitude("lps-constellation", "constellation", "satellites", 1),
    Magnitude("lps-constellation", "constellation", "grid_deg", 1e-300),
    Magnitude("lps-constellation", "constellation", "geo_leo_ratio", 0.0),
)
"""Values that once ended in a traceback or in an answer with no word of what binds."""


def suite_magnitudes(seed: int, per_scenario: int) -> tuple[Magnitude, ...]:
    """:data:`REPORTED` and a fixed-seed sample of ``per_scenario`` magnitude cases of each
    cheap study: the constant-thrust and the battery-limited escape, the LPS constellation
    (``bench/fuzz.py --magnitudes`` runs all of them)."""
    rng = random.Random(seed)
    out = list(REPORTED)
    for cases in cheap_magnitudes():
        out += rng.sample(cases, min(per_scenario, len(cases)))
    return tuple(out)


def cheap_magnitudes() -> list[list[Magnitude]]:
    """Every magnitude case of each cheap study kind, by scenario."""
    return [
        magnitude_cases("escape-spiral-10w", ESCAPE_SECTIONS, CAT_POWER),
        magnitude_cases("escape-battery-25wh", ESCAPE_SECTIONS, CAT_POWER),
        magnitude_cases("lps-constellation", ("constellation",)),
    ]


def magnitude_breaks(data: str, cases: tuple[Magnitude, ...]) -> tuple[list[str], list[tuple[int, str | None]]]:
    """Solve every case on a copy of ``data``: the cases that break the contract
    (:func:`solve_breaks`), and each case's exit code and study status (None without one)."""
    import json
    import tempfile

    broken, outcomes = [], []
    with tempfile.TemporaryDirectory(prefix="sizing-magnitudes-") as tmp:
        for i, case in enumerate(cases):
            folder = Path(tmp, f"case{i}")
            write_magnitude(Path(data), folder, case)
            status = None
            try:
                code, out, err = run_solve(folder, case.scenario)
                why = solve_breaks(case, code, out, err)
                if code in (0, 1) and out.strip().startswith("{"):
                    status = json.loads(out).get("status")
            except BaseException as exc:  # an exception escaping the command is a traceback
                code, why = -1, f"{type(exc).__name__}: {exc}"
            outcomes.append((code, status))
            if why:
                broken.append(f"{case.scenario}: {case.section}.{case.key} = {case.toml()}: {why}")
            shutil.rmtree(folder)
    return broken, outcomes
