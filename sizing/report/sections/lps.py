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


BUDGET_LINES = (
    ("coverage", "walker", "Walker pattern (i:T/P/F)", ""),
    ("coverage", "radius_km", "orbit radius", "km"),
    ("coverage", "min_elev_deg", "elevation mask", "deg"),
    ("coverage", "min_visible", "satellites in view, worst point and time", ""),
    ("coverage", "mean_visible", "satellites in view, mean", ""),
    ("coverage", "min_visible_pole", "satellites in view at the poles, worst", ""),
    ("coverage", "worst_point_lat_deg", "worst point, latitude", "deg"),
    ("coverage", "worst_point_lon_deg", "worst point, longitude", "deg"),
    ("coverage", "min_usable", "usable satellites (in view and in link range), worst", ""),
    ("coverage", "mean_usable", "usable satellites, mean", ""),
    ("coverage", "min_usable_pole", "usable satellites at the poles, worst", ""),
    ("coverage", "fraction_time_4_usable", "share of points and times with 4 usable", ""),
    ("coverage", "link_max_distance_km", "link range", "km"),
    ("coverage", "link_max_radius_km", "link range as a radius from the Moon's centre", "km"),
    ("fuel and lifetime", "transfer_source", "lunar transfer from", ""),
    ("fuel and lifetime", "transfer_mf_m0", "transfer m_f/m_0", ""),
    ("fuel and lifetime", "transfer_dv_ms", "transfer delta-V", "m/s"),
    ("fuel and lifetime", "v0_kms", "circular speed of the orbit", "km/s"),
    (
        "fuel and lifetime",
        "plane_change_dv_kms",
        "plane change after arrival (Edelbaum, Eq. 11, the worst plane's; margined by [margins])",
        "km/s",
    ),
    ("fuel and lifetime", "sk_dv_ms_per_year", "station keeping (margined by [margins])", "m/s per year"),
    ("fuel and lifetime", "m_arrival_kg", "mass on arrival", "kg"),
    ("fuel and lifetime", "prop_after_transfer_kg", "usable propellant on arrival", "kg"),
    ("fuel and lifetime", "plane_change_prop_kg", "propellant for the plane change", "kg"),
    ("fuel and lifetime", "prop_after_plane_change_kg", "propellant left after it", "kg"),
    ("fuel and lifetime", "sk_prop_kg_per_year", "station-keeping propellant, first year", "kg per year"),
    ("fuel and lifetime", "lifetime_years", "lifetime on the propellant left", "years"),
    ("satellite and launch", "sat_dry_mass_kg", "satellite dry mass", "kg"),
    ("satellite and launch", "mass_per_launch_kg", "mass one launch injects (Eq. 12, exact)", "kg"),
    ("satellite and launch", "mass_per_launch_eq12_as_printed_kg", "the same, Eq. 12 as printed", "kg"),
    ("satellite and launch", "constellation_mass_kg", "constellation mass", "kg"),
    ("satellite and launch", "launches", "launches", ""),
    ("satellite and launch", "launches_eq12_as_printed", "launches, Eq. 12 as printed", ""),
    ("satellite and launch", "launch_vehicle", "launch vehicle", ""),
    ("cost", "sat_known_cost_kusd", "satellite hardware cost (priced items)", "k$"),
    ("cost", "sat_unpriced_items", "satellite items without a price", ""),
    ("cost", "launch_cost_musd", "launch cost", "M$"),
    ("cost", "launch_cost_musd_eq12_as_printed", "launch cost, Eq. 12 as printed", "M$"),
    ("cost", "constellation_cost_musd", "constellation hardware cost", "M$"),
    ("chain", "sized_m0_kg", "sized wet mass", "kg"),
    ("chain", "sized_propellant_kg", "sized propellant", "kg"),
    ("chain", "sized_launches", "sized launches", ""),
    ("chain", "sized_lifetime_years", "sized lifetime", "years"),
    ("chain", "sizing_objective", "sizing objective", ""),
    ("chain", "life_min_years", "lifetime required", "years"),
    ("chain", "wet_mass_limit_kg", "wet-mass limit", "kg"),
    ("chain", "chain_passes", "chain passes", ""),
    ("chain", "chain_converged", "chain converged", ""),
    ("chain", "arrival", "arrival in the planes", ""),
    ("arrival", "spatial_transfer_file", "spatial transfer (stored)", ""),
    ("arrival", "spatial_transfer_days", "spatial transfer time of flight", "days"),
    ("arrival", "spatial_max_position_jump_km", "spatial transfer, largest position jump per segment (DOP853)", "km"),
    ("arrival", "spatial_max_velocity_jump_ms", "spatial transfer, largest velocity jump per segment", "m/s"),
    ("arrival", "spatial_correction_dv_ms", "spatial transfer, correction in all", "m/s"),
    ("arrival", "spatial_split_change", "spatial transfer, m_f/m_0 change at one more split", ""),
    ("arrival", "planar_transfer_mf_m0", "the same satellite's planar transfer m_f/m_0", ""),
    ("arrival", "planar_plane_change_dv_ms", "its plane change after arrival (Eq. 11)", "m/s"),
    ("arrival", "arrival_saving_ms", "delta-V saved by the spatial arrival", "m/s"),
    ("design search", "search_walker", "pattern found", ""),
    ("design search", "search_radius_km", "its radius", "km"),
    ("design search", "search_tx_power_W", "its transmit power", "W"),
    ("design search", "search_min_usable", "its usable satellites, worst", ""),
    ("design search", "search_mean_usable", "its usable satellites, mean", ""),
    ("design search", "search_constellation_mass_kg", "its constellation mass", "kg"),
    ("design search", "search_constellation_cost_musd", "its constellation hardware cost", "M$"),
    ("design search", "search_patterns_tried", "patterns tried", ""),
    ("design search", "search_s", "search time", "s"),
)
"""The LPS budgets as a reader sees them: group, label and unit of each summary key, in order."""


PLANE_LABELS = {
    "plane": "plane",
    "raan_place_deg": "RAAN of its place (deg)",
    "departure_month": "departs in synodic month",
    "wait_in_geo_days": "waits in GEO (days)",
    "transfer_mf_m0": "transfer m_f/m_0",
    "transfer_days": "transfer (days)",
    "raan_left_deg": "RAAN left (deg)",
    "plane_change_left_ms": "plane change left, Eq. 11 (m/s)",
}
"""The per-plane arrival table's columns, as the page heads them."""

CANDIDATE_LABELS = {
    "radius_km": "radius (km)",
    "walker": "Walker i:T/P/F",
    "arrival": "arrival",
    "tx_power_W": "transmit (W)",
    "launches": "launches",
    "hardware_cost_musd": "hardware (M$)",
    "launch_cost_musd": "launches (M$)",
    "total_cost_musd": "total (M$)",
    "plane_change_dv_kms": "plane change after arrival (km/s)",
    "transfer_mf_m0": "transfer m_f/m_0",
    "lifetime_years": "lifetime (years)",
}
"""The candidate table's columns, as the page heads them."""

CHAIN_LABELS = {
    "pass": "pass",
    "dv_assumed_ms": "transfer delta-V sized on (m/s)",
    "m0_kg": "wet mass (kg)",
    "propellant_kg": "propellant (kg)",
    "launches": "launches",
    "lifetime_years": "sized lifetime (years)",
    "cost_kusd": "cost (k$)",
    "constellation_mass_kg": "constellation mass (kg)",
    "transfer": "transfer solved at that mass",
    "dv_transfer_ms": "its delta-V (m/s)",
    "transfer_mf_m0": "its m_f/m_0",
    "transfer_days": "its time (days)",
    "plane_change_dv_ms": "plane change after arrival, margined (m/s)",
    "lifetime_with_transfer_years": "lifetime on it (years)",
    "sizing": "sizing (when infeasible on the planar arrival)",
}
"""The chain table's columns, as the page heads them (others keep their names)."""


def budget_rows(summary: dict) -> list[dict]:
    """An LPS study's summary as labelled rows with units (keys not listed keep their name)."""
    known = {k for _, k, _, _ in BUDGET_LINES}
    rows = [
        {"group": g, "quantity": label, "value": summary[k], "unit": unit}
        for g, k, label, unit in BUDGET_LINES
        if k in summary
    ]
    return rows + [
        {"group": "other", "quantity": k, "value": v, "unit": ""} for k, v in summary.items() if k not in known
    ]


def _lps_section(doc: Document, cat: Catalog, results: list[StudyResult]) -> None:
    """The constellation studies and seed 002's catalog tables."""
    doc.heading("Seed 002: Lunar Positioning System")
    # the design the chain closes on first, then the studies of the paper's own pattern
    for r in sorted(results, key=lambda r: not r.sections.get("chain")):
        if r.kind == "lps" and "coverage" in r.artifacts:
            found = r.summary.get("search_walker")
            flown = bool(found) and found == r.summary["walker"] and bool(r.sections.get("chain"))
            own = "the pattern of its design search, which it flies" if flown else f"{r.scenario}'s own pattern"
            found = None if flown else found
            doc.figure(
                f"fig4-coverage-{r.scenario}",
                f"Fig. 4 analogue: coverage of {r.summary['walker']} at {r.summary['radius_km']:g} km ({own})",
                figures.lps_coverage(r),
                caption="Usable: in view above the mask and within the link's reach "
                f"({r.summary['link_max_distance_km']:.0f} km for the scenario's transmitter)."
                + (
                    f" The design search's pattern, {found} at {r.summary['search_radius_km']:g} km, is in the "
                    "budget table's design-search lines; the figure is of the scenario's starting pattern."
                    if found
                    else ""
                ),
            )
            doc.table(
                f"lps-budgets-{r.scenario}",
                f"LPS coverage, fuel, lifetime, launch and cost budgets: {r.scenario}",
                budget_rows(r.summary),
            )
        if r.kind == "lps" and r.sections.get("chain"):
            searched = r.summary.get("search_walker") == r.summary.get("walker")
            doc.text(
                f"`{r.scenario}` is solved as a chain: "
                + (
                    f"the design search's pattern ({r.summary['walker']} at {r.summary['radius_km']:g} km, "
                    f"{r.summary.get('search_tx_power_W', float('nan')):g} W: the fewest satellites with 4 usable "
                    "everywhere), then "
                    if searched
                    else ""
                )
                + "the satellite sizing (wet mass and launches) on the delta-V of the last transfer, then the "
                "transfer again at the sized wet mass"
                + (" to the pattern's radius (from the nearest stored transfer)" if searched else "")
                + (
                    ", flown into each plane by a spatial transfer (below), and the sizing again on its delta-V "
                    "and the plane change it leaves"
                    if r.sections.get("planes")
                    else ""
                )
                + ", until the wet mass settles; the budgets above fly the last transfer."
            )
            passes = [{k: v for k, v in p.items() if k != "sizing_solver"} for p in r.sections["chain"]]
            doc.table(
                f"lps-chain-{r.scenario}",
                "LPS chain: sizing and transfer passes",
                passes,
                columns=list(dict.fromkeys(k for p in passes for k in p)),
                labels={k: v for k, v in CHAIN_LABELS.items() if any(k in p for p in passes)},
            )
        if r.kind == "lps" and r.sections.get("planes"):
            s = r.summary
            doc.text(
                f"Each of the {len(r.sections['planes'])} planes is reached by one spatial transfer of the "
                f"satellite of `{r.sections['chain'][-1]['transfer']}`: flown into the first plane (verified "
                f"by DOP853 per segment on six states: largest jumps {s['spatial_max_position_jump_km']:.2g} km and "
                f"{s['spatial_max_velocity_jump_ms']:.2g} m/s, {s['spatial_correction_dv_ms']:.2g} m/s of "
                f"correction in all), and flown again a whole number of synodic months later into each other "
                "plane: the bicircular problem repeats every synodic month while the Moon's frame turns 29.1 deg "
                "further in inertial space, so each plane departs GEO in the month that brings it nearest its "
                "place and turns the few degrees of RAAN left after arrival (Eq. 11). Against the same "
                f"satellite's planar transfer and its {s['planar_plane_change_dv_ms']:.0f} m/s plane change "
                f"the spatial arrival saves {s['arrival_saving_ms']:.0f} m/s of delta-V. Assumptions: the Sun and "
                "GEO in the Earth-Moon plane (Eq. 3); the satellites wait in GEO for their month."
            )
            doc.figure(
                f"lps-arrival-dv-{r.scenario}",
                f"Delta-V to reach each plane: planar + Eq. 11 against the spatial arrival ({r.scenario})",
                figures.lps_arrival_dv(s, r.sections["planes"]),
                caption="The same satellite at the closed design's wet mass and radius. The spatial transfer "
                "arrives in the first plane; the other planes fly it a whole number of synodic months later "
                "and turn the RAAN left after arrival.",
            )
            doc.table(
                f"lps-planes-{r.scenario}",
                "LPS arrival in each Walker plane",
                r.sections["planes"],
                shown_columns=list(PLANE_LABELS),
                labels=PLANE_LABELS,
            )
        if r.kind == "lps" and r.sections.get("candidates"):
            rows = r.sections["candidates"]
            doc.text(
                f"The candidates around `{r.scenario}`'s closed design: at each orbit radius of its design "
                "search, the fewest satellites (then the least transmit power) with 4 usable everywhere, "
                f"each satellite at the sized {r.summary['sized_m0_kg']:g} kg. Cost is the satellites' hardware "
                "plus their launches. A planar arrival reaches the Moon's orbital plane and turns to its plane "
                "after arrival by Edelbaum's Eq. 11"
                + (
                    "; the closed design is shown with both arrivals, the spatial one flying into each plane"
                    if r.sections.get("planes")
                    else ""
                )
                + ". Only the closed design's transfers are flown and verified, so propellant and lifetime are "
                "given for its rows alone."
            )
            doc.figure(
                f"lps-cost-by-radius-{r.scenario}",
                f"LPS constellation cost against orbit radius ({r.scenario})",
                figures.lps_cost_by_radius(rows, r.summary["radius_km"]),
                caption="The fewest-satellite pattern at each radius and its transmit power; the ring marks "
                "the design the chain closed on.",
            )
            doc.table(
                f"lps-candidates-{r.scenario}",
                "LPS candidate designs by orbit radius",
                rows,
                note="Not shown: each candidate's satellite count, usable satellites, mass and transfer.",
                shown_columns=list(CANDIDATE_LABELS),
                labels=CANDIDATE_LABELS,
            )
    doc.table("seed002-table2", "Table 2: thruster performance, efficiency by Eq. 1", _table2(cat))
    doc.table(
        "seed002-efficiency", "ECRA efficiency decomposition (Eq. 2) and the ECR resonance field", _efficiency_rows()
    )
    doc.table("seed002-table4", "Table 4: LPS CubeSat mass and hardware cost", _seed002_table4(cat))
    doc.table("seed002-table5", "Table 5: very small launch vehicles", _table5(cat))
