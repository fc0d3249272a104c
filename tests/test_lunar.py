"""Lunar transfer (seed 002 Sec 3): PBRFBP dynamics, boundary conditions, collocation and verification."""

from __future__ import annotations

import math

import numpy as np
import pytest

from formulations.core import pbrfbp as P


@pytest.mark.unit
def test_gravity_is_the_gradient_of_omega4():
    rng = np.random.default_rng(3)
    x, y = rng.uniform(-2, 2, 20), rng.uniform(-2, 2, 20)
    t, phi = rng.uniform(0, 30, 20), rng.uniform(0, 6, 20)
    ax, ay = P.accel_gravity(x, y, t, phi)
    h = 1e-6
    gx = (P.omega4(x + h, y, t, phi) - P.omega4(x - h, y, t, phi)) / (2 * h)
    gy = (P.omega4(x, y + h, t, phi) - P.omega4(x, y - h, t, phi)) / (2 * h)
    # Omega4 is ~ m_s / rho ~ 846; central differences leave ~1e-6 of noise
    assert np.allclose(ax, gx, atol=2e-5) and np.allclose(ay, gy, atol=2e-5)


@pytest.mark.unit
def test_geo_departure_meets_eqs_5_to_7():
    for gamma0, dv in ((0.3, 1177.2), (2.5, 1143.6), (5.0, 0.0)):
        x, y, vx, vy = P.geo_departure(gamma0, dv)
        assert math.hypot(x + P.MU, y) * P.DU == pytest.approx(P.R_GEO_M, rel=1e-12)      # Eq. 5
        assert abs((x + P.MU) * (vx - y) + y * (vy + x + P.MU)) < 1e-12                   # Eq. 6
        assert P.departure_impulse(np.array([x, y, vx, vy])) == pytest.approx(dv, abs=1e-6)  # Eq. 7


@pytest.mark.unit
def test_circular_lunar_orbit_has_no_arrival_residual():
    r, g = 4000e3 / P.DU, 1.1
    vc = math.sqrt(P.MU / r)
    dx, dy = r * math.cos(g), r * math.sin(g)
    # inertial circular velocity (-vc sin g, vc cos g), seen in the rotating frame
    state = np.array([1 - P.MU + dx, dy, -vc * math.sin(g) + dy, vc * math.cos(g) - dx])
    r_m, dv = P.arrival_residual(state)
    assert r_m == pytest.approx(4000e3, rel=1e-12) and dv < 1e-9
    a, e, rp = P.lunar_elements(state)
    assert a * P.DU == pytest.approx(4000e3, rel=1e-9) and e < 1e-9


@pytest.mark.unit
def test_geo_orbit_without_impulse_stays_on_geo_for_a_day():
    """With the Sun and Moon, GEO holds its radius to within a few hundred km over one orbit."""
    from scipy.integrate import solve_ivp

    z0 = np.concatenate([P.geo_departure(0.0, 0.0), [3.0]])
    day = 86400 / P.TU
    sol = solve_ivp(lambda t, z: P.rhs(t, z, 0.0), (0, day), z0, method="DOP853", rtol=1e-11, atol=1e-13)
    r = np.hypot(sol.y[0] + P.MU, sol.y[1]) * P.DU
    assert np.max(np.abs(r - P.R_GEO_M)) < 500e3


@pytest.mark.unit
def test_capture_law_brakes_at_perilune_and_stops_on_the_target_circle():
    """On a captured 4000 x 12000 km ellipse the steering law brakes at perilune, and it
    reports done on the 4000 km circular orbit but not on the ellipse."""
    from formulations import lunar_guess as L

    law = L.CaptureLaw(t_on_days=0.0)
    # perilune 4000 km, apolune 12000 km, prograde, at perilune
    rp, ra = 4000e3 / P.DU, 12000e3 / P.DU
    a = 0.5 * (rp + ra)
    vp = math.sqrt(P.MU * (2 / rp - 1 / a))
    state = np.array([1 - P.MU + rp, 0.0, 0.0, vp - rp])
    pi, th = law.control(0.0, state)
    # at perilune the best use of thrust is braking against the inertial velocity (+y here)
    assert pi == 1.0 and math.cos(th - (-math.pi / 2)) > 0.99
    assert not law.done(state)
    vc = math.sqrt(P.MU / (4000e3 / P.DU))
    assert law.done(np.array([1 - P.MU + rp, 0.0, 0.0, vc - rp]))


def _defects_on_a_coast(n_segments: int):
    """Hermite-Simpson defects of the block evaluated on a DOP853 coast from GEO."""
    import pyomo.environ as pyo
    from scipy.integrate import solve_ivp

    from formulations import lunar_transfer as LT

    cfg = LT.TransferConfig(m0_kg=3.0, tmax_N=1e-3, isp_s=1000.0, n_segments=n_segments)
    z0 = np.concatenate([[0.0], P.geo_departure(0.4, 1180.0)])

    def f(_s, z):
        w = P.sundman_rate(z[1], z[2], cfg.c0)
        ax, ay = P.accel_gravity(z[1], z[2], z[0], 0.7)
        return [w, w * z[3], w * z[4], w * (ax + 2 * z[4]), w * (ay - 2 * z[3])]

    S = 12.0   # about two GEO revolutions' worth of clock, out past the first apogee
    s = np.linspace(0, S, 2 * n_segments + 1)
    z = solve_ivp(f, (0, S), z0, method="DOP853", rtol=1e-12, atol=1e-14, dense_output=True).sol(s)
    guess = {"S": S, "phi0": 0.7, "t": z[0], "x": z[1], "y": z[2], "vx": z[3], "vy": z[4],
             "mr": np.ones_like(s), "pi": np.zeros_like(s), "th": np.zeros_like(s)}
    m = pyo.ConcreteModel()
    m.b = pyo.Block()
    LT.build(m.b, cfg)
    LT.initialize(m.b, guess)

    def worst(comp):
        return max(abs(pyo.value(c.body) - pyo.value(c.upper)) for c in comp.values())
    return {name: worst(getattr(m.b, name)) for name in ("interp", "simpson", "grav", "clock")}, m.b, cfg, z


@pytest.mark.solver
def test_hermite_simpson_defects_shrink_at_their_order_and_reintegration_matches():
    """On an exact trajectory the defects are truncation error only: halving the segments'
    length divides the midpoint (Hermite) defect by ~2^4 and the Simpson defect by ~2^5."""
    from formulations import lunar_transfer as LT

    coarse, *_ = _defects_on_a_coast(80)
    fine, block, cfg, z = _defects_on_a_coast(160)
    assert coarse["grav"] == fine["grav"] == 0.0 and fine["clock"] == 0.0
    assert coarse["interp"] / fine["interp"] > 12
    assert coarse["simpson"] / fine["simpson"] > 24
    assert fine["simpson"] < 1e-7
    check = LT.reintegrate(LT.solution(block), cfg)
    assert check["mf_m0"] == pytest.approx(1.0)
    r_end = math.hypot(z[1, -1] - 1 + P.MU, z[2, -1]) * P.DU
    assert check["r_final_m"] == pytest.approx(r_end, rel=1e-8)


@pytest.mark.unit
def test_table3_check_counts_only_verified_transfers(catalog):
    """An optimum the DOP853 re-integration does not confirm is reported open, never reproduced."""
    import sizing.baseline_checks.lunar  # noqa: F401  (registers the checks)
    from sizing.baselines import Context, reconcile_one
    from sizing.results import StudyResult

    summary = {"dv0_kms": 1.18, "transfer_days": 160.0, "mf_m0": 0.955, "n_segments": 600,
               "r_final_target_km": 4000.0, "band_km": 50.0, "reintegrated_r_final_km": 4010.0,
               "reintegrated_mf_m0": 0.9552}
    good = StudyResult("lunar-transfer-3kg", "lunar", "optimal", summary)
    rec = reconcile_one(catalog.baselines["lun.t3_3kg_mf_m0"], Context(catalog, results={"lunar-transfer-3kg": good}))
    assert rec.status == "reproduced" and rec.model == pytest.approx(0.955)
    bad = StudyResult("lunar-transfer-3kg", "lunar", "optimal", {**summary, "reintegrated_r_final_km": 9e5})
    rec = reconcile_one(catalog.baselines["lun.t3_3kg_mf_m0"], Context(catalog, results={"lunar-transfer-3kg": bad}))
    assert rec.status == "open" and rec.model is None and "does NOT confirm" in rec.note


@pytest.mark.solver
def test_segment_errors_measure_the_distance_from_the_dynamics():
    """Nodes sampled from an exact DOP853 coast have no segment error; moving one node's
    velocity by 1e-4 DU/TU shows up in the two segments that touch it and nowhere else."""
    from formulations import lunar_transfer as LT

    _, block, cfg, _ = _defects_on_a_coast(40)
    sol = LT.solution(block)
    assert LT.segment_errors(sol, cfg).max() < 1e-9
    sol["vx"] = sol["vx"].copy()
    sol["vx"][2 * 10] += 1e-4
    err = LT.segment_errors(sol, cfg)
    assert err[9] == pytest.approx(1e-4, rel=1e-3)
    assert err[10] > 1e-5 and np.delete(err, [9, 10]).max() < 1e-9


@pytest.mark.solver
def test_error_budget_predicts_the_arrival_error_to_first_order():
    """A node moved by delta makes two segment errors (-delta, then about Phi delta) whose
    effects cancel at the arrival: the re-integration from the start does not see that node.
    Moving the *first* node instead shifts the whole arc: the budget predicts the arrival
    shift Phi(t_f, t_0) delta, which a DOP853 propagation of the shifted start confirms."""
    from scipy.integrate import solve_ivp

    from formulations import lunar_transfer as LT

    _, block, cfg, _ = _defects_on_a_coast(40)
    sol = LT.solution(block)
    base = LT.error_budget(sol, cfg)
    assert base["arrival_position_error_DU"] < 1e-9 and base["sigma_from_start"] > 1
    mid = {**sol, "vx": sol["vx"].copy()}
    mid["vx"][2 * 10] += 1e-6
    b = LT.error_budget(mid, cfg)
    assert b["segment_error"][9] == pytest.approx(1e-6, rel=1e-3)
    assert b["arrival_position_error_DU"] < 1e-3 * b["position_bound_DU"]
    # the first segment starts at node 0: an error there is the departure state's own
    start = {**sol, "vy": sol["vy"].copy()}
    start["vy"][0] += 1e-6
    f = LT._controlled_rhs(start, cfg)
    z0 = np.array([start[k][0] for k in ("t", "x", "y", "vx", "vy")] + [start["mr"][0] * cfg.m0_kg])
    end = solve_ivp(f, (0, float(start["S"])), z0, method="DOP853", rtol=1e-12, atol=1e-14).y[1:3, -1]
    moved = np.linalg.norm(end - [sol["x"][-1], sol["y"][-1]])
    predicted = LT.error_budget(start, cfg)["arrival_position_error_DU"]
    assert predicted == pytest.approx(moved, rel=1e-2) and moved > 1e-6


@pytest.mark.unit
def test_bad_scan_window_is_an_input_error(catalog):
    import dataclasses

    from sizing.errors import InputError
    from sizing.scenario import load_scenarios
    from sizing.studies import lunar
    from tests.conftest import DATA

    (scn,) = load_scenarios(DATA, catalog, ["lunar-transfer-3kg"])
    bad = dataclasses.replace(scn, transfer=dataclasses.replace(scn.transfer, scan_window_days=(175.0, 130.0)))
    with pytest.raises(InputError) as exc:
        lunar.find_guess(bad, lunar.config(bad, catalog))
    assert "transfer.scan_window_days" in str(exc.value.issues[0])


@pytest.mark.unit
def test_a_transfer_continues_from_an_lps_chains_transfer(catalog):
    """``continue_from`` may name an LPS chain: the transfer it solved at the sized wet mass is
    the start, even when the chain's design misses a requirement; a chain that kept no
    transfer is passed on as it is, and an LPS study that sizes nothing is refused."""
    import dataclasses

    from sizing.errors import InputError
    from sizing.results import StudyResult
    from sizing.scenario import load_scenarios
    from sizing.studies import lunar
    from tests.conftest import DATA

    (scn,) = load_scenarios(DATA, catalog, ["lunar-transfer-6p5kg"])
    assert scn.transfer.continue_from == "lps-chain"
    transfer = StudyResult("lunar-transfer-4p5kg@6.2007kg", "lunar", "optimal", {"m0_kg": 6.2007})
    chain = StudyResult("lps-chain", "lps", "infeasible", artifacts={"transfer": transfer})
    assert lunar.continuation_source(scn, catalog, {"lps-chain": chain}, print) is transfer
    failed = StudyResult("lps-chain", "lps", "error", message="sizing MINLP error")
    assert lunar.continuation_source(scn, catalog, {"lps-chain": failed}, print) is failed
    # a chain's second transfer continues from its first, which has no scenario file
    derived = dataclasses.replace(scn, transfer=dataclasses.replace(scn.transfer, continue_from=transfer.scenario))
    assert lunar.continuation_source(derived, catalog, {transfer.scenario: transfer}, print) is transfer
    plain = dataclasses.replace(scn, transfer=dataclasses.replace(scn.transfer, continue_from="lps-constellation"))
    with pytest.raises(InputError) as exc:
        lunar.continuation_source(plain, catalog, {}, print)
    assert "transfer.continue_from" in str(exc.value.issues[0]) and "solves no transfer" in str(exc.value.issues[0])
