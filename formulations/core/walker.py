"""Walker-delta constellations about the Moon and their coverage (seed 002 Sec 4.1).

Ballard's notation ``i:T/P/F``: T satellites in P equally spaced planes of inclination
i, T/P per plane, and a phase offset of ``F 360/T`` deg between adjacent planes.
Propagation is Keplerian on circular orbits (lunar J2 is not used). Visibility from a
surface point: elevation above ``min_elev``; a satellite is *usable* when its signal
also closes the link budget at that point (slant range within the link's reach).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from formulations.core.constants import DAY, MU_MOON, R_MOON

MOON_ROTATION = 2 * np.pi / (27.321661 * DAY)
"""The Moon's sidereal rotation rate, rad/s."""


@dataclass(frozen=True)
class Walker:
    """A Walker-delta pattern i:T/P/F at radius ``a`` (m)."""

    i_deg: float
    T: int
    P: int
    F: int
    a: float

    def __post_init__(self):
        if self.T % self.P:
            raise ValueError(f"{self.T} satellites do not split into {self.P} planes")
        if not 0 <= self.F < self.P:
            raise ValueError(f"phasing F = {self.F} must be in [0, {self.P - 1}]")

    @property
    def label(self) -> str:
        return f"{self.i_deg:g}:{self.T}/{self.P}/{self.F}"

    @property
    def period(self) -> float:
        return float(2 * np.pi * np.sqrt(self.a**3 / MU_MOON))

    def positions(self, t) -> np.ndarray:
        """Inertial (Moon-centred) positions, shape (len(t), T, 3), m."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        S = self.T // self.P
        p = np.repeat(np.arange(self.P), S)
        s = np.tile(np.arange(S), self.P)
        raan = 2 * np.pi * p / self.P
        u0 = 2 * np.pi * s / S + 2 * np.pi * self.F * p / self.T
        n = 2 * np.pi / self.period
        u = u0[None, :] + n * t[:, None]
        i = np.radians(self.i_deg)
        cu, su, cO, sO = np.cos(u), np.sin(u), np.cos(raan)[None, :], np.sin(raan)[None, :]
        x = self.a * (cO * cu - sO * su * np.cos(i))
        y = self.a * (sO * cu + cO * su * np.cos(i))
        z = self.a * (su * np.sin(i)) * np.ones_like(cO)
        return np.stack([x, y, z], axis=-1)


def surface_grid(step_deg: float = 5.0):
    """Latitude/longitude grid of the lunar surface (deg), poles included once each."""
    lats = np.arange(-90.0 + step_deg, 90.0, step_deg)
    lons = np.arange(0.0, 360.0, step_deg)
    la, lo = np.meshgrid(lats, lons, indexing="ij")
    lat = np.concatenate([[-90.0], la.ravel(), [90.0]])
    lon = np.concatenate([[0.0], lo.ravel(), [0.0]])
    return lat, lon


def visibility(w: Walker, lat_deg, lon_deg, t, min_elev_deg: float = 10.0, max_range_m: float | None = None, R=R_MOON):
    """Satellites above the elevation mask (and, with ``max_range_m``, within link reach)
    from each surface point at each time: counts of shape (len(t), n_points)."""
    return visibility_by_reach(w, lat_deg, lon_deg, t, min_elev_deg, [max_range_m], R)[0]


def visibility_by_reach(w: Walker, lat_deg, lon_deg, t, min_elev_deg: float, max_ranges_m, R=R_MOON):
    """:func:`visibility` for several link reaches at once (None: no reach limit), shape
    (len(max_ranges_m), len(t), n_points): the geometry is computed once for all of them."""
    lat = np.radians(np.asarray(lat_deg, dtype=float))
    lon = np.radians(np.asarray(lon_deg, dtype=float))
    t = np.atleast_1d(np.asarray(t, dtype=float))
    reach = [np.inf if r is None else float(r) for r in max_ranges_m]
    sin_min = np.sin(np.radians(min_elev_deg))
    counts = np.zeros((len(reach), len(t), len(lat)), dtype=int)
    sats = w.positions(t)  # (nt, T, 3)
    for j, tj in enumerate(t):
        th = lon + MOON_ROTATION * tj  # the surface turns under the inertial constellation
        up = np.stack([np.cos(lat) * np.cos(th), np.cos(lat) * np.sin(th), np.sin(lat)], axis=1)
        d = sats[j][None, :, :] - R * up[:, None, :]  # (npts, T, 3)
        rng = np.linalg.norm(d, axis=2)
        above = np.einsum("ptk,pk->pt", d, up) / rng >= sin_min
        for k, r in enumerate(reach):
            counts[k, j] = (above & (rng <= r)).sum(axis=1)
    return counts


def slant_range(a, elev_rad, R=R_MOON):
    """Distance from a surface point to a satellite at radius a seen at elevation el, m."""
    return np.sqrt(a**2 - (R * np.cos(elev_rad)) ** 2) - R * np.sin(elev_rad)
