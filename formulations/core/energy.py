"""Energy balance and storage capacity (seed 000 Secs III.C-D). SI units: J, W, s."""

from __future__ import annotations

import numpy as np


def degradation_factor(c, A, B, C, exp=None):
    """Capacity left after ``c`` full cycles as a fraction of new, -.

    Eq. 11 of seed 000 gives ``e_b = A exp(-B c) + C`` in kJ without saying for how
    many cells (A + C = 2800 kJ would be about 52 cells of 15 W h). We read it as the
    shape of the fade, normalized to 1 when new: ``(A exp(-B c) + C) / (A + C)``, and
    scale it by the installed energy of N cells. Pass ``exp=pyo.exp`` (and a Pyomo
    expression for ``c``) to build the same formula in a model.
    """
    if exp is not None:
        return (A * exp(-B * c) + C) / (A + C)
    c = np.asarray(c, dtype=float)
    return (A * np.exp(-B * c) + C) / (A + C)


def cycles_until(fraction, A, B, C):
    """Inverse of :func:`degradation_factor`: the cycle count at which the capacity falls to
    ``fraction`` of new, -. ``inf`` when it never does (fraction at or below the floor
    C / (A + C)), 0 when it is already there (fraction >= 1).

    Eq. 11 is monotone in the cycle count, so "capacity after c cycles >= f" is exactly
    "c <= cycles_until(f)": a bound on the mission length for a given storage size.
    """
    f = np.asarray(fraction, dtype=float)
    inner = ((A + C) * f - C) / A
    with np.errstate(divide="ignore", invalid="ignore"):
        c = -np.log(inner) / B
    return np.where(f >= 1.0, 0.0, np.where(inner <= 0.0, np.inf, c))


def storage_capacity(c, n_units, unit_energy_J, A=None, B=None, C=None):
    """Usable energy of ``n_units`` storage units after ``c`` cycles, J.

    Units without degradation constants (ultracapacitors) keep their capacity.
    """
    base = np.asarray(n_units, dtype=float) * unit_energy_J
    if not A or not B:
        return base * np.ones_like(np.asarray(c, dtype=float))
    return base * degradation_factor(c, A, B, C)


def energy_balance_margin(p_s, t_s, p_t, t_t, p_n, t_e):
    """Energy collected minus used over one orbit, J (Eq. 8 of seed 000; >= 0 feasible)."""
    return p_s * t_s - p_t * t_t - p_n * (t_s + t_e)


def pulse_margin(e_b, p_t, p_n, t_t):
    """Battery energy minus one perigee burn's draw, J (Eq. 9 of seed 000; >= 0 feasible)."""
    return e_b - (p_t + p_n) * t_t


def eclipse_margin(e_b, p_t, p_n, t_e):
    """Battery energy minus one eclipse's draw under constant thrust, J (Eq. 10; >= 0)."""
    return e_b - (p_n + p_t) * t_e


def max_constant_power(e_b, p_s, p_n, t_s, t_e, p_max):
    """Largest constant thrust power one orbit allows, W (Eqs. 8 and 10 of seed 000).

    Thrusting all orbit: ``p_s t_s >= (p_t + p_n)(t_s + t_e)`` (Eq. 8 with t_t = t_s + t_e)
    and the eclipse drawn from the battery ``e_b >= (p_t + p_n) t_e`` (Eq. 10).
    """
    t_s = np.asarray(t_s, dtype=float)
    t_e = np.asarray(t_e, dtype=float)
    balance = p_s * t_s / (t_s + t_e) - p_n
    with np.errstate(divide="ignore"):
        battery = np.where(t_e > 0, np.asarray(e_b, dtype=float) / np.where(t_e > 0, t_e, 1.0) - p_n, np.inf)
    return np.clip(np.minimum(np.minimum(balance, battery), p_max), 0.0, None)
