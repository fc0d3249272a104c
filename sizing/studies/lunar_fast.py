"""A lunar transfer re-solved from a neighbouring one in minutes: compiled derivatives and an exact bang-bang throttle.

The transfer NLP is the one of :mod:`formulations.lunar_transfer`, evaluated by
:mod:`formulations.lunar_casadi` and solved by IPOPT in-process
(:mod:`sizing.ipopt_inprocess`). A pass solves it on a fixed mesh with the throttle's
bang-bang structure (:mod:`formulations.lunar_switching`): coasting and full-thrust arcs
fixed on their bounds, a window free about every switch, widened and solved again while a
switch reaches the edge of its window or a fixed throttle's multiplier says it would leave
its bound. A changed problem (thrust, Isp, mass, target radius, time bounds) walks from a
neighbour's verified transfer to its own in steps (:func:`walk`); the refinement rule and
verification of :mod:`sizing.studies.lunar` then apply unchanged.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from formulations import lunar_casadi as lc
from formulations import lunar_mesh as lm
from formulations import lunar_switching as sw
from formulations import lunar_transfer as lt
from formulations import lunar_verify as lv
from sizing import ipopt_inprocess

FROM_POINT = {
    "mu_strategy": "monotone",
    "mu_init": 1e-9,
    "bound_push": 1e-10,
    "bound_frac": 1e-10,
    "slack_bound_push": 1e-10,
    "slack_bound_frac": 1e-10,
    "bound_mult_init_method": "mu-based",
    "constr_mult_init_max": 1e20,
}
"""IPOPT options of a pass from a neighbouring optimum's primal point: the barrier fixed at
tol/10 from the start and the point pushed only 1e-10 off its bounds, so IPOPT works on the
final barrier problem at once (:data:`sizing.studies.lunar.RESAMPLED_START` is the same for
the AMPL executable)."""

NEXT_STRUCTURE = {
    **FROM_POINT,
    "warm_start_init_point": "yes",
    "warm_start_bound_push": 1e-10,
    "warm_start_bound_frac": 1e-10,
    "warm_start_slack_bound_push": 1e-10,
    "warm_start_slack_bound_frac": 1e-10,
    "warm_start_mult_bound_push": 1e-10,
}
"""IPOPT options of a widened structure's solve: from the last structure's optimum and its
multipliers (a freed throttle starts on its bound, where the last optimum had it)."""

PASS_MAX_ITER = 300
"""Iterations of one structure's solve."""

FIRST_STRUCTURE_ITER = 80
"""Iterations of a pass's first structure: where a changed input leaves many throttles in
between (a stronger thruster's arcs, :func:`same_force`), its iterate after these is handed
on within :data:`HANDED_VIOLATION` of feasibility, and the next structure fixes what reached
a bound. On the Isp 1100 s edit the first structure converged in 43."""

HANDED_VIOLATION = 1e-4
"""Largest constraint violation (DU, DU/TU) of a stopped first structure's iterate that is
handed on to the next."""

MAX_ROUNDS = 6
"""Structures a pass tries before it keeps the last one's solution."""

STRUCTURE_GAIN = 1e-5
"""A pass keeps its structure once its fixed throttles' first-order gain (their bound
multipliers, in m_f/m_0) is below this, a tenth of the rule's 1e-4 on the split's change;
it frees the fewest that leave less than this fixed."""


def bang_bang_pass(
    cfg: lt.TransferConfig,
    start: dict,
    *,
    label: str = "pass",
    progress=lambda s: None,
    max_iter: int = PASS_MAX_ITER,
    guard_s: float = 3600.0,
    keep_free=None,
) -> dict:
    """Solve ``cfg`` on ``start``'s mesh from its point with the bang-bang structure of its
    throttles, widened until no switch leaves its window (module docstring); ``keep_free``
    marks segments free from the first structure on (those a coarser pass freed).

    Returns ``sol`` (the last solution, or None when no round converged), ``ok``,
    ``rounds`` (per round: the structure's counts, iterations, wall time, status, m_f/m_0
    and the segments freed after it), ``keep_free`` (the segments freed by widening),
    ``iterations`` and ``wall_s``.
    """
    t0 = time.perf_counter()
    nlp = lc.TransferNLP(cfg, lt.mesh_of(start))
    limits = {"max_iter": max_iter, "tol": 1e-8, "constr_viol_tol": 1e-9}
    cold = ipopt_inprocess.Solver(nlp, {**FROM_POINT, **limits})
    first = ipopt_inprocess.Solver(nlp, {**FROM_POINT, **limits, "max_iter": min(max_iter, FIRST_STRUCTURE_ITER)})
    warm = ipopt_inprocess.Solver(nlp, {**NEXT_STRUCTURE, **limits})
    z = nlp.pack(start)
    n = nlp.mesh.n_segments
    keep_free = np.zeros(n, bool) if keep_free is None else np.asarray(keep_free, bool).copy()
    rounds, sol, ok, lam = [], None, False, None
    for r in range(MAX_ROUNDS):
        s = sw.structure(nlp.throttles(z), nlp.mesh.phase, keep_free, sides=False)
        lbx, ubx = nlp.bounds_fixing(z, s.coast, s.full, s.fixed_angle_points())

        def run(solver, **given):
            return solver(
                np.clip(z, lbx, ubx),
                lbx,
                ubx,
                nlp.lbg,
                nlp.ubg,
                guard_s=max(1.0, guard_s - (time.perf_counter() - t0)),
                label=f"{label}, structure {r + 1}",
                progress=progress,
                **given,
            )

        if r == 0:
            res = run(first)
        elif lam is None:
            res = run(cold)
        else:
            res = run(warm, lam_x0=lam[0], lam_g0=lam[1])
            if not res.ok:  # from the last multipliers it failed: from the point alone
                res = run(cold)
        rec = {"round": r + 1, **s.counts(), "iterations": res.iterations, "wall_s": res.wall_s, "status": res.status}
        rounds.append(rec)
        handed = (
            r == 0 and res.termination == "maxIterations" and res.extra.get("violation", np.inf) <= HANDED_VIOLATION
        )
        if handed:  # a first structure stopped near feasibility: its iterate is the next one's start
            z, lam = res.extra["x"], None
            rec["status"] = f"stopped at {res.iterations} iterations, handed on"
            progress(
                f"    {label}, structure 1 ({s.counts()['free']} free throttles): stopped at its {res.iterations} "
                f"iterations within {res.extra['violation']:.1e} of feasibility, m_f/m_0 {-res.extra['f']:.6f}; "
                "its iterate goes on to the next structure"
            )
            continue
        if not res.ok:
            rec["message"] = res.message
            break
        z = res.extra["x"]
        lam = (res.extra["lam_x"], res.extra["lam_g"])
        sol, ok = nlp.unpack(z), True
        rec["mf_m0"] = float(sol["mr"][-1])
        pi = nlp.throttles(z)
        lam_pi = res.extra["lam_x"][nlp._pi_slice]
        rec["fixed_gain"] = float(sw.first_order_gain(lam_pi, s).sum())
        grow = sw.moved(pi, s, reach=2**r) | sw.wants_off(lam_pi, s, STRUCTURE_GAIN)
        rec["freed"] = int(grow.sum())
        said = f"{rec['freed']} more throttles freed" if grow.any() else "every switch inside its window"
        progress(
            f"    {label}, structure {r + 1} ({s.counts()['free']} free throttles): {res.status} after "
            f"{res.iterations} iterations, {res.wall_s:.0f} s, m_f/m_0 {rec['mf_m0']:.6f}, first-order gain of "
            f"the fixed arcs {rec['fixed_gain']:.1e}; {said}"
        )
        if not grow.any():
            break
        keep_free |= grow
    return {
        "sol": sol,
        "ok": ok,
        "rounds": rounds,
        "keep_free": keep_free,
        "iterations": sum(x["iterations"] for x in rounds),
        "wall_s": time.perf_counter() - t0,
    }


def changed(cfg_from: lt.TransferConfig, cfg_to: lt.TransferConfig) -> dict:
    """The inputs in which two problems differ, ``name: (from, to)``."""
    a, b = dataclasses.asdict(cfg_from), dataclasses.asdict(cfg_to)
    return {k: (a[k], b[k]) for k in a if a[k] != b[k]}


MAX_REFINEMENTS = 3
"""Refinements of the mesh a re-solve makes before its every-segment split."""

WALKED = ("m0_kg", "tmax_N", "isp_s", "r_target_m", "band_m")
"""Inputs a walk moves in steps; the others (time bounds, clock) are taken at once."""

STEP_SHARE = 0.1
"""Largest relative change of a walked input in one step (mass, thrust, Isp, radius): a
step's optimum must lie near the last one's for the pass from its point to reach it."""

MIN_STEP_SHARE = 0.01
"""A walk whose step halved below this is given up."""


def steps(cfg_from: lt.TransferConfig, cfg_to: lt.TransferConfig) -> int:
    """Steps of a walk from ``cfg_from`` to ``cfg_to``: enough that no walked input changes by
    more than :data:`STEP_SHARE` of itself in one."""
    worst = max(
        (abs(np.log(getattr(cfg_to, k) / getattr(cfg_from, k))) for k in WALKED if getattr(cfg_from, k) > 0),
        default=0.0,
    )
    return max(1, int(np.ceil(worst / np.log1p(STEP_SHARE) - 1e-9)))


def between(cfg_from: lt.TransferConfig, cfg_to: lt.TransferConfig, share: float) -> lt.TransferConfig:
    """The problem ``share`` (0..1) of the way from ``cfg_from`` to ``cfg_to``: walked inputs
    geometrically in between, the others those of ``cfg_to``."""
    moved = {k: getattr(cfg_from, k) * (getattr(cfg_to, k) / getattr(cfg_from, k)) ** share for k in WALKED}
    return dataclasses.replace(cfg_to, **moved) if share < 1 else cfg_to


def same_force(sol: dict, cfg_from: lt.TransferConfig, cfg_to: lt.TransferConfig) -> dict:
    """``sol`` (of ``cfg_from``) with every throttle scaled by the ratio of the two problems'
    full-throttle accelerations, clipped to [0, 1]: where it stays below 1 the thrust force,
    the trajectory and the mass ratio's flow are those of ``sol`` exactly (Eq. 3 and the mass
    flow depend on the throttle only through ``pi T_max / m0``), so a stronger or lighter
    spacecraft starts from a feasible point with its full-thrust arcs eased off the bound."""
    ratio = cfg_from.a_max / cfg_to.a_max
    return {**sol, "pi": np.clip(np.asarray(sol["pi"], float) * ratio, 0.0, 1.0)}


def walk(cfg_from, cfg_to, start: dict, *, progress=lambda s: None, guard_s: float = 3600.0) -> dict:
    """From ``start`` (an optimum of ``cfg_from``) to an optimum of ``cfg_to`` on the same
    mesh, in :func:`steps` steps, each a :func:`bang_bang_pass` from the last one's point; a
    step that fails is halved. Returns ``sol`` (None on failure), ``ok``, ``steps`` (per
    step: the share of the way, its rounds' figures), ``message``."""
    t0 = time.perf_counter()
    n = steps(cfg_from, cfg_to)
    share, step, sol, done, keep = 0.0, 1.0 / n, start, [], None
    while share < 1.0 - 1e-12:
        nxt = min(1.0, share + step)
        cfg = between(cfg_from, cfg_to, nxt)
        label = f"walk {nxt:.0%} of the way" if n > 1 or nxt < 1 else "re-solve"
        here = between(cfg_from, cfg_to, share)
        started = same_force(sol, here, cfg)
        # a weaker full throttle must thrust longer: its arcs' ends are freed before the solve
        longer = sw.stretched(lt.segment_throttle(sol), here.a_max / cfg.a_max - 1)
        bb = bang_bang_pass(
            cfg,
            started,
            label=label,
            progress=progress,
            guard_s=guard_s - (time.perf_counter() - t0),
            keep_free=longer if keep is None else keep | longer,
        )
        done.append(
            {
                "share": nxt,
                "ok": bb["ok"],
                "iterations": bb["iterations"],
                "wall_s": bb["wall_s"],
                "rounds": bb["rounds"],
            }
        )
        if bb["sol"] is not None and bb["ok"]:
            share, sol, keep = nxt, bb["sol"], bb["keep_free"]
            continue
        step /= 2
        if step < MIN_STEP_SHARE or time.perf_counter() - t0 > guard_s:
            return {"sol": None, "ok": False, "steps": done, "message": f"the walk stopped {share:.0%} of the way"}
    return {"sol": sol, "ok": True, "steps": done, "message": "", "keep_free": keep}


def _record(k: int, kind: str, sol: dict, bb: dict, start: str, est: dict, ratio: np.ndarray) -> dict:
    return {
        "pass": k,
        "kind": kind,
        "segments": int(len(sol["phase"])),
        "segments_per_phase": [int(c) for c in lt.mesh_of(sol).counts],
        "iterations": bb["iterations"],
        "wall_s": bb["wall_s"],
        "status": "optimal" if bb["ok"] else "failed",
        "converged": bool(bb["ok"]),
        "start": start,
        "mf_m0": float(sol["mr"][-1]),
        "structures": len(bb["rounds"]),
        "max_position_jump_km": float(est["position_km"].max()),
        "max_velocity_jump_ms": float(est["velocity_ms"].max()),
        "correction_dv_ms": float(est["velocity_ms"].sum()),
        "segments_over_tolerance": int((ratio > 1).sum()),
    }


def refine_from_neighbour(
    cfg: lt.TransferConfig,
    cfg_from: lt.TransferConfig,
    start: dict,
    tolerance: lv.Tolerance,
    *,
    progress=lambda s: None,
    guard_s: float = 3600.0,
    max_pieces: int = 4,
) -> dict:
    """A transfer of ``cfg`` from ``start``, a verified optimum of the neighbouring problem
    ``cfg_from`` (its mesh before the every-segment split): :func:`walk` to ``cfg`` on that
    mesh, refined where segments are over ``tolerance``'s rule, then every segment split in
    two and solved again, whose change of m_f/m_0 measures the mesh's convergence. Returns
    what :func:`sizing.studies.lunar.refine` returns: ``status`` (``ok`` or ``failed``),
    ``message``, ``sol`` (the split's solution), ``parent``, ``mf_change``, ``passes``,
    ``multipliers`` (None) and ``walk`` (the walk's steps)."""
    t0 = time.perf_counter()

    def left():
        return max(1.0, guard_s - (time.perf_counter() - t0))

    walked = walk(cfg_from, cfg, start, progress=progress, guard_s=left())
    out = {"multipliers": None, "walk": walked["steps"], "passes": []}
    if not walked["ok"]:
        return {**out, "status": "failed", "message": f"continuation from the neighbour: {walked['message']}"}
    sol, passes = walked["sol"], out["passes"]
    # the walk stands as the first pass: its steps' iterations, time and structures together
    bb = {
        "iterations": sum(x["iterations"] for x in walked["steps"]),
        "wall_s": time.perf_counter() - t0,
        "ok": True,
        "rounds": [r for x in walked["steps"] for r in x["rounds"]],
    }
    origin, keep = "neighbour", walked["keep_free"]
    for k in range(MAX_REFINEMENTS + 1):
        est = lv.fast_segment_errors(sol, cfg)
        ratio = tolerance.error_ratio(est)
        passes.append(_record(k + 1, "refine", sol, bb, origin, est, ratio))
        over = ratio > 1
        progress(
            f"  mesh pass {k + 1} ({len(sol['phase'])} segments): m_f/m_0 {sol['mr'][-1]:.6f}, "
            f"{int(over.sum())} segments over the rule"
        )
        if not over.any():
            break
        if k == MAX_REFINEMENTS:
            return {**out, "status": "failed", "message": f"{int(over.sum())} segments still over the rule"}
        pieces = lm.refine_pieces(ratio, max_pieces=max_pieces)
        sol = lm.resample(sol, cfg, pieces)
        bb = bang_bang_pass(
            cfg, sol, label=f"mesh pass {k + 2}", progress=progress, guard_s=left(), keep_free=np.repeat(keep, pieces)
        )
        origin = "resampled"
        if not bb["ok"]:
            return {**out, "status": "failed", "message": f"mesh pass {k + 2}: {bb['rounds'][-1].get('message', '')}"}
        sol, keep = bb["sol"], bb["keep_free"]
    parent = sol
    fine = lm.resample(parent, cfg, np.full(len(parent["phase"]), 2))
    bb = bang_bang_pass(
        cfg, fine, label="every-segment split", progress=progress, guard_s=left(), keep_free=np.repeat(keep, 2)
    )
    if not bb["ok"]:
        return {**out, "status": "failed", "message": f"every-segment split: {bb['rounds'][-1].get('message', '')}"}
    fine = bb["sol"]
    est = lv.fast_segment_errors(fine, cfg)
    passes.append(_record(len(passes) + 1, "split", fine, bb, "resampled", est, tolerance.error_ratio(est)))
    change = float(fine["mr"][-1] - parent["mr"][-1])
    progress(f"  every-segment split ({len(fine['phase'])} segments): m_f/m_0 {fine['mr'][-1]:.6f} ({change:+.2g})")
    return {**out, "status": "ok", "message": "", "sol": fine, "parent": parent, "mf_change": change}
