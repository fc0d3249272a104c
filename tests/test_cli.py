"""The sizing command end to end on the shipped scenarios, and its exit codes."""

from __future__ import annotations

import csv
import json
import struct
from html.parser import HTMLParser
from pathlib import Path

import pytest

from sizing.baselines import STATUSES
from tests import browser
from tests.conftest import DATA

PNG = b"\x89PNG\r\n\x1a\n"


@pytest.mark.unit
def test_solve_json_document(cli):
    from tests.conftest import study_cache

    # through the session's study cache: the study is solved once in the session
    code, out, err = cli("solve", "escape-spiral-25w-sso", "--format", "json", "--cache", study_cache().folder)
    assert "escape-spiral-25w-sso: " in err and "(key " in err
    doc = json.loads(out)
    assert code == 0
    assert set(doc) >= {"scenario", "status", "summary", "schedule"}
    assert doc["status"] == "optimal"
    s = doc["summary"]
    assert set(s) >= {"escape_days", "orbits", "propellant_kg", "m0_kg", "mf_kg", "dose_krad"}
    sched = doc["schedule"]
    keys = ["orbit", "t_s", "power_W", "duration_s", "r_p_m", "r_a_m", "mass_kg", "battery_J", "eclipse_s", "sun_s"]
    assert set(sched) == set(keys)
    n = len(sched["orbit"])
    assert all(len(sched[k]) == n for k in keys)
    assert sched["orbit"][0] == 0 and sched["power_W"][0] == 0 and sched["mass_kg"][0] == s["m0_kg"]
    assert n - 1 == int(s["orbits"])


@pytest.mark.unit
def test_infeasible_design_is_an_answer(cli):
    from tests.conftest import study_cache

    code, out, _ = cli("solve", "escape-spiral-10w", "--format", "json", "--cache", study_cache().folder)
    doc = json.loads(out)
    assert code == 0 and doc["status"] == "infeasible"
    (b,) = doc["binding"]
    assert b["constraint"] == "battery depth of discharge (Eq. 10)"
    assert b["used"] > b["limit"] and "orbit" in b["where"]
    assert "exceeds" in doc["message"]


@pytest.mark.unit
def test_unknown_scenario_exit_2(cli):
    code, _, err = cli("solve", "nope")
    assert code == 2 and "nope: no such scenario" in err


@pytest.mark.unit
@pytest.mark.parametrize(
    "args, expected",
    [
        (("--workers", "0"), "--workers: expected at least 1, got 0"),
        (("--all", "--scenario", "lps-chain"), "--all: --all and --scenario"),
    ],
)
def test_bad_report_options_exit_2_before_solving(cli, tmp_path, args, expected):
    code, _, err = cli("report", "--out", tmp_path / "r", *args)
    assert code == 2 and expected in err and "nothing was solved" in err
    assert not (tmp_path / "r").exists()


@pytest.mark.solver
def test_doctor_command(cli):
    code, out, _ = cli("doctor", "--format", "json")
    rep = json.loads(out)
    assert code == 0 and rep["ok"] and rep["ipopt"]["linear_solver"] == "mumps"


class _Refs(HTMLParser):
    def __init__(self):
        super().__init__()
        self.imgs, self.links, self.anchors, self.ids = [], [], [], set()

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if "id" in a:
            self.ids.add(a["id"])
        if tag == "img":
            self.imgs.append(a["src"])
        if tag == "a":
            (self.anchors if a["href"].startswith("#") else self.links).append(a["href"])


def _png_ok(path: Path) -> bool:
    head = path.read_bytes()[:24]
    w, h = struct.unpack(">II", head[16:24])
    return head[:8] == PNG and w > 100 and h > 100


def _assert_workbook(latest: Path, results: dict) -> None:
    """report.xlsx holds every table of the report as a sheet, with the CSV's header and
    row count; the reconciliation's statuses are those of results.json, coloured by status."""
    from openpyxl import load_workbook

    from sizing.report.workbook import FILLS

    wb = load_workbook(latest / "report.xlsx")
    sheet_of = {row[1]: row[0] for row in wb["Contents"].iter_rows(min_row=2, values_only=True)}
    csvs = sorted((latest / "tables").glob("*.csv"))
    assert sorted(sheet_of) == [f"tables/{p.name}" for p in csvs]
    for path in csvs:
        rows = list(csv.reader(path.open()))
        sheet = wb[sheet_of[f"tables/{path.name}"]]
        assert [c.value for c in sheet[1]] == rows[0] and sheet.max_row == len(rows), path.name
    ws = wb["baselines"]
    head = [c.value for c in ws[1]]
    got = {r[head.index("id")].value: r for r in ws.iter_rows(min_row=2)}
    for b in results["baselines"]:
        row = got[b["id"]]
        assert row[head.index("status")].value == b["status"]
        assert row[0].fill.start_color.rgb.endswith(FILLS[b["status"]]), b["id"]
        if isinstance(b["model"], float):
            assert row[head.index("model")].value == pytest.approx(b["model"])


@pytest.mark.slow
def test_report_writes_a_complete_report(
    tmp_path, catalog, baseline_records, baseline_context, solved_results, monkeypatch
):
    """The whole default report, from the studies the session has solved and, for the others,
    the report's own pool of two workers (the `sizing report` command itself is exercised by
    the failed-study test). On the session's study cache, its reconciliation reuses what the
    session's checks computed (the dose variants) from the same results."""
    from sizing.report.build import build_report
    from tests.conftest import study_cache

    out = tmp_path / "reports"
    # a sweep written before the report run is part of it (the `sizing sweep` workflow)
    from sizing.sweep import load_sweep, run_sweep, write_sweep

    spec = tmp_path / "two-powers.toml"
    spec.write_text(
        'description = "two powers"\nbase = "escape-spiral-25w-sso"\n'
        '[[axis]]\nkey = "strategy.power_W"\nvalues = [20.0, 25.0]\n'
        '[[axis]]\nkey = "radiation.enabled"\nvalues = [false]\n'
    )
    write_sweep(run_sweep(load_sweep(spec, catalog, DATA), DATA, workers=1), out)
    # four samples per Monte Carlo: the section is whole, the statistics are tested apart
    outcome = build_report(
        out, DATA, solved=solved_results.so_far(), progress=lambda s: None, cache_dir=study_cache().folder, samples=4
    )
    assert outcome.ok, [r.message for r in outcome.results if r.status == "error"]
    latest = out / "latest"
    parser = _Refs()
    parser.feed((latest / "index.html").read_text())
    assert parser.imgs, "no figures"
    for src in parser.imgs:
        assert _png_ok(latest / src), src
    for href in parser.links:
        assert (latest / href).is_file() and (latest / href).stat().st_size > 0
    # the table of contents leads to every section
    assert len(parser.anchors) >= 5 and {a[1:] for a in parser.anchors} <= parser.ids
    # and in a browser (Debian's chromium, where it is installed): every figure shows, every
    # contents link has its target, nothing makes the page scroll sideways, and no table is
    # wider than the page (a table that scrolls in its box hides columns from a printed review)
    if browser.chromium():
        seen = browser.check_in_browser(latest)
        assert seen["images"] == len(parser.imgs) and not seen["broken"] and not seen["bad_anchors"], seen
        assert seen["overflow_px"] <= 0 and seen["scrolled_tables"] == 0, seen
    for csv_file in (latest / "tables").glob("*.csv"):
        assert len(csv_file.read_text().strip().splitlines()) >= 2, csv_file
    assert (latest / "index.md").read_text().count("![") == len(parser.imgs)
    manifest = json.loads((latest / "inputs" / "manifest.json").read_text())
    assert manifest["solvers"]["ipopt"] and len(manifest["inputs"]) >= 8
    # The reconciliation matches `sizing baselines` (whose records the session computed once;
    # test_baselines checks the command prints the same records).
    results = json.loads((latest / "results.json").read_text())
    statuses = [r.status for r in baseline_records.values()]
    assert results["counts"] == {s: statuses.count(s) for s in STATUSES}
    assert results["counts"]["not evaluated"] == 0  # the full report solves what the checks need
    assert {b["id"]: b["status"] for b in results["baselines"]} == {k: r.status for k, r in baseline_records.items()}
    _assert_workbook(latest, results)
    # the summary gives each kind's headline; the page shows reviewer units, the CSV keeps SI
    studies = {r["scenario"]: r for r in csv.DictReader((latest / "tables" / "studies.csv").open())}
    days = next(d for d in results["results"] if d["scenario"] == "escape-spiral-20w")["summary"]["escape_days"]
    assert studies["escape-spiral-20w"]["headline"].startswith(f"{days:.0f} d to escape")
    search = next(d for d in results["results"] if d["scenario"] == "lps-design-search")["summary"]
    assert studies["lps-design-search"]["headline"].startswith(f"found Walker {search['search_walker']} at ")
    page = (latest / "index.html").read_text()
    assert "<th>t_<wbr>days</th>" in page and "<th>t_<wbr>s</th>" not in page
    assert "t_s" in (latest / "tables" / "schedule-escape-spiral-20w.csv").read_text().splitlines()[0]
    # The LPS design search found a pattern meeting the usable-satellite requirement.
    docs = {d["scenario"]: d for d in results["results"]}
    search = docs["lps-design-search"]["summary"]
    assert docs["lps-design-search"]["status"] == "optimal" and search["search_min_usable"] >= 4
    _assert_search_design_verifies(search)
    _assert_fig13_shape(latest / "tables" / "fig13-battery-trade.csv")
    # The sizing designs are in the report as bills of materials that add up.
    for name in ("sizing-open-default", "sizing-3u-default", "sizing-3u-sso"):
        bom = list(csv.DictReader((latest / "tables" / f"bom-{name}.csv").open()))
        total = next(r for r in bom if r["item"] == "total")
        assert float(total["mev_kg"]) == pytest.approx(docs[name]["budgets"]["mass_kg"]["used"], rel=1e-6)
    # Margins and uncertainty: each default sizing's MEV against its limit, and its Monte Carlo
    allowance = {r["scenario"]: r for r in csv.DictReader((latest / "tables" / "sizing-mass-allowance.csv").open())}
    mc = {u["base"]: u for u in results["uncertainty"]}
    for name in ("sizing-open-default", "sizing-3u-default", "sizing-3u-sso"):
        m = docs[name]["budgets"]["mass_kg"]
        assert float(allowance[name]["mev_kg"]) == pytest.approx(m["used"]) and m["allowance"] > 0
        assert mc[name]["samples"] == 4 and len(mc[name]["rows"]) == 4
        assert mc[name]["statistics"]["flown"] + mc[name]["statistics"]["failed"] == 4
        for fig in ("cdf", "tornado"):
            assert _png_ok(latest / "figures" / f"uncertainty-{mc[name]['name']}-{fig}.png")
    assert _png_ok(latest / "figures" / "pareto-sizing-open-default.png")
    assert "figures/sweep-two-powers.png" in (latest / "index.html").read_text()
    assert (latest / "tables" / "sweep-two-powers.csv").read_text().count("\n") == 3
    # The stored verified transfers are in it, each re-propagated as stored (resolve_stored =
    # false), with the LPS chain on them; none is left to `--all`.
    md = (latest / "index.md").read_text()
    checked = {r["scenario"]: r for r in csv.DictReader((latest / "tables" / "seed002-table3-verification.csv").open())}
    for name in ("lunar-transfer-3kg", "lunar-transfer-3kg-paper-time", "lunar-transfer-6p5kg", "lunar-transfer-4p5kg"):
        assert docs[name]["status"] == "optimal" and docs[name]["summary"]["verified"], name
        assert float(checked[name]["correction_dv_ms"]) <= 1.0, name
    assert "not solved again in this run (`resolve_stored = false`)" in md
    chain = docs["lps-chain"]["summary"]
    assert chain["transfer_source"] == "lunar-transfer-6p5kg@6.5000kg@5000km, into each plane (spatial)"
    assert chain["arrival"] == "spatial" and "LPS arrival in each Walker plane" in md
    assert docs["lps-chain"]["status"] == "optimal" and docs["lps-chain"]["summary"]["min_usable"] >= 4
    assert "Not in this run" not in md
    dated = [p for p in out.iterdir() if p.name[0].isdigit()]
    assert len(dated) == 1 and (dated[0] / "index.html").read_text() == (latest / "index.html").read_text()
    assert not [p for p in out.iterdir() if p.name.startswith(".")]  # no temporary folders left


def _assert_fig13_shape(path):
    """Seed 000 Fig. 13 (3U, Li-ion, I2): the escape time falls steeply up to about 1 U of
    cells (25), then flattens: per cell, the fall below 1 U is over four times the fall above."""
    rows = [r for r in csv.DictReader(path.open()) if r["escape_days"]]
    for case in {r["case"] for r in rows}:
        pts = sorted((int(r["cells"]), float(r["escape_days"])) for r in rows if r["case"] == case)
        days = [d for _, d in pts]
        assert all(b < a for a, b in zip(days, days[1:])), case
        below = [(n, d) for n, d in pts if n <= 28]
        above = [(n, d) for n, d in pts if n >= 20]
        steep = (below[0][1] - below[-1][1]) / (below[-1][0] - below[0][0])
        flat = (above[0][1] - above[-1][1]) / (above[-1][0] - above[0][0])
        assert steep > 4 * flat, (case, steep, flat)


def _assert_search_design_verifies(search):
    """Recompute the coverage of the searched design on the scenario grid: >= 4 usable."""
    import dataclasses

    from formulations.core.walker import surface_grid
    from sizing.scenario import Constellation
    from sizing.studies.lps import coverage

    i, rest = search["search_walker"].split(":")
    T, P, F = (int(v) for v in rest.split("/"))
    design = dataclasses.replace(
        Constellation(),
        inclination_deg=float(i),
        satellites=T,
        planes=P,
        phasing=F,
        radius_km=search["search_radius_km"],
        tx_power_W=search["search_tx_power_W"],
    )
    lat, lon = surface_grid(design.grid_deg)
    assert coverage(design, lat, lon)["usable"].min() >= 4
    assert T < 24  # fewer satellites than the paper's pattern, which misses the requirement


@pytest.mark.slow
def test_failed_study_keeps_the_last_good_report(cli, tmp_path, data_copy):
    # Only the scenarios this test runs: baseline checks of absent studies report 'open'.
    keep = {"escape-spiral-25w-sso.toml", "escape-perigee-28cells.toml"}
    for p in (data_copy / "scenarios").glob("*.toml"):
        if p.name not in keep:
            p.unlink()
    from tests.conftest import study_cache

    out = tmp_path / "reports"
    cache = study_cache().folder  # the session's: the unchanged study is solved once in the session
    code, _, _ = cli(
        "report", "--out", out, "--catalog", data_copy, "--scenario", "escape-spiral-25w-sso", "--cache", cache
    )
    assert code == 0
    good = (out / "latest" / "index.html").read_text()
    first = (out / "latest").resolve()
    assert (out / "latest").is_symlink() and first.parent == out.resolve()
    # A run killed mid-write left its temporary folder and link (dead PIDs): the next run
    # removes them; one of a live process (a concurrent run) stays.
    import os

    dead = 2**22 + 12345  # above the largest pid Linux can give: no such process
    (out / f".tmp-report-{dead}-abcd1234").mkdir()
    os.symlink(first.name, out / f".tmp-latest-{dead}")
    (out / f".tmp-report-{os.getpid()}-live0000").mkdir()
    # A real solver failure: IPOPT stopped after one iteration on the perigee NLP.
    base = (data_copy / "scenarios" / "escape-perigee-28cells.toml").read_text()
    (data_copy / "scenarios" / "escape-perigee-28cells.toml").unlink()
    (data_copy / "scenarios" / "one-iteration.toml").write_text(base + "\n[solver]\nmax_iter = 1\n")
    code, _, err = cli(
        "report",
        "--out",
        out,
        "--catalog",
        data_copy,
        "--scenario",
        "escape-spiral-25w-sso",
        "--scenario",
        "one-iteration",
        "--cache",
        cache,
    )
    assert code == 1 and "one-iteration" in err and "maxIterations" in err
    assert (out / "latest" / "index.html").read_text() == good and (out / "latest").resolve() == first
    assert sorted(p.name for p in out.iterdir() if p.name.startswith(".")) == [f".tmp-report-{os.getpid()}-live0000"]
    # the study that did not change came from the study cache
    assert any("escape-spiral-25w-sso: " in line and ", cached (key " in line for line in err.splitlines()), err
    failed_run = sorted(p for p in out.iterdir() if p.name[0].isdigit())[-1]
    text = (failed_run / "index.md").read_text()
    assert "one-iteration" in text and "| error |" in text and "maxIterations" in text


@pytest.mark.unit
def test_bad_input_writes_nothing(cli, tmp_path, data_copy):
    (data_copy / "thrusters.csv").write_text("")
    out = tmp_path / "reports"
    code, _, err = cli("report", "--out", out, "--catalog", data_copy)
    assert code == 2 and "thrusters.csv: empty file" in err
    assert not out.exists()


@pytest.mark.unit
def test_unwritable_output_is_an_input_error_before_solving(cli, tmp_path):
    """`--out` naming a file, or a folder that cannot be written, is exit 2 at once, naming
    it: nothing is solved first."""
    import os
    import time

    target = tmp_path / "a-file"
    target.write_text("not a folder")
    t0 = time.perf_counter()
    code, _, err = cli("report", "--out", target, "--scenario", "escape-spiral-10w")
    assert code == 2 and f"{target}: --out: expected a folder this run can write to: it is a file" in err
    assert time.perf_counter() - t0 < 30 and "Traceback" not in err
    locked = tmp_path / "locked"
    locked.mkdir()
    os.chmod(locked, 0o500)
    try:
        if not os.access(locked, os.W_OK):  # root writes through a mode of 0o500
            code, _, err = cli("report", "--out", locked / "reports", "--scenario", "escape-spiral-10w")
            assert code == 2 and "expected a folder this run can write to: permission denied" in err
    finally:
        os.chmod(locked, 0o700)


@pytest.mark.unit
def test_a_full_disk_is_a_message_not_a_traceback():
    """`sizing scenarios --format json > /dev/full`: exit 1 and one line on what could not be
    written, in a real process, since the failure is at the file descriptor."""
    import subprocess
    import sys

    if not Path("/dev/full").exists():
        pytest.skip("no /dev/full on this system")
    with open("/dev/full", "w") as full:
        proc = subprocess.run(
            [sys.executable, "-m", "sizing.cli", "scenarios", "--format", "json"],
            stdout=full,
            stderr=subprocess.PIPE,
            text=True,
            cwd=DATA.parent,
            timeout=120,
        )
    assert proc.returncode == 1 and "Traceback" not in proc.stderr
    assert "cannot write standard output: No space left on device" in proc.stderr
