"""Lunar Positioning System: Walker geometry, coverage with the link budget, fuel,
lifetime and launch budgets (seed 002 Sec 4)."""

from __future__ import annotations

import numpy as np
import pytest

from formulations.core import constants as K
from formulations.core.maneuvers import lifetime_budget
from formulations.core.walker import Walker, slant_range, surface_grid, visibility, visibility_by_reach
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
def test_several_link_reaches_count_as_one_reach_at_a_time():
    """The design search counts every transmit power on one geometry: each reach's counts are
    those of its own :func:`visibility`, and a longer reach never sees fewer satellites."""
    w = Walker(60, 21, 3, 1, 5000e3)
    lat, lon = surface_grid(30.0)
    t = np.linspace(0.0, w.period, 5, endpoint=False)
    reaches = [3000e3, 5200e3, None]
    counts = visibility_by_reach(w, lat, lon, t, 10.0, reaches)
    for k, r in enumerate(reaches):
        assert np.array_equal(counts[k], visibility(w, lat, lon, t, 10.0, r))
    assert (np.diff(counts, axis=0) >= 0).all() and (counts[0] < counts[2]).any()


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
    for key in (
        "min_visible",
        "min_visible_pole",
        "min_usable",
        "plane_change_dv_kms",
        "plane_change_prop_kg",
        "sk_prop_kg_per_year",
        "lifetime_years",
        "mass_per_launch_kg",
        "launches",
    ):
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


def _in_mass_alone(scn):
    """``scn`` as a chain in mass alone: the scenario's own pattern (lps-chain searches its
    own), from the 6.5 kg transfer, arriving planar, on a coarse grid."""
    import dataclasses

    c = dataclasses.replace(
        scn.constellation,
        transfer_scenario="lunar-transfer-6p5kg",
        grid_deg=30.0,
        time_steps=8,
        search=False,
        arrival="planar",
    )
    return dataclasses.replace(scn, constellation=c)


@pytest.mark.unit
def test_fuel_budget_starts_from_the_named_transfer(catalog, lps):
    """With transfer_scenario set, the arrival mass is the transfer result's, not the Table 3 input."""

    from sizing.results import StudyResult
    from sizing.studies import lps as lps_study

    scn, _ = solved(catalog, "lps-constellation")
    scn2 = _in_mass_alone(scn)
    transfer = StudyResult("lunar-transfer-6p5kg", "lunar", "optimal", {"mf_m0": 0.9, "m0_kg": 6.5})
    out = lps_study.solve(scn2, catalog, upstream={"lunar-transfer-6p5kg": transfer}).summary
    assert out["transfer_mf_m0"] == 0.9 and out["m_arrival_kg"] == pytest.approx(5.85)
    assert out["prop_after_transfer_kg"] == pytest.approx(2.0 - 0.65)
    # Edelbaum plus the rocket equation: the plane-change propellant scales with the arrival mass
    assert out["plane_change_prop_kg"] == pytest.approx(
        lps.summary["plane_change_prop_kg"] * 5.85 / lps.summary["m_arrival_kg"]
    )
    failed = StudyResult("lunar-transfer-6p5kg", "lunar", "error", message="IPOPT gave up")
    res = lps_study.solve(scn2, catalog, upstream={"lunar-transfer-6p5kg": failed})
    assert res.status == "error" and "IPOPT gave up" in res.message


def _budget_cfg(catalog, scn, dv_transfer, **kw):
    import dataclasses

    from sizing.studies import lps_chain

    cfg = lps_chain.budget_config(scn, catalog, dv_transfer)
    return dataclasses.replace(cfg, **kw)


@pytest.mark.solver
@pytest.mark.parametrize("life_min", [0.0, 1.0, 5.0, 9.0])
def test_satellite_sizing_minlp_takes_the_fewest_launches_that_give_the_lifetime(catalog, life_min):
    """Against the closed form: the lightest satellite with the lifetime is
    m_dry exp((dV_transfer + dV_plane + L dV_sk) / c); the launches are the fewest that
    carry T of them; within those launches the heaviest satellite (longest life) wins."""
    import math

    from formulations.core.maneuvers import lifetime_from_wet_mass
    from sizing.studies import lps_chain

    scn, _ = solved(catalog, "lps-constellation")
    c_ms = 1000 * K.G0
    dv_t = c_ms * math.log(1 / 0.8668)  # seed 002 Table 3, 6.5 kg
    cfg = _budget_cfg(catalog, scn, dv_t, life_min_years=life_min)
    out = lps_chain.size(cfg, name="test-lps-sizing")
    assert out["status"] == "optimal"
    d = out["design"]
    m_min = cfg.m_dry_kg * math.exp((dv_t + cfg.dv_plane_ms + life_min * cfg.dv_sk_ms_per_year) / cfg.c_ms)
    launches = math.ceil(cfg.satellites * max(m_min, cfg.m_dry_kg) / cfg.mass_per_launch_kg - 1e-9)
    assert d["launches"] == launches
    m0 = min(cfg.m_wet_max_kg, launches * cfg.mass_per_launch_kg / cfg.satellites)
    assert d["m0_kg"] == pytest.approx(m0, rel=1e-6)
    assert d["lifetime_years"] >= life_min - 1e-6
    # the same lifetime the constellation budget computes on the arrival mass
    mf, m0 = math.exp(-dv_t / c_ms), d["m0_kg"]
    ref = lifetime_budget(m0 * mf, m0 * mf - cfg.m_dry_kg, cfg.dv_plane_ms, cfg.dv_sk_ms_per_year, c_ms)
    assert d["lifetime_years"] == pytest.approx(ref["lifetime_years"], rel=1e-9)
    assert lifetime_from_wet_mass(
        m0, cfg.m_dry_kg, dv_t, cfg.dv_plane_ms, cfg.dv_sk_ms_per_year, c_ms
    ) == pytest.approx(ref["lifetime_years"], rel=1e-12)


@pytest.mark.solver
def test_satellite_sizing_max_life_and_an_unreachable_lifetime(catalog):
    import math

    from sizing.studies import lps_chain

    scn, _ = solved(catalog, "lps-constellation")
    dv_t = 1000 * K.G0 * math.log(1 / 0.8668)
    cfg = _budget_cfg(catalog, scn, dv_t, objective="max_life", launches_max=2)
    d = lps_chain.size(cfg, name="test-lps-maxlife")["design"]
    assert d["launches"] == 2
    assert d["m0_kg"] == pytest.approx(2 * cfg.mass_per_launch_kg / cfg.satellites, rel=1e-6)
    out = lps_chain.size(_budget_cfg(catalog, scn, dv_t, life_min_years=12.0), name="test-lps-none")
    assert out["status"] == "infeasible"
    b = out["binding"]
    assert b.used == 12.0 and b.limit < 12.0 and "wet-mass limit" in b.constraint


@pytest.mark.solver
def test_chain_sizes_the_satellite_and_budgets_from_the_transfer_at_that_mass(catalog):
    """lps with size_satellite: pass 1 sizes on the named transfer's delta-V; when the sized
    wet mass is the transfer's own, the chain has converged and the budget uses that transfer."""
    import dataclasses

    from sizing.errors import InputError
    from sizing.results import StudyResult
    from sizing.studies import lps as lps_study

    scn, _ = solved(catalog, "lps-constellation")
    c = dataclasses.replace(
        scn.constellation,
        transfer_scenario="lunar-transfer-6p5kg",
        size_satellite=True,
        life_min_years=5.0,
        grid_deg=30.0,
        time_steps=8,
    )
    scn2 = dataclasses.replace(scn, constellation=c)
    transfer = StudyResult(
        "lunar-transfer-6p5kg",
        "lunar",
        "optimal",
        {"mf_m0": 0.8668, "m0_kg": 6.5, "transfer_days": 156.0, "r_final_target_km": 4000.0},
    )
    res = lps_study.solve(scn2, catalog, upstream={"lunar-transfer-6p5kg": transfer})
    s = res.summary
    # 5 years need 6.32 kg; 24 of them need 3 launches, whose capacity the 6.5 kg limit caps
    assert s["sized_launches"] == 3 and s["sized_m0_kg"] == pytest.approx(6.5)
    assert s["chain_converged"] and s["chain_passes"] == 1 and s["transfer_source"] == "lunar-transfer-6p5kg"
    assert s["launches"] == s["sized_launches"] and s["lifetime_years"] == pytest.approx(s["sized_lifetime_years"])
    assert res.sections["chain"][0]["dv_assumed_ms"] == pytest.approx(s["transfer_dv_ms"])
    infeasible = dataclasses.replace(scn2, constellation=dataclasses.replace(c, life_min_years=12.0))
    res = lps_study.solve(infeasible, catalog, upstream={"lunar-transfer-6p5kg": transfer})
    assert res.status == "infeasible" and "lifetime" in res.message
    with pytest.raises(InputError, match="transfer_scenario"):
        lps_study.solve(dataclasses.replace(scn2, constellation=dataclasses.replace(c, transfer_scenario="")), catalog)


def _mocked_transfers(monkeypatch, mf_m0: float, days: float):
    """The 6.5 kg transfer as a result, and ``lunar.solve`` replaced by one that answers any
    derived transfer with the same m_f/m_0 at its own mass and radius, recording each
    ``(derived scenario, upstream names)`` it was asked for."""
    from sizing.results import StudyResult
    from sizing.studies import lunar

    summary = {"mf_m0": mf_m0, "m0_kg": 6.5, "transfer_days": days, "r_final_target_km": 4000.0}
    source = StudyResult("lunar-transfer-6p5kg", "lunar", "optimal", summary)
    asked = []

    def transfer_at(derived, cat, *, upstream, progress):
        asked.append((derived, sorted(upstream)))
        t = derived.transfer
        return StudyResult(
            derived.name, "lunar", "optimal", {**summary, "m0_kg": t.m0_kg, "r_final_target_km": t.r_target_km}
        )

    monkeypatch.setattr(lunar, "solve", transfer_at)
    return source, asked


@pytest.mark.unit
def test_chain_solves_its_transfer_at_the_sized_mass_rounded_and_keeps_it_to_store(catalog, monkeypatch, capsys):
    """A transfer at a sized mass is asked for at the mass rounded to
    TRANSFER_MASS_DECIMALS (the same problem on every machine, so its stored transfer is
    found), continued from the last transfer, and handed on in ``chain_transfers`` for
    ``sizing solve --store-transfer``, which refuses one that is not verified."""

    from sizing.cli import _store_transfers
    from sizing.scenario import load_scenarios
    from sizing.studies import lps as lps_study
    from sizing.studies import lps_chain

    (scn,) = load_scenarios(catalog.root, catalog, ["lps-chain"])
    scn2 = _in_mass_alone(scn)
    source, asked = _mocked_transfers(monkeypatch, 0.9375, 156.0)
    res = lps_study.solve(scn2, catalog, upstream={"lunar-transfer-6p5kg": source})
    assert len(asked) == 1 and res.summary["chain_converged"] and res.summary["chain_passes"] == 2
    derived, ups = asked[0]
    sized = res.sections["chain"][0]["m0_kg"]
    assert sized < 6.5 - 0.1 and sized != round(sized, lps_chain.TRANSFER_MASS_DECIMALS)
    assert derived.transfer.m0_kg == round(sized, lps_chain.TRANSFER_MASS_DECIMALS)
    assert derived.name == f"lunar-transfer-6p5kg@{derived.transfer.m0_kg:.4f}kg" and ups == ["lunar-transfer-6p5kg"]
    assert derived.transfer.continue_from == "lunar-transfer-6p5kg"
    assert [t.scenario for t in res.artifacts["chain_transfers"]] == [derived.name]
    # not verified (no split solved): not stored, and said so
    root = catalog.root
    assert _store_transfers(res, root) is False
    assert "only a verified transfer" in capsys.readouterr().err
    assert not (root / "transfers" / f"{derived.name}.npz").exists()


def _searching_chain(catalog, **search):
    import dataclasses

    from sizing.scenario import load_scenarios

    (scn,) = load_scenarios(catalog.root, catalog, ["lps-chain"])
    c = dataclasses.replace(
        scn.constellation,
        transfer_scenario="lunar-transfer-6p5kg",
        grid_deg=30.0,
        time_steps=8,
        search=True,
        search_radii_km=(4000.0, 5000.0),
        search_powers_W=(40.0,),
        search_inclinations_deg=(60.0,),
        **{"arrival": "planar", **search},
    )
    return dataclasses.replace(scn, constellation=c)


@pytest.mark.solver
def test_a_searching_chain_flies_the_pattern_it_found_and_solves_its_transfer_to_that_radius(catalog, monkeypatch):
    """With ``search = true`` the chain takes the design search's pattern, radius and power:
    its coverage is that pattern's (4 usable everywhere, where the paper's 60:24/4/1 at
    4000 km has 2 in view), and its transfer is solved at the sized mass to the pattern's
    radius, named for both; a transfer to the old radius never counts as converged."""
    from sizing.studies import lps as lps_study

    scn = _searching_chain(catalog)
    source, asked = _mocked_transfers(monkeypatch, 0.94, 240.0)
    res = lps_study.solve(scn, catalog, upstream={"lunar-transfer-6p5kg": source})
    asked = [d for d, _ in asked]
    s = res.summary
    assert s["walker"] == s["search_walker"] and s["radius_km"] == s["search_radius_km"] == 5000.0
    assert s["min_usable"] >= 4 and res.status == "optimal", res.message
    assert asked and all(d.transfer.r_target_km == 5000.0 for d in asked)
    assert asked[0].name == f"lunar-transfer-6p5kg@{asked[0].transfer.m0_kg:.4f}kg@5000km"
    assert s["transfer_source"] == asked[-1].name and s["chain_converged"]
    # the candidates around it: one per searched radius, the flown one with its transfer
    cands = {r["radius_km"]: r for r in res.sections["candidates"]}
    assert sorted(cands) == [4000.0, 5000.0] and cands[5000.0]["walker"] == s["walker"]
    assert cands[5000.0]["transfer_mf_m0"] == s["transfer_mf_m0"] and cands[5000.0]["transfer"] == s["transfer_source"]
    assert cands[4000.0]["transfer_mf_m0"] is None and cands[4000.0]["lifetime_years"] is None


def _mocked_spatial(monkeypatch, mf_m0: float, days: float):
    """``spatial.into_plane`` replaced by one that arrives exactly in the asked plane (a final
    state on the target circle) with ``mf_m0``, recording each ``(cfg, inclination, raan)``."""
    import math

    import numpy as np

    from formulations.core import pbrfbp as P
    from sizing.studies.lunar import spatial

    asked = []

    def into_plane(cfg, root, inclination_rad, raan_rad, **_):
        asked.append((cfg, inclination_rad, raan_rad))
        r = cfg.r_target_m / P.DU
        n = P.orbit_normal(inclination_rad, raan_rad)
        d = np.cross(n, [0.0, 0.0, 1.0]) if inclination_rad else np.array([1.0, 0.0, 0.0])
        d = r * d / np.linalg.norm(d)
        w = math.sqrt(P.MU / r) * np.cross(n, d) / r  # circular, Moon-relative, non-rotating
        v = w - np.cross([0.0, 0.0, 1.0], d)  # in the synodic frame
        sol = {"x": np.array([1 - P.MU + d[0]]), "y": np.array([d[1]]), "z": np.array([d[2]])}
        sol.update({"vx": np.array([v[0]]), "vy": np.array([v[1]]), "vz": np.array([v[2]]), "mr": np.array([mf_m0])})
        planar = {"mf_m0": mf_m0 + 0.002, "plane_change_dv_ms": 1500.0}
        sp = {"mf_m0": mf_m0, "transfer_days": days, "plane_change_dv_ms": 0.0}
        figures = {"max_position_jump_km": 0.003, "max_velocity_jump_ms": 1e-4, "correction_dv_ms": 0.03}
        return {
            "status": "ok",
            "failures": [],
            "sol": sol,
            "spatial": sp,
            "planar": planar,
            "saving_ms": 1450.0,
            "verification": {**figures, "mf_m0_change_last_refinement": 1e-5},
            "path": None,
        }

    monkeypatch.setattr(spatial, "into_plane", into_plane)
    return asked


@pytest.mark.solver
def test_a_spatial_chain_sizes_on_the_spatial_transfer_and_the_plane_change_left(catalog, monkeypatch):
    """With ``arrival = "spatial"`` the chain flies a spatial transfer once its transfer is at
    the design's own orbit, re-sizes on its delta-V and on the worst plane's RAAN left after
    the month-by-month departures (a fixed point one pass later), and the budget uses both:
    3 planes depart 0, 4 and 8 synodic months apart, each left 3.57 deg at most of RAAN,
    under 100 m/s where the planar arrival turns 1.6 km/s."""
    import math

    from formulations.core import plane_phasing as pp
    from sizing.studies import lps as lps_study

    scn = _searching_chain(catalog, arrival="spatial")
    source, asked = _mocked_transfers(monkeypatch, 0.94, 240.0)
    flown = _mocked_spatial(monkeypatch, 0.935, 250.0)
    res = lps_study.solve(scn, catalog, upstream={"lunar-transfer-6p5kg": source})
    s, chain, planes = res.summary, res.sections["chain"], res.sections["planes"]
    assert res.status == "optimal" and s["chain_converged"], res.message
    # the spatial transfer is flown from the transfer to 5000 km, into the design's inclination
    assert len(flown) == 1 and flown[0][0].r_target_m == 5000e3 and flown[0][1] == math.radians(60.0)
    assert asked and flown[0][0].m0_kg == asked[-1][0].transfer.m0_kg
    # the pass after it sizes on the spatial transfer's delta-V and converges there
    v_exh = K.G0 * catalog.performance(scn.vehicle.thruster, scn.vehicle.propellant).isp_s
    assert chain[0]["dv_assumed_ms"] == pytest.approx(v_exh * math.log(1 / 0.94))
    assert chain[-1]["dv_assumed_ms"] == pytest.approx(v_exh * math.log(1 / 0.935)) and len(chain) == 2
    assert s["transfer_mf_m0"] == 0.935 and s["arrival"] == "spatial"
    assert [p["departure_month"] for p in planes] == [0, 4, 8]
    assert max(abs(p["raan_left_deg"]) for p in planes) == pytest.approx(3.57, abs=0.01)
    left = max(p["plane_change_left_ms"] for p in planes)
    assert 50.0 < left < 100.0
    # what each plane is left to turn is Eq. 11 on the angle between the planes
    v0 = s["v0_kms"] * 1e3
    angle = pp.plane_angle(math.radians(60.0), math.radians(3.57))
    assert left == pytest.approx(v0 * math.sqrt(2 - 2 * math.cos(math.pi / 2 * angle)), rel=2e-3)
    assert s["plane_change_dv_kms"] * 1e3 < 1.2 * left  # the margined residual, not the 1.6 km/s
    # the candidates show the closed design twice: planar + Eq. 11 and spatial
    here = [r for r in res.sections["candidates"] if r["radius_km"] == 5000.0]
    assert [r["arrival"] for r in here] == ["planar + Eq. 11", "spatial, into each plane"]
    assert here[0]["plane_change_dv_kms"] > 1.4 and here[1]["plane_change_dv_kms"] < 0.12
    assert here[1]["lifetime_years"] > here[0]["lifetime_years"]


@pytest.mark.solver
def test_a_lifetime_only_the_spatial_arrival_gives_and_one_it_cannot(catalog, monkeypatch):
    """A lifetime the planar arrival's plane change cannot leave room for does not end a
    spatial chain: it flies the spatial arrival at the heaviest satellite the launches allow
    and sizes again on it (feasible). A lifetime beyond even that is infeasible, and the
    binding constraint is the lifetime, with what the spatial arrival gives against it."""
    from sizing.studies import lps as lps_study

    planar = _searching_chain(catalog, arrival="planar", life_min_years=35.0)
    source, _ = _mocked_transfers(monkeypatch, 0.94, 240.0)
    res = lps_study.solve(planar, catalog, upstream={"lunar-transfer-6p5kg": source})
    assert res.status == "infeasible" and res.binding[0].constraint.startswith("lifetime"), res.message
    _mocked_spatial(monkeypatch, 0.935, 250.0)
    res = lps_study.solve(
        _searching_chain(catalog, arrival="spatial", life_min_years=35.0),
        catalog,
        upstream={"lunar-transfer-6p5kg": source},
    )
    s, chain = res.summary, res.sections["chain"]
    assert res.status == "optimal" and s["chain_converged"] and s["sized_lifetime_years"] >= 35.0, res.message
    assert "lifetime" in chain[0]["sizing"] and chain[0]["m0_kg"] == 6.5
    assert chain[-1]["m0_kg"] == pytest.approx(6.5, abs=1e-6)
    res = lps_study.solve(
        _searching_chain(catalog, arrival="spatial", life_min_years=400.0),
        catalog,
        upstream={"lunar-transfer-6p5kg": source},
    )
    (b,) = res.binding
    assert res.status == "infeasible" and b.constraint.startswith("lifetime")
    assert b.used == 400.0 and 35.0 < b.limit < 400.0, b
    assert "yr at most against 400 yr required" in res.message


@pytest.mark.solver
def test_the_default_chain_flies_every_plane_by_its_stored_verified_spatial_transfer(solved_results):
    """The default report's chain, from the stored transfers: its closed design reaches each
    of its planes by the stored spatial transfer, verified again by DOP853 on six states to the
    issue's rule, leaves under 100 m/s of plane change to any plane where the planar arrival
    leaves over 1.4 km/s, and so lives longer on the same satellite."""
    from pathlib import Path

    res = solved_results["lps-chain"]
    s, planes = res.summary, res.sections["planes"]
    assert res.status == "optimal" and s["chain_converged"] and s["min_usable"] >= 4, res.message
    assert s["arrival"] == "spatial" and Path(s["spatial_transfer_file"]).parent.name == "spatial"
    assert s["spatial_max_position_jump_km"] <= 0.1 and s["spatial_max_velocity_jump_ms"] <= 0.01
    assert s["spatial_correction_dv_ms"] <= 1.0 and abs(s["spatial_split_change"]) <= 1e-4
    assert len(planes) == int(s["walker"].split("/")[1]) and len({p["departure_month"] for p in planes}) == len(planes)
    assert max(p["plane_change_left_ms"] for p in planes) < 100.0 < 1400.0 < s["planar_plane_change_dv_ms"]
    assert s["arrival_saving_ms"] >= 1000.0
    planar, spatial = (r for r in res.sections["candidates"] if r["radius_km"] == s["radius_km"])
    assert planar["arrival"].startswith("planar") and spatial["arrival"].startswith("spatial")
    assert spatial["lifetime_years"] == s["lifetime_years"] > planar["lifetime_years"] > s["life_min_years"]


@pytest.mark.unit
def test_each_radius_candidate_is_the_fewest_satellites_that_cover_and_its_cost_adds_up(catalog):
    """At each searched radius the candidate covers (4 usable on the scenario's grid), no
    pattern with one satellite fewer does there, and its cost is its hardware plus its
    launches (ceil of the constellation's mass over what one launch carries)."""
    import dataclasses
    import math

    from sizing.studies import lps as lps_study
    from sizing.studies import lps_chain
    from sizing.vehicle import propellant_margins

    scn = _searching_chain(catalog)
    c = scn.constellation
    rows = lps_study.radius_candidates(c, catalog, propellant_margins(scn, catalog))
    assert [r["radius_km"] for r in rows] == [4000.0, 5000.0]
    lat, lon = surface_grid(c.grid_deg)
    per_launch = lps_chain.launch_offer(c, catalog)["per_launch_kg"]
    for r in rows:
        inc, pattern = r["walker"].split(":")
        T, P, F = map(int, pattern.split("/"))
        d = dataclasses.replace(
            c, inclination_deg=float(inc), satellites=T, planes=P, phasing=F, radius_km=r["radius_km"]
        )
        d = dataclasses.replace(d, tx_power_W=r["tx_power_W"])
        usable = int(lps_study.coverage(d, lat, lon)["usable"].min())
        assert usable >= 4 and usable == r["min_usable"]
        fewer = dataclasses.replace(c, search_radii_km=(r["radius_km"],), search_max_satellites=T - 1)
        assert lps_study.design_search(fewer)["design"] is None
        assert r["launches"] == math.ceil(T * c.m0_kg / per_launch - 1e-9)
        assert r["total_cost_musd"] == pytest.approx(r["hardware_cost_musd"] + r["launch_cost_musd"])
        assert r["transfer"] == "none flown" and r["lifetime_years"] is None
    # a lower orbit needs more satellites for the same coverage
    assert rows[0]["satellites"] > rows[1]["satellites"]


@pytest.mark.unit
def test_the_best_of_the_searches_at_each_radius_is_the_whole_searchs_design(catalog):
    """The chain searches each radius alone (its candidates) and flies the best of them: the
    design the search over every radius at once finds, with the patterns of all counted."""
    import dataclasses

    from sizing.studies import lps as lps_study

    c = _searching_chain(catalog).constellation
    case = dataclasses.replace(c, search_powers_W=(10.0, 40.0))
    by_radius = lps_study.searches_by_radius(case)
    best, whole = lps_study.best_of(by_radius), lps_study.design_search(case)
    assert best["design"] == whole["design"] and best["design"].radius_km == 5000.0, (best, whole)
    assert best["tried"] == sum(f["tried"] for f in by_radius.values()) >= whole["tried"]
    assert lps_study.best_of({})["design"] is None


@pytest.mark.unit
def test_a_searching_chain_with_no_pattern_in_reach_is_infeasible_by_coverage(catalog):
    """Up to 6 satellites no Walker pattern gives 4 usable everywhere: the chain is
    infeasible before any sizing or transfer, and says which constraint binds."""
    from sizing.studies import lps as lps_study

    res = lps_study.solve(_searching_chain(catalog, search_max_satellites=6), catalog)
    assert res.status == "infeasible" and res.summary["search_walker"] is None
    (b,) = res.binding
    assert b.constraint.startswith("coverage") and (b.used, b.limit) == (4.0, 0.0)
    assert "up to 6 satellites" in res.message


@pytest.mark.solver
def test_every_lps_budget_line_has_a_label_and_a_unit_in_the_report(solved_results):
    """The report's LPS budget table reads as labelled lines, grouped: no summary key of the
    constellation or the design search is left under its raw name (the background's results:
    the test runs with the last ones)."""
    from sizing.report.sections.lps import budget_rows

    for name in ("lps-constellation", "lps-design-search"):
        res = solved_results[name]
        rows = budget_rows(res.summary)
        assert len(rows) == len(res.summary)
        assert [r["quantity"] for r in rows if r["group"] == "other"] == []
        assert {r["group"] for r in rows} >= {"coverage", "fuel and lifetime", "cost"}
