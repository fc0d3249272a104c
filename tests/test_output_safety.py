"""No output runs its input: catalog text that starts like a formula or holds markup is text in
every file of the report."""

from __future__ import annotations

import csv
import html

import pytest

from sizing.report.safe_text import csv_text, markdown_prose, starts_formula

LEADS = ["=cmd|' /C calc'!A0", "+1+cmd|' /C calc'!A0", "-2+cmd", "@SUM(1+1)*cmd", "<script>alert(1)</script>"]


@pytest.mark.unit
def test_formula_leads_are_neutralised_and_numbers_are_not():
    for text in ["=1+1", "+A1", "-A1", "@x", "\t=1", "\r=1", "-", "+-1"]:
        assert starts_formula(text) and csv_text(text) == "'" + text
    for text in ["-3.5", "+2", "1e-3", "-.5e+3", "plain", "", "'=already"]:
        assert not starts_formula(text) and csv_text(text) == text
    # code spans keep their characters; markup outside them is escaped
    assert markdown_prose("a <b> and `x < y`") == "a &lt;b> and `x < y`"


@pytest.mark.unit
def test_a_report_from_an_injection_catalog_has_no_formula_cell_and_no_markup(cli, tmp_path, data_copy):
    from openpyxl import load_workbook

    for p in (data_copy / "scenarios").glob("*.toml"):
        if p.name != "lps-constellation.toml":  # the cheapest study; Table 1 comes from the catalog
            p.unlink()
    path = data_copy / "components.csv"
    with path.open(newline="") as f:
        rows = list(csv.DictReader(f))
    names = []
    for i, r in enumerate(rows):
        r["name"] = f"{LEADS[i % len(LEADS)]} n{i}"
        r["source"] = f"{LEADS[(i + 1) % len(LEADS)]} s{i}"
        names.append(r["name"])
    with path.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    out = tmp_path / "reports"
    code, _, err = cli("report", "--out", out, "--catalog", data_copy, "--no-cache")
    assert code == 0, err
    latest = out / "latest"

    wb = load_workbook(latest / "report.xlsx")
    cells = [c for ws in wb for row in ws.iter_rows() for c in row if c.value is not None]
    assert not [c.coordinate for c in cells if c.data_type == "f"]
    texts = {c.value for c in cells if isinstance(c.value, str)}
    shown = [n for n in names if n in texts]
    assert len(shown) >= len(LEADS), "the injected names are not in the workbook as text"
    assert all(c.quotePrefix for c in cells if isinstance(c.value, str) and starts_formula(c.value))

    values = set()
    for table in (latest / "tables").glob("*.csv"):
        with table.open(newline="") as f:
            values |= {v for row in csv.reader(f) for v in row}
    assert not [v for v in values if starts_formula(v)]
    assert {f"'{n}" if starts_formula(n) else n for n in shown} <= values

    page = (latest / "index.html").read_text()
    md = (latest / "index.md").read_text()
    assert "<script>" not in page and "<script>" not in md
    for n in shown:
        assert html.escape(n, quote=False).replace("|", "\\|") in md  # a table cell
        assert html.escape(n) in page or html.escape(n, quote=False) in page


@pytest.mark.unit
def test_a_failure_inside_a_study_is_an_error_with_its_reason_and_exit_1(cli, monkeypatch):
    """Whatever fails inside a solve (here the spiral model itself, made to divide by zero) is
    a study result with status ``error`` whose reason says what and where; the command
    exits 1 with that reason on one line and no traceback."""
    from sizing.studies import escape

    def broken(*args, **kwargs):
        return 1 / 0

    monkeypatch.setattr(escape, "spiral", broken)
    code, out, err = cli("solve", "escape-spiral-20w")
    assert code == 1 and "Traceback" not in out + err
    (reason,) = [line for line in out.splitlines() if "reason:" in line]
    assert "internal failure: ZeroDivisionError: division by zero (at sizing/studies/" in reason
