"""Earth-escape studies of seed 000: constant-thrust spirals (and, later, perigee thrusting).

The constant-thrust spiral is closed-form (:mod:`formulations.core.spiral`); this module
assembles the vehicle, runs it, checks the energy constraints of every orbit along the
way (Eqs. 8 and 10 of seed 000, with Eq. 11 battery fade) and writes the result document.
"""

from __future__ import annotations

import time

import numpy as np

from formulations.core import constants as K
from formulations.core.eclipse import eclipse_duration
from formulations.core.energy import degradation_factor
from formulations.core.propulsion import exhaust_velocity
from formulations.core.spiral import per_orbit, spiral
from sizing.catalog import Catalog
from sizing.results import Binding, StudyResult
from sizing.scenario import Scenario
from sizing.vehicle import Vehicle, assemble


def battery_capacity(veh: Vehicle, cycles):
    """Usable storage after ``cycles`` full cycles, J: bus battery plus extra units.

    The bus battery is a Li-ion pack and fades with the Eq. 11 shape of the catalog's
    Li-ion cell (read normalized, :func:`formulations.core.energy.degradation_factor`);
    units without degradation data (ultracapacitors) keep their capacity.
    """
    def fade(unit):
        if unit is None or not unit.degrades:
            return 1.0
        return degradation_factor(cycles, unit.deg_A_J, unit.deg_B_per_cycle, unit.deg_C_J)

    return veh.bus_battery_J * fade(veh.bus_cell) + veh.storage_energy_J * fade(veh.storage)


def initial_mass(scn: Scenario, veh: Vehicle, dv: float) -> tuple[float, float]:
    """(m0, propellant loaded), kg: the scenario's m0 if given, else dry + propellant."""
    c = float(exhaust_velocity(veh.performance.isp_s)) * np.cos(np.radians(scn.strategy.pointing_error_deg))
    if scn.vehicle.m0_kg > 0:
        m0 = scn.vehicle.m0_kg
        m_prop = scn.vehicle.propellant_kg or m0 * (1 - np.exp(-dv / c))
        return m0, m_prop
    if scn.vehicle.propellant_kg > 0:
        return veh.dry_mass_kg + scn.vehicle.propellant_kg, scn.vehicle.propellant_kg
    m0 = veh.dry_mass_kg * np.exp(dv / c)
    return m0, m0 - veh.dry_mass_kg


def solve_spiral(scn: Scenario, cat: Catalog) -> StudyResult:
    """Constant-thrust tangential spiral at the scenario's power."""
    t0 = time.perf_counter()
    veh = assemble(scn, cat)
    p = scn.strategy.power_W
    lo, hi = veh.thruster.power_range_W
    r0 = K.R_EARTH + scn.orbit.altitude_km * 1e3
    rf = scn.orbit.target_radius_km * 1e3
    err = np.radians(scn.strategy.pointing_error_deg)
    dv_nominal = float(np.sqrt(K.MU_EARTH / r0) - np.sqrt(K.MU_EARTH / rf))
    m0, m_prop = initial_mass(scn, veh, dv_nominal)
    sp = spiral(r0, rf, m0, veh.performance.delta_kg_per_J, p, veh.performance.isp_s, err)
    rows = per_orbit(sp)
    beta = np.radians(0.0 if scn.orbit.eclipse == "worst-case" else scn.orbit.beta_deg)
    t_e = eclipse_duration(rows["r"], beta)
    t_s = rows["period"] - t_e
    e_b = battery_capacity(veh, rows["orbit"])
    p_n, p_s = scn.power.bus_W, scn.power.solar_W
    # Eq. 8 with thrust all orbit, and Eq. 10: the eclipse is flown on the battery.
    balance = p_s * t_s - (p + p_n) * (t_s + t_e)
    eclipse_draw = (p + p_n) * t_e
    binding: list[Binding] = []
    orbit = rows["orbit"]
    for name, used, limit in (
        ("energy balance (Eq. 8)", (p + p_n) * (t_s + t_e), p_s * t_s),
        ("battery depth of discharge (Eq. 10)", eclipse_draw, e_b),
    ):
        bad = np.flatnonzero(used > limit * (1 + 1e-12))
        if bad.size:
            k = bad[np.argmax((used - limit)[bad])]
            binding.append(Binding(name, float(used[k]), float(limit[k]), "J",
                                   f"from orbit {int(orbit[bad[0]])}, worst at orbit {int(orbit[k])}"))
    if not lo <= p <= hi:
        binding.append(Binding("thrust power range", p, hi if p > hi else lo, "W"))
    if m_prop + 1e-9 < sp.propellant:
        binding.append(Binding("propellant", sp.propellant, m_prop, "kg"))
    m_total = m0
    if m_total > veh.mass_limit_kg:
        binding.append(Binding(f"mass ({veh.form_factor.name}, {scn.vehicle.mass_limit})", m_total,
                               veh.mass_limit_kg, "kg"))
    status = "infeasible" if binding else "optimal"
    n = len(rows["orbit"])
    schedule = {
        "orbit": rows["orbit"], "t_s": rows["t"], "power_W": np.where(rows["orbit"] > 0, p, 0.0),
        "duration_s": np.where(rows["orbit"] > 0, rows["period"], 0.0),
        "r_p_m": rows["r"], "r_a_m": rows["r"], "mass_kg": rows["m"], "battery_J": e_b,
        "eclipse_s": t_e, "sun_s": t_s,
    }
    assert all(len(v) == n for v in schedule.values())
    summary = {
        "strategy": "constant", "power_W": p, "dv_kms": sp.dv / 1e3,
        "escape_days": sp.t_f / K.DAY, "orbits": sp.orbits, "propellant_kg": sp.propellant,
        "m0_kg": m0, "mf_kg": sp.m_f, "dose_krad": None,
        "min_energy_balance_J": float(balance.min()),
        "min_battery_margin_J": float((e_b - eclipse_draw).min()),
        "beta_deg": float(np.degrees(beta)),
    }
    msg = "; ".join(b.describe() for b in binding)
    return StudyResult(scn.name, "escape", status, summary, schedule, binding=binding,
                       message=msg, wall_s=time.perf_counter() - t0,
                       artifacts={"spiral": sp, "rows": rows})


def solve(scn: Scenario, cat: Catalog, **_) -> StudyResult:
    """Solve one escape scenario."""
    if scn.strategy.kind == "constant" and not scn.strategy.battery_limited:
        return solve_spiral(scn, cat)
    return StudyResult(scn.name, "escape", "error",
                       message=f"strategy {scn.strategy.kind!r}"
                               f"{' (battery-limited)' if scn.strategy.battery_limited else ''} "
                               "is not implemented yet")
