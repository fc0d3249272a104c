"""The study cache (sizing/cache.py): keys, catalog tracing, storage, and reports from it."""

from __future__ import annotations

import json
import multiprocessing
import shutil
from pathlib import Path

import pytest

from tests.conftest import DATA, edit_csv


def _row_line(path: Path, first_cells: str) -> int:
    for i, line in enumerate(path.read_text().splitlines(), start=1):
        if line.startswith(first_cells + ","):
            return i
    raise AssertionError(f"{first_cells} not in {path}")


@pytest.mark.unit
def test_a_trace_records_the_columns_and_rows_a_study_reads(catalog):
    """A column read is that column; a method of a row is the whole row; listing a table is
    its set of rows; a membership test is that row's existence. A key changes only with
    a value that was read."""
    from sizing import cache as C

    t = C.Trace(catalog)
    cat = t.catalog
    assert cat.thrusters["CAT"].isp_s == catalog.thrusters["CAT"].isp_s
    cat.thrusters["ECRA ONERA"].power_range_W
    assert ("CAT", "I2") in cat.thruster_propellants
    names = list(cat.energy_storage)
    assert names == list(catalog.energy_storage)
    assert len(cat.vehicle("cat-3u")) == len(catalog.vehicle("cat-3u"))
    got = t.addresses()
    assert ["thrusters", "CAT", "isp_s"] in got
    assert ["thrusters", "ECRA ONERA", "*"] in got
    assert ["thruster_propellants", ["CAT", "I2"], "#exists"] in got
    assert ["energy_storage", None, "#rows"] in got and ["components", None, "#rows"] in got
    assert not any(a[:2] == ["thrusters", "CAT"] and a[2] == "mass_kg" for a in got)
    # a row kept in a result is the row itself once pickled
    import pickle

    assert type(pickle.loads(pickle.dumps(cat.thrusters["CAT"]))) is type(catalog.thrusters["CAT"])

    import dataclasses

    base = C.full_key("s", catalog, got)
    cat2 = dataclasses.replace(
        catalog, thrusters={**catalog.thrusters, "CAT": dataclasses.replace(catalog.thrusters["CAT"], mass_kg=9.0)}
    )
    assert C.full_key("s", cat2, got) == base  # a column not read
    cat3 = dataclasses.replace(
        catalog, thrusters={**catalog.thrusters, "CAT": dataclasses.replace(catalog.thrusters["CAT"], isp_s=999.0)}
    )
    assert C.full_key("s", cat3, got) != base  # a column read


def _inputs(upstream=None, scenario=None):
    from sizing.cache import Inputs

    return Inputs(scenario or {"a": 1}, "study", upstream or {}, "src", {"ipopt": "x"})


@pytest.mark.unit
def test_a_truncated_entry_is_a_miss_and_is_dropped(tmp_path, catalog):
    from sizing.cache import StudyCache
    from sizing.results import StudyResult

    cache = StudyCache(tmp_path / "c")
    big = StudyResult("s", "escape", "optimal", summary={"x": list(range(50000))})  # stored as a file
    cache.store(_inputs(), catalog, [["thrusters", "CAT", "isp_s"]], big, "s")
    assert cache.lookup(_inputs(), catalog).value.summary == big.summary
    files = [p for p in (tmp_path / "c").rglob("*.val")]
    assert files, "the large entry should be a file"
    data = files[0].read_bytes()
    files[0].write_bytes(data[: len(data) // 2])
    assert cache.lookup(_inputs(), catalog) is None
    assert cache.lookup(_inputs(), catalog) is None  # and it stays a miss, not an error


@pytest.mark.unit
def test_another_upstream_result_is_a_miss_that_explain_names(tmp_path, catalog):
    from sizing.cache import StudyCache, explain
    from sizing.results import StudyResult

    cache = StudyCache(tmp_path / "c")
    res = StudyResult("lps-x", "lps", "optimal")
    cache.store(_inputs({"lunar-a": "k1"}), catalog, [], res, "lps-x")
    assert cache.lookup(_inputs({"lunar-a": "k1"}), catalog) is not None
    assert cache.lookup(_inputs({"lunar-a": "k2"}), catalog) is None
    why = explain(cache, "lps-x", _inputs({"lunar-a": "k2"}), catalog)
    assert why["status"] == "solve" and why["reasons"] == ["lunar-a (which it starts from) has another result"]
    why = explain(cache, "lps-x", _inputs({"lunar-a": "k1"}, {"a": 2}), catalog)
    assert why["status"] == "solve" and "a: 1 -> 2" in why["reasons"][0]


def _writer(folder: str, worker: int, n: int) -> int:
    from sizing.cache import StudyCache
    from sizing.catalog import load_catalog
    from sizing.results import StudyResult

    cat = load_catalog(DATA)
    cache = StudyCache(folder)
    wrong = 0
    for i in range(n):
        inp = _inputs(scenario={"i": i})  # both processes write the same keys
        res = StudyResult(f"s{i}", "escape", "optimal", summary={"i": i, "pad": list(range(20000 * (i % 2)))})
        cache.store(inp, cat, [["thrusters", "CAT", "isp_s"]], res, f"s{i}")
        hit = cache.lookup(inp, cat)
        wrong += hit is None or hit.value.summary["i"] != i
    return wrong


@pytest.mark.unit
def test_two_processes_sharing_a_cache_do_not_corrupt_it(tmp_path, catalog):
    from sizing.cache import StudyCache

    folder = str(tmp_path / "shared")
    with multiprocessing.get_context("spawn").Pool(2) as pool:
        wrong = pool.starmap(_writer, [(folder, 0, 40), (folder, 1, 40)])
    assert wrong == [0, 0]
    cache = StudyCache(folder)
    for i in range(40):
        assert cache.lookup(_inputs(scenario={"i": i}), catalog).value.summary["i"] == i


def _explain(catalog_dir, names=None):
    from sizing.report.run import explain_report
    from tests.conftest import study_cache

    return {r["scenario"]: r for r in explain_report("unused", catalog_dir, names, cache_dir=study_cache().folder)}


@pytest.mark.slow
@pytest.mark.parametrize(
    "file, row, key, kinds",
    [
        ("thruster_propellants.csv", ("ECRA ONERA", "Xe"), ["ECRA ONERA", "Xe"], {"lps", "sizing"}),
        ("thrusters.csv", ("ECRA ONERA",), "ECRA ONERA", {"sizing"}),
    ],
)
def test_an_isp_edit_resolves_exactly_the_studies_that_read_it(tmp_path, solved_results, file, row, key, kinds):
    """Every default study solved through the session's cache: after an ECRA isp_s changes
    (the performance row the physics uses, or the thruster's nominal row), the studies whose
    recorded reads hold that cell are the ones to solve again (the LPS and sizing studies
    for the first), and every Earth-escape study is reused."""
    solved_results.every_default()
    before = _explain(DATA)
    assert {r["status"] for r in before.values()} == {"cached"}, {
        n: r["reasons"] for n, r in before.items() if r["status"] != "cached"
    }
    table = file.removesuffix(".csv")
    readers = {
        n
        for n, r in before.items()
        if any(a[0] == table and a[1] == key and a[2] in ("isp_s", "*") for a in r["addresses"])
    }
    data = tmp_path / "data"
    shutil.copytree(DATA, data)
    path = data / file
    edit_csv(path, _row_line(path, ",".join(row)), "isp_s", "1100")
    after = _explain(data)
    again = {n for n, r in after.items() if r["status"] == "solve"}
    assert again == readers
    assert {before[n]["kind"] for n in readers} >= kinds
    assert all(after[n]["status"] == "cached" for n, r in before.items() if r["kind"] == "escape")
    shown = f"{file} {' / '.join(row)}: "
    for n in readers:
        assert any(why.startswith(shown) and "1100.0" in why.split(" -> ")[-1] for why in after[n]["reasons"]), after[n]


@pytest.mark.slow
def test_a_comment_changes_nothing_and_a_value_changes_its_study(tmp_path, solved_results):
    solved_results["escape-spiral-10w"]
    data = tmp_path / "data"
    shutil.copytree(DATA, data)
    path = data / "scenarios" / "escape-spiral-10w.toml"
    text = path.read_text()
    path.write_text("# a reviewer's note\n" + text.replace("\n", "   \n", 3))
    assert _explain(data, ["escape-spiral-10w"])["escape-spiral-10w"]["status"] == "cached"
    path.write_text(text.replace("power_W = 10\n", "power_W = 11\n"))
    assert text != path.read_text()
    why = _explain(data, ["escape-spiral-10w"])["escape-spiral-10w"]
    assert why["status"] == "solve" and "strategy.power_W: 10.0 -> 11.0" in why["reasons"][0]


def _without_wall_times(doc):
    if isinstance(doc, dict):
        return {k: _without_wall_times(v) for k, v in doc.items() if k not in ("wall_s", "solve_s", "time_s")}
    if isinstance(doc, list):
        return [_without_wall_times(v) for v in doc]
    return doc


@pytest.mark.slow
def test_a_cached_report_equals_the_fresh_one(tmp_path, solved_results):
    """A report of two studies from the session's fresh solves (an LPS study and an
    Earth-escape one whose dose needs no variants), and the same report again
    from the cache alone: the same tables and results, each study marked cached."""
    from sizing.report.build import build_report
    from tests.conftest import study_cache

    names = ["lps-constellation", "escape-battery-85wh"]
    given = {n: solved_results[n] for n in names}
    lines: list[str] = []
    fresh = build_report(
        tmp_path / "a", DATA, names, solved=given, progress=lambda s: None, cache_dir=study_cache().folder
    )
    cached = build_report(tmp_path / "b", DATA, names, progress=lines.append, cache_dir=study_cache().folder, workers=1)
    assert [r.origin for r in cached.results] == ["cached"] * len(names)
    assert any("lps-constellation: infeasible, cached (key" in s for s in lines), lines
    a, b = (json.loads((o.folder / "results.json").read_text()) for o in (fresh, cached))
    assert _without_wall_times(a) == _without_wall_times(b)
    assert b["counts"]["not evaluated"] > 0  # what other studies inform is not solved behind the user's back
    for csv_file in (fresh.folder / "tables").glob("*.csv"):
        if csv_file.name != "studies.csv":  # it holds the wall times
            assert (cached.folder / "tables" / csv_file.name).read_text() == csv_file.read_text(), csv_file.name
    manifest = json.loads((cached.folder / "inputs" / "manifest.json").read_text())
    assert {s["scenario"]: s["origin"] for s in manifest["studies"]} == dict.fromkeys(names, "cached")


@pytest.mark.solver
def test_a_report_on_a_dask_cluster_equals_the_local_one(tmp_path, dask_cluster):
    """The same studies on a Dask LocalCluster of 2 workers and in this process (no cache)."""
    from sizing.report.build import build_report

    names = ["lps-constellation"]
    local = build_report(tmp_path / "a", DATA, names, progress=lambda s: None, workers=1, use_cache=False)
    dask = build_report(tmp_path / "b", DATA, names, progress=lambda s: None, use_cache=False, scheduler=dask_cluster)
    a, b = (json.loads((o.folder / "results.json").read_text()) for o in (local, dask))
    assert _without_wall_times(a) == _without_wall_times(b)
    assert a["results"][0]["status"] in ("optimal", "infeasible") and a["results"][0]["summary"]
