"""Lunar Positioning System: Walker geometry, coverage with the link budget, fuel,
lifetime and launch budgets (seed 002 Sec 4)."""

from __future__ import annotations

import numpy as np
import pytest

from formulations.core import constants as K
from formulations.core.maneuvers import lifetime_budget
from formulations.core.walker import Walker, slant_range, surface_grid, visibility
from tests.conftest import solved

@pytest.mark.unit
def test_walker_pattern_geometry():
    w = Walker(60, 24, 4, 1, 4000e3)
    x = w.positions([0.0, 1234.0])
    assert x.shape == (2, 24, 3)
    assert np.allclose(np.linalg.norm(x, axis=2), 4000e3)
    h = np.cross(x[0], x[1])  # orbit normals: inclination 60 deg for every satellite
    assert np.allclose(np.degrees(np.arccos(h[:, 2] / np.linalg.norm(h, axis=1))), 60.0)
    # Six per plane, equally spaced in the plane.
    plane0 = x[0][:6] / 4000e3
    cosines = np.clip(plane0 @ plane0.T, -1, 1)
    assert np.isclose(np.degrees(np.arccos(cosines[0, 1])), 60.0)
    with pytest.raises(ValueError):
        Walker(60, 25, 4, 1, 4000e3)


@pytest.mark.unit
def test_visibility_against_a_direct_elevation_count():
    w = Walker(60, 24, 4, 1, 4000e3)
    lat, lon = np.array([90.0, 0.0, -40.0]), np.array([0.0, 30.0, 200.0])
    counts = visibility(w, lat, lon, [0.0], 10.0)[0]
    sats = w.positions([0.0])[0]
    for k in range(3):
        la, lo = np.radians(lat[k]), np.radians(lon[k])
        up = np.array([np.cos(la) * np.cos(lo), np.cos(la) * np.sin(lo), np.sin(la)])
        el = [np.degrees(np.arcsin((s - K.R_MOON * up) @ up / np.linalg.norm(s - K.R_MOON * up))) for s in sats]
        assert counts[k] == sum(e >= 10 for e in el)


@pytest.mark.unit
def test_slant_range_limits_the_usable_satellites():
    assert slant_range(4000e3, 0.5 * np.pi) == pytest.approx(4000e3 - K.R_MOON)
    assert slant_range(4000e3, np.radians(10)) / 1e3 == pytest.approx(3313.9, abs=0.5)


@pytest.mark.unit
def test_lifetime_budget_conserves_propellant():
    out = lifetime_budget(5.6342, 1.1342, 1622.6, 60.7, 1000 * K.G0)
    used = out["plane_change_prop_kg"] + out["prop_after_plane_change_kg"]
    assert used == pytest.approx(1.1342)
    # Station keeping for the lifetime uses exactly what was left.
    m1 = 5.6342 - out["plane_change_prop_kg"]
    spent = m1 * (1 - np.exp(-60.7 * out["lifetime_years"] / (1000 * K.G0)))
    assert spent == pytest.approx(out["prop_after_plane_change_kg"])


@pytest.fixture(scope="module")
def lps(catalog):
    return solved(catalog, "lps-constellation")[1]


@pytest.mark.unit
def test_lps_document(lps):
    doc = lps.to_json()
    s = doc["summary"]
    for key in ("min_visible", "min_visible_pole", "min_usable", "plane_change_dv_kms", "plane_change_prop_kg",
                "sk_prop_kg_per_year", "lifetime_years", "mass_per_launch_kg", "launches"):
        assert key in s
    assert s["min_usable"] <= s["min_visible"] and s["mean_usable"] < s["mean_visible"]
    assert s["min_visible_pole"] >= 5  # the paper's Fig. 4b claim holds
    # The 4-satellite requirement is not met everywhere: an answer, with the reason.
    assert doc["status"] == "infeasible" and "against the 4 required" in doc["message"]


@pytest.mark.unit
def test_finer_grid_does_not_find_more_coverage(lps, catalog):
    from sizing.studies.lps import coverage

    scn, _ = solved(catalog, "lps-constellation")
    lat, lon = surface_grid(2.5)
    fine = coverage(scn.constellation, lat, lon)
    assert fine["visible"].min() <= lps.summary["min_visible"]


@pytest.mark.unit
def test_fuel_budget_starts_from_the_named_transfer(catalog, lps):
    """With transfer_scenario set, the arrival mass is the transfer result's, not the Table 3 input."""
    import dataclasses

    from sizing.results import StudyResult
    from sizing.studies import lps as lps_study

    scn, _ = solved(catalog, "lps-constellation")
    c = dataclasses.replace(scn.constellation, transfer_scenario="lunar-transfer-6p5kg", grid_deg=30.0, time_steps=8)
    scn2 = dataclasses.replace(scn, constellation=c)
    transfer = StudyResult("lunar-transfer-6p5kg", "lunar", "optimal", {"mf_m0": 0.9, "m0_kg": 6.5})
    out = lps_study.solve(scn2, catalog, upstream={"lunar-transfer-6p5kg": transfer}).summary
    assert out["transfer_mf_m0"] == 0.9 and out["m_arrival_kg"] == pytest.approx(5.85)
    assert out["prop_after_transfer_kg"] == pytest.approx(2.0 - 0.65)
    # Edelbaum plus the rocket equation: the plane-change propellant scales with the arrival mass
    assert out["plane_change_prop_kg"] == pytest.approx(lps.summary["plane_change_prop_kg"] * 5.85 / lps.summary["m_arrival_kg"])
    failed = StudyResult("lunar-transfer-6p5kg", "lunar", "error", message="IPOPT gave up")
    res = lps_study.solve(scn2, catalog, upstream={"lunar-transfer-6p5kg": failed})
    assert res.status == "error" and "IPOPT gave up" in res.message
