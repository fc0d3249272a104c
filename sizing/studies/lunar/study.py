"""The lunar-transfer study (:func:`solve`): from a checkpoint, the stored transfer of its
problem, a kept progress, the nearest stored neighbour (:mod:`~sizing.studies.lunar.fast`), a
continuation in mass or the built-in guess, refined, split and verified by DOP853."""

from __future__ import annotations

import time

from formulations import lunar_transfer as lt
from formulations import lunar_verify as lv
from sizing import transfer_checkpoint, transfer_store
from sizing.catalog import Catalog
from sizing.results import StudyResult
from sizing.scenario import Scenario
from sizing.studies.lunar import collocation, fast, mass, persist, policy, refinement
from sizing.studies.lunar import start as starting
from sizing.studies.lunar import summary as figures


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
            base = mass.continuation_source(scn, cat, upstream, progress)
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
                persist._keep_mass_progress(scn, cat.root, cfg, begun, m_from, **step)

        walked = mass.continue_in_mass(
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
        found = starting.find_guess(scn, cfg, progress)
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
            laid, optimum, mult, records = starting.best_start(
                scn, cfg, found["captured"], log_dir=log_dir, progress=progress
            )
            solver["starts"] = records
            # the refinement's first pass starts from the best start's optimum and multipliers
            start, multipliers = (optimum, mult) if optimum is not None else (laid, None)
        else:
            laid = start = starting.laid_guess(scn, cfg, found["captured"][0])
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
    cfg = starting.config(scn, cat)
    tr = scn.transfer
    stored = transfer_store.find(cat.root, cfg) if tr.use_stored else None
    ck = persist.checkpoint_of(scn, cat, cfg)
    state = ck.load() if ck is not None else None
    said = None
    if state is not None:
        where = transfer_checkpoint.describe(state)
        said = f"the checkpoint {ck.path} ({where})"
    elif stored is None and tr.use_stored:
        kept_progress = transfer_store.find_progress(cat.root, cfg)
        if kept_progress is not None:
            state, where = persist._state_of(kept_progress), kept_progress.describe()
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
            persist._keep_progress(scn, cat.root, cfg, begun, **state_now)

    if near is not None:
        solver["continued_from_stored"] = {"file": near.path.name, "changed": near.changed, "walk": out["walk"]}
        solver["path"] = "compiled derivatives, bang-bang structure (sizing.studies.lunar.fast)"
    elif tr.compiled and state is None and stored is None and start is laid and multipliers is None:
        solver["path"] = "compiled derivatives from the guess, bang-bang structure (sizing.studies.lunar.fast)"
        out = fast.solve_from_guess(
            cfg,
            laid,
            policy.TOLERANCE,
            progress=progress,
            guard_s=collocation.guard_s(scn.solver.time_limit_s, 2 * len(laid["phase"]), policy.WARM_MAX_ITER),
            max_pieces=tr.refine_max_pieces,
            max_refinements=tr.refine_passes,
        )
        solver["first_solve"] = out["first_solve"]
    elif stored is not None and not tr.resolve_stored and state is None:
        progress("  not solved again (resolve_stored = false): its split is verified as stored")
        out = persist.as_stored(stored)
        solver["resolved"] = False
    else:
        out = refinement.refine(
            cfg,
            start,
            multipliers,
            scn,
            log_dir=log_dir,
            progress=progress,
            stored=stored,
            resume=state if state is not None and state["stage"] == "pass" else None,
            keep=keep if ck is not None or keep_progress else None,
            first=refinement.first_pass(solver),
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
    summary = figures.summarize(sol, cfg)
    t0 = time.perf_counter()
    check = lv.verify(sol, cfg)
    solver["verify_s"] = time.perf_counter() - t0
    jumps = check.pop("jumps")
    check["mf_m0_change_last_refinement"] = out["mf_change"]
    failures = policy.TOLERANCE.failures(check)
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
        "nodes": figures.nodes(sol, cfg),
        "solver": solver,
        "segments": figures.segment_table(sol, jumps),
        "bound": check["bound_phases"],
    }
    status, message = ("error", "verification failed: " + "; ".join(failures)) if failures else ("optimal", "")
    pinned = passes[-1].get("time_pinned_days")
    gain = out.get("time_bound_gain")
    if pinned is not None and out["multipliers"]:
        gain = refinement.time_bound_gain(out["multipliers"])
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
            "coarse": _first_mesh(begun, out, stored is not None, near is not None),
            "guess_summary": g,
        },
    )


def _first_mesh(begun: dict, out: dict, stored: bool, near: bool) -> dict | None:
    """The first-mesh optimum a stored transfer keeps for its successors' walks: a stored
    one's own; for a continuation from a neighbour, the walk's optimum when it ran on the
    neighbour's first mesh (a first mesh of this problem); from the guess, the refinement's."""
    if stored or (near and not out.get("walked_on", "").startswith("first")):
        return begun["stored_coarse"]
    if near:
        return {"solution": out["walked"], "multipliers": None}
    return out.get("coarse")


def _from_neighbour(scn: Scenario, cfg: lt.TransferConfig, near: transfer_store.Neighbour, progress) -> dict:
    """:func:`sizing.studies.fast.refine_from_neighbour` from the stored transfer
    ``near``: its mesh before the split, walked to ``cfg`` in steps."""
    progress(f"  starting from {near.describe()}")
    stored = transfer_store.load(near.path)
    return fast.refine_from_neighbour(
        cfg,
        near.config(),
        stored.parent,
        policy.TOLERANCE,
        coarse=stored.coarse,
        progress=progress,
        guard_s=collocation.guard_s(scn.solver.time_limit_s, 2 * len(stored.parent["phase"]), policy.WARM_MAX_ITER),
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
