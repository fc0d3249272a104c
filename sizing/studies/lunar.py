"""Lunar-transfer study: minimum-fuel GEO-to-lunar-orbit transfer (seed 002 Sec 3), flown and verified.

Steps: ballistic scan of departures (:func:`formulations.lunar_guess.scan`), a capture
simulation on the best arcs until one reaches the target orbit
(:func:`formulations.lunar_guess.simulate`), laid on the three phases' meshes
(:func:`formulations.lunar_mesh.lay_trajectory`); the multi-phase Hermite-Simpson NLP
(:mod:`formulations.lunar_transfer`) solved with IPOPT and refined where its segments'
error is above the rule of :class:`formulations.lunar_verify.Tolerance`, each pass started
from the last one's solution and multipliers (:func:`refine`); a last solve with every
segment split in two, whose change of m_f/m_0 says the mesh has converged; then the
verification of the final solution segment by segment with DOP853 and against the
Jacobi-constant bound on its thrust delta-V (:func:`formulations.lunar_verify.verify`).
A transfer that fails the verification is an ``error``, with its figures and the reason.
"""

from __future__ import annotations

import dataclasses
import datetime
import math
import time
from pathlib import Path

import numpy as np
import pyomo.environ as pyo

from formulations import lunar_guess as guess
from formulations import lunar_mesh as lm
from formulations import lunar_transfer as lt
from formulations import lunar_verify as lv
from formulations.core import pbrfbp as P
from formulations.core.constants import DAY
from sizing import transfer_checkpoint, transfer_store
from sizing.catalog import Catalog
from sizing.errors import InputError, InputIssue
from sizing.results import StudyResult
from sizing.scenario import Scenario
from sizing.solvers import Divergence, Multipliers, iteration_rows, log_text, solve_nlp
from sizing.studies import lunar_fast
from sizing.studies.lunar_policy import (  # noqa: F401 - the policy, read here and by the tests
    CARRIED_TRIAL_ITER,
    CARRY_BELOW,
    CONVERGE_START,
    FIXED_BARRIER_DIVERGENCE,
    GUARD_FACTOR,
    INTERMEDIATE_MAX_ITER,
    IPOPT_OPTIONS,
    ITERATE_INF_PR,
    MASS_REFINE_MAX_ITER,
    MASS_STEP_GROWTH,
    MASS_STEP_KG,
    MASS_STEP_MAX_ITER,
    MASS_STEP_MAX_ITER_REFINED,
    MASS_STEP_MIN_KG,
    MASS_STEP_OPTIONS_REFINED,
    MASS_WALK_REFINEMENTS,
    OBJECTIVE_SCALING,
    PIN_TOL_DAYS,
    RESAMPLED_START,
    SECONDS_PER_SEGMENT_ITERATION,
    SETTLED_SWING,
    SETTLED_WINDOW,
    SMALL_REFINEMENT,
    SPLIT_MAX_ITER,
    SPLIT_PIECE_ITER,
    TOLERANCE,
    WARM_DIVERGENCE,
    WARM_MAX_ITER,
)
from sizing.studies.upstream import other_result, other_scenario


def thruster_numbers(scn: Scenario, cat: Catalog) -> tuple[float, float]:
    """Maximum thrust (N) and Isp (s) of the scenario's thruster and propellant."""
    thr = cat.thrusters[scn.vehicle.thruster]
    if thr.thrust_nom_N is None:
        raise InputError(
            [
                InputIssue(
                    str(scn.path),
                    None,
                    "vehicle.thruster",
                    f"thruster {thr.name!r} has no thrust in thrusters.csv; the lunar transfer needs T_max",
                )
            ]
        )
    return thr.thrust_nom_N, cat.performance(thr.name, scn.vehicle.propellant).isp_s


def config(scn: Scenario, cat: Catalog) -> lt.TransferConfig:
    tr = scn.transfer
    tmax, isp = thruster_numbers(scn, cat)
    return lt.TransferConfig(
        m0_kg=tr.m0_kg,
        tmax_N=tmax,
        isp_s=isp,
        c0=tr.clock_c0,
        r_target_m=tr.r_target_km * 1e3,
        band_m=tr.band_km * 1e3,
        dv0_max_ms=tr.dv0_max_kms * 1e3 if tr.dv0_max_kms > 0 else None,
        tf_days=(tr.tf_min_days, tr.tf_max_days),
        r_departure_m=tr.r_departure_km * 1e3,
        r_capture_m=tr.r_capture_km * 1e3,
    )


def find_guess(scn: Scenario, cfg: lt.TransferConfig, progress=lambda s: None) -> dict:
    """Scan, then simulate the capture on the best arcs until one reaches the target orbit."""
    tr = scn.transfer
    w = tuple(tr.scan_window_days)
    if len(w) != 2 or not 0 < w[0] < w[1]:
        raise InputError(
            [
                InputIssue(
                    str(scn.path),
                    None,
                    "transfer.scan_window_days",
                    f"expected two increasing positive days [start, end], got {list(w)}",
                )
            ]
        )
    angles = np.linspace(0.0, 2 * np.pi, tr.scan_angles, endpoint=False)
    t0 = time.perf_counter()
    arcs = guess.scan(angles, np.asarray(tr.scan_dv_ms), angles, window_days=w, c0=cfg.c0)
    scan_s = time.perf_counter() - t0
    near = sorted((a for a in arcs if a.r_min_m < 40000e3), key=lambda a: a.energy)
    progress(f"  scan: {len(arcs)} arcs in {scan_s:.1f} s, {len(near)} pass within 40000 km of the Moon")
    captured = []
    tried = 0
    fixed = cfg.tf_days[0] == cfg.tf_days[1]
    for arc in near[: tr.candidates]:
        # stop within the arrival band (at least 20 km): a wider orbit is perturbed more
        law = guess.CaptureLaw(
            r_target_m=cfg.r_target_m,
            tol_m=max(20e3, cfg.band_m),
            t_on_days=arc.t_min_days - 3.0,
            efficiency=tr.capture_efficiency,
        )
        sol, reached = guess.simulate(
            arc, cfg.m0_kg, cfg.tmax_N, cfg.isp_s, law=law, c0=cfg.c0, t_max_days=cfg.tf_days[1]
        )
        tried += 1
        if reached and fixed:
            # the time of flight is fixed: the guess coasts on the orbit to it (lunar_guess.coast_to)
            sol, law = guess.coast_to(sol, arc, law, cfg.tf_days[1], c0=cfg.c0)
        if reached:
            captured.append((arc, sol, law))
    if not captured:
        return {"arc": None, "scan_arcs": len(arcs), "scan_s": scan_s, "tried": tried, "captured": []}
    captured.sort(key=lambda c: -c[1].y[5, -1])
    arc, sol, law = captured[0]
    t_f = sol.y[0, -1] * P.TU / DAY
    held = f" and coasts on it to {t_f:.1f} d" if math.isfinite(law.t_off_days) else ""
    progress(
        f"  capture guess ({tried} arcs simulated): arc r_min {arc.r_min_m / 1e3:.0f} km at "
        f"{arc.t_min_days:.1f} d reaches the target at {min(t_f, law.t_off_days):.1f} d{held}, "
        f"m_f/m_0 {sol.y[5, -1] / cfg.m0_kg:.4f}, s {sol.t[-1]:.0f}"
    )
    return {
        "arc": arc,
        "sol": sol,
        "law": law,
        "scan_arcs": len(arcs),
        "scan_s": scan_s,
        "tried": tried,
        "tf_days": t_f,
        "mf_m0": sol.y[5, -1] / cfg.m0_kg,
        "captured": captured,
    }


def laid_guess(scn: Scenario, cfg: lt.TransferConfig, captured) -> dict:
    """A captured guess (arc, simulation, law) laid on the initial meshes of the phases."""
    arc, sim, law = captured
    return lm.lay_trajectory(sim.sol, float(sim.t[-1]), cfg.c0, law.control, cfg, arc.phi0, initial_counts(scn))


def best_start(scn: Scenario, cfg: lt.TransferConfig, captured: list, *, log_dir=None, progress=lambda s: None):
    """Solve each of the first ``transfer.starts`` captured guesses on the initial mesh and
    return (laid guess, its optimum, the optimum's multipliers, one record per start) of the
    one that keeps the most mass. The optimum and multipliers are None when no start
    converged (refinement then starts from the best guess as usual)."""
    tr = scn.transfer
    records, best = [], None
    for k, c in enumerate(captured[: tr.starts]):
        start = laid_guess(scn, cfg, c)
        m, res, build_s = solve_from_primal(scn, cfg, start, log_dir=log_dir, name=f"{scn.name}-start{k + 1}")
        arc = c[0]
        rec = {
            "start": k + 1,
            "arc_days": arc.t_min_days,
            "arc_r_min_km": arc.r_min_m / 1e3,
            "sun_phase0_rad": arc.phi0,
            "guess_mf_m0": float(c[1].y[5, -1] / cfg.m0_kg),
            "status": res.status,
            "iterations": res.iterations,
            "wall_s": res.wall_s,
            "mf_m0": float(pyo.value(m.transfer.mf)) if res.ok else None,
        }
        records.append(rec)
        progress(
            f"  start {k + 1} of {min(tr.starts, len(captured))} (arc at {arc.t_min_days:.1f} d, Sun phase "
            f"{arc.phi0:.2f} rad): {res.status} after {res.iterations} iterations in {res.wall_s:.0f} s"
            + (f", m_f/m_0 {rec['mf_m0']:.6f}" if res.ok else "")
        )
        if chosen_start(records) == k:
            best = (start, lt.solution(m.transfer), res.multipliers)
    if best is None:
        return laid_guess(scn, cfg, captured[0]), None, None, records
    records[chosen_start(records)]["chosen"] = True
    return best[0], best[1], best[2], records


def chosen_start(records: list) -> int | None:
    """Index of the start that keeps the most mass among those that converged (the first of
    equals, so that a later start must beat it), or None when none did."""
    ok = [(r["mf_m0"], -k) for k, r in enumerate(records) if r["mf_m0"] is not None]
    return -max(ok)[1] if ok else None


def guard_s(time_limit_s: float, segments: int, max_iter: int) -> float:
    """The wall-clock guard of a transfer solve: the scenario's ``time_limit_s`` or, when
    larger, :data:`GUARD_FACTOR` times what ``max_iter`` iterations take on this mesh at the
    measured rate, so that the iteration limit, not the clock or the machine's load, ends a
    solve."""
    return max(time_limit_s, GUARD_FACTOR * SECONDS_PER_SEGMENT_ITERATION * segments * max_iter)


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
        options={**IPOPT_OPTIONS, **(options or {})},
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


def before_split(passes: list[dict], over: bool, handed: int | None, max_passes: int) -> str:
    """What :func:`refine` does next before its every-segment split, ``over`` saying whether
    segments of the last pass are over the rule: ``refine`` while they are and passes are left
    (the pass's kind then from :func:`next_pass`), ``unmeasured`` when they are and none are
    left; on a mesh within the rule, ``split`` from a converged pass, else ``converge``: the
    stopped pass's optimum first, on its own mesh. The rule is checked again on that
    optimum, which may move segments over it; when the converge pass (``handed``, the pass
    count after it) stops too, it is handed on to the split as it is."""
    if over:
        return "refine" if len(passes) < max_passes else "unmeasured"
    if passes[-1]["converged"] or len(passes) == handed:
        return "split"
    return "converge"


def next_pass(passes: list[dict], added: int) -> str:
    """The kind of the next pass while segments are over the rule, when the refinement would
    add ``added`` segments: ``refine`` (split where the error is, from the primal point) or
    ``converge`` (the same mesh again, from the last pass's multipliers), when the last pass
    was a ``converge`` pass that stopped at its limit, or a refinement that stopped at its
    limit and either

    - the refinement is small (:data:`SMALL_REFINEMENT`), or
    - it left a larger share of its segments over the rule than the pass before it (a share:
      a finer mesh has more segments to be over). A stopped pass is handed on at any primal
      infeasibility within :data:`ITERATE_INF_PR`, and the iterate it stops on may be
      mid-swing, buying m_f/m_0 with infeasibility; the error estimate then measures the
      infeasibility, not the mesh."""
    last = passes[-1]
    if last["converged"]:
        return "refine"
    if last["kind"] == "converge":
        return "converge"  # stopped at its limit: on from where it stopped, its state kept
    if last["kind"] != "refine":
        return "refine"
    if added < SMALL_REFINEMENT * last["segments"]:
        return "converge"
    if len(passes) >= 2:
        share = [p["segments_over_tolerance"] / p["segments"] for p in passes[-2:]]
        if share[1] > share[0]:
            return "converge"
    return "refine"


def carried_start(passes: list[dict], multipliers: Multipliers | None, mesh: lt.Mesh, pieces) -> Multipliers | None:
    """The multipliers a refinement pass tries first (:func:`pass_starts`): the last pass's,
    carried onto ``mesh.split(pieces)``, when that pass converged (its optimum's) and the
    refinement splits under :data:`CARRY_BELOW` of its segments; else None (the primal
    start)."""
    k = np.asarray(pieces, int)
    if multipliers is None or not passes[-1]["converged"] or (k > 1).mean() >= CARRY_BELOW:
        return None
    return Multipliers(
        *(lm.carry_multipliers(getattr(multipliers, f), mesh, k) for f in ("constraints", "lower", "upper"))
    )


def _pass_record(k: int, kind: str, sol: dict, res, build_s: float, start: str, est: dict, ratio: np.ndarray) -> dict:
    return {
        "pass": k,
        "kind": kind,
        "segments": int(len(sol["phase"])),
        "segments_per_phase": [int(c) for c in lt.mesh_of(sol).counts],
        "iterations": res.iterations,
        "wall_s": res.wall_s,
        "build_s": build_s,
        "status": res.status if res.ok else f"iteration limit (inf_pr {res.extra['inf_pr']:.1e})",
        "converged": res.ok,
        "start": start,
        "mf_m0": float(sol["mr"][-1]),
        "max_position_jump_km": float(est["position_km"].max()),
        "max_velocity_jump_ms": float(est["velocity_ms"].max()),
        "correction_dv_ms": float(est["velocity_ms"].sum()),
        "segments_over_tolerance": int((ratio > 1).sum()),
    }


PassStart = tuple[Multipliers | None, dict | None, Divergence | None, str, int | None]


def stopped_feasible(res) -> bool:
    """An optimum, or a run stopped at its iteration limit on an iterate within
    :data:`ITERATE_INF_PR` of feasible: an intermediate pass hands it on (INTERMEDIATE_MAX_ITER)."""
    return res.ok or bool(res.extra.get("last_iterate") and res.extra["inf_pr"] <= ITERATE_INF_PR)


def start_taken(kind: str, res, *, trial, warm: bool, last: bool) -> bool:
    """Whether a pass of ``kind`` takes the run ``res`` of one of its starts
    (:func:`pass_starts`) or goes on to the next: a trial (``trial`` iterations) must reach an
    optimum, any other start may stop on a feasible iterate (:func:`stopped_feasible`). A
    split's start from its point alone (not ``warm``) is kept whenever it stops at its
    iteration limit (a piece: the next goes on from it), and a split's ``last`` start is kept
    as it ends; a split's point start that fails otherwise goes on to its kept multipliers."""
    if res.ok:
        return True
    if trial:
        return False
    if stopped_feasible(res):
        return True
    return kind == "split" and ((bool(res.extra.get("last_iterate")) and not warm) or last)


def pass_starts(kind: str, multipliers, resampled: bool, carried: bool, origin: str) -> list[PassStart]:
    """The starts a pass of :func:`refine` tries in turn, each as (multipliers, IPOPT options,
    divergence rule, the record's ``start``, a trial's iteration limit), before IPOPT's default
    start from the primal point (``cold``). A start is left for the next when its run fails,
    is cut as diverged, or stops beyond :data:`ITERATE_INF_PR`; a trial (a limit given) when
    it is not optimal within that limit.

    - ``converge`` (the same mesh again): from the stopped pass's point alone
      (:data:`RESAMPLED_START`), then from its multipliers (:data:`CONVERGE_START`), each held
      to :data:`FIXED_BARRIER_DIVERGENCE`, as the walk's steps on a refined mesh are
      (:data:`MASS_STEP_OPTIONS_REFINED`).
    - a refinement with multipliers ``carried`` onto it (:func:`carried_start`): from them
      (:data:`CONVERGE_START`) as a trial of :data:`CARRIED_TRIAL_ITER`, then from the
      resampled point alone.
    - another refinement: from the multipliers given (the last pass's, on its own mesh, with
      the adaptive barrier) or, when ``resampled`` (an optimum moved onto a finer mesh), from
      its point alone.
    - ``split``: from its point alone (:data:`RESAMPLED_START`), which is kept even when it
      stops (a piece), then, if that run fails, from the kept split's multipliers when given
      (:data:`CONVERGE_START`). The same order as a converge pass, for the same reason:
      measured on the 4.5 kg free-time split (13,338 segments), four pieces of 300 iterations
      each from the last piece's multipliers crept from m_f/m_0 0.951175 to 0.951203 (about
      1e-8 an iteration, inertia corrected at every iteration), and 114 more from them were
      still creeping into the restoration phase; from that iterate's point alone the split was
      optimal after 49 iterations (381 s), at 0.951189.
    """
    point = (None, RESAMPLED_START, None, origin, None)
    if kind == "converge":
        held = FIXED_BARRIER_DIVERGENCE
        warm = [(multipliers, CONVERGE_START, held, "warm", None)] if multipliers is not None else []
        return [(None, RESAMPLED_START, held, "point", None), *warm]
    if carried:
        return [(multipliers, CONVERGE_START, None, "carried", CARRIED_TRIAL_ITER), point]
    if kind == "split":
        warm = [(multipliers, CONVERGE_START, None, "warm", None)] if multipliers is not None else []
        return [point, *warm]
    if multipliers is not None:
        return [(multipliers, None, None, "warm", None)]
    return [point] if resampled else []


def refine(
    cfg: lt.TransferConfig,
    start: dict,
    multipliers: Multipliers | None,
    scn: Scenario,
    *,
    log_dir=None,
    progress=lambda s: None,
    on_pass=None,
    stored: transfer_store.StoredTransfer | None = None,
    resume: dict | None = None,
    keep=None,
    first: str = "refine",
) -> dict:
    """Solve, refine where the segments' error is above :data:`TOLERANCE`, solve again from the
    last solution and multipliers, until no segment is above it (or ``refine_passes``); then
    once more with every segment split in two, to measure how much m_f/m_0 still moves.

    With ``stored`` (a verified transfer of this problem; ``start`` is then its parent) the
    first pass starts from that optimum's point as a refined pass does (:data:`RESAMPLED_START`)
    and the split from the stored split, when the first pass kept the parent's mesh.

    Returns ``{status, passes}`` and either ``message`` (a solve failed) or ``sol``,
    ``multipliers`` and ``mf_change``: the split's change of m_f/m_0, None when the passes
    ran out before every segment met the rule (so no split was solved) or when the split's
    solve failed (then ``split`` says how). ``sol`` is the last solution: the split's when
    it was solved, and then ``parent`` is the solution it was split from; ``coarse`` is the
    first pass's optimum with its multipliers (None when that pass stopped short).
    ``on_pass(record, sol, multipliers)``, when
    given, sees every pass as it ends (to keep or plot it).

    ``first`` is the first pass's kind (:func:`first_pass`): ``converge`` solves ``start``
    again on its own mesh, first from its point alone (:func:`pass_starts`).

    A pass solved with the time pinned at its upper bound (:func:`time_pinned`) whose
    optimum shows the bound does not bind (:func:`bound_released`) is followed by a
    ``converge`` pass on its mesh with the time free, and every later pass is free too.

    ``keep(passes=, sol=, multipliers=, coarse=)``, when given, sees the state after every
    pass before the split, and after every piece of the split that stops short, with
    ``split=`` (its ``sol`` and ``multipliers``); ``resume`` (such a state) goes on from it
    instead of from ``start`` (:mod:`sizing.transfer_checkpoint`), with the split when it
    has one.
    """
    tr = scn.transfer
    passes: list[dict] = []
    freed = []  # the bound a pinned optimum showed not to bind: every pass after it solves with the time free

    def run(pass_cfg, sol_in, mult_in, k, kind, resampled, origin, carried):
        cap = {"refine": INTERMEDIATE_MAX_ITER, "converge": WARM_MAX_ITER, "split": SPLIT_PIECE_ITER}[kind]
        limit = min(scn.solver.max_iter, cap)

        common = dict(
            max_iter=limit,
            tol=scn.solver.tol,
            time_limit_s=scn.solver.time_limit_s,
            log_dir=log_dir,
            name=f"{scn.name}-pass{k}",
            # a stopped split is kept to say how far m_f/m_0 had moved, never as the result;
            # a stopped converge pass is handed on to be converged further (next_pass)
            load_last_iterate=True,
            progress=progress,
        )
        starts = pass_starts(kind, mult_in, resampled, carried, origin)
        for n, (mult_try, opts, held, label, trial) in enumerate(starts):
            m, res, build_s = solve_collocation(
                pass_cfg,
                sol_in,
                multipliers=mult_try,
                options=opts,
                divergence=held,
                **{**common, "max_iter": min(limit, trial or limit)},
            )
            if start_taken(kind, res, trial=trial, warm=mult_try is not None, last=n == len(starts) - 1):
                return m, res, build_s, label
            progress(f"  pass {k}: {label} start {res.status} ({stopped_by(res)}) after {res.iterations} iterations")
        # again from the primal point alone, with IPOPT's default start; a refinement pass that
        # stops there on a feasible iterate hands it on as any intermediate pass does (the
        # first pass from a guess included: it would otherwise lose the whole iteration limit)
        m, res, build_s = solve_from_primal(
            scn, pass_cfg, sol_in, log_dir=log_dir, name=f"{scn.name}-pass{k}", load_last_iterate=True
        )
        if res.extra.get("last_iterate") and not stopped_feasible(res):
            res = dataclasses.replace(res, extra={**res.extra, "last_iterate": False})
        return m, res, build_s, "cold"

    def solve_pass(sol_in, mult_in, kind, resampled=True, origin="resampled", carried=False):
        k = len(passes) + 1
        pinned = cfg if freed else time_pinned(cfg, sol_in)
        m, res, build_s, begun = run(pinned, sol_in, mult_in, k, kind, resampled, origin, carried)
        if not (res.ok or res.extra.get("last_iterate")):
            return (
                None,
                None,
                None,
                (
                    f"IPOPT {res.status} ({res.termination}) on pass {k} "
                    f"({len(sol_in['phase'])} segments) after {res.iterations} iterations; "
                    f"log {res.log_path}"
                ),
            )
        sol = lt.solution(m.transfer)
        est = lv.fast_segment_errors(sol, cfg)
        ratio = TOLERANCE.error_ratio(est)
        rec = _pass_record(k, kind, sol, res, build_s, begun, est, ratio)
        if pinned is not cfg:
            rec["time_pinned_days"] = pinned.tf_days[1]
        elif freed and not any("time_freed_from_days" in p for p in passes):
            rec["time_freed_from_days"] = freed[0]
        passes.append(rec)
        progress(
            f"  pass {k} ({kind}): {rec['segments']} segments {rec['segments_per_phase']}, {rec['status']} "
            f"after {res.iterations} IPOPT iterations in {res.wall_s:.1f} s ({begun} start); "
            f"m_f/m_0 {rec['mf_m0']:.6f}; estimated largest jumps {rec['max_position_jump_km']:.3g} km, "
            f"{rec['max_velocity_jump_ms']:.3g} m/s, correction {rec['correction_dv_ms']:.3g} m/s; "
            f"{rec['segments_over_tolerance']} segments over tolerance"
        )
        if on_pass is not None:
            on_pass(rec, sol, res.multipliers)
        return sol, res.multipliers, ratio, None

    def kept(sol, mult):
        if keep is not None:
            keep(passes=passes, sol=sol, multipliers=mult, coarse=coarse)

    def unpinned(sol, mult, ratio, err):
        # a pinned optimum whose bound does not bind: the same mesh again with the time free
        if err is None and not freed and bound_released(passes[-1], mult):
            freed.append(passes[-1]["time_pinned_days"])
            progress(
                f"  pass {passes[-1]['pass']}: one more day at the {freed[0]:g} d bound would change m_f/m_0 by "
                f"{time_bound_gain(mult):+.2g}: the bound does not bind, so the passes from here solve with the "
                "time free"
            )
            sol, mult, ratio, err = solve_pass(sol, mult, "converge")
            if err is None:
                kept(sol, mult)
        return sol, mult, ratio, err

    def unmeasured(**why):
        # the mesh reached so far as the result, its convergence of m_f/m_0 unmeasured
        return {
            "status": "ok",
            "passes": passes,
            "sol": sol,
            "multipliers": mult,
            "mf_change": None,
            "coarse": coarse,
            **why,
        }

    split = None
    if resume is not None:
        passes.extend(resume["passes"])
        freed.extend(p["time_freed_from_days"] for p in passes if p.get("time_freed_from_days") is not None)
        sol, mult, coarse, err = resume["sol"], resume["multipliers"], resume["coarse"], None
        split = resume.get("split")
        if split is not None and bound_released(passes[-1], mult):
            split = None  # begun with the time pinned at a bound that does not bind: begun again free
        # a resumed split was begun on a mesh within the rule: no refinement to decide
        ratio = TOLERANCE.error_ratio(lv.fast_segment_errors(sol, cfg)) if split is None else None
        if split is None:
            sol, mult, ratio, err = unpinned(sol, mult, ratio, err)
    else:
        if stored is None:
            sol, mult, ratio, err = solve_pass(start, multipliers, first, resampled=False)
        else:
            sol, mult, ratio, err = solve_pass(start, None, "refine", origin="stored")
        # the first mesh's optimum: where a continuation in mass from this transfer is cheap
        coarse = {"solution": sol, "multipliers": mult} if err is None and passes[-1]["converged"] else None
        if err is None:
            kept(sol, mult)
            sol, mult, ratio, err = unpinned(sol, mult, ratio, err)
    if err is not None:
        return {"status": "error", "passes": passes, "message": err}
    if split is None:
        handed = None  # the pass count after a converge pass on a stopped pass's mesh
        while (step := before_split(passes, bool((ratio > 1).any()), handed, tr.refine_passes)) != "split":
            if step == "unmeasured":
                # out of passes: no convergence check to make on a mesh that is not yet within the rule
                return unmeasured()
            pieces = lm.refine_pieces(ratio, max_pieces=tr.refine_max_pieces) if step == "refine" else None
            if step == "converge" or next_pass(passes, int(pieces.sum()) - len(pieces)) == "converge":
                sol, mult, ratio, err = solve_pass(sol, mult, "converge")
                if step == "converge":
                    handed = len(passes)
            else:
                carried = carried_start(passes, mult, lt.mesh_of(sol), pieces)
                start = lm.resample(sol, cfg, pieces)
                sol, mult, ratio, err = solve_pass(start, carried, "refine", carried=carried is not None)
            if err is None:
                kept(sol, mult)
                sol, mult, ratio, err = unpinned(sol, mult, ratio, err)
            if err is not None:
                return {"status": "error", "passes": passes, "message": err}
        split_in, split_mult, origin = lm.resample(sol, cfg, np.full(len(sol["phase"]), 2)), None, "resampled"
        if stored is not None and lt.mesh_of(split_in).same_as(lt.mesh_of(stored.fine)):
            split_in, origin = stored.fine, "stored"
    else:  # a stopped split resumed: on from its iterate and multipliers
        split_in, split_mult, origin = split["sol"], split["multipliers"], "kept"
    spent = 0
    while True:
        # in pieces of SPLIT_PIECE_ITER, each stopped piece kept: a long split goes on where
        # a stopped or killed solve left it
        fine, fine_mult, _, err = solve_pass(split_in, split_mult, "split", origin=origin)
        if err is not None or passes[-1]["converged"]:
            break
        spent += passes[-1]["iterations"]
        split_in, split_mult, origin = fine, fine_mult, "kept"
        if keep is not None:
            keep(passes=passes, sol=sol, multipliers=mult, coarse=coarse, split={"sol": fine, "multipliers": fine_mult})
        if spent >= SPLIT_MAX_ITER:
            break
    if err is None and not passes[-1]["converged"]:
        rec = passes[-1]
        err = (
            f"{rec['status']} after {rec['iterations']} iterations on {rec['segments']} segments; "
            f"m_f/m_0 had moved {fine['mr'][-1] - sol['mr'][-1]:+.1e} and was still moving"
        )
    if err is not None:
        # the mesh within the rule stands; its convergence is what stays unmeasured
        return unmeasured(split=err)
    return {
        "status": "ok",
        "passes": passes,
        "sol": fine,
        "parent": sol,
        "multipliers": fine_mult,
        "mf_change": float(fine["mr"][-1] - sol["mr"][-1]),
        "coarse": coarse,
    }


def first_pass(solver: dict) -> str:
    """The kind of a refinement's first pass (:func:`refine`): ``converge`` after a continuation in
    mass that refined its mesh or walked on a mesh finer than the first
    (``solver["mass_steps"]``, a step with ``refined_segments`` or ``fine_mesh``), else
    ``refine``. Such a walk ends on its fine mesh with a step from the last one's point
    alone (:data:`MASS_STEP_OPTIONS_REFINED`), optimal or stopped at its limit and handed
    on; the first pass solves that step's problem once more, on the same mesh, the same way
    (:data:`RESAMPLED_START`, as every converge pass begins: :func:`pass_starts`)."""
    steps = solver.get("mass_steps", ())
    return "converge" if any("refined_segments" in s or s.get("fine_mesh") for s in steps) else "refine"


def time_pinned(cfg: lt.TransferConfig, start: dict) -> lt.TransferConfig:
    """``cfg`` with the time fixed at its upper bound when the time is free and ``start`` ends
    within :data:`PIN_TOL_DAYS` of that bound; else ``cfg`` itself.

    Why: at such an optimum the bound is weakly active (measured on the 6.5 kg free-time
    transfer at 240 d: one more day is worth about 4e-5 of m_f/m_0, against the barrier's
    1e-9), and the time of the last node is held by its variable bound and the time
    constraint at once, so the active constraints' gradients are dependent; IPOPT crept there
    from pass 15, which reached the bound, to pass 18 (m_f/m_0 +1e-7 an iteration, primal
    infeasibility up to 5e-3), where the problem with the time fixed was optimal after 62
    iterations from the same point (pass 18, 6342 segments, 0.944788). Fixing the time there
    is an active-set choice, not a new problem: the result is the free-time optimum only if
    the bound binds, which :func:`time_bound_gain` measures from the solution's multipliers
    and the result reports."""
    lo, hi = cfg.tf_days
    if lo == hi or float(start["t"][-1]) * P.TU / DAY < hi - PIN_TOL_DAYS:
        return cfg
    return dataclasses.replace(cfg, tf_days=(hi, hi))


def bound_released(rec: dict, multipliers: Multipliers | None) -> bool:
    """True when the pass ``rec`` was solved with the time pinned at its upper bound
    (:func:`time_pinned`), converged, and its multipliers say one more day would lose mass
    (:func:`time_bound_gain` negative): the free-time optimum lies inside the bounds, so
    :func:`refine` solves the same mesh again with the time free."""
    if rec.get("time_pinned_days") is None or not rec.get("converged") or multipliers is None:
        return False
    return time_bound_gain(multipliers) < 0


def time_bound_gain(multipliers: Multipliers) -> float:
    """How much m_f/m_0 one more day would buy at a pinned time (:func:`time_pinned`), from
    the multipliers of the solve that pinned it: the sensitivity of the optimum to the time
    bound is the time constraint's multiplier plus the upper-bound multipliers of every time
    variable (the bound raised with it), each IPOPT's d(objective)/d(bound) (AMPL's sign
    convention, unscaled); the objective is -m_f/m_0 in TU. Positive: the bound binds and
    the pinned optimum is a KKT point of the free-time problem."""
    d_obj = multipliers.constraints.get("transfer.tf_fixed", 0.0) + sum(
        v for k, v in multipliers.upper.items() if k.startswith(("transfer.t[", "transfer.t_c["))
    )
    return -d_obj / (P.TU / DAY)


def summarize(sol: dict, cfg: lt.TransferConfig) -> dict:
    """The issue's summary keys from a collocation solution."""
    state0 = np.array([sol[k][0] for k in ("x", "y", "vx", "vy")])
    return {
        "dv0_kms": P.departure_impulse(state0) / 1e3,
        "transfer_days": float(sol["t"][-1] * P.TU / DAY),
        "mf_m0": float(sol["mr"][-1]),
        "m0_kg": cfg.m0_kg,
        "tmax_N": cfg.tmax_N,
        "isp_s": cfg.isp_s,
        "sun_phase0_rad": float(sol["phi0"] % (2 * math.pi)),
        "propellant_kg": cfg.m0_kg * (1 - float(sol["mr"][-1])),
        "mesh_segments": int(len(sol["phase"])),
        "segments_per_phase": {p: int(c) for p, c in zip(lt.PHASES, lt.mesh_of(sol).counts)},
        "r_final_target_km": cfg.r_target_m / 1e3,
        "band_km": cfg.band_m / 1e3,
        "fixed_time": cfg.tf_days[0] == cfg.tf_days[1],
    }


def nodes(sol: dict, cfg: lt.TransferConfig) -> dict:
    """Every collocation point of every phase in time order (node, midpoint, node, ...; a
    phase boundary once), in the synodic frame: ``phase`` names the phase of the segment a
    point starts or lies in, ``s`` is the point's regularized time within its phase."""
    mesh = lt.mesh_of(sol)
    n = mesh.n_segments
    ds = lt.segment_ds(sol)
    seg_start = np.concatenate([[0.0], np.cumsum(ds)])
    phase_start = np.array([seg_start[np.flatnonzero(mesh.phase == p)[0]] for p in range(len(lt.PHASES))])
    local = seg_start[:-1] - phase_start[mesh.phase]
    s = np.empty(2 * n + 1)
    s[0:-1:2], s[1::2], s[-1] = local, local + ds / 2, local[-1] + ds[-1]
    ph = lt.point_phase(mesh)
    return {
        "s": s,
        "t": sol["t"],
        "x": sol["x"],
        "y": sol["y"],
        "vx": sol["vx"],
        "vy": sol["vy"],
        "m": sol["mr"] * cfg.m0_kg,
        "throttle": sol["pi"],
        "theta": sol["th"],
        "is_midpoint": (np.arange(2 * n + 1) % 2 == 1),
        "phase": [lt.PHASES[p] for p in ph],
    }


def segment_table(sol: dict, jumps: dict) -> dict:
    """Every segment's start time, phase and verification jumps (the report plots them)."""
    return {
        "t_days": (sol["t"][0:-1:2] * P.TU / DAY).tolist(),
        "phase": [lt.PHASES[p] for p in sol["phase"]],
        "position_jump_km": jumps["position_km"].tolist(),
        "velocity_jump_ms": jumps["velocity_ms"].tolist(),
        "mass_jump_rel": jumps["mass_rel"].tolist(),
    }


def initial_counts(scn: Scenario) -> tuple[int, int, int]:
    tr = scn.transfer
    return tr.departure_segments, tr.cruise_segments, tr.capture_segments


def continuation_source(scn: Scenario, cat: Catalog, upstream, progress) -> StudyResult:
    """The transfer ``transfer.continue_from`` names: a lunar study's, or the one an LPS
    chain solved at its sized wet mass.

    Raises:
        InputError: the name is not a lunar scenario nor an LPS chain (``size_satellite``).
    """
    key, name = "transfer.continue_from", scn.transfer.continue_from
    base = upstream[name] if upstream is not None and name in upstream else None
    # a transfer handed on in upstream may have no scenario file (an LPS chain's own
    # transfer at a sized mass continues from the one before it): only check the others
    if base is None or base.kind != "lunar":
        src = other_scenario(scn, cat, name, key=key, kind=("lunar", "lps"))
        if src.kind == "lps" and not src.constellation.size_satellite:
            raise InputError(
                [
                    InputIssue(
                        str(scn.path),
                        None,
                        key,
                        f"expected a lunar scenario or an LPS chain (size_satellite = true), "
                        f"{name!r} solves no transfer",
                    )
                ]
            )
        if base is None:
            base = other_result(scn, cat, name, key=key, kind=src.kind, progress=progress)
    # a chain whose design misses a requirement (coverage, say) still solved its transfer
    return base.artifacts.get("transfer", base) if base.kind == "lps" else base


def settled(res) -> bool:
    """Whether the run of ``res`` ended with its objective within :data:`SETTLED_SWING` over
    its last :data:`SETTLED_WINDOW` iterations."""
    tail = [objective for _, objective, _ in iteration_rows(log_text(res))[-(SETTLED_WINDOW + 1) :]]
    return len(tail) > SETTLED_WINDOW and max(tail) - min(tail) <= SETTLED_SWING


def continue_in_mass(
    scn: Scenario,
    cfg: lt.TransferConfig,
    sol: dict,
    multipliers: Multipliers | None,
    m_from_kg: float,
    *,
    log_dir=None,
    progress=lambda s: None,
    resume: dict | None = None,
    keep=None,
) -> dict:
    """Walk an optimum at ``m_from_kg`` to ``cfg.m0_kg`` in steps of mass on its own mesh,
    each from the last step's solution and multipliers (:data:`MASS_STEP_KG`; after a
    refinement from its solution alone, below). A primal
    point alone (a stored first-mesh optimum) is first solved again at its own mass, for its
    multipliers, under this problem's time bounds and the study's iteration limit: a source
    of the same mass and another time of flight (the paper-time optimum for the free-time
    transfer) is continued in time by that solve alone. Returns ``{status, steps}`` and
    ``sol`` and ``multipliers``, or ``message`` when a step shorter than
    :data:`MASS_STEP_MIN_KG` fails.

    ``keep(m_kg=, step_kg=, sol=, multipliers=, steps=)``, when given, sees the state after
    every converged step (and after the re-solve of a primal point); ``resume`` (such a
    state) goes on from it instead of from ``sol`` (:mod:`sizing.transfer_checkpoint`).

    Where no step of :data:`MASS_STEP_MIN_KG` or more converges, the mesh is refined at the
    last optimum's mass, up to :data:`MASS_WALK_REFINEMENTS` times (a step record with
    ``refined_segments``), and the walk goes on on the finer mesh. There a step that stops at
    its iteration limit (:data:`MASS_STEP_MAX_ITER_REFINED`) on an iterate within
    :data:`ITERATE_INF_PR` of feasibility, its m_f/m_0 settled (:func:`settled`), is handed
    on as the next step's start (the next step no longer), as an intermediate refinement
    pass is, for there the steps creep as the converge passes do; and there a step starts
    from the last one's primal point alone with a barrier fixed at 1e-9
    (:data:`MASS_STEP_OPTIONS_REFINED`), not from its multipliers. On the first mesh a stopped
    step is a failed one: the walk's refinement follows.

    A source finer than the scenario's first mesh (:func:`initial_counts`: a stored transfer's
    first-pass optimum, as the LPS chain's transfer at its sized mass starts from) is walked
    as a refined mesh from its first step (a step record with ``fine_mesh``)."""
    steps: list[dict] = list(resume["steps"]) if resume is not None else []
    common = dict(tol=scn.solver.tol, time_limit_s=scn.solver.time_limit_s, log_dir=log_dir, progress=progress)

    def step_to(
        m_kg: float, start: dict, mult, accept_stopped=False, settle=False, refining=False, fine_mesh=False, **kw
    ):
        # a step from an optimum at the upper time bound pins it there, as a mesh pass does
        step_cfg = time_pinned(dataclasses.replace(cfg, m0_kg=m_kg), start)
        model, res, _ = solve_collocation(
            step_cfg,
            start,
            multipliers=mult,
            name=f"{scn.name}-mass{m_kg:.4g}" + ("-refined" if refining else ""),
            load_last_iterate=accept_stopped,
            **{**common, **kw},
        )
        # a stopped feasible iterate is handed on where the refinement's first pass follows,
        # as a stopped refinement pass is, and by a step on a refined mesh
        handed = res.ok or bool(
            accept_stopped
            and res.extra.get("last_iterate")
            and res.extra["inf_pr"] <= ITERATE_INF_PR
            and (not settle or settled(res))
        )
        rec = {"m0_kg": m_kg, "status": res.status, "iterations": res.iterations, "wall_s": res.wall_s}
        if refining:
            rec["refined_segments"] = len(start["phase"])
        if fine_mesh:
            rec["fine_mesh"] = True
        if step_cfg.tf_days != cfg.tf_days:
            rec["time_pinned_days"] = step_cfg.tf_days[1]
        if handed:
            rec["mf_m0"] = float(pyo.value(model.transfer.mf))
        steps.append(rec)
        progress(
            f"  {'mesh refined at' if refining else 'mass step to'} {m_kg:.4g} kg "
            f"({len(lt.mesh_of(start).phase)} segments): "
            + (f"{res.status}" if res.ok else f"{res.status} ({stopped_by(res)})")
            + f" after {res.iterations} iterations in {res.wall_s:.0f} s"
            + (f", m_f/m_0 {rec['mf_m0']:.6f}" if handed else "")
            + (" (a feasible iterate, handed on)" if handed and not res.ok else "")
        )
        return (lt.solution(model.transfer), res.multipliers) if handed else (None, None)

    if resume is not None:
        sol, multipliers, m, step = resume["sol"], resume["multipliers"], resume["m_kg"], resume["step_kg"]
    else:
        if multipliers is None:
            # the study's own limit, not a step's: the source's problem may differ in more than
            # mass (a fixed-time optimum with its time freed climbed for 500 iterations)
            sol, multipliers = step_to(
                m_from_kg,
                sol,
                None,
                options=RESAMPLED_START,
                max_iter=scn.solver.max_iter,
                accept_stopped=m_from_kg == cfg.m0_kg,
            )
            if sol is None:
                return {
                    "status": "error",
                    "steps": steps,
                    "message": f"the source's optimum at {m_from_kg:g} kg did not converge again",
                }
        m, step = m_from_kg, MASS_STEP_KG
        if keep is not None:  # a resume then skips this re-solve too (5-8 minutes on 1670 segments)
            keep(m_kg=m, step_kg=step, sol=sol, multipliers=multipliers, steps=steps)
    refined = sum("refined_segments" in s for s in steps)
    first_mesh = sum(initial_counts(scn))

    def step_rules() -> dict:
        # on the first mesh from the last optimum's multipliers, a stopped step a failed one; on
        # a refined mesh (by this walk, or a source finer than the first mesh) from the last
        # step's point alone, a settled stopped step handed on
        if refined or len(sol["phase"]) > first_mesh:
            return dict(
                mult=None,
                fine_mesh=True,
                options=MASS_STEP_OPTIONS_REFINED,
                max_iter=MASS_STEP_MAX_ITER_REFINED,
                divergence=FIXED_BARRIER_DIVERGENCE,
                accept_stopped=True,
            )
        # the adaptive barrier of every warm start (sizing.solvers.WARM_START): see the design notes
        return dict(mult=multipliers, options={}, max_iter=MASS_STEP_MAX_ITER, divergence=WARM_DIVERGENCE)

    while m != cfg.m0_kg:
        # within a rounding of the step, the last one ends at the mass itself (not 1e-15 short)
        nxt = cfg.m0_kg if abs(cfg.m0_kg - m) <= step * (1 + 1e-9) else m + math.copysign(step, cfg.m0_kg - m)
        new, new_mult = step_to(nxt, sol, settle=True, **step_rules())
        if new is not None:
            # a step handed on stopped at its limit (its status an error) is not made longer
            grow = MASS_STEP_GROWTH if steps[-1]["status"] != "error" else 1.0
            sol, multipliers, m, step = new, new_mult, nxt, min(grow * step, MASS_STEP_KG)
            if keep is not None:
                keep(m_kg=m, step_kg=step, sol=sol, multipliers=multipliers, steps=steps)
            continue
        step /= 2
        if step >= MASS_STEP_MIN_KG:
            continue
        failed = (
            f"no mass step of {2 * step:.3g} kg or more from {m:.4g} kg converged within {step_rules()['max_iter']} "
            f"iterations on {len(sol['phase'])} segments (on the way from {m_from_kg:g} to {cfg.m0_kg:g} kg)"
        )
        m_cfg = dataclasses.replace(cfg, m0_kg=m)
        pieces = lm.refine_pieces(
            TOLERANCE.error_ratio(lv.fast_segment_errors(sol, m_cfg)), max_pieces=scn.transfer.refine_max_pieces
        )
        if refined >= MASS_WALK_REFINEMENTS or (pieces == 1).all():
            return {"status": "error", "steps": steps, "message": failed}
        new, new_mult = step_to(
            m,
            lm.resample(sol, m_cfg, pieces),
            None,
            options=RESAMPLED_START,
            max_iter=MASS_REFINE_MAX_ITER,
            refining=True,
        )
        if new is None:
            return {
                "status": "error",
                "steps": steps,
                "message": f"{failed}; the mesh refined there ({int(pieces.sum())} segments) did not converge "
                f"within {MASS_REFINE_MAX_ITER} iterations",
            }
        sol, multipliers, step, refined = new, new_mult, 2 * step, refined + 1
        if keep is not None:
            keep(m_kg=m, step_kg=step, sol=sol, multipliers=multipliers, steps=steps)
    return {"status": "ok", "steps": steps, "sol": sol, "multipliers": multipliers}


def checkpoint_of(scn: Scenario, cat: Catalog, cfg: lt.TransferConfig):
    """The :mod:`sizing.transfer_checkpoint` checkpoint of this study, or None when switched off."""
    from sizing import cache
    from sizing.solvers import ipopt_info

    source = scn.transfer.continue_from
    if source:
        try:
            source = cache.scenario_document(
                other_scenario(scn, cat, source, key="transfer.continue_from", kind=("lunar", "lps"))
            )
        except InputError:  # a transfer an LPS chain hands on has no scenario file
            pass
    ip = ipopt_info()
    return transfer_checkpoint.for_study(
        scn.name,
        {
            "scenario": cache.scenario_document(scn),
            "continue_from": source,
            "problem": transfer_store.problem_of(cfg),
            # progress included: newer progress pulled from elsewhere must win over this checkpoint
            "stored transfers": transfer_store.folder_digest(cat.root),
            "ipopt": f"{ip.version} {ip.linear_solver} {cache.file_digest(ip.path)}",
        },
    )


def _begin(scn, cat, cfg, stored, upstream, log_dir, progress, ck, state, keep_progress=False):
    """Where the refinement starts: ``begun`` (``solver``, ``g`` the guess's summary,
    ``start_origin``, ``laid``, ``stored_coarse``) with ``start`` and ``multipliers``, or a
    StudyResult when there is no start (no guess, a failed continuation). ``state`` is a
    mass step to resume from; ``keep_progress`` keeps every mass step in the catalog."""
    tr = scn.transfer
    solver: dict = {}
    stored_coarse = None
    if stored is not None:
        # a verified transfer of this very problem: solved and verified again from it
        rec = stored.record
        progress(
            f"  starting from the stored transfer {stored.path.name} "
            f"({lt.mesh_of(stored.parent).n_segments} and {lt.mesh_of(stored.fine).n_segments} segments, "
            f"made {rec.get('date', '?')} in {rec.get('nlp_iterations', '?')} IPOPT iterations)"
        )
        start = laid = stored.parent
        multipliers = None
        g = dict(rec.get("guess", {}))
        stored_coarse = {"solution": stored.coarse, "multipliers": None} if stored.coarse is not None else None
        solver["stored_start"] = {"file": str(stored.path.relative_to(cat.root)), **rec}
        start_origin = f"stored transfer {solver['stored_start']['file']} (made {rec.get('date', '?')})"
    elif tr.continue_from:
        # continuation in mass: a heavier spacecraft brakes too slowly for the capture law, so
        # its guess is the optimum of a lighter one (same trajectory family, less thrust per kg)
        if state is not None:  # resumed at a mass step: the source is not needed again
            begun, m_from = state["begun"], state["m_from_kg"]
            solver = begun["solver"]
            src = {"solution": None, "multipliers": None}
        else:
            base = continuation_source(scn, cat, upstream, progress)
            if base.status not in ("optimal", "feasible"):
                return StudyResult(
                    scn.name,
                    "lunar",
                    "error",
                    message=f"continuation source {tr.continue_from}: {base.status}: {base.message}",
                )
            # on the source's first mesh, where a step is cheap (the refined meshes are 4-8 times
            # larger), then refined at this mass as from a guess
            # with no first mesh (a transfer stored without one), on the mesh before its split
            src = base.artifacts.get("coarse") or (
                {"solution": base.artifacts["parent"], "multipliers": None}
                if base.artifacts.get("parent") is not None
                else {"solution": base.artifacts["solution"], "multipliers": base.artifacts.get("multipliers")}
            )
            m_from = base.summary["m0_kg"]
            solver["continued_from"] = tr.continue_from
            g = {
                k: base.summary[k]
                for k in (
                    "guess_days",
                    "guess_mf_m0",
                    "guess_m0_kg",
                    "guess_arc_r_min_km",
                    "guess_arc_days",
                    "scan_arcs",
                )
            }
            begun = {
                "solver": solver,
                "g": g,
                "start_origin": f"continued in mass from {tr.continue_from}",
                "laid": src["solution"],
                "stored_coarse": None,
            }

        def keep(**step):
            if ck is not None:
                ck.save("mass", begun=begun, m_from_kg=m_from, **step)
            if keep_progress:
                _keep_mass_progress(scn, cat.root, cfg, begun, m_from, **step)

        walked = continue_in_mass(
            scn,
            cfg,
            src["solution"],
            src["multipliers"],
            m_from,
            log_dir=log_dir,
            progress=progress,
            resume=state,
            keep=keep if ck is not None or keep_progress else None,
        )
        solver["mass_steps"] = walked["steps"]
        if walked["status"] != "ok":
            return StudyResult(
                scn.name,
                "lunar",
                "error",
                sections={"solver": solver},
                message=f"continuation from {tr.continue_from}: {walked['message']}",
            )
        return begun, walked["sol"], walked["multipliers"]
    else:
        found = find_guess(scn, cfg, progress)
        if found["arc"] is None:
            return StudyResult(
                scn.name,
                "lunar",
                "error",
                message=f"no initial guess: none of the {found['tried']} best scan arcs was captured "
                f"into the {cfg.r_target_m / 1e3:g} km orbit by the feedback law at "
                f"{cfg.m0_kg:g} kg; widen [transfer] scan_*, raise candidates or set "
                "continue_from",
                summary={"scan_arcs": found["scan_arcs"]},
            )
        if tr.starts > 1:
            laid, optimum, mult, records = best_start(scn, cfg, found["captured"], log_dir=log_dir, progress=progress)
            solver["starts"] = records
            # the refinement's first pass starts from the best start's optimum and multipliers
            start, multipliers = (optimum, mult) if optimum is not None else (laid, None)
        else:
            laid = start = laid_guess(scn, cfg, found["captured"][0])
            multipliers = None
        solver["scan_s"] = found["scan_s"]
        start_origin = "built-in guess (scan and capture law)"
        g = {
            "guess_days": found["tf_days"],
            "guess_mf_m0": found["mf_m0"],
            "guess_m0_kg": cfg.m0_kg,
            "guess_arc_r_min_km": found["arc"].r_min_m / 1e3,
            "guess_arc_days": found["arc"].t_min_days,
            "scan_arcs": found["scan_arcs"],
        }
    begun = {"solver": solver, "g": g, "start_origin": start_origin, "laid": laid, "stored_coarse": stored_coarse}
    return begun, start, multipliers


def solve(
    scn: Scenario,
    cat: Catalog,
    *,
    log_dir=None,
    progress=lambda s: None,
    upstream=None,
    keep_progress: bool = False,
    **_,
) -> StudyResult:
    """A verified transfer of ``scn`` (module docstring). It starts from, in this order: this
    study's checkpoint (:mod:`sizing.transfer_checkpoint`), the stored transfer of its
    problem, the stored progress of a stopped solve of it (:mod:`sizing.transfer_store`), a
    continuation (``continue_from``) or the built-in guess. ``keep_progress`` keeps the
    progress in the catalog after every mesh pass (``sizing solve --store-transfer``)."""
    t_start = time.perf_counter()
    cfg = config(scn, cat)
    tr = scn.transfer
    stored = transfer_store.find(cat.root, cfg) if tr.use_stored else None
    ck = checkpoint_of(scn, cat, cfg)
    state = ck.load() if ck is not None else None
    said = None
    if state is not None:
        where = transfer_checkpoint.describe(state)
        said = f"the checkpoint {ck.path} ({where})"
    elif stored is None and tr.use_stored:
        kept_progress = transfer_store.find_progress(cat.root, cfg)
        if kept_progress is not None:
            state, where = _state_of(kept_progress), kept_progress.describe()
            said = where
    if said is not None:
        progress(f"  resuming from {said}")
        state["begun"]["solver"].setdefault("resumed_from", []).append(where)
    near = None
    if state is None and stored is None and tr.use_stored:
        near = transfer_store.nearest(cat.root, cfg)
    elif state is None and stored is not None and tr.resolve_stored:
        near = transfer_store.Neighbour(stored.path, stored.problem, 0.0, {})  # solved again from itself
    if near is not None:
        out = _from_neighbour(scn, cfg, near, progress)
        if out["status"] == "ok":
            begun = _neighbour_begun(near)
        else:
            progress(f"  the continuation from {near.path.name} failed ({out['message']}): solved as without it")
            near = None
    if near is not None:
        start = multipliers = None
    elif state is not None and state["stage"] == "pass":
        begun, start, multipliers = state["begun"], None, None
    else:
        began = _begin(scn, cat, cfg, stored, upstream, log_dir, progress, ck, state, keep_progress)
        if isinstance(began, StudyResult):
            began.wall_s = time.perf_counter() - t_start
            return began
        begun, start, multipliers = began
    solver, g, start_origin, laid = begun["solver"], begun["g"], begun["start_origin"], begun["laid"]

    def keep(**state_now):
        if ck is not None:
            ck.save("pass", begun=begun, **state_now)
        if keep_progress:
            _keep_progress(scn, cat.root, cfg, begun, **state_now)

    if near is not None:
        solver["continued_from_stored"] = {"file": near.path.name, "changed": near.changed, "walk": out["walk"]}
        solver["path"] = "compiled derivatives, bang-bang structure (sizing.studies.lunar_fast)"
    elif stored is not None and not tr.resolve_stored and state is None:
        progress("  not solved again (resolve_stored = false): its split is verified as stored")
        out = as_stored(stored)
        solver["resolved"] = False
    else:
        out = refine(
            cfg,
            start,
            multipliers,
            scn,
            log_dir=log_dir,
            progress=progress,
            stored=stored,
            resume=state if state is not None and state["stage"] == "pass" else None,
            keep=keep if ck is not None or keep_progress else None,
            first=first_pass(solver),
        )
    passes = out["passes"]
    solver.update(
        {
            "passes": passes,
            "nlp_iterations": sum(p["iterations"] for p in passes),
            "nlp_wall_s": sum(p["wall_s"] for p in passes),
        }
    )
    if out["status"] != "ok":
        return StudyResult(
            scn.name,
            "lunar",
            "error",
            sections={"solver": solver},
            message=out["message"],
            wall_s=time.perf_counter() - t_start,
        )
    sol = out["sol"]
    summary = summarize(sol, cfg)
    t0 = time.perf_counter()
    check = lv.verify(sol, cfg)
    solver["verify_s"] = time.perf_counter() - t0
    jumps = check.pop("jumps")
    check["mf_m0_change_last_refinement"] = out["mf_change"]
    failures = TOLERANCE.failures(check)
    if out.get("split"):
        failures.append(f"the every-segment split did not converge: {out['split']}")
    summary.update({k: v for k, v in check.items() if k != "bound_phases"})
    summary.update(
        {
            "mesh_passes": len(passes),
            "verified": not failures,
            **g,
            "nlp_iterations": solver["nlp_iterations"],
            "start": start_origin,
        }
    )
    progress(
        f"  verification (DOP853 per segment, {solver['verify_s']:.0f} s): largest jumps "
        f"{check['max_position_jump_km']:.3g} km, {check['max_velocity_jump_ms']:.3g} m/s; correction "
        f"{check['correction_dv_ms']:.3g} m/s; thrust {check['thrust_dv_ms']:.1f} m/s against the bound "
        f"{check['thrust_dv_bound_ms']:.1f}; " + ("passed" if not failures else "FAILED: " + "; ".join(failures))
    )
    sections = {
        "nodes": nodes(sol, cfg),
        "solver": solver,
        "segments": segment_table(sol, jumps),
        "bound": check["bound_phases"],
    }
    status, message = ("error", "verification failed: " + "; ".join(failures)) if failures else ("optimal", "")
    pinned = passes[-1].get("time_pinned_days")
    gain = out.get("time_bound_gain")
    if pinned is not None and out["multipliers"]:
        gain = time_bound_gain(out["multipliers"])
    # whether the bound binds is judged here once: the report and the baseline note read it
    binds = (gain is not None and gain > 0) if pinned is not None else None
    summary.update(
        {"time_pinned_at_bound": pinned is not None, "mf_m0_gain_per_day_at_bound": gain, "time_bound_binds": binds}
    )
    if pinned is not None:
        said = f"{gain:+.2g}" if gain is not None else "(no multipliers to tell)"
        progress(
            f"  the time was fixed at its {pinned:g} d bound (lunar.time_pinned): one more day would change "
            f"m_f/m_0 by {said}: " + ("the bound binds" if binds else "it does NOT bind")
        )
        if status == "optimal" and not binds:
            # a verified trajectory, optimal at the bound, but not shown to be the free-time optimum
            status = "feasible"
            message = (
                f"optimal with the time fixed at its {pinned:g} d bound, which does not bind (one more day "
                f"would change m_f/m_0 by {said}): a free-time optimum lies inside the bounds"
            )
    if ck is not None:  # a finished transfer, verified or not: nothing left to resume
        ck.remove()
    return StudyResult(
        scn.name,
        "lunar",
        status,
        summary,
        sections=sections,
        wall_s=time.perf_counter() - t_start,
        message=message,
        artifacts={
            "solution": sol,
            "parent": out.get("parent"),
            "guess": laid,
            "config": cfg,
            "multipliers": out["multipliers"],
            "coarse": begun["stored_coarse"] if stored is not None or near is not None else out.get("coarse"),
            "guess_summary": g,
        },
    )


def _from_neighbour(scn: Scenario, cfg: lt.TransferConfig, near: transfer_store.Neighbour, progress) -> dict:
    """:func:`sizing.studies.lunar_fast.refine_from_neighbour` from the stored transfer
    ``near``: its mesh before the split, walked to ``cfg`` in steps."""
    progress(f"  starting from {near.describe()}")
    stored = transfer_store.load(near.path)
    return lunar_fast.refine_from_neighbour(
        cfg,
        near.config(),
        stored.parent,
        TOLERANCE,
        progress=progress,
        guard_s=guard_s(scn.solver.time_limit_s, 2 * len(stored.parent["phase"]), WARM_MAX_ITER),
        max_pieces=scn.transfer.refine_max_pieces,
    )


def _neighbour_begun(near: transfer_store.Neighbour) -> dict:
    """What :func:`_begin` says of a start, for a solve from a stored transfer: its own
    problem's (whose first-mesh optimum stays the start of a mass continuation from it) or
    a neighbour's."""
    stored = transfer_store.load(near.path)
    rec = stored.record
    own = not near.changed
    solver = {"stored_start": {"file": near.path.name, **rec}} if own else {}
    return {
        "solver": solver,
        "g": dict(rec.get("guess", {})),
        "start_origin": (
            f"stored transfer {near.path.name} (made {rec.get('date', '?')})"
            if own
            else f"continued from {near.describe()}"
        ),
        "laid": None,
        "stored_coarse": {"solution": stored.coarse, "multipliers": None}
        if own and stored.coarse is not None
        else None,
    }


def as_stored(stored: transfer_store.StoredTransfer) -> dict:
    """A stored transfer as :func:`refine` would return it, solved no further
    (``resolve_stored = false``): its split as the solution, the mesh passes of the run that
    made it, the split's change of m_f/m_0 between its two stored meshes, and the time
    bound's worth that run measured (:func:`time_bound_gain`). The solve verifies the split
    by DOP853 segment by segment like any other."""
    rec = stored.record
    return {
        "status": "ok",
        "passes": rec.get("passes", []),
        "sol": stored.fine,
        "parent": stored.parent,
        "multipliers": None,
        "mf_change": float(stored.fine["mr"][-1] - stored.parent["mr"][-1]),
        "coarse": None,
        "time_bound_gain": rec.get("verification", {}).get("mf_m0_gain_per_day_at_bound"),
    }


def _keep_progress(scn, root, cfg, begun, *, passes, sol, multipliers, coarse, split=None) -> None:
    """The state after a mesh pass as :func:`sizing.transfer_store.save_progress` keeps it,
    with the pass's multipliers: a ``converge`` pass on its mesh starts from those of a pass
    that stopped short (:func:`next_pass`), a small refinement from those of a converged one
    (:func:`carried_start`); ``split`` (``sol``, ``multipliers``): a stopped every-segment
    split of ``sol``, which the next solve goes on with."""
    began = {k: begun[k] for k in ("solver", "g", "start_origin")}
    record = {"date": datetime.date.today().isoformat(), "passes": passes, "began": began}
    laid = begun["laid"] if begun["laid"] is not None and begun["laid"] is not sol else None
    split = split or {}
    transfer_store.save_progress(
        root,
        scn.name,
        cfg,
        sol,
        record,
        (coarse or {}).get("solution"),
        laid,
        multipliers,
        split=split.get("sol"),
        split_multipliers=split.get("multipliers"),
    )


def _keep_mass_progress(scn, root, cfg, begun, m_from_kg, *, m_kg, step_kg, sol, multipliers, steps) -> None:
    """The state after a mass step of a continuation (:func:`continue_in_mass`'s ``keep``)
    as :func:`sizing.transfer_store.save_progress` keeps it, with the step's multipliers."""
    record = {
        "date": datetime.date.today().isoformat(),
        "mass": {"m_from_kg": m_from_kg, "m_kg": m_kg, "step_kg": step_kg, "steps": steps},
        "began": {k: begun[k] for k in ("solver", "g", "start_origin")},
    }
    transfer_store.save_progress(root, scn.name, cfg, sol, record, laid=begun["laid"], multipliers=multipliers)


def _state_of(kept: transfer_store.Progress) -> dict:
    """A checkpoint's state (what :func:`refine` or, for a mass step, :func:`continue_in_mass`
    resumes from) from stored progress."""
    began = kept.record["began"]
    begun = {**began, "solver": dict(began["solver"]), "laid": kept.laid, "stored_coarse": None}
    if kept.stage == "mass":
        m = kept.record["mass"]
        return {
            "stage": "mass",
            "begun": begun,
            "m_from_kg": m["m_from_kg"],
            "m_kg": m["m_kg"],
            "step_kg": m["step_kg"],
            "steps": list(m["steps"]),
            "sol": kept.sol,
            "multipliers": kept.multipliers,
        }
    return {
        "stage": "pass",
        "begun": begun,
        "passes": list(kept.record["passes"]),
        "sol": kept.sol,
        "multipliers": kept.multipliers,
        "coarse": {"solution": kept.coarse, "multipliers": None} if kept.coarse is not None else None,
        "split": {"sol": kept.split, "multipliers": kept.split_multipliers} if kept.split is not None else None,
    }


VERIFICATION_KEYS = (
    "max_position_jump_km",
    "max_velocity_jump_ms",
    "max_mass_jump_rel",
    "correction_dv_ms",
    "thrust_dv_ms",
    "thrust_dv_bound_ms",
    "mf_m0_change_last_refinement",
    "mf_m0_gain_per_day_at_bound",
)


def store(res: StudyResult, root) -> Path:
    """Keep a verified transfer in ``root``'s :data:`sizing.transfer_store.FOLDER` as the start
    of the next solve of its problem (``sizing solve NAME --store-transfer``).

    Raises:
        ValueError: ``res`` is not a verified transfer whose every-segment split was solved, or
            it was taken as stored (``resolve_stored = false``).
    """
    parent = res.artifacts.get("parent")
    if res.sections.get("solver", {}).get("resolved") is False:
        raise ValueError(
            f"{res.scenario}: taken as stored (resolve_stored = false), nothing new to store; "
            "`--resolve-stored` solves it again"
        )
    if res.kind != "lunar" or res.status != "optimal" or parent is None:
        raise ValueError(
            f"{res.scenario}: only a verified transfer whose every-segment split was solved is stored "
            f"(this one is {res.status}{': ' + res.message if res.message else ''})"
        )
    solver = res.sections["solver"]
    record = {
        "made_by": "the lunar-transfer study, " + res.summary["start"],
        "date": datetime.date.today().isoformat(),
        "scenario": res.scenario,
        "passes": solver["passes"],
        "nlp_iterations": solver["nlp_iterations"],
        "nlp_wall_s": solver["nlp_wall_s"],
        "verification": {k: res.summary.get(k) for k in VERIFICATION_KEYS},
        "guess": res.artifacts["guess_summary"],
    }
    # the continuation it came by; the run that made its start; the checkpoints it resumed from
    for key in ("mass_steps", "stored_start", "resumed_from"):
        if key in solver:
            record[key] = solver[key]
    path = transfer_store.folder(root) / f"{res.scenario}.npz"
    coarse = (res.artifacts.get("coarse") or {}).get("solution")
    return transfer_store.save(path, res.artifacts["config"], parent, res.artifacts["solution"], record, coarse)
