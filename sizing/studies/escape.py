"""Earth-escape studies of seed 000: constant-thrust spirals, battery-limited constant
thrust, and optimal perigee thrusting.

Each solver assembles the vehicle from the catalog, builds the physical problem from
:mod:`formulations.core`, solves it, checks the vehicle budgets (mass, volume, power)
and the energy constraints, and writes the result document. An infeasible design is a
result with status ``infeasible`` naming each broken constraint and by how much.
"""

from __future__ import annotations

import functools
import math
import time

import numpy as np

from formulations.core import constants as K
from formulations.core.eclipse import eclipse_duration, ellipse_eclipse_time, sun_perifocal_worst, tabulated_eclipse
from formulations.core.orbits import circular_velocity, perigee_velocity
from formulations.core.perigee import PerigeeProblem, Storage
from formulations.core.propulsion import exhaust_velocity, margined_load, rocket_propellant
from formulations.core.spiral import LIMITS, battery_limited_spiral, per_orbit, spiral
from formulations.core.sun import EphemerisEclipse, raan_for_ltan, sso_inclination
from sizing.catalog import Catalog
from sizing.results import Binding, StudyResult, budget_entry
from sizing.scenario import OBJECTIVE_KINDS, Scenario
from sizing.studies import perigee as perigee_solver
from sizing.validate import validate_perigee, validate_spiral
from sizing.vehicle import PropellantMargins, Vehicle, assemble, propellant_margins

# --------------------------------------------------------------------------- shared pieces


def storage_of(scn: Scenario, veh: Vehicle) -> Storage:
    """The battery: bus pack (fading like the catalog's Li-ion cell) plus extra units."""
    on = scn.vehicle.battery_fade
    return Storage(
        bus_J=veh.bus_battery_J,
        unit_J=veh.storage.energy_J,
        n_units=veh.n_storage,
        bus_fade=veh.bus_cell.fade if on and veh.bus_cell is not None else None,
        units_fade=veh.storage.fade if on and veh.storage is not None else None,
    )


def ephemeris(scn: Scenario) -> EphemerisEclipse:
    """Real Sun from the start date; a sun-synchronous orbit takes its J2 inclination."""
    r0 = scn.orbit.r0_m
    i = sso_inclination(r0) if scn.orbit.sun_synchronous else np.radians(scn.orbit.inclination_deg)
    return EphemerisEclipse(scn.orbit.start_date, float(i), raan_for_ltan(scn.orbit.start_date, scn.orbit.ltan_h))


def circular_eclipse(scn: Scenario):
    """Eclipse of a circular orbit, ``f(r, t)`` in s (time-ordered calls for the ephemeris)."""
    if scn.orbit.eclipse == "ephemeris":
        return ephemeris(scn).circular
    beta = scn.orbit.beta_rad
    return lambda r, t=0.0: float(eclipse_duration(r, beta))


ELLIPSE_SAMPLES = 721
"""Eccentric-anomaly samples of an elliptic orbit's shadow quadrature."""


def ellipse_eclipse(scn: Scenario, samples: int = ELLIPSE_SAMPLES):
    """Eclipse of an elliptic orbit ``f(r_p, r_a, t)``: at the scenario's beta with the
    apogee on the night side (the worst in-plane orientation; at beta 0 the paper's worst
    case), or with the real Sun (``ephemeris``)."""
    if scn.orbit.eclipse == "ephemeris":
        return ephemeris(scn).ellipse
    sun = sun_perifocal_worst(scn.orbit.beta_rad)
    return lambda r_p, r_a, t: ellipse_eclipse_time(r_p, r_a, sun, samples=samples)


@functools.lru_cache(maxsize=8)
def _forward_eclipse(r0: float, rf: float, beta_rad: float):
    """:func:`ellipse_eclipse` at this beta, tabulated for perigee ``r0`` up to 1.05 ``rf``."""
    sun = sun_perifocal_worst(beta_rad)
    return tabulated_eclipse(
        lambda r_p, r_a, t: ellipse_eclipse_time(r_p, r_a, sun, samples=ELLIPSE_SAMPLES), r0, 1.05 * rf
    )


def useful_exhaust_velocity(scn: Scenario, veh: Vehicle) -> float:
    return float(exhaust_velocity(veh.performance.isp_s)) * np.cos(np.radians(scn.strategy.pointing_error_deg))


def initial_mass(scn: Scenario, veh: Vehicle, dv: float, mg: PropellantMargins | None = None) -> tuple[float, float]:
    """(m0, propellant loaded), kg: the scenario's m0 if given, else dry + propellant,
    with the propellant the margined delta-V needs (and its residuals, ``mg``) when the
    scenario does not load a quantity."""
    mg = mg or PropellantMargins()
    c = useful_exhaust_velocity(scn, veh)
    dv_load = mg.dv_load(dv)
    if scn.vehicle.m0_kg > 0:
        m0 = scn.vehicle.m0_kg
        return m0, scn.vehicle.propellant_kg or float(rocket_propellant(m0, dv_load, c)) * (1 + mg.residual)
    if scn.vehicle.propellant_kg > 0:
        return veh.dry_mass_kg + scn.vehicle.propellant_kg, scn.vehicle.propellant_kg
    m_prop = float(margined_load(veh.dry_mass_kg, dv_load, c, mg.residual))
    return veh.dry_mass_kg + m_prop, m_prop


def propellant_check(
    scn: Scenario, veh: Vehicle, mg: PropellantMargins, used: float, loaded: float, tol: float = 1e-9
) -> tuple[list[Binding], dict[str, float], float]:
    """(bindings, propellant budget lines, propellant the mass budget carries): the flight
    burns ``used`` of the usable part of ``loaded``. With margins or a loaded quantity the
    vehicle carries its load; otherwise (the papers) exactly what it burns."""
    usable = mg.usable(loaded)
    binding = []
    if usable + tol < used:
        binding.append(Binding("propellant", used, usable, "kg", "the usable part of the load" if mg.residual else ""))
    carried = loaded if scn.margins.enabled or scn.vehicle.propellant_kg > 0 else used
    return binding, mg.lines(used, loaded), carried


def budgets(veh: Vehicle, m_prop: float, p_peak: float) -> dict[str, dict[str, float]]:
    """Mass, volume and power budgets of the vehicle built from the catalog.

    Mass and volume: the catalog rows + storage units + the propellant the mission uses
    (its volume at the propellant's storage density); the mass is the maximum expected
    value (with its CBE and allowance beside it; :meth:`Vehicle.mass_lines` has the lines);
    power: peak thrust power against the thruster's range.
    """
    return {
        "mass_kg": budget_entry(veh.dry_mass_kg + m_prop, veh.mass_limit_kg, cbe=veh.dry_mass_cbe_kg + m_prop),
        "volume_U": budget_entry(veh.dry_volume_U + veh.propellant_volume_U(m_prop), veh.form_factor.volume_usable_U),
        "power_W": budget_entry(p_peak, veh.thruster.power_range_W[1]),
    }


def budget_bindings(scn: Scenario, veh: Vehicle, b: dict) -> list[Binding]:
    ff = f"{veh.form_factor.name}"
    out = []
    held = veh.dry_mass_kg + scn.vehicle.propellant_kg  # the propellant a scenario loads, if it does
    if 0 < scn.vehicle.m0_kg < held:
        what = "dry mass and loaded propellant" if scn.vehicle.propellant_kg else "dry mass"
        out.append(Binding(f"initial mass (vehicle.m0_kg) holds the {what}", held, scn.vehicle.m0_kg, "kg"))
    if b["mass_kg"]["margin"] < -1e-9:
        out.append(
            Binding(f"mass ({ff}, {scn.vehicle.mass_limit} limit)", b["mass_kg"]["used"], b["mass_kg"]["limit"], "kg")
        )
    if b["volume_U"]["margin"] < -1e-9:
        out.append(Binding(f"volume ({ff})", b["volume_U"]["used"], b["volume_U"]["limit"], "U"))
    if b["power_W"]["margin"] < -1e-9:
        out.append(Binding("thrust power range", b["power_W"]["used"], b["power_W"]["limit"], "W"))
    return out


def dose(scn: Scenario, schedule: dict) -> dict | None:
    """Total ionizing dose over the exposure period along a solved trajectory.

    Trapped electrons and protons from AE8/AP8 through SHIELDOSE-2 (centre of solid Al
    spheres, silicon), plus the scenario's solar-proton dose. Exposure ends at escape.
    """
    rad = scn.radiation
    if not rad.enabled:
        return None
    from formulations.core.orbits import period
    from formulations.core.radiation import mission_dose, spans_from_schedule

    t = np.asarray(schedule["t_s"], dtype=float)
    r_p = np.asarray(schedule["r_p_m"], dtype=float)
    r_a = np.asarray(schedule["r_a_m"], dtype=float)
    P = np.diff(np.concatenate([t, [t[-1] + float(period(0.5 * (r_p[-1] + r_a[-1])))]]))
    P = np.where(P > 0, P, period(0.5 * (r_p + r_a)))
    spans = spans_from_schedule(t, r_p, r_a, P, rad.horizon_days * K.DAY)
    if scn.orbit.sun_synchronous:
        i = float(sso_inclination(r_p[0]))
    else:
        i = np.radians(scn.orbit.inclination_deg)
    depths = sorted(set(rad.depths_mil) | {rad.shield_mil})
    d = mission_dose(
        spans,
        i,
        0.0,
        scn.orbit.start_date,
        depths,
        rad.electron_solar,
        rad.proton_solar,
        argp=np.radians(rad.arg_perigee_deg),
    )
    trapped = {f"{m:g}": float(v) / 1e3 for m, v in zip(depths, d["total"])}
    head = trapped[f"{rad.shield_mil:g}"]
    return {
        "dose_krad": head + rad.solar_proton_krad,
        "trapped_krad": head,
        "solar_proton_krad": rad.solar_proton_krad,
        "shield_mil": rad.shield_mil,
        "trapped_krad_by_mil": trapped,
        "electron_krad_by_mil": {f"{m:g}": float(v) / 1e3 for m, v in zip(depths, d["electron"] + d["bremsstrahlung"])},
        "proton_krad_by_mil": {f"{m:g}": float(v) / 1e3 for m, v in zip(depths, d["proton"])},
        "models": f"AE8{rad.electron_solar.upper()}/AP8{rad.proton_solar.upper()}, SHIELDOSE-2 solid sphere, Si",
        "horizon_days": rad.horizon_days,
    }


def _result(scn, status, summary, schedule, binding, extra=None, artifacts=None, t0=0.0):
    sections = dict(extra or {})
    if schedule is not None and "dose_krad" in summary:
        rad = dose(scn, schedule)
        if rad is not None:
            summary["dose_krad"] = rad["dose_krad"]
            sections["radiation"] = rad
    if summary:
        summary.setdefault("objective", scn.objective.kind)
        key, unit = OBJECTIVE_UNITS[summary["objective"]]
        summary["objective_value"] = summary.get(key)
        summary["objective_unit"] = unit
    return StudyResult(
        scn.name,
        "escape",
        status,
        summary,
        schedule,
        sections=sections,
        binding=binding,
        message="; ".join(b.describe() for b in binding),
        wall_s=time.perf_counter() - t0,
        artifacts=artifacts or {},
    )


def _infeasible(scn, reason: str, t0: float) -> StudyResult:
    return StudyResult(
        scn.name,
        "escape",
        "infeasible",
        {"strategy": scn.strategy.kind},
        message=reason,
        wall_s=time.perf_counter() - t0,
    )


# --------------------------------------------------------------------------- constant thrust


ENERGY_CONSTRAINTS = ("energy balance (Eq. 8)", "battery depth of discharge (Eq. 10)")
"""The per-orbit energy constraints of a constant-thrust spiral (seed 000)."""


def solve_spiral(scn: Scenario, cat: Catalog, *, validate: bool = True) -> StudyResult:
    """Constant-thrust tangential spiral at the scenario's power, with the energy
    constraints of every orbit checked along the way (Eqs. 8 and 10).

    ``validate=False`` skips the Cartesian re-propagation (a Monte Carlo sample of a
    validated nominal: the model is the same, only its inputs move)."""
    t0 = time.perf_counter()
    veh = assemble(scn, cat)
    p = scn.strategy.power_W
    r0, rf = scn.orbit.r0_m, scn.orbit.target_m
    err = np.radians(scn.strategy.pointing_error_deg)
    dv = float(circular_velocity(r0) - circular_velocity(rf))
    mg = propellant_margins(scn, cat)
    m0, m_prop = initial_mass(scn, veh, dv, mg)
    sp = spiral(r0, rf, m0, veh.performance.delta_kg_per_J, p, veh.performance.isp_s, err)
    if sp.t_f > scn.strategy.horizon_days * K.DAY:
        # an answer, reached at once: flying millions of orbits one by one would take hours
        return _infeasible(
            scn,
            f"escape takes {sp.t_f / K.DAY:.4g} days ({sp.orbits:.3g} orbits) at {p:g} W, "
            f"beyond the horizon of {scn.strategy.horizon_days:g} days "
            "(strategy.horizon_days)",
            t0,
        )
    rows = per_orbit(sp)
    ecl = circular_eclipse(scn)
    t_e = np.array([ecl(r, t) for r, t in zip(rows["r"], rows["t"])])
    t_s = rows["period"] - t_e
    e_b = storage_of(scn, veh).capacity(rows["orbit"])
    p_n, p_s = veh.bus_power_W, scn.power.solar_W
    binding: list[Binding] = []
    orbit = rows["orbit"]
    for name, used, limit in zip(ENERGY_CONSTRAINTS, ((p + p_n) * (t_s + t_e), (p + p_n) * t_e), (p_s * t_s, e_b)):
        bad = np.flatnonzero(used > limit * (1 + 1e-12))
        if bad.size:
            k = bad[np.argmax((used - limit)[bad])]
            binding.append(
                Binding(
                    name,
                    float(used[k]),
                    float(limit[k]),
                    "J",
                    f"from orbit {int(orbit[bad[0]])}, worst at orbit {int(orbit[k])}",
                )
            )
    lo, hi = veh.thruster.power_range_W
    if p < lo:
        binding.append(Binding("thrust power range (minimum)", lo, p, "W"))
    short, lines, carried = propellant_check(scn, veh, mg, sp.propellant, m_prop)
    binding += short
    bud = budgets(veh, carried, p)
    binding += budget_bindings(scn, veh, bud)
    # re-propagated only a design that can be built and carries its propellant: a broken
    # energy constraint still flies (the paper's 10 W spiral), a broken budget does not
    flyable = all(b.constraint in ENERGY_CONSTRAINTS for b in binding)
    schedule = {
        "orbit": orbit,
        "t_s": rows["t"],
        "power_W": np.where(orbit > 0, p, 0.0),
        "duration_s": np.where(orbit > 0, rows["period"], 0.0),
        "r_p_m": rows["r"],
        "r_a_m": rows["r"],
        "mass_kg": rows["m"],
        "battery_J": e_b,
        "eclipse_s": t_e,
        "sun_s": t_s,
    }
    summary = {
        "strategy": "constant",
        "power_W": p,
        "dv_kms": sp.dv / 1e3,
        "escape_days": sp.t_f / K.DAY,
        "orbits": sp.orbits,
        "propellant_kg": sp.propellant,
        "propellant_loaded_kg": m_prop,
        "m0_kg": m0,
        "mf_kg": sp.m_f,
        "dose_krad": None,
        "beta_deg": float(np.degrees(scn.orbit.beta_rad)),
    }
    check = (
        validate_spiral(
            r0,
            rf,
            m0,
            veh.performance.delta_kg_per_J,
            p,
            veh.performance.isp_s,
            float(np.cos(err)),
            sp.t_f,
            sp.propellant,
        )
        if validate and flyable
        else None
    )
    return _result(
        scn,
        "infeasible" if binding else "optimal",
        summary,
        schedule,
        binding,
        {"budgets": bud, "propellant_budget": lines, "validation": check},
        {"spiral": sp},
        t0,
    )


def solve_battery_limited(scn: Scenario, cat: Catalog) -> StudyResult:
    """Constant thrust at the largest power the energy constraints allow each orbit."""
    t0 = time.perf_counter()
    veh = assemble(scn, cat)
    r0, rf = scn.orbit.r0_m, scn.orbit.target_m
    dv = float(circular_velocity(r0) - circular_velocity(rf))
    mg = propellant_margins(scn, cat)
    m0, m_prop = initial_mass(scn, veh, dv, mg)
    store = storage_of(scn, veh)
    lo, hi = veh.thruster.power_range_W
    try:
        run = battery_limited_spiral(
            r0,
            rf,
            m0,
            veh.performance.delta_kg_per_J,
            veh.performance.isp_s,
            lo,
            min(hi, scn.strategy.power_W if scn.strategy.power_W > 0 else hi),
            scn.power.solar_W,
            veh.bus_power_W,
            store.capacity,
            circular_eclipse(scn),
            np.cos(np.radians(scn.strategy.pointing_error_deg)),
        )
    except ValueError as exc:
        return _infeasible(scn, str(exc), t0)
    n = len(run["t"])
    m_used = m0 - run["m_f"]
    binding, lines, carried = propellant_check(scn, veh, mg, m_used, m_prop)
    bud = budgets(veh, carried, float(run["p"].max()))
    binding += budget_bindings(scn, veh, bud)
    t_e = run["t_e"]
    m_after = np.concatenate([run["m"][1:], [run["m_f"]]])
    r_after = np.concatenate([run["r"][1:], [rf]])
    schedule = {
        "orbit": np.arange(n + 1),
        "t_s": np.concatenate([[0.0], run["t"]]),
        "power_W": np.concatenate([[0.0], run["p"]]),
        "duration_s": np.concatenate([[0.0], run["P"]]),
        "r_p_m": np.concatenate([[r0], r_after]),
        "r_a_m": np.concatenate([[r0], r_after]),
        "mass_kg": np.concatenate([[m0], m_after]),
        "battery_J": np.concatenate([[store.capacity(0)], run["e_b"]]),
        "eclipse_s": np.concatenate([[t_e[0]], t_e]),
        "sun_s": np.concatenate([[run["P"][0] - t_e[0]], run["P"] - t_e]),
    }
    limits = np.bincount(run["limit"], minlength=len(LIMITS))
    first_battery = np.flatnonzero(run["limit"] == 2)
    summary = {
        "strategy": "constant (battery-limited)",
        "escape_days": run["T"] / K.DAY,
        "escape_years": run["T"] / K.YEAR,
        "orbits": n,
        "propellant_kg": m_used,
        "propellant_loaded_kg": m_prop,
        "m0_kg": m0,
        "mf_kg": run["m_f"],
        "dose_krad": None,
        "power_min_W": float(run["p"].min()),
        "power_max_W": float(run["p"].max()),
        "orbits_limited_by": {LIMITS[i]: int(limits[i]) for i in range(len(LIMITS))},
        "battery_limited_from_years": float(run["t"][first_battery[0]] / K.YEAR) if first_battery.size else None,
        "storage_Wh": (store.bus_J + store.n_units * store.unit_J) / K.WH,
        "battery_fade": scn.vehicle.battery_fade,
    }
    return _result(
        scn,
        "infeasible" if binding else "optimal",
        summary,
        schedule,
        binding,
        {"budgets": bud, "propellant_budget": lines},
        {"run": run},
        t0,
    )


# --------------------------------------------------------------------------- perigee thrusting


def dose_surrogate(scn: Scenario, r_p: float, r_target: float):
    """Per-orbit trapped dose against apogee at this perigee, fitted smooth for the NLP."""
    from formulations.core.radiation import fit_dose_surrogate, orbit_doses

    rad = scn.radiation
    i = float(sso_inclination(r_p)) if scn.orbit.sun_synchronous else np.radians(scn.orbit.inclination_deg)
    return fit_dose_surrogate(
        r_p,
        r_target,
        lambda r_a: orbit_doses(
            r_p,
            r_a,
            i,
            scn.orbit.start_date,
            rad.shield_mil,
            rad.electron_solar,
            rad.proton_solar,
            np.radians(rad.arg_perigee_deg),
            per_orbit=192,
        ),
    )


def perigee_problem(scn: Scenario, veh: Vehicle, m0: float) -> PerigeeProblem:
    r0, rf = scn.orbit.r0_m, scn.orbit.target_m
    lo, hi = veh.thruster.power_range_W
    return PerigeeProblem(
        r_p=r0,
        r_target=rf,
        m0=m0,
        delta=veh.performance.delta_kg_per_J,
        isp_s=veh.performance.isp_s,
        p_min=lo,
        p_max=hi,
        p_solar=scn.power.solar_W,
        p_bus=veh.bus_power_W,
        storage=storage_of(scn, veh),
        tau_max=scn.strategy.max_burn_min * 60.0,
        cos_loss=np.cos(np.radians(scn.strategy.pointing_error_deg)),
    )


OBJECTIVE_UNITS = {o.name: (o.summary_key, o.unit) for o in OBJECTIVE_KINDS.values()}
"""Summary key and unit of each objective's value (:data:`sizing.scenario.OBJECTIVE_KINDS`)."""


def smallest_storage(scn: Scenario, cat: Catalog, progress=lambda s: None) -> StudyResult:
    """min_cells / min_volume: the fewest storage units that escape within the bound.

    The minimum escape time falls as storage grows (Fig. 13), so a search over whole units
    (bisection, with the steps interpolated by :func:`_next_count` while they halve the
    bracket) finds the smallest count whose min-time trajectory meets ``max_escape_days``;
    with one storage technology the propulsion volume falls with the count too.
    """
    import dataclasses

    t0 = time.perf_counter()
    bound = scn.objective.max_escape_days
    if bound <= 0:
        from sizing.errors import InputError, InputIssue

        raise InputError(
            [
                InputIssue(
                    str(scn.path),
                    None,
                    "objective.max_escape_days",
                    f"expected a positive bound for objective {scn.objective.kind!r}",
                )
            ]
        )
    cache: dict[int, StudyResult] = {}

    def at(n: int) -> StudyResult:
        if n not in cache:
            s = dataclasses.replace(
                scn,
                vehicle=dataclasses.replace(scn.vehicle, n_storage_units=n),
                objective=dataclasses.replace(scn.objective, kind="min_time"),
            )
            cache[n] = solve_perigee(s, cat)
            progress(f"  {n} units: {cache[n].status}, {cache[n].summary.get('escape_days', float('nan')):.1f} d")
        return cache[n]

    def meets(n: int) -> bool:
        r = at(n)
        return r.status != "error" and "escape_days" in r.summary and r.summary["escape_days"] <= bound

    lo, hi = -1, max(scn.vehicle.n_storage_units, 1)
    while not meets(hi):
        if hi >= scn.choices.n_storage_max:
            return _infeasible(
                scn,
                f"no storage count up to {hi} escapes within {bound:g} days "
                f"(with {hi}: {at(hi).summary.get('escape_days', float('nan')):.1f} d)",
                t0,
            )
        lo, hi = hi, min(2 * hi, scn.choices.n_storage_max)
    interpolate = True
    while hi - lo > 1:
        n = _next_count(lo, hi, at, bound) if interpolate else None
        guessed, before = n is not None, hi - lo
        n = (lo + hi) // 2 if n is None else n
        lo, hi = (lo, n) if meets(n) else (n, hi)
        # an interpolation that does not halve the bracket hands the next step to bisection
        interpolate = not guessed or hi - lo <= before // 2
    best = at(hi)
    key, unit = OBJECTIVE_UNITS[scn.objective.kind]
    best.summary.update(
        objective=scn.objective.kind, objective_value=best.summary[key], objective_unit=unit, max_escape_days=bound
    )
    best.scenario = scn.name
    best.sections["solver"] = {**best.sections.get("solver", {}), "storage_counts_tried": sorted(cache)}
    return best


def _next_count(lo: int, hi: int, at, bound: float) -> int | None:
    """The count to try next between a failing ``lo`` and a meeting ``hi``: where the escape
    time, linear in 1/n, reaches the bound (None when ``lo`` has no escape time to
    interpolate from). The minimum escape time of a fixed-power schedule falls nearly as
    a + b/n with the storage count: on the 250-day min-cells scenario 13, 20 and 28 cells
    give b = 2448 and 2436 d between neighbours, so the first interpolation from 13 and 28
    lands on the answer, 16, and the search solves 4 counts where bisection solved 6."""
    if lo < 1 or "escape_days" not in at(lo).summary:
        return None
    t_lo, t_hi = at(lo).summary["escape_days"], at(hi).summary["escape_days"]
    if not t_lo > bound >= t_hi:
        return None
    x = 1 / lo + (bound - t_lo) / (t_hi - t_lo) * (1 / hi - 1 / lo)
    return min(max(math.ceil(1 / x), lo + 1), hi - 1)


def solve_perigee(
    scn: Scenario,
    cat: Catalog,
    *,
    log_dir=None,
    progress=lambda s: None,
    policy: str = "optimal",
    validate: bool = True,
    **_,
) -> StudyResult:
    """Optimal variable thrust at perigee (seed 000 Sec V): one burn per orbit.

    ``policy="forward"`` flies the forward policy instead of the NLP optimum (the largest
    feasible burn every orbit: feasible, and a few per cent slower; what a Monte Carlo
    sample of a design flies, at a millisecond a flight instead of seconds)."""
    if scn.objective.kind in ("min_cells", "min_volume"):
        return smallest_storage(scn, cat, progress)
    t0 = time.perf_counter()
    veh = assemble(scn, cat)
    r0, rf = scn.orbit.r0_m, scn.orbit.target_m
    # Idealized impulsive perigee burns: the delta-V is exactly v_p(r0, rf) - v_c(r0),
    # whatever the schedule, so the propellant follows from the rocket equation.
    dv = float(perigee_velocity(r0, rf) - circular_velocity(r0))
    mg = propellant_margins(scn, cat)
    m0, m_prop = initial_mass(scn, veh, dv, mg)
    prob = perigee_problem(scn, veh, m0)
    eclipse = ellipse_eclipse(scn)
    if policy == "forward" and scn.orbit.eclipse != "ephemeris":
        # a sample's thousands of orbits at one perigee: the shadow tabulated in apogee,
        # once per process for every sample of the same orbit
        eclipse = _forward_eclipse(r0, rf, scn.orbit.beta_rad)
    objective = scn.objective.kind if scn.objective.kind in ("min_propellant", "min_dose") else "min_time"
    surrogate = dose_surrogate(scn, r0, rf) if objective == "min_dose" else None
    try:
        if policy == "forward":
            greedy = perigee_solver.simulate_greedy(prob, eclipse)
            sol = perigee_solver.PerigeeSolve(greedy, len(greedy["tau"]), greedy)
        else:
            sol = perigee_solver.optimize(
                prob,
                eclipse,
                objective=objective,
                log_dir=log_dir,
                dose=surrogate,
                max_iter=scn.solver.max_iter,
                tol=scn.solver.tol,
                progress=progress,
            )
    except ValueError as exc:
        return _infeasible(scn, f"perigee thrusting: {exc}", t0)
    if sol.status != "optimal":
        return StudyResult(scn.name, "escape", "error", message=sol.message, wall_s=time.perf_counter() - t0)
    s = sol.solution
    n = len(s["tau"])
    used = m0 - s["m"][-1]
    binding, lines, carried = propellant_check(scn, veh, mg, used, m_prop, tol=1e-6)
    # The bus must also ride through every eclipse on the battery.
    short = np.flatnonzero(s["e_b"] < veh.bus_power_W * s["t_e"])
    if short.size:
        k = short[np.argmax(veh.bus_power_W * s["t_e"][short] - s["e_b"][short])]
        binding.append(
            Binding(
                "battery through eclipse (bus)",
                float(veh.bus_power_W * s["t_e"][k]),
                float(s["e_b"][k]),
                "J",
                f"from orbit {short[0] + 1}, worst at orbit {k + 1}",
            )
        )
    bud = budgets(veh, carried, float(s["p"].max()))
    binding += budget_bindings(scn, veh, bud)
    ecl0 = float(eclipse(np.array([r0]), np.array([r0]), np.array([0.0]))[0])
    P0 = float(2 * np.pi * np.sqrt(r0**3 / K.MU_EARTH))
    schedule = {
        "orbit": np.arange(n + 1),
        "t_s": np.concatenate([[0.0], s["t"]]),
        "power_W": np.concatenate([[0.0], s["p"]]),
        "duration_s": np.concatenate([[0.0], s["tau"]]),
        "r_p_m": np.full(n + 1, r0),
        "r_a_m": np.concatenate([[r0], s["r_a"]]),
        "mass_kg": np.concatenate([[m0], s["m"]]),
        "battery_J": np.concatenate([[prob.storage.capacity(0)], s["e_b"]]),
        "eclipse_s": np.concatenate([[ecl0], s["t_e"]]),
        "sun_s": np.concatenate([[P0 - ecl0], s["t_s"]]),
    }
    greedy = sol.greedy
    summary = {
        "strategy": "perigee",
        "objective": scn.objective.kind,
        "escape_days": s["T"] / K.DAY,
        "orbits": n,
        "propellant_kg": used,
        "propellant_loaded_kg": m_prop,
        "m0_kg": m0,
        "mf_kg": float(s["m"][-1]),
        "dose_krad": None,
        "dv_kms": dv / 1e3,
        "n_storage_units": veh.n_storage,
        "storage_volume_U": veh.storage_volume_U,
        "propellant_volume_U": veh.propellant_volume_U(used),
        "burn_min_max": float(s["tau"].max() / 60),
        "burn_min_min": float(s["tau"].min() / 60),
        "power_W_min": float(s["p"].min()),
        "power_W_max": float(s["p"].max()),
        "escape_days_full_last_orbit": (s["t"][-1] + s["P"][-1]) / K.DAY,
        "propulsion_volume_U": veh.storage_volume_U + veh.propellant_volume_U(used),
        "greedy_escape_days": greedy["T"] / K.DAY,
        "greedy_orbits": len(greedy["tau"]),
    }
    if surrogate is not None:
        summary["surrogate_trapped_krad"] = float(np.sum(surrogate(s["r_a"]))) / 1e3
        summary["surrogate_max_log_error"] = surrogate.max_log_error
    solver = {
        "ipopt_iterations": sol.iterations,
        "ipopt_wall_s": sol.solver_s,
        "build_s": sol.build_s,
        "solves": len(sol.runs),
        "total_s": sol.total_s,
        "probes": sol.probes,
    }
    check = validate_perigee(prob, s) if validate else None
    return _result(
        scn,
        "infeasible" if binding else "optimal",
        summary,
        schedule,
        binding,
        {"budgets": bud, "propellant_budget": lines, "solver": solver, "validation": check},
        {"perigee": sol, "problem": prob},
        t0,
    )


TRADE_CASES = (("beta 0 (worst case)", "worst-case", 0.0), ("beta 90 (terminator)", "beta", 90.0))
"""Sun geometries of the battery-size trade: (label, eclipse model, beta in degrees)."""


def battery_trade(
    scn: Scenario, cat: Catalog, cells=(5, 10, 20, 28, 40), cases=TRADE_CASES, progress=lambda s: None
) -> list[dict]:
    """Seed 000 Fig. 13: minimum escape time against battery size, for several Sun geometries.

    Every point is a full perigee optimization of ``scn`` with the cell count and eclipse
    geometry replaced; infeasible designs are kept with their binding constraint.
    """
    import dataclasses

    rows = []
    for label, eclipse, beta in cases:
        for n in cells:
            s = dataclasses.replace(
                scn,
                vehicle=dataclasses.replace(scn.vehicle, n_storage_units=n),
                orbit=dataclasses.replace(scn.orbit, eclipse=eclipse, beta_deg=beta),
            )
            r = solve_perigee(s, cat)
            progress(f"  battery trade {label}, {n} cells: {r.status}")
            veh_cell = cat.energy_storage[scn.vehicle.storage]
            rows.append(
                {
                    "case": label,
                    "cells": n,
                    "storage_volume_U": n * veh_cell.volume_U,
                    "status": r.status,
                    "escape_days": r.summary.get("escape_days"),
                    "orbits": r.summary.get("orbits"),
                    "propellant_kg": r.summary.get("propellant_kg"),
                    "reason": r.message,
                    "result": r,
                }
            )
    return rows


def solve(scn: Scenario, cat: Catalog, **options) -> StudyResult:
    """Solve one escape scenario by its strategy."""
    if scn.strategy.kind == "perigee":
        return solve_perigee(scn, cat, **options)
    if scn.strategy.battery_limited:
        return solve_battery_limited(scn, cat)
    return solve_spiral(scn, cat, validate=options.get("validate", True))
