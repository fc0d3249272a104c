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


@pytest.mark.unit
def test_seed002_table3_and_its_verification_wrap_their_heads_and_fit_the_page(tmp_path, catalog):
    """Seed 002's Table 3 analogue and its verification table have columns named like
    ``max_position_jump_km``: their heads break after an underscore, so that at 1000 px
    neither scrolls in its box; with the heads unbroken both would."""
    from sizing.report.sections import lunar as sections_lunar
    from sizing.results import StudyResult
    from tests import browser

    if not browser.chromium():
        pytest.skip("no chromium on this machine (apt-get install chromium)")
    summary = {
        "m0_kg": 6.5,
        "fixed_time": True,
        "dv0_kms": 1.213,
        "transfer_days": 156.0,
        "mf_m0": 0.937468,
        "propellant_kg": 0.4063,
        "thrust_dv_ms": 633.2,
        "thrust_dv_bound_ms": 493.5,
        "mesh_segments": 11120,
        "mesh_passes": 7,
        "max_position_jump_km": 0.002512,
        "max_velocity_jump_ms": 3.2e-5,
        "correction_dv_ms": 0.03118,
        "mf_m0_change_last_refinement": 1.2e-5,
        "nlp_iterations": 2934,
    }
    res = [StudyResult("lunar-transfer-6p5kg-paper-time", "lunar", "optimal", summary)]
    doc = Document("t")
    doc.table("t3", "Table 3", sections_lunar._table3_lunar(catalog, res))
    doc.table("t3v", "Verification", sections_lunar._table3_verification(res))
    assert doc.items[0].rows[0]["paper_mf_m0"] == float(catalog.baselines["lun.t3_65kg_mf_m0"].value)
    (tmp_path / "index.html").write_text(doc.html())
    assert browser.check_in_browser(tmp_path, width=1000)["scrolled_tables"] == 0
    (tmp_path / "index.html").write_text(doc.html().replace("<wbr>", ""))
    assert browser.check_in_browser(tmp_path, width=1000)["scrolled_tables"] == 2


@pytest.mark.unit
def test_a_table_shows_its_chosen_columns_on_the_page_and_keeps_them_all_in_the_csv(tmp_path):
    rows = [{"a_days": 1.0, "b": "x", "c_kg": 2.5, "d": 7}]
    doc = Document("t")
    doc.table("t", "T", rows, shown_columns=["c_kg", "a_days"])
    doc.write(tmp_path)
    page = doc.html()
    assert "<th>c_<wbr>kg</th><th>a_<wbr>days</th></tr>" in page and "<th>b</th>" not in page
    assert "2 of its 4 columns; all are in the CSV." in page and "2 of its 4 columns" in doc.markdown()
    assert (tmp_path / "tables" / "t.csv").read_text().splitlines()[0] == "a_days,b,c_kg,d"
    with pytest.raises(ValueError, match=r"has no columns \['e'\]"):
        doc.table("u", "U", rows, shown_columns=["a_days", "e"])


@pytest.mark.unit
def test_a_table_heads_its_columns_in_words_on_the_page_and_keeps_the_names_in_the_csv(tmp_path):
    rows = [{"plane_change_left_ms": 83.45, "plane": 1}]
    doc = Document("t")
    doc.table("t", "T", rows, labels={"plane_change_left_ms": "plane change left (m/s)"})
    doc.write(tmp_path)
    assert "<th>plane change left (m/s)</th><th>plane</th>" in doc.html()
    assert "| plane change left (m/s) | plane |" in doc.markdown()
    assert (tmp_path / "tables" / "t.csv").read_text().splitlines()[0] == "plane_change_left_ms,plane"
    with pytest.raises(ValueError, match=r"has no columns \['e'\] to label"):
        doc.table("u", "U", rows, labels={"e": "E"})


@pytest.mark.unit
def test_the_page_shows_large_numbers_whole_with_separators():
    """A reviewer reads 10,140 km, not 1.014e+04; four significant digits below 10,000 (and
    for small numbers); powers of ten only from a billion."""
    from sizing.report.document import _number, _shown_value

    assert [_number(v) for v in (35.754, 6878.0, 9999.5, 10140.4, 121700.0, 0.00015)] == [
        "35.75",
        "6878",
        "10,000",
        "10,140",
        "121,700",
        "0.00015",
    ]
    assert _number(3.2e9) == "3.2000e+09"
    assert _shown_value("r_p_m", 1.01404e7) == "10,140"  # m -> km on the page


@pytest.mark.unit
def test_a_binding_energy_reads_in_watt_hours_and_stays_in_joules_in_json():
    """Battery energies are rated in W h: the text a study writes says so, the JSON keeps SI."""
    from sizing.results import Binding

    b = Binding("battery depth of discharge (Eq. 10)", 249444.9, 90000.0, "J", "from orbit 513")
    assert b.describe() == "battery depth of discharge (Eq. 10): 69.29 W h exceeds 25 W h (from orbit 513)"
    assert b.to_json()["unit"] == "J" and b.to_json()["used"] == 249444.9
    assert Binding("mass", 7.2, 6.0, "kg").describe() == "mass: 7.2 kg exceeds 6 kg"


@pytest.mark.unit
def test_mass_ratios_show_the_digits_a_mesh_refinement_moves():
    doc = Document("t")
    doc.table(
        "p", "P", [{"pass": 1, "mf_m0": 0.949880691}, {"pass": 2, "mf_m0": 0.949896960}, {"pass": 3, "mf_m0": None}]
    )
    page = doc.html()
    assert "<td>0.949881</td>" in page and "<td>0.949897</td>" in page and "0.9499<" not in page
