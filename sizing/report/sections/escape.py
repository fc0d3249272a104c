"""The Earth-escape sections (seed 000): the models' tables (Tables 1, 3 and 4 regenerated), the
escape studies, their budgets, doses and validation."""

from __future__ import annotations

import numpy as np

from formulations.core import constants as K
from sizing.baseline_checks.escape import M0_TABLE3, P28, R0
from sizing.catalog import Catalog
from sizing.report import figures
from sizing.report.document import Document
from sizing.results import StudyResult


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


def _volume_left_for_cells(trade: list[dict]) -> float | None:
    """Fig. 13's dotted line: the vehicle's usable volume less everything but its storage
    (the catalog rows and the propellant), from the first study of the trade with budgets, U."""
    for row in trade:
        res = row["result"]
        vol = res.sections.get("budgets", {}).get("volume_U")
        if vol is not None and res.summary.get("storage_volume_U") is not None:
            return vol["limit"] - (vol["used"] - res.summary["storage_volume_U"])
    return None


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
