"""Continuation in mass on the AMPL path: a transfer of another mass (an LPS chain's sized
satellite, a scenario's ``continue_from``) walked from a solved one's first-mesh optimum in
steps of mass (:func:`continue_in_mass`)."""

from __future__ import annotations

import dataclasses
import math

import pyomo.environ as pyo

from formulations import lunar_mesh as lm
from formulations import lunar_transfer as lt
from formulations import lunar_verify as lv
from sizing.catalog import Catalog
from sizing.errors import InputError, InputIssue
from sizing.results import StudyResult
from sizing.scenario import Scenario
from sizing.solvers import Multipliers, iteration_rows, log_text
from sizing.studies.lunar import collocation, policy, refinement, start
from sizing.studies.upstream import other_result, other_scenario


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
    tail = [objective for _, objective, _ in iteration_rows(log_text(res))[-(policy.SETTLED_WINDOW + 1) :]]
    return len(tail) > policy.SETTLED_WINDOW and max(tail) - min(tail) <= policy.SETTLED_SWING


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
        step_cfg = refinement.time_pinned(dataclasses.replace(cfg, m0_kg=m_kg), start)
        model, res, _ = collocation.solve_collocation(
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
            and res.extra["inf_pr"] <= policy.ITERATE_INF_PR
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
            + (f"{res.status}" if res.ok else f"{res.status} ({collocation.stopped_by(res)})")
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
                options=policy.RESAMPLED_START,
                max_iter=scn.solver.max_iter,
                accept_stopped=m_from_kg == cfg.m0_kg,
            )
            if sol is None:
                return {
                    "status": "error",
                    "steps": steps,
                    "message": f"the source's optimum at {m_from_kg:g} kg did not converge again",
                }
        m, step = m_from_kg, policy.MASS_STEP_KG
        if keep is not None:  # a resume then skips this re-solve too (5-8 minutes on 1670 segments)
            keep(m_kg=m, step_kg=step, sol=sol, multipliers=multipliers, steps=steps)
    refined = sum("refined_segments" in s for s in steps)
    first_mesh = sum(start.initial_counts(scn))

    def step_rules() -> dict:
        # on the first mesh from the last optimum's multipliers, a stopped step a failed one; on
        # a refined mesh (by this walk, or a source finer than the first mesh) from the last
        # step's point alone, a settled stopped step handed on
        if refined or len(sol["phase"]) > first_mesh:
            return dict(
                mult=None,
                fine_mesh=True,
                options=policy.MASS_STEP_OPTIONS_REFINED,
                max_iter=policy.MASS_STEP_MAX_ITER_REFINED,
                divergence=policy.FIXED_BARRIER_DIVERGENCE,
                accept_stopped=True,
            )
        # the adaptive barrier of every warm start (sizing.solvers.WARM_START): see the design notes
        return dict(mult=multipliers, options={}, max_iter=policy.MASS_STEP_MAX_ITER, divergence=policy.WARM_DIVERGENCE)

    while m != cfg.m0_kg:
        # within a rounding of the step, the last one ends at the mass itself (not 1e-15 short)
        nxt = cfg.m0_kg if abs(cfg.m0_kg - m) <= step * (1 + 1e-9) else m + math.copysign(step, cfg.m0_kg - m)
        new, new_mult = step_to(nxt, sol, settle=True, **step_rules())
        if new is not None:
            # a step handed on stopped at its limit (its status an error) is not made longer
            grow = policy.MASS_STEP_GROWTH if steps[-1]["status"] != "error" else 1.0
            sol, multipliers, m, step = new, new_mult, nxt, min(grow * step, policy.MASS_STEP_KG)
            if keep is not None:
                keep(m_kg=m, step_kg=step, sol=sol, multipliers=multipliers, steps=steps)
            continue
        step /= 2
        if step >= policy.MASS_STEP_MIN_KG:
            continue
        failed = (
            f"no mass step of {2 * step:.3g} kg or more from {m:.4g} kg converged within {step_rules()['max_iter']} "
            f"iterations on {len(sol['phase'])} segments (on the way from {m_from_kg:g} to {cfg.m0_kg:g} kg)"
        )
        m_cfg = dataclasses.replace(cfg, m0_kg=m)
        pieces = lm.refine_pieces(
            policy.TOLERANCE.error_ratio(lv.fast_segment_errors(sol, m_cfg)), max_pieces=scn.transfer.refine_max_pieces
        )
        if refined >= policy.MASS_WALK_REFINEMENTS or (pieces == 1).all():
            return {"status": "error", "steps": steps, "message": failed}
        new, new_mult = step_to(
            m,
            lm.resample(sol, m_cfg, pieces),
            None,
            options=policy.RESAMPLED_START,
            max_iter=policy.MASS_REFINE_MAX_ITER,
            refining=True,
        )
        if new is None:
            return {
                "status": "error",
                "steps": steps,
                "message": f"{failed}; the mesh refined there ({int(pieces.sum())} segments) did not converge "
                f"within {policy.MASS_REFINE_MAX_ITER} iterations",
            }
        sol, multipliers, step, refined = new, new_mult, 2 * step, refined + 1
        if keep is not None:
            keep(m_kg=m, step_kg=step, sol=sol, multipliers=multipliers, steps=steps)
    return {"status": "ok", "steps": steps, "sol": sol, "multipliers": multipliers}
