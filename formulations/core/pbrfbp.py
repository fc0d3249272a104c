"""Planar bicircular restricted four-body problem in the Earth-Moon synodic frame (seed 002 Sec 3.2).

Scaled units: DU = Earth-Moon distance, TU = Earth-Moon period / 2 pi, MU = Earth + Moon
mass. Earth at ``(-mu, 0)``, Moon at ``(1 - mu, 0)``, the Sun at
``rho (cos(omega_s t + phi0), sin(omega_s t + phi0))``. State ``(x, y, vx, vy)`` in DU and
DU/TU; the spacecraft mass in kg enters only through the thrust acceleration.

Every function takes numpy arrays (any broadcastable shape), so the same formula serves the
vectorized ballistic scan, DOP853 re-integration and the collocation block (which builds
Pyomo expressions from :func:`accel_gravity` by passing Pyomo objects and ``pyo`` math).
"""

from __future__ import annotations

import math

import numpy as np

from formulations.core.constants import DAY, DU, G0, PBRFBP_MS, PBRFBP_MU, PBRFBP_RHO, PBRFBP_WS, TU_DAYS

MU = PBRFBP_MU
MS = PBRFBP_MS
RHO = PBRFBP_RHO
WS = PBRFBP_WS

TU = TU_DAYS * DAY
"""Time unit, s, as the paper prints it (4.348 d; sqrt(DU^3 / G M) gives 4.342 d). It converts
thrust and time between SI and scaled units, so results follow the paper's scaling."""
VU = DU / TU
"""Velocity unit, m/s."""
AU_ACC = DU / TU**2
"""Acceleration unit, m/s^2."""
R_GEO_M = 42164.17e3
"""GEO radius, m."""


def omega4(x, y, t, phi0):
    """Potential Omega_4 of Eq. (3) of seed 002, DU^2/TU^2 (with Omega_3 of the PCR3BP)."""
    xs, ys = RHO * np.cos(WS * t + phi0), RHO * np.sin(WS * t + phi0)
    r1 = np.sqrt((x + MU) ** 2 + y**2)
    r2 = np.sqrt((x - 1 + MU) ** 2 + y**2)
    r3 = np.sqrt((x - xs) ** 2 + (y - ys) ** 2)
    omega3 = 0.5 * (x**2 + y**2) + (1 - MU) / r1 + MU / r2 + 0.5 * MU * (1 - MU)
    return omega3 + MS / r3 - MS / RHO**2 * (x * np.cos(WS * t + phi0) + y * np.sin(WS * t + phi0))


def accel_gravity(x, y, t, phi0, sqrt=np.sqrt, cos=np.cos, sin=np.sin, z=None):
    """Gradient of Omega_4, Eq. (3) of seed 002: (dOmega4/dx, dOmega4/dy), DU/TU^2.

    ``t`` in TU, ``phi0`` the Sun's phase at t = 0, rad. Pass Pyomo's ``sqrt``, ``cos``
    and ``sin`` to build the same expression in a model. With ``z`` (DU) the spatial
    problem, the Sun in the Earth-Moon plane as Eq. (3) has it: ``(ax, ay, az)``; without,
    the planar one, term for term as before.
    """
    xs = RHO * cos(WS * t + phi0)
    ys = RHO * sin(WS * t + phi0)
    d1, d2, d3 = (x + MU) ** 2 + y**2, (x - 1 + MU) ** 2 + y**2, (x - xs) ** 2 + (y - ys) ** 2
    if z is not None:
        d1, d2, d3 = d1 + z**2, d2 + z**2, d3 + z**2
    r1, r2, r3 = sqrt(d1), sqrt(d2), sqrt(d3)
    r13, r23, r33 = r1**3, r2**3, r3**3
    ax = x - (1 - MU) * (x + MU) / r13 - MU * (x - 1 + MU) / r23 - MS * (x - xs) / r33 - MS / RHO**2 * xs / RHO
    ay = y - (1 - MU) * y / r13 - MU * y / r23 - MS * (y - ys) / r33 - MS / RHO**2 * ys / RHO
    if z is None:
        return ax, ay
    return ax, ay, -(1 - MU) * z / r13 - MU * z / r23 - MS * z / r33


def rhs(t, state, phi0, throttle=0.0, theta=0.0, tmax_N=0.0, isp_s=1.0):
    """Time derivative of ``(x, y, vx, vy, m)``, Eq. (3) of seed 002; m in kg, t in TU.

    ``state`` has shape (5, ...). Thrust ``throttle * tmax_N`` (N) along ``theta`` (rad from
    the synodic x axis).
    """
    x, y, vx, vy, m = state
    ax, ay = accel_gravity(x, y, t, phi0)
    a_t = throttle * tmax_N / m / AU_ACC
    return np.array(
        [
            vx,
            vy,
            ax + 2 * vy + a_t * np.cos(theta),
            ay - 2 * vx + a_t * np.sin(theta),
            -throttle * tmax_N / (isp_s * G0) * TU,
        ]
    )


def rhs_spatial(t, state, phi0, throttle=0.0, theta=0.0, beta=0.0, tmax_N=0.0, isp_s=1.0):
    """Time derivative of ``(x, y, z, vx, vy, vz, m)`` in the spatial bicircular problem
    (Eq. (3) of seed 002 with z; the Sun in the Earth-Moon plane); m in kg, t in TU.
    Thrust ``throttle * tmax_N`` (N) at azimuth ``theta`` from the synodic x axis and
    elevation ``beta`` out of the Earth-Moon plane, rad. In the plane it is :func:`rhs`."""
    x, y, z, vx, vy, vz, m = state
    ax, ay, az = accel_gravity(x, y, t, phi0, z=z)
    a_t = throttle * tmax_N / m / AU_ACC
    return np.array(
        [
            vx,
            vy,
            vz,
            ax + 2 * vy + a_t * np.cos(beta) * np.cos(theta),
            ay - 2 * vx + a_t * np.cos(beta) * np.sin(theta),
            az + a_t * np.sin(beta),
            -throttle * tmax_N / (isp_s * G0) * TU,
        ]
    )


def geo_departure(gamma0, dv0_ms, r_geo_m: float = R_GEO_M):
    """State just after a tangential impulse on GEO, Eqs. (5)-(7) of seed 002.

    ``gamma0``: angle of the departure point about the Earth from the synodic x axis, rad;
    ``dv0_ms``: impulse, m/s, along the inertial (prograde) GEO velocity. Returns
    ``(x, y, vx, vy)`` in DU, DU/TU.
    """
    r = r_geo_m / DU
    v_geo = np.sqrt((1 - MU) / r)
    v = v_geo + np.asarray(dv0_ms) / VU
    c, s = np.cos(gamma0), np.sin(gamma0)
    x = -MU + r * c
    y = r * s
    # inertial velocity (-v s, v c) seen in the rotating frame: subtract omega x r
    vx = -v * s + y
    vy = v * c - (x + MU)
    return np.array([x, y, vx, vy])


def departure_impulse(state) -> float:
    """Impulse, m/s, implied by a post-impulse state on GEO: the left side of Eq. (7)."""
    x, y, vx, vy = state[:4]
    r = math.hypot(x + MU, y)
    gamma = math.atan2(y, x + MU)
    v_geo = math.sqrt((1 - MU) / r)
    return math.hypot(vx - y + v_geo * math.sin(gamma), vy + x + MU - v_geo * math.cos(gamma)) * VU


def moon_relative(state):
    """Moon-centred position and inertial-frame velocity (DU, DU/TU) and two-body energy.

    Returns ``(dx, dy, wx, wy, r2, energy)``; energy = w^2/2 - mu/r2 in DU^2/TU^2.
    """
    x, y, vx, vy = state[0], state[1], state[2], state[3]
    dx, dy = x - 1 + MU, y
    wx, wy = vx - y, vy + dx
    r2 = np.sqrt(dx**2 + dy**2)
    energy = 0.5 * (wx**2 + wy**2) - MU / r2
    return dx, dy, wx, wy, r2, energy


def lunar_elements(state):
    """Osculating Moon-centred semi-major axis (DU), eccentricity and periapsis radius (DU)."""
    dx, dy, wx, wy, r2, energy = moon_relative(state)
    h = dx * wy - dy * wx
    a = -MU / (2 * energy)
    e = np.sqrt(np.maximum(0.0, 1 + 2 * energy * h**2 / MU**2))
    return a, e, h**2 / MU / (1 + e)


def arrival_residual(state) -> tuple[float, float]:
    """Final-orbit radius (m) and the Eq. (9) circular-velocity residual (m/s)."""
    dx, dy, wx, wy, r2, _ = moon_relative(state)
    gamma = math.atan2(dy, dx)
    v_c = math.sqrt(MU / r2)
    return r2 * DU, math.hypot(wx + v_c * math.sin(gamma), wy - v_c * math.cos(gamma)) * VU


def moon_relative_spatial(state):
    """Moon-centred position and velocity seen from a non-rotating frame (DU, DU/TU) of a
    spatial state ``(x, y, z, vx, vy, vz, ...)``: ``d = r - r_moon``, ``w = v + z_hat x d``."""
    x, y, z, vx, vy, vz = state[:6]
    d = np.array([x - 1 + MU, y, z])
    return d, np.array([vx - y, vy + d[0], vz])


def orbit_normal(inclination_rad, raan_rad):
    """Unit normal of a Moon-centred orbit plane. The frame: the Moon's centre, axes those of
    the synodic frame at the arrival time (x from the Earth to the Moon, z along the
    Earth-Moon angular momentum); the inclination from that z, the RAAN from that x."""
    si = np.sin(inclination_rad)
    return np.array([si * np.sin(raan_rad), -si * np.cos(raan_rad), np.cos(inclination_rad)])


def lunar_plane(state) -> tuple[float, float]:
    """Inclination and RAAN (rad) of the osculating Moon-centred orbit of a spatial state,
    in the frame of :func:`orbit_normal`."""
    d, w = moon_relative_spatial(state)
    h = np.cross(d, w)
    h = h / np.linalg.norm(h)
    return float(np.arccos(np.clip(h[2], -1.0, 1.0))), float(np.arctan2(h[0], -h[1]) % (2 * np.pi))


def plane_change_left(state, inclination_rad, raan_rad) -> float:
    """Low-thrust delta-V (m/s) still needed after arrival to turn the osculating orbit of
    ``state`` into the target plane: Edelbaum's Eq. 11 of seed 002 on the angle between the
    two normals, at the circular speed of the arrival radius (zero when it arrives in plane)."""
    from formulations.core.maneuvers import edelbaum_plane_change

    d, w = moon_relative_spatial(state)
    h = np.cross(d, w)
    angle = float(np.arccos(np.clip(np.dot(h / np.linalg.norm(h), orbit_normal(inclination_rad, raan_rad)), -1, 1)))
    v_c = math.sqrt(MU / float(np.linalg.norm(d)))
    return float(edelbaum_plane_change(v_c * VU, angle))


def sundman_rate(x, y, c0, sqrt=np.sqrt, k_earth: float = 1.0, k_moon: float = 1.0, z=None):
    """dt/ds of the regularized clock: 1 / (c0 + k_E n_E + k_M n_M), TU per unit of s
    (with ``z``, the distances of the spatial problem).

    ``n_E = sqrt((1-mu)/r1^3)`` and ``n_M = sqrt(mu/r2^3)`` are the local two-body mean
    motions about the Earth and the Moon (1/TU): equal steps in s are equal steps in time
    far from both and equal angles of the orbit near either body, so a uniform mesh in s
    resolves the GEO departure and the lunar spiral as well as the long coast. A phase
    dominated by one body weighs only that body (``k_earth`` or ``k_moon`` zero).
    """
    d1, d2 = (x + MU) ** 2 + y**2, (x - 1 + MU) ** 2 + y**2
    if z is not None:
        d1, d2 = d1 + z**2, d2 + z**2
    r1, r2 = sqrt(d1), sqrt(d2)
    rate = c0
    if k_earth:
        rate = rate + k_earth * sqrt((1 - MU) / r1**3)
    if k_moon:
        rate = rate + k_moon * sqrt(MU / r2**3)
    return 1.0 / rate


def jacobi(x, y, vx, vy, z=0.0, vz=0.0):
    """Earth-Moon Jacobi constant ``C = 2 Omega_3 - v^2`` of the synodic state, DU^2/TU^2
    (``z``, ``vz`` of the spatial problem; zero in the plane).

    Constant in the CR3BP; along Eq. (3) of seed 002 it changes only by the Sun's and the
    thrust's work: ``dC/dt = -2 v . (a_sun + a_T)`` with ``a_sun = grad(Omega_4 - Omega_3)``.
    """
    r1 = np.sqrt((x + MU) ** 2 + y**2 + z**2)
    r2 = np.sqrt((x - 1 + MU) ** 2 + y**2 + z**2)
    omega3 = 0.5 * (x**2 + y**2) + (1 - MU) / r1 + MU / r2 + 0.5 * MU * (1 - MU)
    return 2 * omega3 - (vx**2 + vy**2 + vz**2)


def accel_sun(x, y, t, phi0, z=None):
    """The Sun's part of the gravity gradient, ``grad(Omega_4 - Omega_3)``, DU/TU^2 (with
    ``z``, the spatial problem's three components)."""
    xs, ys = RHO * np.cos(WS * t + phi0), RHO * np.sin(WS * t + phi0)
    d3 = (x - xs) ** 2 + (y - ys) ** 2 + (0.0 if z is None else z**2)
    r33 = d3**1.5
    planar = (-MS * (x - xs) / r33 - MS / RHO**2 * xs / RHO, -MS * (y - ys) / r33 - MS / RHO**2 * ys / RHO)
    return planar if z is None else (*planar, -MS * z / r33)
