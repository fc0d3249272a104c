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
