"""Checks of seed 002: thruster table, efficiencies, PBRFBP constants, link and maneuvers."""

from __future__ import annotations

import numpy as np

from formulations.core import constants as K
from formulations.core.link import max_distance
from formulations.core.maneuvers import edelbaum_plane_change, stage_payload, stage_payload_exact
from formulations.core.orbits import circular_velocity
from formulations.core.propulsion import efficiency_decomposition, ecr_resonance_field, thruster_efficiency
from sizing.baselines import Context, Outcome, check, pending

_T2 = {"ecra": "ECRA ONERA", "bit1": "BIT-1 BUSEK", "ifm": "IFM 350 Nano", "rft": "Phase 4 RFT",
       "tile": "Tile 5000 AS"}


def _t2(key):
    def fn(ctx: Context):
        t = ctx.catalog.thrusters[_T2[key]]
        eta = float(thruster_efficiency(t.thrust_nom_N, t.mdot_nom_kg_s, t.power_nom_W)) * 100
        note = (f"Eq. 1 with Table 2's T {t.thrust_nom_N * 1e3:g} mN, mdot {t.mdot_nom_kg_s * 1e6:g} mg/s, "
                f"P {t.power_nom_W:g} W")
        explained = False
        if key == "ifm":
            # The row is not self-consistent: T / mdot is not g0 Isp.
            v_from_isp = K.G0 * t.isp_s
            eta_isp = t.thrust_nom_N * v_from_isp / (2 * t.power_nom_W) * 100
            note += (f" gives {eta:.1f} %. The row is inconsistent: T/mdot = "
                     f"{t.thrust_nom_N / t.mdot_nom_kg_s:.0f} m/s but g0 Isp = {v_from_isp:.0f} m/s; "
                     f"with T g0 Isp / (2 P) instead, {eta_isp:.1f} %. The printed 16.4 % lies between")
            explained = min(eta, eta_isp) < 16.4 < max(eta, eta_isp)
        return Outcome(eta, note, explained)
    return fn


for _k in _T2:
    check(f"lun.t2_{_k}_eff", "closed")(_t2(_k))


@check("lun.eff_now", "closed")
def _eff_now(ctx):
    eta = efficiency_decomposition(0.62, 0.38, 0.83) * 100
    return Outcome(eta, (f"Eq. 2: 0.62 x 0.38 x 0.83^2 = {eta:.1f} %; the paper's 'around 17 %' is the "
                         f"measured total of ref [17], and Table 2's ECRA row gives "
                         f"{float(thruster_efficiency(1e-3, 1e-7, 30)) * 100:.1f} %"), explained=True)


@check("lun.eff_future", "closed")
def _eff_future(ctx):
    eta = efficiency_decomposition(0.90, 0.50, 0.83) * 100
    return Outcome(eta, f"Eq. 2: 0.90 x 0.50 x 0.83^2 = {eta:.1f} %; the paper writes '~30 %'",
                   explained=abs(eta - 30) < 1.5)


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
    return Outcome((_link_d() + K.R_MOON) / 1e3,
                   "lunar radius + the link distance (satellite at the user's zenith)")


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
    return Outcome(as_printed, (f"Eq. 12 as printed, 0.8 x 0.4 x 400 kg / exp(1200 / (300 x 9.8)) = "
                                f"{as_printed:.1f} kg; the paper's 76 kg does not follow from it. Counting "
                                f"the 20 % as stage structure of the initial mass, m0 exp(-dV / c) - 0.2 m0 = "
                                f"{exact:.1f} kg, 2 % under 76 kg: the paper's number is the latter "
                                "model, rounded up"), explained=exact < 76 < as_printed)


@check("con.walker", "input")
def _walker(ctx):
    return Outcome("60:24/4/1", "scenario lps-constellation (issue 6) flies this pattern")


pending("issue 5 (lunar transfer)", "lun.t3_3kg_dv0", "lun.t3_3kg_days", "lun.t3_3kg_mf_m0",
        "lun.t3_65kg_dv0", "lun.t3_65kg_days", "lun.t3_65kg_mf_m0", "lun.guess_days")
pending("issue 6 (Lunar Positioning System)", "con.radius", "con.min_elev", "con.min_visible_pole",
        "con.min_visible_anywhere", "con.plane_change_prop", "con.prop_after_transfer",
        "con.prop_after_plane_change", "con.sk_prop_per_year", "con.lifetime", "con.sat_cost",
        "con.constellation_cost", "con.launches", "con.launch_cost", "con.gto_dv0")
