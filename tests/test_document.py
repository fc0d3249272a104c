"""The report document: Markdown text through markdown-it-py, raw HTML escaped."""

from __future__ import annotations

import pytest

from sizing.report.document import Document


@pytest.mark.unit
def test_report_text_renders_lists_links_code_and_escapes_raw_html():
    doc = Document("t")
    doc.text("Findings:\n\n- one with [the CSV](tables/a.csv) and `code`\n- **two** <script>x</script>")
    doc.table("a", "A", [{"v": 1.0}], note="see `sizing report --all` & m < 1")
    page = doc.html()
    assert "<ul>" in page and page.count("<li>") == 2 and '<a href="tables/a.csv">the CSV</a>' in page
    assert "<code>code</code>" in page and "<strong>two</strong>" in page
    assert "<script>" not in page and "&lt;script&gt;" in page
    assert '<p class="note"><code>sizing report --all</code> &amp; m &lt; 1</p>' in page.replace("see ", "")
