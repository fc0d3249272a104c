"""Low-thrust and impulsive maneuver budgets (seed 002 Secs 4.1.1, 4.3.1). SI units."""

from __future__ import annotations

import numpy as np


def edelbaum_plane_change(v0, di_rad):
    """Low-thrust plane change at constant radius, m/s (Eq. 11 of seed 002, Edelbaum 1961).

    ``dV = V0 sqrt(2 - 2 cos(pi/2 di))``: with thrust out of plane and its direction
    flipped every half revolution, the plane rotates as if by (pi/2) di impulsively.

    Args:
        v0: circular speed, m/s.
        di_rad: inclination change, rad.
    """
    return v0 * np.sqrt(2.0 - 2.0 * np.cos(0.5 * np.pi * np.asarray(di_rad, dtype=float)))


def stage_payload(m0, dv, isp_s, structure_fraction, g0):
    """Payload a kick stage delivers, kg (Eq. 12 of seed 002 as written).

    ``m_payload = (1 - structure_fraction) m0 / exp(dv / (Isp g0))``: the paper applies
    the structure fraction as a factor on the delivered mass.
    """
    return (1.0 - structure_fraction) * m0 / np.exp(dv / (isp_s * g0))


def stage_payload_exact(m0, dv, isp_s, structure_fraction, g0):
    """Payload of a kick stage whose dry structure is a fraction of its initial mass, kg.

    The stage (structure ``s m0`` plus propellant) and the payload start at ``m0``; after
    the burn ``m0 exp(-dv / (Isp g0))`` is left, of which ``s m0`` is structure.
    """
    return m0 * np.exp(-dv / (isp_s * g0)) - structure_fraction * m0


def lifetime_budget(m_arrival, prop_arrival, dv_plane, dv_sk_per_year, c):
    """Plane change then yearly station keeping on the propellant left (seed 002 Sec 4.1.1).

    Args:
        m_arrival: mass on arrival in lunar orbit, kg; prop_arrival: propellant left, kg.
        dv_plane: plane-change delta-V, m/s; dv_sk_per_year: station-keeping delta-V, m/s/yr.
        c: exhaust velocity, m/s.
    Returns:
        dict: plane-change propellant (kg), propellant left after it (kg), first-year
        station-keeping propellant (kg/yr) and the lifetime (yr) until the propellant is gone,
        each burn on the actual mass at that point (rocket equation).
    """
    m_pc = m_arrival * (1 - np.exp(-dv_plane / c))
    left = prop_arrival - m_pc
    m1 = m_arrival - m_pc
    sk_year = m1 * (1 - np.exp(-dv_sk_per_year / c))
    # Mass after t years of station keeping: m1 exp(-dv_sk t / c); the propellant runs out at
    # m1 - left, so t = c ln(m1 / (m1 - left)) / dv_sk.
    life = c * np.log(m1 / (m1 - left)) / dv_sk_per_year if left > 0 else 0.0
    return {
        "plane_change_prop_kg": float(m_pc),
        "prop_after_plane_change_kg": float(left),
        "sk_prop_kg_per_year": float(sk_year),
        "lifetime_years": float(life),
    }


def lifetime_from_wet_mass(m0, m_dry, dv_transfer, dv_plane, dv_sk_per_year, c, log=np.log):
    """Years of station keeping a satellite of wet mass ``m0`` (kg) keeps after the transfer
    and the plane change (seed 002 Sec 4.1.1), all burns on the actual mass:
    ``m0 exp(-(dv_transfer + dv_plane + t dv_sk) / c) = m_dry`` solved for t.

    Same budget as :func:`lifetime_budget` with the transfer as a delta-V (m/s; a transfer
    of mass ratio m_f/m_0 is ``c ln(m_0/m_f)``). ``log`` may be Pyomo's, so that the sizing
    block writes this formula, not a copy. Negative when the propellant does not last.
    """
    return (c * (log(m0) - log(m_dry)) - dv_transfer - dv_plane) / dv_sk_per_year
