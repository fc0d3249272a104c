"""Monte Carlo uncertainty: samples, statistics, executors, input errors."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from formulations.core import constants as K

SPIRAL = """description = "20 W spiral, CAT with iodine, no dose"
kind = "escape"

[orbit]
altitude_km = 500
eclipse = "beta"
beta_deg = 90

[vehicle]
use_growth_allowance = false
components = "cat-3u"
m0_kg = 5.0

[strategy]
kind = "constant"
power_W = 20

[radiation]
enabled = false
"""

ISP_ONLY = """base = "mc-spiral"
metrics = ["escape_days", "propellant_kg"]

[uncertainty]
samples = {samples}
seed = 7
requirement_days = 150

[[input]]
file = "thruster_propellants.csv"
row = ["CAT", "I2"]
column = "isp_s"
distribution = "normal"
sd = {sd}

[[input]]
key = "power.solar_W"
distribution = "uniform"
low = 30.0
high = 30.0
"""


def _spec(data_copy, samples: int, sd: float):
    from sizing.catalog import load_catalog
    from sizing.uncertainty import load_uncertainty

    (data_copy / "scenarios" / "mc-spiral.toml").write_text(SPIRAL)
    path = data_copy / "uncertainty" / "isp.toml"
    path.parent.mkdir(exist_ok=True)
    path.write_text(ISP_ONLY.format(samples=samples, sd=sd))
    return load_uncertainty(path, load_catalog(data_copy), data_copy)


def _closed_form_days(isp_s: np.ndarray, m0=5.0, delta=0.01e-6, p=20.0) -> np.ndarray:
    """t = m_p / (delta p), m_p = m0 (1 - exp(-dV / (g0 Isp))), dV of Eq. 1 (500 km to the SOI)."""
    r0, rf = K.R_EARTH + 500e3, 925_000e3
    dv = math.sqrt(K.MU_EARTH / r0) - math.sqrt(K.MU_EARTH / rf)
    return m0 * (1 - np.exp(-dv / (K.G0 * isp_s))) / (delta * p) / K.DAY


@pytest.mark.solver
def test_with_zero_spread_every_sample_is_the_deterministic_solve(data_copy):
    from sizing import studies
    from sizing.catalog import load_catalog
    from sizing.scenario import load_scenarios
    from sizing.uncertainty import run_uncertainty

    spec = _spec(data_copy, samples=5, sd=0.0)
    out = run_uncertainty(spec, data_copy, workers=1)
    cat = load_catalog(data_copy)
    (scn,) = load_scenarios(data_copy, cat, ["mc-spiral"])
    det = studies.run(scn, cat)  # the full study, with its re-propagation check
    assert det.sections["validation"] is not None
    assert len(out.rows) == 5
    for r in out.rows:
        assert r["status"] == det.status
        assert r["escape_days"] == det.summary["escape_days"] and r["propellant_kg"] == det.summary["propellant_kg"]
    st = out.to_json()["statistics"]
    assert st["metrics"]["escape_days"]["sd"] == 0.0 and st["failed"] == 0
    assert all(v["escape_days"] is None for v in st["ranks"].values())  # no spread, no rank


@pytest.mark.solver
def test_an_isp_spread_gives_the_closed_form_escape_times_and_their_mean(data_copy):
    """Per sample the spiral time is t = m_p / (delta p) at that sample's Isp; the sample
    mean is the expectation over the Isp distribution (Gauss-Hermite) to its sampling error."""
    from sizing.uncertainty import run_uncertainty

    spec = _spec(data_copy, samples=200, sd=100.0)
    doc = run_uncertainty(spec, data_copy, workers=1).to_json()
    label = "thruster_propellants.csv CAT / I2 isp_s"
    isp = np.array([r[label] for r in doc["rows"]])
    days = np.array([r["escape_days"] for r in doc["rows"]])
    assert days == pytest.approx(_closed_form_days(isp), rel=1e-9)
    x, w = np.polynomial.hermite_e.hermegauss(40)
    expected = float(np.sum(w * _closed_form_days(1010.0 + 100.0 * x)) / np.sqrt(2 * np.pi))
    st = doc["statistics"]["metrics"]["escape_days"]
    assert abs(st["mean"] - expected) < 3 * st["se_mean"]
    assert st["p10"] < st["p50"] < st["p90"]
    # a higher Isp needs less propellant, so escapes sooner: the rank correlation is -1
    assert doc["statistics"]["ranks"][label]["escape_days"] == pytest.approx(-1.0)
    meets = doc["statistics"]["meets_requirement"]
    assert meets["count"] == sum(d <= 150 for d in days) and meets["se"] == pytest.approx(
        math.sqrt(meets["p"] * (1 - meets["p"]) / 200)
    )


@pytest.mark.solver
def test_a_draw_outside_the_columns_range_is_a_failed_sample_that_is_counted(data_copy):
    from sizing.uncertainty import run_uncertainty

    spec = _spec(data_copy, samples=30, sd=1000.0)  # Isp ~ N(1010, 1000): some draws are <= 0
    doc = run_uncertainty(spec, data_copy, workers=1).to_json()
    bad = [r for r in doc["rows"] if r["status"] == "error"]
    assert bad and all("outside its range" in r["message"] for r in bad)
    assert doc["statistics"]["failed"] == len(bad) and doc["statistics"]["flown"] == 30 - len(bad)
    assert len(doc["rows"]) == 30


@pytest.mark.solver
def test_the_same_seed_gives_the_same_table_on_a_pool_and_on_dask(data_copy, dask_cluster):
    from sizing.uncertainty import run_uncertainty

    spec = _spec(data_copy, samples=12, sd=100.0)
    pool = run_uncertainty(spec, data_copy, workers=2)
    dask = run_uncertainty(spec, data_copy, scheduler=dask_cluster)

    def table(res):
        return [{k: v for k, v in r.items() if k != "wall_s"} for r in res.rows]

    assert pool.executor.startswith("process pool") and dask.executor.startswith("dask")
    assert table(pool) == table(dask)
    again = run_uncertainty(dataclasses.replace(spec, seed=8), data_copy, workers=1)
    assert table(again) != table(pool)


@pytest.mark.unit
def test_a_bad_uncertainty_file_names_the_file_line_and_key(data_copy, cli):
    _spec(data_copy, samples=5, sd=1.0)
    path = data_copy / "uncertainty" / "isp.toml"
    text = path.read_text().replace('column = "isp_s"', 'column = "isp"').replace("sd = 1.0", "sd = -1.0")
    path.write_text(text)
    code, out, err = cli("uncertainty", path, "--catalog", data_copy)
    assert code == 2
    assert f"{path}:" in err and "input 1.column" in err and "numeric column" in err
