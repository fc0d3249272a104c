"""One solve of the transfer NLP by the Pyomo block and the IPOPT AMPL executable: the block
built on a mesh, started from a point (and multipliers), solved within a wall-clock guard
that only a stalled solve reaches (:func:`guard_s`)."""

from __future__ import annotations

import time

import pyomo.environ as pyo

from formulations import lunar_transfer as lt
from sizing.scenario import Scenario
from sizing.solvers import Divergence, Multipliers, solve_nlp
from sizing.studies.lunar import policy


def guard_s(time_limit_s: float, segments: int, max_iter: int) -> float:
    """The wall-clock guard of a transfer solve: the scenario's ``time_limit_s`` or, when
    larger, :data:`GUARD_FACTOR` times what ``max_iter`` iterations take on this mesh at the
    measured rate, so that the iteration limit, not the clock or the machine's load, ends a
    solve."""
    return max(time_limit_s, policy.GUARD_FACTOR * policy.SECONDS_PER_SEGMENT_ITERATION * segments * max_iter)


def solve_collocation(
    cfg: lt.TransferConfig,
    start: dict,
    *,
    max_iter: int,
    tol: float,
    time_limit_s: float,
    log_dir=None,
    name: str = "lunar",
    multipliers: Multipliers | None = None,
    load_last_iterate: bool = False,
    options: dict | None = None,
    divergence: Divergence | None = None,
    progress=None,
):
    """Build the block on ``start``'s mesh, load it (and, from a neighbouring optimum, its
    multipliers) and solve with IPOPT under the guard of :func:`guard_s`; ``options`` are
    added to :data:`IPOPT_OPTIONS`, and ``divergence`` (:data:`WARM_DIVERGENCE`,
    :data:`FIXED_BARRIER_DIVERGENCE`) stops it where it diverges. Returns (model, SolveResult with the solution's
    multipliers, build_s)."""
    t0 = time.perf_counter()
    m = pyo.ConcreteModel()
    m.transfer = pyo.Block()
    lt.build(m.transfer, cfg, lt.mesh_of(start))
    lt.initialize(m.transfer, start)
    build_s = time.perf_counter() - t0
    guard = guard_s(time_limit_s, len(start["phase"]), max_iter)
    res = solve_nlp(
        m,
        name=name,
        max_iter=max_iter,
        tol=tol,
        time_limit_s=guard,
        log_dir=log_dir,
        options={**policy.IPOPT_OPTIONS, **(options or {})},
        multipliers=multipliers,
        keep_multipliers=True,
        load_last_iterate=load_last_iterate,
        divergence=divergence,
        progress=progress,
    )
    return m, res, build_s


def stopped_by(res) -> str:
    """What ended an unconverged solve, for a progress line: the wall-clock guard of
    :func:`guard_s` (the machine was slower than measured) or the solver itself."""
    if res.termination == "maxTimeLimit":
        return "stopped by the wall-clock guard"
    if res.termination == "diverged":
        return f"diverged: {res.extra['divergence']}"
    return res.termination


def solve_from_primal(
    scn: Scenario, cfg: lt.TransferConfig, start: dict, *, log_dir, name: str, load_last_iterate: bool = False
):
    """:func:`solve_collocation` from a primal point alone, with the scenario's solver limits."""
    return solve_collocation(
        cfg,
        start,
        max_iter=scn.solver.max_iter,
        tol=scn.solver.tol,
        time_limit_s=scn.solver.time_limit_s,
        log_dir=log_dir,
        name=name,
        load_last_iterate=load_last_iterate,
    )
