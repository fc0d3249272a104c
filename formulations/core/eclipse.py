"""Eclipse geometry for circular orbits about the Earth (seed 000 Sec IV.B).

Cylindrical shadow of radius R_E along the anti-Sun line: at altitudes up to the SOI
(0.9 million km) the Earth's umbra (about 1.4 million km long) is nearly a cylinder
there, so this is the paper's worst-case geometry; the penumbra is counted as sun.
"""

from __future__ import annotations

import numpy as np

from formulations.core.constants import MU_EARTH, R_EARTH
from formulations.core.orbits import period


def eclipse_fraction(r, beta_rad=0.0, R=R_EARTH):
    """Fraction of a circular orbit spent in the cylindrical shadow, -.

    ``f = (1/pi) acos( sqrt(r^2 - R^2) / (r cos beta) )`` while ``|sin beta| < R/r``,
    else 0. At beta = 0 this is ``asin(R/r)/pi`` (seed 000 Sec IV.B, Fig. 8b).

    Args:
        r: orbit radius, m.
        beta_rad: angle between the orbit plane and the Sun line, rad.
    """
    r = np.asarray(r, dtype=float)
    cb = np.cos(np.asarray(beta_rad, dtype=float))
    arg = np.sqrt(np.maximum(r**2 - R**2, 0.0)) / np.maximum(r * cb, 1e-300)
    return np.where(arg < 1.0, np.arccos(np.clip(arg, -1.0, 1.0)) / np.pi, 0.0)


def eclipse_duration(r, beta_rad=0.0, mu=MU_EARTH, R=R_EARTH):
    """Time in shadow per circular orbit, s (Fig. 8c of seed 000)."""
    return eclipse_fraction(r, beta_rad, R) * period(r, mu)


def beta_no_eclipse(r, R=R_EARTH):
    """Beta angle above which a circular orbit of radius r sees no eclipse, rad: asin(R/r)."""
    return np.arcsin(np.minimum(R / np.asarray(r, dtype=float), 1.0))


def radius_no_eclipse(beta_rad, R=R_EARTH):
    """Smallest circular radius with no eclipse at beta, m: ``R / |sin beta|`` (inf at beta 0)."""
    s = np.abs(np.sin(np.asarray(beta_rad, dtype=float)))
    with np.errstate(divide="ignore"):
        return np.where(s > 0, R / np.where(s > 0, s, 1.0), np.inf)


def ellipse_eclipse_time(r_p, r_a, sun_pf, mu=MU_EARTH, R=R_EARTH, samples=2001):
    """Time per revolution in the cylindrical shadow for elliptic orbits, s.

    The orbit is sampled uniformly in eccentric anomaly (dense in time near perigee,
    where the craft is fast); the shadow boundary is located by linear interpolation of
    the signed distance to the shadow cylinder, and time follows from Kepler's equation.
    For a circular orbit this reduces to :func:`eclipse_duration`.

    Args:
        r_p, r_a: perigee and apogee radius, m (arrays of the same shape, or scalars).
        sun_pf: unit vector to the Sun in the perifocal frame (x to perigee, z along the
            angular momentum), shape (3,) or (n, 3). ``(1, 0, 0)`` puts the Sun over
            perigee, so the apogee side is in shadow: the worst case at beta 0.
    """
    r_p = np.atleast_1d(np.asarray(r_p, dtype=float))
    r_a = np.atleast_1d(np.asarray(r_a, dtype=float))
    s = np.asarray(sun_pf, dtype=float)
    s = np.broadcast_to(s / np.linalg.norm(s, axis=-1, keepdims=True), r_p.shape + (3,))
    a = 0.5 * (r_p + r_a)
    e = (r_a - r_p) / (r_a + r_p)
    E = np.linspace(0.0, 2.0 * np.pi, samples)
    cosE, sinE = np.cos(E)[None, :], np.sin(E)[None, :]
    x = a[:, None] * (cosE - e[:, None])
    y = a[:, None] * np.sqrt(1.0 - e[:, None] ** 2) * sinE
    along = x * s[:, 0:1] + y * s[:, 1:2]
    # Squared distance from the Sun line: |r|^2 - (r.s)^2 (z = 0 in the orbit plane).
    perp2 = x**2 + y**2 - along**2
    # Signed shadow function: > 0 inside (behind the Earth and within R of the axis).
    g = np.where(along < 0.0, R - np.sqrt(np.maximum(perp2, 0.0)), -np.abs(along) - R)
    M = E[None, :] - e[:, None] * sinE
    dM = np.diff(M, axis=1)
    g0, g1 = g[:, :-1], g[:, 1:]
    inside = np.where((g0 > 0) & (g1 > 0), 1.0, 0.0)
    cross = (g0 > 0) != (g1 > 0)
    frac = np.where(cross, np.where(g0 > 0, g0, g1) / np.where(cross, np.abs(g0 - g1), 1.0), 0.0)
    shadow_M = np.sum(dM * (inside + frac), axis=1)
    n = np.sqrt(mu / a**3)
    return shadow_M / n


def sun_perifocal_worst(beta_rad=0.0):
    """Sun direction in the perifocal frame that shades the apogee side most at a beta:
    the Sun's in-plane projection over perigee, tilted out of the plane by beta."""
    return np.array([np.cos(beta_rad), 0.0, np.sin(beta_rad)])


def tabulated_eclipse(eclipse, r_p, r_a_max, nodes=4000):
    """An elliptic-orbit eclipse function ``eclipse(r_p, r_a, t)`` that does not depend on
    time, tabulated for one perigee radius on ``nodes`` apogees spaced in log r_a and
    interpolated linearly: a perigee-thrusting flight asks it a few times per orbit for
    thousands of orbits. At 4000 nodes the table is within 0.03 s of the function at beta 0
    (of 2-4 h of shadow) and within 10 s where the orbit first meets the shadow at a
    nonzero beta; calls outside the table go to ``eclipse`` itself."""
    x = np.linspace(np.log(r_p), np.log(r_a_max), nodes)
    y = np.concatenate([eclipse(np.full(c.size, r_p), np.exp(c), np.zeros(c.size)) for c in np.array_split(x, 16)])

    def table(rp, ra, t):
        rp, ra = np.asarray(rp, dtype=float), np.asarray(ra, dtype=float)
        if ra.size == 1 == rp.size:  # one orbit's question (a flight asks thousands): no reductions
            outside = rp.item() != r_p or not r_p <= ra.item() <= r_a_max
        else:
            outside = (rp != r_p).any() or ra.max() > r_a_max or ra.min() < r_p
        return eclipse(rp, ra, t) if outside else np.interp(np.log(ra), x, y)

    return table
