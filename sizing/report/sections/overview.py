"""The report's opening and closing sections: the overview, the studies table, the sweeps, the
baseline reconciliation and the inputs."""

from __future__ import annotations

from sizing.baselines import Record, counts_text
from sizing.catalog import Catalog, assumptions
from sizing.report import figures
from sizing.report.document import Document
from sizing.results import StudyResult
from sizing.scenario import Scenario


def _num(v, fmt: str) -> str | None:
    return None if not isinstance(v, (int, float)) or isinstance(v, bool) else format(v, fmt)


def headline(r: StudyResult) -> str:
    """A study's headline numbers for its kind, in the units a reviewer reads."""
    s, parts = r.summary, []

    def add(*fields) -> None:  # each (summary key, format, label with {} for the value) that is given
        for key, fmt, label in fields:
            if (text := _num(s.get(key), fmt)) is not None:
                parts.append(label.format(text))

    if r.kind in ("escape", "sizing"):
        d = r.sections.get("design") or {}
        if d:
            parts.append(
                f"{d.get('form_factor')}, {d.get('n_storage_units')} x {d.get('storage')}, "
                f"{d.get('propellant')}, {d.get('strategy')}"
            )
        add(
            ("escape_days", ".0f", "{} d to escape"),
            ("orbits", ".0f", "{} orbits"),
            ("propellant_kg", ".2f", "{} kg propellant"),
            ("dose_krad", ".1f", "{} krad"),
        )
    elif r.kind == "lunar":
        add(
            ("tf_days", ".0f", "{} d"),
            ("mf_m0", ".4f", "m_f/m_0 {}"),
            ("correction_dv_ms", ".2f", "{} m/s of corrections"),
        )
    elif r.kind == "lps" and s.get("search_walker"):  # the design the search found
        parts.append(
            f"found Walker {s['search_walker']} at {_num(s.get('search_radius_km'), '.0f')} km, "
            f"{_num(s.get('search_tx_power_W'), '.0f')} W: {s.get('search_min_usable')} usable at worst, "
            f"{_num(s.get('search_constellation_mass_kg'), '.1f')} kg, "
            f"{_num(s.get('search_constellation_cost_musd'), '.1f')} M$"
        )
    elif r.kind == "lps":
        if s.get("walker"):
            parts.append(f"Walker {s['walker']} at {_num(s.get('radius_km'), '.0f')} km")
        add(
            ("min_usable", ".0f", "{} usable at worst"),
            ("launches", ".0f", "{} launches"),
            ("lifetime_years", ".1f", "{} yr lifetime"),
            ("constellation_cost_musd", ".0f", "{} M$ satellites"),
        )
    return "; ".join(parts)


def _summary_rows(results: list[StudyResult]) -> list[dict]:
    """One row per study: status, headline, and the binding constraint or the failure."""
    return [
        {
            "scenario": r.scenario,
            "kind": r.kind,
            "status": r.status,
            "headline": headline(r),
            "binding_or_reason": r.message,
            "origin": r.origin,
            "wall_s": round(r.wall_s, 1),
        }
        for r in results
    ]


def _overview(doc: Document, manifest: dict, scenarios: list[Scenario], results: list[StudyResult], c: dict) -> None:
    """What the run solved and the baselines' counts, first."""
    failed = [r for r in results if r.status == "error"]
    doc.text(
        f"Generated {manifest['generated']} from catalog `{manifest['catalog']}` "
        f"({len(scenarios)} scenario{'s' if len(scenarios) != 1 else ''}: "
        f"{sum(r.origin == 'solved' for r in results)} solved in this run, "
        f"{sum(r.origin == 'cached' for r in results)} from the study cache). Baselines: **{counts_text(c)}**."
        + (f" **{len(failed)} studies failed.**" if failed else "")
    )


def _studies_section(doc: Document, results: list[StudyResult]) -> None:
    """Every study's status and headline numbers, and the per-orbit schedules."""
    doc.heading("Studies")
    doc.table(
        "studies",
        "Scenario results",
        _summary_rows(results),
        note="status: optimal = solved; infeasible = the design breaks a constraint (the last column names "
        "it and by how much); error = the study could not be solved. origin: solved in this run or taken "
        "from the study cache. This page shows times in days and minutes, radii in km and energies in W h; "
        "the CSV files and report.xlsx keep SI, with the unit in each column name.",
    )
    for r in results:
        if r.schedule:
            doc.table(
                f"schedule-{r.scenario}",
                f"Per-orbit schedule: {r.scenario}",
                [dict(zip(r.schedule, vals)) for vals in zip(*r.schedule.values())][
                    :: max(1, len(r.schedule["orbit"]) // 40)
                ],
                note="Every orbit is in the CSV; the table shows a sample.",
            )


def _sweeps_section(doc: Document, sweeps: list[dict]) -> None:
    """Every sensitivity sweep: its rows and figure."""
    if sweeps:
        doc.heading("Sensitivity sweeps")
        for sw in sweeps:
            doc.text(
                f"`{sw['name']}`: {sw['description']} (base scenario `{sw['base']}`, {len(sw['rows'])} points, "
                f"{sw['executor']}, {sw['wall_s']:.0f} s)."
            )
            doc.table(f"sweep-{sw['name']}", f"Sweep {sw['name']}", sw["rows"])
            doc.figure(f"sweep-{sw['name']}", f"Sweep {sw['name']}", figures.sweep(sw))


def _baselines_section(doc: Document, records: list[Record], c: dict) -> None:
    """Every paper baseline against the model."""
    doc.heading("Baseline reconciliation")
    doc.text(
        f"**{counts_text(c)}** of {len(records)}. "
        "Reproduced: within 2 % (closed form) or 10 % (simulated/optimized); explained: the note gives "
        "the computed reason; open: not modelled yet or unexplained"
        + ("; not evaluated: the check needs a study this run did not solve." if c["not evaluated"] else ".")
    )
    doc.table(
        "baselines",
        "Paper baselines against the model",
        [r.to_json() for r in records],
        columns=["id", "paper", "model", "unit", "rel_dev", "status", "note"],
    )


def _inputs_section(doc: Document, cat: Catalog, manifest: dict) -> None:
    """The catalog's assumptions, the input files and the versions."""
    doc.heading("Assumptions")
    doc.table("assumptions", "Catalog rows that rest on an assumption", assumptions(cat))

    doc.heading("Inputs")
    doc.table("inputs", "Input files and their SHA-256", manifest["inputs"])
    doc.table(
        "versions",
        "Package and solver versions",
        [{"component": k, "version": v} for k, v in {**manifest["versions"], **manifest["solvers"]}.items()],
    )
