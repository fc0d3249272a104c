"""Sizing study: vehicle and constant-thrust flight chosen together by a MINLP (issue 4, first part).

The scenario's ``[choices]`` list the allowed form factors, storage technologies and
propellants (empty = the vehicle's own); the MINLP (:mod:`formulations.vehicle_sizing`) is
solved by MindtPy outer approximation (HiGHS masters, IPOPT subproblems).
:func:`enumerate_designs` solves the NLP of every discrete combination: the certificate
and the benchmark reference.
"""

from __future__ import annotations

import itertools
import time

import numpy as np
import pyomo.environ as pyo

from formulations import vehicle_sizing as vs
from formulations.core import constants as K
from formulations.core.eclipse import eclipse_duration
from formulations.core.orbits import circular_velocity, period
from sizing.catalog import Catalog
from sizing.errors import InputError, InputIssue
from sizing.results import StudyResult
from sizing.scenario import Scenario
from sizing.solvers import solve_minlp, solve_nlp
from sizing.vehicle import assemble


def config(scn: Scenario, cat: Catalog) -> vs.SizingConfig:
    """The MINLP's numbers from the scenario and catalog."""
    ch = scn.choices
    if scn.strategy.kind != "constant":
        raise InputError([InputIssue(str(scn.path), None, "strategy.kind",
                                     "expected 'constant': the sizing MINLP covers the constant-thrust spiral so far")])
    base = assemble(scn, cat)
    ffs = ch.form_factors or (scn.vehicle.form_factor,)
    sts = ch.storages or (scn.vehicle.storage,)
    prs = ch.propellants or (scn.vehicle.propellant,)
    waiver = scn.vehicle.mass_limit == "waiver"
    form = tuple(vs.FormFactorOption(f, cat.form_factors[f].volume_usable_U,
                                     cat.form_factors[f].mass_max_waiver_kg if waiver else cat.form_factors[f].mass_max_kg)
                 for f in ffs)

    def fade(e):
        return (e.deg_A_J, e.deg_B_per_cycle, e.deg_C_J or 0.0) if e.degrades and scn.vehicle.battery_fade else None
    storages = tuple(vs.StorageOption(s, cat.energy_storage[s].mass_kg, cat.energy_storage[s].volume_U,
                                      cat.energy_storage[s].energy_J, cat.energy_storage[s].max_dod,
                                      fade(cat.energy_storage[s])) for s in sts)
    props = []
    for p in prs:
        veh = assemble(scn, cat, propellant=p)   # raises InputError for a pair without data
        props.append(vs.PropellantOption(p, veh.performance.isp_s, veh.performance.delta_kg_per_J,
                                         veh.propellant.volume_U_per_kg))
    r0 = K.R_EARTH + scn.orbit.altitude_km * 1e3
    rf = scn.orbit.target_radius_km * 1e3
    beta = 0.0 if scn.orbit.eclipse == "worst-case" else np.radians(scn.orbit.beta_deg)
    p_lo, p_hi = base.thruster.power_range_W
    bus = base.bus_cell
    return vs.SizingConfig(
        form_factors=form, storages=storages, propellants=tuple(props),
        base_mass_kg=base.base_mass_kg, base_volume_U=base.base_volume_U,
        bus_battery_J=base.bus_battery_J, bus_fade=fade(bus) if bus is not None else None,
        dv=float(circular_velocity(r0) - circular_velocity(rf)),
        period0_s=float(period(r0)), t_e0_s=float(eclipse_duration(r0, beta)),
        p_solar=scn.power.solar_W, p_bus=scn.power.bus_W, p_min=p_lo, p_max=p_hi,
        n_max=ch.n_storage_max, objective=scn.objective.kind)


def _model(cfg: vs.SizingConfig, fixed=None):
    m = pyo.ConcreteModel()
    m.sizing = pyo.Block()
    vs.build(m.sizing, cfg, fixed)
    return m


def enumerate_designs(cfg: vs.SizingConfig) -> list[dict]:
    """Solve the NLP of every discrete combination; one row each (status, design)."""
    rows = []
    for f, s, k in itertools.product(cfg.form_factors, cfg.storages, cfg.propellants):
        for n in range(cfg.n_max + 1):
            fixed = {"form_factor": f.name, "storage": s.name, "propellant": k.name, "n": n}
            m = _model(cfg, fixed)
            res = solve_nlp(m, name="sizing-enum", max_iter=500, options={"print_level": 0})
            row = {**fixed, "status": res.status}
            if res.status in ("optimal", "feasible"):
                row.update(vs.design(m.sizing))
            rows.append(row)
    return rows


def solve(scn: Scenario, cat: Catalog, **_) -> StudyResult:
    t0 = time.perf_counter()
    cfg = config(scn, cat)
    m = _model(cfg)
    # the burn-time and fade terms are nonconvex: MindtPy's heuristic_nonconvex relaxes the OA
    # cuts that would otherwise cut off feasible designs (plain OA reports this model infeasible)
    res = solve_minlp(m, name=scn.name, time_limit_s=scn.solver.time_limit_s, heuristic_nonconvex=True)
    solver = {"strategy": "MindtPy OA (HiGHS + IPOPT)", "iterations": res.iterations, "wall_s": res.wall_s,
              "log": res.log_path}
    if res.status not in ("optimal", "feasible"):
        return StudyResult(scn.name, "sizing", "infeasible" if res.status == "infeasible" else "error",
                           sections={"solver": solver}, message=f"MindtPy: {res.status} ({res.termination})")
    d = vs.design(m.sizing)
    # check the design on its own NLP: heuristic_nonconvex works with slacks, so its answer
    # may violate the model (seen on the 3U catalog, where no combination is feasible)
    fixed = {"form_factor": d["form_factor"], "storage": d["storage"], "propellant": d["propellant"],
             "n": d["n_storage_units"]}
    check = _model(cfg, fixed)
    chk = solve_nlp(check, name=f"{scn.name}-check", options={"print_level": 0})
    solver["check_nlp"] = chk.status
    if chk.status != "optimal":
        return StudyResult(scn.name, "sizing", "error", sections={"solver": solver},
                           message=(f"MindtPy returned {fixed} but its NLP is {chk.status}: OA is a heuristic on this "
                                    "nonconvex model (issue 4 in progress); enumerate_designs gives the certain answer"))
    d = vs.design(check.sizing)
    unit = {"min_time": "yr", "min_propellant": "kg"}[cfg.objective]
    summary = {"objective": {"name": cfg.objective, "value": d["objective"], "unit": unit},
               "escape_days": d["escape_days"], "propellant_kg": d["propellant_kg"], "power_W": d["power_W"]}
    design = {"form_factor": d["form_factor"], "storage": d["storage"], "n_storage_units": d["n_storage_units"],
              "propellant": d["propellant"], "strategy": "constant", "thruster": scn.vehicle.thruster}
    budgets = {"mass_kg": {"used": d["mass_kg"], "limit": d["mass_limit_kg"], "margin": d["mass_limit_kg"] - d["mass_kg"]},
               "volume_U": {"used": d["volume_U"], "limit": d["volume_limit_U"],
                            "margin": d["volume_limit_U"] - d["volume_U"]},
               "power_W": {"used": d["power_W"] + cfg.p_bus,
                           "limit": cfg.p_solar * (cfg.period0_s - cfg.t_e0_s) / cfg.period0_s,
                           "margin": cfg.p_solar * (cfg.period0_s - cfg.t_e0_s) / cfg.period0_s
                           - d["power_W"] - cfg.p_bus}}
    # OA is a heuristic on this nonconvex model and is not yet certified against
    # enumerate_designs (issue 4 in progress): report the design as feasible, not optimal
    return StudyResult(scn.name, "sizing", "feasible", summary,
                       sections={"design": design, "budgets": budgets, "solver": solver},
                       wall_s=time.perf_counter() - t0, artifacts={"config": cfg})
