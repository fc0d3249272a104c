"""Initial guess of the lunar-transfer block, built by the program (seed 002 Sec 3.1 analogue).

The paper patches Sun-Earth L2 and Earth-Moon L2 invariant manifolds. This module takes
another honest route that lands in the same family of low-energy transfers:

1. **Ballistic scan** (:func:`scan`): a departure impulse of about 1.15-1.2 km/s on GEO puts
   the spacecraft just short of escape, out to the Sun-Earth L1/L2 region where the Sun's
   tide reshapes the orbit. A vectorized fixed-step RK4 propagation of the PBRFBP in the
   regularized clock (:func:`~formulations.core.pbrfbp.sundman_rate`) covers a grid of
   departure angle, impulse and Sun phase and keeps, for each arc, the closest pass of the
   Moon inside the transfer-time window with its Moon-centred two-body energy.
2. **Capture by feedback** (:func:`simulate`): the best arcs (lowest lunar energy at a
   prograde perilune pass) are propagated with DOP853 from departure; once inside the
   capture radius a Lyapunov steering law (:class:`CaptureLaw`) drives the osculating
   Moon-centred orbit to the target circle at full throttle. The result is a dynamically
   consistent trajectory from GEO to (nearly) the target orbit, far from fuel-optimal.
3. :func:`formulations.lunar_mesh.lay_trajectory` lays it on the phases' meshes.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
from scipy.integrate import OdeSolution, solve_ivp
from scipy.optimize import OptimizeResult as OdeResult

from formulations.core import pbrfbp as P
from formulations.core.constants import DAY


def _rhs_s(z, c0):
    """Ballistic right side in s of ``(t, x, y, vx, vy, phi0)`` (vectorized over columns)."""
    t, x, y, vx, vy, phi = z
    ax, ay = P.accel_gravity(x, y, t, phi)
    w = P.sundman_rate(x, y, c0)
    return np.array([w, w * vx, w * vy, w * (ax + 2 * vy), w * (ay - 2 * vx), 0.0 * w])


@dataclass(frozen=True)
class Arc:
    """One ballistic arc of the scan: departure and its closest lunar pass."""

    gamma0: float  # departure angle about the Earth from the synodic x axis, rad
    dv0_ms: float  # departure impulse, m/s
    phi0: float  # Sun phase at departure, rad
    r_min_m: float  # closest distance to the Moon in the window, m
    t_min_days: float  # time of that pass, days
    energy: float  # Moon-centred two-body energy there, DU^2/TU^2


def scan(
    gamma0, dv0_ms, phi0, window_days=(130.0, 175.0), c0: float = 3.0, ds: float = 0.05, r_crash_m: float = 6578e3
) -> list[Arc]:
    """Propagate every combination of the given grids ballistically; one :class:`Arc` each.

    Arcs that come within ``r_crash_m`` of the Earth centre are dropped.
    """
    g, d, p = (np.ravel(a) for a in np.meshgrid(gamma0, dv0_ms, phi0, indexing="ij"))
    z = np.vstack([np.zeros_like(g), P.geo_departure(g, d), p])
    t_end = window_days[1] * DAY / P.TU
    t_start = window_days[0] * DAY / P.TU
    best_r = np.full(g.size, np.inf)
    best_t = np.zeros(g.size)
    best_e = np.zeros(g.size)
    alive = np.ones(g.size, bool)
    r_crash = r_crash_m / P.DU
    while True:
        idx = np.flatnonzero(alive & (z[0] < t_end))
        if idx.size == 0:
            break
        zi = z[:, idx]
        k1 = _rhs_s(zi, c0)
        k2 = _rhs_s(zi + 0.5 * ds * k1, c0)
        k3 = _rhs_s(zi + 0.5 * ds * k2, c0)
        k4 = _rhs_s(zi + ds * k3, c0)
        zi = zi + ds / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        z[:, idx] = zi
        alive[idx] &= np.hypot(zi[1] + P.MU, zi[2]) > r_crash
        *_, r2, e = P.moon_relative(zi[1:5])
        upd = (zi[0] > t_start) & (r2 < best_r[idx])
        best_r[idx[upd]] = r2[upd]
        best_t[idx[upd]] = zi[0][upd]
        best_e[idx[upd]] = e[upd]
    return [
        Arc(
            float(g[i]),
            float(d[i]),
            float(p[i]),
            float(best_r[i] * P.DU),
            float(best_t[i] * P.TU / DAY),
            float(best_e[i]),
        )
        for i in range(g.size)
        if alive[i] and np.isfinite(best_r[i])
    ]


_NU = np.linspace(0.0, 2 * np.pi, 72, endpoint=False)
_COS_NU, _SIN_NU = np.cos(_NU), np.sin(_NU)
"""True anomalies on which :class:`CaptureLaw` looks for the orbit's best thrust point."""


@dataclass(frozen=True)
class CaptureLaw:
    """Feedback capture about the Moon (step 2 of the module docstring).

    A Lyapunov steering law on the osculating Moon-centred orbit: with
    ``V = ((a - a_t) / a_t)^2 + e^2`` and Gauss's planar equations for da/dt and
    d(e^2)/dt, the thrust points against the gradient of V (the steepest decrease of V)
    while unbound it brakes against the velocity. The throttle is full where this point's
    rate of decrease of V is at least ``efficiency`` times the best on the osculating orbit
    (ramping to zero over 0.05 below it) once the semi-major axis is below ``a_efficient_m``
    (before that, full throttle secures the weak capture; the two blend over 0.9-1 of it):
    thrust is spent where it pays, as a fuel-optimal capture does (near perilune).
    Continuous, so DOP853 integrates it without chattering.

    Attributes:
        r_target_m: target circular-orbit radius a_t, m; ``tol_m`` the stopping tolerance on
            both ``|a - a_t|`` and ``a e``.
        r_on_m: the thruster switches on inside this distance from the Moon, m, and only
            after ``t_on_days``; it is off again from ``t_off_days`` (a guess for a fixed
            time of flight coasts on the target orbit from where it reached it: :func:`coast_to`).
    """

    r_target_m: float = 4000e3
    tol_m: float = 20e3
    r_on_m: float = 60000e3
    t_on_days: float = 100.0
    efficiency: float = 0.5
    a_efficient_m: float = 20000e3
    t_off_days: float = math.inf

    def _gradient(self, a, p, h, r, e_sin, e_cos):
        """(dV/d f_r, dV/d f_theta) from Gauss's planar equations for da/dt and d(e^2)/dt."""
        a_t = self.r_target_m / P.DU
        ka = 2 * (a - a_t) / a_t**2 * 2 * a * a / h
        e2 = e_sin**2 + e_cos**2
        return (ka * e_sin + 2 / h * p * e_sin, ka * p / r + 2 / h * ((p + r) * e_cos + r * e2))

    def control(self, t, state) -> tuple[float, float]:
        """Throttle (-) and thrust angle (rad) at time t (TU) and state ``(x, y, vx, vy, ...)``."""
        dx, dy, wx, wy, r, energy = P.moon_relative(state)
        retro = float(np.arctan2(-wy, -wx))
        if r * P.DU > self.r_on_m or not self.t_on_days <= t * P.TU / DAY < self.t_off_days:
            return 0.0, retro
        h = dx * wy - dy * wx
        if energy >= 0 or h <= 0:
            return 1.0, retro
        a = -P.MU / (2 * energy)
        p = h * h / P.MU
        e_sin = h * (dx * wx + dy * wy) / (P.MU * r)
        e_cos = p / r - 1
        g_r, g_t = self._gradient(a, p, h, r, e_sin, e_cos)
        # effectiveness: this point's rate of decrease of V against the best on the orbit
        e = math.hypot(e_sin, e_cos)
        r_nu = p / (1 + e * _COS_NU)
        best = float(np.max(np.hypot(*self._gradient(a, p, h, r_nu, e * _SIN_NU, e * _COS_NU))))
        eff = math.hypot(g_r, g_t) / best
        # full throttle above a_efficient_m, the rule from 0.9 of it down, and in between a blend:
        # a step there is a sliding surface where DOP853's step collapses (the first 97.5 d arc
        # of a 60-110 d scan sat at a = 20000 km, t = 105.05 d, for 80,000 evaluations)
        above = min(max((a * P.DU / self.a_efficient_m - 0.9) / 0.1, 0.0), 1.0)
        eff += above * (1.0 - eff)
        throttle = min(max((eff - self.efficiency) / 0.05, 0.0), 1.0)
        rx, ry = dx / r, dy / r
        fx, fy = -(g_r * rx - g_t * ry), -(g_r * ry + g_t * rx)
        return throttle, float(np.arctan2(fy, fx))

    def done(self, state) -> bool:
        """True once ``|a - a_t|`` and ``a e`` are both within ``tol_m``."""
        *_, energy = P.moon_relative(state)
        if energy >= 0:
            return False
        a, e, _ = P.lunar_elements(state)
        return abs(a * P.DU - self.r_target_m) < self.tol_m and a * e * P.DU < self.tol_m


def simulate(
    arc: Arc,
    m0_kg: float,
    tmax_N: float,
    isp_s: float,
    law: CaptureLaw = CaptureLaw(),
    c0: float = 3.0,
    t_max_days: float = 220.0,
    rtol: float = 1e-10,
):
    """Forward simulation from GEO along ``arc`` with the capture law; DOP853 in s.

    Returns ``(sol, reached)``: the dense solution over s of ``(t, x, y, vx, vy, m)`` and
    whether the law reached the target orbit before ``t_max_days``.
    """
    z0 = np.concatenate([[0.0], P.geo_departure(arc.gamma0, arc.dv0_ms), [m0_kg]])
    sol = _fly(z0, 0.0, arc.phi0, tmax_N, isp_s, law, c0, t_max_days, rtol, stop_on_target=True)
    return sol, bool(sol.t_events[0].size)


def coast_to(sim, phi0: float, law: CaptureLaw, t_days: float, c0: float = 3.0, rtol: float = 1e-10, clock=None):
    """A simulation that reached the target orbit, extended by a coast on it to ``t_days``
    (a guess for a fixed time of flight then ends at that time, on the orbit: the Earth's
    tide on a 4000 km lunar orbit is about 1e-4 of the Moon's pull). Returns the joined
    solution (its ``sol`` the dense output over both) and the law with the thruster off
    from the arrival (``t_off_days``), which is the control of the joined trajectory."""
    z = sim.y[:, -1]
    held = dataclasses.replace(law, t_off_days=float(z[0] * P.TU / DAY))
    tail = _fly(z, float(sim.t[-1]), phi0, 0.0, 1.0, held, c0, t_days, rtol, stop_on_target=False, clock=clock)
    joined = OdeSolution(
        np.concatenate([sim.sol.ts, tail.sol.ts[1:]]), list(sim.sol.interpolants) + list(tail.sol.interpolants)
    )
    out = OdeResult(
        t=np.concatenate([sim.t, tail.t[1:]]),
        y=np.hstack([sim.y, tail.y[:, 1:]]),
        sol=joined,
        t_events=sim.t_events,
        nfev=sim.nfev + tail.nfev,
        status=tail.status,
        message=tail.message,
        success=tail.success,
    )
    return out, held


def capture_from(
    state, t: float, m_kg: float, phi0: float, tmax_N, isp_s, law: CaptureLaw, clock, t_max_days, rtol=1e-10
):
    """The capture law flown from ``state`` ``(x, y, vx, vy)`` at time ``t`` (TU) with mass
    ``m_kg``, by DOP853 in the clock ``clock(x, y)`` (dt/ds, TU per unit of s; a phase's own,
    so that its samples are uniform in that phase's regularized time), to the target orbit,
    ``t_max_days`` or a crash. Returns ``(sol, reached)`` as :func:`simulate`, ``sol`` over
    s from 0 of ``(t, x, y, vx, vy, m)``: a capture phase laid anew from a point of a known
    trajectory (:func:`formulations.lunar_mesh.relaid_capture`)."""
    z0 = np.concatenate([[t], np.asarray(state, float)[:4], [m_kg]])
    sol = _fly(z0, 0.0, phi0, tmax_N, isp_s, law, None, t_max_days, rtol, stop_on_target=True, clock=clock)
    return sol, bool(sol.t_events[0].size)


def _fly(
    z0, s0: float, phi0: float, tmax_N, isp_s, law: CaptureLaw, c0, t_max_days, rtol, *, stop_on_target, clock=None
):
    """DOP853 in s of ``(t, x, y, vx, vy, m)`` from ``z0`` at ``s0`` under ``law``, to the
    target orbit (when ``stop_on_target``), ``t_max_days``, or a crash; s is the Sundman
    clock with ``c0``, or ``clock(x, y)`` when given."""

    def f(_s, z):
        t, *st = z
        pi, th = law.control(t, st)
        w = clock(z[1], z[2]) if clock is not None else P.sundman_rate(z[1], z[2], c0)
        d = P.rhs(t, np.asarray(st), phi0, pi, th, tmax_N, isp_s)
        return np.concatenate([[w], w * d])

    def reached(_s, z):
        return -1.0 if law.done(z[1:]) else 1.0

    reached.terminal = stop_on_target

    def late(_s, z):
        return t_max_days * DAY / P.TU - z[0]

    late.terminal = True

    def crash(_s, z):
        # inside the Moon or deep in the Earth's atmosphere: stop (the clock would stall)
        r1 = np.hypot(z[1] + P.MU, z[2]) * P.DU
        r2 = np.hypot(z[1] - 1 + P.MU, z[2]) * P.DU
        return min(r1 - 6478e3, r2 - 1800e3)

    crash.terminal = True

    return solve_ivp(
        f,
        (s0, s0 + 1e5),
        z0,
        method="DOP853",
        rtol=rtol,
        atol=rtol * 1e-2,
        events=(reached, late, crash),
        dense_output=True,
    )
