"""``report.xlsx``: every report table as a sheet, for reviewers who work in spreadsheets.

The first sheet, ``Contents``, lists every table's sheet, CSV file and title. Headers are the
tables' column names, which carry their units (``mass_kg``, ``escape_days``); values stay
in those units, numbers as numbers, and every text a text cell: a name from a catalog that
starts like a formula (``=cmd|...``) is stored as text with Excel's quote prefix, never as a
formula (:mod:`sizing.report.safe_text`). A row with a ``status`` is coloured by it, as in the
HTML report (the baseline reconciliation: reproduced, explained, open, not evaluated;
the studies: infeasible, error).
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any

from sizing.report.safe_text import starts_formula

FILLS = {
    "reproduced": "E2F0D9",
    "explained": "FFF2CC",
    "open": "F8CBAD",
    "not evaluated": "E7E6E6",
    "infeasible": "FCE4D6",
    "error": "F8CBAD",
}
"""Row colour by status (RGB)."""


def sheet_name(name: str, taken: set[str]) -> str:
    """An Excel sheet name for table ``name``: at most 31 characters, none of ``[]:*?/\\``,
    unique among ``taken`` (case-insensitively, as Excel compares them)."""
    base = re.sub(r"[\[\]:*?/\\]", "-", name)[:31] or "table"
    out, n = base, 1
    while out.lower() in {t.lower() for t in taken}:
        n += 1
        suffix = f"~{n}"
        out = base[: 31 - len(suffix)] + suffix
    taken.add(out)
    return out


def _value(v: Any) -> Any:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return None
    if isinstance(v, (bool, int, float, str)):
        return v
    return str(v)


def _as_text(cells) -> None:
    """Every text cell of ``cells`` a text cell (openpyxl makes a str that starts with ``=`` a
    formula), with the quote prefix where a spreadsheet would read a formula on editing."""
    for cell in cells:
        if isinstance(cell.value, str):
            cell.data_type = "s"
            if starts_formula(cell.value):
                cell.quotePrefix = True


def write_workbook(path: Path, tables: list) -> dict[str, str]:
    """Write every :class:`~sizing.report.document.Table` of ``tables`` to ``path``;
    returns the sheet name of each table by its name."""
    from openpyxl import Workbook
    from openpyxl.styles import Font, PatternFill

    wb = Workbook()
    contents = wb.active
    contents.title = "Contents"
    contents.append(["sheet", "csv", "table", "rows"])
    bold = Font(bold=True)
    for cell in contents[1]:
        cell.font = bold
    taken = {"Contents"}
    sheets: dict[str, str] = {}
    fills = {k: PatternFill("solid", start_color=c, end_color=c) for k, c in FILLS.items()}
    for t in tables:
        name = sheet_name(t.name, taken)
        sheets[t.name] = name
        ws = wb.create_sheet(name)
        ws.append(list(t.columns))
        _as_text(ws[1])
        for cell in ws[1]:
            cell.font = bold
        for r in t.rows:
            ws.append([_value(r.get(c)) for c in t.columns])
            _as_text(ws[ws.max_row])
            fill = fills.get(str(r.get("status")))
            if fill is not None:
                for cell in ws[ws.max_row]:
                    cell.fill = fill
        ws.freeze_panes = "A2"
        for i, col in enumerate(t.columns, start=1):
            width = max([len(str(col))] + [len(str(_value(r.get(col)) or "")) for r in t.rows[:200]])
            ws.column_dimensions[ws.cell(1, i).column_letter].width = min(60, max(8, width + 2))
        contents.append([name, f"tables/{t.name}.csv", t.title, len(t.rows)])
        _as_text(contents[contents.max_row])
        contents.cell(contents.max_row, 1).hyperlink = f"#'{name}'!A1"
    contents.column_dimensions["A"].width = 34
    contents.column_dimensions["B"].width = 40
    contents.column_dimensions["C"].width = 90
    wb.save(path)
    return sheets
