"""Where a transfer's arrival plane lies in a non-rotating frame, and the departure months
that put each plane of a Walker constellation in its place (seed 002 Sec 4.1, beyond the
paper).

The bicircular problem (Eq. 3 of seed 002) repeats every synodic month: a departure with
the same Sun phase ``phi0`` one synodic month later flies the same synodic-frame transfer,
while the synodic frame itself has turned by a little more than one revolution in inertial
space. So one verified transfer flown a whole number of months apart puts the planes of a
constellation :data:`MONTH_RAAN_SHIFT_RAD` apart in RAAN each month; what is left of each
plane's RAAN is turned after arrival (Eq. 11).

The inertial frame: Moon-centred, its x axis the Earth-Moon line at an instant when the Sun
phase is zero (the Sun on the synodic +x axis), its z the Earth-Moon angular momentum, as
in :func:`formulations.core.pbrfbp.orbit_normal`. Times are in TU, angles in rad.
"""

from __future__ import annotations

import math

import numpy as np

from formulations.core import pbrfbp as P

SYNODIC_MONTH_TU = 2.0 * math.pi / abs(P.WS)
"""Period of the Sun phase in the synodic frame (``omega_s`` of Eq. 3), TU."""

MONTH_RAAN_SHIFT_RAD = SYNODIC_MONTH_TU % (2.0 * math.pi)
"""How far the synodic frame turns in inertial space beyond one revolution in a synodic
month (the frame turns at 1 rad/TU): the RAAN shift of the same transfer flown a month
later, about 29.1 deg."""


def frame_longitude(phi0, t):
    """Inertial longitude of the synodic x axis at time ``t`` after a departure with Sun phase
    ``phi0``: the departure's calendar instant is ``phi0 / omega_s`` after an instant of Sun
    phase zero (``omega_s < 0``: the Sun phase falls with time), plus whole synodic months."""
    return phi0 / P.WS + t


def inertial_raan(raan_arrival_rad, phi0, t_f):
    """RAAN in the inertial frame of an arrival whose RAAN is ``raan_arrival_rad`` in the
    synodic frame at the arrival time ``t_f`` (:func:`formulations.core.pbrfbp.lunar_plane`)."""
    return (raan_arrival_rad + frame_longitude(phi0, t_f)) % (2.0 * math.pi)


def plane_angle(inclination_rad, d_raan_rad):
    """Angle between two orbit planes of one inclination whose RAANs differ by ``d_raan_rad``
    (spherical law of cosines on the two normals)."""
    c = np.cos(inclination_rad) ** 2 + np.sin(inclination_rad) ** 2 * np.cos(d_raan_rad)
    return np.arccos(np.clip(c, -1.0, 1.0))


def _wrap(a):
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def plane_schedule(planes: int, months_max: int) -> list[dict]:
    """The departure month (0..``months_max`` after the first plane's) of each of ``planes``
    Walker planes (RAANs ``2 pi k / planes`` apart) that fly one transfer, and the RAAN each
    is left short of its place (rad, signed). Each plane takes the month nearest its place;
    the constellation's own orientation is free, so the residuals are centred about zero."""
    if planes < 1 or months_max < 0:
        raise ValueError(f"expected planes >= 1 and months_max >= 0, got {planes}, {months_max}")
    months, residual = [], []
    for k in range(planes):
        place = 2.0 * math.pi * k / planes
        m = min(range(months_max + 1), key=lambda m: abs(_wrap(place - m * MONTH_RAAN_SHIFT_RAD)))
        months.append(m)
        residual.append(_wrap(place - m * MONTH_RAAN_SHIFT_RAD))
    centre = 0.5 * (max(residual) + min(residual))
    return [
        {"plane": k + 1, "month": m, "wait_days": m * SYNODIC_MONTH_TU * P.TU / 86400.0, "raan_left_rad": r - centre}
        for k, (m, r) in enumerate(zip(months, residual))
    ]
