"""Perigee thrusting, idealized as in seed 000 Sec III.B: one short burn per orbit,
centred at perigee, changes the perigee speed by the rocket equation and leaves the
perigee radius unchanged; the new apogee follows from Eq. 7.

This module holds the per-orbit physics as plain functions and the forward simulation
that flies the *largest feasible burn every orbit*: at power ``p`` the burn lasts as long
as the battery pulse limit (Eq. 9) and the energy balance of the orbit that follows
(Eq. 8) allow. It is the initial guess of the perigee NLP
(:mod:`formulations.orbit_raising`) and the simple policy the optimum must beat.

Orbit k (k = 1..N): burn k at perigee at time ``t_k`` (t_1 = 0), then a coast of one
period ``P_k`` of the new orbit, during which the battery recharges. Escape is reached
on the coast after burn N, at apogee: ``T = t_N + P_N / 2``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from formulations.core.constants import G0, MU_EARTH
from formulations.core.energy import degradation_factor
from formulations.core.orbits import apogee_after_burn, circular_velocity, perigee_velocity, period

EclipseFn = Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]
"""``eclipse(r_p, r_a, t) -> t_e``: shadow time per orbit (s) for orbits starting at t."""


@dataclass(frozen=True)
class Storage:
    """Energy storage: the bus battery plus ``n_units`` extra units, each with the Eq. 11
    fade constants ``(A, B, C)`` (J, 1/cycle, J) of its technology (None: no fade).

    Attributes:
        bus_J: bus battery energy when new, J.
        unit_J: energy of one extra unit when new, J.
        n_units: number of extra units.
    """

    bus_J: float
    unit_J: float
    n_units: float
    bus_fade: tuple[float, float, float] | None
    units_fade: tuple[float, float, float] | None

    def bus_capacity(self, cycles):
        """Bus battery energy after ``cycles`` full cycles, J (Eq. 11 read normalized)."""
        return self.bus_J * _fade(cycles, self.bus_fade)

    def unit_capacity(self, cycles):
        """Energy of one extra unit after ``cycles`` full cycles, J."""
        return self.unit_J * _fade(cycles, self.units_fade)

    def capacity(self, cycles):
        """Usable energy of the whole store after ``cycles`` full cycles, J."""
        return self.bus_capacity(cycles) + self.n_units * self.unit_capacity(cycles)


def _fade(cycles, fade):
    c = np.asarray(cycles, dtype=float)
    return degradation_factor(c, *fade) if fade else np.ones_like(c)


@dataclass(frozen=True)
class PerigeeProblem:
    """Numbers of a perigee-thrusting escape (SI).

    Attributes:
        r_p: perigee radius (the initial circular radius), m.
        r_target: apogee to reach, m.
        m0: initial mass, kg.
        delta: mass flow per power, kg/J (Eq. 4).
        isp_s: specific impulse, s.
        p_min, p_max: thrust power bounds, W.
        p_solar: power collected in sun, W; p_bus: bus power, W.
        storage: the battery.
        tau_max: longest burn, s.
        cos_loss: cos of the thrust pointing error.
    """

    r_p: float
    r_target: float
    m0: float
    delta: float
    isp_s: float
    p_min: float
    p_max: float
    p_solar: float
    p_bus: float
    storage: Storage
    tau_max: float = 3.0 * 3600.0
    cos_loss: float = 1.0
    mu: float = MU_EARTH

    @property
    def c(self) -> float:
        """Useful exhaust velocity, m/s."""
        return G0 * self.isp_s * self.cos_loss

    @property
    def v_target(self) -> float:
        """Perigee speed whose apogee is the target, m/s."""
        return float(perigee_velocity(self.r_p, self.r_target, self.mu))


def burn(prob: PerigeeProblem, m, v_p, p, tau):
    """State after a perigee burn of power p (W) and duration tau (s): (m, v_p, r_a)."""
    m_new = m - prob.delta * p * tau
    v_new = v_p + prob.c * np.log(m / m_new)
    return m_new, v_new, apogee_after_burn(prob.r_p, v_new, prob.mu)


def simulate_greedy(
    prob: PerigeeProblem, eclipse: EclipseFn, power: float | None = None, max_orbits: int = 50_000
) -> dict[str, np.ndarray]:
    """Fly the largest feasible burn at ``power`` (default p_max) every orbit to the target.

    Returns per-burn arrays (index k-1 for burn k): ``t`` (s, time of the burn), ``p`` (W),
    ``tau`` (s), ``m``, ``v_p``, ``r_a`` (after the burn), ``P``, ``t_e``, ``t_s`` (of the
    orbit after the burn), ``e_b`` (capacity at that cycle), and scalars ``T`` (escape
    time, s), ``reached`` (bool).

    Raises:
        ValueError: when an orbit allows no burn at all (the design cannot escape).
    """
    p = prob.p_max if power is None else power
    m, v, r_a, t = prob.m0, float(circular_velocity(prob.r_p, prob.mu)), prob.r_p, 0.0
    out = {k: [] for k in ("t", "p", "tau", "m", "v_p", "r_a", "P", "t_e", "t_s", "e_b")}

    def orbit_after(tau: float):
        """Orbit after a burn of duration tau: m, v_p, r_a, P, t_e, Eq. 8 margin (floats)."""
        m1, v1, ra1 = (float(x) for x in burn(prob, m, v, p, float(tau)))
        P1 = float(period(0.5 * (prob.r_p + ra1), prob.mu))
        te1 = float(np.asarray(eclipse(np.array([prob.r_p]), np.array([ra1]), np.array([t])))[0])
        margin = prob.p_solar * (P1 - te1) - prob.p_bus * P1 - p * tau  # Eq. 8
        return m1, v1, ra1, P1, te1, margin

    for k in range(1, max_orbits + 1):
        e_b = float(prob.storage.capacity(k))
        tau_hi = min(e_b / (p + prob.p_bus), prob.tau_max)  # Eq. 9
        # The last burn only needs to reach the target.
        m_need = m * np.exp(-(prob.v_target - v) / prob.c)
        tau_need = (m - m_need) / (prob.delta * p)
        last = tau_need <= tau_hi
        tau = min(tau_hi, tau_need)
        f_hi = orbit_after(tau)[-1]
        if f_hi < 0:
            # Eq. 8 binds: the largest tau with a non-negative margin (Illinois regula falsi,
            # keeping the feasible end of the bracket).
            lo, hi, f_lo = 0.0, tau, orbit_after(0.0)[-1]
            if f_lo < 0:
                raise ValueError(f"orbit {k}: the energy balance (Eq. 8) allows no burn")
            side = 0
            for _ in range(60):
                mid = hi - f_hi * (hi - lo) / (f_hi - f_lo)
                f_mid = orbit_after(mid)[-1]
                if f_mid >= 0:
                    lo, f_lo = mid, f_mid
                    if side == 1:
                        f_hi *= 0.5
                    side = 1
                else:
                    hi, f_hi = mid, f_mid
                    if side == -1:
                        f_lo *= 0.5
                    side = -1
                if hi - lo < 1e-6 * max(hi, 1.0):
                    break
            tau, last = lo, False
        state = orbit_after(tau)
        if tau <= 0:
            raise ValueError(f"orbit {k}: no burn is feasible")
        m, v, r_a, P, t_e, _ = state
        for key, val in zip(out, (t, p, tau, m, v, r_a, P, t_e, P - t_e, e_b)):
            out[key].append(val)
        if last or r_a >= prob.r_target * (1 - 1e-12):
            res = {k2: np.asarray(v2) for k2, v2 in out.items()}
            res["T"] = t + 0.5 * P
            res["reached"] = True
            return res
        t += P
    raise ValueError(f"target not reached in {max_orbits} orbits")
