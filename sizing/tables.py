"""Declared CSV schemas and their validation.

A :class:`TableSchema` lists the columns of one catalog file with their type, unit,
allowed range and whether they may be empty, plus the columns that form the unique
key. :func:`read_frame` reads a file into a pandas DataFrame (indexed by file line) and checks
it against the schema, column by column, returning every violation found (not just the
first); :func:`read_table` gives the same as typed rows. The catalog raises them together
as one :class:`~sizing.errors.InputError`.

The CSV is tokenized by the standard library's reader rather than ``pandas.read_csv``
because an error must name the physical line a record starts on, and a quoted cell may
span lines: the reader's line count gives it, pandas does not.

Column names carry their unit as a suffix (``mass_kg``, ``volume_U``, ``isp_s``), so a
header with the right quantity and another unit (``mass_g``) is reported as a wrong
unit rather than as an unknown column.
"""

from __future__ import annotations

import csv
import io
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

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


_ASCII_NUMBER = re.compile(r"[+-]?([0-9]+(\.[0-9]*)?|\.[0-9]+)([eE][+-]?[0-9]+)?")
"""A number as a CSV user writes it: ASCII digits, an optional sign, point and exponent."""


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
    if not _ASCII_NUMBER.fullmatch(text):
        # Python's float() also reads other scripts' digits (Arabic-Indic, full-width) and
        # underscores; a spreadsheet does not, so neither does a catalog
        why = " (digits 0-9 only)" if any(ch.isdigit() and not ch.isascii() for ch in text) else ""
        return None, f"expected {col.expectation()}{why}, got {raw!r}"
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


def read_frame(path: Path, schema: TableSchema) -> tuple[pd.DataFrame, pd.Series, list[InputIssue]]:
    """Read one CSV file into a DataFrame and validate it against its schema.

    Returns the typed frame (the schema's columns in its order, indexed by the file line a
    record starts on; None where a cell is empty or refused), which of its rows passed every
    rule, and every issue found: a bad cell does not stop the check of the rest of the file.
    A file whose header is unusable gives an empty frame.
    """
    issues: list[InputIssue] = []
    spath = str(path)
    if not path.is_file():
        issues.append(InputIssue(spath, None, None, f"missing file: expected the {schema.title}"))
        return _empty(schema), _none(), issues
    try:
        text = read_text(path)
    except InputError as exc:
        return _empty(schema), _none(), list(exc.issues)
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
        return _empty(schema), _none(), issues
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
        return _empty(schema), _none(), issues
    records, lines, short = [], [], []
    for line, rec in numbered[1:]:
        if len(rec) != len(header):
            short.append(InputIssue(spath, line, None, f"expected {len(header)} cells, got {len(rec)}"))
            continue
        records.append(rec)
        lines.append(line)
    raw = pd.DataFrame(records, columns=header, index=pd.Index(lines, name="line"), dtype=object)
    raw = raw.loc[:, ~raw.columns.duplicated(keep="last")]  # a repeated header: its last cell, as reported
    frame, bad, found = validate_frame(raw, schema, spath)
    issues.extend(sorted(short + found, key=lambda issue: issue.line))  # stable: a line's own order stays
    return frame, ~bad, issues


def _empty(schema: TableSchema) -> pd.DataFrame:
    return pd.DataFrame({c.name: [] for c in schema.columns}, index=pd.Index([], name="line", dtype=int), dtype=object)


def _none() -> pd.Series:
    return pd.Series([], index=pd.Index([], name="line", dtype=int), dtype=bool)


def read_table(path: Path, schema: TableSchema) -> tuple[list[Row], list[InputIssue]]:
    """:func:`read_frame` as records: every row (``Row.ok`` False for a row that broke a rule)
    and every issue."""
    frame, ok, issues = read_frame(path, schema)
    rows = [
        Row(line, {c.name: _plain(v) for c, v in zip(schema.columns, values)}, bool(good))
        for line, values, good in zip(frame.index, frame.itertuples(index=False, name=None), ok)
    ]
    return rows, issues


def _plain(v: Any) -> Any:
    """A frame cell as the records hold it: None for an empty or refused cell, Python numbers."""
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return None
    return v.item() if hasattr(v, "item") else v


def validate_frame(raw: pd.DataFrame, schema: TableSchema, spath: str) -> tuple[pd.DataFrame, pd.Series, list]:
    """Check a table of raw text cells (one column per header, indexed by file line) against
    ``schema``, column by column.

    Returns the typed frame (the schema's columns; None where a cell is empty or refused),
    the rows that failed a rule, and the issues in file order (line, then the schema's column
    order), with the messages of :func:`parse_cell`.
    """
    found: list[tuple[int, int, InputIssue]] = []
    typed: dict[str, list] = {}
    lines = raw.index.tolist()
    bad = np.zeros(len(lines), dtype=bool)
    for order, col in enumerate(schema.columns):
        parsed = [parse_cell(col, text) for text in raw[col.name]]
        typed[col.name] = [value for value, _ in parsed]
        for i, (_, msg) in enumerate(parsed):
            if msg is not None:
                bad[i] = True
                found.append((lines[i], order, InputIssue(spath, lines[i], col.name, msg)))
    frame = pd.DataFrame(typed, index=raw.index, dtype=object)
    if schema.key:
        keyed = frame[list(schema.key)]
        whole = keyed.notna().all(axis=1).to_numpy()
        first: dict[tuple, int] = {}
        for i, key in enumerate(keyed.itertuples(index=False, name=None)):
            if not whole[i]:
                continue
            if key in first:
                shown = ", ".join(str(k) for k in key)
                message = f"duplicate key '{shown}' (first at line {first[key]})"
                found.append(
                    (lines[i], len(schema.columns), InputIssue(spath, lines[i], ",".join(schema.key), message))
                )
                bad[i] = True
            else:
                first[key] = lines[i]
    if schema.ordered:
        for i, values in enumerate(frame.to_dict("records")):
            ordered: list[InputIssue] = []
            if not bad[i] and not _check_order(schema, spath, lines[i], values, ordered):
                bad[i] = True
                found += [(lines[i], len(schema.columns) + 1, issue) for issue in ordered]
    found.sort(key=lambda t: (t[0], t[1]))
    return frame, pd.Series(bad, index=raw.index), [issue for _, _, issue in found]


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
