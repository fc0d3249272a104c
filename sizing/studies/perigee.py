"""Solving perigee thrusting: forward simulation, the search over the number of burns,
and the eclipse fixed point around the NLP of :mod:`formulations.orbit_raising`.

1. Fly the largest feasible burn every orbit (:func:`simulate_greedy`): N_g burns. That
   policy is feasible, so N_g burns suffice; one model is built with N_g orbits, started
   from the simulated policy.
2. Solve the scenario's objective at N_g (from the minimum-time point when the objective
   is another), with the eclipse times recomputed from the solved trajectory and the NLP
   re-solved until they move by less than a second (:func:`_fixed_point`).
3. Search down in N. A max-reach NLP at the current N (target constraint off, always
   feasible) says how far past the target its burns can reach, in burns' worth of
   delta-V (the median of the last twenty burns). Under 1.5 burns to spare, N is the
   answer. Otherwise the objective NLP is solved at N minus the whole burns to spare; a
   feasible solve that is faster (for minimum time) becomes the current N and the step
   repeats; an infeasible or slower one ends the search at the current N.

The number of orbits is thus an output of the solve, never a hand-set constant.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
import pyomo.environ as pyo

from formulations import orbit_raising as OR
from formulations.core.constants import DAY
from formulations.core.perigee import EclipseFn, PerigeeProblem, simulate_greedy
from sizing import solvers

NLP_OPTIONS = {"nlp_scaling_method": "user-scaling", "mu_strategy": "adaptive"}


@dataclass
class PerigeeSolve:
    """What the perigee optimization found."""

    solution: dict[str, np.ndarray]
    n_orbits: int
    greedy: dict[str, np.ndarray]
    runs: list[solvers.SolveResult] = field(default_factory=list)
    probes: list[dict] = field(default_factory=list)
    build_s: float = 0.0
    model: object = None
    total_s: float = 0.0
    status: str = "optimal"
    message: str = ""

    @property
    def iterations(self) -> int:
        return sum(max(r.iterations, 0) for r in self.runs)

    @property
    def solver_s(self) -> float:
        return sum(r.wall_s for r in self.runs)


REACH_SCALE = 1e-4
"""Scale of the max-reach objective, the final perigee speed (about 1e4 m/s): O(1)."""

PROPELLANT_TIE_SCALE = 1e-6
"""Factor on the burn-time tie-break in the minimum-propellant and minimum-dose objectives: the total burn
time (about 1e5 s) times :data:`~formulations.orbit_raising.BURN_TIE_BREAK` and this is
about 1e-4 kg, below the propellant differences the NLP resolves, so it only picks the
shorter burns among equal-propellant schedules."""

DOSE_TIE_DAYS = 100.0
"""The minimum-dose objective adds the escape time in units of this many days (rad per
100 days), so that ties in dose go to the faster schedule."""


def _solve(m, name, log_dir, max_iter, tol) -> solvers.SolveResult:
    return solvers.solve_nlp(m, name=name, options=NLP_OPTIONS, max_iter=max_iter, tol=tol, log_dir=log_dir)


def _set_objective(m, b, kind: str, dose=None):
    if hasattr(m, "obj"):
        m.del_component("obj")
    if kind == "min_dose":
        m.obj = pyo.Objective(
            expr=OR.dose_expression(b, dose)
            + b.T_escape / (DOSE_TIE_DAYS * DAY)
            + OR.BURN_TIE_BREAK * b.burn_time * PROPELLANT_TIE_SCALE
        )
    elif kind == "max_reach":
        m.obj = pyo.Objective(expr=b.v[b.horizon] * REACH_SCALE, sense=pyo.maximize)
    elif kind == "min_propellant":
        m.obj = pyo.Objective(expr=b.m_prop + PROPELLANT_TIE_SCALE * OR.BURN_TIE_BREAK * b.burn_time)
    else:  # min_time
        m.obj = pyo.Objective(expr=(b.T_escape + OR.BURN_TIE_BREAK * b.burn_time) * b.objective_scale)


def _fixed_point(m, b, prob, eclipse, runs, log_dir, max_iter, tol, name, rounds=6):
    """Solve, recompute eclipses from the trajectory, repeat until they settle (< 1 s)."""
    res = None
    for _ in range(rounds):
        res = _solve(m, name, log_dir, max_iter, tol)
        runs.append(res)
        if not res.ok:
            return res
        te = _eclipses_all(b, prob, eclipse)
        change = float(np.max(np.abs(te - np.array([pyo.value(b.t_e[k]) for k in b.K]))))
        OR.set_eclipses(b, te)
        if change < 1.0:
            return res
    return res


def _eclipses_all(b, prob, eclipse):
    """Eclipse times of every orbit of the model (coasts past the horizon included)."""
    N = len(b.K)
    r_a = np.array([pyo.value(b.r_a[k]) for k in b.K])
    P = np.array([pyo.value(b.P[k]) for k in b.K])
    t = np.concatenate([[0.0], np.cumsum(P[:-1])])
    return eclipse(np.full(N, prob.r_p), r_a, t)


def optimize(
    prob: PerigeeProblem,
    eclipse: EclipseFn,
    *,
    objective: str = "min_time",
    log_dir=None,
    max_iter: int = 3000,
    tol: float = 1e-8,
    probe_iter: int = 200,
    dose=None,
    progress: Callable[[str], None] = lambda s: None,
) -> PerigeeSolve:
    """Minimum-time, minimum-propellant or minimum-dose (with ``dose``, a per-orbit dose
    surrogate) perigee thrusting to the target apogee.

    Raises:
        ValueError: when even the forward policy cannot escape (the message says why).
    """
    t_start = time.perf_counter()
    greedy = simulate_greedy(prob, eclipse)
    n = len(greedy["tau"])
    progress(f"forward simulation: {n} burns, {greedy['T'] / DAY:.1f} days")
    t0 = time.perf_counter()
    cfg = OR.PerigeeBlockConfig(prob, n, tuple(greedy["t_e"]))
    m = pyo.ConcreteModel()
    m.b = pyo.Block()
    b = m.b
    OR.build(b, cfg)
    OR.initialize(b, cfg, greedy)
    out = PerigeeSolve({}, n, greedy, build_s=time.perf_counter() - t0)

    _set_objective(m, b, "min_time")
    res = _fixed_point(m, b, prob, eclipse, out.runs, log_dir, max_iter, tol, f"perigee-{n}")
    if res.ok and objective != "min_time":  # from the time-optimal point to the objective
        _set_objective(m, b, objective, dose)
        res = _fixed_point(m, b, prob, eclipse, out.runs, log_dir, max_iter, tol, f"perigee-{n}-{objective}")
    if not res.ok:
        out.status, out.message = "error", f"perigee NLP with {n} burns: {res.termination}"
        return out
    best = (n, float(pyo.value(b.T_escape)), _snapshot(b))
    out.probes.append({"n": n, "kind": objective, "T_days": best[1] / DAY})

    while True:
        # How far past the target can n burns reach, in burns' worth of delta-V?
        OR.set_horizon(b, n)
        b.scaling_factor.pop(b.target, None)  # a deactivated constraint is not exported
        b.target.deactivate()
        _set_objective(m, b, "max_reach")
        r = _solve(m, f"perigee-reach-{n}", log_dir, probe_iter, tol)
        out.runs.append(r)
        excess = float(pyo.value(b.v[n])) - prob.v_target if r.ok else 0.0
        dv = np.diff([pyo.value(b.v[k]) for k in range(max(0, n - 20), n + 1)])
        per_burn = float(np.median(dv)) if len(dv) else 1.0
        out.probes.append(
            {"n": n, "kind": "max_reach", "dv_excess_ms": excess, "burns_spare": excess / max(per_burn, 1e-9)}
        )
        _restore(b, best[2])
        if excess < 1.5 * per_burn:
            break
        cand = n - int(excess // per_burn)
        OR.set_horizon(b, cand)
        _set_objective(m, b, objective, dose)
        r = _fixed_point(m, b, prob, eclipse, out.runs, log_dir, probe_iter, tol, f"perigee-{cand}")
        T = float(pyo.value(b.T_escape)) if r.ok else np.inf
        out.probes.append({"n": cand, "kind": objective, "T_days": T / DAY if r.ok else None})
        if not r.ok or (objective == "min_time" and T >= best[1]):
            _restore(b, best[2])
            break
        n, best = cand, (cand, T, _snapshot(b))

    OR.set_horizon(b, best[0])
    _set_objective(m, b, objective, dose)
    _restore(b, best[2])
    out.solution, out.n_orbits = OR.solution(b), best[0]
    out.model = m
    out.total_s = time.perf_counter() - t_start
    progress(
        f"optimum: {best[0]} burns, {best[1] / DAY:.2f} days, {out.iterations} IPOPT iterations, {out.total_s:.1f} s"
    )
    return out


def _snapshot(b) -> dict:
    snap = {v.name: v.value for v in b.component_data_objects(pyo.Var)}
    snap["__t_e"] = [pyo.value(b.t_e[k]) for k in b.K]
    return snap


def _restore(b, snap: dict) -> None:
    for v in b.component_data_objects(pyo.Var):
        if v.name in snap and snap[v.name] is not None:
            v.set_value(snap[v.name], skip_validation=True)
    OR.set_eclipses(b, snap["__t_e"])
