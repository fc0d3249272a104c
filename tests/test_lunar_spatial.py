"""The spatial lunar transfer (formulations.lunar_spatial): its planar special case, its
dynamics against an independent propagation, and a target plane reached."""

from __future__ import annotations

import numpy as np
import pytest

from tests.conftest import in_background
from tests.test_lunar_casadi import _point


def _residuals(nlp, sol):
    f, g = (np.asarray(v).ravel() for v in nlp.functions()(nlp.pack(sol)))
    return f, g


@pytest.mark.unit
def test_in_the_plane_the_spatial_nlp_has_the_planar_residuals_and_objective():
    from formulations import lunar_casadi as lc
    from formulations import lunar_spatial as ls
    from formulations import lunar_transfer as lt

    guess, cfg = _point()
    mesh = lt.mesh_of(guess)
    planar = lc.TransferNLP(cfg, mesh)
    space = lc.TransferNLP(ls.spatial(cfg, inclination_rad=0.0, raan_rad=1.3), mesh)
    f2, g2 = _residuals(planar, guess)
    f3, g3 = _residuals(space, guess)  # lifted: z = vz = beta = 0
    n = mesh.n_segments
    r2, r3 = g2[: 12 * n].reshape(n, 12), g3[: 16 * n].reshape(n, 16)
    rows = [ls.STATES.index(k) for k in lt.STATES]
    assert np.abs(r2).max() > 1e-4  # no solution: every term is exercised
    assert np.abs(r3[:, rows] - r2[:, :6]).max() < 1e-12
    assert np.abs(r3[:, [8 + k for k in rows]] - r2[:, 6:]).max() < 1e-12
    assert np.abs(r3[:, [2, 5, 10, 13]]).max() == 0.0  # z and vz stay in the plane
    for name in lt.BOUNDARY:
        assert abs(g3[space.boundary_index(name)] - g2[planar.boundary_index(name)]) < 1e-12, name
    for name in ("z0", "vz0", "circ_z", "in_plane"):
        assert g3[space.boundary_index(name)] == 0.0, name
    assert f3[0] == f2[0]
    # out of the plane the same point breaks the new plane's conditions
    tilted = lc.TransferNLP(ls.spatial(cfg, inclination_rad=0.5, raan_rad=1.3), mesh)
    _, g4 = _residuals(tilted, guess)
    assert abs(g4[tilted.boundary_index("in_plane")]) > 1e-3


@pytest.mark.unit
def test_the_spatial_derivative_is_the_independent_right_hand_side():
    """The collocation's d/dt of the states (lunar_spatial._g over accel_gravity) against
    pbrfbp.rhs_spatial at a point well out of the plane, thrusting up and sideways."""
    from formulations import lunar_spatial as ls
    from formulations import lunar_transfer as lt
    from formulations.core import pbrfbp as P

    cfg = ls.spatial(lt.TransferConfig(m0_kg=3.0, tmax_N=1e-3, isp_s=1000.0), 0.7, 0.2)
    x, y, z, vx, vy, vz, mr, t = 0.6, 0.3, 0.15, -0.2, 0.4, 0.1, 0.93, 2.0
    th, beta, pi, phi0 = 0.8, -0.4, 0.6, 1.1
    ax, ay, az = P.accel_gravity(x, y, t, phi0, z=z)
    g = ls._g(ax, ay, az, vx, vy, vz, mr, th, beta, pi, cfg)
    ref = P.rhs_spatial(t, np.array([x, y, z, vx, vy, vz, mr * cfg.m0_kg]), phi0, pi, th, beta, cfg.tmax_N, cfg.isp_s)
    assert np.allclose(g[:6], ref[:6], rtol=1e-13, atol=0)
    assert g[6] * cfg.m0_kg == pytest.approx(ref[6], rel=1e-13)
    assert g[7] == 1.0


def _flown(cfg, ds: float, n: int, controls):
    """``n`` segments of length ``ds`` (in the cruise clock's s) of a thrusting arc well out of
    the Earth-Moon plane, flown by DOP853 on pbrfbp.rhs_spatial: the values at every node and
    midpoint, in the layout of the spatial NLP's points."""
    from scipy.integrate import solve_ivp

    from formulations.core import pbrfbp as P

    pi, th, beta, phi0 = controls

    def f(s, y):
        rate = cfg.clock(1, y[1], y[2], z=y[3])
        return rate * np.concatenate([[1.0], P.rhs_spatial(y[0], y[1:], phi0, pi, th, beta, cfg.tmax_N, cfg.isp_s)])

    y0 = [0.3, 0.55, 0.42, 0.08, -0.35, 0.28, 0.12, 0.97 * cfg.m0_kg]  # t, x, y, z, vx, vy, vz, m
    s = np.linspace(0.0, n * ds, 2 * n + 1)
    y = solve_ivp(f, (0.0, s[-1]), y0, method="DOP853", rtol=1e-13, atol=1e-15, t_eval=s).y
    t, x, yy, z, vx, vy, vz, m = y
    pts = np.array([x, yy, z, vx, vy, vz, m / cfg.m0_kg, t, np.full_like(t, th), np.full_like(t, beta)]).T
    return pts


@pytest.mark.unit
def test_the_spatial_collocation_residuals_of_a_flown_arc_vanish_at_fourth_order():
    """The spatial segment function (dynamics, three-dimensional clock, Hermite-Simpson) on an
    arc flown by an independent integrator: its residuals are the method's truncation error,
    which halving the segments cuts 16 to 32 times; a wrong term of the dynamics would leave
    a residual of the segment's length itself."""
    from formulations import lunar_casadi as lc
    from formulations import lunar_spatial as ls
    from formulations import lunar_transfer as lt

    cfg = ls.spatial(lt.TransferConfig(m0_kg=3.0, tmax_N=30e-3, isp_s=1000.0), 0.7, 0.2)
    controls = (0.8, 0.9, -0.6, 1.1)
    fn = lc.segment_function(1, lc.SPATIAL)
    worst = []
    for n, ds in ((4, 0.08), (8, 0.04)):
        pts = _flown(cfg, ds, n, controls)
        res = []
        for j in range(n):
            u = np.concatenate([pts[2 * j], pts[2 * j + 1], pts[2 * j + 2], [controls[0], ds, controls[3]]])
            q = [1.0, 1.0, cfg.a_max, cfg.mdot, cfg.c0]
            res.append(np.asarray(fn(u, q)).ravel())
        worst.append(np.abs(res).max(axis=0))
    # every state's interpolation and quadrature residual, z and vz among them, falls with h^4-h^5
    assert np.all(worst[0] > 0)
    assert np.all(worst[1] < worst[0] / 12), worst[0] / worst[1]
    assert worst[1].max() < 1e-8


@pytest.mark.unit
def test_a_walk_turns_the_target_plane_in_steps_of_at_most_ten_degrees():
    import math

    from formulations import lunar_spatial as ls
    from formulations import lunar_transfer as lt
    from sizing.studies.lunar import fast, policy

    planar = lt.TransferConfig(m0_kg=3.0, tmax_N=1e-3, isp_s=1000.0)
    to = ls.spatial(planar, math.radians(60), math.radians(120))
    assert fast.plane_turn(planar, planar) == 0.0
    assert fast.plane_turn(planar, to) == pytest.approx(math.radians(60), abs=1e-12)
    assert fast.steps(planar, to) == math.ceil(math.radians(60) / policy.PLANE_STEP_RAD - 1e-9) == 6
    half = fast.between(planar, to, 0.5)
    assert ls.is_spatial(half) and half.raan_rad == to.raan_rad
    assert half.inclination_rad == pytest.approx(math.radians(30), abs=1e-15)
    assert fast.walks_coarse(planar, to)  # every arc of the spiral moves: on the first mesh
    # between two planes the RAAN turns the short way round
    a, b = ls.spatial(planar, 0.5, math.radians(350)), ls.spatial(planar, 0.5, math.radians(10))
    assert math.degrees(fast.between(a, b, 0.5).raan_rad) % 360 == pytest.approx(0.0, abs=1e-9)


@pytest.mark.unit
def test_a_turn_halves_a_step_it_gives_up_and_stops_at_the_smallest(monkeypatch):
    """The turn's control flow, with a solver that reaches a plane only within 5 deg of its
    start: the 10 deg steps are halved once and the turn goes on in 5 deg steps to 60 deg;
    with a solver that reaches nothing, the step halves down to PLANE_STEP_MIN_RAD and the
    turn is given up, saying which step failed."""
    import math

    from formulations import lunar_spatial as ls
    from formulations import lunar_transfer as lt
    from sizing.solvers import SolveResult
    from sizing.studies.lunar import fast, policy

    planar = lt.TransferConfig(m0_kg=3.0, tmax_N=1e-3, isp_s=1000.0)
    to = ls.spatial(planar, math.radians(60), 0.0)
    asked = []

    def solver(reach_deg):
        def free_solve(cfg, start, **_):
            was = start.get("deg", 0.0)
            now = math.degrees(cfg.inclination_rad)
            asked.append(round(now, 6))
            ok = now - was <= reach_deg + 1e-9
            res = SolveResult("optimal" if ok else "error", "", 10, 0.1, None, "" if ok else "diverged")
            return res, ({**start, "deg": now} if ok else None), {}

        return free_solve

    bang_bang = {"ok": False, "rounds": [], "iterations": 0}
    monkeypatch.setattr(fast, "bang_bang_pass", lambda *a, **k: bang_bang)
    monkeypatch.setattr(fast, "free_solve", solver(10.0))
    assert fast.turn(planar, to, {"phase": [0, 1, 2]}, guard_s=1e9)["ok"]
    assert asked == [10.0, 20.0, 30.0, 40.0, 50.0, 60.0]  # six sixths end on the last, once
    asked.clear()
    monkeypatch.setattr(fast, "free_solve", solver(5.0))
    out = fast.turn(planar, to, {"phase": [0, 1, 2]}, guard_s=1e9)
    assert out["ok"] and out["sol"]["deg"] == pytest.approx(60.0)
    assert asked == [10.0] + [5.0 * k for k in range(1, 13)]
    assert [s["ok"] for s in out["steps"]] == [False] + [True] * 12
    asked.clear()
    monkeypatch.setattr(fast, "free_solve", solver(0.0))
    out = fast.turn(planar, to, {"phase": [0, 1, 2]}, guard_s=1e9)
    assert not out["ok"] and out["sol"] is None and "plane turned 1.2 deg" in out["message"]
    assert asked == [10.0, 5.0, 2.5, 1.25] and math.radians(asked[-1]) == pytest.approx(policy.PLANE_STEP_MIN_RAD)


@pytest.mark.unit
def test_the_planar_arrival_turns_to_the_papers_plane_for_the_papers_1_62_km_s():
    """The shipped planar transfer's arrival, turned by Edelbaum at its final radius to the
    paper's 60 deg (seed 002 Sec 4.1.1): the 1.62 km/s that a spatial arrival would save."""
    import math

    from sizing import transfer_store
    from sizing.catalog import load_catalog
    from sizing.scenario import load_scenarios
    from sizing.studies import lunar
    from sizing.studies.lunar import spatial
    from tests.conftest import DATA

    cat = load_catalog(DATA)
    (scn,) = load_scenarios(cat.root, cat, ["lunar-transfer-3kg"])
    cfg = lunar.config(scn, cat)
    stored = transfer_store.find(cat.root, cfg)
    out = spatial.planar_and_edelbaum(cfg, stored.fine, math.radians(60), math.radians(120))
    assert out["plane_change_dv_ms"] == pytest.approx(1620, rel=0.01)
    assert out["mf_m0_after_plane_change"] < out["mf_m0"] * math.exp(-1600 / (9.80665 * cfg.isp_s))


@pytest.mark.unit
def test_a_spatial_transfer_is_stored_apart_and_read_back_with_its_plane(tmp_path):
    """A transfer into an inclined plane is kept in transfers/spatial/ with z, vz and beta;
    its own problem finds it, the planar problem of the same satellite does not."""
    import math

    from formulations import lunar_spatial as ls
    from formulations import lunar_transfer as lt
    from sizing import transfer_store as ts

    guess, cfg = _point()
    parent = ls.lifted(guess)
    parent = {**parent, "z": parent["x"] * 1e-3, "beta": parent["th"] * 0.1}
    mesh = lt.mesh_of(parent)
    from formulations import lunar_mesh as lm

    fine = lm.resample(parent, cfg, [2] * mesh.n_segments)
    target = ls.spatial(cfg, math.radians(60), math.radians(120))
    path = ts.save(tmp_path / ts.FOLDER / ts.SPATIAL / "t.npz", target, parent, fine, {"note": "test"})
    got = ts.find(tmp_path, target)
    assert got is not None and got.path == path
    assert np.array_equal(got.parent["z"], parent["z"]) and np.array_equal(got.fine["beta"], fine["beta"])
    again = ts.config_of(got.problem)
    assert ls.is_spatial(again) and again.inclination_rad == target.inclination_rad
    assert ts.find(tmp_path, cfg) is None and ts.nearest(tmp_path, cfg) is None
    assert ts.find(tmp_path, ls.spatial(cfg, math.radians(60), math.radians(0))) is None  # another plane


def _stored_spatial_checked() -> dict:
    """The shipped spatial transfer read back and verified again by DOP853 on six states."""
    from formulations import lunar_verify as lv
    from sizing import transfer_store as ts
    from tests.conftest import DATA

    out = {}
    for path in sorted((DATA / ts.FOLDER / ts.SPATIAL).glob("*.npz")):
        st = ts.load(path)
        cfg = ts.config_of(st.problem)
        v = lv.verify(st.fine, cfg)
        v["mf_m0_change_last_refinement"] = float(st.fine["mr"][-1] - st.parent["mr"][-1])
        out[path.name] = {"cfg": cfg, "fine": st.fine, "failures": lv.Tolerance().failures(v), "v": v}
    return out


in_background("stored spatial transfers", _stored_spatial_checked, late=True)


@pytest.mark.slow
def test_every_shipped_spatial_transfer_arrives_in_its_plane_and_passes_the_rule(background):
    """Each stored transfer into an inclined plane (the paper's 60 deg among them) reaches its
    plane's inclination and RAAN, needs no plane change after arrival, passes the
    verification rule when propagated again segment by segment, and beats the planar
    arrival plus Edelbaum's plane change by more than 1 km/s."""
    import math

    from formulations import lunar_verify as lv
    from formulations.core import pbrfbp as P
    from sizing import transfer_store as ts
    from sizing.studies.lunar import spatial
    from tests.conftest import DATA

    checked = background("stored spatial transfers")
    assert "lunar-transfer-3kg@60deg@0deg.npz" in checked
    assert "lunar-transfer-6p5kg@6.5000kg@5000km@60deg@0deg.npz" in checked  # the LPS chain's first plane
    for name, c in checked.items():
        cfg, fine = c["cfg"], c["fine"]
        assert not c["failures"], (name, c["failures"])
        last = spatial.final_state(fine)
        inc, raan = P.lunar_plane(last)
        assert abs(inc - cfg.inclination_rad) < 1e-6, name
        assert abs((raan - cfg.raan_rad + math.pi) % (2 * math.pi) - math.pi) < 1e-6, name
        assert P.plane_change_left(last, cfg.inclination_rad, cfg.raan_rad) < 1e-3, name
        planar_cfg = ts.config_of(
            {k: v for k, v in ts.problem_of(cfg).items() if k not in ("inclination_rad", "raan_rad")}
        )
        planar = ts.find(DATA, planar_cfg)
        side = spatial.planar_and_edelbaum(planar_cfg, planar.fine, cfg.inclination_rad, cfg.raan_rad)
        dv = lv.thrust_dv(fine, cfg)
        assert side["transfer_dv_ms"] + side["plane_change_dv_ms"] - dv > 1000.0, name


@pytest.mark.unit
def test_a_pass_ends_when_two_stopped_structures_in_a_row_agree():
    """A structure stopped at its iteration limit ends the pass on its point only when the one
    before it stopped too, on a feasible point whose m_f/m_0 it repeats within SETTLED_GAIN."""
    from sizing.studies.lunar import fast, policy

    handed = [{"handed_mf_m0": 0.9466681}, {}]
    gain, tight = policy.SETTLED_GAIN, policy.SETTLED_VIOLATION
    assert fast.settled_since(handed, 0.9466681 + 0.5 * gain, tight / 10)
    assert not fast.settled_since(handed, 0.9466681 + 2 * gain, tight / 10)  # still moving
    assert not fast.settled_since(handed, 0.9466681, 10 * tight)  # not feasible enough
    assert not fast.settled_since([{"mf_m0": 0.9466681}, {}], 0.9466681, tight / 10)  # the last one converged
    assert not fast.settled_since([{}], 0.9466681, tight / 10)  # the first structure
    assert not fast.settled_since(handed, None, tight / 10)


@pytest.mark.unit
def test_the_nearest_of_a_spatial_problem_is_a_spatial_transfer_into_the_same_plane():
    """After an edit (here the Isp) a spatial problem starts from the stored spatial transfer
    into its own plane; into another plane there is none to walk from (a plane is not walked
    in steps from a neighbour's refined mesh), and a planar problem never starts from a
    spatial file."""
    import dataclasses
    import math

    from formulations import lunar_spatial as ls
    from sizing import transfer_store as ts
    from tests.conftest import DATA

    st = ts.load(DATA / ts.FOLDER / ts.SPATIAL / "lunar-transfer-6p5kg@6.5000kg@5000km@60deg@0deg.npz")
    shipped = ts.config_of(st.problem)
    edited = dataclasses.replace(shipped, isp_s=1100.0)
    near = ts.nearest(DATA, edited)
    assert near is not None and near.path.parent.name == ts.SPATIAL and set(near.changed) == {"isp_s"}
    assert ts.nearest(DATA, dataclasses.replace(edited, raan_rad=math.radians(10))) is None
    planar = ts.config_of({k: v for k, v in st.problem.items() if k not in ("inclination_rad", "raan_rad")})
    near = ts.nearest(DATA, dataclasses.replace(planar, isp_s=1100.0))
    assert near is not None and near.path.parent.name == ts.FOLDER and not ls.is_spatial(near.config())


@pytest.mark.unit
def test_only_a_solve_stopped_at_its_limit_near_feasibility_is_handed_on():
    from sizing.solvers import SolveResult
    from sizing.studies.lunar import fast

    def stopped(termination, violation):
        return SolveResult("error", termination, 80, 1.0, None, "", extra={"violation": violation})

    assert fast.stopped_near(stopped("maxIterations", 5e-4), 1e-3)
    assert not fast.stopped_near(stopped("maxIterations", 2e-3), 1e-3)  # too far from feasibility
    assert not fast.stopped_near(stopped("diverged", 5e-4), 1e-3)  # given up, not stopped
    assert not fast.stopped_near(SolveResult("error", "maxIterations", 80, 1.0, None, ""), 1e-3)  # no iterate
