"""A report document: ordered sections of text, tables and figures, rendered to
Markdown and HTML, with tables as CSV and figures as PNG beside them."""

from __future__ import annotations

import html
import io
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pandas as pd  # noqa: E402
from markdown_it import MarkdownIt  # noqa: E402

from formulations.core.constants import DAY  # noqa: E402
from sizing.report.safe_text import csv_text, markdown_prose, markdown_text  # noqa: E402

_MD = MarkdownIt("commonmark", {"html": False, "typographer": False})
"""The report's Markdown renderer (CommonMark: paragraphs, lists, links, code, emphasis); raw
HTML in a text is escaped, never passed through."""


@dataclass
class Table:
    name: str
    title: str
    columns: list[str]
    rows: list[dict[str, Any]]
    note: str = ""
    shown: int | None = None
    """Rows the page shows (the first ones); the CSV and the workbook have them all."""
    shown_columns: list[str] | None = None
    """Columns the page shows, in this order; the CSV and the workbook have them all."""
    labels: dict[str, str] | None = None
    """Column heads the page shows in words (``"plane change left (m/s)"``); the CSV and the
    workbook keep the column names."""

    @property
    def shown_rows(self) -> list[dict[str, Any]]:
        return self.rows if self.shown is None else self.rows[: self.shown]

    @property
    def page_columns(self) -> list[str]:
        return self.columns if self.shown_columns is None else self.shown_columns

    @property
    def frame(self) -> pd.DataFrame:
        """The table as the CSV and the workbook hold it: every row, SI units in the headers."""
        return table_frame(self.rows, self.columns)

    @property
    def shown_frame(self) -> pd.DataFrame:
        """The rows the page shows, as text in the units a reviewer reads (:data:`DISPLAY`),
        under the shown column names."""
        return pd.DataFrame(
            [[_shown_value(c, r.get(c)) for c in self.page_columns] for r in self.shown_rows],
            columns=[(self.labels or {}).get(c) or _shown(c) for c in self.page_columns],
            dtype=object,
        )

    @property
    def more(self) -> str:
        said = []
        if len(self.rows) > len(self.shown_rows):
            said.append(f"The first {len(self.shown_rows)} of {len(self.rows)} rows; all are in the CSV.")
        if len(self.page_columns) < len(self.columns):
            said.append(f"{len(self.page_columns)} of its {len(self.columns)} columns; all are in the CSV.")
        return " ".join(said)


@dataclass
class Figure:
    name: str
    title: str
    caption: str = ""


@dataclass
class Text:
    markdown: str


@dataclass
class Heading:
    title: str
    level: int = 2


@dataclass
class Document:
    """Collects the report; :meth:`write` renders it into a folder."""

    title: str
    items: list = field(default_factory=list)
    _figures: dict[str, bytes] = field(default_factory=dict)  # PNG bytes by name

    def heading(self, title: str, level: int = 2) -> None:
        self.items.append(Heading(title, level))

    def text(self, markdown: str) -> None:
        self.items.append(Text(markdown))

    def table(
        self,
        name: str,
        title: str,
        rows: list[dict[str, Any]],
        columns: list[str] | None = None,
        note: str = "",
        shown: int | None = None,
        shown_columns: list[str] | None = None,
        labels: dict[str, str] | None = None,
    ) -> None:
        if not rows:
            raise ValueError(f"table {name} has no rows")
        cols = columns or list(rows[0].keys())
        if shown_columns is not None and (missing := [c for c in shown_columns if c not in cols]):
            raise ValueError(f"table {name} has no columns {missing}")
        if labels is not None and (missing := [c for c in labels if c not in cols]):
            raise ValueError(f"table {name} has no columns {missing} to label")
        self.items.append(Table(name, title, cols, rows, note, shown, shown_columns, labels))

    def figure(self, name: str, title: str, fig, caption: str = "") -> None:
        # rendered now and closed, so that a long report does not hold every figure open
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=110, bbox_inches="tight")
        plt.close(fig)
        self._figures[name] = buf.getvalue()
        self.items.append(Figure(name, title, caption))

    # ------------------------------------------------------------------ rendering

    def write(self, folder: Path) -> None:
        (folder / "tables").mkdir(parents=True, exist_ok=True)
        (folder / "figures").mkdir(parents=True, exist_ok=True)
        for item in self.items:
            if isinstance(item, Table):
                write_frame(folder / "tables" / f"{item.name}.csv", item.frame)
        for name, png in self._figures.items():
            (folder / "figures" / f"{name}.png").write_bytes(png)
        from sizing.report.workbook import write_workbook

        write_workbook(folder / "report.xlsx", [i for i in self.items if isinstance(i, Table)])
        (folder / "index.md").write_text(self.markdown(), encoding="utf-8")
        (folder / "index.html").write_text(self.html(), encoding="utf-8")

    def markdown(self) -> str:
        t = markdown_text
        out = [f"# {self.title}", "", "Every table is also a CSV and a sheet of [report.xlsx](report.xlsx).", ""]
        sections = [h for h in self.items if isinstance(h, Heading) and h.level == 2]
        if len(sections) > 1:
            out += ["Contents: " + " · ".join(f"[{t(h.title)}](#{_slug(h.title)})" for h in sections), ""]
        for item in self.items:
            if isinstance(item, Heading):
                out += ["#" * item.level + " " + t(item.title), ""]
            elif isinstance(item, Text):
                out += [markdown_prose(item.markdown), ""]
            elif isinstance(item, Table):
                out += [f"**{t(item.title)}** ([csv](tables/{item.name}.csv))", ""]
                shown = item.shown_frame
                out.append("| " + " | ".join(t(c) for c in shown.columns) + " |")
                out.append("|" + "---|" * len(shown.columns))
                for cells in shown.itertuples(index=False):
                    out.append("| " + " | ".join(t(v).replace("|", "\\|") for v in cells) + " |")
                out.append("")
                if item.note or item.more:
                    out += [markdown_prose(" ".join(s for s in (item.more, item.note) if s)), ""]
            elif isinstance(item, Figure):
                out += [f"**{t(item.title)}**", "", f"![{t(item.title)}](figures/{item.name}.png)", ""]
                if item.caption:
                    out += [markdown_prose(item.caption), ""]
        return "\n".join(out)

    def html(self) -> str:
        e = html.escape
        body = [
            f"<h1>{e(self.title)}</h1>",
            '<p class="note">Every table is also a CSV and a sheet of <a href="report.xlsx">report.xlsx</a>.</p>',
        ]
        sections = [h for h in self.items if isinstance(h, Heading) and h.level == 2]
        if len(sections) > 1:
            body.append(
                '<nav class="toc"><b>Contents</b><ul>'
                + "".join(f'<li><a href="#{_slug(h.title)}">{e(h.title)}</a></li>' for h in sections)
                + "</ul></nav>"
            )
        for item in self.items:
            if isinstance(item, Heading):
                body.append(f'<h{item.level} id="{_slug(item.title)}">{e(item.title)}</h{item.level}>')
            elif isinstance(item, Text):
                body.append(_MD.render(item.markdown))
            elif isinstance(item, Table):
                body.append(f'<h4>{e(item.title)} <a href="tables/{item.name}.csv">csv</a></h4>')
                shown = item.shown_frame
                body.append(
                    '<div class="scroll"><table><thead><tr>'
                    + "".join(f"<th>{_header(c)}</th>" for c in shown.columns)
                    + "</tr></thead><tbody>"
                )
                for r, cells in zip(item.shown_rows, shown.itertuples(index=False)):
                    cls = f' class="{e(str(r.get("status")))}"' if "status" in r else ""
                    body.append(f"<tr{cls}>" + "".join(f"<td>{e(v)}</td>" for v in cells) + "</tr>")
                body.append("</tbody></table></div>")
                if item.note or item.more:
                    body.append(f'<p class="note">{_inline(" ".join(t for t in (item.more, item.note) if t))}</p>')
            elif isinstance(item, Figure):
                body.append(
                    f'<figure><img src="figures/{item.name}.png" alt="{e(item.title)}">'
                    f"<figcaption><b>{e(item.title)}</b> {e(item.caption)}</figcaption></figure>"
                )
        return (
            "<!doctype html><html><head><meta charset='utf-8'>"
            f"<title>{e(self.title)}</title><style>{_CSS}</style></head><body>" + "\n".join(body) + "</body></html>\n"
        )


_CSS = """
body{font-family:system-ui,sans-serif;max-width:1200px;margin:2em auto;padding:0 1em;color:#222}
table{border-collapse:collapse;margin:.5em 0 1.5em;font-size:.85em}
th,td{border:1px solid #ccc;padding:.25em .5em;text-align:left;vertical-align:top}
th{background:#f0f0f0} tr.explained td{background:#fff8e0} tr.open td{background:#fde8e8}
tr.error td{background:#fde8e8} tr.infeasible td{background:#fff0e0}
nav.toc{background:#f7f7f7;padding:.5em 1em;margin:1em 0} nav.toc ul{columns:2;margin:.3em 0}
figure{margin:1em 0} img{max-width:100%} .note{font-size:.85em;color:#555}
div.scroll{overflow-x:auto;max-width:100%}
"""


DISPLAY = {
    "t_s": ("t_days", 1 / DAY),
    "duration_s": ("duration_min", 1 / 60.0),
    "eclipse_s": ("eclipse_min", 1 / 60.0),
    "sun_s": ("sun_min", 1 / 60.0),
    "burn_s": ("burn_min", 1 / 60.0),
    "r_p_m": ("r_p_km", 1e-3),
    "r_a_m": ("r_a_km", 1e-3),
    "r_m": ("r_km", 1e-3),
    "battery_J": ("battery_Wh", 1 / 3600.0),
    "energy_J": ("energy_Wh", 1 / 3600.0),
}
"""Columns the HTML and Markdown show in the units a reviewer reads (the CSV and the
workbook keep SI): SI name -> (shown name, factor)."""


DECIMALS = {"mf_m0": 6}
"""Columns shown with a fixed number of decimals rather than four significant digits: the
mass ratio of successive mesh passes moves by 1e-5 (0.949881 -> 0.949897)."""


def _shown(col: str) -> str:
    return DISPLAY[col][0] if col in DISPLAY else col


def _shown_value(col: str, v: Any) -> str:
    if col in DISPLAY and isinstance(v, (int, float)) and not isinstance(v, bool):
        return _number(float(v) * DISPLAY[col][1])
    if col in DECIMALS and isinstance(v, float) and math.isfinite(v):
        return f"{v:.{DECIMALS[col]}f}"
    return _cell(v)


def _number(v: float) -> str:
    """A number as the page shows it: four significant digits, whole numbers with thousands
    separators from 10,000 (a radius of 10,140 km, not 1.014e+04), powers of ten beyond."""
    if abs(v) >= 1e9:
        return f"{v:.4e}"
    short = f"{v:.4g}"
    return f"{v:,.0f}" if abs(v) >= 1e4 or "e+" in short else short  # 9999.5 rounds up to 1e+04


def _header(col: str) -> str:
    """A column name as a table head: it may break after an underscore, so that a table of
    long names (``max_position_jump_km``) wraps its heads and fits the page instead of
    running off its right edge."""
    return html.escape(col).replace("_", "_<wbr>")


def _slug(title: str) -> str:
    """The anchor of a heading, as GitHub makes it (lower case, spaces to dashes, no punctuation)."""
    import re

    return re.sub(r"[^a-z0-9 _-]", "", title.lower()).strip().replace(" ", "-")


def table_frame(rows: list[dict[str, Any]], columns: list[str] | None = None) -> pd.DataFrame:
    """Rows as a DataFrame (the columns of the rows, in order, unless given) whose cells keep
    their Python values (object columns: a whole number stays whole beside an empty cell);
    an empty or non-finite cell is the empty text, as in the CSV."""
    cols = columns or list(dict.fromkeys(k for r in rows for k in r))
    return pd.DataFrame([[_plain(r.get(c)) for c in cols] for r in rows], columns=cols, dtype=object)


def write_frame(path: Path, frame: pd.DataFrame) -> None:
    """A table's frame as a CSV with a header (the line ends of Python's csv module); a text
    a spreadsheet would run as a formula is written as text (:func:`~sizing.report.safe_text.csv_text`)."""
    safe = frame.map(lambda v: csv_text(v) if isinstance(v, str) else v)
    safe.columns = [csv_text(str(c)) for c in frame.columns]
    safe.to_csv(path, index=False, lineterminator="\r\n")


def write_csv(path: Path, rows: list[dict[str, Any]], columns: list[str] | None = None) -> None:
    """Rows as a CSV with a header (:func:`table_frame`)."""
    write_frame(path, table_frame(rows, columns))


def _plain(v: Any) -> Any:
    if isinstance(v, float) and not math.isfinite(v):
        return ""
    return "" if v is None else v


def _cell(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        if not math.isfinite(v):
            return ""
        return _number(v)
    return str(v)


def _inline(text: str) -> str:
    """One paragraph's Markdown as inline HTML (no enclosing block)."""
    return _MD.renderInline(text)
