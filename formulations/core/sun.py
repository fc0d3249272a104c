"""The Sun's direction and the beta angle of an orbit (seed 000 Secs IV.B, IV.D).

The Sun comes from astropy's built-in ephemeris (ERFA; no download): geocentric
GCRS unit vectors. Nodal precession is the secular J2 rate. Angles in rad, times as
seconds after an ISO epoch.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from formulations.core.constants import DAY, J2_EARTH, MU_EARTH, R_EARTH

SIDEREAL_YEAR_RATE = 2 * np.pi / (365.2422 * DAY)
"""Mean motion of the Sun in right ascension, rad/s: the nodal rate of a sun-synchronous orbit."""


def sun_unit(epoch: str, t_s) -> np.ndarray:
    """Unit vectors to the Sun (GCRS) at ``epoch + t_s`` seconds, shape (n, 3)."""
    t = np.atleast_1d(np.asarray(t_s, dtype=float))
    # A year of daily samples, interpolated: the Sun moves about 1 deg/day, smoothly.
    grid, vec = _sun_table(epoch, float(np.ceil(max(t.max(), 0.0) / DAY)) + 2)
    out = np.stack([np.interp(t, grid, vec[:, k]) for k in range(3)], axis=1)
    return out / np.linalg.norm(out, axis=1, keepdims=True)


@lru_cache(maxsize=16)
def _sun_table(epoch: str, days: float):
    from astropy.coordinates import get_sun, solar_system_ephemeris
    from astropy.time import Time

    n = int(days) + 1
    times = Time(epoch, scale="utc") + np.arange(n) * 1.0 * _u_day()
    with solar_system_ephemeris.set("builtin"):
        s = get_sun(times).cartesian.xyz.value.T
    return np.arange(n) * DAY, s / np.linalg.norm(s, axis=1, keepdims=True)


def _u_day():
    from astropy import units as u

    return u.day


def nodal_rate(a, e=0.0, i=np.radians(97.4), mu=MU_EARTH, R=R_EARTH, J2=J2_EARTH):
    """Secular J2 drift of the ascending node, rad/s: ``-1.5 n J2 (R/p)^2 cos i``."""
    a = np.asarray(a, dtype=float)
    n = np.sqrt(mu / a**3)
    p = a * (1 - np.asarray(e) ** 2)
    return -1.5 * n * J2 * (R / p) ** 2 * np.cos(i)


def sso_inclination(a, e=0.0, mu=MU_EARTH, R=R_EARTH, J2=J2_EARTH):
    """Inclination whose nodal drift follows the mean Sun, rad (retrograde, > 90 deg)."""
    a = np.asarray(a, dtype=float)
    n = np.sqrt(mu / a**3)
    p = a * (1 - np.asarray(e) ** 2)
    cos_i = -SIDEREAL_YEAR_RATE / (1.5 * n * J2 * (R / p) ** 2)
    if np.any(np.abs(cos_i) > 1):
        raise ValueError("no sun-synchronous inclination at this altitude")
    return np.arccos(cos_i)


def orbit_normal(i, raan):
    """Unit angular-momentum vector of an orbit, GCRS."""
    i = np.asarray(i, dtype=float)
    raan = np.asarray(raan, dtype=float)
    return np.stack([np.sin(i) * np.sin(raan), -np.sin(i) * np.cos(raan), np.cos(i) * np.ones_like(raan)], axis=-1)


def beta_angle(sun, normal):
    """Angle between the orbit plane and the Sun line, rad: ``asin(s . h)``."""
    return np.arcsin(np.clip(np.sum(np.asarray(sun) * np.asarray(normal), axis=-1), -1.0, 1.0))


def raan_for_ltan(epoch: str, ltan_h: float) -> float:
    """Ascending node at the epoch that puts the node at local time ``ltan_h`` (6 = dawn)."""
    s = sun_unit(epoch, [0.0])[0]
    alpha_sun = np.arctan2(s[1], s[0])
    return float(alpha_sun + (ltan_h - 12.0) / 24.0 * 2 * np.pi)


def beta_history(epoch: str, t_s, a, i, raan0, e=0.0):
    """Beta angle along a trajectory whose semi-major axis follows ``a(t)`` (arrays),
    with the node drifting at the J2 rate of the current orbit, rad."""
    t = np.asarray(t_s, dtype=float)
    rate = nodal_rate(np.asarray(a, dtype=float) * np.ones_like(t), e, i)
    raan = raan0 + np.concatenate([[0.0], np.cumsum(0.5 * (rate[1:] + rate[:-1]) * np.diff(t))])
    return beta_angle(sun_unit(epoch, t), orbit_normal(i, raan))


class EphemerisEclipse:
    """Eclipse times with the real Sun through the year.

    Circular orbits: the beta angle of the orbit plane, whose node drifts at the J2 rate
    of the current radius; the drift is integrated as calls advance in time, so calls
    must come in time order (as a forward simulation makes them).
    Elliptic orbits: the apse line and node are held inertially fixed (the J2 drift of
    a low-perigee ellipse is not modelled) while the Sun advances; the perigee is at the
    ascending node. Both use the cylindrical shadow.
    """

    def __init__(self, epoch: str, i: float, raan0: float):
        self.epoch, self.i, self.raan0 = epoch, float(i), float(raan0)
        self._t, self._raan = 0.0, float(raan0)

    def beta(self, r, t):
        """Beta angle at time t for a circular orbit of radius r, rad (time-ordered calls)."""
        t = float(t)
        if t < self._t:
            self._t, self._raan = 0.0, self.raan0  # a new pass starts over
        self._raan += float(nodal_rate(r, 0.0, self.i)) * (t - self._t)
        self._t = t
        s = sun_unit(self.epoch, [t])[0]
        return float(beta_angle(s, orbit_normal(self.i, self._raan)))

    def circular(self, r, t) -> float:
        from formulations.core.eclipse import eclipse_duration

        return float(eclipse_duration(r, self.beta(r, t)))

    def ellipse(self, r_p, r_a, t):
        from formulations.core.eclipse import ellipse_eclipse_time

        s = sun_unit(self.epoch, t)
        raan, i = self.raan0, self.i
        P = np.array([np.cos(raan), np.sin(raan), 0.0])
        Q = np.array([-np.cos(i) * np.sin(raan), np.cos(i) * np.cos(raan), np.sin(i)])
        W = orbit_normal(i, raan)
        sun_pf = np.stack([s @ P, s @ Q, s @ W], axis=1)
        return ellipse_eclipse_time(r_p, r_a, sun_pf, samples=721)
