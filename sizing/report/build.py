"""``sizing report``: solve the scenarios, reconcile the baselines, write the report.

The report is written to a temporary folder inside the output folder and renamed into
place, so a crash never leaves half a report. The run writes a dated folder
(``reports/YYYYmmdd-HHMMSS/``) every time; ``reports/latest`` is a symbolic link to the
last good one, switched in one rename only when no study failed, so a failed or killed
run never overwrites the last good report nor leaves ``latest`` missing. Temporary
entries that a killed run left are removed by the next run.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import platform
import shutil
import sys
import tempfile
import time
from dataclasses import dataclass, field
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Callable, Mapping

import numpy as np

from formulations.core import constants as K
from formulations.core.propulsion import ECR_EFFICIENCIES, thruster_efficiency
from sizing.baseline_checks.escape import M0_TABLE3, P28, R0
from sizing.baselines import Context, Record, counts, counts_text, reconcile
from sizing.catalog import SCHEMAS, Catalog, assumptions, load_catalog
from sizing.report import figures
from sizing.report.document import Document
from sizing.report.run import select_scenarios, solve_studies
from sizing.results import StudyResult
from sizing.scenario import Scenario


@dataclass
class ReportOutcome:
    folder: Path
    latest: Path | None
    results: list[StudyResult]
    records: list[Record]
    failed: list[StudyResult] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return not self.failed


def _versions() -> dict[str, str]:
    out = {"python": sys.version.split()[0], "platform": platform.platform()}
    for pkg in ("cubesat-ep-sizing", "pyomo", "numpy", "scipy", "highspy", "matplotlib", "astropy"):
        try:
            out[pkg] = version(pkg)
        except PackageNotFoundError:
            out[pkg] = "not installed"
    return out


def _solver_versions() -> dict[str, str]:
    from sizing import solvers

    try:
        ip = solvers.ipopt_info()
        hi = solvers.highs_info()
        return {"ipopt": f"{ip.version} ({ip.linear_solver}) {ip.path}", "highs": hi.version}
    except Exception as exc:  # the report still records what it could not find
        return {"error": str(exc)}


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _write_inputs(folder: Path, catalog_dir: Path, scenarios: list[Scenario]) -> list[dict]:
    inputs = folder / "inputs"
    (inputs / "scenarios").mkdir(parents=True, exist_ok=True)
    rows = []
    for schema in SCHEMAS:
        src = catalog_dir / schema.filename
        shutil.copy2(src, inputs / schema.filename)
        rows.append({"file": schema.filename, "sha256": _sha256(src)})
    for s in scenarios:
        shutil.copy2(s.path, inputs / "scenarios" / s.path.name)
        rows.append({"file": f"scenarios/{s.path.name}", "sha256": _sha256(s.path)})
    return rows


# --------------------------------------------------------------------------- sections


def _num(v, fmt: str) -> str | None:
    return None if not isinstance(v, (int, float)) or isinstance(v, bool) else format(v, fmt)


def headline(r: StudyResult) -> str:
    """A study's headline numbers for its kind, in the units a reviewer reads."""
    s, parts = r.summary, []
    if r.kind in ("escape", "sizing"):
        d = r.sections.get("design") or {}
        if d:
            parts.append(
                f"{d.get('form_factor')}, {d.get('n_storage_units')} x {d.get('storage')}, "
                f"{d.get('propellant')}, {d.get('strategy')}"
            )
        for key, fmt, unit in (
            ("escape_days", ".0f", " d to escape"),
            ("orbits", ".0f", " orbits"),
            ("propellant_kg", ".2f", " kg propellant"),
            ("dose_krad", ".1f", " krad"),
        ):
            if (text := _num(s.get(key), fmt)) is not None:
                parts.append(text + unit)
    elif r.kind == "lunar":
        for key, fmt, label in (
            ("tf_days", ".0f", "{} d"),
            ("mf_m0", ".4f", "m_f/m_0 {}"),
            ("correction_dv_ms", ".2f", "{} m/s of corrections"),
        ):
            if (text := _num(s.get(key), fmt)) is not None:
                parts.append(label.format(text))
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
        for key, fmt, label in (
            ("min_usable", ".0f", "{} usable at worst"),
            ("launches", ".0f", "{} launches"),
            ("lifetime_years", ".1f", "{} yr lifetime"),
            ("constellation_cost_musd", ".0f", "{} M$ satellites"),
        ):
            if (text := _num(s.get(key), fmt)) is not None:
                parts.append(label.format(text))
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


def _table1(cat: Catalog) -> list[dict]:
    rows = [
        {
            "component": c.name,
            "mass_kg": c.mass_kg,
            "volume_U": c.volume_U,
            "power_max_W": c.power_max_W,
            "source": c.source,
        }
        for c in cat.vehicle("cat-3u")
    ]
    rows.append(
        {
            "component": "Total (sum of rows, model)",
            "mass_kg": sum(r["mass_kg"] for r in rows),
            "volume_U": sum(r["volume_U"] or 0 for r in rows),
            "power_max_W": None,
            "source": "computed; the paper prints 3.03 kg, 1.49 U (see reconciliation)",
        }
    )
    ff = cat.form_factors["3U"]
    rows.append(
        {
            "component": "Maximum allowable (3U, waiver)",
            "mass_kg": ff.mass_max_waiver_kg,
            "volume_U": ff.volume_usable_U,
            "power_max_W": None,
            "source": ff.source,
        }
    )
    return rows


TABLE4_SCENARIOS = ("escape-spiral-10w", "escape-spiral-25w-sso", P28)
"""Seed 000 Table 4's three maneuver approaches: 10 W and 25 W (sun-synchronous) constant
thrust, and perigee thrusting with 28 cells."""


def _paper_table3_note(cat: Catalog) -> str:
    """Seed 000 Table 3 as printed, from the baselines."""
    b = cat.baselines
    rows = "; ".join(
        f"{p} W {b[f'esc.t3_{p}w_orbits'].value} orbits {b[f'esc.t3_{p}w_days'].value} d" for p in (10, 20, 25)
    )
    return f"Paper: {rows}; {b['esc.t3_prop'].value} kg."


def _table3(results: list[StudyResult]) -> list[dict]:
    rows = []
    for r in results:
        if r.kind == "escape" and r.summary.get("strategy") == "constant":
            s = r.summary
            rows.append(
                {
                    "scenario": r.scenario,
                    "power_W": s["power_W"],
                    "propellant_kg": s["propellant_kg"],
                    "orbits": s["orbits"],
                    "days": s["escape_days"],
                    "status": r.status,
                }
            )
    return rows


def _seed000_table4(cat: Catalog, by_name: dict[str, StudyResult]) -> list[dict] | None:
    """Seed 000 Table 4 regenerated from the constant-thrust and perigee studies."""
    c10, c25, per = (by_name.get(n) for n in TABLE4_SCENARIOS)
    if not (c10 and c25 and per) or "escape_days" not in per.summary:
        return None
    rho = cat.propellants["I2"].density_kg_m3
    cell = cat.energy_storage["18650 Li-ion"]
    ps = per.summary
    pb_mass = ps["propellant_kg"] + ps["n_storage_units"] * cell.mass_kg
    b = {k: v.value for k, v in cat.baselines.items()}  # the paper's numbers, as data/baselines.csv holds them

    def printed_range(key: str) -> str:  # "range 50-300 W" -> "50-300 W"
        return (cat.baselines[key].conditions or "").removeprefix("range ").strip()

    pb_vol = ps["propellant_volume_U"] + ps["storage_volume_U"]
    return [
        {
            "metric": "thrust power level",
            "constant_model": "10 W / 25 W (sun-synchronous)",
            "perigee_model": f"variable ({ps['power_W_min']:.0f}-{ps['power_W_max']:.0f} W)",
            "paper_constant": "10 W / 25 W",
            "paper_perigee": f"variable ({printed_range('esc.t4_perigee_power_min')})",
        },
        {
            "metric": "thrust duration",
            "constant_model": "continuous",
            "perigee_model": f"{ps['burn_min_min']:.1f}-{ps['burn_min_max']:.1f} min",
            "paper_constant": "continuous",
            "paper_perigee": printed_range("esc.t4_perigee_thrust_minutes_max"),
        },
        {
            "metric": "propellant for escape (kg)",
            "constant_model": f"{c10.summary['propellant_kg']:.2f}",
            "perigee_model": f"{ps['propellant_kg']:.2f}",
            "paper_constant": b["esc.t3_prop"],
            "paper_perigee": b["esc.perigee28_prop"],
        },
        {
            "metric": "propellant and battery mass, volume",
            "constant_model": (
                f"{c10.summary['propellant_kg']:.2f} kg, {c10.summary['propellant_kg'] / rho / 1e-3:.2f} U"
            ),
            "perigee_model": f"{pb_mass:.2f} kg, {pb_vol:.2f} U",
            "paper_constant": f"{b['esc.t3_prop']} kg, {b['esc.t4_const_prop_batt_volume']} U",
            "paper_perigee": f"{b['esc.t4_perigee_prop_batt_mass']} kg, {b['esc.t4_perigee_prop_batt_volume']} U",
        },
        {
            "metric": "time for escape (days)",
            "constant_model": f"{c10.summary['escape_days']:.0f} / {c25.summary['escape_days']:.0f}",
            "perigee_model": f"{ps['escape_days']:.0f}",
            "paper_constant": f"{b['esc.t3_10w_days']}/{b['esc.t3_25w_days']}",
            "paper_perigee": b["esc.perigee28_days"],
        },
        {
            "metric": "number of orbits",
            "constant_model": f"{c10.summary['orbits']:.0f} / {c25.summary['orbits']:.0f}",
            "perigee_model": f"{ps['orbits']}",
            "paper_constant": f"{b['esc.t3_10w_orbits']}/{b['esc.t3_25w_orbits']}",
            "paper_perigee": b["esc.perigee28_orbits"],
        },
        {
            "metric": "dose after one year, 232.5 mil Al (krad)",
            "constant_model": f"{_dose(c10)} / {_dose(c25)}",
            "perigee_model": _dose(per),
            "paper_constant": f"{b['esc.t4_dose_const_10w']}/{b['esc.t4_dose_const_25w']}",
            "paper_perigee": b["esc.t4_dose_perigee"],
        },
    ]


def _dose(r: StudyResult) -> str:
    d = r.summary.get("dose_krad")
    return "not computed" if d is None else f"{d:.1f}"


def _dose_rows(results: list[StudyResult]) -> list[dict]:
    rows = []
    for r in results:
        rad = r.sections.get("radiation")
        if rad:
            row = {"scenario": r.scenario, "escape_days": r.summary.get("escape_days"), "models": rad["models"]}
            row.update({f"trapped_{k}_mil_krad": v for k, v in rad["trapped_krad_by_mil"].items()})
            row["solar_proton_krad"] = rad["solar_proton_krad"]
            row["total_krad"] = rad["dose_krad"]
            rows.append(row)
    return rows


def _budget_rows(results: list[StudyResult]) -> list[dict]:
    rows = []
    for r in results:
        for name, b in r.sections.get("budgets", {}).items():
            rows.append(
                {
                    "scenario": r.scenario,
                    "budget": name,
                    "cbe": b.get("cbe"),
                    "allowance": b.get("allowance"),
                    "used": b["used"],
                    "limit": b["limit"],
                    "margin": b["margin"],
                    "status": "ok" if b["margin"] >= -1e-9 else "exceeded",
                }
            )
    return rows


def _validation_rows(results: list[StudyResult]) -> list[dict]:
    rows = []
    for r in results:
        v = r.sections.get("validation")
        if v:
            rows.append(
                {
                    "scenario": r.scenario,
                    "model_days": v["model_escape_days"],
                    "cartesian_days": v["escape_days"],
                    "time_diff_pct": 100 * v["time_rel_diff"],
                    "model_prop_kg": v["model_propellant_kg"],
                    "cartesian_prop_kg": v["propellant_kg"],
                    "prop_diff_pct": 100 * v["propellant_rel_diff"],
                    "extra_burns": v.get("extra_burns"),
                    "method": v["method"],
                }
            )
    return rows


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


def _table2(cat: Catalog) -> list[dict]:
    rows = []
    for t in cat.thrusters.values():
        eta = None
        if t.thrust_nom_N is not None:
            eta = float(thruster_efficiency(t.thrust_nom_N, t.mdot_nom_kg_s, t.power_nom_W)) * 100
        rows.append(
            {
                "thruster": t.name,
                "isp_s": t.isp_s,
                "ttpr_mN_kW": t.ttpr_mN_kW,
                "power_W": t.power_nom_W,
                "thrust_mN": None if t.thrust_nom_N is None else t.thrust_nom_N * 1e3,
                "mdot_mg_s": t.mdot_nom_kg_s * 1e6,
                "eta_printed_pct": t.efficiency_pct,
                "eta_eq1_pct": eta,
            }
        )
    return rows


def _volume_left_for_cells(trade: list[dict]) -> float | None:
    """Fig. 13's dotted line: the vehicle's usable volume less everything but its storage
    (the catalog rows and the propellant), from the first study of the trade with budgets, U."""
    for row in trade:
        res = row["result"]
        vol = res.sections.get("budgets", {}).get("volume_U")
        if vol is not None and res.summary.get("storage_volume_U") is not None:
            return vol["limit"] - (vol["used"] - res.summary["storage_volume_U"])
    return None


def _efficiency_rows() -> list[dict]:
    """Seed 002 Sec 2.3: eta_T = eta_M eta_E eta_D^2 now and projected; Sec 2.1.1: 2.45 GHz ECR field."""
    from formulations.core.propulsion import ecr_resonance_field, efficiency_decomposition

    rows = []
    for case, (m, e, d) in ECR_EFFICIENCIES.items():
        rows.append(
            {
                "case": case,
                "eta_M": m,
                "eta_E": e,
                "eta_D": d,
                "eta_T_pct": 100 * efficiency_decomposition(m, e, d),
                "note": "Eq. 2 of seed 002",
            }
        )
    rows.append(
        {
            "case": "ECR field at 2.45 GHz",
            "eta_M": None,
            "eta_E": None,
            "eta_D": None,
            "eta_T_pct": None,
            "note": f"B = 2 pi f m_e / e = {float(ecr_resonance_field(2.45e9)) * 1e4:.1f} G",
        }
    )
    return rows


def _seed002_table4(cat: Catalog) -> list[dict]:
    rows = [{"item": c.name, "mass_g": c.mass_kg * 1e3, "cost_kusd": c.cost_kusd} for c in cat.vehicle("lps-3u")]
    rows.append(
        {"item": "Total", "mass_g": sum(r["mass_g"] for r in rows), "cost_kusd": sum(r["cost_kusd"] or 0 for r in rows)}
    )
    return rows


def _table5(cat: Catalog) -> list[dict]:
    return [
        {
            "platform": v.name,
            "provider": v.provider,
            "leo_capacity_kg": v.leo_capacity_kg,
            "price_kusd_per_kg": v.price_kusd_per_kg,
        }
        for v in cat.launch_vehicles.values()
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


def _escape_models_section(doc: Document, cat: Catalog, results: list[StudyResult]) -> None:
    """Seed 000's tables and the figures of its closed-form models."""
    doc.heading("Seed 000: Earth escape")
    doc.table("seed000-table1", "Table 1: mass and volume of the 3U CAT vehicle (from components.csv)", _table1(cat))
    t3 = _table3(results)
    if t3:
        doc.table(
            "seed000-table3",
            "Table 3: constant thrusting (model)",
            t3,
            note=_paper_table3_note(cat),
        )
    perf = cat.performance("CAT", "I2")
    r0 = R0
    doc.figure(
        "fig7a-dv-vs-propellant",
        "Fig. 7a analogue: delta-V vs propellant mass",
        figures.delta_v_vs_propellant(perf.isp_s, dv_escape=np.sqrt(K.MU_EARTH / r0) - np.sqrt(K.MU_EARTH / K.R_SOI)),
    )
    pts = [(r["scenario"], r["power_W"], r["days"]) for r in t3]
    doc.figure(
        "fig7b-escape-time-vs-power",
        "Fig. 7b analogue: escape time vs power",
        figures.escape_time_vs_power(r0, M0_TABLE3, perf.delta_kg_per_J, perf.isp_s, pts),
    )
    doc.figure(
        "fig8-eclipse-vs-altitude",
        "Fig. 8 analogue: worst-case (beta 0) eclipses vs altitude",
        figures.eclipse_vs_altitude(0.0),
    )
    doc.figure(
        "eq11-battery-fade",
        "Eq. 11: battery capacity against cycles, as the suite reads it",
        figures.storage_fade(cat.energy_storage["18650 Li-ion"], cat.energy_storage["Ultracapacitor"]),
        caption="Eq. 11 gives kJ without a cell count; A + C = 2800 kJ is about 52 cells of 15 W h. The suite "
        "takes its shape, normalized to 1 when new, and scales it by the installed energy.",
    )
    doc.figure(
        "fig10-no-eclipse-vs-beta",
        "Fig. 10 analogue: altitude and time to leave eclipses vs beta",
        figures.no_eclipse_vs_beta(M0_TABLE3, perf.delta_kg_per_J, perf.isp_s),
    )
    doc.figure(
        "fig12-sso-year", "Fig. 12 analogue: a dawn-dusk sun-synchronous orbit through the year", figures.sso_year()
    )


def _escape_studies_section(doc: Document, cat: Catalog, results: list[StudyResult], trade: list[dict] | None) -> None:
    """Seed 000's figures and tables from the solved escape studies and the battery-size trade."""
    esc = [r for r in results if r.kind == "escape" and r.schedule]
    if esc:
        doc.figure(
            "escape-histories", "Escape trajectories: apogee altitude and mass vs time", figures.schedule_history(esc)
        )
    by_name = {r.scenario: r for r in results}
    batt = [r for r in results if "run" in r.artifacts]
    if batt:
        doc.figure(
            "fig11-battery-limited",
            "Fig. 11 analogue: battery-limited constant thrust",
            figures.battery_limited_power(batt),
            caption="Largest constant power each orbit allows (Eqs. 8 and 10), beta 0.",
        )
    per = by_name.get(P28)
    if per is not None and "perigee" in per.artifacts:
        doc.figure(
            "fig16-fig9-perigee-28cells",
            "Figs. 16 and 9 analogues: 28 cells, optimal perigee thrusting",
            figures.perigee_history(per),
        )
    if trade:
        doc.table(
            "fig13-battery-trade",
            "Fig. 13 data: minimum escape time vs battery size",
            [{k: v for k, v in r.items() if k != "result"} for r in trade],
        )
        cells_left = _volume_left_for_cells(trade)
        doc.figure(
            "fig13-battery-trade",
            "Fig. 13 analogue: escape time vs battery volume",
            figures.battery_trade(trade, cells_left),
        )
        base = [r for r in trade if r["case"] == trade[0]["case"]]
        doc.figure(
            "fig14-burns-vs-maneuver",
            "Fig. 14 analogue: burn duration and energy vs maneuver",
            figures.burn_profiles(base, "maneuver"),
        )
        doc.figure(
            "fig15-burns-vs-time",
            "Fig. 15 analogue: burn duration and energy vs time",
            figures.burn_profiles(base, "time"),
        )
    t4 = _seed000_table4(cat, by_name)
    if t4:
        doc.table("seed000-table4", "Table 4: comparison of maneuver approaches (model vs paper)", t4)
    doses = _dose_rows(results)
    if doses:
        doc.table(
            "dose",
            "Total ionizing dose after one year (trapped by shield thickness, plus solar protons)",
            doses,
            columns=sorted(
                {k for r in doses for k in r}, key=lambda k: list(doses[0]).index(k) if k in doses[0] else 99
            ),
        )
        doc.figure(
            "dose-vs-shielding",
            "Trapped-particle dose vs aluminium shielding",
            figures.dose_vs_shielding([r for r in results if "radiation" in r.sections]),
        )
    bud = _budget_rows(results)
    if bud:
        doc.table(
            "budgets",
            "Vehicle budgets (catalog rows + storage + propellant used); a mass is its maximum expected "
            "value, the current best estimate (cbe) plus the growth allowance of each line's maturity "
            "(growth_allowances.csv), unless the scenario sizes on CBEs as the papers do",
            bud,
        )
    val = _validation_rows(results)
    if val:
        doc.table(
            "validation",
            "Re-propagation in two-body Cartesian dynamics with finite burns",
            val,
            note="The orbit-averaged spiral (Eq. 1) holds to 0.1 % while the thrust acceleration is small "
            "against gravity; near the SOI it is not, and the gap grows with power. Finite perigee "
            "burns lose part of the Oberth gain, so extra burns are needed.",
        )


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
    made = (
        f"the stored verified transfer `{st['file']}`, made {st.get('date', '?')} ({st.get('made_by', '?')}) in "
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


def _lps_section(doc: Document, cat: Catalog, results: list[StudyResult]) -> None:
    """The constellation studies and seed 002's catalog tables."""
    doc.heading("Seed 002: Lunar Positioning System")
    for r in results:
        if r.kind == "lps" and "coverage" in r.artifacts:
            doc.figure(
                f"fig4-coverage-{r.scenario}",
                f"Fig. 4 analogue: coverage of {r.summary['walker']}",
                figures.lps_coverage(r),
                caption="Usable: in view above the mask and within the link's reach "
                f"({r.summary['link_max_distance_km']:.0f} km for the scenario's transmitter).",
            )
            doc.table(
                f"lps-budgets-{r.scenario}",
                "LPS coverage, fuel, lifetime, launch and cost budgets",
                [{"quantity": k, "value": v} for k, v in r.summary.items()],
            )
        if r.kind == "lps" and r.sections.get("chain"):
            doc.text(
                f"`{r.scenario}` is solved as a chain: the satellite sizing (wet mass and launches) on the "
                "delta-V of the last transfer, then the transfer again at the sized wet mass, until the wet "
                "mass settles; the budgets above fly the last transfer."
            )
            doc.table(
                f"lps-chain-{r.scenario}",
                "LPS chain: sizing and transfer passes",
                [{k: v for k, v in p.items() if k != "sizing_solver"} for p in r.sections["chain"]],
            )
    doc.table("seed002-table2", "Table 2: thruster performance, efficiency by Eq. 1", _table2(cat))
    doc.table(
        "seed002-efficiency", "ECRA efficiency decomposition (Eq. 2) and the ECR resonance field", _efficiency_rows()
    )
    doc.table("seed002-table4", "Table 4: LPS CubeSat mass and hardware cost", _seed002_table4(cat))
    doc.table("seed002-table5", "Table 5: very small launch vehicles", _table5(cat))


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


def compose(
    cat: Catalog,
    scenarios: list[Scenario],
    results: list[StudyResult],
    records: list[Record],
    manifest: dict,
    trade: list[dict] | None = None,
    sweeps: list[dict] = (),
    left_out: list[Scenario] = (),
    uncertainty: list[dict] = (),
) -> Document:
    """The report document. ``left_out``: shipped scenarios not in this run (the report
    names those whose tables or figures it lacks)."""
    doc = Document("Design-sizing report: small spacecraft with electric propulsion")
    c = counts(records)
    _overview(doc, manifest, scenarios, results, c)
    _studies_section(doc, results)
    _escape_models_section(doc, cat, results)
    _escape_studies_section(doc, cat, results, trade)
    _sizing_section(doc, cat, results, uncertainty)
    _lunar_section(doc, cat, scenarios, results, left_out)
    _lps_section(doc, cat, results)
    _sweeps_section(doc, sweeps)
    _baselines_section(doc, records, c)
    _inputs_section(doc, cat, manifest)
    return doc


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


def build_report(
    out_dir: str | Path = "reports",
    catalog_dir: str | Path = "data",
    names: list[str] | None = None,
    progress: Callable[[str], None] = lambda s: print(s, file=sys.stderr, flush=True),
    solved: Mapping[str, StudyResult] | None = None,
    workers: int = 2,
    everything: bool = False,
    cache_dir: str | Path | None = None,
    fresh: bool = False,
    use_cache: bool = True,
    scheduler: str | None = None,
    samples: int | None = None,
) -> ReportOutcome:
    """Solve every scenario (or those named, with the scenarios they start from) and write
    the report.

    ``solved`` supplies results already computed by name (the tests pass the session's, so
    that each study is solved once); every other scenario is solved here, on ``workers``
    processes (:mod:`sizing.studies.dispatch`; 1 = in this process) or on the Dask cluster
    at ``scheduler``. Without ``names`` the report has the scenarios marked
    ``in_default_report``, or, with ``everything``, all. A report of named scenarios
    solves nothing else: a baseline that needs another study is ``not evaluated``.

    Studies go through the study cache (:mod:`sizing.cache`) in ``cache_dir`` (default
    ``<out_dir>/.cache``) unless ``use_cache`` is False; ``fresh`` solves everything again
    and refreshes the cache. ``samples`` replaces the sample count of every Monte Carlo
    (:mod:`sizing.uncertainty`; a quick look at fewer samples).

    Raises:
        InputError: bad catalog or scenarios, or an output folder that cannot be written
            (checked before any solving); nothing is written.
    """
    from sizing.files import clean_leftovers, ensure_writable

    catalog_dir = Path(catalog_dir)
    out_dir = Path(out_dir)
    cat = load_catalog(catalog_dir)
    scenarios, left_out = select_scenarios(catalog_dir, cat, names, everything)
    ensure_writable(out_dir, "--out")
    for p in clean_leftovers(out_dir):
        progress(f"removed {p.name}, left by a run that was stopped")
    if left_out:
        progress("not in this report (run with --all, or --scenario NAME): " + ", ".join(s.name for s in left_out))
    t_start = time.perf_counter()
    cache = None
    if use_cache:
        from sizing.cache import StudyCache

        cache = StudyCache(Path(cache_dir) if cache_dir else out_dir / ".cache")
    trade_runs: list[dict] = []
    from sizing.uncertainty import default_specs

    mc_docs: list[dict] = []
    results, trade = solve_studies(
        scenarios,
        catalog_dir,
        workers=workers,
        progress=progress,
        solved=solved,
        cache=cache,
        fresh=fresh,
        scheduler=scheduler,
        trade_runs=trade_runs,
        uncertainty=[
            dataclasses.replace(u, samples=samples or u.samples)
            for u in default_specs(catalog_dir, cat, [s.name for s in scenarios])
        ],
        uncertainty_docs=mc_docs,
    )
    reused = sum(r.origin == "cached" for r in results)
    progress(
        f"studies: {len(results) - reused} solved, {reused} from the cache"
        + (f" ({cache.folder})" if cache is not None else "")
    )
    progress("reconciling baselines ...")
    records = reconcile(
        cat,
        Context(cat, results={r.scenario: r for r in results}, store=cache),
    )
    stamp = time.strftime("%Y%m%d-%H%M%S")
    manifest = {
        "generated": time.strftime("%Y-%m-%d %H:%M:%S %Z"),
        "catalog": str(catalog_dir),
        "scenarios": [s.name for s in scenarios],
        "versions": _versions(),
        "solvers": _solver_versions(),
        "cache": str(cache.folder) if cache is not None else None,
        "studies": [{"scenario": r.scenario, "origin": r.origin, "key": r.key, "wall_s": r.wall_s} for r in results]
        + trade_runs,
    }
    out_dir.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".tmp-report-{os.getpid()}-", dir=out_dir))
    try:
        manifest["inputs"] = _write_inputs(tmp, catalog_dir, scenarios)
        from sizing.sweep import load_written

        doc = compose(cat, scenarios, results, records, manifest, trade, load_written(out_dir), left_out, mc_docs)
        doc.write(tmp)
        (tmp / "inputs" / "manifest.json").write_text(json.dumps(manifest, indent=2))
        (tmp / "results.json").write_text(
            json.dumps(
                {
                    "results": [r.to_json() for r in results],
                    "baselines": [r.to_json() for r in records],
                    "counts": counts(records),
                    "uncertainty": mc_docs,
                },
                indent=1,
            )
        )
        dated = out_dir / stamp
        n = 1
        while dated.exists():
            n += 1
            dated = out_dir / f"{stamp}-{n}"
        os.rename(tmp, dated)
        os.chmod(dated, 0o755)  # mkdtemp made it private; latest now points at it
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    failed = [r for r in results if r.status == "error"]
    latest = None
    if not failed:
        latest = _replace_latest(out_dir, dated)
    progress(
        f"report: {dated}"
        + (f" and {latest}" if latest else " (latest/ kept: a study failed)")
        + f" in {time.perf_counter() - t_start:.1f} s"
    )
    return ReportOutcome(dated, latest, results, records, failed)


def _replace_latest(out_dir: Path, dated: Path) -> Path:
    """Point ``latest`` at ``dated``: a symbolic link switched in one rename."""
    from sizing.files import point_link

    return point_link(out_dir / "latest", dated.name)
