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


@pytest.mark.unit
def test_a_wide_table_scrolls_in_its_box_and_the_browser_check_sees_one_that_does_not(tmp_path):
    from tests import browser

    if not browser.chromium():
        pytest.skip("no chromium on this machine (apt-get install chromium)")
    doc = Document("t")
    doc.table("wide", "Wide", [{f"column_{k}": 1.2345e6 * k for k in range(40)}])
    (tmp_path / "index.html").write_text(doc.html())
    seen = browser.check_in_browser(tmp_path, width=800)
    assert seen["overflow_px"] <= 0 and not seen["bad_anchors"], seen
    bare = doc.html().replace('<div class="scroll">', "<div>")
    (tmp_path / "index.html").write_text(bare)
    assert browser.check_in_browser(tmp_path, width=800)["overflow_px"] > 100
