"""Checks of seed 000 (Earth escape): spiral, eclipse, battery and sensitivity numbers."""

from __future__ import annotations

import numpy as np

from formulations.core import constants as K
from formulations.core.eclipse import beta_no_eclipse
from formulations.core.spiral import spiral, spiral_dv
from sizing.baselines import Context, Outcome, check, pending

R0 = K.R_EARTH + 500e3
M0_TABLE3 = 5.0  # kg: 3U standard limit; with 2.5 kg of propellant Table 3 implies m0 near 5 kg


def _cat(ctx: Context):
    return ctx.catalog.performance("CAT", "I2")


def _spiral(ctx: Context, p: float, err_deg: float = 0.0):
    perf = _cat(ctx)
    return ctx.cached(f"spiral:{p}:{err_deg}", lambda: spiral(
        R0, K.R_SOI, M0_TABLE3, perf.delta_kg_per_J, p, perf.isp_s, np.radians(err_deg)))


@check("esc.dv_spiral_500km", "closed")
def _dv(ctx):
    return Outcome(float(spiral_dv(R0, K.R_SOI)) / 1e3,
                   "sqrt(mu/r0) - sqrt(mu/r_SOI): Eq. 1 integrated for tangential thrust")


@check("esc.soi_radius", "input")
def _soi(ctx):
    return Outcome(K.R_SOI / 1e3, "formulations.core.constants.R_SOI, the escape target")


def _table3_days(p, paper_days):
    def fn(ctx):
        sp = _spiral(ctx, p)
        perf = _cat(ctx)
        days = sp.t_f / K.DAY
        # The time of a constant-power burn is m_prop / (delta p) whatever the trajectory.
        delta_needed = sp.propellant / (paper_days * K.DAY * p)
        return Outcome(days, (
            f"t = m_prop / (delta p) = {sp.propellant:.3f} kg / ({perf.delta_kg_per_J * 1e6 * p:.3f} mg/s) "
            f"= {days:.1f} d for any trajectory model (m0 {M0_TABLE3} kg, Isp {perf.isp_s:g} s). "
            f"The paper's {paper_days} d needs delta = {delta_needed * 1e6:.5f} mg/(W s) "
            f"({(delta_needed / perf.delta_kg_per_J - 1) * 100:.1f} % above the stated 0.1 mg/s at 10 W), "
            f"or {paper_days * K.DAY * p * perf.delta_kg_per_J:.2f} kg of propellant; Table 3 itself scales as 1/p."
        ), explained=True)
    return fn


def _table3_orbits(p, paper_orbits, paper_days):
    def fn(ctx):
        sp = _spiral(ctx, p)
        rate_model = sp.orbits / (sp.t_f / K.DAY)
        return Outcome(sp.orbits, (
            f"integral of dt / P(r) along the closed-form spiral: {sp.orbits:.0f} orbits in "
            f"{sp.t_f / K.DAY:.1f} d ({rate_model:.3f} per day; the paper's {paper_orbits} in "
            f"{paper_days} d is {paper_orbits / paper_days:.3f} per day): the deviation follows the "
            f"escape-time deviation (same mass-flow discrepancy)"
        ), explained=abs(rate_model / (paper_orbits / paper_days) - 1) < 0.03)
    return fn


for _p, _d, _n in ((10, 269, 1322), (20, 134, 681), (25, 108, 545)):
    check(f"esc.t3_{_p}w_days", "closed")(_table3_days(_p, _d))
    check(f"esc.t3_{_p}w_orbits", "closed")(_table3_orbits(_p, _n, _d))


@check("esc.t3_prop", "closed")
def _t3_prop(ctx):
    sp = _spiral(ctx, 10)
    return Outcome(sp.propellant, f"m0 (1 - exp(-dV / (g0 Isp))) with m0 {M0_TABLE3} kg, "
                                  "the same for every power")


@check("esc.text_10w_days", "closed")
def _text_10w(ctx):
    out = _table3_days(10, 259)(ctx)
    return Outcome(out.model, "quoted from ref [26]; " + out.note, explained=True)


@check("esc.delta_10w", "input")
def _delta(ctx):
    return Outcome(_cat(ctx).delta_kg_per_J * 10 * 1e6,
                   "thruster_propellants.csv CAT/I2 delta times 10 W")


@check("esc.isp_cat", "input")
def _isp(ctx):
    return Outcome(_cat(ctx).isp_s, "thruster_propellants.csv CAT/I2")


@check("esc.beta_eclipse_threshold_500km", "closed")
def _beta_thr(ctx):
    return Outcome(float(np.degrees(beta_no_eclipse(R0))), "asin(R_E / r) for a 500 km circular orbit")


def _cell(ctx):
    return ctx.catalog.energy_storage["18650 Li-ion"]


@check("esc.cell_energy", "input")
def _cell_energy(ctx):
    return Outcome(_cell(ctx).energy_J / K.WH, "energy_storage.csv 18650 Li-ion")


@check("esc.cell_mass", "input")
def _cell_mass(ctx):
    return Outcome(_cell(ctx).mass_kg, "energy_storage.csv 18650 Li-ion")


@check("esc.cells_per_u", "input")
def _cells_per_u(ctx):
    return Outcome(1.0 / _cell(ctx).volume_U, "1 / (0.04 U per cell)")


@check("esc.batt_model_a", "input")
def _a(ctx):
    return Outcome(_cell(ctx).deg_A_J / 1e3, "energy_storage.csv deg_A_kJ (Eq. 11)")


@check("esc.batt_model_b", "input")
def _b(ctx):
    return Outcome(_cell(ctx).deg_B_per_cycle, "energy_storage.csv deg_B_per_cycle (Eq. 11)")


@check("esc.batt_model_c", "input")
def _c(ctx):
    return Outcome(_cell(ctx).deg_C_J / 1e3, "energy_storage.csv deg_C_kJ (Eq. 11)")


@check("esc.liion_specific_energy", "closed")
def _liion_se(ctx):
    c = _cell(ctx)
    se = c.energy_J / K.WH / c.mass_kg
    return Outcome(se, (f"the paper's own cell (15 W h, 0.05 kg, Sec IV.C) stores {se:.0f} W h/kg; "
                        "the 200 W h/kg of Sec III.D is the survey average of ref [39], not this cell"),
                   explained=True)


@check("esc.ultracap_specific_energy", "input")
def _uc_se(ctx):
    u = ctx.catalog.energy_storage["Ultracapacitor"]
    return Outcome(u.energy_J / K.WH / u.mass_kg, "energy_storage.csv Ultracapacitor energy / mass")


@check("esc.perigee_power_min", "input")
def _pmin(ctx):
    return Outcome(ctx.catalog.thrusters["CAT"].power_range_W[0], "thrusters.csv CAT power_min_W")


@check("esc.perigee_power_max", "input")
def _pmax(ctx):
    return Outcome(ctx.catalog.thrusters["CAT"].power_range_W[1], "thrusters.csv CAT power_max_W")


@check("esc.perigee_solar", "input")
def _solar(ctx):
    from sizing.scenario import Power

    return Outcome(Power().solar_W, "scenario default power.solar_W")


@check("esc.perigee_bus", "input")
def _bus(ctx):
    from sizing.scenario import Power

    return Outcome(Power().bus_W, "scenario default power.bus_W")


def _pointing(err_deg, paper_pct):
    def fn(ctx):
        base = _spiral(ctx, 10).t_f
        t = _spiral(ctx, 10, err_deg).t_f
        inc = (t / base - 1) * 100
        fixed_mass = (1 / np.cos(np.radians(err_deg)) - 1) * 100
        digits = len(str(paper_pct).replace(".", "").lstrip("0"))
        agrees = float(f"{fixed_mass:.{digits}g}") == paper_pct
        return Outcome(inc, (
            f"cos loss in the rocket equation (m0 {M0_TABLE3} kg, 10 W; the same at any power): "
            f"+{inc:.4f} %. The paper's figure is 1/cos({err_deg} deg) - 1 = {fixed_mass:.4f} %, the "
            f"delta-V budget growing by 1/cos at fixed mass"
            + (", which rounds to the printed value" if agrees else "")
            + "; burning the extra propellant makes the craft lighter, so the time grows less"),
            explained=agrees)
    return fn


for _e, _pct in ((1, 0.02), (10, 1.5), (20, 6.4)):
    check(f"esc.attitude_err_{_e}deg", "closed")(_pointing(_e, _pct))


@check("veh.bus_battery", "input")
def _bus_batt(ctx):
    from sizing.scenario import Vehicle

    return Outcome(Vehicle().bus_battery_Wh, "scenario default vehicle.bus_battery_Wh")


pending("issue 3 (Earth escape)",
        "esc.no_eclipse_alt_beta0", "esc.sso_beta60_days", "esc.sso_beta60_alt",
        "esc.batt25_years", "esc.batt25_m0", "esc.batt25_mf", "esc.batt85_years", "esc.batt85_m0",
        "esc.batt85_mf", "esc.perigee28_days", "esc.perigee28_orbits", "esc.perigee28_prop",
        "esc.perigee28_prop_volume", "esc.perigee28_total_volume", "esc.perigee28_total_mass",
        "esc.t4_perigee_thrust_minutes_max", "esc.t4_perigee_power_min",
        "esc.t4_perigee_prop_batt_mass", "esc.t4_perigee_prop_batt_volume",
        "esc.t4_const_prop_batt_volume", "esc.t4_dose_const_10w", "esc.t4_dose_const_25w",
        "esc.t4_dose_perigee", "esc.solar_proton_dose")
