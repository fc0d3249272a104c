"""Text from catalogs, scenarios and file names, made safe for each output format.

A spreadsheet program reads a cell that starts with ``=``, ``+``, ``-`` or ``@`` (or a tab or
carriage return before one) as a formula and runs it when the file is opened: a component
named ``=cmd|' /C calc'!A0`` in a shared catalog would run on a reviewer's machine. The
CSV tables prefix such text with an apostrophe, the neutralisation spreadsheet programs
respect (OWASP, "CSV Injection"); ``report.xlsx`` stores it as a text cell with Excel's
quote prefix, so its value stays exactly as written. Markdown escapes HTML markup, as the
HTML page does.
"""

from __future__ import annotations

import html
import re

FORMULA_LEADS = ("=", "+", "-", "@", "\t", "\r")
"""First characters that make a spreadsheet read a cell as a formula."""

_NUMBER = re.compile(r"[+-]?(\d+(\.\d*)?|\.\d+)([eE][+-]?\d+)?")


def starts_formula(text: str) -> bool:
    """Whether a spreadsheet would read ``text`` as a formula: it starts with one of
    :data:`FORMULA_LEADS` and is not a plain signed number (``-3.5`` is a number, harmless)."""
    return text[:1] in FORMULA_LEADS and _NUMBER.fullmatch(text) is None


def csv_text(text: str) -> str:
    """``text`` as a CSV cell a spreadsheet shows as text: an apostrophe before a formula lead."""
    return "'" + text if starts_formula(text) else text


_CODE_SPAN = re.compile(r"(`+)(.+?)\1", re.S)


def markdown_text(text: str) -> str:
    """``text`` for a Markdown page: ``&``, ``<`` and ``>`` as entities, so that no renderer
    passes markup through; CommonMark shows the entities as the characters."""
    return html.escape(text, quote=False)


def markdown_prose(markdown: str) -> str:
    """The report's own Markdown with any markup outside code spans escaped (a catalog name
    inside a sentence); code spans are kept, since entities there would show literally."""
    out, last = [], 0
    for m in _CODE_SPAN.finditer(markdown):
        out += [_escape_tags(markdown[last : m.start()]), m.group(0)]
        last = m.end()
    out.append(_escape_tags(markdown[last:]))
    return "".join(out)


def _escape_tags(text: str) -> str:
    return text.replace("<", "&lt;")
