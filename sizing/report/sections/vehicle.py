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
