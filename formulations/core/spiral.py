"""Constant-thrust tangential spiral (seed 000 Sec III.B, Eq. 1). SI units.

With tangential thrust and a slowly changing near-circular orbit, Eq. 1
``dr/dt = 2 a sqrt(r^3/mu)`` is the same statement as ``d(sqrt(mu/r))/dt = -a``: the
circular speed falls by exactly the accumulated thrust acceleration. With constant
power the mass falls linearly, so the whole spiral has a closed form:

* delta-V ``= sqrt(mu/r0) - sqrt(mu/rf)`` (6.96 km/s from 500 km to the SOI),
* final mass from the rocket equation, escape time ``= m_prop / mdot``,
* orbits ``N = integral dt / P(r) = integral v^3 / (2 pi mu) dt``, integrated numerically.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from formulations.core.constants import MU_EARTH
from formulations.core.orbits import circular_velocity
from formulations.core.propulsion import exhaust_velocity, mass_flow


@dataclass(frozen=True)
class Spiral:
    """A constant-power spiral from r0 to rf.

    Attributes:
        dv: delta-V, m/s.
        t_f: time to reach rf, s.
        m_f: final mass, kg.
        propellant: propellant used, kg.
        orbits: revolutions flown.
        t, r, m: sampled time (s), radius (m) and mass (kg) histories.
    """

    dv: float
    t_f: float
    m_f: float
    propellant: float
    orbits: float
    t: np.ndarray
    r: np.ndarray
    m: np.ndarray


def spiral_dv(r0, rf, mu=MU_EARTH):
    """Delta-V of a tangential low-thrust spiral between circular radii, m/s (Eq. 1 integrated)."""
    return circular_velocity(r0, mu) - circular_velocity(rf, mu)


def spiral(r0, rf, m0, delta, p, isp_s, pointing_error_rad=0.0, mu=MU_EARTH, samples=4001) -> Spiral:
    """Constant-power tangential spiral from circular radius r0 to rf.

    Args:
        r0, rf: initial and final radius, m.
        m0: initial mass, kg.
        delta: mass flow per power, kg/J (Eq. 4).
        p: thrust power, W.
        isp_s: specific impulse, s.
        pointing_error_rad: thrust pointing error, rad; only ``cos`` of it accelerates.
    """
    c = exhaust_velocity(isp_s) * np.cos(pointing_error_rad)  # useful exhaust velocity
    v0 = circular_velocity(r0, mu)
    dv = float(spiral_dv(r0, rf, mu))
    mdot = float(mass_flow(delta, p))
    m_f = m0 * np.exp(-dv / c)
    t_f = (m0 - m_f) / mdot
    # Sample uniformly in u = ln(m0/m), where v = v0 - c u is linear (dense early on,
    # where orbits are short and most revolutions are flown).
    u = np.linspace(0.0, dv / c, samples)
    m = m0 * np.exp(-u)
    t = (m0 - m) / mdot
    v = v0 - c * u
    r = mu / v**2
    rate = v**3 / (2.0 * np.pi * mu)  # revolutions per second, 1/P
    orbits = float(np.trapezoid(rate, t))
    return Spiral(dv=dv, t_f=float(t_f), m_f=float(m_f), propellant=float(m0 - m_f), orbits=orbits, t=t, r=r, m=m)


def per_orbit(sp: Spiral, mu=MU_EARTH) -> dict[str, np.ndarray]:
    """The spiral sampled at the start of every revolution (row 0 is the initial state).

    Returns arrays ``orbit``, ``t`` (s), ``r`` (m), ``m`` (kg) and ``period`` (s, of the
    circular orbit at that radius).
    """
    v = np.sqrt(mu / sp.r)
    rate = v**3 / (2.0 * np.pi * mu)
    revs = np.concatenate([[0.0], np.cumsum(0.5 * (rate[1:] + rate[:-1]) * np.diff(sp.t))])
    k = np.arange(0, int(np.floor(revs[-1])) + 1)
    t = np.interp(k, revs, sp.t)
    m = np.interp(k, revs, sp.m)
    r = np.interp(k, revs, sp.r)
    return {"orbit": k, "t": t, "r": r, "m": m, "period": 2.0 * np.pi * np.sqrt(r**3 / mu)}


LIMITS = ("thruster maximum", "energy balance (Eq. 8)", "battery depth of discharge (Eq. 10)")


def battery_limited_spiral(
    r0,
    rf,
    m0,
    delta,
    isp_s,
    p_min,
    p_max,
    p_solar,
    p_bus,
    capacity,
    eclipse,
    cos_loss=1.0,
    mu=MU_EARTH,
    max_orbits=100_000,
):
    """Constant thrust at the largest power each orbit allows (seed 000 Sec IV.C).

    Orbit by orbit, the thrust power is the largest that the energy balance with thrust
    all orbit (Eq. 8) and the eclipse flown on the battery (Eq. 10) allow, capped by the
    thruster; the orbit stays near-circular and the circular speed falls by the rocket
    equation's delta-V over the orbit (Eq. 1). The period is taken at mid-orbit.

    Args:
        capacity: ``capacity(k)``, usable battery energy at cycle k, J.
        eclipse: ``eclipse(r, t)``, shadow time of the circular orbit of radius r at time t, s
            (called in time order).

    Returns:
        Per-orbit arrays ``t`` (s, start), ``r`` (m, start), ``m`` (kg, start), ``p`` (W),
        ``P`` (s, time flown this orbit), ``t_e``, ``e_b``, ``limit`` (index into LIMITS),
        and ``T`` (escape time, s).

    Raises:
        ValueError: when an orbit allows less than ``p_min`` (no constant thrust possible).
    """
    from formulations.core.energy import max_constant_power
    from formulations.core.orbits import period

    c = float(exhaust_velocity(isp_s)) * cos_loss
    v_f = float(circular_velocity(rf, mu))
    r, m, t = float(r0), float(m0), 0.0
    rows = {k: [] for k in ("t", "r", "m", "p", "P", "t_e", "e_b", "limit")}
    for k in range(1, max_orbits + 1):
        P = float(period(r, mu))
        t_e = float(eclipse(r, t))
        e_b = float(capacity(k))
        caps = (p_max, p_solar * (P - t_e) / P - p_bus, e_b / t_e - p_bus if t_e > 0 else np.inf)
        p = float(max_constant_power(e_b, p_solar, p_bus, P - t_e, t_e, p_max))
        if p < p_min:
            raise ValueError(
                f"orbit {k}: the largest constant thrust the energy constraints allow "
                f"({p:.3g} W) is below the thruster minimum {p_min:g} W "
                f"({LIMITS[int(np.argmin(caps))]} binds)"
            )
        v = float(circular_velocity(r, mu))
        mdot = delta * p
        # Mid-orbit period: one fixed-point step on the radius reached halfway.
        v_half = v - c * np.log(m / (m - mdot * P / 2))
        P = float(period(mu / v_half**2, mu))
        m_end = m - mdot * P
        v_end = v - c * np.log(m / m_end)
        done = v_end <= v_f
        if done:
            m_end = m * np.exp(-(v - v_f) / c)
            P = (m - m_end) / mdot
        for key, val in zip(rows, (t, r, m, p, P, t_e, e_b, int(np.argmin(caps)))):
            rows[key].append(val)
        t += P
        if done:
            out = {key: np.asarray(val) for key, val in rows.items()}
            out["T"], out["m_f"] = t, m_end
            return out
        r, m = mu / v_end**2, m_end
    raise ValueError(f"target not reached in {max_orbits} orbits")
