"""The vehicle-sizing section (the MINLP's designs, Pareto fronts) and the margins and
uncertainty section."""

from __future__ import annotations

import dataclasses

import numpy as np

from sizing.catalog import Catalog
from sizing.report import figures
from sizing.report.document import Document
from sizing.results import StudyResult


def _sizing_rows(results: list[StudyResult]) -> list[dict]:
    rows = []
    for r in results:
        chosen = r.sections.get("design", {}).get("strategy")
        for strategy, b in r.summary.get("strategies", {}).items():
            d = b.get("design") or {}
            rows.append(
                {
                    "scenario": r.scenario,
                    "strategy": strategy,
                    "chosen": strategy == chosen,
                    "status": b["status"],
                    "escape_days": b.get("escape_days"),
                    "propellant_kg": b.get("propellant_kg"),
                    "form_factor": d.get("form_factor"),
                    "storage": d.get("storage"),
                    "n_storage_units": d.get("n_storage_units"),
                    "propellant": d.get("propellant"),
                    "reason": b.get("message"),
                }
            )
    return rows


PARETO_SHOWN = (
    "epsilon_days",
    "status",
    "form_factor",
    "storage",
    "n_storage_units",
    "propellant",
    "thruster",
    "power_W",
    "escape_days",
    "propellant_kg",
    "mass_kg",
    "volume_U",
    "storage_volume_U",
)
"""The columns of a Pareto front's table that the page shows: the bound, the design chosen
and what it trades; its CSV has every budget and energy beside them."""


def _sizing_section(doc: Document, cat: Catalog, results: list[StudyResult], uncertainty: list[dict]) -> None:
    """The vehicle-sizing designs, their bills of materials and Pareto fronts, then the margins."""
    sizing = [r for r in results if r.kind == "sizing"]
    if sizing:
        doc.heading("Vehicle sizing: the vehicle and how to fly it, chosen together")
        doc.text(
            "Constant thrust: a MINLP over form factor, storage technology, unit count and propellant "
            "(MindtPy outer approximation, HiGHS + IPOPT), exact for its convex reformulation and certified "
            "by enumeration in the tests; perigee thrusting: the most units that fit per storage and "
            "propellant (the shape of Fig. 13), each flown by the perigee NLP. The better branch is the "
            "design; every design is flown orbit by orbit by its Earth-escape study."
        )
        doc.table("sizing-designs", "Chosen designs and both strategy branches", _sizing_rows(sizing))
        for r in sizing:
            if "bill_of_materials" in r.sections:
                d = r.sections["design"]
                doc.table(
                    f"bom-{r.scenario}",
                    f"Bill of materials: {r.scenario} ({d['n_storage_units']} x "
                    f"{d['storage']}, {d['propellant']}, {d['form_factor']}, {d['strategy']} thrust)",
                    r.sections["bill_of_materials"],
                )
            if r.sections.get("pareto"):
                doc.figure(
                    f"pareto-{r.scenario}",
                    f"Pareto fronts (epsilon constraint): {r.scenario}",
                    figures.pareto_fronts(r.sections["pareto"]),
                    caption="Each point minimizes the vertical quantity with the escape time bounded by "
                    "epsilon; one MINLP per point.",
                )
                for against, rows in r.sections["pareto"].items():
                    doc.table(
                        f"pareto-{r.scenario}-{against}",
                        f"Pareto front data: escape time vs {against}",
                        [{k: v for k, v in row.items() if not isinstance(v, dict)} for row in rows],
                        shown_columns=[c for c in PARETO_SHOWN if c in rows[0]],
                    )

    if sizing or uncertainty:
        _margins_section(doc, cat, sizing, uncertainty)


def _allowance_rows(sizing: list[StudyResult]) -> list[dict]:
    """Each sizing design's mass: CBE, growth allowance, MEV against its limit, and what the
    constant-thrust branch's relaxation says when the allowances break it."""
    rows = []
    for r in sizing:
        m = r.sections.get("budgets", {}).get("mass_kg")
        if not m:
            continue
        d = r.sections.get("design", {})
        const = r.summary.get("strategies", {}).get("constant", {})
        rows.append(
            {
                "scenario": r.scenario,
                "design": f"{d.get('n_storage_units')} x {d.get('storage')}, {d.get('propellant')}, "
                f"{d.get('form_factor')}, {d.get('strategy')}",
                "cbe_kg": m.get("cbe"),
                "allowance_kg": m.get("allowance"),
                "mev_kg": m["used"],
                "limit_kg": m["limit"],
                "margin_kg": m["margin"],
                "constant_thrust": const.get("message") or const.get("status"),
            }
        )
    return rows


def _propellant_margins(doc: Document, cat: Catalog, sizing: list[StudyResult]) -> None:
    """The standard's delta-V and propellant margins, and each sizing design's propellant
    budget: the need its flight computes, the margin, the residuals, the load."""
    doc.text(
        "**Delta-V and propellant margins.** Every escape, sizing and LPS study loads its propellant for the "
        "delta-V with the margin of `[margins] delta_v` (a row of margins.csv; by default the low-thrust "
        "margin of the ESA margin philosophy) and carries the residuals of `[margins] propellant` on top, "
        "which it never burns; the paper reproductions turn the margins off (`[margins] enabled = false`). "
        "A sizing to a probability adds an extra delta-V margin on top of the standard's, chosen by its "
        "samples (below)."
    )
    doc.table(
        "margins",
        "Margins on delta-V and propellant (margins.csv)",
        [dataclasses.asdict(m) for m in cat.margins.values()],
    )
    rows = []
    for r in sizing:
        b = r.sections.get("propellant_budget")
        if not b:
            continue
        rows.append(
            {
                "scenario": r.scenario,
                "propellant": r.sections.get("design", {}).get("propellant"),
                "computed_need_kg": b["need_kg"],
                "margin_kg": b["margin_kg"],
                "residuals_kg": b["residual_kg"],
                "loaded_kg": b["loaded_kg"],
                "extra_dv_margin_pct": r.summary.get("extra_dv_margin_pct", 0.0),
            }
        )
    if rows:
        doc.table(
            "propellant-budgets",
            "Propellant budgets of the sizing designs",
            rows,
            note="computed_need: what the nominal flight burns; margin: the usable propellant left after it (the "
            "delta-V margin, with a sizing to a probability's extra margin); residuals: loaded, never burned.",
        )


def _robust_rows(r: StudyResult, nominal: StudyResult | None, mc: dict | None) -> list[dict]:
    """The nominal design beside the robust one: what the probability costs."""

    def row(what, res, p, se, how):
        d = res.sections.get("design", {})
        b = res.sections.get("budgets", {})
        return {
            "design": what,
            "scenario": res.scenario,
            "cells": d.get("n_storage_units"),
            "storage": d.get("storage"),
            "propellant": d.get("propellant"),
            "form_factor": d.get("form_factor"),
            "strategy": d.get("strategy"),
            "propellant_loaded_kg": res.summary.get("propellant_loaded_kg"),
            "mass_kg": b.get("mass_kg", {}).get("used"),
            "volume_U": b.get("volume_U", {}).get("used"),
            "escape_days": res.summary.get("escape_days"),
            "probability": p,
            "probability_se": se,
            "estimated_on": how,
        }

    out = []
    if nominal is not None:
        feas = (mc or {}).get("statistics", {}).get("feasible", {})
        how = f"Monte Carlo, {mc['samples']} samples (seed {mc['seed']})" if mc else "not sampled"
        out.append(row("nominal", nominal, feas.get("p"), feas.get("se"), how))
    f = r.sections["robust"]["fresh"]
    out.append(row("robust", r, f["p"], f["se"], f"fresh samples, {f['n']} (seed {f['seed']})"))
    return out


def _robust_section(doc: Document, r: StudyResult, nominal: StudyResult | None, mc: dict | None) -> None:
    rb = r.sections["robust"]
    if "fresh" not in rb:  # no design reaches the target: the answer and the rounds tried
        doc.heading(f"Sized to a probability: {r.scenario}", level=3)
        tried = []
        for q in rb["rounds"]:
            words = f"round {q['round']}, {q['n_storage_units']} x {q['storage']} with "
            words += f"{q['propellant_loaded_kg']:.3f} kg: {q['feasible']} fly"
            if q["fails_whatever_the_load"]:
                words += f", and whatever the load these break: {q['fails_whatever_the_load']}"
            need = q["load_needed_kg"]
            if need is not None and np.isfinite(need) and need > q["propellant_loaded_kg"]:
                words += f"; the {need:.3f} kg that {rb['required_count']} samples need leaves room for fewer cells"
            tried.append(words)
        doc.text(
            f"**Infeasible: no design flies in {rb['required_count']} of the {rb['samples']} common draws of "
            f"`{rb['uncertainty']}` (seed {rb['seed']}), which P >= {rb['target']:g} with {rb['confidence']:g} "
            f"one-sided confidence asks.** "
            + "; ".join(tried)
            + ". What binds: "
            + "; ".join(b.describe() for b in r.binding)
            + "."
        )
        doc.table(f"robust-{r.scenario}-rounds", "Rounds of the search (common draws)", rb["rounds"])
        return
    f = rb["fresh"]
    chosen = rb["rounds"][rb["chosen_round"] - 1]
    doc.heading(f"Sized to a probability: {r.scenario}", level=3)
    verdict = "meets" if f["p"] >= rb["target"] else "**falls short of**"
    doc.text(
        f"The best design by the scenario's objective that flies feasibly with probability at least "
        f"{rb['target']:g} under the spreads of `{rb['uncertainty']}`. Sized on {rb['samples']} common draws "
        f"(seed {rb['seed']}), of which {rb['required_count']} must fly, so that the probability holds with "
        f"{rb['confidence']:g} one-sided confidence; found in {len(rb['rounds'])} rounds (each: the sizing at a "
        f"trial margin, then every sample flown on its design; the next margin loads the order statistic of the "
        f"samples' least loads). The chosen design, flown on {f['n']} fresh samples (seed {f['seed']}), "
        f"{verdict} the target: **P = {f['p']:.3f} ± {f['se']:.3f}** (one-sided {rb['confidence']:g} lower "
        f"bound {f['lower']:.3f}), with an extra delta-V margin of {chosen['extra_dv_margin_pct']:.1f} % on "
        "top of the standard's."
    )
    if rb.get("fresh_binding"):
        doc.text(
            "What breaks in the fresh samples that fail: "
            + "; ".join(f"{k} ({v} of {f['n']})" for k, v in rb["fresh_binding"].items())
            + "."
        )
    doc.table(
        f"robust-{r.scenario}", "The price of robustness: nominal and robust designs", _robust_rows(r, nominal, mc)
    )
    nominal_load = nominal.summary.get("propellant_loaded_kg") if nominal is not None else None
    doc.figure(
        f"robust-{r.scenario}",
        f"Probability against propellant load: {r.scenario}",
        figures.probability_against_load(r.scenario, rb, nominal_load),
        caption="Each sized sample's least load follows from its flight (the share of the wet mass it burns does "
        "not depend on the load); a sample that fails something else (eclipse energy, time) never counts. "
        "The curve is for the robust design's dry mass; the nominal design's load is marked for comparison.",
    )
    doc.table(
        f"robust-{r.scenario}-rounds",
        "Rounds of the search (common draws)",
        rb["rounds"],
    )


def _forward_note(u: dict) -> str:
    nom, study = u["nominal"].get("escape_days"), u["nominal"].get("study", {}).get("escape_days")
    if nom is None or study is None or abs(nom - study) < 1e-9 * study:
        return ". "
    return (
        f"; a perigee design flies the forward policy (the largest feasible burn every orbit), so the nominal "
        f"sample escapes in {nom:.1f} days where the study's optimum takes {study:.1f}. The forward policy is a "
        "feasible schedule, never faster than the optimum: each sample's escape time is an upper bound on its "
        "optimum's, and the probability of meeting the requirement a lower bound (the propellant, mass and volume "
        "budgets do not depend on the schedule: the perigee delta-V is fixed). "
    )


def _margins_section(doc: Document, cat: Catalog, sizing: list[StudyResult], uncertainty: list[dict]) -> None:
    from sizing.uncertainty import summary_rows

    doc.heading("Margins and uncertainty")
    doc.text(
        "**Growth allowances.** Every mass line carries the allowance of its maturity "
        "(components.csv and energy_storage.csv, column maturity; the per cents of growth_allowances.csv, "
        "after ESA SRE-PA/2011.097), and the always-on bus load that of `[power] bus_maturity`. The sizing "
        "studies size on these maximum expected values (MEV = CBE x (1 + allowance)); the paper "
        "reproductions size on current best estimates, as the papers do. The propellant carries none: it is "
        "what the mission model computes for the MEV dry mass."
    )
    doc.table(
        "growth-allowances",
        "Growth allowance by maturity (growth_allowances.csv)",
        [dataclasses.asdict(g) for g in cat.growth_allowances.values()],
    )
    _propellant_margins(doc, cat, sizing)
    rows = _allowance_rows(sizing)
    if rows:
        doc.table(
            "sizing-mass-allowance",
            "Sizing designs: mass with growth allowance against the limit",
            rows,
            note="margin = limit - MEV. constant_thrust: the constant-thrust branch of the same sizing; where "
            "it is infeasible, the smallest relaxation of its budgets (the amount by which the allowances "
            "break it). The line-by-line budgets are the bills of materials above.",
        )
    by_name = {r.scenario: r for r in sizing}
    for r in sizing:
        if "rounds" in r.sections.get("robust", {}):
            base = r.sections["robust"].get("base")
            mc = next((u for u in uncertainty if u["base"] == base), None)
            _robust_section(doc, r, by_name.get(base), mc)
    for u in uncertainty:
        st = u["statistics"]
        worst_se = 0.5 / np.sqrt(max(st["flown"], 1))
        meets = st.get("meets_requirement")
        doc.heading(f"Monte Carlo: {u['name']}", level=3)
        doc.text(
            f"{u['description']}. {u['samples']} samples (seed {u['seed']}), {st['flown']} flown, "
            f"**{st['failed']} failed**"
            + (" (listed with their reasons in the samples CSV)" if st["failed"] else "")
            + f". Every sample flies the design `{u['base']}` chose, with the propellant its nominal loads"
            + _forward_note(u)
            + f"Feasible in **{100 * st['feasible']['p']:.0f} %** of the samples (± {100 * st['feasible']['se']:.0f} %)"
            + (
                f"; escapes within the requirement of {u['requirement_days']:g} days in "
                f"**{100 * meets['p']:.0f} %** (± {100 * meets['se']:.0f} %)"
                if meets
                else ""
            )
            + f". Sampling error: at {st['flown']} samples the standard error of a probability is at most "
            f"{100 * worst_se:.1f} % and that of a mean is its sd / {np.sqrt(max(st['flown'], 1)):.1f}."
        )
        if st.get("binding"):
            doc.text(
                "What breaks in the infeasible samples: "
                + "; ".join(f"{k} ({v} of {st['flown']})" for k, v in st["binding"].items())
                + ". A sample that runs out of the nominal's propellant is flown on as if it had more, so its "
                "escape time and propellant say how much it would have needed."
            )
        doc.table(
            f"uncertainty-{u['name']}-inputs",
            "Uncertain inputs (in their file's unit)",
            u["inputs"],
            columns=["input", "nominal", "distribution"]
            + [k for k in ("sd", "low", "mode", "high") if any(k in i for i in u["inputs"])],
        )
        doc.figure(
            f"uncertainty-{u['name']}-cdf",
            f"Distribution of the headline numbers: {u['name']}",
            figures.uncertainty_cdfs(u),
            caption="Empirical CDFs over the flown samples (infeasible ones included); dotted: the nominal "
            "sample; dashed: the requirement.",
        )
        doc.figure(
            f"uncertainty-{u['name']}-tornado",
            f"Which inputs matter: {u['name']}",
            figures.tornado(u),
            caption="Spearman rank correlation of each input with the escape time over the flown samples.",
        )
        doc.table(f"uncertainty-{u['name']}", "P10 / P50 / P90 and sampling errors", summary_rows(u))
        doc.table(
            f"uncertainty-{u['name']}-samples",
            "Samples",
            [
                {
                    k: v
                    for k, v in r.items()
                    if k != "wall_s" and (k != "message" or any(x["message"] for x in u["rows"]))
                }
                for r in u["rows"]
            ],
            shown=10,
        )
