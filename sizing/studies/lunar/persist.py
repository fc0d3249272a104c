"""A transfer's persistence: the checkpoint of a solve in progress, the progress kept in the
catalog, a stored transfer read back (:func:`as_stored`) and a verified one written to
``data/transfers`` (:func:`store`). One model for a solve in progress: its stage, what it began
from and its last pass, whichever of the checkpoint or the kept progress holds it."""

from __future__ import annotations

import datetime
from pathlib import Path

from formulations import lunar_transfer as lt
from sizing import transfer_checkpoint, transfer_store
from sizing.catalog import Catalog
from sizing.errors import InputError
from sizing.results import StudyResult
from sizing.scenario import Scenario
from sizing.studies.upstream import other_scenario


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
