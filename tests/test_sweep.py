"""Sensitivity sweeps: validation, executors that agree, failed points recorded,
the `sizing sweep` command and the report section."""

from __future__ import annotations

import json

import pytest

from tests.conftest import DATA

SMALL = """description = "two powers, two betas"
base = "escape-spiral-10w"
metrics = ["escape_days", "propellant_kg"]

[[axis]]
key = "strategy.power_W"
values = [10.0, 20.0]

[[axis]]
key = "orbit.beta_deg"
values = [0.0, 90.0]

[[axis]]
key = "radiation.enabled"
values = [false]
"""


def _spec(tmp_path, catalog, text=SMALL, name="small"):
    from sizing.sweep import load_sweep

    p = tmp_path / f"{name}.toml"
    p.write_text(text)
    return load_sweep(p, catalog, DATA)


@pytest.mark.unit
def test_bad_sweep_names_file_line_and_key(tmp_path, catalog):
    from sizing.errors import InputError

    bad = SMALL.replace("values = [10.0, 20.0]", 'values = [10.0, "twenty"]').replace(
        'key = "orbit.beta_deg"', 'key = "orbit.betta"'
    )
    with pytest.raises(InputError) as exc:
        _spec(tmp_path, catalog, bad, "bad")
    text = [str(i) for i in exc.value.issues]
    assert any("bad.toml:7: axis 1.values (strategy.power_W): expected a number (W), got 'twenty'" in t for t in text)
    assert any("bad.toml:10: axis 2.key: expected a scenario key" in t for t in text)
    with pytest.raises(InputError, match="base: expected a scenario"):
        _spec(tmp_path, catalog, SMALL.replace("escape-spiral-10w", "nope"), "nobase")


@pytest.mark.unit
def test_points_are_the_product_of_the_axes_in_order(tmp_path, catalog):
    spec = _spec(tmp_path, catalog)
    pts = spec.points()
    assert [(p["strategy.power_W"], p["orbit.beta_deg"]) for p in pts] == [(10, 0), (10, 90), (20, 0), (20, 90)]


@pytest.mark.solver
def test_serial_process_pool_and_dask_give_identical_rows(tmp_path, catalog, dask_cluster):
    """The same points on one process, a local pool of 2 and a Dask LocalCluster of 2
    workers: identical rows (only the per-point wall time differs), in point order."""
    from sizing.sweep import run_sweep

    # two points (beta 90 at 10 and 20 W), each solved on three executors
    spec = _spec(tmp_path, catalog, SMALL.replace("values = [0.0, 90.0]", "values = [90.0]"), "two")

    def strip(res):
        return [{k: v for k, v in r.items() if k != "wall_s"} for r in res.rows]

    serial = run_sweep(spec, DATA, workers=1)
    pool = run_sweep(spec, DATA, workers=2)
    dask = run_sweep(spec, DATA, scheduler=dask_cluster)
    assert strip(serial) == strip(pool) == strip(dask)
    assert dask.executor.startswith("dask tcp://") and pool.executor == "process pool (2)"
    rows = strip(serial)
    # physics the sweep must show: at beta 90 (no eclipse) twice the power halves the time
    t = {(r["strategy.power_W"], r["orbit.beta_deg"]): r["escape_days"] for r in rows}
    assert t[(10.0, 90.0)] / t[(20.0, 90.0)] == pytest.approx(2.0, rel=1e-9)
    assert {r["status"] for r in rows} <= {"optimal", "infeasible"}


@pytest.mark.solver
def test_a_failing_point_is_recorded_and_the_sweep_goes_on(tmp_path, catalog):
    """ECRA ONERA has no I2 performance row: that point's study cannot be assembled. It is a
    row with status error and the reason; the CAT point still solves."""
    from sizing.sweep import run_sweep

    text = SMALL.replace(
        'key = "strategy.power_W"\nvalues = [10.0, 20.0]', 'key = "vehicle.thruster"\nvalues = ["CAT", "ECRA ONERA"]'
    ).replace("values = [0.0, 90.0]", "values = [90.0]")
    res = run_sweep(_spec(tmp_path, catalog, text, "fails"), DATA, workers=1)
    by = {r["vehicle.thruster"]: r for r in res.rows}
    assert by["CAT"]["status"] == "optimal" and by["CAT"]["escape_days"] > 0
    assert by["ECRA ONERA"]["status"] == "error" and "I2" in by["ECRA ONERA"]["message"]
    frame = res.frame  # the same rows as a DataFrame, in point order
    assert list(frame["vehicle.thruster"]) == [r["vehicle.thruster"] for r in res.rows]
    assert list(frame["status"]) == [r["status"] for r in res.rows]


@pytest.mark.solver
def test_sweep_command_writes_its_folder(cli, tmp_path):
    """`sizing sweep` prints the rows and writes sweep.json, table.csv and figure.png under
    <out>/sweeps/<name>/ (the report test checks that the report then shows them)."""
    spec = tmp_path / "small.toml"
    spec.write_text(SMALL)
    out = tmp_path / "reports"
    code, stdout, err = cli("sweep", spec, "--out", out, "--workers", "1", "--format", "json")
    assert code == 0, err
    doc = json.loads(stdout)
    assert len(doc["rows"]) == 4 and doc["executor"] == "serial" and "[4/4]" in err
    folder = out / "sweeps" / "small"
    assert json.loads((folder / "sweep.json").read_text())["rows"] == doc["rows"]
    assert (folder / "figure.png").read_bytes()[:4] == b"\x89PNG"
    assert (folder / "table.csv").read_text().count("\n") == 5
