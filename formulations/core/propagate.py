"""Independent re-propagation in full two-body Cartesian dynamics with finite burns.

These validate the orbit-averaged models: the spiral of Eq. 1 and the idealized
impulsive perigee burns of Eq. 7. Thrust is along the velocity, at constant power, with
the mass falling by Eq. 4; integration is scipy's DOP853.

* Spiral: thrust all the way from the circular orbit until r reaches the target.
* Perigee sequence: each burn k lasts ``tau_k`` at power ``p_k`` and is centred on the
  perigee passage (it starts when the time to perigee, from the osculating elements,
  is tau_k / 2). Coasts between burns are propagated in closed form (Kepler's equation,
  exact for two bodies). Finite burns lose some of the Oberth benefit, so if the
  scheduled burns leave the apogee short of the target, further burns of the last
  burn's power and the battery-limited length are added until it is reached, and the
  propellant and time they cost are counted.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from formulations.core.constants import G0, MU_EARTH


@dataclass(frozen=True)
class Propagation:
    """Outcome of a re-propagation: time to the target (s), propellant used (kg), the
    number of burns flown (perigee) and the apogee reached with the scheduled burns alone."""

    t_f: float
    propellant: float
    burns: int = 0
    extra_burns: int = 0
    r_a_scheduled: float = float("nan")


def _thrust_rhs(mu, mdot, c):
    def rhs(t, y):
        x, yy, z, vx, vy, vz, m = y
        r3 = (x * x + yy * yy + z * z) ** 1.5
        v = math.sqrt(vx * vx + vy * vy + vz * vz)
        a = mdot * c / (m * v)
        return [vx, vy, vz, -mu * x / r3 + a * vx, -mu * yy / r3 + a * vy, -mu * z / r3 + a * vz, -mdot]

    return rhs


def spiral_cartesian(r0, r_target, m0, delta, p, isp_s, cos_loss=1.0, mu=MU_EARTH, rtol=1e-9):
    """Constant-power tangential thrust from a circular orbit until r = r_target."""
    c = G0 * isp_s * cos_loss
    mdot = delta * p
    v0 = math.sqrt(mu / r0)
    hit = lambda t, y: math.sqrt(y[0] ** 2 + y[1] ** 2 + y[2] ** 2) - r_target  # noqa: E731
    hit.terminal, hit.direction = True, 1
    sol = solve_ivp(
        _thrust_rhs(mu, mdot, c),
        (0.0, 10 * m0 / mdot),
        [r0, 0, 0, 0, v0, 0, m0],
        method="DOP853",
        rtol=rtol,
        atol=[1e-3] * 3 + [1e-9] * 3 + [1e-12],
        events=hit,
    )
    if not sol.t_events[0].size:
        raise RuntimeError("the spiral did not reach the target")
    return Propagation(float(sol.t_events[0][0]), float(m0 - sol.y_events[0][0][6]))


# --------------------------------------------------------------------------- Kepler coasts


def _elements(r, v, mu):
    """a, e, eccentric anomaly E, and the perifocal unit vectors of a state (elliptic)."""
    rn = np.linalg.norm(r)
    h = np.cross(r, v)
    e_vec = np.cross(v, h) / mu - r / rn
    e = float(np.linalg.norm(e_vec))
    a = 1.0 / (2.0 / rn - float(v @ v) / mu)
    p_hat = e_vec / e if e > 1e-12 else r / rn
    q_hat = np.cross(h / np.linalg.norm(h), p_hat)
    cosE = (1 - rn / a) / e if e > 1e-12 else float(r @ p_hat) / rn
    sinE = float(r @ v) / (e * math.sqrt(mu * a)) if e > 1e-12 else float(r @ q_hat) / rn
    return a, e, math.atan2(sinE, cosE), p_hat, q_hat


def _state_at(a, e, E, p_hat, q_hat, mu):
    b = a * math.sqrt(1 - e * e)
    n = math.sqrt(mu / a**3)
    rn = a * (1 - e * math.cos(E))
    r = a * (math.cos(E) - e) * p_hat + b * math.sin(E) * q_hat
    Edot = n / (1 - e * math.cos(E))
    v = -a * math.sin(E) * Edot * p_hat + b * math.cos(E) * Edot * q_hat
    return r, v, rn


def _solve_kepler(M, e):
    E = M if e < 0.8 else math.pi
    for _ in range(60):
        f = E - e * math.sin(E) - M
        E -= f / (1 - e * math.cos(E))
        if abs(f) < 1e-14:
            break
    return E


def coast_to_time_before_perigee(r, v, dt_before, mu=MU_EARTH):
    """Coast to ``dt_before`` seconds before the next perigee; returns (r, v, time)."""
    a, e, E, p_hat, q_hat = _elements(r, v, mu)
    n = math.sqrt(mu / a**3)
    M = (E - e * math.sin(E)) % (2 * math.pi)
    t_to_peri = (2 * math.pi - M) / n
    if t_to_peri < dt_before:  # already inside the window: wait a revolution
        t_to_peri += 2 * math.pi / n
    dt = t_to_peri - dt_before
    M_new = (M + n * dt) % (2 * math.pi)
    r2, v2, _ = _state_at(a, e, _solve_kepler(M_new, e), p_hat, q_hat, mu)
    return r2, v2, dt


def time_to_radius(r, v, r_target, mu=MU_EARTH):
    """Coast time until the radius first reaches r_target, s (inf if the apogee is below)."""
    a, e, E, _, _ = _elements(r, v, mu)
    if a * (1 + e) < r_target:
        return math.inf
    n = math.sqrt(mu / a**3)
    E_t = math.acos(max(-1.0, min(1.0, (1 - r_target / a) / e)))  # on the outbound leg
    M, M_t = E - e * math.sin(E), E_t - e * math.sin(E_t)
    return ((M_t - M) % (2 * math.pi)) / n


def apogee_of(r, v, mu=MU_EARTH) -> float:
    a, e, _, _, _ = _elements(r, v, mu)
    return a * (1 + e)


def perigee_cartesian(
    r0, r_target, m0, delta, isp_s, powers, taus, extra_tau=None, cos_loss=1.0, mu=MU_EARTH, rtol=1e-10, max_extra=2000
):
    """Fly a perigee burn sequence with finite burns; see the module docstring.

    Args:
        powers, taus: per-burn power (W) and duration (s).
        extra_tau: ``extra_tau(k)``, length (s) of an extra burn k past the schedule at the
            last burn's power (default: the last scheduled length).
    """
    c = G0 * isp_s * cos_loss
    r = np.array([r0, 0.0, 0.0])
    v = np.array([0.0, math.sqrt(mu / r0), 0.0])
    m, t = float(m0), 0.0
    n_sched = len(taus)
    r_a_sched = float("nan")
    k = 0
    while True:
        if k < n_sched:
            p, tau = float(powers[k]), float(taus[k])
        else:
            if k == n_sched:
                r_a_sched = apogee_of(r, v, mu)
            if k - n_sched >= max_extra:
                raise RuntimeError("target not reached with extra burns")
            p = float(powers[-1])
            tau = float(extra_tau(k + 1) if extra_tau else taus[-1])
        if k > 0 or tau > 0:
            if k > 0:  # the first burn starts at t = 0 from the circular orbit
                r, v, dt = coast_to_time_before_perigee(r, v, tau / 2, mu)
                t += dt
            if tau > 0:
                sol = solve_ivp(
                    _thrust_rhs(mu, delta * p, c),
                    (0.0, tau),
                    [*r, *v, m],
                    method="DOP853",
                    rtol=rtol,
                    atol=[1e-4] * 3 + [1e-10] * 3 + [1e-14],
                )
                y = sol.y[:, -1]
                r, v, m = y[:3], y[3:6], float(y[6])
                t += tau
        k += 1
        if k >= n_sched:
            dt = time_to_radius(r, v, r_target, mu)
            if math.isfinite(dt):
                if k == n_sched:
                    r_a_sched = apogee_of(r, v, mu)
                return Propagation(t + dt, m0 - m, k, k - n_sched, r_a_sched)
