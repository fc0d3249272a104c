"""Total ionizing dose: the vectorized IRBEM call, SHIELDOSE-2 folding, and the ordering
of the escape approaches."""

from __future__ import annotations

import numpy as np
import pytest

from formulations.core import constants as K
from formulations.core.radiation import (
    DEPTH_GRID_MIL,
    ENERGY_E_MEV,
    ENERGY_P_MEV,
    OrbitSpan,
    dose_depth,
    mission_dose,
    sample_positions,
    spans_from_schedule,
    trapped_flux,
)


@pytest.mark.unit
def test_vector_flux_call_matches_single_point_api():
    import spacepy.coordinates as spc
    import spacepy.irbempy as ib
    import spacepy.time as spt

    re = 6371.2e3
    x = np.array([[1.2 * re, 0, 0.3 * re], [3.0 * re, 0.5 * re, 0.0], [1.5 * re, -0.2 * re, 0.4 * re]])
    fe = trapped_flux(x, np.zeros(3), "2015-03-20", "e", "max")
    fp = trapped_flux(x, np.zeros(3), "2015-03-20", "p", "min")
    from formulations.core.radiation import _gmst

    th = _gmst("2015-03-20", 0.0)
    for k in range(3):
        g = (
            np.array(
                [np.cos(th) * x[k, 0] + np.sin(th) * x[k, 1], -np.sin(th) * x[k, 0] + np.cos(th) * x[k, 1], x[k, 2]]
            )
            / re
        )
        c = spc.Coords([g], "GEO", "car", use_irbem=True)
        c.ticks = spt.Ticktock(["2015-03-20T00:00:00"], "ISO")
        for j in (5, 12):
            ref_e = ib.get_AEP8(float(ENERGY_E_MEV[j]), c, model="max", fluxtype="diff", particles="e")
            ref_p = ib.get_AEP8(float(ENERGY_P_MEV[j]), c, model="min", fluxtype="diff", particles="p")
            assert fe[k, j] == pytest.approx(np.nan_to_num(ref_e), rel=1e-9)
            assert fp[k, j] == pytest.approx(np.nan_to_num(ref_p), rel=1e-9)


@pytest.mark.unit
def test_time_weights_sum_to_the_flight_time():
    spans = [OrbitSpan(0.0, 7e6, 7e6, 1000.0), OrbitSpan(1000.0, 7e6, 4e7, 5e4)]
    x, t, w = sample_positions(spans, np.radians(60), 0.3, per_orbit=32)
    assert w.sum() == pytest.approx(51000.0)
    r = np.linalg.norm(x, axis=1)
    assert r[:32] == pytest.approx(np.full(32, 7e6))
    assert r[32:].min() >= 7e6 * (1 - 1e-9) and r[32:].max() <= 4e7 * (1 + 1e-9)
    # Samples are dense near perigee, but their time weights put most of the time far out.
    # Uniform in eccentric anomaly: half the samples inside r < a, but less than half the time
    # (Kepler: the craft is fast there), so the brief perigee passage is densely sampled.
    a = 0.5 * (7e6 + 4e7)
    assert np.mean(r[32:] < a) == 0.5
    assert w[32:][r[32:] < a].sum() < 0.3 * w[32:].sum()
    sp = spans_from_schedule(np.arange(10) * 100.0, np.full(10, 7e6), np.full(10, 7e6), np.full(10, 100.0), 550.0, 4)
    assert sum(s.duration for s in sp) == pytest.approx(550.0)


@pytest.mark.unit
def test_shieldose_interpolation_matches_the_grid():
    fe = 1e10 * np.exp(-ENERGY_E_MEV / 0.5)
    fp = 1e8 * np.exp(-ENERGY_P_MEV / 30.0)
    on_grid = dose_depth(fe, fp, DEPTH_GRID_MIL[[5, 20, 30]])
    between = dose_depth(fe, fp, [np.sqrt(DEPTH_GRID_MIL[20] * DEPTH_GRID_MIL[21])])
    assert DEPTH_GRID_MIL[[5, 20, 30]] == pytest.approx(on_grid["depth_mil"])
    assert np.all(np.diff(on_grid["total"]) < 0)  # more shielding, less dose
    # Electrons are stopped by the shield, protons penetrate: electron dose falls faster.
    e, p = on_grid["electron"], on_grid["proton"]
    assert p.min() > 0 and e[0] / e[-1] > 10 * (p[0] / p[-1])
    d20, d21 = dose_depth(fe, fp, DEPTH_GRID_MIL[[20, 21]])["total"]
    assert d21 < between["total"][0] < d20


@pytest.mark.unit
def test_geostationary_year_is_in_the_known_range():
    """GEO behind ~6 mm of Al: of order 1 krad/yr (trapped electrons), AE8 max."""
    r = K.R_EARTH + 35786e3
    spans = [OrbitSpan(k * K.YEAR / 48, r, r, K.YEAR / 48) for k in range(48)]
    d = mission_dose(spans, 0.0, 0.0, "2015-03-20", [232.5])
    assert 0.3e3 < d["total"][0] < 5e3
    assert d["proton"][0] < 0.01 * d["total"][0]


@pytest.mark.solver
def test_perigee_approach_has_the_lowest_dose(catalog):
    from tests.test_escape import run

    doses = {
        n: run(catalog, n)[1].summary["dose_krad"]
        for n in ("escape-spiral-10w", "escape-spiral-25w-sso", "escape-perigee-28cells")
    }
    assert doses["escape-perigee-28cells"] < doses["escape-spiral-25w-sso"] < doses["escape-spiral-10w"]
