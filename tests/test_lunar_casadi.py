"""The compiled-derivative lunar NLP against the Pyomo block, and the bang-bang structure."""

from __future__ import annotations

import numpy as np
import pytest

from tests.test_lunar import _laid


def _point(throttle: float = 0.3):
    """A guess laid on a small three-phase mesh, thrusting, with every angle and throttle off
    its bounds, so that every term of the residuals is exercised."""
    guess, cfg = _laid((4, 6, 4), throttle=throttle)
    rng = np.random.default_rng(7)
    guess = dict(guess)
    guess["th"] = guess["th"] + rng.normal(0, 0.3, guess["th"].shape)
    n = len(guess["phase"])
    pi = rng.uniform(0.05, 0.95, n)
    guess["pi"] = np.append(np.repeat(pi, 2), pi[-1])
    return guess, cfg


@pytest.mark.unit
def test_the_compiled_nlp_and_the_pyomo_block_have_the_same_residuals_and_objective_at_a_point():
    import pyomo.environ as pyo

    from formulations import lunar_casadi as lc
    from formulations import lunar_transfer as lt

    guess, cfg = _point()
    m = pyo.ConcreteModel()
    m.b = pyo.Block()
    lt.build(m.b, cfg, lt.mesh_of(guess))
    lt.initialize(m.b, guess)
    nlp = lc.TransferNLP(cfg, lt.mesh_of(guess))
    f, g = (np.asarray(v).ravel() for v in nlp.functions()(nlp.pack(guess)))
    n = nlp.mesh.n_segments
    res = g[: 12 * n].reshape(n, 12)
    interp = np.array([[pyo.value(m.b.interp[j, k].body) for k in range(6)] for j in range(n)])
    simpson = np.array([[pyo.value(m.b.simpson[j, k].body) for k in range(6)] for j in range(n)])
    # the residuals are not trivially zero: the point is no solution
    assert np.abs(simpson).max() > 1e-3 and np.abs(interp).max() > 1e-4
    assert np.abs(res[:, :6] - interp).max() < 1e-12
    assert np.abs(res[:, 6:] - simpson).max() < 1e-12
    for name in lt.BOUNDARY:
        comp = {"tf": "tf_fixed" if hasattr(m.b, "tf_fixed") else "tf_bounds"}.get(name, name)
        con = getattr(m.b, comp)
        assert abs(g[nlp.boundary_index(name)] - pyo.value(con.body)) < 1e-12, name
        lo, hi = nlp.lbg[nlp.boundary_index(name)], nlp.ubg[nlp.boundary_index(name)]
        assert (con.lower is None and lo == -np.inf) or lo == pytest.approx(pyo.value(con.lower), abs=0)
        assert (con.upper is None and hi == np.inf) or hi == pytest.approx(pyo.value(con.upper), abs=0)
    assert abs(f[0] - pyo.value(m.b.obj)) < 1e-12


@pytest.mark.unit
def test_the_assembled_derivatives_equal_casadis_own_of_the_whole_nlp():
    import casadi as ca

    from formulations import lunar_casadi as lc
    from formulations import lunar_transfer as lt

    guess, cfg = _point()
    nlp = lc.TransferNLP(cfg, lt.mesh_of(guess))
    z = nlp.pack(guess)
    lam = np.random.default_rng(3).normal(size=nlp.g.shape[0])
    g, jac = nlp.jac_g(z, [])
    ref_jac = ca.Function("j", [nlp.z], [ca.jacobian(nlp.g, nlp.z)])(z)
    hess = nlp.hess_lag(z, [], 1.0, lam)
    lagrangian = nlp.f + ca.dot(ca.MX(lam), nlp.g)
    ref_hess = ca.Function("h", [nlp.z], [ca.triu(ca.hessian(lagrangian, nlp.z)[0])])(z)
    dense = lambda a: np.array(ca.densify(a))  # noqa: E731
    assert np.abs(dense(ref_jac)).max() > 1 and np.abs(dense(ref_hess)).max() > 1
    assert np.abs(dense(jac) - dense(ref_jac)).max() < 1e-12 * np.abs(dense(ref_jac)).max()
    assert np.abs(dense(hess) - dense(ref_hess)).max() < 1e-12 * np.abs(dense(ref_hess)).max()
    # the Sun phase couples every segment through its velocity rows (interpolation and
    # quadrature of vx and vy): its column is in the assembled Jacobian
    assert jac.sparsity().get_col().count(nlp.size - 1) == 4 * nlp.mesh.n_segments


@pytest.mark.unit
def test_pack_and_unpack_are_inverse_on_the_solution_layout():
    from formulations import lunar_casadi as lc
    from formulations import lunar_transfer as lt

    guess, cfg = _point()
    nlp = lc.TransferNLP(cfg, lt.mesh_of(guess))
    back = nlp.unpack(nlp.pack(guess))
    for name in lt.STATES + ("pi", "S", "phi0", "phase", "ell"):
        assert np.allclose(back[name], guess[name], rtol=0, atol=1e-15), name
    assert np.allclose(back["th"], np.unwrap(guess["th"]))
    with pytest.raises(ValueError, match="another mesh"):
        lc.TransferNLP(cfg, lt.Mesh.uniform((2, 3, 2))).pack(guess)


@pytest.mark.unit
def test_a_bang_bang_structure_fixes_the_arcs_and_frees_the_switches_and_the_phase_cuts():
    from formulations import lunar_switching as sw

    pi = np.array([0.0, 0.0, 0.0, 0.5, 1.0, 1.0, 1.0, 1.0, 0.0, 0.0, 0.0, 0.0])
    phase = np.array([0] * 6 + [1] * 6)
    s = sw.structure(pi, phase, window=0)
    # free: the in-between throttle and both sides of every change of bound, and the phase cut
    assert np.flatnonzero(s.free).tolist() == [2, 3, 4, 5, 6, 7, 8]
    assert np.flatnonzero(s.coast).tolist() == [0, 1, 9, 10, 11]
    assert np.flatnonzero(s.full).tolist() == []
    only_between = sw.structure(pi, np.zeros(12, int), window=0, sides=False)
    assert np.flatnonzero(only_between.free).tolist() == [3]
    assert np.flatnonzero(only_between.full).tolist() == [4, 5, 6, 7]
    # the angle is fixed where no thrust acts on either side of a point
    pts = only_between.fixed_angle_points()
    assert pts[1] and pts[0] and pts[2] and not pts[6] and not pts[7] and pts[2 * 9 + 1] and pts[-1]
    assert not pts[2 * 8]  # the node between the last full segment and the first coasting one


@pytest.mark.unit
def test_a_switch_that_reaches_its_window_edge_or_a_multiplier_that_pulls_off_a_bound_frees_more():
    from formulations import lunar_switching as sw

    pi = np.array([0.0, 0.0, 0.0, 0.5, 1.0, 1.0, 1.0])
    s = sw.structure(pi, np.zeros(7, int), window=0, sides=False)
    # the solve moved the switch: the free segment went to full thrust, so the coasting
    # neighbour before it must be freed; the other edge still matches its neighbour
    solved = pi.copy()
    solved[3] = 1.0
    assert np.flatnonzero(sw.moved(solved, s)).tolist() == [2]
    assert not sw.moved(pi, s).any()
    lam = np.zeros(7)
    lam[1], lam[5], lam[0], lam[6] = 1e-3, -2e-3, -1e-3, -1e-8  # pulled off at 1, 5, 6; held at 0
    assert sw.first_order_gain(lam, s).tolist() == [0, 1e-3, 0, 0, 0, 2e-3, 1e-8]
    # the fewest, largest first, that leave less than the budget fixed
    assert np.flatnonzero(sw.wants_off(lam, s, 1e-6)).tolist() == [1, 5]
    assert np.flatnonzero(sw.wants_off(lam, s, 1.5e-3)).tolist() == [5]
    assert not sw.wants_off(lam, s, 1e-2).any()


@pytest.mark.unit
def test_a_coarse_segment_between_its_bounds_holds_a_switch_and_its_pieces_stay_free():
    from formulations import lunar_switching as sw

    pi = np.array([0.0, 0.005, 0.3, 1.0, 0.995, 0.7, 0.0])
    assert np.flatnonzero(sw.switching(pi)).tolist() == [2, 5]
    # the pieces of a cut mesh that a pass frees from the first structure on, with those kept
    from formulations import lunar_transfer as lt
    from sizing.studies.lunar import fast

    sol = {"pi": lt.throttle_at_points(pi)}
    pieces = [1, 1, 3, 1, 1, 2, 1]
    assert np.flatnonzero(fast.free_when_cut(sol, None, pieces)).tolist() == [2, 3, 4, 7, 8]
    kept = np.zeros(7, bool)
    kept[0] = True
    assert np.flatnonzero(fast.free_when_cut(sol, kept, pieces)).tolist() == [0, 2, 3, 4, 7, 8]


class _Rosenbrock:
    """A small NLP in the shape :class:`sizing.ipopt_inprocess.Solver` takes."""

    def __init__(self):
        import casadi as ca

        self.z = ca.MX.sym("z", 2)
        self.f = (1 - self.z[0]) ** 2 + 100 * (self.z[1] - self.z[0] ** 2) ** 2
        self.g = self.z[0] ** 2 + self.z[1] ** 2


@pytest.mark.solver
def test_the_in_process_solver_prints_its_progress_and_stops_at_its_guard_saying_so(monkeypatch):
    from sizing import ipopt_inprocess

    monkeypatch.setattr(ipopt_inprocess, "PROGRESS_PERIOD_S", 0.0)
    nlp = _Rosenbrock()
    solver = ipopt_inprocess.Solver(nlp, {"max_iter": 200})
    lines = []
    res = solver([-1.2, 1.0], [-5, -5], [5, 5], [-np.inf], [1.5], label="rosenbrock", progress=lines.append)
    assert res.status == "optimal" and res.iterations > 5
    assert res.extra["violation"] <= 1e-9 and res.extra["f"] < 0.05
    # a line every iteration here (the period set to 0), each saying where the solve is
    assert len(lines) >= res.iterations
    assert lines[0].startswith("    rosenbrock: iteration 0, objective ") and "largest violation" in lines[0]
    assert len(res.extra["rows"]) == len(lines)
    stopped = solver([-1.2, 1.0], [-5, -5], [5, 5], [-np.inf], [1.5], guard_s=0.0)
    assert stopped.status == "error" and stopped.termination == "maxTimeLimit"
    assert "wall-clock guard" in stopped.message
    capped = ipopt_inprocess.Solver(nlp, {"max_iter": 3})([-1.2, 1.0], [-5, -5], [5, 5], [-np.inf], [1.5])
    assert capped.termination == "maxIterations" and capped.iterations == 3 and "x" in capped.extra


@pytest.mark.solver
def test_the_in_process_solver_gives_up_a_run_that_its_divergence_rule_calls_off_course():
    """From the unconstrained optimum (1, 1), outside the disc g <= 1.5, every iterate's
    objective is above the start's: a rule allowing no rise for two iterations stops the run
    there, saying so, where the run without it (or with any rise allowed) is optimal."""
    from sizing import ipopt_inprocess
    from sizing.solvers import Divergence

    solver = ipopt_inprocess.Solver(_Rosenbrock(), {"max_iter": 200})
    args = ([1.0, 1.0], [-5, -5], [5, 5], [-np.inf], [1.5])
    strict = Divergence(inf_pr=np.inf, iterations=2, objective_rise=1e-9)
    stopped = solver(*args, divergence=strict)
    assert stopped.status == "error" and stopped.termination == "diverged"
    assert stopped.iterations <= 3 and "diverged: 2 iterations in a row" in stopped.message
    assert solver(*args).status == "optimal"
    assert solver(*args, divergence=Divergence(inf_pr=np.inf, iterations=2)).status == "optimal"


@pytest.mark.unit
def test_a_switch_that_moved_frees_as_many_segments_past_the_edge_as_its_reach():
    from formulations import lunar_switching as sw

    pi = np.array([0.0] * 6 + [0.5] + [1.0] * 6)
    s = sw.structure(pi, np.zeros(13, int), window=0, sides=False)
    solved = pi.copy()
    solved[6] = 0.0  # the switch went back past the free segment: the full arc starts later
    assert np.flatnonzero(sw.moved(solved, s)).tolist() == [7]
    # three past the edge (7, 8, 9), and the window widened by two on its other side (5)
    assert np.flatnonzero(sw.moved(solved, s, reach=3)).tolist() == [5, 7, 8, 9]


@pytest.mark.unit
def test_a_weaker_full_throttle_frees_the_coasting_ends_of_every_arc_in_proportion_to_its_length():
    from formulations import lunar_switching as sw

    pi = np.array([0.0] * 5 + [1.0] * 10 + [0.0] * 5 + [1.0] * 2 + [0.0] * 3)
    out = sw.stretched(pi, 0.2)
    # the 10-segment arc: ceil(0.2 * 10) + 1 = 3 each side; the 2-segment arc: ceil(0.4) + 1 = 2
    assert np.flatnonzero(out).tolist() == [2, 3, 4, 15, 16, 17, 18, 19, 22, 23]
    assert not sw.stretched(pi, 0.0).any() and not sw.stretched(pi, -0.1).any()


@pytest.mark.unit
def test_a_split_segment_keeps_its_impulse_with_its_thrust_on_the_side_that_thrusts():
    from formulations import lunar_mesh as lm

    pi = np.array([1.0, 0.5, 0.0, 0.25, 1.0, 0.7])
    got = lm.sharpened(pi, [2, 2, 1, 4, 1, 3])
    assert np.allclose(got, [1, 1, 1, 0, 0, 0, 0, 0, 1, 1, 1, 1, 0.1], rtol=0, atol=1e-12)
    # the impulse of every segment (its throttle times its width) is kept
    assert np.allclose(np.add.reduceat(got, [0, 2, 4, 5, 9, 10]) / [2, 2, 1, 4, 1, 3], pi)


@pytest.mark.unit
def test_compiled_segment_derivatives_equal_the_virtual_machines_to_the_last_bit(tmp_path, monkeypatch):
    """A segment's Jacobian and Hessian loaded from the compiled library give the values
    CasADi's own evaluation gives, exactly, at a random point (the problem's numbers are
    parameters there, so one library serves every problem); without a working compiler the
    functions come back as they are."""
    import casadi as ca

    from formulations import lunar_casadi as lc
    from formulations import native_functions as nf

    monkeypatch.setenv("SIZING_NATIVE_CACHE", str(tmp_path))
    nf._library.cache_clear()
    fn = lc.segment_function(2)
    u, q, lam = ca.SX.sym("u", lc.SEGMENT_INPUTS), ca.SX.sym("q", lc.SEGMENT_PARAMS), ca.SX.sym("l", 12)
    r = fn(u, q)
    funcs = [
        ca.Function("jt", [u, q], [ca.vec(ca.jacobian(r, u))]),
        ca.Function("ht", [u, q, lam], [ca.vec(ca.hessian(ca.dot(lam, r), u)[0])]),
    ]
    loaded = nf.native(funcs)
    assert len(list(tmp_path.glob("casadi-*.so"))) == 1
    rng = np.random.default_rng(11)
    for f, g in zip(loaded, funcs):
        assert f is not g
        args = [rng.uniform(0.1, 1.0, f.size1_in(i)) for i in range(f.n_in())]
        want, got = np.asarray(g(*args)), np.asarray(f(*args))
        assert np.abs(want).max() > 0 and np.array_equal(want, got), f.name()
    monkeypatch.setenv("SIZING_NATIVE_CACHE", str(tmp_path / "none"))
    monkeypatch.setenv("CC", "false")  # a compiler that fails
    nf._library.cache_clear()
    assert nf.native(funcs[:1])[0] is funcs[0]
    assert not list((tmp_path / "none").glob("*.so"))
