"""The Lunar Positioning System section (seed 002 Sec 4): thrusters (Table 2), efficiency, the
satellite (Table 4), launchers (Table 5), the constellation and the chain."""

from __future__ import annotations

from formulations.core.propulsion import ECR_EFFICIENCIES, thruster_efficiency
from sizing.catalog import Catalog
from sizing.report import figures
from sizing.report.document import Document
from sizing.results import StudyResult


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
