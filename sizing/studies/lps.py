"""Lunar Positioning System (seed 002 Secs 2.3, 4): Walker coverage with the link budget,
plane-change and station-keeping fuel, lifetime, and mass, cost and launch budgets.

Coverage counts satellites above the elevation mask over a lunar-surface grid through one
orbital period (the Moon turning underneath); *usable* satellites are those whose signal
also closes the link budget at the point (slant range within the link's reach), which the
paper does not check. Fuel uses the rocket equation on the actual mass at each step,
starting from the mass on arrival in lunar orbit (the transfer's mass ratio comes from the
scenario until the lunar-transfer block supplies it).
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np

from formulations.core import constants as K
from formulations.core.link import dbw, max_distance
from formulations.core.maneuvers import lifetime_budget, stage_payload
from formulations.core.propulsion import rocket_dv
from formulations.core.walker import Walker, surface_grid, visibility_by_reach
from sizing.catalog import Catalog
from sizing.errors import InputError, InputIssue
from sizing.results import Binding, StudyResult
from sizing.scenario import Scenario
from sizing.studies import lps_chain
from sizing.studies.upstream import other_result
from sizing.vehicle import propellant_margins


def link_reach(c, tx_power_W: float | None = None) -> float:
    """Longest slant range at which the link closes with its margin, m (seed 002 Sec 2.3)."""
    p = c.tx_power_W if tx_power_W is None else tx_power_W
    f = c.frequency_MHz * 1e6
    return float(max_distance(float(dbw(p)), c.tx_gain_dB, c.rx_gain_dB, c.rx_threshold_dBW, c.link_margin_dB, f))


def launches_for(mass_kg: float, per_launch_kg: float) -> int | None:
    """Launches that carry ``mass_kg`` at ``per_launch_kg`` each (None when one carries
    nothing). A sized design sits exactly on a capacity multiple, which rounding must not
    push to one launch more."""
    return math.ceil(mass_kg / per_launch_kg - 1e-9) if per_launch_kg > 0 else None


def _walker_and_times(c):
    w = Walker(c.inclination_deg, c.satellites, c.planes, c.phasing, c.radius_km * 1e3)
    return w, np.linspace(0.0, w.period, c.time_steps, endpoint=False)


def coverage(c, lat, lon) -> dict:
    """Visible and usable satellite counts for the scenario's constellation."""
    w, t = _walker_and_times(c)
    d_max = link_reach(c)
    vis, use = visibility_by_reach(w, lat, lon, t, c.min_elev_deg, [None, d_max])
    return {"walker": w, "t": t, "visible": vis, "usable": use, "link_max_distance_m": d_max}


def design_search(c, coarse_deg: float = 15.0, coarse_steps: int = 16) -> dict:
    """Fewest satellites (then least transmit power, then lowest orbit) whose Walker pattern
    gives at least 4 usable satellites at every point and time.

    Enumerates i:T/P/F over the scenario's inclinations, radii and transmit powers in
    order of T, on a coarse grid first; a coarse pass is checked again on the scenario's
    grid before it is accepted. The first satellite count with a verified pattern ends the
    search. Returns the winner (or None) and how many patterns were evaluated.
    """
    import dataclasses

    t0 = time.perf_counter()
    lat_c, lon_c = surface_grid(coarse_deg)
    lat_f, lon_f = surface_grid(c.grid_deg)
    tried = 0
    for T in range(4, c.search_max_satellites + 1):
        found = []
        for P in [p for p in range(1, min(c.search_max_planes, T) + 1) if T % p == 0]:
            for F in range(P):
                powers = sorted(c.search_powers_W)
                for radius in sorted(c.search_radii_km):
                    for inc in c.search_inclinations_deg:
                        geo = dataclasses.replace(
                            c,
                            inclination_deg=inc,
                            satellites=T,
                            planes=P,
                            phasing=F,
                            radius_km=radius,
                            time_steps=coarse_steps,
                        )
                        # the geometry once, every transmit power's link reach on it
                        w, t = _walker_and_times(geo)
                        reach = [link_reach(geo, power) for power in powers]
                        usable = visibility_by_reach(w, lat_c, lon_c, t, geo.min_elev_deg, reach)
                        tried += len(powers)
                        found += [
                            dataclasses.replace(geo, tx_power_W=power)
                            for power, u in zip(powers, usable)
                            if u.min() >= 4
                        ]
        for cand in sorted(found, key=lambda x: (x.tx_power_W, x.radius_km)):
            fine = dataclasses.replace(cand, time_steps=c.time_steps)
            cov = coverage(fine, lat_f, lon_f)
            if cov["usable"].min() >= 4:
                return {
                    "design": fine,
                    "tried": tried,
                    "min_usable": int(cov["usable"].min()),
                    "mean_usable": float(cov["usable"].mean()),
                    "search_s": time.perf_counter() - t0,
                }
    return {"design": None, "tried": tried, "search_s": time.perf_counter() - t0}


def searches_by_radius(c) -> dict[float, dict]:
    """:func:`design_search` at each radius of the scenario alone, by radius; each design
    keeps the scenario's searched radii."""
    out = {}
    for r in sorted(c.search_radii_km):
        found = design_search(dataclasses.replace(c, search_radii_km=(r,)))
        if found["design"] is not None:
            found["design"] = dataclasses.replace(found["design"], search_radii_km=c.search_radii_km)
        out[r] = found
    return out


def best_of(by_radius: dict[float, dict]) -> dict:
    """What :func:`design_search` over every radius finds, from its searches at each radius
    alone: the fewest satellites, then the least power, then the lowest orbit, as its own
    order has it; ``tried`` and ``search_s`` are those of all the searches together."""
    done = list(by_radius.values())
    total = {"tried": sum(f["tried"] for f in done), "search_s": sum(f["search_s"] for f in done)}
    found = [f for f in done if f["design"] is not None]
    if not found:
        return {"design": None, **total}
    best = min(found, key=lambda f: (f["design"].satellites, f["design"].tx_power_W, f["design"].radius_km))
    return {**best, **total}


def radius_candidates(c, cat: Catalog, mg, flown: dict | None = None, by_radius: dict | None = None) -> list[dict]:
    """The design at each radius of the search: :func:`design_search` at that radius alone
    (fewest satellites, then least power; ``by_radius`` when already searched,
    :func:`searches_by_radius`), with the launches and cost of a constellation of
    ``c.m0_kg`` satellites and the plane change a planar arrival leaves there (Eq. 11).

    ``flown`` (``radius_km``, ``transfer``, ``transfer_mf_m0``, ``lifetime_years``,
    ``plane_change_dv_kms`` and, for a spatial arrival, ``planar``: the same figures of the
    planar transfer with Eq. 11's plane change) is the chain's closed design: its row (two,
    planar and spatial, for a spatial arrival) carries the verified transfers' figures; the
    other radii have no transfer flown, so no propellant or lifetime is claimed for them.
    """
    offer = lps_chain.launch_offer(c, cat)
    by_radius = searches_by_radius(c) if by_radius is None else by_radius
    rows = []
    for radius in sorted(c.search_radii_km):
        found = by_radius[radius]
        d = found["design"]
        row = {"radius_km": radius, "walker": None, "satellites": None}
        if d is not None:
            _, dv_pc, _ = lps_chain.maneuver_dv(d, mg)
            launches = launches_for(d.satellites * c.m0_kg, offer["per_launch_kg"])
            hardware = d.satellites * d.sat_cost_kusd / 1e3
            launch_cost = launches * offer["price_kusd"] / 1e3
            row.update(
                {
                    "walker": f"{d.inclination_deg:g}:{d.satellites}/{d.planes}/{d.phasing}",
                    "satellites": d.satellites,
                    "tx_power_W": d.tx_power_W,
                    "min_usable": found["min_usable"],
                    "constellation_mass_kg": d.satellites * c.m0_kg,
                    "launches": launches,
                    "hardware_cost_musd": hardware,
                    "launch_cost_musd": launch_cost,
                    "total_cost_musd": hardware + launch_cost,
                    "plane_change_dv_kms": dv_pc / 1e3,
                }
            )
        here = flown is not None and flown["radius_km"] == radius
        row["arrival"] = "planar + Eq. 11"
        row["transfer"] = "none flown"
        row["transfer_mf_m0"] = row["lifetime_years"] = None
        if here and flown.get("planar") is not None:  # the closed design's planar transfer, flown too
            row.update(flown["planar"])
        elif here:
            row.update({k: flown[k] for k in ("transfer", "transfer_mf_m0", "lifetime_years")})
        rows.append(row)
        if here and flown.get("planar") is not None:
            rows.append(
                {
                    **row,
                    "arrival": "spatial, into each plane",
                    **{k: flown[k] for k in ("transfer", "transfer_mf_m0", "lifetime_years", "plane_change_dv_kms")},
                }
            )
    return rows


def _no_pattern(scn: Scenario, c, searched: dict, wall_s: float) -> StudyResult:
    """A chain whose design search found no pattern: infeasible by coverage."""
    b = Binding(
        "coverage: a Walker pattern with 4 usable satellites everywhere",
        4.0,
        0.0,
        "satellites",
        f"no pattern of the search up to {c.search_max_satellites} satellites and {c.search_max_planes} planes",
    )
    return StudyResult(
        scn.name,
        "lps",
        "infeasible",
        {"search_patterns_tried": searched["tried"], "search_s": searched["search_s"], "search_walker": None},
        binding=[b],
        message=f"design search: {b.describe()}",
        wall_s=wall_s,
    )


def solve(scn: Scenario, cat: Catalog, *, upstream=None, progress=lambda s: None, log_dir=None, **_) -> StudyResult:
    t0 = time.perf_counter()
    c = scn.constellation
    chained = searched = by_radius = None
    if c.size_satellite:
        if c.search:
            # the chain flies the design search's pattern, radius and transmit power; searched
            # at each radius alone, which the candidates show too
            by_radius = searches_by_radius(c)
            searched = best_of(by_radius)
            if searched["design"] is None:
                return _no_pattern(scn, c, searched, time.perf_counter() - t0)
            c = searched["design"]
            progress(
                f"  design search: {c.inclination_deg:g}:{c.satellites}/{c.planes}/{c.phasing} at "
                f"{c.radius_km:g} km with {c.tx_power_W:g} W ({searched['tried']} patterns, "
                f"{searched['search_s']:.0f} s)"
            )
        # the chain: satellite sizing -> transfer at the sized mass -> (repeat) -> this budget
        chained = lps_chain.run(
            dataclasses.replace(scn, constellation=c), cat, upstream=upstream, progress=progress, log_dir=log_dir
        )
        if chained["status"] == "error":
            return StudyResult(
                scn.name,
                "lps",
                "error",
                message=f"chain: {chained['message']}",
                sections={"chain": chained["passes"]},
                artifacts={"chain_transfers": chained.get("derived", [])},
            )
        if chained["status"] == "infeasible":
            b = chained["binding"]
            return StudyResult(
                scn.name,
                "lps",
                "infeasible",
                {"chain_passes": len(chained["passes"])},
                binding=[b],
                message=f"satellite sizing: {b.describe()}",
                sections={"chain": chained["passes"]},
                wall_s=time.perf_counter() - t0,
            )
        transfer = chained["transfer"]
        # the transfer was solved at the sized wet mass (or within M0_TOL_KG of it, when
        # the chain converged): its m0 is the one the budget flies
        c = dataclasses.replace(c, m0_kg=transfer.summary["m0_kg"])
    else:
        transfer = (
            other_result(
                scn,
                cat,
                c.transfer_scenario,
                key="constellation.transfer_scenario",
                kind="lunar",
                upstream=upstream,
                progress=progress,
            )
            if c.transfer_scenario
            else None
        )
    if transfer is not None and transfer.status not in ("optimal", "feasible"):
        return StudyResult(
            scn.name,
            "lps",
            "error",
            message=f"lunar transfer {c.transfer_scenario}: {transfer.status}: {transfer.message}",
        )
    arrival = chained["arrival"] if chained is not None else None
    mf_m0 = (
        arrival["mf_m0"]
        if arrival is not None
        else transfer.summary["mf_m0"]
        if transfer is not None
        else c.transfer_mf_m0
    )
    if transfer is not None and abs(transfer.summary["m0_kg"] - c.m0_kg) > 1e-9:
        raise InputError(
            [
                InputIssue(
                    str(scn.path),
                    None,
                    "constellation.m0_kg",
                    f"expected the transfer scenario's m0 {transfer.summary['m0_kg']:g} kg, got {c.m0_kg:g} kg",
                )
            ]
        )
    lat, lon = surface_grid(c.grid_deg)
    cov = coverage(c, lat, lon)
    vis, use = cov["visible"], cov["usable"]
    poles = np.abs(lat) == 90.0
    k_worst = int(np.argmin(vis.min(axis=0)))
    # ------------------------------------------------------------------ fuel and lifetime
    perf = cat.performance(scn.vehicle.thruster, scn.vehicle.propellant)
    v_exh = K.G0 * perf.isp_s
    mg = propellant_margins(scn, cat)
    v0, dv_pc, dv_sk = lps_chain.maneuver_dv(c, mg)
    if arrival is not None:  # each plane reached by the spatial transfer: what is left to turn
        dv_pc = arrival["dv_plane_ms"]
    loaded = c.m0_kg - c.dry_mass_kg

    def arrived(mf: float, dv_plane: float) -> tuple[float, float, dict]:
        """Mass and usable propellant on arrival after a transfer of ``mf`` and the lifetime
        budget after ``dv_plane`` of plane change (the residuals, a share of the load, are
        never burned)."""
        m, prop = c.m0_kg * mf, mg.usable(loaded) - c.m0_kg * (1 - mf)
        return m, prop, lifetime_budget(m, prop, dv_plane, dv_sk, v_exh)

    m_arrival, prop_arrival, life = arrived(mf_m0, dv_pc)
    # ------------------------------------------------------------------ satellite budgets
    rows = cat.vehicle(scn.vehicle.components)
    sat_mass = sum(r.mass_kg for r in rows)
    known_cost = sum(r.cost_kusd for r in rows if r.cost_kusd is not None)
    unpriced = [r.name for r in rows if r.cost_kusd is None]
    # ------------------------------------------------------------------ launch
    offer = lps_chain.launch_offer(c, cat)
    m_geo, per_launch, cheapest, launch_price = (
        offer[k] for k in ("m_geo_kg", "per_launch_kg", "vehicle", "price_kusd")
    )
    per_launch_eq12 = float(stage_payload(m_geo, c.dv0_kms * 1e3, c.kick_isp_s, c.kick_structure, 9.8))
    con_mass = c.satellites * c.m0_kg
    launches = launches_for(con_mass, per_launch)
    launches_eq12 = math.ceil(con_mass / per_launch_eq12) if per_launch_eq12 > 0 else None
    summary = {
        "walker": cov["walker"].label,
        "radius_km": c.radius_km,
        "min_elev_deg": c.min_elev_deg,
        "min_visible": int(vis.min()),
        "mean_visible": float(vis.mean()),
        "min_visible_pole": int(vis[:, poles].min()),
        "worst_point_lat_deg": float(lat[k_worst]),
        "worst_point_lon_deg": float(lon[k_worst]),
        "min_usable": int(use.min()),
        "mean_usable": float(use.mean()),
        "min_usable_pole": int(use[:, poles].min()),
        "fraction_time_4_usable": float(np.mean(use >= 4)),
        "link_max_distance_km": cov["link_max_distance_m"] / 1e3,
        "link_max_radius_km": (cov["link_max_distance_m"] + K.R_MOON) / 1e3,
        "v0_kms": v0 / 1e3,
        "plane_change_dv_kms": dv_pc / 1e3,
        "sk_dv_ms_per_year": dv_sk,
        "transfer_source": (
            f"{transfer.scenario}, into each plane (spatial)"
            if arrival is not None
            else transfer.scenario
            if transfer is not None
            else "constellation.transfer_mf_m0"
        ),
        "transfer_mf_m0": mf_m0,
        "m_arrival_kg": m_arrival,
        "prop_after_transfer_kg": prop_arrival,
        "plane_change_prop_kg": life["plane_change_prop_kg"],
        "prop_after_plane_change_kg": life["prop_after_plane_change_kg"],
        "sk_prop_kg_per_year": life["sk_prop_kg_per_year"],
        "lifetime_years": life["lifetime_years"],
        "sat_dry_mass_kg": sat_mass,
        "sat_known_cost_kusd": known_cost,
        "sat_unpriced_items": len(unpriced),
        "mass_per_launch_kg": per_launch,
        "mass_per_launch_eq12_as_printed_kg": per_launch_eq12,
        "constellation_mass_kg": con_mass,
        "launches": launches,
        "launches_eq12_as_printed": launches_eq12,
        "launch_vehicle": cheapest.name if cheapest else None,
        "launch_cost_musd": launches * launch_price / 1e3 if launches is not None else None,
        "launch_cost_musd_eq12_as_printed": launches_eq12 * launch_price / 1e3 if launches_eq12 is not None else None,
        "constellation_cost_musd": c.satellites * c.sat_cost_kusd / 1e3,
    }
    sections = {}
    if chained is not None:
        d = chained["design"]
        summary.update(
            {
                "sized_m0_kg": d["m0_kg"],
                "sized_propellant_kg": d["propellant_kg"],
                "sized_launches": d["launches"],
                "sized_lifetime_years": d["lifetime_years"],
                "sizing_objective": scn.constellation.sizing_objective,
                "life_min_years": scn.constellation.life_min_years,
                "wet_mass_limit_kg": scn.constellation.m0_kg,
                "chain_passes": len(chained["passes"]),
                "chain_converged": chained["converged"],
                "transfer_dv_ms": float(rocket_dv(1.0, mf_m0, v_exh)),
                "arrival": scn.constellation.arrival,
            }
        )
        sections["chain"] = chained["passes"]
        if arrival is not None:
            sections["planes"] = arrival["planes"]
            summary.update(
                {
                    "arrival_saving_ms": arrival["saving_ms"],
                    "planar_transfer_mf_m0": arrival["planar"]["mf_m0"],
                    "planar_plane_change_dv_ms": arrival["planar"]["plane_change_dv_ms"],
                    "spatial_transfer_days": arrival["spatial"]["transfer_days"],
                    "spatial_max_position_jump_km": arrival["verification"]["max_position_jump_km"],
                    "spatial_max_velocity_jump_ms": arrival["verification"]["max_velocity_jump_ms"],
                    "spatial_correction_dv_ms": arrival["verification"]["correction_dv_ms"],
                    "spatial_split_change": arrival["verification"]["mf_m0_change_last_refinement"],
                    "spatial_transfer_file": arrival["path"],
                }
            )
        if scn.constellation.search:
            flown = {k: summary[k] for k in ("radius_km", "transfer_mf_m0", "lifetime_years", "plane_change_dv_kms")}
            flown["transfer"] = summary["transfer_source"]
            if arrival is not None:  # the same satellite's planar transfer, turned by Eq. 11
                pl = arrival["planar"]
                _, dv_planar, _ = lps_chain.maneuver_dv(c, mg)
                flown["planar"] = {
                    "transfer": transfer.scenario,
                    "transfer_mf_m0": pl["mf_m0"],
                    "plane_change_dv_kms": dv_planar / 1e3,
                    "lifetime_years": arrived(pl["mf_m0"], dv_planar)[2]["lifetime_years"],
                }
            sections["candidates"] = radius_candidates(c, cat, mg, flown, by_radius)
    binding, words = [], []
    if chained is not None and not chained["converged"]:
        words.append(f"chain: {chained['message']}")
    if vis.min() < 4:  # the requirement: 4 satellites from any point at any time (Sec 4.1)
        where = f"lat {lat[k_worst]:g} deg, lon {lon[k_worst]:g} deg"
        binding.append(
            Binding(
                "coverage: satellites needed in view everywhere",
                4.0,
                float(vis.min()),
                "satellites",
                f"only {int(vis.min())} at {where}",
            )
        )
        words.append(f"coverage: {int(vis.min())} satellites in view at worst ({where}) against the 4 required")
    if per_launch < c.m0_kg:  # the third stage spends (nearly) all it lifts on the departure impulse
        binding.append(Binding("payload one launch delivers to the departure (Eq. 12)", c.m0_kg, per_launch, "kg"))
        words.append(binding[-1].describe())
    if life["prop_after_plane_change_kg"] < 0:
        binding.append(Binding("propellant for the plane change", life["plane_change_prop_kg"], prop_arrival, "kg"))
        words.append(binding[-1].describe())
    if c.search:
        found = searched if searched is not None else design_search(c)
        d = found["design"]
        summary["search_patterns_tried"] = found["tried"]
        summary["search_s"] = found["search_s"]
        if d is not None:
            summary.update(
                {
                    "search_walker": f"{d.inclination_deg:g}:{d.satellites}/{d.planes}/{d.phasing}",
                    "search_radius_km": d.radius_km,
                    "search_tx_power_W": d.tx_power_W,
                    "search_min_usable": found["min_usable"],
                    "search_mean_usable": found["mean_usable"],
                    "search_constellation_mass_kg": d.satellites * d.m0_kg,
                    "search_constellation_cost_musd": d.satellites * d.sat_cost_kusd / 1e3,
                }
            )
            # The study's answer is the searched design; the starting pattern's shortfall stays noted.
            words = [
                f"search: {summary['search_walker']} at {d.radius_km:g} km with {d.tx_power_W:g} W gives "
                f"{found['min_usable']} usable satellites everywhere"
            ] + [f"starting pattern: {w}" for w in words]
            binding = []
        else:
            summary["search_walker"] = None
            words.append(f"search: no pattern up to {c.search_max_satellites} satellites gives 4 usable everywhere")
    return StudyResult(
        scn.name,
        "lps",
        "infeasible" if binding else "optimal",
        summary,
        binding=binding,
        message="; ".join(words),
        wall_s=time.perf_counter() - t0,
        sections=sections,
        artifacts={
            "coverage": cov,
            "lat": lat,
            "lon": lon,
            **({"transfer": transfer, "chain_transfers": chained["derived"]} if chained is not None else {}),
            **({"spatial_to_store": arrival["to_store"]} if arrival is not None and arrival["to_store"] else {}),
        },
    )
