"""The lunar-transfer section (seed 002 Sec 3): Table 3 regenerated, each transfer's
verification and mesh passes, and what its solve started from."""

from __future__ import annotations

import dataclasses

from sizing.catalog import Catalog
from sizing.report import figures
from sizing.report.document import Document
from sizing.results import StudyResult
from sizing.scenario import Scenario


def _chain_transfers(results: list[StudyResult]) -> list[StudyResult]:
    """The transfers LPS chains solved at their sized wet mass, named ``<chain>-transfer``."""
    return [
        dataclasses.replace(r.artifacts["transfer"], scenario=f"{r.scenario}-transfer")
        for r in results
        if r.kind == "lps" and "nodes" in getattr(r.artifacts.get("transfer"), "sections", {})
    ]


def _table3_lunar(cat: Catalog, results: list[StudyResult]) -> list[dict]:
    """Seed 002 Table 3 analogue: each transfer, with the paper's row (from the baselines)
    beside those of the paper's initial masses."""
    from sizing.baseline_checks.lunar import TABLE3_CASES, table3_paper

    by_m0 = {m0: table3_paper(cat, case) for case, (_, m0) in TABLE3_CASES.items()}
    rows = []
    for r in results:
        s = r.summary
        row = by_m0.get(round(s["m0_kg"], 3), {})
        paper = (row.get("dv0"), row.get("days"), row.get("mf_m0"))
        rows.append(
            {
                "scenario": r.scenario,
                "m0_kg": s["m0_kg"],
                "fixed_time": s["fixed_time"],
                "dv0_kms": s["dv0_kms"],
                "paper_dv0_kms": paper[0],
                "transfer_days": s["transfer_days"],
                "paper_days": paper[1],
                "mf_m0": s["mf_m0"],
                "paper_mf_m0": paper[2],
                "propellant_kg": s["propellant_kg"],
                "thrust_dv_ms": s["thrust_dv_ms"],
                "thrust_dv_bound_ms": s["thrust_dv_bound_ms"],
            }
        )
    return rows


def _table3_verification(results: list[StudyResult]) -> list[dict]:
    """The verification of each Table 3 transfer, row for row beside :func:`_table3_lunar`:
    its mesh, the DOP853 re-propagation segment by segment, and the last refinement's change."""
    return [
        {
            "scenario": r.scenario,
            "segments": s["mesh_segments"],
            "mesh_passes": s["mesh_passes"],
            "max_position_jump_km": s["max_position_jump_km"],
            "max_velocity_jump_ms": s["max_velocity_jump_ms"],
            "correction_dv_ms": s["correction_dv_ms"],
            "mf_m0_change_last_refinement": s["mf_m0_change_last_refinement"],
            "ipopt_iterations": s["nlp_iterations"],
        }
        for r in results
        for s in (r.summary,)
    ]


def _mesh_passes(r: StudyResult) -> list[dict]:
    """One row per solve of a transfer's mesh refinement."""
    return _pass_rows(r.sections["solver"]["passes"])


def _pass_rows(passes: list[dict]) -> list[dict]:
    keys = (
        "pass",
        "kind",
        "segments",
        "iterations",
        "wall_s",
        "start",
        "mf_m0",
        "max_position_jump_km",
        "max_velocity_jump_ms",
        "correction_dv_ms",
        "segments_over_tolerance",
    )
    if any(p.get("time_pinned_days") is not None for p in passes):  # sizing.studies.lunar.time_pinned
        keys += ("time_pinned_days",)
    if any(p.get("time_freed_from_days") is not None for p in passes):  # sizing.studies.lunar.bound_released
        keys += ("time_freed_from_days",)
    return [{k: p.get(k) for k in keys} for p in passes]


def _lunar_section(
    doc: Document, cat: Catalog, scenarios: list[Scenario], results: list[StudyResult], left_out: list[Scenario]
) -> None:
    """Seed 002's transfers: Table 3, each transfer's trajectory, verification and mesh passes."""
    doc.heading("Seed 002: lunar transfer (Sec 3)")
    lunar = sorted(
        [r for r in results if r.kind == "lunar" and r.status in ("optimal", "feasible") and "nodes" in r.sections]
        + _chain_transfers(results),
        key=lambda r: r.summary["m0_kg"],
    )
    if lunar:
        doc.table(
            "seed002-table3", "Table 3 analogue: optimized transfers (paper values beside)", _table3_lunar(cat, lunar)
        )
        doc.table(
            "seed002-table3-verification",
            "Table 3 analogue: how each transfer was verified",
            _table3_verification(lunar),
            note="Each transfer's mesh and its re-propagation by DOP853 segment by segment, from each "
            "segment's first node with the collocated controls to its end node (the rule: 0.1 km and "
            "1 cm/s per segment, 1 m/s of correction in all, and m_f/m_0 moved at most 1e-4 by the "
            "last every-segment split).",
        )
        for r in lunar:
            doc.figure(
                f"fig2-trajectory-{r.scenario}",
                f"Fig. 2 analogue: {r.scenario}",
                figures.lunar_trajectory(r),
                caption="Hermite-Simpson nodes of the optimized transfer; thrust arcs coloured by throttle. "
                "Right: the capture within 40,000 km of the Moon, with the target orbit.",
            )
            doc.figure(
                f"lunar-verification-{r.scenario}",
                f"Verification of {r.scenario}: segment jumps",
                figures.lunar_jumps(r),
                caption=f"Every segment re-propagated by DOP853 from its own first node with the collocated "
                f"controls, against its end node. Correction delta-V (sum of the velocity jumps) "
                f"{r.summary['correction_dv_ms']:.3g} m/s; the rule: 0.1 km and 1 cm/s per segment, "
                f"1 m/s in all.",
            )
            doc.table(f"lunar-mesh-passes-{r.scenario}", f"Mesh refinement of {r.scenario}", _mesh_passes(r))
            _time_bound(doc, r)
            _stored_start(doc, r)
        doc.figure(
            "fig3-lunar-controls", "Fig. 3 analogue: mass, throttle and thrust angle psi", figures.lunar_controls(lunar)
        )
    elif not any(s.kind == "lunar" for s in scenarios):
        doc.text(
            "No lunar transfer in this run: the scenarios chosen solve none (seed 002 Table 3, the Fig. 2 "
            "and Fig. 3 analogues and the LPS chain come from the `lunar-transfer-*` and `lps-chain` scenarios)."
        )
    from sizing.studies.dispatch import solves_transfer

    later = [s for s in left_out if solves_transfer(s)]
    if later:
        # a run of chosen scenarios (--scenario) leaves out default ones too: only the others are flagged
        named = [f"`{s.name}`" + ("" if s.in_default_report else " (`in_default_report = false`)") for s in later]
        doc.text(
            "Not in this run: " + ", ".join(named) + ". "
            "Each solves lunar transfers verified segment by segment. The transfers in this report are "
            "stored ones (`data/transfers`), each verified again by DOP853 in seconds (`resolve_stored = "
            "false`) or solved again from the nearest stored transfer when an input changed; without any stored "
            "transfer a solve starts from the built-in guess and takes hours (the benchmarks give the figures). "
            "`sizing report` adds those not flagged, `sizing report --all` adds them all, and "
            "`sizing solve NAME --store-transfer` keeps the result."
        )


def _time_bound(doc: Document, r: StudyResult) -> None:
    """What a free-time transfer solved with its time fixed at the upper bound says about
    that bound (:func:`sizing.studies.lunar.time_pinned`), or that its passes freed it again
    where it did not bind (:func:`sizing.studies.lunar.bound_released`)."""
    passes = r.sections.get("solver", {}).get("passes", [])
    freed = next((p for p in passes if p.get("time_freed_from_days") is not None), None)
    if freed is not None:
        pinned = [p["pass"] for p in passes if p.get("time_pinned_days") is not None]
        doc.text(
            f"`{r.scenario}` began at its upper time bound, {freed['time_freed_from_days']:g} d: passes "
            f"{', '.join(map(str, pinned))} were solved with the time fixed there "
            "as the free-time solve had crept to it. The last of them was optimal with multipliers "
            "saying one more day would lose mass, so the bound does not bind "
            f"and from pass {freed['pass']} on the time "
            f"is free: the transfer takes {r.summary['transfer_days']:.1f} d."
        )
    if not r.summary.get("time_pinned_at_bound"):
        return
    gain = r.summary.get("mf_m0_gain_per_day_at_bound")
    pinned = [p["pass"] for p in r.sections["solver"]["passes"] if p.get("time_pinned_days") is not None]
    said = f"{gain:+.2g}" if gain is not None else "an unmeasured amount"
    doc.text(
        f"`{r.scenario}` ends at its upper time bound, {r.summary['transfer_days']:.1f} d: passes "
        f"{', '.join(map(str, pinned))} started there and were solved with the time fixed at it "
        "(where the free-time solve had crept). One more day would change "
        f"m_f/m_0 by {said} (IPOPT's multipliers of the time constraint and bounds), so the bound "
        + (
            "binds and the transfer is a KKT point of the free-time problem with the bound active."
            if r.summary.get("time_bound_binds")
            else "does not bind: a free-time optimum lies inside the bounds, and this transfer is not it."
        )
    )


def _stored_start(doc: Document, r: StudyResult) -> None:
    """Where a transfer that started from a stored verified transfer came from, and the
    checkpoints of a stopped solve it resumed from."""
    resumed = r.sections["solver"].get("resumed_from")
    if resumed:
        doc.text(
            f"`{r.scenario}` was solved in {len(resumed) + 1} runs: it resumed from the checkpoint or the "
            f"stored progress of a stopped solve ({'; then '.join(resumed)}), the state that solve would have "
            "handed on to its next step."
        )
    st = r.sections["solver"].get("stored_start")
    if not st:
        return
    made_by = str(st.get("made_by", "?")).removeprefix("sizing.studies.lunar.solve, ")  # the files' provenance
    made = (
        f"the stored verified transfer `{st['file']}`, made {st.get('date', '?')} ({made_by}) in "
        f"{st.get('nlp_iterations', '?')} IPOPT iterations ({st.get('nlp_wall_s', 0) / 60:.0f} min of IPOPT wall "
        "time where it was made)"
    )
    if r.sections["solver"].get("resolved") is False:
        doc.text(
            f"`{r.scenario}` is {made}, not solved again in this run (`resolve_stored = false`): its "
            "every-segment split was re-propagated by DOP853 segment by segment, and the figures above are "
            "that verification's; the mesh passes are those of the run that made it, and the split's change "
            "of m_f/m_0 is between the file's two meshes. `sizing solve` with `--resolve-stored` solves "
            "both meshes again."
        )
        return
    doc.text(
        f"`{r.scenario}` started from {made}. This run solved both of "
        f"its meshes again ({r.summary['nlp_iterations']} iterations) and verified the result anew: nothing "
        "but the start comes from the file."
    )
    if st.get("passes"):
        doc.table(
            f"lunar-stored-passes-{r.scenario}",
            f"How the stored start of {r.scenario} was made",
            _pass_rows(st["passes"]),
        )
