"""Checks of seed 002: thruster table, efficiencies, PBRFBP constants, link and maneuvers."""

from __future__ import annotations

import math

import numpy as np

from formulations.core import constants as K
from formulations.core.link import max_distance
from formulations.core.maneuvers import edelbaum_plane_change, stage_payload, stage_payload_exact
from formulations.core.orbits import circular_velocity
from formulations.core.propulsion import (
    ECR_EFFICIENCIES,
    ecr_resonance_field,
    efficiency_decomposition,
    thruster_efficiency,
)
from sizing.baseline_checks.framework import CheckSet, Context, NotEvaluated, Outcome

check = CheckSet()

_T2 = {"ecra": "ECRA ONERA", "bit1": "BIT-1 BUSEK", "ifm": "IFM 350 Nano", "rft": "Phase 4 RFT", "tile": "Tile 5000 AS"}


def _t2(key):
    def fn(ctx: Context):
        t = ctx.catalog.thrusters[_T2[key]]
        eta = float(thruster_efficiency(t.thrust_nom_N, t.mdot_nom_kg_s, t.power_nom_W)) * 100
        note = (
            f"Eq. 1 with Table 2's T {t.thrust_nom_N * 1e3:g} mN, mdot {t.mdot_nom_kg_s * 1e6:g} mg/s, "
            f"P {t.power_nom_W:g} W"
        )
        explained = False
        if key == "ifm":
            # The row is not self-consistent: T / mdot is not g0 Isp.
            v_from_isp = K.G0 * t.isp_s
            eta_isp = t.thrust_nom_N * v_from_isp / (2 * t.power_nom_W) * 100
            note += (
                f" gives {eta:.1f} %. The row is inconsistent: T/mdot = "
                f"{t.thrust_nom_N / t.mdot_nom_kg_s:.0f} m/s but g0 Isp = {v_from_isp:.0f} m/s; "
                f"with T g0 Isp / (2 P) instead, {eta_isp:.1f} %. The printed 16.4 % lies between"
            )
            explained = min(eta, eta_isp) < 16.4 < max(eta, eta_isp)
        return Outcome(eta, note, explained)

    return fn


for _k in _T2:
    check(f"lun.t2_{_k}_eff", "closed")(_t2(_k))


@check("lun.eff_now", "closed")
def _eff_now(ctx):
    m, e, d = ECR_EFFICIENCIES["now (ONERA ECRA)"]
    eta = efficiency_decomposition(m, e, d) * 100
    return Outcome(
        eta,
        (
            f"Eq. 2: {m:g} x {e:g} x {d:g}^2 = {eta:.1f} %; the paper's 'around 17 %' is the "
            f"measured total of ref [17], and Table 2's ECRA row gives "
            f"{float(thruster_efficiency(1e-3, 1e-7, 30)) * 100:.1f} %"
        ),
        explained=True,
    )


@check("lun.eff_future", "closed")
def _eff_future(ctx):
    m, e, d = ECR_EFFICIENCIES["projected"]
    eta = efficiency_decomposition(m, e, d) * 100
    return Outcome(
        eta,
        f"Eq. 2: {m:.2f} x {e:.2f} x {d:.2f}^2 = {eta:.1f} %; the paper writes '~30 %'",
        explained=abs(eta - 30) < 1.5,
    )


@check("lun.ecr_field", "closed")
def _ecr(ctx):
    return Outcome(float(ecr_resonance_field(2.45e9)) * 1e4, "B = 2 pi f m_e / e at 2.45 GHz, in gauss")


@check("lun.pbrfbp_mu", "closed")
def _mu(ctx):
    return Outcome(K.MU_MOON / K.MU_EARTH_MOON, "GM_Moon / (GM_Earth + GM_Moon)")


@check("lun.pbrfbp_ms", "input")
def _ms(ctx):
    return Outcome(K.PBRFBP_MS, "constants.PBRFBP_MS (used by the dynamics)")


@check("lun.pbrfbp_rho", "closed")
def _rho(ctx):
    return Outcome(K.AU / K.DU, "1 AU / DU")


@check("lun.pbrfbp_ws", "closed")
def _ws(ctx):
    ws = np.sqrt((1 + K.PBRFBP_MS) / K.PBRFBP_RHO**3) - 1
    return Outcome(float(ws), "sqrt((1 + m_s) / rho^3) - 1: the Sun's mean motion in the rotating frame")


@check("lun.du", "input")
def _du(ctx):
    return Outcome(K.DU, "constants.DU")


@check("lun.tu_days", "closed")
def _tu(ctx):
    tu = np.sqrt(K.DU**3 / K.MU_EARTH_MOON) / K.DAY
    return Outcome(float(tu), "sqrt(DU^3 / (G (M_E + M_M))), in days")


def _link_d():
    return float(max_distance(10.0, 0.0, 0.0, -160.0, 5.0, 1575.42e6))


@check("con.link_max_distance", "closed")
def _link(ctx):
    return Outcome(_link_d() / 1e3, "Eq. 10 solved for d: 10 dBW, isotropic, -160 dBW + 5 dB margin, L1")


@check("con.link_max_radius", "closed")
def _link_r(ctx):
    return Outcome((_link_d() + K.R_MOON) / 1e3, "lunar radius + the link distance (satellite at the user's zenith)")


@check("con.v0", "closed")
def _v0(ctx):
    return Outcome(float(circular_velocity(4000e3, K.MU_MOON)) / 1e3, "sqrt(GM_Moon / 4000 km)")


@check("con.plane_change_factor", "closed")
def _pc_factor(ctx):
    return Outcome(float(edelbaum_plane_change(1.0, np.radians(60.0))), "Eq. 11 for di = 60 deg, over V0")


@check("con.plane_change_dv", "closed")
def _pc_dv(ctx):
    v0 = float(circular_velocity(4000e3, K.MU_MOON))
    return Outcome(float(edelbaum_plane_change(v0, np.radians(60.0))) / 1e3, "Eq. 11 with V0 at 4000 km")


@check("con.sk_dv_per_year", "closed")
def _sk_dv(ctx):
    v0 = float(circular_velocity(4000e3, K.MU_MOON))
    return Outcome(float(edelbaum_plane_change(v0, np.radians(2.0))), "Eq. 11 for 2 deg per year")


@check("con.constellation_mass", "closed")
def _con_mass(ctx):
    return Outcome(24 * 6.5, "24 satellites at the 6.5 kg wet limit")


@check("con.mass_per_launch", "closed")
def _per_launch(ctx):
    as_printed = float(stage_payload(0.4 * 400, 1200, 300, 0.2, 9.8))
    exact = float(stage_payload_exact(0.4 * 400, 1200, 300, 0.2, 9.8))
    return Outcome(
        as_printed,
        (
            f"Eq. 12 as printed, 0.8 x 0.4 x 400 kg / exp(1200 / (300 x 9.8)) = "
            f"{as_printed:.1f} kg; the paper's 76 kg does not follow from it. Counting "
            f"the 20 % as stage structure of the initial mass, m0 exp(-dV / c) - 0.2 m0 = "
            f"{exact:.1f} kg, 2 % under 76 kg: the paper's number is the latter "
            "model, rounded up"
        ),
        explained=exact < 76 < as_printed,
    )


@check("con.walker", "input")
def _walker(ctx):
    return Outcome("60:24/4/1", "scenario lps-constellation flies this pattern")


_NOT_RUN = (
    "not in this run: scenario {name} is not in the default report (`sizing report --all` adds it; "
    "`sizing solve {name}` runs it alone, with the transfers it continues from)"
)
TABLE3_CASES = {"3kg": ("lunar-transfer-3kg", 3.0), "65kg": ("lunar-transfer-6p5kg", 6.5)}
"""Seed 002 Table 3's cases: the baseline ids' ``lun.t3_<case>_*`` part, the scenario and m0 (kg)."""


TABLE3_PAPER_TIME = {"3kg": "lunar-transfer-3kg-paper-time", "65kg": "lunar-transfer-6p5kg-paper-time"}
"""The Table 3 cases also solved at the paper's own time of flight. When that
transfer is in the run and verified, the case's ``mf_m0`` record compares it, like with like,
and names the free-time optimum in its note; otherwise the free-time one, as before."""


def table3_paper(catalog, case: str) -> dict[str, float]:
    """The paper's Table 3 row of ``case`` from the baselines: ``dv0`` km/s, ``days``, ``mf_m0``."""
    return {k: float(catalog.baselines[f"lun.t3_{case}_{k}"].value) for k in ("dv0", "days", "mf_m0")}


def _verified(ctx: Context, name: str):
    """The study ``name`` if it is in this run and verified, else None."""
    if not ctx.computed(name) and not ctx.in_default_run(name):
        return None
    r = ctx.study(name)
    return r if r.status in ("optimal", "feasible") else None


def _t3(case: str, key: str):
    name = TABLE3_CASES[case][0]
    paper_time = TABLE3_PAPER_TIME.get(case) if key == "mf_m0" else None

    def fn(ctx: Context):
        paper_mf = table3_paper(ctx.catalog, case)["mf_m0"]
        timed = _verified(ctx, paper_time) if paper_time else None
        if timed is not None:
            return _t3_paper_time(ctx, case, timed, _verified(ctx, name))
        if not ctx.computed(name) and not ctx.in_default_run(name):
            return Outcome(None, _NOT_RUN.format(name=name))
        r = ctx.study(name)
        s = r.summary
        if r.status not in ("optimal", "feasible"):
            # a transfer that fails its verification is not a number in a table: open, with why
            return Outcome(None, f"scenario {name}: {r.status}: {r.message}")
        model = {"dv0": s["dv0_kms"], "days": s["transfer_days"], "mf_m0": s["mf_m0"]}[key]
        dv_paper = K.G0 * s["isp_s"] * math.log(1.0 / paper_mf)
        note = (
            f"scenario {name}: multi-phase Hermite-Simpson NLP refined to {s['mesh_segments']} segments in "
            f"{s['mesh_passes']} passes from the {s.get('start', 'built-in guess')}; m_f/m_0 "
            f"{s['mf_m0']:.4f} (paper {paper_mf}), {s['transfer_days']:.1f} d, dV0 {s['dv0_kms']:.4f} km/s; "
            f"verified segment by segment (DOP853): largest jumps {s['max_position_jump_km']:.2g} km and "
            f"{s['max_velocity_jump_ms']:.2g} m/s, correction delta-V {s['correction_dv_ms']:.2g} m/s, "
            f"m_f/m_0 moved {s['mf_m0_change_last_refinement']:.1g} on the last every-segment split; thrust "
            f"delta-V {s['thrust_dv_ms']:.0f} m/s against the Jacobi bound {s['thrust_dv_bound_ms']:.0f} m/s"
        )
        if s.get("time_pinned_at_bound") and s.get("mf_m0_gain_per_day_at_bound") is not None:
            # solved with the time fixed at its upper bound (sizing.studies.lunar.time_pinned)
            gain = s["mf_m0_gain_per_day_at_bound"]
            note += f"; the time sits at its {s['transfer_days']:.0f} d upper bound, which " + (
                f"binds (one more day would add {gain:.1g} of m_f/m_0)"
                if s.get("time_bound_binds")
                else "does not bind"
            )
        explained = False
        if s["mf_m0"] > paper_mf:
            note += "; it keeps more mass than the paper's solution: a better verified optimum, it beats Table 3"
            explained = True
        elif key == "days" and (freed := _time_freed(ctx, case, name, s)):
            note += freed
            explained = True
        elif key == "mf_m0":
            note += (
                f"; it keeps {paper_mf - s['mf_m0']:.4f} less of m0 than the paper (thrust delta-V "
                f"{s['thrust_dv_ms']:.0f} m/s against the paper's {dv_paper:.0f} m/s)"
            )
            if dv_paper < s["thrust_dv_bound_ms"]:
                # the measured reason: along this trajectory the paper's ratio is out of reach
                note += (
                    f". The paper's ratio needs {dv_paper:.1f} m/s of thrust, below this trajectory's "
                    f"Jacobi bound of {s['thrust_dv_bound_ms']:.1f} m/s: no transfer with its Jacobi "
                    "change, Sun work and speeds keeps that much; the paper's faster family (its "
                    f"{table3_paper(ctx.catalog, case)['days']:g} d, another Sun phasing) is not built here"
                )
        return Outcome(model, note, explained)

    return fn


def _time_freed(ctx: Context, case: str, name: str, s: dict) -> str | None:
    """Why the free-time transfer ``name`` does not end at the paper's time, where this run
    shows it: ``name`` continues from the case's paper-time transfer (the same trajectory
    family, its optimum with the time freed), that transfer is verified in the run, and
    freeing the time moved it and kept more mass. None otherwise: in a run without the
    paper-time transfer the row stays evaluated, from the free-time one, and open."""
    paper_time = TABLE3_PAPER_TIME.get(case)
    try:
        timed = _verified(ctx, paper_time) if paper_time else None
    except NotEvaluated:  # this run has none (`--scenario lunar-transfer-3kg`)
        return None
    if timed is None:
        return None
    scn = ctx.scenario(name)
    t = timed.summary
    gain = s["mf_m0"] - t["mf_m0"]
    if scn.transfer.continue_from != paper_time or gain <= 0:
        return None
    times = " and ".join(f"{table3_paper(ctx.catalog, c)['days']:g} d" for c in TABLE3_CASES)
    guess = float(ctx.catalog.baselines["lun.guess_days"].value)
    return (
        f"; freed from the paper's {t['transfer_days']:.1f} d ({paper_time}, m_f/m_0 {t['mf_m0']:.4f}), the same "
        f"trajectory family's optimum moves to {s['transfer_days']:.1f} d and keeps {gain:.4f} more of m0: the "
        f"time of a free-time optimum is its family's. The paper's times ({times}) sit within a day of its "
        f"initial guess's {guess:g} d (Sec 3.1); Table 3's mass ratio is compared at the paper's time "
        f"(lun.t3_{case}_mf_m0)"
    )


def _t3_paper_time(ctx: Context, case: str, timed, free) -> Outcome:
    """The ``mf_m0`` record of ``case`` from its verified transfer at the paper's time."""
    paper = table3_paper(ctx.catalog, case)
    s = timed.summary
    dv_paper = K.G0 * s["isp_s"] * math.log(1.0 / paper["mf_m0"])
    note = (
        f"scenario {timed.scenario}, at the paper's {s['transfer_days']:.1f} d: m_f/m_0 {s['mf_m0']:.4f} "
        f"(paper {paper['mf_m0']}), {s['mesh_segments']} segments in {s['mesh_passes']} passes; verified "
        f"segment by segment: largest jumps {s['max_position_jump_km']:.2g} km and "
        f"{s['max_velocity_jump_ms']:.2g} m/s, correction delta-V {s['correction_dv_ms']:.2g} m/s; thrust "
        f"delta-V {s['thrust_dv_ms']:.0f} m/s against the Jacobi bound {s['thrust_dv_bound_ms']:.0f} m/s"
    )
    if free is not None:
        f = free.summary
        note += (
            f"; with the time free in [100, 240] d ({free.scenario}): {f['mf_m0']:.4f} at {f['transfer_days']:.1f} d"
        )
    if s["mf_m0"] > paper["mf_m0"]:
        return Outcome(
            s["mf_m0"], note + "; it keeps more mass than the paper's solution at the same time: it beats Table 3", True
        )
    note += (
        f"; it keeps {paper['mf_m0'] - s['mf_m0']:.4f} less of m0 than the paper at the same time (thrust "
        f"delta-V {s['thrust_dv_ms']:.0f} m/s against the paper's {dv_paper:.0f} m/s)"
    )
    explained = dv_paper < s["thrust_dv_bound_ms"]
    if explained:
        note += (
            f". The paper's ratio needs {dv_paper:.1f} m/s of thrust, below this trajectory's Jacobi bound "
            f"of {s['thrust_dv_bound_ms']:.1f} m/s"
        )
    return Outcome(s["mf_m0"], note, explained)


for _case in TABLE3_CASES:
    for _key in ("dv0", "days", "mf_m0"):
        _studies = (TABLE3_CASES[_case][0],) + (
            (TABLE3_PAPER_TIME[_case],) if _key in ("mf_m0", "days") and _case in TABLE3_PAPER_TIME else ()
        )
        check(f"lun.t3_{_case}_{_key}", "simulated", studies=_studies)(_t3(_case, _key))


@check("lun.guess_days", "simulated", studies=("lunar-transfer-3kg",))
def _guess_days(ctx):
    if not ctx.computed("lunar-transfer-3kg") and not ctx.in_default_run("lunar-transfer-3kg"):
        return Outcome(None, _NOT_RUN.format(name="lunar-transfer-3kg"))
    s = ctx.study("lunar-transfer-3kg").summary
    return Outcome(
        s.get("guess_days"),
        (
            "transfer time of the program's initial guess (ballistic scan arc + "
            "capture law), not the paper's manifold patching; the scan keeps "
            f"the lowest-energy lunar pass, at {s.get('guess_arc_days', float('nan')):.1f} d"
        ),
    )


LPS = "lps-constellation"


def _lps(ctx: Context):
    return ctx.study(LPS).summary


def _lps_input(key, note):
    def fn(ctx):
        return Outcome(getattr(ctx.scenario(LPS).constellation, key), note)

    return fn


check("con.radius", "input", studies=(LPS,))(
    _lps_input("radius_km", "scenario lps-constellation, constellation.radius_km")
)
check("con.min_elev", "input", studies=(LPS,))(
    _lps_input("min_elev_deg", "scenario lps-constellation, constellation.min_elev_deg")
)
check("con.sat_cost", "input", studies=(LPS,))(
    _lps_input("sat_cost_kusd", "scenario input (the paper's estimate, Sec 4.3.2)")
)
check("con.gto_dv0", "input", studies=(LPS,))(_lps_input("dv0_kms", "scenario input constellation.dv0_kms"))


@check("con.min_visible_pole", "simulated", studies=(LPS,))
def _pole(ctx):
    s = _lps(ctx)
    return Outcome(
        s["min_visible_pole"],
        (
            f"fewest satellites above 10 deg at either pole over one period: {s['min_visible_pole']}; "
            "the paper's Fig. 4b "
            f"claims 'at least 5', which the computed minimum satisfies. With the link budget closed at the user, "
            f"only {s['min_usable_pole']} are usable there"
        ),
        explained=s["min_visible_pole"] >= 5,
    )


@check("con.min_visible_anywhere", "simulated", studies=(LPS,))
def _anywhere(ctx):
    s = _lps(ctx)
    return Outcome(
        s["min_visible"],
        (
            f"the requirement is 4 from any point at any time; the 60:24/4/1 pattern at 4000 km gives a minimum of "
            f"{s['min_visible']} (at lat {s['worst_point_lat_deg']:g}, lon {s['worst_point_lon_deg']:g}; mean "
            f"{s['mean_visible']:.1f}). The paper shows only the poles. Usable (link closes): minimum "
            f"{s['min_usable']}, mean {s['mean_usable']:.1f}: a satellite at 10 deg elevation is 3314 km away, "
            "beyond the "
            f"{s['link_max_distance_km']:.0f} km link reach"
        ),
        explained=s["min_visible"] < 4,
    )


@check("con.prop_after_transfer", "closed", studies=(LPS,))
def _prop_transfer(ctx):
    s = _lps(ctx)
    with_table3 = (6.5 - 4.5) - 6.5 * (1 - 0.8668)
    return Outcome(
        s["prop_after_transfer_kg"],
        (
            f"(6.5 - 4.5) kg - 6.5 kg x (1 - m_f/m_0) with m_f/m_0 = {s['transfer_mf_m0']:.4f} from "
            f"{s['transfer_source']}; with Table 3's 0.8668 it is {with_table3:.3f} kg, the paper's figure"
        ),
        explained=abs(with_table3 / 1.134 - 1) < 0.01,
    )


@check("con.plane_change_prop", "closed", studies=(LPS,))
def _pc_prop(ctx):
    s = _lps(ctx)
    c = 1000 * K.G0
    on_launch_mass = 6.5 * (1 - np.exp(-s["plane_change_dv_kms"] * 1e3 / c))
    return Outcome(
        s["plane_change_prop_kg"],
        (
            f"rocket equation on the {s['m_arrival_kg']:.3f} kg on arrival: {s['plane_change_prop_kg']:.3f} kg. The "
            f"paper's 1.01 kg matches the 6.5 kg launch mass instead ({on_launch_mass:.3f} kg)"
        ),
        explained=abs(on_launch_mass / 1.01 - 1) < 0.03,
    )


@check("con.prop_after_plane_change", "closed", studies=(LPS,))
def _pc_left(ctx):
    s = _lps(ctx)
    return Outcome(
        s["prop_after_plane_change_kg"] * 1e3,
        (
            f"{s['prop_after_transfer_kg']:.3f} - {s['plane_change_prop_kg']:.3f} kg; the paper's 124 g is "
            f"1.134 - 1.01 kg, its plane change on the launch mass (con.plane_change_prop)"
        ),
        explained=True,
    )


@check("con.sk_prop_per_year", "closed", studies=(LPS,))
def _sk_prop(ctx):
    s = _lps(ctx)
    c = 1000 * K.G0
    paper_mass = 4.5 + 0.124
    on_paper_mass = paper_mass * (1 - np.exp(-s["sk_dv_ms_per_year"] / c)) * 1e3
    return Outcome(
        s["sk_prop_kg_per_year"] * 1e3,
        (
            f"first year on the mass after the plane change ({s['m_arrival_kg'] - s['plane_change_prop_kg']:.3f} kg). "
            f"On the paper's mass after its plane change (4.5 kg + 124 g) it is {on_paper_mass:.1f} g/yr"
        ),
        explained=abs(on_paper_mass / 28 - 1) < 0.03,
    )


@check("con.lifetime", "closed", studies=(LPS,))
def _life(ctx):
    s = _lps(ctx)
    return Outcome(
        s["lifetime_years"],
        (
            f"{s['prop_after_plane_change_kg'] * 1e3:.0f} g left for station keeping at "
            f"{s['sk_prop_kg_per_year'] * 1e3:.1f} "
            f"g/yr on the actual masses: {s['lifetime_years']:.1f} yr. With the paper's 124 g and 28 g/yr: "
            f"{0.124 / 0.028:.1f} yr, its '4-5 years'"
        ),
        explained=4 <= 0.124 / 0.028 <= 5,
    )


@check("con.constellation_cost", "closed", studies=(LPS,))
def _con_cost(ctx):
    s = _lps(ctx)
    return Outcome(
        s["constellation_cost_musd"],
        "24 satellites x 400 k$; the paper writes 'in the order of $10m'",
        explained=abs(s["constellation_cost_musd"] - 10) <= 0.5,
    )


@check("con.launches", "closed", studies=(LPS,))
def _launches(ctx):
    s = _lps(ctx)
    return Outcome(
        s["launches"],
        (
            f"{s['constellation_mass_kg']:.0f} kg / {s['mass_per_launch_kg']:.1f} kg per launch (third-stage structure "
            "counted on its initial mass), rounded up; with Eq. 12 as printed "
            f"({s['mass_per_launch_eq12_as_printed_kg']:.1f} "
            f"kg) {s['launches_eq12_as_printed']}"
        ),
    )


@check("con.launch_cost", "closed", studies=(LPS,))
def _launch_cost(ctx):
    s = _lps(ctx)
    return Outcome(
        s["launch_cost_musd"],
        (
            f"{s['launches']} launches of the cheapest 400 kg-class vehicle ({s['launch_vehicle']}, Table 5); "
            f"{s['launch_cost_musd_eq12_as_printed']:.0f} M$ with Eq. 12 as printed"
        ),
    )
