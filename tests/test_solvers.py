"""The solver layer runs the real IPOPT, HiGHS and MindtPy, and reports failures clearly."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pyomo.environ as pyo
import pytest

from sizing import doctor, solvers
from sizing.errors import SolverError

pytestmark = pytest.mark.solver


def test_ipopt_is_found_and_reports_version():
    info = solvers.ipopt_info()
    assert Path(info.path).is_file()
    assert info.version[0].isdigit()
    assert info.linear_solver in ("mumps", "ma27", "ma57", "ma86", "ma97", "pardiso")


def test_doctor_solves_tiny_nlp_and_minlp():
    rep = doctor.run()
    assert rep["ok"], rep["checks"]
    assert all(c["status"] == "optimal" for c in rep["checks"])


def test_nlp_solution_and_log(tmp_path):
    m = pyo.ConcreteModel()
    m.x = pyo.Var(initialize=0.0)
    m.y = pyo.Var(initialize=0.0)
    m.c = pyo.Constraint(expr=m.x + m.y == 1)
    m.o = pyo.Objective(expr=m.x**2 + 2 * m.y**2)
    res = solvers.solve_nlp(m, name="t", log_dir=tmp_path)
    assert res.status == "optimal" and res.iterations > 0
    assert pyo.value(m.x) == pytest.approx(2 / 3, rel=1e-7)
    assert Path(res.log_path).parent == tmp_path and "Ipopt" in Path(res.log_path).read_text()


def _bounded_nlp(a: float):
    """min (x - a)^2 + (y - 2)^2 with x + y <= 3 and x, y in [0, 2]: a neighbouring problem per a."""
    m = pyo.ConcreteModel()
    m.x = pyo.Var(bounds=(0, 2), initialize=0.5)
    m.y = pyo.Var(bounds=(0, 2), initialize=0.5)
    m.c = pyo.Constraint(expr=m.x + m.y <= 3)
    m.o = pyo.Objective(expr=(m.x - a) ** 2 + (m.y - 2) ** 2)
    return m


def test_multipliers_come_back_by_name_and_warm_start_a_neighbour(tmp_path):
    first = _bounded_nlp(1.5)
    res = solvers.solve_nlp(first, name="first", log_dir=tmp_path, keep_multipliers=True)
    assert res.status == "optimal" and res.multipliers is not None
    # KKT at (1.25, 1.75): the shared constraint's multiplier 0.5 (sign as IPOPT reports it),
    # and no bound active
    assert abs(res.multipliers.constraints["c"]) == pytest.approx(0.5, rel=1e-6)
    assert set(res.multipliers.lower) == {"x", "y"} and max(res.multipliers.upper.values()) < 1e-6
    cold = solvers.solve_nlp(_bounded_nlp(1.6), name="cold", log_dir=tmp_path)
    near = _bounded_nlp(1.6)
    near.x.set_value(first.x.value)
    near.y.set_value(first.y.value)
    warm = solvers.solve_nlp(near, name="warm", log_dir=tmp_path, multipliers=res.multipliers)
    assert warm.status == cold.status == "optimal" and warm.iterations < cold.iterations
    assert pyo.value(near.x) == pytest.approx(_solved_x(1.6), abs=1e-7)
    assert "warm_start_init_point=yes" in Path(warm.log_path).read_text()


def _solved_x(a):
    """x of the neighbour's optimum: on x + y = 3, x - a = y - 2."""
    return (a + 1) / 2


def test_infeasible_nlp_is_a_clear_error(tmp_path):
    m = pyo.ConcreteModel()
    m.x = pyo.Var(bounds=(0, 1), initialize=0.5)
    m.c = pyo.Constraint(expr=m.x**2 >= 4)
    m.o = pyo.Objective(expr=m.x)
    res = solvers.solve_nlp(m, name="infeasible", log_dir=tmp_path)
    assert res.status == "infeasible"
    with pytest.raises(SolverError) as exc:
        solvers.require_solution(res, "the test model")
    text = str(exc.value)
    assert "the test model did not solve" in text and "status: infeasible" in text and res.log_path in text


def test_iteration_limit_is_reported(tmp_path):
    m = pyo.ConcreteModel()
    m.x = pyo.Var(initialize=-1.2)
    m.y = pyo.Var(initialize=1.0)
    m.o = pyo.Objective(expr=(1 - m.x) ** 2 + 100 * (m.y - m.x**2) ** 2)
    res = solvers.solve_nlp(m, name="limit", max_iter=3, log_dir=tmp_path)
    assert res.status == "error" and res.termination == "maxIterations"
    assert pyo.value(m.x) == -1.2 and not res.extra


def test_a_stopped_solve_can_hand_on_its_last_iterate(tmp_path):
    """With load_last_iterate the iterate IPOPT stopped at is loaded (with its multipliers and
    its primal infeasibility) and the status still says it is no optimum."""
    m = _bounded_nlp(3.0)
    res = solvers.solve_nlp(m, name="last", max_iter=2, log_dir=tmp_path, load_last_iterate=True, keep_multipliers=True)
    assert res.status == "error" and res.extra["last_iterate"] and res.extra["inf_pr"] == 0.0
    assert (pyo.value(m.x), pyo.value(m.y)) != (0.5, 0.5) and res.multipliers is not None
    done = solvers.solve_nlp(_bounded_nlp(3.0), name="done", log_dir=tmp_path, load_last_iterate=True)
    assert done.status == "optimal" and not done.extra


def test_milp_with_highs(tmp_path):
    m = pyo.ConcreteModel()
    m.x = pyo.Var(domain=pyo.NonNegativeIntegers)
    m.y = pyo.Var(domain=pyo.NonNegativeIntegers)
    m.c1 = pyo.Constraint(expr=2 * m.x + 2 * m.y <= 7)
    m.o = pyo.Objective(expr=m.x + 1.5 * m.y, sense=pyo.maximize)
    res = solvers.solve_lp(m, name="milp", log_dir=tmp_path)
    assert res.status == "optimal"
    assert (pyo.value(m.x), pyo.value(m.y)) == (0, 3)


def test_minlp_with_mindtpy(tmp_path):
    m, best = doctor.tiny_minlp()
    res = solvers.solve_minlp(m, name="minlp", log_dir=tmp_path)
    assert res.status == "optimal"
    assert pyo.value(m.obj) == pytest.approx(best, rel=1e-6)
    assert round(pyo.value(m.b)) == 1 and round(pyo.value(m.n)) == 0


def test_missing_ipopt_is_a_clear_error(monkeypatch, tmp_path):
    solvers.ipopt_path.cache_clear()
    monkeypatch.setenv("PATH", str(tmp_path))
    monkeypatch.setenv("SIZING_IPOPT", str(tmp_path / "nothing"))
    monkeypatch.setattr(solvers, "LOCAL_IPOPT", tmp_path / "none")
    try:
        with pytest.raises(SolverError, match="no IPOPT executable found: run `make setup`"):
            solvers.ipopt_path()
    finally:
        solvers.ipopt_path.cache_clear()


@pytest.mark.solver
def test_a_wall_clock_guard_reports_the_iterations_done(tmp_path):
    """Iterations decide convergence; the clock only guards. A solve stopped by the guard is
    an error that says how far it got, from IPOPT's own log written as it goes."""
    import pyomo.environ as pyo

    from sizing.solvers import iterations_in_log, solve_nlp

    n = 30000  # an extended Rosenbrock of this size takes IPOPT well over a second here
    m = pyo.ConcreteModel()
    m.x = pyo.Var(range(n), initialize=-1.2)
    m.o = pyo.Objective(expr=sum(100 * (m.x[i + 1] - m.x[i] ** 2) ** 2 + (1 - m.x[i]) ** 2 for i in range(n - 1)))
    res = solve_nlp(m, name="guard", time_limit_s=1, log_dir=tmp_path)
    assert res.status == "error" and res.termination == "maxTimeLimit"
    assert res.message.startswith(f"time limit (1 s) after {res.iterations} iterations")
    assert res.iterations == iterations_in_log(Path(res.log_path).read_text()) >= 0
    assert not list(tmp_path.glob("*.ipopt.log"))  # the live log became the study's log
    # a lunar step's progress line says the clock, not the iteration limit, ended it
    from sizing.studies.lunar import stopped_by

    assert stopped_by(res) == "stopped by the wall-clock guard"
    assert stopped_by(dataclasses.replace(res, termination="maxIterations")) == "maxIterations"


def test_a_divergence_rule_counts_a_run_of_iterations_off_course():
    rule = solvers.Divergence(inf_pr=1.0, iterations=3, objective_rise=0.05)
    start = (0, -0.94, 1e-6)
    assert rule.tripped_at([start, (1, -0.9, 2.0), (2, -0.9, 5.0), (3, -0.9, 0.5), (4, -0.9, 2.0)]) is None
    assert rule.tripped_at([start, (1, -0.9, 0.5), (2, -0.9, 2.0), (3, -0.9, 3.0), (4, -0.9, 1.5)]) == 4
    assert rule.tripped_at([start, (1, -0.8, 0.1), (2, -0.85, 0.1), (3, -0.9, 2.0)]) == 3  # fallen, or infeasible
    assert rule.tripped_at([start, (1, -0.89, 0.1), (2, -0.89, 0.1), (3, -0.89, 0.1)]) is None  # fallen 0.05
    assert rule.tripped_at([(0, -0.9, 9.0), (1, -0.9, 9.0), (2, -0.9, 9.0)]) is None  # the start is not counted
    assert "or an objective over its start's by 0.05" in rule.describe()
    assert "objective" not in solvers.Divergence().describe()
    text = (
        "iter    objective    inf_pr ...\n  12 -9.41e-01 3.58e-04 6.04e-02  -9.8 6.59e-01  -8.1 4.76e-01 6.06e-01f  1\n"
    )
    text += "  13r -9.41e-01 1.08e+01 7.93e-02  -9.8 3.34e+00  -8.6 3.20e-02 2.74e-01f  1\n"
    # as IPOPT prints a restoration iteration of a negative objective: no space after the r
    text += " 114r-9.4000000e-01 2.03e+01 9.99e+02   1.3 0.00e+00    -  0.00e+00 7.06e-08R  5\n"
    text += "\nNumber of Iterations....: 114\n"
    assert solvers.iteration_rows(text) == [(12, -0.941, 3.58e-4), (13, -0.941, 10.8), (114, -0.94, 20.3)]
    assert solvers.last_infeasibility(text) == 20.3
    assert solvers.iterations_in_log(text) == 114


@pytest.mark.solver
def test_a_run_that_stays_infeasible_is_stopped_where_its_divergence_rule_trips(tmp_path, monkeypatch):
    """A real IPOPT run on a problem that no point satisfies: without a rule it goes on to its
    own verdict; with one it is stopped at the iteration where the rule trips, its log kept
    and no IPOPT process left behind."""
    n = 2000  # about 120 iterations, 2 s here: the watch, read every 0.05 s, sees it running
    m = pyo.ConcreteModel()
    m.x = pyo.Var(range(n), initialize=lambda m, i: 0.5 + 1e-3 * i)
    m.c = pyo.Constraint(range(n), rule=lambda m, i: m.x[i] ** 2 + m.x[(i + 1) % n] ** 2 == -1.0)
    m.o = pyo.Objective(expr=sum(m.x.values()))
    free = solvers.solve_nlp(m, name="free", log_dir=tmp_path)
    assert free.status == "infeasible" and free.iterations > 50
    monkeypatch.setattr(solvers, "WATCH_PERIOD_S", 0.05)
    rule = solvers.Divergence(inf_pr=0.5, iterations=5)
    res = solvers.solve_nlp(m, name="watched", log_dir=tmp_path, divergence=rule)
    assert res.status == "error" and res.termination == "diverged"
    rows = solvers.iteration_rows(Path(res.log_path).read_text())
    assert res.iterations == rule.tripped_at(rows) == 5 and len(rows) < free.iterations
    assert res.message.startswith(f"diverged: {rule.describe()} by iteration 5")
    assert res.extra["divergence"] == rule.describe()
    assert not list(tmp_path.glob("*.ipopt.log"))
    assert not solvers._children_writing(solvers.ipopt_path(), Path(res.log_path).with_suffix(".ipopt.log"))


def test_the_resampled_start_takes_a_primal_point_alone_to_a_neighbours_optimum(tmp_path):
    """The IPOPT options of a pass on a finer mesh (least-squares constraint multipliers, bound
    multipliers mu/slack, the final barrier at once: ``lunar.RESAMPLED_START``) are all accepted
    by this IPOPT, and from a neighbouring optimum's primal point alone they reach the
    optimum in fewer iterations than the default start."""
    from sizing.studies import lunar

    first = _bounded_nlp(2.9)
    assert solvers.solve_nlp(first, name="first", log_dir=tmp_path).status == "optimal"
    cold = solvers.solve_nlp(_bounded_nlp(3.0), name="cold", log_dir=tmp_path, options=lunar.IPOPT_OPTIONS)
    near = _bounded_nlp(3.0)
    near.x.set_value(first.x.value)
    near.y.set_value(first.y.value)
    # IPOPT lists the options it was given and whether it used them
    shown = {**lunar.IPOPT_OPTIONS, **lunar.RESAMPLED_START, "print_user_options": "yes"}
    split = solvers.solve_nlp(near, name="split", log_dir=tmp_path, options=shown)
    assert split.status == cold.status == "optimal" and split.iterations < cold.iterations
    assert (pyo.value(near.x), pyo.value(near.y)) == pytest.approx((2.0, 1.0), abs=1e-7)
    log = Path(split.log_path).read_text()
    used = {ln.split()[0]: ln.split()[-1] for ln in log.splitlines() if ln.strip().endswith((" yes", " no"))}
    for name in lunar.RESAMPLED_START:
        assert used.get(name.removeprefix("OF_")) == "yes", (name, used)


@pytest.mark.solver
def test_a_watched_ipopt_run_says_where_it_is_while_it_runs(tmp_path, monkeypatch):
    """A solve given ``progress`` hands it a line with the last iteration, objective and
    inf_pr read from IPOPT's log while the run goes on (here every watch period)."""
    import pyomo.environ as pyo

    from sizing import solvers

    monkeypatch.setattr(solvers, "PROGRESS_PERIOD_S", 0.0)
    monkeypatch.setattr(solvers, "WATCH_PERIOD_S", 0.05)
    m = pyo.ConcreteModel()
    m.I = pyo.RangeSet(0, 3999)
    m.x = pyo.Var(m.I, initialize=-1.2, bounds=(-5, 5))
    m.obj = pyo.Objective(expr=sum(100 * (m.x[i + 1] - m.x[i] ** 2) ** 2 + (1 - m.x[i]) ** 2 for i in range(3999)))
    lines = []
    res = solvers.solve_nlp(m, name="watched", log_dir=tmp_path, progress=lines.append, max_iter=300)
    assert res.iterations > 20, res.message
    assert lines, "no progress line"
    assert all(ln.startswith("    watched: iteration ") and "inf_pr" in ln for ln in lines)
