"""Sizing study: vehicle and constant-thrust flight chosen together by a MINLP.

The scenario's ``[choices]`` list the allowed form factors, storage technologies and
propellants (empty = the vehicle's own); the MINLP (:mod:`formulations.vehicle_sizing`),
convex in its continuous variables, is solved by MindtPy outer approximation (HiGHS
masters, IPOPT subproblems), which makes its answer the global optimum of the model.
Then:

* the design is re-solved on its own plain NLP (:func:`~formulations.vehicle_sizing.build_direct`)
  and flown by the Earth-escape spiral study, which checks Eqs. 8 and 10 on every orbit
  with that orbit's eclipse and fade and gives the per-orbit schedule;
* an infeasible catalog is answered by an elastic copy of the MINLP (slack on mass,
  volume and eclipse energy, least total relative slack): which budget binds and by how
  much, and the design that the smallest relaxation would admit;
* :func:`enumerate_designs` solves the plain NLP of every discrete combination: the
  certificate and the benchmark reference; :func:`pareto` traces epsilon-constraint fronts.
"""

from __future__ import annotations

import dataclasses
import itertools
import time
from types import SimpleNamespace

import numpy as np
import pyomo.environ as pyo

from formulations import vehicle_sizing as vs
from formulations.core import constants as K
from formulations.core.eclipse import eclipse_duration
from formulations.core.orbits import circular_velocity, period
from sizing.catalog import Catalog
from sizing.errors import InputError, InputIssue
from sizing.results import Binding, StudyResult, budget_entry
from sizing.scenario import OBJECTIVE_KINDS, Scenario
from sizing.solvers import solve_minlp, solve_nlp
from sizing.vehicle import assemble, propellant_margins

DEFAULT_MAX_DAYS = 5 * 365.25
UNITS = {**vs.OBJECTIVE_UNITS, "min_storage_volume": "U", "min_dose": OBJECTIVE_KINDS["min_dose"].unit}
"""Unit of a sizing study's objective value: the MINLP's, and the perigee branch's dose."""
PERIGEE_OBJECTIVES = ("min_time", "min_dose")
"""Objectives the perigee branch answers (the most-units rule serves both: more stored
energy, longer burns, fewer days in the belts); ``min_dose`` has no constant-thrust MINLP
(a spiral's dose needs the full radiation model per design)."""


def config(scn: Scenario, cat: Catalog) -> vs.SizingConfig:
    """The MINLP's numbers from the scenario and catalog."""
    ch = scn.choices
    if scn.objective.kind not in vs.OBJECTIVES + ("min_dose",):
        raise InputError(
            [
                InputIssue(
                    str(scn.path),
                    None,
                    "objective.kind",
                    f"expected one of {', '.join(vs.OBJECTIVES + ('min_dose',))} for a sizing study",
                )
            ]
        )
    if scn.objective.kind == "min_dose" and not scn.radiation.enabled:
        raise InputError(
            [
                InputIssue(
                    str(scn.path),
                    None,
                    "radiation.enabled",
                    "expected true: objective min_dose needs the radiation model",
                )
            ]
        )
    base = assemble(scn, cat)
    ffs = ch.form_factors or (scn.vehicle.form_factor,)
    sts = ch.storages or (scn.vehicle.storage,)
    prs = ch.propellants or (scn.vehicle.propellant,)
    waiver = scn.vehicle.mass_limit == "waiver"
    form = tuple(
        vs.FormFactorOption(
            f,
            cat.form_factors[f].volume_usable_U,
            cat.form_factors[f].mass_max_waiver_kg if waiver else cat.form_factors[f].mass_max_kg,
        )
        for f in ffs
    )

    def fade(e):
        return e.fade if scn.vehicle.battery_fade else None

    storages = tuple(
        vs.StorageOption(
            s,
            base.mass_mev(cat.energy_storage[s].mass_kg, cat.energy_storage[s].maturity),
            cat.energy_storage[s].volume_U,
            cat.energy_storage[s].energy_J,
            cat.energy_storage[s].max_dod,
            fade(cat.energy_storage[s]),
        )
        for s in sts
    )
    ths = ch.thrusters or (scn.vehicle.thruster,)
    props = []
    # every thruster with every allowed propellant it has performance data for
    for t in ths:
        for p in prs:
            if (t, p) not in cat.thruster_propellants:
                continue
            veh = assemble(scn, cat, propellant=p, thruster=t)
            lo, hi = veh.thruster.power_range_W
            props.append(
                vs.PropellantOption(
                    p,
                    veh.performance.isp_s,
                    veh.performance.delta_kg_per_J,
                    veh.propellant.volume_U_per_kg,
                    t,
                    veh.base_mass_kg,
                    veh.base_volume_U,
                    lo,
                    hi,
                )
            )
    if not props:
        raise InputError(
            [
                InputIssue(
                    str(scn.path),
                    None,
                    "choices.propellants",
                    f"no allowed thruster ({', '.join(ths)}) has performance data for an allowed "
                    f"propellant ({', '.join(prs)}) in thruster_propellants.csv",
                )
            ]
        )
    r0, rf, beta = scn.orbit.r0_m, scn.orbit.target_m, scn.orbit.beta_rad
    bus = base.bus_cell
    mg = propellant_margins(scn, cat)
    days = scn.objective.max_escape_days or DEFAULT_MAX_DAYS
    cfg = vs.SizingConfig(
        form_factors=form,
        storages=storages,
        propellants=tuple(props),
        bus_battery_J=base.bus_battery_J,
        bus_fade=fade(bus) if bus is not None else None,
        dv=float(circular_velocity(r0) - circular_velocity(rf)),
        period0_s=float(period(r0)),
        t_e0_s=float(eclipse_duration(r0, beta)),
        p_solar=scn.power.solar_W,
        p_bus=base.bus_power_W,
        n_max=ch.n_storage_max,
        t_max_s=days * K.DAY,
        objective=scn.objective.kind,
        dv_margin=(mg.dv_fraction, mg.dv_min, mg.extra),
        residual=mg.residual,
    )
    try:
        cfg.fade_rate
    except ValueError as exc:
        raise InputError([InputIssue("energy_storage.csv", None, "deg_B_per_cycle", str(exc))]) from None
    return cfg


def _model(cfg: vs.SizingConfig, elastic: bool = False):
    m = pyo.ConcreteModel()
    m.sizing = pyo.Block()
    vs.build(m.sizing, cfg, elastic=elastic)
    return m


def _direct(cfg: vs.SizingConfig, fixed: dict, convex_domain: bool = True):
    m = pyo.ConcreteModel()
    m.sizing = pyo.Block()
    vs.build_direct(m.sizing, cfg, fixed, convex_domain)
    return m


def solve_direct(cfg: vs.SizingConfig, fixed: dict, convex_domain: bool = True) -> dict:
    """Solve one combination's plain NLP: ``{status, ...design}``; a design over the mass
    or volume of its form factor is ``infeasible`` whatever the NLP says."""
    m = _direct(cfg, fixed, convex_domain)
    res = solve_nlp(m, name="sizing-nlp", max_iter=500, options={"print_level": 0})
    row = {**fixed, "status": res.status, "iterations": res.iterations}
    if res.status in ("optimal", "feasible"):
        row.update(vs.direct_design(m.sizing, cfg))
        if row["mass_kg"] > row["mass_limit_kg"] + 1e-9 or row["volume_U"] > row["volume_limit_U"] + 1e-9:
            row["status"] = "infeasible"
    return row


def enumerate_designs(cfg: vs.SizingConfig, convex_domain: bool = True) -> list[dict]:
    """Solve the plain NLP of every form factor x storage x count x propellant (the
    certificate of the MINLP and the benchmark reference): one row each."""
    return [
        solve_direct(
            cfg,
            {"form_factor": f.name, "storage": s.name, "propellant": k.name, "n": n, "thruster": k.thruster},
            convex_domain,
        )
        for f, s, k in itertools.product(cfg.form_factors, cfg.storages, cfg.propellants)
        for n in range(cfg.n_max + 1)
    ]


def best_enumerated(rows: list[dict]) -> dict | None:
    ok = [r for r in rows if r["status"] == "optimal"]
    return min(ok, key=lambda r: r["objective"]) if ok else None


def solve_sizing_minlp(cfg: vs.SizingConfig, name: str = "sizing", time_limit_s: float = 600.0):
    """MindtPy OA on the MINLP: ``(SolveResult, design or None, model)``."""
    m = _model(cfg)
    res = solve_minlp(m, name=name, time_limit_s=time_limit_s)
    d = vs.chosen(m.sizing, cfg) if res.status in ("optimal", "feasible") else None
    return res, d, m


def diagnose(cfg: vs.SizingConfig, name: str = "sizing-elastic") -> tuple[list[Binding], dict | None, str]:
    """Why no design is feasible: the elastic MINLP's least relaxation.

    Returns the bindings (budget or constraint, amount needed, amount allowed), the design
    the relaxation admits, and a sentence for the report."""
    combos = vs.combinations(cfg)
    if not any(c.possible for c in combos):
        fastest = min(c.t_lo for c in combos) / K.DAY
        return (
            [Binding("escape-time bound", fastest, cfg.t_max_s / K.DAY, "day", "fastest combination at the power cap")],
            None,
            f"no combination escapes within {cfg.t_max_s / K.DAY:.0f} d at the power cap "
            f"(Eq. 8: {cfg.p_eq8:.2f} W; fastest {fastest:.1f} d)",
        )
    m = _model(cfg, elastic=True)
    res = solve_minlp(m, name=name)
    if res.status not in ("optimal", "feasible"):
        return [], None, f"the elastic model did not solve ({res.termination})"
    b = m.sizing
    d = vs.chosen(b, cfg)
    ff = d["form_factor"]
    # the relaxed design's own numbers decide what it breaks (slacks below solver tolerance do not count)
    out = [
        x
        for x in (
            Binding(f"mass ({ff})", d["mass_kg"], d["mass_limit_kg"], "kg"),
            Binding(f"volume ({ff})", d["volume_U"], d["volume_limit_U"], "U"),
            Binding(
                "battery depth of discharge through eclipse at end of life (Eq. 10)",
                d["eclipse_load_J"],
                d["storage_eol_J"],
                "J",
            ),
        )
        if x.used > x.limit * (1 + 1e-6)
    ]
    relax = "; ".join(f"{x.constraint} {x.used:.4g} {x.unit} exceeds {x.limit:.4g} {x.unit}" for x in out)
    text = (
        f"no design is feasible; the smallest relaxation ({relax}) admits {d['n_storage_units']} x "
        f"{d['storage']} with {d['propellant']} in {ff}, escaping in {d['escape_days']:.1f} d"
    )
    return out, d, text


def budgets_of(d: dict, cfg: vs.SizingConfig, mass_cbe: float | None = None, bus_cbe_W: float | None = None) -> dict:
    """A design's budgets; the mass and the power are maximum expected values (the bus load
    carries its allowance), ``mass_cbe`` and ``bus_cbe_W`` the current best estimates."""
    p_avail = cfg.p_solar * (cfg.period0_s - cfg.t_e0_s) / cfg.period0_s
    power_cbe = None if bus_cbe_W is None else d["power_W"] + bus_cbe_W
    return {
        "mass_kg": budget_entry(d["mass_kg"], d["mass_limit_kg"], cbe=mass_cbe),
        "volume_U": budget_entry(d["volume_U"], d["volume_limit_U"]),
        "power_W": budget_entry(d["power_W"] + cfg.p_bus, p_avail, cbe=power_cbe),
        "eclipse_energy_J": budget_entry(d["eclipse_load_J"], d["storage_eol_J"]),
    }


def design_scenario(scn: Scenario, d: dict) -> Scenario:
    """The scenario of the chosen design, flown at the chosen constant power."""
    return dataclasses.replace(
        scn,
        kind="escape",
        vehicle=dataclasses.replace(
            scn.vehicle,
            form_factor=d["form_factor"],
            storage=d["storage"],
            n_storage_units=d["n_storage_units"],
            propellant=d["propellant"],
            thruster=d.get("thruster", scn.vehicle.thruster),
        ),
        strategy=dataclasses.replace(scn.strategy, kind="constant", power_W=d["power_W"], battery_limited=False),
    )


def bill_of_materials(scn: Scenario, cat: Catalog, d: dict) -> list[dict]:
    """The chosen design as rows: item, quantity, maturity, current best estimate, growth
    allowance and maximum expected mass (kg), volume (U); the last row is the total."""
    veh = assemble(design_scenario(scn, d), cat)
    volumes = [veh._volume(c) for c in veh.components]
    qty = [1] * len(volumes)
    if d["n_storage_units"]:
        volumes.append(veh.storage_volume_U)
        qty.append(d["n_storage_units"])
    volumes.append(veh.propellant_volume_U(d["propellant_kg"]))
    qty.append(1)
    rows = [
        {"item": ln["line"], "qty": n, **{k: v for k, v in ln.items() if k != "line"}, "volume_U": vol}
        for ln, n, vol in zip(veh.mass_lines(d["propellant_kg"]), qty, volumes)
    ]
    total = {k: sum(r[k] for r in rows) for k in ("cbe_kg", "allowance_kg", "mev_kg", "volume_U")}
    rows.append({"item": "total", "qty": None, "maturity": None, "allowance_pct": None, **total})
    return rows


def design_mass_cbe(scn: Scenario, cat: Catalog, d: dict) -> float:
    """Current best estimate of a design's wet mass (no growth allowance), kg."""
    return assemble(design_scenario(scn, d), cat).dry_mass_cbe_kg + d["propellant_kg"]


def pareto(cfg: vs.SizingConfig, against: str, points: int = 6, fast: dict | None = None) -> list[dict]:
    """Epsilon-constraint front: minimize ``against`` (``min_propellant`` or
    ``min_storage_volume``) with the escape time bounded by each epsilon between the
    fastest design and the time of the ``against`` optimum. One MINLP per point."""
    if fast is None:  # the min-time design, unless the caller has it already
        fast = solve_sizing_minlp(dataclasses.replace(cfg, objective="min_time"), "pareto-time")[1]
    slow = solve_sizing_minlp(dataclasses.replace(cfg, objective=against), f"pareto-{against}")[1]
    if fast is None or slow is None:
        return []
    t_lo, t_hi = fast["escape_days"], max(slow["escape_days"], fast["escape_days"])
    rows = []
    for eps in np.linspace(t_lo, t_hi, points):
        c = dataclasses.replace(cfg, objective=against, t_max_s=float(eps) * K.DAY * (1 + 1e-9))
        res, d, _ = solve_sizing_minlp(c, f"pareto-{against}")
        if d is not None:
            # the objective does not see the flight: report the design flown as fast as it can
            fast_d = solve_direct(
                dataclasses.replace(c, objective="min_time"),
                {
                    "form_factor": d["form_factor"],
                    "storage": d["storage"],
                    "propellant": d["propellant"],
                    "n": d["n_storage_units"],
                    "thruster": d["thruster"],
                },
            )
            if fast_d["status"] == "optimal":
                d = {**d, **{k: fast_d[k] for k in ("escape_days", "power_W", "cycles")}}
        rows.append({"epsilon_days": float(eps), "status": res.status, **(d or {})})
    return rows


def strategies(scn: Scenario) -> tuple[str, ...]:
    return tuple(scn.choices.strategies) or (scn.strategy.kind,)


def solve(scn: Scenario, cat: Catalog, progress=lambda s: None, **_) -> StudyResult:
    """Both strategy branches the scenario allows, the better by its objective.

    The strategy is a two-way disjunction solved by solving each disjunct: constant
    thrust by the MINLP over every other choice (:func:`constant_branch`), perigee
    thrusting by :func:`perigee_branch`. The answer is the better verified design; the
    summary keeps both branches side by side."""
    t0 = time.perf_counter()
    cfg = config(scn, cat)
    branches = {}
    for s in strategies(scn):
        progress(f"  {s} branch ...")
        branches[s] = {"constant": constant_branch, "perigee": perigee_branch}[s](scn, cat, cfg, progress)
    fronts = {}
    if "constant" in branches:
        for against in scn.objective.pareto:
            progress(f"  Pareto front: escape time vs {against} ...")
            const = branches["constant"]
            fast = const.artifacts.get("design") if cfg.objective == "min_time" and const.status == "optimal" else None
            fronts[against] = pareto(cfg, against, fast=fast)
    ok = {s: r for s, r in branches.items() if r.status == "optimal"}
    side = {s: _brief(r) for s, r in branches.items()}
    if not ok:
        first = next(iter(branches.values()))
        status = "infeasible" if all(r.status == "infeasible" for r in branches.values()) else "error"
        res = StudyResult(
            scn.name,
            "sizing",
            status,
            {**first.summary, "strategies": side},
            sections={**first.sections},
            binding=first.binding,
            message=" | ".join(f"{s}: {r.message}" for s, r in branches.items()),
            wall_s=time.perf_counter() - t0,
            artifacts=first.artifacts,
        )
        return res
    best = min(ok.values(), key=lambda r: (r.summary["objective"]["value"], r.summary["escape_days"]))
    best.summary["strategies"] = side
    best.sections["solver"] = {
        "chosen_branch": best.sections["design"]["strategy"],
        **{s: r.sections.get("solver", {}) for s, r in branches.items()},
    }
    if fronts:
        best.sections["pareto"] = fronts
    best.wall_s = time.perf_counter() - t0
    return best


def _brief(r: StudyResult) -> dict:
    s = r.summary
    return {
        "status": r.status,
        "objective": s.get("objective", {}).get("value"),
        "escape_days": s.get("escape_days"),
        "propellant_kg": s.get("propellant_kg"),
        "design": r.sections.get("design") or r.sections.get("relaxation", {}).get("design"),
        "message": r.message,
    }


def _objective(cfg: vs.SizingConfig, d: dict, escape_days: float, dose_krad: float | None = None) -> dict:
    value = vs.objective_value(cfg.objective, {**d, "escape_days": escape_days}, dose_krad)
    return {"name": cfg.objective, "value": value, "unit": UNITS[cfg.objective]}


def _sizing_result(
    scn,
    cat,
    cfg,
    d,
    flown: StudyResult,
    solver: dict,
    strategy: str,
    t0: float,
    budgets: dict,
    extra: dict | None = None,
) -> StudyResult:
    """The sizing document of a design flown by its Earth-escape study."""
    summary = {
        "objective": _objective(cfg, d, flown.summary["escape_days"], flown.summary.get("dose_krad")),
        **{k: v for k, v in flown.summary.items() if not k.startswith("objective")},
        "n_storage_units": d["n_storage_units"],
        "propulsion_volume_U": d["propulsion_volume_U"],
    }
    design = {
        "form_factor": d["form_factor"],
        "storage": d["storage"],
        "n_storage_units": d["n_storage_units"],
        "propellant": d["propellant"],
        "strategy": strategy,
        "thruster": d["thruster"],
    }
    if strategy == "constant":
        design["power_W"] = d["power_W"]
    return StudyResult(
        scn.name,
        "sizing",
        flown.status,
        summary,
        flown.schedule,
        sections={
            "design": design,
            "budgets": budgets,
            "propellant_budget": flown.sections.get("propellant_budget"),
            "solver": solver,
            "bill_of_materials": bill_of_materials(scn, cat, d),
            "validation": flown.sections.get("validation"),
            **(extra or {}),
        },
        binding=flown.binding,
        message=flown.message,
        wall_s=time.perf_counter() - t0,
        artifacts={"config": cfg, "design": d, **flown.artifacts},
    )


def constant_branch(scn: Scenario, cat: Catalog, cfg: vs.SizingConfig, progress=lambda s: None) -> StudyResult:
    """Constant thrust: the MINLP over form factor, storage, count and propellant, the
    design re-solved on its plain NLP and flown orbit by orbit by the spiral study."""
    from sizing.studies.escape import solve_spiral

    t0 = time.perf_counter()
    if cfg.objective not in vs.OBJECTIVES:
        return StudyResult(
            scn.name,
            "sizing",
            "error",
            {"strategy": "constant"},
            message=f"{cfg.objective} has no constant-thrust MINLP (the perigee branch answers it)",
        )
    res, d, m = solve_sizing_minlp(cfg, scn.name, scn.solver.time_limit_s)
    # every OA iteration solves one MILP master (HiGHS) and one NLP subproblem (IPOPT)
    solver = {
        "strategy": "MindtPy OA (HiGHS masters + IPOPT subproblems)",
        "oa_iterations": res.iterations,
        "milp_solves": res.iterations,
        "nlp_solves": res.iterations,
        "wall_s": res.wall_s,
        "log": res.log_path,
        "binaries": sum(1 for v in m.component_data_objects(pyo.Var) if v.is_binary() and not v.fixed),
        "combinations": len(m.sizing.combos),
        "convex_domain_days_min": min((c.t_convex for c in m.sizing.combos), default=np.inf) / K.DAY,
    }
    unit = UNITS[cfg.objective]
    if res.status == "infeasible":
        binding, relaxed, text = diagnose(cfg, f"{scn.name}-elastic")
        sections = {"solver": solver}
        if relaxed is not None:
            sections["relaxation"] = {
                "design": relaxed,
                "budgets": budgets_of(relaxed, cfg, design_mass_cbe(scn, cat, relaxed), scn.power.bus_W),
            }
        return StudyResult(
            scn.name,
            "sizing",
            "infeasible",
            {"strategy": "constant", "objective": {"name": cfg.objective, "value": None, "unit": unit}},
            sections=sections,
            binding=binding,
            message=text,
            wall_s=time.perf_counter() - t0,
        )
    if d is None:
        return StudyResult(
            scn.name,
            "sizing",
            "error",
            {"strategy": "constant"},
            sections={"solver": solver},
            message=f"MindtPy: {res.status} ({res.termination})",
            wall_s=time.perf_counter() - t0,
        )
    progress(
        f"  constant-thrust MINLP: {d['n_storage_units']} x {d['storage']}, {d['propellant']}, "
        f"{d['form_factor']}, {d['escape_days']:.1f} d ({res.wall_s:.1f} s)"
    )
    fixed = {
        "form_factor": d["form_factor"],
        "storage": d["storage"],
        "propellant": d["propellant"],
        "n": d["n_storage_units"],
        "thruster": d["thruster"],
    }
    check = solve_direct(cfg, fixed)
    solver["check_nlp"] = {"status": check["status"], "escape_days": check.get("escape_days")}
    # the design flown orbit by orbit: every orbit's eclipse and fade, and the schedule
    flown = solve_spiral(design_scenario(scn, d), cat)
    out = _sizing_result(
        scn,
        cat,
        cfg,
        d,
        flown,
        solver,
        "constant",
        t0,
        budgets_of(d, cfg, design_mass_cbe(scn, cat, d), scn.power.bus_W),
    )
    if check["status"] != "optimal" or flown.status != "optimal":
        out.status = "error"
        out.message = (
            f"the MINLP design does not verify: plain NLP {check['status']}, orbit-by-orbit spiral "
            f"{flown.status} ({flown.message})"
        )
    return out


def perigee_candidates(cfg_p: vs.SizingConfig, e_need_J: float) -> list[dict]:
    """Perigee-thrusting candidates: for each storage technology and propellant, the
    combination with the most units that fits a form factor (the smallest that does),
    among those whose new store can carry the bus through the longest eclipse of the final
    orbit (``e_need_J``: a necessary condition, capacity only fades).

    ``cfg_p`` carries the impulsive perigee dV, so ``m_p`` of each combination is exact
    (the perigee study's propellant does not depend on its schedule). Most units = least
    escape time is the shape of Fig. 13 of seed 000 (time falls with stored energy, then
    flattens): a rule of this branch, not a proof, and tested on the default catalog."""
    out = []
    forms = sorted(cfg_p.form_factors, key=lambda f: (f.volume_U, f.mass_kg))
    best: dict = {}
    for c in vs.combinations(cfg_p):
        if c.a + c.e0 < e_need_J:
            continue
        f = next((f for f in forms if c.mass <= f.mass_kg and c.volume <= f.volume_U), None)
        if f is None:
            continue
        key = (c.storage, c.thruster, c.propellant)
        if key not in best or c.n > best[key][0].n:
            best[key] = (c, f)
    for c, f in best.values():
        k = next(k for k in cfg_p.propellants if k.label == c.option)
        out.append(
            {
                "form_factor": f.name,
                "storage": c.storage,
                "n_storage_units": c.n,
                "propellant": c.propellant,
                "thruster": c.thruster,
                "propellant_kg": c.m_p,
                "propellant_burned_kg": c.m_burn,
                "mass_kg": c.mass,
                "mass_limit_kg": f.mass_kg,
                "volume_U": c.volume,
                "volume_limit_U": f.volume_U,
                "propulsion_volume_U": c.propulsion_volume,
                "storage_volume_U": c.storage_volume,
                "power_W": k.p_max,
            }
        )
    return out


def burn_time_bound_s(cfg_p: vs.SizingConfig, d: dict) -> float:
    """A lower bound on the escape time of perigee candidate ``d``, s: its propellant (exact,
    from the impulsive perigee dV) burned at the thruster's largest mass flow, Eq. 4 of seed
    000 (mdot = delta p) at p_max. Every burn's power is at most p_max, so the burns alone
    take at least this long."""
    k = next(k for k in cfg_p.propellants if k.thruster == d["thruster"] and k.name == d["propellant"])
    return d.get("propellant_burned_kg", d["propellant_kg"]) / (k.delta_kg_per_J * k.p_max)


def perigee_branch(scn: Scenario, cat: Catalog, cfg: vs.SizingConfig, progress=lambda s: None) -> StudyResult:
    """Perigee thrusting: the candidates of :func:`perigee_candidates`, each solved by the
    Earth-escape perigee NLP (power and duration of every burn); the best by the objective.
    For ``min_time`` a candidate whose :func:`burn_time_bound_s` is no shorter than the best
    escape found is not solved (``pruned``, with both figures): on the shipped catalog the
    ECRA with Xe, at least 251 d of burns against 226 d (its NLP, 3700 orbits, took half
    the study's time and was infeasible anyway).

    Only :data:`PERIGEE_OBJECTIVES` follow from the most-units rule; the others need the
    smallest feasible count per candidate and are answered by the constant branch."""
    from formulations.core.orbits import perigee_velocity
    from sizing.studies.escape import ellipse_eclipse, solve_perigee

    t0 = time.perf_counter()
    if cfg.objective not in PERIGEE_OBJECTIVES:
        return StudyResult(
            scn.name,
            "sizing",
            "error",
            {"strategy": "perigee"},
            message=f"the perigee branch answers {' and '.join(PERIGEE_OBJECTIVES)}, not {cfg.objective}",
        )
    r0, rf = scn.orbit.r0_m, scn.orbit.target_m
    cfg_p = dataclasses.replace(cfg, dv=float(perigee_velocity(r0, rf) - circular_velocity(r0)))
    e_need = 0.0
    if scn.orbit.eclipse != "ephemeris":
        t_e = float(ellipse_eclipse(scn)(np.array([r0]), np.array([rf]), np.array([0.0]))[0])
        e_need = cfg_p.p_bus * t_e
    cands = perigee_candidates(cfg_p, e_need)
    if not cands:
        return StudyResult(
            scn.name,
            "sizing",
            "infeasible",
            {"strategy": "perigee"},
            message=(
                f"perigee thrusting: no combination fits a form factor with a store that "
                f"carries the bus through the final orbit's eclipse ({e_need / 1e3:.0f} kJ)"
            ),
            wall_s=time.perf_counter() - t0,
        )
    runs = []
    bounds = [burn_time_bound_s(cfg_p, d) for d in cands]
    if cfg.objective == "min_time":
        # shortest bound first, so that the incumbent that prunes the others comes early
        order = sorted(range(len(cands)), key=bounds.__getitem__)
        cands, bounds = [cands[i] for i in order], [bounds[i] for i in order]
    for d, bound_s in zip(cands, bounds):
        best_days = min((r.summary["escape_days"] for _, r in runs if r.status == "optimal"), default=np.inf)
        if cfg.objective == "min_time" and bound_s / K.DAY >= best_days:
            # a row of the candidates' table, not a study result (a candidate has no status of its own)
            r = SimpleNamespace(
                status="pruned",
                summary={},
                message=f"not solved: its burn time at full power, {bound_s / K.DAY:.1f} d, is no shorter than "
                f"the best escape found, {best_days:.1f} d",
            )
            progress(
                f"  perigee {d['n_storage_units']} x {d['storage']}, {d['thruster']} {d['propellant']}, "
                f"{d['form_factor']}: pruned (at least {bound_s / K.DAY:.1f} d of burns, best {best_days:.1f} d)"
            )
            runs.append((d, r))
            continue
        s = design_scenario(scn, d)
        s = dataclasses.replace(
            s,
            strategy=dataclasses.replace(s.strategy, kind="perigee"),
            objective=dataclasses.replace(s.objective, kind=cfg.objective),
        )
        r = solve_perigee(s, cat)
        progress(
            f"  perigee {d['n_storage_units']} x {d['storage']}, {d['thruster']} {d['propellant']}, "
            f"{d['form_factor']}: {r.status}, {r.summary.get('escape_days', float('nan')):.1f} d"
        )
        runs.append((d, r))
    table = [
        {
            **{k: d[k] for k in ("form_factor", "storage", "n_storage_units", "thruster", "propellant")},
            "status": r.status,
            "escape_days": r.summary.get("escape_days"),
            "escape_days_bound": bound_s / K.DAY,
            "propellant_kg": r.summary.get("propellant_kg"),
            "dose_krad": r.summary.get("dose_krad"),
            "message": r.message,
        }
        for (d, r), bound_s in zip(runs, bounds)
    ]
    solver = {
        "strategy": "perigee candidates (most units per storage and propellant) x perigee NLP",
        "candidates": table,
        "final_orbit_eclipse_energy_J": e_need,
    }
    ok = [(d, r) for d, r in runs if r.status == "optimal"]
    if not ok:
        return StudyResult(
            scn.name,
            "sizing",
            "infeasible",
            {"strategy": "perigee"},
            sections={"solver": solver},
            message="perigee thrusting: "
            + "; ".join(f"{t['n_storage_units']} x {t['storage']} {t['propellant']}: {t['message']}" for t in table),
            wall_s=time.perf_counter() - t0,
        )
    key = "dose_krad" if cfg.objective == "min_dose" else "escape_days"
    d, r = min(ok, key=lambda dr: dr[1].summary[key])
    return _sizing_result(scn, cat, cfg_p, d, r, solver, "perigee", t0, r.sections["budgets"])
