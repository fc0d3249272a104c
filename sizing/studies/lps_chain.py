"""The Lunar Positioning System as one chain: satellite sizing (a MINLP) -> the
lunar transfer at the sized wet mass -> the constellation's fuel, lifetime and budgets.

The coupling quantities pass one way per pass: the sizing takes the transfer's delta-V
(``c ln(m_0/m_f)``) and gives the wet mass ``m0``; the transfer is solved at that ``m0``
(continued in mass from the last transfer solved) and gives the mass ratio the budget
starts from. A heavier satellite spirals longer on the same 1 mN, so the delta-V grows
with ``m0``: the sizing is repeated on the new delta-V until ``m0`` stops changing
(``chain_passes`` at most). The first pass takes the delta-V of ``transfer_scenario``'s own
optimum.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pyomo.environ as pyo

from formulations import constellation_budget as cb
from formulations.core import constants as K
from formulations.core import pbrfbp as P
from formulations.core import plane_phasing
from formulations.core.maneuvers import edelbaum_plane_change, lifetime_from_wet_mass, stage_payload_exact
from formulations.core.orbits import circular_velocity
from formulations.core.propulsion import rocket_dv
from sizing.catalog import Catalog
from sizing.errors import InputError, InputIssue
from sizing.results import Binding, StudyResult
from sizing.scenario import Scenario
from sizing.solvers import solve_minlp
from sizing.studies.upstream import other_result, other_scenario
from sizing.vehicle import PropellantMargins, propellant_margins

M0_TOL_KG = 1e-4
"""Wet masses closer than this are the same design: the chain has converged."""

TRANSFER_MASS_DECIMALS = 4
"""A transfer at a sized mass is solved at the mass rounded to this many decimals of a kg
(within M0_TOL_KG / 2 of the design, a few ppm of its delta-V), so that the same chain
asks for the same problem on every machine and finds its stored transfer
(``sizing solve lps-chain --store-transfer``), however the sizing's last digits fall."""


def launch_offer(c, cat: Catalog) -> dict:
    """Mass one launch injects into lunar transfer (third stage on the GEO payload, Eq. 12
    with the structure on the stage's initial mass) and the cheapest launcher that carries
    ``launch_leo_kg`` (its price, k$)."""
    m_geo = c.geo_leo_ratio * c.launch_leo_kg
    per_launch = float(stage_payload_exact(m_geo, c.dv0_kms * 1e3, c.kick_isp_s, c.kick_structure, K.G0))
    vehicles = [v for v in cat.launch_vehicles.values() if v.leo_capacity_kg >= c.launch_leo_kg]
    cheapest = min(vehicles, key=lambda v: v.leo_capacity_kg * v.price_kusd_per_kg) if vehicles else None
    price = cheapest.leo_capacity_kg * cheapest.price_kusd_per_kg if cheapest else float("nan")
    return {"m_geo_kg": m_geo, "per_launch_kg": per_launch, "vehicle": cheapest, "price_kusd": price}


def maneuver_dv(c, mg: PropellantMargins | None = None) -> tuple[float, float, float]:
    """Circular speed of the orbit, plane change (Eq. 11, Edelbaum) and yearly
    station-keeping delta-V there, m/s; the two delta-Vs with the margins ``mg``."""
    mg = mg or PropellantMargins()
    v0 = float(circular_velocity(c.radius_km * 1e3, K.MU_MOON))
    return (
        v0,
        mg.dv_load(float(edelbaum_plane_change(v0, np.radians(c.plane_change_deg)))),
        mg.dv_load(float(edelbaum_plane_change(v0, np.radians(c.drift_deg_per_year)))),
    )


def budget_config(scn: Scenario, cat: Catalog, dv_transfer_ms: float) -> cb.BudgetConfig:
    """The sizing block's inputs from the scenario and catalog, for a transfer of this delta-V."""
    c = scn.constellation
    perf = cat.performance(scn.vehicle.thruster, scn.vehicle.propellant)
    offer = launch_offer(c, cat)
    mg = propellant_margins(scn, cat)
    _, dv_pc, dv_sk = maneuver_dv(c, mg)
    return cb.BudgetConfig(
        satellites=c.satellites,
        m_dry_kg=c.dry_mass_kg,
        m_wet_max_kg=c.m0_kg,
        mass_per_launch_kg=offer["per_launch_kg"],
        launch_price_kusd=offer["price_kusd"],
        sat_cost_kusd=c.sat_cost_kusd,
        c_ms=K.G0 * perf.isp_s,
        dv_transfer_ms=mg.dv_load(dv_transfer_ms) if dv_transfer_ms > 0 else 0.0,
        dv_plane_ms=dv_pc,
        dv_sk_ms_per_year=dv_sk,
        life_min_years=c.life_min_years,
        launches_max=c.launches_max,
        objective=c.sizing_objective,
    )


def size(cfg: cb.BudgetConfig, *, name: str, log_dir=None, time_limit_s: float = 120.0) -> dict:
    """Solve the sizing MINLP. An infeasible catalog is an answer: the longest life the
    heaviest satellite the launches allow can reach, against the one required."""
    m0_cap = min(cfg.m_wet_max_kg, cfg.launches_max * cfg.mass_per_launch_kg / cfg.satellites)
    life_cap = float(
        lifetime_from_wet_mass(
            m0_cap, cfg.m_dry_kg, cfg.dv_transfer_ms, cfg.dv_plane_ms, cfg.dv_sk_ms_per_year, cfg.c_ms
        )
    )
    if life_cap < cfg.life_min_years:
        limit = "wet-mass limit" if m0_cap == cfg.m_wet_max_kg else f"{cfg.launches_max} launches"
        return {
            "status": "infeasible",
            "m0_cap_kg": m0_cap,
            "binding": Binding(
                f"lifetime (m0 <= {m0_cap:.3f} kg by the {limit})",
                cfg.life_min_years,
                life_cap,
                "yr",
                f"{life_cap:.2f} yr at most against {cfg.life_min_years:g} yr required",
            ),
        }
    m = pyo.ConcreteModel()
    m.size = pyo.Block()
    cb.build(m.size, cfg)
    cb.initialize(m.size)
    res = solve_minlp(m, name=name, log_dir=log_dir, time_limit_s=time_limit_s)
    if not res.ok:
        return {"status": "error", "message": f"sizing MINLP {res.status} ({res.termination}); log {res.log_path}"}
    return {
        "status": res.status,
        "design": cb.solution(m.size),
        "solver": {"status": res.status, "iterations": res.iterations, "wall_s": res.wall_s},
    }


def derived_scenario(ref_scn: Scenario, m0_kg: float, continue_from: str, radius_km: float | None = None) -> Scenario:
    """``ref_scn``'s transfer at wet mass ``m0_kg`` (rounded, :data:`TRANSFER_MASS_DECIMALS`)
    and, when given and not its own, the lunar-orbit radius ``radius_km``, named
    ``REF@M.MMMMkg`` (``REF@M.MMMMkg@Rkm``), continued from ``continue_from``."""
    m0_kg = round(m0_kg, TRANSFER_MASS_DECIMALS)
    radius_km = ref_scn.transfer.r_target_km if radius_km is None else radius_km
    at = "" if radius_km == ref_scn.transfer.r_target_km else f"@{radius_km:g}km"
    return dataclasses.replace(
        ref_scn,
        name=f"{ref_scn.name}@{m0_kg:.{TRANSFER_MASS_DECIMALS}f}kg{at}",
        transfer=dataclasses.replace(ref_scn.transfer, m0_kg=m0_kg, r_target_km=radius_km, continue_from=continue_from),
    )


def _transfer_at(
    ref_scn: Scenario, m0_kg: float, radius_km: float, prev: StudyResult, cat: Catalog, progress
) -> tuple[StudyResult, Scenario]:
    """The transfer of ``ref_scn`` at wet mass ``m0_kg`` to the orbit of ``radius_km``
    (:func:`derived_scenario`), from the nearest stored transfer or continued from ``prev``'s
    optimum; with its scenario."""
    from sizing.studies import lunar

    derived = derived_scenario(ref_scn, m0_kg, prev.scenario, radius_km)
    progress(f"  transfer at {derived.transfer.m0_kg:.4f} kg to {radius_km:g} km, continued from {prev.scenario} ...")
    return lunar.solve(derived, cat, upstream={prev.scenario: prev}, progress=progress), derived


def _as_stored(transfer: StudyResult, root):
    """A transfer just solved (not stored) as :func:`sizing.studies.lunar.spatial.into_plane`
    starts from one stored, or None when it kept no solution."""
    from sizing import transfer_store

    a = transfer.artifacts
    if a.get("parent") is None or a.get("solution") is None:
        return None
    path = transfer_store.folder(root) / f"{transfer.scenario}.npz"
    coarse = (a.get("coarse") or {}).get("solution")
    return transfer_store.StoredTransfer(path, {}, a["parent"], a["solution"], {}, coarse)


def spatial_arrival(
    transfer: StudyResult, transfer_scn: Scenario, c, cat: Catalog, mg: PropellantMargins, progress
) -> dict:
    """Every Walker plane of ``c`` reached by one spatial transfer: the satellite of
    ``transfer`` (of scenario ``transfer_scn``, stored or just solved) flown into the first
    plane (RAAN 0 in the synodic frame at arrival,
    :func:`sizing.studies.lunar.spatial.into_plane`, verified), and the same transfer flown a
    whole number of synodic months later into each other plane
    (:func:`formulations.core.plane_phasing.plane_schedule`), which leaves each a few degrees of
    RAAN to turn after arrival (Eq. 11). Returns ``status``, ``mf_m0``, ``dv_plane_ms`` (the
    worst plane's, margined), ``planes`` (one row each), the side-by-side figures of
    ``into_plane`` and, on failure, ``message``."""
    from sizing.studies import lunar
    from sizing.studies.lunar import spatial

    inc = math.radians(c.inclination_deg)
    cfg = lunar.config(transfer_scn, cat)
    res = spatial.into_plane(cfg, cat.root, inc, 0.0, progress=progress, solved=_as_stored(transfer, cat.root))
    if res["status"] != "ok" or res["failures"]:
        why = res.get("message") or "; ".join(res["failures"])
        return {"status": "error", "message": f"spatial transfer into the first plane: {res['status']}: {why}"}
    end = spatial.final_state(res["sol"])
    sp = res["spatial"]
    where = res["path"].name if res.get("path") else "solved now (not stored)"
    planes = []
    for row in plane_phasing.plane_schedule(c.planes, c.plane_wait_months_max):
        planes.append(
            {
                "plane": row["plane"],
                "raan_place_deg": 360.0 * (row["plane"] - 1) / c.planes,
                "departure_month": row["month"],
                "wait_in_geo_days": row["wait_days"],
                "transfer": where,
                "transfer_mf_m0": sp["mf_m0"],
                "transfer_days": sp["transfer_days"],
                "raan_left_deg": math.degrees(row["raan_left_rad"]),
                "plane_change_left_ms": P.plane_change_left(end, inc, row["raan_left_rad"]),
            }
        )
    worst = max(p["plane_change_left_ms"] for p in planes)
    progress(
        f"  spatial arrival: m_f/m_0 {sp['mf_m0']:.6f} into {c.planes} planes, departing in synodic months "
        + ", ".join(f"{p['departure_month']}" for p in planes)
        + f"; plane change left at most {worst:.1f} m/s "
        f"(planar + Edelbaum: {res['planar']['plane_change_dv_ms']:.0f} m/s)"
    )
    return {
        "status": "ok",
        "mf_m0": sp["mf_m0"],
        "dv_plane_ms": mg.dv_load(worst),
        "planes": planes,
        "spatial": sp,
        "planar": res["planar"],
        "saving_ms": res["saving_ms"],
        "verification": res["verification"],
        "path": str(Path(res["path"]).relative_to(cat.root)) if res.get("path") else None,
        "to_store": res.get("to_store"),
    }


def dv_of(transfer: StudyResult, c_ms: float) -> float:
    """Delta-V of a solved transfer, m/s: ``c ln(m_0 / m_f)``."""
    return float(rocket_dv(1.0, transfer.summary["mf_m0"], c_ms))


def run(scn: Scenario, cat: Catalog, *, upstream=None, progress=lambda s: None, log_dir=None) -> dict:
    """Sizing -> transfer passes until the wet mass settles. Returns ``status``, the final
    ``design`` and ``transfer``, the ``passes`` (each: delta-V assumed, design, delta-V of the
    transfer at that mass), ``derived`` (the transfers solved at the sized masses, in order:
    ``sizing solve --store-transfer`` keeps the verified ones), ``arrival`` (with
    ``constellation.arrival = "spatial"``: :func:`spatial_arrival` of the last transfer, else
    None) and, when it fails or is infeasible, ``message`` / ``binding``.

    A spatial arrival is flown only from a transfer to the design's own orbit; before that the
    sizing takes the planar transfer and Edelbaum's whole plane change."""
    c = scn.constellation
    key = "constellation.transfer_scenario"
    if not c.transfer_scenario:
        raise InputError(
            [
                InputIssue(
                    str(scn.path),
                    None,
                    key,
                    "expected a lunar-transfer scenario: size_satellite needs a transfer to start from",
                )
            ]
        )
    ref_scn = other_scenario(scn, cat, c.transfer_scenario, key=key, kind="lunar")
    transfer = other_result(scn, cat, c.transfer_scenario, key=key, kind="lunar", upstream=upstream, progress=progress)
    transfer_scn = ref_scn
    passes: list[dict] = []
    derived: list[StudyResult] = []
    out = {"passes": passes, "derived": derived, "arrival": None}
    if transfer.status not in ("optimal", "feasible"):
        return {
            **out,
            "status": "error",
            "message": f"lunar transfer {c.transfer_scenario}: {transfer.status}: {transfer.message}",
        }
    cfg = budget_config(scn, cat, 0.0)
    mg = propellant_margins(scn, cat)
    dv, arrival = dv_of(transfer, cfg.c_ms), None
    design = None
    for k in range(1, c.chain_passes + 1):
        cfg = dataclasses.replace(cfg, dv_transfer_ms=mg.dv_load(dv))
        if arrival is not None:
            cfg = dataclasses.replace(cfg, dv_plane_ms=arrival["dv_plane_ms"])
        sized = size(cfg, name=f"{scn.name}-sizing-{k}", log_dir=log_dir)
        out.update(transfer=transfer, config=cfg, arrival=arrival)
        wants_arrival = c.arrival == "spatial" and arrival is None
        if sized["status"] == "infeasible" and wants_arrival:
            # the planar arrival's plane change leaves too little: try the spatial one on the
            # heaviest satellite the launches allow, then size again on what it leaves
            design = {"m0_kg": sized["m0_cap_kg"]}
            row = {"pass": k, "dv_assumed_ms": dv, "m0_kg": design["m0_kg"], "sizing": sized["binding"].describe()}
            progress(
                f"  chain pass {k}: infeasible with the planar arrival ({sized['binding'].describe()}); "
                f"the spatial arrival is flown at {design['m0_kg']:.4f} kg"
            )
        elif sized["status"] not in ("optimal", "feasible"):
            return {**sized, **out}
        else:
            design = sized["design"]
            row = {"pass": k, "dv_assumed_ms": dv, **design, "sizing_solver": sized["solver"]}
            progress(
                f"  chain pass {k}: transfer delta-V {dv:.1f} m/s -> m0 {design['m0_kg']:.4f} kg, "
                f"{design['launches']} launches, {design['lifetime_years']:.2f} yr"
            )
        same_orbit = transfer.summary["r_final_target_km"] == c.radius_km
        same_mass = abs(design["m0_kg"] - transfer.summary["m0_kg"]) <= M0_TOL_KG
        if same_orbit and same_mass and not wants_arrival:
            row["transfer"] = transfer.scenario
            passes.append(row)
            return {**out, "status": sized["status"], "design": design, "converged": True}
        if not (same_orbit and same_mass):
            transfer, transfer_scn = _transfer_at(ref_scn, design["m0_kg"], c.radius_km, transfer, cat, progress)
            derived.append(transfer)
            arrival = None
            if transfer.status not in ("optimal", "feasible"):
                passes.append(row)
                return {
                    **out,
                    "transfer": transfer,
                    "status": "error",
                    "message": f"transfer at {design['m0_kg']:.4f} kg: {transfer.status}: {transfer.message}",
                }
        mf = transfer.summary["mf_m0"]
        if c.arrival == "spatial":
            arrival = spatial_arrival(transfer, transfer_scn, c, cat, mg, progress)
            if arrival["status"] != "ok":
                passes.append(row)
                return {**out, "transfer": transfer, "status": "error", "message": arrival["message"]}
            mf = arrival["mf_m0"]
        dv = float(rocket_dv(1.0, mf, cfg.c_ms))
        dv_plane = arrival["dv_plane_ms"] if arrival is not None else cfg.dv_plane_ms
        life = lifetime_from_wet_mass(design["m0_kg"], cfg.m_dry_kg, dv, dv_plane, cfg.dv_sk_ms_per_year, cfg.c_ms)
        row.update(
            {
                "transfer": transfer.scenario + (" (spatial arrival)" if arrival is not None else ""),
                "dv_transfer_ms": dv,
                "transfer_mf_m0": mf,
                "transfer_days": arrival["spatial"]["transfer_days"] if arrival else transfer.summary["transfer_days"],
                "plane_change_dv_ms": dv_plane,
                "lifetime_with_transfer_years": float(life),
            }
        )
        passes.append(row)
    if "launches" not in design:  # the last pass was infeasible on the planar arrival
        return {**sized, **out}
    return {
        **out,
        "status": "feasible",
        "design": design,
        "transfer": transfer,
        "arrival": arrival,
        "converged": False,
        "message": f"the wet mass had not settled after {c.chain_passes} passes",
    }
