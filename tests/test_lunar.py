"""Lunar transfer (seed 002 Sec 3): PBRFBP dynamics, boundary conditions, collocation and verification."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from formulations.core import pbrfbp as P
from tests.conftest import DATA, in_background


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
        assert math.hypot(x + P.MU, y) * P.DU == pytest.approx(P.R_GEO_M, rel=1e-12)  # Eq. 5
        assert abs((x + P.MU) * (vx - y) + y * (vy + x + P.MU)) < 1e-12  # Eq. 6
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


@pytest.mark.unit
def test_capture_law_throttle_has_no_step_at_the_efficient_semi_major_axis():
    """At apolune of an e = 0.6 ellipse (a poor place to thrust) the throttle is full above
    ``a_efficient_m`` and off well below it, and never jumps between neighbouring orbits:
    a step there was a sliding surface that stalled DOP853 (a 97.5 d arc sat at 20,000 km)."""
    from formulations import lunar_guess as L

    law = L.CaptureLaw(t_on_days=0.0)

    def at_apolune(a_m):
        a, e = a_m / P.DU, 0.6
        ra = a * (1 + e)
        va = math.sqrt(P.MU * (2 / ra - 1 / a))
        return law.control(0.0, np.array([1 - P.MU + ra, 0.0, 0.0, va - ra]))[0]

    a_grid = np.linspace(0.85, 1.05, 401) * law.a_efficient_m  # steps of 0.05 % of it
    throttle = np.array([at_apolune(a) for a in a_grid])
    assert throttle[-1] == 1.0 and throttle[0] == 0.0
    assert np.all(np.diff(throttle) >= -1e-12) and np.max(np.diff(throttle)) < 0.1


@pytest.mark.unit
def test_a_guess_for_a_fixed_time_coasts_on_the_target_orbit_to_that_time():
    """coast_to joins a coast to a simulation that reached the orbit: one dense output over
    both, continuous at the join, ending at the asked time on the orbit with the mass it
    arrived with, and a law whose thruster is off from the arrival."""
    from formulations import lunar_guess as L

    law = L.CaptureLaw(t_on_days=1.2)  # a short burn on the circle, then the coast
    arc = L.Arc(0.0, 1190.0, 0.0, 4000e3, 0.0, -0.1)
    r = 4010e3 / P.DU
    vc = math.sqrt(P.MU / r)
    z0 = np.array([1.0 * 86400 / P.TU, 1 - P.MU + r, 0.0, 0.0, vc - r, 3.0])  # on the circle at 1 d
    sim = L._fly(z0, 0.0, arc.phi0, 1e-3, 1000.0, law, 3.0, 1.5, 1e-10, stop_on_target=False)
    joined, held = L.coast_to(sim, arc.phi0, law, 2.0)
    assert held.t_off_days == pytest.approx(1.5) and held.control(1.7 * 86400 / P.TU, z0[1:5])[0] == 0.0
    assert joined.y[0, -1] * P.TU / 86400 == pytest.approx(2.0, abs=1e-9)
    assert joined.y[5, -1] == sim.y[5, -1] and law.done(joined.y[1:5, -1])
    s_join = sim.t[-1]
    assert np.allclose(joined.sol(s_join - 1e-9), joined.sol(s_join + 1e-9), rtol=0, atol=1e-8)
    assert np.array_equal(joined.sol(0.5 * s_join), sim.sol(0.5 * s_join))


COAST_CFG = dict(m0_kg=3.0, tmax_N=1e-3, isp_s=1000.0, r_departure_m=100000e3, r_capture_m=750000e3)
"""A 12-day coast from GEO goes out past 100,000 km from the Earth and comes back inside
750,000 km of the Moon: three phases, as a transfer has."""


def _flown(throttle: float = 0.0, s_end: float = 12.0):
    """A DOP853 flight from GEO in the combined clock: coasting, or thrusting along the
    synodic velocity at ``throttle``. Returns (dense, s_end, controls)."""
    from scipy.integrate import solve_ivp

    def controls(t, state):
        return throttle, float(np.arctan2(state[3], state[2]))

    def f(_s, z):
        pi, th = controls(z[0], z[1:5])
        w = P.sundman_rate(z[1], z[2], 3.0)
        return np.concatenate([[w], w * P.rhs(z[0], z[1:6], 0.7, pi, th, 1e-3, 1000.0)])

    z0 = np.concatenate([[0.0], P.geo_departure(0.4, 1180.0), [3.0]])
    sol = solve_ivp(f, (0, s_end), z0, method="DOP853", rtol=1e-12, atol=1e-14, dense_output=True)
    return sol.sol, s_end, controls


def _laid(counts, throttle: float = 0.0):
    from formulations import lunar_mesh as LM
    from formulations import lunar_transfer as LT

    cfg = LT.TransferConfig(**COAST_CFG)
    dense, s_end, controls = _flown(throttle)
    return LM.lay_trajectory(dense, s_end, 3.0, controls, cfg, 0.7, counts), cfg


def _defects(guess, cfg):
    """Worst residual of each constraint family of the block loaded with ``guess``."""
    import pyomo.environ as pyo

    from formulations import lunar_transfer as LT

    m = pyo.ConcreteModel()
    m.b = pyo.Block()
    LT.build(m.b, cfg, LT.mesh_of(guess))
    LT.initialize(m.b, guess)

    def worst(comp):
        return max(abs(pyo.value(c.body) - pyo.value(c.upper)) for c in comp.values())

    names = ("interp", "simpson", "grav", "grav_c", "clock", "clock_c", "clock_e", "departure_end", "capture_start")
    return {name: worst(getattr(m.b, name)) for name in names}, m.b


@pytest.mark.solver
def test_hermite_simpson_defects_shrink_at_their_order_on_every_phase():
    """On an exact trajectory laid on the three phases the defects are truncation error only:
    halving every segment divides the midpoint (Hermite) defect by ~2^4 and the Simpson
    defect by ~2^5; clocks, gravity and the phase events hold exactly."""
    from formulations import lunar_transfer as LT

    coarse, _ = _defects(*_laid((10, 20, 10)))
    fine, block = _defects(*_laid((20, 40, 20)))
    for d in (coarse, fine):
        assert max(d[k] for k in ("grav", "grav_c", "clock", "clock_c", "clock_e")) < 1e-12
        assert d["departure_end"] < 1e-9 and d["capture_start"] < 1e-9
    assert coarse["interp"] / fine["interp"] > 12
    assert coarse["simpson"] / fine["simpson"] > 24
    assert fine["simpson"] < 1e-6
    sol = LT.solution(block)
    assert list(LT.mesh_of(sol).counts) == [20, 40, 20] and sol["S"].shape == (3,)


@pytest.mark.unit
def test_mesh_rejects_a_bad_layout_and_splits_within_phases():
    from formulations import lunar_transfer as LT

    mesh = LT.Mesh.uniform((2, 3, 1))
    assert mesh.boundaries == [2, 5] and list(mesh.counts) == [2, 3, 1]
    fine = mesh.split([1, 2, 1, 1, 3, 2])
    assert list(fine.counts) == [3, 5, 2] and np.allclose(np.bincount(fine.phase, weights=fine.ell), 1)
    assert np.allclose(fine.ell[:3], [0.5, 0.25, 0.25])
    with pytest.raises(ValueError):
        LT.Mesh(np.array([0, 2, 1]), np.array([1.0, 1.0, 1.0]))
    with pytest.raises(ValueError):
        LT.Mesh(np.array([0, 1, 2]), np.array([1.0, 0.5, 1.0]))


@pytest.mark.solver
def test_resample_keeps_the_nodes_and_interpolates_at_fourth_order():
    """Cutting every segment of an exact trajectory in two by the cubic Hermite interpolant
    keeps the old nodes exactly, and the new points' distance from the exact trajectory
    falls ~2^4-fold when the mesh it starts from is twice as fine."""
    from formulations import lunar_mesh as LM

    def error(counts):
        guess, cfg = _laid(counts)
        fine = LM.resample(guess, cfg, np.full(sum(counts), 2))
        exact, _ = _laid(tuple(2 * c for c in counts))
        assert np.array_equal(fine["x"][0::4], guess["x"][0::2]) and fine["x"].size == 4 * sum(counts) + 1
        return max(np.abs(fine[k] - exact[k]).max() for k in ("x", "y", "vx", "vy"))

    coarse, fine = error((10, 20, 10)), error((20, 40, 20))
    assert coarse / fine > 12 and fine < 1e-4


@pytest.mark.solver
def test_a_coarsened_capture_keeps_every_kept_node_the_impulse_and_maps_back_onto_its_mesh():
    """Merging an exact trajectory's capture segments three at a time: departure and cruise
    untouched, the merged mesh's nodes are the old ones, its midpoints old points, each
    phase's shares sum to 1, the impulse (throttle times regularized time) is kept, and
    :func:`pieces_within` gives back three old segments per merged one (fewer in the last)."""
    from formulations import lunar_mesh as LM
    from formulations import lunar_transfer as LT

    guess, cfg = _laid((10, 20, 10), throttle=0.4)
    guess["pi"] = LT.throttle_at_points(np.linspace(0.0, 1.0, 40))  # a throttle that varies
    c = LM.coarsened_capture(guess, cfg, 3)
    mesh, old = LT.mesh_of(c), LT.mesh_of(guess)
    assert mesh.counts.tolist() == [10, 20, 4]
    kept = 2 * 30 + 1  # every point of departure and cruise
    for k in ("x", "vy", "t", "mr", "th"):
        assert np.array_equal(c[k][:kept], guess[k][:kept]), k
    # a node's throttle is that of the segment it starts: the first capture node's is merged
    assert np.array_equal(c["pi"][: kept - 1], guess["pi"][: kept - 1])
    nodes = [30, 33, 36, 39, 40]
    assert np.array_equal(c["x"][2 * np.arange(30, 35)], guess["x"][2 * np.array(nodes)])
    # on a uniform mesh the middle of three segments is the middle segment's midpoint
    assert np.array_equal(c["y"][1::2][30:33], guess["y"][1::2][[31, 34, 37]])
    impulse = LT.segment_throttle(guess) @ LT.segment_ds(guess)
    assert LT.segment_throttle(c) @ LT.segment_ds(c) == pytest.approx(impulse, rel=1e-12)
    assert LM.pieces_within(mesh, old).tolist() == [1] * 30 + [3, 3, 3, 1]


@pytest.mark.unit
def test_refinement_pieces_grow_as_the_fourth_root_of_the_error_ratio():
    """Pieces grow as the fourth root of the error ratio (Hermite-Simpson's local error is
    fourth order in the step), capped at four a pass."""
    from formulations import lunar_mesh as LM

    assert list(LM.refine_pieces(np.array([0.5, 1.0, 15.0, 17.0, 1e6]))) == [1, 1, 2, 3, 4]


@pytest.mark.unit
def test_multipliers_carried_onto_a_refinement_name_every_constraint_and_keep_unsplit_ones():
    """Carrying a block's multipliers onto a refinement of its mesh names exactly the refined
    block's constraints; an unsplit segment and its nodes keep their values (the clock's
    scaled by its phase's count factor); a split segment's pieces keep its Simpson
    multipliers and share its midpoint ones, and its new nodes take the midpoint's over 2p;
    with nothing split nothing changes."""
    import pyomo.environ as pyo

    from formulations import lunar_mesh as LM
    from formulations import lunar_transfer as LT

    def names(mesh, kind):
        m = pyo.ConcreteModel()
        m.b = pyo.Block()
        LT.build(m.b, LT.TransferConfig(**COAST_CFG), mesh)
        return {c.name for c in m.component_data_objects(kind, active=True)}

    mesh = LT.Mesh.uniform((2, 3, 2))
    pieces = np.array([1, 1, 3, 1, 1, 2, 1])  # cruise's third segment (j = 2) in three
    old = {n: float(i + 1) for i, n in enumerate(sorted(names(mesh, pyo.Constraint)))}
    new = LM.carry_multipliers(old, mesh, pieces)
    fine = mesh.split(pieces)
    assert set(new) == names(fine, pyo.Constraint)
    assert LM.carry_multipliers(old, mesh, np.ones(7, int)) == old
    grow = fine.counts / mesh.counts  # (1, 5/3, 3/2)
    # segment 1 stays segment 1, segment 3 becomes segment 5; node 4 becomes node 6
    assert new["b.simpson[1,2]"] == old["b.simpson[1,2]"] and new["b.simpson[5,0]"] == old["b.simpson[3,0]"]
    assert new["b.grav[6,1]"] == old["b.grav[4,1]"] and new["b.interp[5,3]"] == old["b.interp[3,3]"]
    assert new["b.clock_c[5]"] == pytest.approx(old["b.clock_c[3]"] * grow[1])
    assert new["b.clock[6]"] == pytest.approx(old["b.clock[4]"] * grow[1])
    for q in (2, 3, 4):  # the pieces of segment 2
        assert new[f"b.simpson[{q},4]"] == old["b.simpson[2,4]"]
        assert new[f"b.interp[{q},4]"] == pytest.approx(old["b.interp[2,4]"] / 3)
        assert new[f"b.grav_c[{q},0]"] == pytest.approx(old["b.grav_c[2,0]"] / 3)
    assert sum(new[f"b.interp[{q},4]"] for q in (2, 3, 4)) == pytest.approx(old["b.interp[2,4]"])
    assert new["b.grav[3,0]"] == pytest.approx(old["b.grav_c[2,0]"] / 6)
    assert new["b.clock[4]"] == pytest.approx(old["b.clock_c[2]"] * grow[1] / 6)
    # the boundary conditions and the phase boundaries are not indexed by segment: kept
    assert new["b.arrival_band"] == old["b.arrival_band"] and new["b.clock_e[7]"] == pytest.approx(
        old["b.clock_e[5]"] * grow[1]
    )
    # bound multipliers go by variable name the same way
    bounds = {n: 1.0 for n in names(mesh, pyo.Var) if n.startswith(("b.pi[", "b.mr["))}
    moved = LM.carry_multipliers(bounds, mesh, pieces)
    assert set(moved) <= names(fine, pyo.Var) and moved["b.pi[3]"] == pytest.approx(1 / 3)


@pytest.mark.unit
def test_the_throttle_is_one_per_segment_through_layout_resample_and_controls():
    """A segment's throttle holds over the whole segment (its midpoint value); a node carries
    the next segment's; refining a segment gives every piece its throttle."""
    from formulations import lunar_mesh as LM
    from formulations import lunar_transfer as LT

    guess, cfg = _laid((4, 6, 4))
    pi_seg = np.linspace(0.0, 1.0, 14)
    guess["pi"] = LT.throttle_at_points(pi_seg)
    assert np.array_equal(LT.segment_throttle(guess), pi_seg) and guess["pi"][-1] == pi_seg[-1]
    assert np.array_equal(guess["pi"][0:-1:2], pi_seg)
    pi, _ = LT.segment_controls(guess["pi"], guess["th"], np.full(5, 3), np.linspace(0, 1, 5))
    assert np.all(pi == pi_seg[3])
    fine = LM.resample(guess, cfg, np.r_[np.full(7, 1), np.full(7, 3)])
    assert np.array_equal(LT.segment_throttle(fine), np.r_[pi_seg[:7], np.repeat(pi_seg[7:], 3)])


@pytest.mark.unit
def test_a_solution_publishes_the_thrust_angle_turning_the_short_way():
    """A whole turn the NLP put between two points (free for it: it sees cos and sin at the
    points only) is taken out, so the interpolant between the points does not sweep round."""
    import pyomo.environ as pyo

    from formulations import lunar_transfer as LT

    guess, cfg = _laid((2, 3, 2))
    m = pyo.ConcreteModel()
    m.b = pyo.Block()
    LT.build(m.b, cfg, LT.mesh_of(guess))
    LT.initialize(m.b, guess)
    m.b.th[4].set_value(pyo.value(m.b.th[4]) + 2 * math.pi)
    th = LT.solution(m.b)["th"]
    assert np.abs(np.diff(th)).max() < 1.0 and np.allclose(np.cos(th), np.cos(guess["th"]))


@pytest.mark.unit
def test_refinement_spends_the_correction_budget_where_the_error_is():
    """10,000 segments jumping 1e-5 m/s and 100 jumping 1e-3 (0.2 m/s in all, within half the
    1 m/s budget) are left alone and only the one over the 1 cm/s rule is cut, where an even
    spread of the budget (5e-5 m/s a segment) would have cut the 100 too; jumps whose sum,
    ties and all, would spend the budget are cut."""
    from formulations import lunar_verify as LV

    v = np.r_[np.full(10_000, 1e-5), np.full(100, 1e-3), [0.02]]
    jumps = {"velocity_ms": v, "position_km": np.zeros_like(v), "mass_rel": np.zeros_like(v)}
    ratio = LV.Tolerance().error_ratio(jumps)
    assert list(np.flatnonzero(ratio > 1)) == [10_100]
    assert ratio[-1] == pytest.approx(2.0) and ratio[10_000] == pytest.approx(1e-3 / 1e-2)
    v[10_000:10_100] = 6e-3  # 0.6 m/s more: now these are cut too, the bulk still not
    ratio = LV.Tolerance().error_ratio(jumps)
    assert list(np.flatnonzero(ratio > 1)) == list(range(10_000, 10_101))
    assert ratio[0] == pytest.approx(1e-5 / (0.5 / v.size))


@pytest.mark.solver
def test_segment_jumps_measure_the_distance_from_the_dynamics():
    """Nodes sampled from an exact DOP853 flight have no jump above the two integrations'
    own error (rtol 1e-12 on a state of ~1 DU: millimetres); moving one node's
    velocity by 1e-6 DU/TU shows up in the segment that ends there (by that amount) and
    the one that starts there, nowhere else; the vectorized RK4 estimate agrees."""
    from formulations import lunar_verify as LV

    guess, cfg = _laid((10, 20, 10))
    j = LV.segment_jumps(guess, cfg)
    assert j["position_km"].max() < 1e-5 and j["velocity_ms"].max() < 1e-6 and j["mass_rel"].max() < 1e-12
    bad = {**guess, "vx": guess["vx"].copy()}
    bad["vx"][2 * 10] += 1e-6
    j = LV.segment_jumps(bad, cfg)
    assert j["velocity_ms"][9] == pytest.approx(1e-6 * P.VU, rel=1e-3)
    assert j["position_km"][10] > 1e-3 and np.delete(j["velocity_ms"], [9, 10]).max() < 1e-6
    fast = LV.fast_segment_errors(bad, cfg)
    assert np.allclose(fast["velocity_ms"], j["velocity_ms"], atol=1e-6)


@pytest.mark.solver
def test_thrust_dv_bound_holds_on_a_flown_trajectory_and_catches_made_up_energy():
    """Thrusting along the velocity, the Jacobi bound is below the thrust delta-V and close
    to it; a coast whose later nodes are sped up (energy from nowhere: no thrust, mass kept)
    has a bound above its zero thrust delta-V, which the verification rule reports."""
    from formulations import lunar_verify as LV

    guess, cfg = _laid((10, 20, 10), throttle=1.0)
    dv = LV.thrust_dv(guess, cfg)
    bound = LV.thrust_dv_bound(guess, cfg)["bound_ms"]
    assert 0.8 * dv < bound <= dv and dv > 5.0
    coast, cfg = _laid((10, 20, 10))
    cheat = {**coast, "vx": coast["vx"].copy(), "vy": coast["vy"].copy()}
    cheat["vx"][40:] *= 1.001
    cheat["vy"][40:] *= 1.001
    assert LV.thrust_dv(cheat, cfg) == 0.0
    check = LV.verify(cheat, cfg)
    assert check["thrust_dv_bound_ms"] > 0.1
    failures = LV.Tolerance().failures({**check, "mf_m0_change_last_refinement": 0.0})
    assert any("below the Jacobi bound" in f for f in failures) and any("velocity jump" in f for f in failures)
    # a transfer whose refinement ran out before the every-segment split is not verified
    assert any("no every-segment split" in f for f in LV.Tolerance().failures(check))


@pytest.mark.unit
def test_table3_check_counts_only_verified_transfers(catalog):
    """A transfer that failed its segment-by-segment verification is an error study: its
    Table 3 rows are open with the reason, never a number; a verified one is a number, with
    the verification's figures in the note."""
    from sizing.baselines import Context, reconcile_one
    from sizing.results import StudyResult

    summary = {
        "dv0_kms": 1.18,
        "transfer_days": 160.0,
        "mf_m0": 0.955,
        "m0_kg": 3.0,
        "isp_s": 1000.0,
        "mesh_segments": 6000,
        "mesh_passes": 4,
        "max_position_jump_km": 0.02,
        "max_velocity_jump_ms": 0.004,
        "correction_dv_ms": 0.6,
        "mf_m0_change_last_refinement": 2e-5,
        "thrust_dv_ms": 451.0,
        "thrust_dv_bound_ms": 300.0,
    }
    good = StudyResult("lunar-transfer-3kg", "lunar", "optimal", summary)
    # the paper-time transfer is in the default run: here it failed, so the free-time one counts
    untimed = StudyResult("lunar-transfer-3kg-paper-time", "lunar", "error", summary, message="not verified")

    def alone(res):
        return {"lunar-transfer-3kg": res, "lunar-transfer-3kg-paper-time": untimed}

    rec = reconcile_one(catalog.baselines["lun.t3_3kg_mf_m0"], Context(catalog, results=alone(good)))
    assert rec.status == "reproduced" and rec.model == pytest.approx(0.955)
    assert "correction delta-V 0.6 m/s" in rec.note and "Jacobi bound 300" in rec.note
    assert "less of m0 than the paper" in rec.note and "paper's ratio needs" not in rec.note
    # where the paper's ratio asks for less thrust than the trajectory's own bound, the note says so
    tight = dataclasses.replace(good, summary={**summary, "thrust_dv_bound_ms": 420.0})
    rec = reconcile_one(catalog.baselines["lun.t3_3kg_mf_m0"], Context(catalog, results=alone(tight)))
    assert "The paper's ratio needs 410.5 m/s of thrust, below this trajectory's Jacobi bound of 420.0" in rec.note
    bad = StudyResult(
        "lunar-transfer-3kg",
        "lunar",
        "error",
        summary,
        message="verification failed: m/s correction delta-V 42.3 exceeds 1",
    )
    rec = reconcile_one(catalog.baselines["lun.t3_3kg_mf_m0"], Context(catalog, results=alone(bad)))
    assert rec.status == "open" and rec.model is None and "verification failed" in rec.note
    # with the verified transfer at the paper's time in the run, the ratio compares like with like
    timed = StudyResult(
        "lunar-transfer-3kg-paper-time", "lunar", "optimal", {**summary, "transfer_days": 155.7, "mf_m0": 0.9412}
    )
    both = {"lunar-transfer-3kg": good, "lunar-transfer-3kg-paper-time": timed}
    rec = reconcile_one(catalog.baselines["lun.t3_3kg_mf_m0"], Context(catalog, results=both))
    assert rec.model == pytest.approx(0.9412) and "at the paper's 155.7 d: m_f/m_0 0.9412" in rec.note
    assert "with the time free in [100, 240] d (lunar-transfer-3kg): 0.9550 at 160.0 d" in rec.note
    assert "0.0178 less of m0 than the paper at the same time" in rec.note
    # a paper-time transfer that failed its verification leaves the free-time comparison
    failed = dataclasses.replace(timed, status="error", message="verification failed")
    rec = reconcile_one(
        catalog.baselines["lun.t3_3kg_mf_m0"],
        Context(catalog, results={"lunar-transfer-3kg": good, "lunar-transfer-3kg-paper-time": failed}),
    )
    assert rec.model == pytest.approx(0.955) and "paper's 155.7" not in rec.note
    # the other Table 3 rows stay the free-time transfer's
    rec = reconcile_one(catalog.baselines["lun.t3_3kg_days"], Context(catalog, results=both))
    assert rec.model == pytest.approx(160.0)
    # its time is explained where the run shows it: lunar-transfer-3kg continues from the
    # paper-time transfer (data/scenarios), which is verified, and freeing the time kept more mass
    late = dataclasses.replace(good, summary={**summary, "transfer_days": 185.2})
    rec = reconcile_one(
        catalog.baselines["lun.t3_3kg_days"],
        Context(catalog, results={"lunar-transfer-3kg": late, "lunar-transfer-3kg-paper-time": timed}),
    )
    assert rec.status == "explained" and rec.model == pytest.approx(185.2), rec.note
    assert "moves to 185.2 d and keeps 0.0138 more of m0" in rec.note
    assert "The paper's times (155.7 d and 156 d) sit within a day of its initial guess's 155 d" in rec.note
    # ... and not where freeing it lost mass, nor without the paper-time transfer verified
    worse = dataclasses.replace(timed, summary={**timed.summary, "mf_m0": 0.96})
    for paper_time in (worse, failed):
        rec = reconcile_one(
            catalog.baselines["lun.t3_3kg_days"],
            Context(catalog, results={"lunar-transfer-3kg": late, "lunar-transfer-3kg-paper-time": paper_time}),
        )
        assert rec.status == "open" and "moves to" not in rec.note, rec.note
    # a run without the paper-time transfer (`--scenario lunar-transfer-3kg`) still evaluates the row
    rec = reconcile_one(catalog.baselines["lun.t3_3kg_days"], Context(catalog, results={"lunar-transfer-3kg": late}))
    assert rec.status == "open" and rec.model == pytest.approx(185.2), rec.note
    # a transfer solved with its time fixed at the upper bound says whether the bound binds
    for gain, says in ((4e-5, "binds (one more day would add 4e-05 of m_f/m_0)"), (-1e-5, "does not bind")):
        at_bound = {**summary, "transfer_days": 240.0, "time_pinned_at_bound": True}
        pinned = dataclasses.replace(
            good, summary={**at_bound, "mf_m0_gain_per_day_at_bound": gain, "time_bound_binds": gain > 0}
        )
        rec = reconcile_one(catalog.baselines["lun.t3_3kg_days"], Context(catalog, results=alone(pinned)))
        assert rec.model == pytest.approx(240.0) and f"its 240 d upper bound, which {says}" in rec.note, rec.note


@pytest.mark.solver
def test_report_shows_a_transfers_verification(tmp_path, catalog):
    """The report's lunar pieces from a transfer's result: the Table 3 row with the rule's
    figures, the mesh passes, the nodes with their phase, and the jumps figure as a PNG."""
    from formulations import lunar_verify as LV
    from sizing.report import figures
    from sizing.report.sections import lunar as sections_lunar
    from sizing.results import StudyResult
    from sizing.studies import lunar

    sol, cfg = _laid((10, 20, 10))
    check = LV.verify(sol, cfg)
    jumps = check.pop("jumps")
    summary = {
        **lunar.summarize(sol, cfg),
        **{k: v for k, v in check.items() if k != "bound_phases"},
        "mf_m0_change_last_refinement": 0.0,
        "mesh_passes": 1,
        "nlp_iterations": 0,
    }
    passes = [
        {
            "pass": 1,
            "kind": "split",
            "segments": 40,
            "iterations": 0,
            "wall_s": 0.0,
            "start": "cold",
            "mf_m0": 1.0,
            "max_position_jump_km": 0.0,
            "max_velocity_jump_ms": 0.0,
            "correction_dv_ms": 0.0,
            "segments_over_tolerance": 0,
        }
    ]
    nodes = lunar.nodes(sol, cfg)
    res = StudyResult(
        "coast",
        "lunar",
        "optimal",
        summary,
        sections={"nodes": nodes, "segments": lunar.segment_table(sol, jumps), "solver": {"passes": passes}},
    )
    (row,) = sections_lunar._table3_lunar(catalog, [res])
    (check,) = sections_lunar._table3_verification([res])
    assert check["segments"] == 40 and check["correction_dv_ms"] == pytest.approx(jumps["velocity_ms"].sum())
    # the paper's row beside a transfer of a paper mass, from the baselines
    paper = catalog.baselines
    if round(summary["m0_kg"], 3) == 3.0:
        assert row["paper_mf_m0"] == float(paper["lun.t3_3kg_mf_m0"].value)
    (heavy,) = sections_lunar._table3_lunar(catalog, [dataclasses.replace(res, summary={**summary, "m0_kg": 6.5})])
    want = tuple(float(paper[f"lun.t3_65kg_{k}"].value) for k in ("dv0", "days", "mf_m0"))
    assert (heavy["paper_dv0_kms"], heavy["paper_days"], heavy["paper_mf_m0"]) == want and want[2] < 0.9
    assert sections_lunar._mesh_passes(res)[0]["segments"] == 40
    assert nodes["phase"][0] == "departure" and nodes["phase"][-1] == "capture" and len(nodes["phase"]) == 81
    assert nodes["phase"][20] == "cruise" and nodes["s"][20] == 0.0 and nodes["s"][19] > 0
    # a transfer from a stored start says where the start came from and how it was made
    from sizing.report.document import Document

    doc = Document("t")
    sections_lunar._stored_start(doc, res)
    assert doc.items == []
    made = {"file": "transfers/coast.npz", "date": "2026-12-16", "nlp_iterations": 2581, "nlp_wall_s": 5700.0}
    stored = dataclasses.replace(
        res, sections={**res.sections, "solver": {"passes": passes, "stored_start": {**made, "passes": passes}}}
    )
    sections_lunar._stored_start(doc, stored)
    resumed = dataclasses.replace(
        res, sections={**res.sections, "solver": {"passes": passes, "resumed_from": ["mesh pass 3 (5119 segments)"]}}
    )
    sections_lunar._stored_start(doc, resumed)
    page = doc.html()
    assert (
        "was solved in 2 runs: it resumed from the checkpoint or the stored progress of a stopped solve "
        "(mesh pass 3 (5119" in page
    )
    assert "started from the stored verified transfer <code>transfers/coast.npz</code>, made 2026-12-16" in page
    assert (
        "in 2581 IPOPT iterations (95 min of IPOPT wall time" in page
        and "How the stored start of coast was made" in page
    )
    fig = figures.lunar_jumps(res)
    fig.savefig(tmp_path / "jumps.png")
    assert (tmp_path / "jumps.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # Fig. 2 has the Moon-centred capture panel; Fig. 3 tells a fixed-time transfer from a free one
    fig = figures.lunar_trajectory(res)
    assert [ax.get_title() for ax in fig.axes][2] == "capture: Moon-centred synodic frame"
    fixed = dataclasses.replace(res, summary={**summary, "fixed_time": True})
    labels = [t.get_text() for t in figures.lunar_controls([res, fixed]).axes[0].get_legend().get_texts()]
    days = summary["transfer_days"]
    assert labels == [f"{cfg.m0_kg:g} kg, {days:.1f} d", f"{cfg.m0_kg:g} kg, {days:.1f} d (time fixed)"]


@pytest.mark.unit
def test_bad_scan_window_is_an_input_error(catalog):
    import dataclasses

    from sizing.errors import InputError
    from sizing.scenario import load_scenarios
    from sizing.studies import lunar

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

    (scn,) = load_scenarios(DATA, catalog, ["lunar-transfer-6p5kg"])
    scn = dataclasses.replace(scn, transfer=dataclasses.replace(scn.transfer, continue_from="lps-chain"))
    transfer = StudyResult("lunar-transfer-6p5kg@6.2007kg", "lunar", "optimal", {"m0_kg": 6.2007})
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


def _converge_pass_again() -> dict:
    """The stored 3 kg transfer's first mesh (1670 segments) solved again from its point for
    its multipliers, then a ``converge`` pass from that optimum and its multipliers: what the
    test below asserts on."""
    import tempfile
    from pathlib import Path

    from formulations import lunar_transfer as lt
    from sizing import transfer_store
    from sizing.catalog import load_catalog
    from sizing.scenario import load_scenarios
    from sizing.studies import lunar

    catalog = load_catalog(DATA)
    (scn,) = load_scenarios(catalog.root, catalog, ["lunar-transfer-3kg"])
    cfg = lunar.config(scn, catalog)
    coarse = transfer_store.find(catalog.root, cfg).coarse
    with tempfile.TemporaryDirectory(prefix="sizing-test-converge-") as logs:
        limits = dict(max_iter=100, tol=scn.solver.tol, time_limit_s=600, log_dir=Path(logs))
        m, first, _ = lunar.solve_collocation(cfg, coarse, options=lunar.RESAMPLED_START, **limits)
        out = {"first": (first.ok, first.status), "stored_mf": float(coarse["mr"][-1])}
        if first.ok:
            optimum = lt.solution(m.transfer)
            m, again, _ = lunar.solve_collocation(
                cfg, optimum, multipliers=first.multipliers, options=lunar.CONVERGE_START, **limits
            )
            out.update(again=(again.ok, again.status, again.iterations), mf=float(m.transfer.mf()))
            out["optimum_mf"] = float(optimum["mr"][-1])
    return out


# two solves of a minute or so, on the background's core while the tests before this run
in_background("lunar-converge-pass", _converge_pass_again, late=True)


@pytest.mark.solver
def test_a_converge_pass_keeps_an_optimum_with_the_scaled_objective(background):
    """A ``converge`` pass (``CONVERGE_START``, with ``OBJECTIVE_SCALING``) from an optimum's
    own point and multipliers finds it optimal again at once and keeps its m_f/m_0: the
    scaling changes how IPOPT steps, not the problem. The optimum is the stored 3 kg
    transfer's first mesh (1670 segments), solved again from its point for its multipliers."""
    from sizing.studies import lunar

    got = background("lunar-converge-pass")
    assert got["first"][0], got["first"]
    assert lunar.CONVERGE_START["obj_scaling_factor"] == lunar.OBJECTIVE_SCALING > 1
    ok, status, iterations = got["again"]
    assert ok and iterations <= 30, (status, iterations)
    # the scaled barrier holds the throttles nearer their bounds: no less mass than the
    # unscaled re-solve (0.953958), and within 1e-5 of the stored optimum (0.953960)
    assert got["mf"] >= got["optimum_mf"] - 1e-9
    assert abs(got["mf"] - got["stored_mf"]) <= 1e-5


@pytest.mark.unit
@pytest.mark.parametrize("helps", [True, False])
def test_a_time_at_its_upper_bound_is_pinned_and_a_days_worth_is_read_from_the_multipliers(catalog, tmp_path, helps):
    """A free-time start ending at the upper time bound is solved with the time fixed there
    (``time_pinned``); ``time_bound_gain`` reads what one more day is worth from IPOPT's
    multipliers, the time constraint's and the time variables' bounds together (both hold
    the last node at the bound). Checked on a block with the transfer's names whose m_f/m_0
    is known in closed form: mr = 1 - 1/(1 + t_f) (more time helps) or 1/(1 + t_f)."""
    import dataclasses

    import pyomo.environ as pyo

    from formulations.core import pbrfbp as P
    from formulations.core.constants import DAY
    from sizing.scenario import load_scenarios
    from sizing.solvers import solve_nlp
    from sizing.studies import lunar

    (scn,) = load_scenarios(catalog.root, catalog, ["lunar-transfer-6p5kg"])
    cfg = lunar.config(scn, catalog)
    lo, hi = cfg.tf_days
    assert lo < hi
    at = {"t": np.array([0.0, hi * DAY / P.TU])}
    short = {"t": np.array([0.0, (hi - 10 * lunar.PIN_TOL_DAYS) * DAY / P.TU])}
    assert lunar.time_pinned(cfg, at).tf_days == (hi, hi)
    assert lunar.time_pinned(cfg, short) is cfg
    fixed = dataclasses.replace(cfg, tf_days=(156.0, 156.0))
    assert lunar.time_pinned(fixed, at) is fixed

    T = 2.0  # TU
    m = pyo.ConcreteModel()
    b = m.transfer = pyo.Block()
    b.t = pyo.Var([0, 1], bounds=(0.0, T), initialize=0.5)
    b.t_c = pyo.Var([0], bounds=(0.0, T), initialize=0.5)
    b.mr = pyo.Var(bounds=(0.0, 1.0), initialize=0.5)
    b.start = pyo.Constraint(expr=b.t[0] == 0)
    b.mid = pyo.Constraint(expr=b.t_c[0] == 0.5 * (b.t[0] + b.t[1]))
    gained = 1 - 1 / (1 + b.t[1]) if helps else 1 / (1 + b.t[1])
    b.mass = pyo.Constraint(expr=b.mr == gained)
    b.tf_fixed = pyo.Constraint(expr=b.t[1] == T)
    b.obj = pyo.Objective(expr=-b.mr)
    res = solve_nlp(m, name="test-time-gain", log_dir=tmp_path, keep_multipliers=True)
    assert res.ok, res.status
    per_day = (1 if helps else -1) / (1 + T) ** 2 / (P.TU / DAY)
    assert lunar.time_bound_gain(res.multipliers) == pytest.approx(per_day, rel=1e-6)


@pytest.mark.unit
def test_the_report_says_which_passes_pinned_the_time_and_whether_the_bound_binds():
    from sizing.report.document import Document
    from sizing.report.sections import lunar as sections_lunar
    from sizing.results import StudyResult

    passes = [{"pass": 17, "mf_m0": 0.9447}, {"pass": 18, "mf_m0": 0.9448, "time_pinned_days": 240.0}]
    for gain, says in ((4e-5, "binds and the transfer is a KKT point"), (-1e-5, "does not bind")):
        summary = {
            "time_pinned_at_bound": True,
            "mf_m0_gain_per_day_at_bound": gain,
            "time_bound_binds": gain > 0,
            "transfer_days": 240.0,
        }
        r = StudyResult("t", "lunar", "optimal", summary, sections={"solver": {"passes": passes}})
        doc = Document("t")
        sections_lunar._time_bound(doc, r)
        text = doc.markdown()
        assert "ends at its upper time bound, 240.0 d: passes 18 started there" in text and says in text, text
        assert sections_lunar._pass_rows(passes)[1]["time_pinned_days"] == 240.0
    doc = Document("t")
    sections_lunar._time_bound(doc, StudyResult("t", "lunar", "optimal", {"time_pinned_at_bound": False}))
    assert "upper time bound" not in doc.markdown()
    assert "time_pinned_days" not in sections_lunar._pass_rows(passes[:1])[0]
    # a bound that did not bind, freed again: the passes after it are free, and the page says so
    freed = [*passes, {"pass": 19, "mf_m0": 0.9450, "time_freed_from_days": 240.0}]
    r = StudyResult("t", "lunar", "optimal", {"transfer_days": 221.4}, sections={"solver": {"passes": freed}})
    doc = Document("t")
    sections_lunar._time_bound(doc, r)
    text = doc.markdown()
    assert "passes 18 were solved with the time fixed there" in text and "from pass 19 on the time is free" in text
    assert "takes 221.4 d" in text and "ends at its upper time bound" not in text, text
    assert [p["time_freed_from_days"] for p in sections_lunar._pass_rows(freed)] == [None, None, 240.0]


@pytest.mark.unit
def test_a_pinned_optimum_whose_bound_does_not_bind_frees_the_time():
    """``refine`` frees the time again after a pass pinned at its bound (``time_pinned``) that
    converged with multipliers saying one more day loses mass; not after one that gains
    from the bound, one that stopped short (its multipliers are not a KKT point's), or one
    whose time was free."""
    from sizing.solvers import Multipliers
    from sizing.studies import lunar

    def mult(d_obj):  # IPOPT's d(objective)/d(bound) on the time constraint, objective -m_f/m_0
        return Multipliers(constraints={"transfer.tf_fixed": d_obj}, lower={}, upper={})

    pinned = {"time_pinned_days": 240.0, "converged": True}
    assert lunar.time_bound_gain(mult(1e-3)) < 0 < lunar.time_bound_gain(mult(-1e-3))
    assert lunar.bound_released(pinned, mult(1e-3))
    assert not lunar.bound_released(pinned, mult(-1e-3))
    assert not lunar.bound_released({**pinned, "converged": False}, mult(1e-3))
    assert not lunar.bound_released({"converged": True}, mult(1e-3))
    assert not lunar.bound_released(pinned, None)


@pytest.mark.unit
def test_the_report_names_the_transfers_left_out_of_its_run(catalog):
    """A transfer scenario not in the run (``in_default_report = false``) is named under the
    lunar section with how to add it; one that solves no transfer is not, and none left out
    says nothing."""
    from sizing.report.document import Document
    from sizing.report.sections import lunar as sections_lunar
    from sizing.scenario import load_scenarios

    every = {s.name: s for s in load_scenarios(DATA, catalog)}
    out = [
        dataclasses.replace(every["lunar-transfer-4p5kg"], in_default_report=False),
        dataclasses.replace(every["escape-spiral-10w"], in_default_report=False),
    ]
    for left_out, says in ((out, True), ([], False)):
        doc = Document("t")
        sections_lunar._lunar_section(doc, catalog, [], [], left_out)
        text = doc.markdown()
        assert ("Not in this run: `lunar-transfer-4p5kg` (`in_default_report = false`)" in text) == says, text
        assert "escape-spiral-10w" not in text and ("`sizing report --all` adds them" in text) == says
    # a run of chosen scenarios leaves out default-report ones too: named, not flagged
    doc = Document("t")
    sections_lunar._lunar_section(doc, catalog, [], [], [every["lunar-transfer-3kg"], *out])
    text = doc.markdown()
    assert "Not in this run: `lunar-transfer-3kg`, `lunar-transfer-4p5kg` (`in_default_report = false`)." in text


@pytest.mark.unit
def test_the_best_start_is_the_converged_one_keeping_the_most_mass():
    """``best_start`` keeps the start whose first-mesh optimum keeps the most mass: a start
    that did not converge is never chosen however much its last iterate kept, a later start
    must beat an earlier one to replace it, and with none converged there is no choice (the
    refinement then starts from the first captured guess)."""
    from sizing.studies import lunar

    def rec(mf):
        return {"mf_m0": mf}

    assert lunar.chosen_start([rec(0.9527), rec(0.9525)]) == 0
    assert lunar.chosen_start([rec(None), rec(0.9501), rec(0.9526)]) == 2
    assert lunar.chosen_start([rec(0.9526), rec(0.9526)]) == 0
    assert lunar.chosen_start([rec(None), rec(None)]) is None
    assert lunar.chosen_start([]) is None


@pytest.mark.unit
def test_before_the_split_a_stopped_pass_is_converged_and_the_rule_checked_again():
    """``before_split``: refinement while segments are over the rule and passes are left; a
    mesh within the rule from a stopped pass is converged on that mesh first, and when that
    optimum moves segments over the rule, the refinement goes on (it is not split as it is);
    a converge pass that stops too is handed on to the split."""
    from sizing.studies import lunar

    stopped = {"converged": False, "kind": "refine"}
    done = {"converged": True, "kind": "refine"}
    assert lunar.before_split([done], True, None, 5) == "refine"
    assert lunar.before_split([done] * 5, True, None, 5) == "unmeasured"
    assert lunar.before_split([done], False, None, 5) == "split"
    assert lunar.before_split([done, stopped], False, None, 5) == "converge"
    converged = {"converged": True, "kind": "converge"}
    # the converge pass (pass 3) moved segments over the rule: refine again, not split
    assert lunar.before_split([done, stopped, converged], True, 3, 5) == "refine"
    assert lunar.before_split([done, stopped, converged], False, 3, 5) == "split"
    assert lunar.before_split([done, stopped, {**converged, "converged": False}], False, 3, 5) == "split"
    # a later stopped refinement is converged in its turn
    assert lunar.before_split([done, stopped, converged, stopped], False, 3, 5) == "converge"


@pytest.mark.unit
def test_a_split_piece_starts_from_its_point_alone_and_from_its_multipliers_only_after_a_failed_run():
    """``pass_starts`` for the every-segment split: the point alone first (RESAMPLED_START, no
    multipliers, no trial limit), then the kept split's multipliers (CONVERGE_START) when it
    has them; a converge pass in the same order, each held to the fixed-barrier rule. And
    ``start_taken``: the multipliers are tried only when the point's run fails."""
    from sizing.solvers import Multipliers
    from sizing.studies import lunar

    mult = Multipliers({"transfer.tf": 1.0}, {}, {})
    point, warm = lunar.pass_starts("split", mult, True, False, "kept")
    assert point == (None, lunar.RESAMPLED_START, None, "kept", None)
    assert warm == (mult, lunar.CONVERGE_START, None, "warm", None)
    assert lunar.pass_starts("split", None, True, False, "resampled") == [
        (None, lunar.RESAMPLED_START, None, "resampled", None)
    ]
    held = lunar.FIXED_BARRIER_DIVERGENCE
    assert [s[1:4] for s in lunar.pass_starts("converge", mult, True, False, "kept")] == [
        (lunar.RESAMPLED_START, held, "point"),
        (lunar.CONVERGE_START, held, "warm"),
    ]
    # which run a pass takes: the split's point start when it stops at its limit, however far
    # from feasible (a piece); when it fails otherwise, the pass goes on to the multipliers
    from sizing.solvers import SolveResult

    stopped = SolveResult("error", "maxIterations", 300, 1.0, "", extra={"last_iterate": True, "inf_pr": 0.5})
    diverged = SolveResult("error", "diverged", 50, 1.0, "")
    optimal = SolveResult("optimal", "optimal", 40, 1.0, "")
    assert lunar.start_taken("split", stopped, trial=None, warm=False, last=False)
    assert not lunar.start_taken("split", diverged, trial=None, warm=False, last=False)
    assert lunar.start_taken("split", diverged, trial=None, warm=True, last=True)  # its last start
    assert not lunar.start_taken("split", stopped, trial=None, warm=True, last=False)
    assert not lunar.start_taken("converge", stopped, trial=None, warm=False, last=False)
    feasible = SolveResult("error", "maxIterations", 300, 1.0, "", extra={"last_iterate": True, "inf_pr": 1e-3})
    assert lunar.start_taken("refine", feasible, trial=None, warm=True, last=False)
    assert not lunar.start_taken("refine", feasible, trial=100, warm=True, last=False)  # a trial must converge
    assert lunar.start_taken("refine", optimal, trial=100, warm=True, last=False)


@pytest.mark.solver
def test_the_same_transfer_nlp_solved_twice_takes_the_same_path_to_the_last_bit(tmp_path):
    """Run to run, IPOPT on one NLP lands on the same iterate bit for bit
    (``sizing.solvers.REPRODUCIBLE``): measured on 2026-12-22 on this 700-segment transfer,
    8 iterations, MUMPS's automatic ordering left every one of its 14,716 variables
    different in four runs of four; with AMD none. On the stored 3 kg paper-time transfer's
    5691-segment NL, two IPOPT runs of it side by side printed the same 55 iterations, and
    its NL was byte for byte the same under three hash seeds."""
    import pyomo.environ as pyo

    from sizing.studies import lunar

    start, cfg = _laid((200, 300, 200))
    runs = []
    for k in range(2):
        m, res, _ = lunar.solve_collocation(
            cfg,
            start,
            max_iter=8,
            tol=1e-8,
            time_limit_s=600,
            log_dir=tmp_path,
            name=f"twice{k}",
            load_last_iterate=True,
        )
        assert res.iterations == 8 or res.extra.get("last_iterate"), res.status
        runs.append(np.array([pyo.value(v) for v in m.component_data_objects(pyo.Var)]))
    assert runs[0].size > 14000 and np.all(np.isfinite(runs[0]))
    assert np.array_equal(runs[0], runs[1]), int(np.sum(runs[0] != runs[1]))
