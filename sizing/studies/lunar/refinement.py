"""The mesh-refinement driver of the AMPL path (:func:`refine`): solve, estimate every segment's
error, refine where it is over the rule, each pass started from the last one's solution and
multipliers; then the every-segment split, whose change of m_f/m_0 says the mesh has
converged. The time bound's handling (:func:`time_pinned`, :func:`bound_released`) lives here
too, since a pass decides it."""

from __future__ import annotations

import dataclasses

import numpy as np

from formulations import lunar_mesh as lm
from formulations import lunar_transfer as lt
from formulations import lunar_verify as lv
from formulations.core import pbrfbp as P
from formulations.core.constants import DAY
from sizing import transfer_store
from sizing.scenario import Scenario
from sizing.solvers import Divergence, Multipliers
from sizing.studies.lunar import collocation, policy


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
    if added < policy.SMALL_REFINEMENT * last["segments"]:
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
    if multipliers is None or not passes[-1]["converged"] or (k > 1).mean() >= policy.CARRY_BELOW:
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
    return res.ok or bool(res.extra.get("last_iterate") and res.extra["inf_pr"] <= policy.ITERATE_INF_PR)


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
    point = (None, policy.RESAMPLED_START, None, origin, None)
    if kind == "converge":
        held = policy.FIXED_BARRIER_DIVERGENCE
        warm = [(multipliers, policy.CONVERGE_START, held, "warm", None)] if multipliers is not None else []
        return [(None, policy.RESAMPLED_START, held, "point", None), *warm]
    if carried:
        return [(multipliers, policy.CONVERGE_START, None, "carried", policy.CARRIED_TRIAL_ITER), point]
    if kind == "split":
        warm = [(multipliers, policy.CONVERGE_START, None, "warm", None)] if multipliers is not None else []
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
        cap = {
            "refine": policy.INTERMEDIATE_MAX_ITER,
            "converge": policy.WARM_MAX_ITER,
            "split": policy.SPLIT_PIECE_ITER,
        }[kind]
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
            m, res, build_s = collocation.solve_collocation(
                pass_cfg,
                sol_in,
                multipliers=mult_try,
                options=opts,
                divergence=held,
                **{**common, "max_iter": min(limit, trial or limit)},
            )
            if start_taken(kind, res, trial=trial, warm=mult_try is not None, last=n == len(starts) - 1):
                return m, res, build_s, label
            why = collocation.stopped_by(res)
            progress(f"  pass {k}: {label} start {res.status} ({why}) after {res.iterations} iterations")
        # again from the primal point alone, with IPOPT's default start; a refinement pass that
        # stops there on a feasible iterate hands it on as any intermediate pass does (the
        # first pass from a guess included: it would otherwise lose the whole iteration limit)
        m, res, build_s = collocation.solve_from_primal(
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
        ratio = policy.TOLERANCE.error_ratio(est)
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
        ratio = policy.TOLERANCE.error_ratio(lv.fast_segment_errors(sol, cfg)) if split is None else None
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
        if spent >= policy.SPLIT_MAX_ITER:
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
    if lo == hi or float(start["t"][-1]) * P.TU / DAY < hi - policy.PIN_TOL_DAYS:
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
