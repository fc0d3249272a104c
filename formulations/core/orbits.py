"""Two-body orbit relations (seed 000 Sec III.B). SI units: m, s, m/s."""

from __future__ import annotations

import math

import numpy as np

from formulations.core.constants import MU_EARTH


def circular_velocity(r, mu=MU_EARTH):
    """Circular orbit speed ``sqrt(mu/r)``, m/s."""
    return np.sqrt(mu / np.asarray(r, dtype=float))


def period(a, mu=MU_EARTH):
    """Orbital period ``2 pi sqrt(a^3/mu)``, s (seed 000 Sec IV.B)."""
    return 2.0 * np.pi * np.sqrt(np.asarray(a, dtype=float) ** 3 / mu)


def perigee_velocity(r_p, r_a, mu=MU_EARTH):
    """Speed at perigee of the ellipse (r_p, r_a), m/s (vis-viva; Eqs. 5-6 of seed 000)."""
    r_p = np.asarray(r_p, dtype=float)
    r_a = np.asarray(r_a, dtype=float)
    return np.sqrt(2.0 * mu * r_a / (r_p * (r_p + r_a)))


def apogee_after_burn(r_p, v_p, mu=MU_EARTH):
    """Apogee radius reached with perigee speed ``v_p`` at radius ``r_p``, m.

    The root ``r_a* >= r_p`` of Eq. 7 of seed 000,
    ``r_a^2 (v_p^2/2 - mu/r_p) + r_a mu - (v_p r_p)^2 / 2 = 0``,
    written as ``r_a = r_p^2 v_p^2 / (2 mu - r_p v_p^2)`` (the other root is r_p).
    Returns inf at or past escape speed.
    """
    if isinstance(r_p, float) and isinstance(v_p, float):
        pass  # one burn, as a perigee flight asks a few times an orbit: no array round trip
    else:
        r_p, v_p = np.asarray(r_p, dtype=float), np.asarray(v_p, dtype=float)
    den = 2.0 * mu - r_p * v_p**2
    return _over_or_inf(r_p**2 * v_p**2, den)


def _over_or_inf(num, den):
    """``num / den`` where ``den > 0``, else inf (floats or arrays)."""
    if isinstance(den, float):
        return num / den if den > 0 else math.inf
    with np.errstate(divide="ignore"):
        return np.where(den > 0, num / np.where(den > 0, den, 1.0), np.inf)


def semi_major_axis(r_p, r_a):
    return 0.5 * (np.asarray(r_p, dtype=float) + np.asarray(r_a, dtype=float))


def specific_energy(r, v, mu=MU_EARTH):
    """Specific orbital energy ``v^2/2 - mu/r``, J/kg (Eq. 5 of seed 000)."""
    return 0.5 * np.asarray(v, dtype=float) ** 2 - mu / np.asarray(r, dtype=float)
