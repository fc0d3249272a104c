"""Declared CSV schemas and their validation.

A :class:`TableSchema` lists the columns of one catalog file with their type, unit,
allowed range and whether they may be empty, plus the columns that form the unique
key. :func:`read_table` checks a file against it and returns typed rows, or raises
:class:`~sizing.errors.InputError` carrying every violation found (not just the first).

Column names carry their unit as a suffix (``mass_kg``, ``volume_U``, ``isp_s``), so a
header with the right quantity and another unit (``mass_g``) is reported as a wrong
unit rather than as an unknown column.
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from sizing.errors import InputError, InputIssue
from sizing.files import read_text


@dataclass(frozen=True)
class Column:
    """One column of a catalog table.

    Args:
        name: header text, ``<quantity>_<unit>`` for numbers (``mass_kg``).
        kind: ``"str"``, ``"float"``, ``"int"`` or ``"enum"``.
        unit: unit of a number (``"kg"``), ``"-"`` for dimensionless, ``""`` for text.
        doc: what the column holds.
        required: False lets the cell be empty (read as None).
        minimum, maximum: inclusive bounds for numbers.
        positive: numbers must be > 0 (not just >= minimum).
        choices: allowed values of an enum column.
    """

    name: str
    kind: str
    unit: str = ""
    doc: str = ""
    required: bool = True
    minimum: float | None = None
    maximum: float | None = None
    positive: bool = False
    choices: tuple[str, ...] = ()

    @property
    def stem(self) -> str:
        """The quantity without its unit suffix (``mass`` for ``mass_kg``)."""
        if self.kind in ("float", "int") and self.unit not in ("", "-"):
            head, sep, _ = self.name.rpartition("_")
            return head if sep else self.name
        return self.name

    def expectation(self) -> str:
        """Words for what a valid cell holds, used in messages."""
        if self.kind == "enum":
            return "one of " + ", ".join(repr(c) for c in self.choices)
        if self.kind in ("float", "int"):
            noun = "whole number" if self.kind == "int" else "number"
            if self.positive:
                text = f"a positive {noun}"
            elif self.minimum == 0 and self.maximum is None:
                text = f"a non-negative {noun}"
            else:
                text = f"a {noun}"
            if self.minimum is not None and self.maximum is not None:
                text += f" in [{_fmt(self.minimum)}, {_fmt(self.maximum)}]"
            elif self.minimum not in (None, 0):
                text += f" >= {_fmt(self.minimum)}"
            elif self.maximum is not None:
                text += f" <= {_fmt(self.maximum)}"
            if self.unit not in ("", "-"):
                text += f" ({self.unit})"
            return text
        return "a non-empty text"


def _fmt(x: float) -> str:
    return f"{x:g}"


@dataclass(frozen=True)
class TableSchema:
    """Schema of one catalog file.

    Args:
        filename: file name inside the catalog folder (``thrusters.csv``).
        title: what the file holds, for messages and the README.
        columns: the columns, in their documented order.
        key: the columns whose values must be unique together.
    """

    filename: str
    title: str
    columns: tuple[Column, ...]
    key: tuple[str, ...]
    references: tuple[tuple[str, str, str], ...] = field(default=())
    """Cross-references ``(column, other_file, other_key_column)`` checked by the catalog."""
    ordered: tuple[tuple[str, ...], ...] = field(default=())
    """Columns whose values in a row may not decrease in the order given (empty cells skipped),
    such as a thruster's minimum, nominal and maximum power."""

    def column(self, name: str) -> Column:
        for c in self.columns:
            if c.name == name:
                return c
        raise KeyError(name)


@dataclass(frozen=True)
class Row:
    """A validated row: typed values by column name and the file line it came from."""

    line: int
    values: dict[str, Any]
    ok: bool = True
    """False when a cell failed validation (its value is None); kept so that
    cross-references to the row's key are not reported a second time."""

    def __getitem__(self, name: str) -> Any:
        return self.values[name]


def parse_cell(col: Column, raw: str) -> tuple[Any, str | None]:
    """Convert one cell; return (value, None) or (None, error message)."""
    text = raw.strip()
    if text == "":
        if col.required:
            return None, f"expected {col.expectation()}, got an empty cell"
        return None, None
    if col.kind == "str":
        return text, None
    if col.kind == "enum":
        if text in col.choices:
            return text, None
        return None, f"expected {col.expectation()}, got {raw!r}"
    try:
        value: float | int = int(text) if col.kind == "int" else float(text)
    except ValueError:
        return None, f"expected {col.expectation()}, got {raw!r}"
    if isinstance(value, float) and not math.isfinite(value):
        return None, f"expected {col.expectation()}, got {raw!r}"
    if col.positive and value <= 0:
        return None, f"expected {col.expectation()}, got {raw!r}"
    if col.minimum is not None and value < col.minimum:
        return None, f"expected {col.expectation()}, got {raw!r}"
    if col.maximum is not None and value > col.maximum:
        return None, f"expected {col.expectation()}, got {raw!r}"
    return value, None


def read_table(path: Path, schema: TableSchema) -> tuple[list[Row], list[InputIssue]]:
    """Read and validate one CSV file against its schema.

    Returns every row (``Row.ok`` is False for a row with a bad cell) and every issue
    found; a bad cell does not stop the check of the rest of the file.
    """
    issues: list[InputIssue] = []
    spath = str(path)
    if not path.is_file():
        issues.append(InputIssue(spath, None, None, f"missing file: expected the {schema.title}"))
        return [], issues
    try:
        text = read_text(path)
    except InputError as exc:
        return [], list(exc.issues)
    # Drop blank lines but keep the numbering of the physical file: a record starts on the
    # line after the last one the reader consumed (a quoted cell may span lines).
    reader = csv.reader(io.StringIO(text, newline=""))
    numbered = []
    start = 1
    for rec in reader:
        if any(c.strip() for c in rec):
            numbered.append((start, rec))
        start = reader.line_num + 1
    if not numbered:
        issues.append(
            InputIssue(
                spath,
                None,
                None,
                "empty file: expected a header row with columns " + ", ".join(c.name for c in schema.columns),
            )
        )
        return [], issues
    header_line, header = numbered[0]
    header = [h.strip() for h in header]
    known = {c.name: c for c in schema.columns}
    by_stem = {c.stem: c for c in schema.columns if c.stem != c.name}
    for name in header:
        if name in known:
            continue
        stem = name.rpartition("_")[0]
        if stem in by_stem:
            want = by_stem[stem]
            issues.append(
                InputIssue(spath, header_line, name, f"wrong unit in header: expected '{want.name}' ({want.unit})")
            )
        else:
            issues.append(InputIssue(spath, header_line, name, "unknown column; expected one of " + ", ".join(known)))
    seen_names = set()
    for name in header:
        if name in seen_names:
            issues.append(InputIssue(spath, header_line, name, "column appears twice"))
        seen_names.add(name)
    for c in schema.columns:
        if c.name not in header:
            stem_match = [h for h in header if h.rpartition("_")[0] == c.stem and c.stem != c.name]
            if not stem_match:
                issues.append(InputIssue(spath, header_line, c.name, f"missing column: expected {c.expectation()}"))
    if len(numbered) == 1:
        issues.append(InputIssue(spath, None, None, "empty file: a header but no rows"))
    if any(c.name not in header for c in schema.columns):
        # rows without a declared column (the key, say) are not rows of this table
        return [], issues
    index = {name: i for i, name in enumerate(header)}
    rows: list[Row] = []
    keys: dict[tuple, int] = {}
    for line, rec in numbered[1:]:
        if len(rec) != len(header):
            issues.append(InputIssue(spath, line, None, f"expected {len(header)} cells, got {len(rec)}"))
            continue
        values: dict[str, Any] = {}
        ok = True
        for c in schema.columns:
            if c.name not in index:
                ok = False
                continue
            i = index[c.name]
            raw = rec[i] if i < len(rec) else ""
            value, err = parse_cell(c, raw)
            if err:
                issues.append(InputIssue(spath, line, c.name, err))
                ok = False
            values[c.name] = value
        key = tuple(values.get(k) for k in schema.key)
        if all(k is not None for k in key):
            if key in keys:
                shown = ", ".join(str(k) for k in key)
                issues.append(
                    InputIssue(
                        spath, line, ",".join(schema.key), f"duplicate key '{shown}' (first at line {keys[key]})"
                    )
                )
                ok = False
            else:
                keys[key] = line
        if ok:
            ok = _check_order(schema, spath, line, values, issues)
        rows.append(Row(line, values, ok))
    return rows, issues


def _check_order(schema: TableSchema, spath: str, line: int, values: dict, issues: list[InputIssue]) -> bool:
    """Whether the row keeps every ``schema.ordered`` rule; each break is an issue."""
    ok = True
    for names in schema.ordered:
        given = [(n, values[n]) for n in names if values.get(n) is not None]
        for (lo_name, lo), (hi_name, hi) in zip(given, given[1:]):
            if hi < lo:
                issues.append(InputIssue(spath, line, hi_name, f"expected at least {lo_name} ({lo:g}), got {hi:g}"))
                ok = False
    return ok
