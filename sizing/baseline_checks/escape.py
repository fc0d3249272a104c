"""Checks of seed 000 (Earth escape): spiral, eclipse, battery and sensitivity numbers."""

from __future__ import annotations

import numpy as np

from formulations.core import constants as K
from formulations.core.eclipse import beta_no_eclipse, radius_no_eclipse
from formulations.core.spiral import spiral, spiral_dv
from sizing.baseline_checks.framework import CheckSet, Context, Outcome

check = CheckSet()

R0 = K.R_EARTH + 500e3
M0_TABLE3 = 5.0  # kg: 3U standard limit; with 2.5 kg of propellant Table 3 implies m0 near 5 kg


def _cat(ctx: Context):
    return ctx.catalog.performance("CAT", "I2")


def _spiral(ctx: Context, p: float, err_deg: float = 0.0):
    perf = _cat(ctx)
    return ctx.cached(
        f"spiral:{p}:{err_deg}",
        lambda: spiral(R0, K.R_SOI, M0_TABLE3, perf.delta_kg_per_J, p, perf.isp_s, np.radians(err_deg)),
    )


@check("esc.dv_spiral_500km", "closed")
def _dv(ctx):
    return Outcome(
        float(spiral_dv(R0, K.R_SOI)) / 1e3, "sqrt(mu/r0) - sqrt(mu/r_SOI): Eq. 1 integrated for tangential thrust"
    )


@check("esc.soi_radius", "input")
def _soi(ctx):
    return Outcome(K.R_SOI / 1e3, "the escape target the model uses (the constant R_SOI)")


def _table3_days(p, paper_days):
    def fn(ctx):
        sp = _spiral(ctx, p)
        perf = _cat(ctx)
        days = sp.t_f / K.DAY
        # The time of a constant-power burn is m_prop / (delta p) whatever the trajectory.
        delta_needed = sp.propellant / (paper_days * K.DAY * p)
        return Outcome(
            days,
            (
                f"t = m_prop / (delta p) = {sp.propellant:.3f} kg / ({perf.delta_kg_per_J * 1e6 * p:.3f} mg/s) "
                f"= {days:.1f} d for any trajectory model (m0 {M0_TABLE3} kg, Isp {perf.isp_s:g} s). "
                f"The paper's {paper_days} d needs delta = {delta_needed * 1e6:.5f} mg/(W s) "
                f"({(delta_needed / perf.delta_kg_per_J - 1) * 100:.1f} % above the stated 0.1 mg/s at 10 W), "
                f"or {paper_days * K.DAY * p * perf.delta_kg_per_J:.2f} kg of propellant; Table 3 itself scales as 1/p."
            ),
            explained=True,
        )

    return fn


def _table3_orbits(p, paper_orbits, paper_days):
    def fn(ctx):
        sp = _spiral(ctx, p)
        rate_model = sp.orbits / (sp.t_f / K.DAY)
        return Outcome(
            sp.orbits,
            (
                f"integral of dt / P(r) along the closed-form spiral: {sp.orbits:.0f} orbits in "
                f"{sp.t_f / K.DAY:.1f} d ({rate_model:.3f} per day; the paper's {paper_orbits} in "
                f"{paper_days} d is {paper_orbits / paper_days:.3f} per day): the deviation follows the "
                f"escape-time deviation (same mass-flow discrepancy)"
            ),
            explained=abs(rate_model / (paper_orbits / paper_days) - 1) < 0.03,
        )

    return fn


for _p, _d, _n in ((10, 269, 1322), (20, 134, 681), (25, 108, 545)):
    check(f"esc.t3_{_p}w_days", "closed")(_table3_days(_p, _d))
    check(f"esc.t3_{_p}w_orbits", "closed")(_table3_orbits(_p, _n, _d))


@check("esc.t3_prop", "closed")
def _t3_prop(ctx):
    sp = _spiral(ctx, 10)
    return Outcome(sp.propellant, f"m0 (1 - exp(-dV / (g0 Isp))) with m0 {M0_TABLE3} kg, the same for every power")


@check("esc.text_10w_days", "closed")
def _text_10w(ctx):
    out = _table3_days(10, 259)(ctx)
    return Outcome(out.model, "quoted from ref [26]; " + out.note, explained=True)


@check("esc.delta_10w", "input")
def _delta(ctx):
    return Outcome(_cat(ctx).delta_kg_per_J * 10 * 1e6, "thruster_propellants.csv CAT/I2 delta times 10 W")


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
    return Outcome(
        se,
        (
            f"the paper's own cell (15 W h, 0.05 kg, Sec IV.C) stores {se:.0f} W h/kg; "
            "the 200 W h/kg of Sec III.D is the survey average of ref [39], not this cell"
        ),
        explained=True,
    )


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
        return Outcome(
            inc,
            (
                f"cos loss in the rocket equation (m0 {M0_TABLE3} kg, 10 W; the same at any power): "
                f"+{inc:.4f} %. The paper's figure is 1/cos({err_deg} deg) - 1 = {fixed_mass:.4f} %, the "
                f"delta-V budget growing by 1/cos at fixed mass"
                + (", which rounds to the printed value" if agrees else "")
                + "; burning the extra propellant makes the craft lighter, so the time grows less"
            ),
            explained=agrees,
        )

    return fn


for _e, _pct in ((1, 0.02), (10, 1.5), (20, 6.4)):
    check(f"esc.attitude_err_{_e}deg", "closed")(_pointing(_e, _pct))


@check("veh.bus_battery", "input")
def _bus_batt(ctx):
    from sizing.scenario import VehicleSpec

    return Outcome(VehicleSpec().bus_battery_Wh, "scenario default vehicle.bus_battery_Wh")


# ----------------------------------------------------------------- eclipses (Sec IV.B, IV.D)


@check("esc.sso_beta60_alt", "closed")
def _sso_alt(ctx):
    r = float(radius_no_eclipse(np.radians(60.0)))
    return Outcome((r - K.R_EARTH) / 1e3, "R_E / sin(60 deg) - R_E: the lowest circular orbit without eclipse")


@check("esc.sso_beta60_days", "closed")
def _sso_days(ctx):
    perf = _cat(ctx)
    r1 = float(radius_no_eclipse(np.radians(60.0)))
    sp = spiral(R0, r1, 5.0, perf.delta_kg_per_J, 10, perf.isp_s, samples=3)
    delta_31 = sp.propellant / (31 * K.DAY * 10)
    return Outcome(
        sp.t_f / K.DAY,
        (
            f"10 W spiral from 500 km to the no-eclipse radius ({(r1 - K.R_EARTH) / 1e3:.0f} km altitude), m0 5 kg "
            f"(Fig. 10): dV {sp.dv:.0f} m/s, {sp.propellant * 1e3:.0f} g, {sp.t_f / K.DAY:.1f} d. 31 d would need "
            f"delta = {delta_31 * 1e6:.4f} mg/(W s), {delta_31 / perf.delta_kg_per_J:.2f} of the stated value; "
            "thrusting only in sunlight (23 % eclipse at beta 60) gives 19.7 d, still short of 31"
        ),
        explained=True,
    )


@check("esc.no_eclipse_alt_beta0", "closed")
def _no_eclipse_beta0(ctx):
    umbra = K.R_EARTH * K.AU / (6.957e8 - K.R_EARTH)  # apex of the Earth's umbra cone
    return Outcome(
        (umbra - K.R_EARTH) / 1e3,
        (
            "the paper gives a lower bound ('greater than 100,000 km'). At beta 0 a cylindrical shadow never ends; "
            f"the conical umbra ends {(umbra - K.R_EARTH) / 1e3:,.0f} km up, beyond the SOI: consistent with the "
            "bound, and eclipses last the whole escape"
        ),
        explained=umbra - K.R_EARTH > 100_000e3,
    )


# ----------------------------------------------------------------- battery-limited constant thrust


def _battery_case(name, key, paper_years=None):
    def fn(ctx):
        res = ctx.study(name)
        s = res.summary
        if key == "escape_years":
            note = (
                f"largest feasible constant power each orbit (Eqs. 8, 10), beta 0, cylindrical shadow, "
                f"{s['orbits_limited_by']['energy balance (Eq. 8)']} orbits limited by Eq. 8 and "
                f"{s['orbits_limited_by']['battery depth of discharge (Eq. 10)']} by Eq. 10"
            )
            if s["battery_limited_from_years"] is not None:
                note += f", the battery binding from {s['battery_limited_from_years']:.2f} yr (paper: after 0.3 yr)"
            explained = False
            if name == "escape-battery-25wh":
                lo, hi = _battery_with_eclipse_cutoff(ctx, res, 100e6), _battery_with_eclipse_cutoff(ctx, res, 200e6)
                note += (
                    f". The cylindrical shadow never ends at beta 0, so the eclipse grows to "
                    f"{res.schedule['eclipse_s'][-1] / 3600:.1f} h near the SOI and Eq. 10 throttles the thrust "
                    f"to {s['power_min_W']:.1f} W. Taking the paper's statement that eclipses vanish above "
                    f"100,000 km (Sec IV.B) instead gives {lo:.3f} yr, above 200,000 km {hi:.3f} yr: "
                    f"the paper's {paper_years} yr lies between"
                )
                explained = lo < paper_years < hi
            return Outcome(s["escape_years"], note, explained)
        return Outcome(s[key], f"scenario {name}")

    return fn


def _battery_with_eclipse_cutoff(ctx, res, cutoff_alt):
    from formulations.core.eclipse import eclipse_duration
    from formulations.core.spiral import battery_limited_spiral

    s = res.summary
    e = s["storage_Wh"] * K.WH
    run = battery_limited_spiral(
        R0,
        K.R_SOI,
        s["m0_kg"],
        _cat(ctx).delta_kg_per_J,
        _cat(ctx).isp_s,
        3,
        300,
        30,
        3,
        lambda k: e,
        lambda r, t: eclipse_duration(r, 0.0) if r - K.R_EARTH < cutoff_alt else 0.0,
    )
    return run["T"] / K.YEAR


check("esc.batt25_years", "simulated", studies=("escape-battery-25wh",))(
    _battery_case("escape-battery-25wh", "escape_years", 0.51)
)
check("esc.batt25_m0", "input", studies=("escape-battery-25wh",))(_battery_case("escape-battery-25wh", "m0_kg"))
check("esc.batt25_mf", "simulated", studies=("escape-battery-25wh",))(_battery_case("escape-battery-25wh", "mf_kg"))
check("esc.batt85_years", "simulated", studies=("escape-battery-85wh",))(
    _battery_case("escape-battery-85wh", "escape_years", 0.45)
)
check("esc.batt85_m0", "input", studies=("escape-battery-85wh",))(_battery_case("escape-battery-85wh", "m0_kg"))
check("esc.batt85_mf", "simulated", studies=("escape-battery-85wh",))(_battery_case("escape-battery-85wh", "mf_kg"))


# ----------------------------------------------------------------- perigee thrusting, 28 cells


P28 = "escape-perigee-28cells"


def perigee_dv_bound(r_p=R0, r_target=K.R_SOI):
    """Smallest delta-V that reaches the target apogee from the circular orbit, m/s.

    A single tangential impulse at perigee is the two-body minimum for raising the apogee
    from a circular orbit; finite burns only add gravity losses.
    """
    from formulations.core.orbits import circular_velocity, perigee_velocity

    return float(perigee_velocity(r_p, r_target) - circular_velocity(r_p))


@check("esc.perigee28_days", "simulated", studies=(P28,))
def _p28_days(ctx):
    r = ctx.study(P28)
    s = r.summary
    v = r.sections["validation"]
    return Outcome(
        s["escape_days"],
        (
            f"minimum-time NLP, {s['orbits']} burns (the smallest feasible number), to apogee at the SOI; "
            f"{s['escape_days_full_last_orbit']:.1f} d counting the whole last orbit. The forward policy (largest "
            f"burn every orbit) takes {s['greedy_escape_days']:.1f} d. Re-flown with finite burns: "
            f"{v['escape_days']:.1f} d ({v['time_rel_diff'] * 100:+.1f} %, {v['extra_burns']} extra burns)"
        ),
    )


@check("esc.perigee28_orbits", "simulated", studies=(P28,))
def _p28_orbits(ctx):
    s = ctx.study(P28).summary
    return Outcome(s["orbits"], "burns (= battery cycles) of the minimum-time solution, from the solve")


@check("esc.perigee28_prop", "simulated", studies=(P28,))
def _p28_prop(ctx):
    s = ctx.study(P28).summary
    c = _cat(ctx).isp_s * K.G0
    dv = perigee_dv_bound()
    bound = s["m0_kg"] * (1 - np.exp(-dv / c))
    implied = -c * np.log(1 - 1.35 / s["m0_kg"])
    return Outcome(
        s["propellant_kg"],
        (
            f"impulsive perigee burns need dV = v_p(r_p, r_SOI) - v_c(r_p) = {dv:.0f} m/s whatever the schedule, a "
            f"two-body lower bound, so m0 {s['m0_kg']} kg needs at least {bound:.3f} kg. The paper's 1.35 kg gives "
            f"only {implied:.0f} m/s, {(1 - implied / dv) * 100:.0f} % short of the bound"
        ),
        explained=1.35 < bound,
    )


@check("esc.perigee28_prop_volume", "simulated", studies=(P28,))
def _p28_pvol(ctx):
    s = ctx.study(P28).summary
    rho = ctx.catalog.propellants["I2"].density_kg_m3
    return Outcome(
        s["propellant_volume_U"],
        (
            f"{s['propellant_kg']:.3f} kg at {rho:g} kg/m3; the paper's 0.27 U is 1.35 kg at 5000 kg/m3, and "
            f"its 1.35 kg violates the delta-V bound (see esc.perigee28_prop)"
        ),
        explained=s["propellant_kg"] > 1.35,
    )


@check("esc.perigee28_total_volume", "simulated", studies=(P28,))
def _p28_tvol(ctx):
    r = ctx.study(P28)
    b = r.sections["budgets"]["volume_U"]
    s = r.summary
    base = b["used"] - s["storage_volume_U"] - s["propellant_volume_U"]
    return Outcome(
        b["used"],
        (
            f"Table 1 rows {base:.2f} U + 28 cells {s['storage_volume_U']:.2f} U + propellant "
            f"{s['propellant_volume_U']:.3f} U = {b['used']:.2f} U, over the 3.28 U of a 3U by {-b['margin']:.2f} U. "
            f"The paper's 2.88 U adds 1.12 U and 0.27 U to its printed 1.49 U, which is not the sum of its rows "
            f"(veh.t1_total_volume)"
        ),
        explained=abs(base - 1.99) < 1e-6,
    )


@check("esc.perigee28_total_mass", "simulated", studies=(P28,))
def _p28_tmass(ctx):
    r = ctx.study(P28)
    b = r.sections["budgets"]["mass_kg"]
    s = r.summary
    return Outcome(
        b["used"],
        (
            f"Table 1 rows 3.42 kg + 28 cells 1.40 kg + {s['propellant_kg']:.3f} kg of propellant "
            f"= {b['used']:.2f} kg; "
            f"the paper's 5.78 kg is 3.03 + 1.40 + 1.35, its printed Table 1 total and its propellant below the "
            f"delta-V bound. The trajectory flies the paper's m0 of 5.78 kg"
        ),
        explained=True,
    )


@check("esc.t4_perigee_thrust_minutes_max", "simulated", studies=(P28,))
def _t4_burn(ctx):
    s = ctx.study(P28).summary
    return Outcome(s["burn_min_max"], f"longest burn of the 28-cell solution (shortest {s['burn_min_min']:.1f} min)")


@check("esc.t4_perigee_power_min", "simulated", studies=(P28,))
def _t4_pmin(ctx):
    s = ctx.study(P28).summary
    return Outcome(
        s["power_W_min"],
        (
            f"lowest power of the 28-cell solution ({s['power_W_max']:.0f} W at most). Where only the energy balance "
            "(Eq. 8) binds, burn power and duration enter through their product alone, so any power with the same "
            "energy gives the same escape time: the paper's 50 W is one member of that family; the suite breaks "
            "the tie toward the shortest burn, as the short-burn idealization assumes"
        ),
        explained=True,
    )


@check("esc.t4_perigee_prop_batt_mass", "simulated", studies=(P28,))
def _t4_pb_mass(ctx):
    s = ctx.study(P28).summary
    cells = s["n_storage_units"] * ctx.catalog.energy_storage["18650 Li-ion"].mass_kg
    return Outcome(s["propellant_kg"] + cells, f"propellant {s['propellant_kg']:.3f} kg + 28 cells {cells:.2f} kg")


@check("esc.t4_perigee_prop_batt_volume", "simulated", studies=(P28,))
def _t4_pb_vol(ctx):
    s = ctx.study(P28).summary
    return Outcome(s["propellant_volume_U"] + s["storage_volume_U"], "propellant volume + 28 cells")


@check("esc.t4_const_prop_batt_volume", "simulated", studies=("escape-spiral-10w",))
def _t4_c_vol(ctx):
    s = ctx.study("escape-spiral-10w").summary
    rho = ctx.catalog.propellants["I2"].density_kg_m3
    return Outcome(s["propellant_kg"] / rho / 1e-3, "spiral propellant volume, no extra cells")


# ----------------------------------------------------------------- radiation (Table 4, Sec VI)


def _dose_variant(ctx, name, **changes) -> float:
    """The dose of a solved study recomputed with other radiation settings, krad."""
    import dataclasses

    from sizing.studies.escape import dose

    def make():
        scn = ctx.scenario(name)
        scn = dataclasses.replace(scn, radiation=dataclasses.replace(scn.radiation, **changes))
        return dose(scn, ctx.study(name).schedule)["dose_krad"]

    ctx.study(name)
    return ctx.cached(f"dose:{name}:{sorted(changes.items())}", make, study=name)


def _dose_check(name, paper):
    def fn(ctx):
        r = ctx.study(name)
        rad = r.sections["radiation"]
        note = (
            f"{rad['models']}, behind {rad['shield_mil']:g} mil: trapped {rad['trapped_krad']:.2f} krad "
            f"(exposure ends at escape, day {r.summary['escape_days']:.0f}) + solar protons "
            f"{rad['solar_proton_krad']:g} krad. The paper used AGI's APEXRAD"
        )
        explained = False
        if abs(rad["dose_krad"] / paper - 1) > 0.10:
            lo = _dose_variant(ctx, name, electron_solar="min", proton_solar="min")
            hi = _dose_variant(ctx, name, electron_solar="max", proton_solar="max")
            note += (
                f". The paper does not state the solar-cycle phase: AE8/AP8 at solar minimum give "
                f"{lo:.2f} krad ({(lo / paper - 1) * 100:+.1f} %), both at maximum {hi:.2f} krad"
            )
            explained = abs(lo / paper - 1) <= 0.10
            if r.summary.get("strategy") == "perigee":
                w90 = _dose_variant(ctx, name, arg_perigee_deg=90.0)
                note += (
                    f"; the perigee over the pole instead of the equator gives {w90:.2f} krad. No "
                    f"setting we can compute reaches {paper} krad; the ordering of the three "
                    "approaches matches the paper"
                )
        return Outcome(rad["dose_krad"], note, explained)

    return fn


check("esc.t4_dose_const_10w", "simulated", studies=("escape-spiral-10w",))(_dose_check("escape-spiral-10w", 5.0))
check("esc.t4_dose_const_25w", "simulated", studies=("escape-spiral-25w-sso",))(
    _dose_check("escape-spiral-25w-sso", 3.1)
)
check("esc.t4_dose_perigee", "simulated", studies=("escape-perigee-28cells",))(
    _dose_check("escape-perigee-28cells", 2.1)
)


@check("esc.solar_proton_dose", "input")
def _solar_dose(ctx):
    from sizing.scenario import Radiation

    return Outcome(
        Radiation().solar_proton_krad, "scenario default radiation.solar_proton_krad, added to the trapped dose"
    )
