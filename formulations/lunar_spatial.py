"""The lunar transfer in three dimensions, into a lunar orbit plane of given inclination and RAAN.

The problem of :mod:`formulations.lunar_transfer` with ``z``: the spatial bicircular
problem (Eq. (3) of seed 002 with z, :func:`formulations.core.pbrfbp.accel_gravity`), the
Sun in the Earth-Moon plane as Eq. (3) has it, and GEO in the Earth-Moon plane as in the
planar problem (an assumption of both: the real GEO is inclined 18-29 deg to the Moon's
orbit). The thrust points at azimuth ``th`` from the synodic x axis and elevation ``beta``
out of the Earth-Moon plane. Phases, clocks (with the three-dimensional distances), mesh
and transcription are the planar problem's; the boundary conditions add ``z = vz = 0`` at
departure and replace Eq. (9)'s circular velocity in the plane by a circular velocity in
the target plane (:func:`formulations.core.pbrfbp.orbit_normal` defines its frame).

The planar problem is the special case inclination 0: the same residuals with ``z = vz =
beta = 0`` (``tests/test_lunar_spatial.py`` holds them equal).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from formulations import lunar_transfer as lt
from formulations.core import pbrfbp as P

STATES = ("x", "y", "z", "vx", "vy", "vz", "mr", "t")
ANGLES = ("th", "beta")
"""Thrust azimuth from the synodic x axis and elevation out of the Earth-Moon plane, rad."""


@dataclass(frozen=True)
class SpatialTransferConfig(lt.TransferConfig):
    """A :class:`~formulations.lunar_transfer.TransferConfig` whose target circular orbit lies
    in the plane of inclination ``inclination_rad`` and right ascension of the ascending node
    ``raan_rad`` (:func:`formulations.core.pbrfbp.orbit_normal`)."""

    inclination_rad: float = 0.0
    raan_rad: float = 0.0

    @property
    def normal(self) -> np.ndarray:
        """Unit normal of the target orbit plane."""
        return P.orbit_normal(self.inclination_rad, self.raan_rad)


def spatial(cfg: lt.TransferConfig, inclination_rad: float = 0.0, raan_rad: float = 0.0) -> SpatialTransferConfig:
    """The spatial problem of a planar configuration, into the plane given."""
    fields = {f: getattr(cfg, f) for f in lt.TransferConfig.__dataclass_fields__}
    return SpatialTransferConfig(**fields, inclination_rad=inclination_rad, raan_rad=raan_rad)


def is_spatial(cfg: lt.TransferConfig) -> bool:
    return isinstance(cfg, SpatialTransferConfig)


def _g(ax, ay, az, vx, vy, vz, mr, th, beta, pi, cfg: lt.TransferConfig, cos=np.cos, sin=np.sin):
    """Time derivative of :data:`STATES`, Eq. (3) of seed 002 with z, TU^-1 units; in the plane
    (``az = vz = beta = 0``) that of :func:`formulations.lunar_transfer._g`."""
    at = pi * cfg.a_max / mr
    ac = at * cos(beta)
    return (
        vx,
        vy,
        vz,
        ax + 2 * vy + ac * cos(th),
        ay - 2 * vx + ac * sin(th),
        az + at * sin(beta),
        -pi * cfg.mdot,
        1.0,
    )


def state_bounds(cfg: lt.TransferConfig) -> dict[str, tuple[float, float]]:
    """Bounds of every state in :data:`STATES`: the planar problem's, and ``z``, ``vz`` as ``y``, ``vy``."""
    box = lt.state_bounds(cfg)
    return {**box, "z": box["y"], "vz": box["vy"]}


ANGLE_BOUNDS = {"th": (-np.inf, np.inf), "beta": (-0.5 * np.pi, 0.5 * np.pi)}

BOUNDARY = lt.BOUNDARY + ("z0", "vz0", "circ_z", "in_plane")
"""Names of :func:`boundary_conditions`, in its order: the planar ones (the events and the
arrival band on three-dimensional distances, ``circ_x`` and ``circ_y`` in the target plane),
then the departure in the Earth-Moon plane and the arrival's last circular-velocity
component and plane."""


def arrival_in_plane(last, normal, sqrt=np.sqrt) -> tuple:
    """Bodies of the circular-orbit conditions at the last node ``(x, y, z, vx, vy, vz)`` in the
    plane of unit normal ``normal``: ``r w - sqrt(mu / r) (n x d)`` (three components, ``w`` the
    Moon-relative velocity in a non-rotating frame, ``d`` the Moon-relative position) and
    ``n . d``. With ``n = z_hat`` the first two are Eq. (9)'s ``circ_x`` and ``circ_y``
    multiplied through by r, as in the planar problem."""
    x, y, z, vx, vy, vz = last[:6]
    nx, ny, nz = (float(v) for v in normal)
    dx = x - 1 + P.MU
    rf = sqrt(dx**2 + y**2 + z**2)
    vc = sqrt(P.MU / rf)
    wx, wy = vx - y, vy + dx
    cross = (ny * z - nz * y, nz * dx - nx * z, nx * y - ny * dx)
    return (
        wx * rf - vc * cross[0],
        wy * rf - vc * cross[1],
        vz * rf - vc * cross[2],
        nx * dx + ny * y + nz * z,
    )


def boundary_conditions(cfg: SpatialTransferConfig, first, last, departure, capture, sqrt=np.sqrt) -> dict:
    """Every boundary condition of :data:`BOUNDARY` as ``name: (lower, body, upper)``, from the
    states of :data:`STATES` at the first and last node and ``(x, y, z)`` at the two phase
    events (:func:`formulations.lunar_transfer.boundary_conditions` for the rest)."""
    planar = [STATES.index(k) for k in lt.STATES]
    cond = lt.boundary_conditions(
        cfg, [first[k] for k in planar], [last[k] for k in planar], departure[:2], capture[:2], sqrt=sqrt
    )
    r_dep, r_cap = cfg.r_departure_m / P.DU, cfg.r_capture_m / P.DU
    lo, hi = (cfg.r_target_m - cfg.band_m) / P.DU, (cfg.r_target_m + cfg.band_m) / P.DU
    circ = arrival_in_plane(last, cfg.normal, sqrt=sqrt)
    dxf = last[0] - 1 + P.MU
    cond.update(
        {
            "departure_end": (r_dep**2, (departure[0] + P.MU) ** 2 + departure[1] ** 2 + departure[2] ** 2, r_dep**2),
            "capture_start": (r_cap**2, (capture[0] - 1 + P.MU) ** 2 + capture[1] ** 2 + capture[2] ** 2, r_cap**2),
            "arrival_band": (lo**2, dxf**2 + last[1] ** 2 + last[2] ** 2, hi**2),
            "circ_x": (0.0, circ[0], 0.0),
            "circ_y": (0.0, circ[1], 0.0),
            "z0": (0.0, first[2], 0.0),
            "vz0": (0.0, first[5], 0.0),
            "circ_z": (0.0, circ[2], 0.0),
            "in_plane": (0.0, circ[3], 0.0),
        }
    )
    return {name: cond[name] for name in BOUNDARY}


def lifted(sol: dict) -> dict:
    """A planar solution or guess as one of the spatial problem: ``z = vz = beta = 0``."""
    zero = np.zeros_like(np.asarray(sol["x"], float))
    return {**sol, **{k: sol.get(k, zero) for k in ("z", "vz", "beta")}}


def segment_derivatives(sol: dict, cfg: lt.TransferConfig) -> np.ndarray:
    """d/dt of every state of :data:`STATES` at every segment's first node, midpoint and end
    node under the segment's throttle, shape (3, 8, N)."""
    ax, ay, az = P.accel_gravity(sol["x"], sol["y"], sol["t"], float(sol["phi0"]), z=sol["z"])
    pi = lt.segment_throttle(sol)
    out = []
    for sl in (slice(0, -1, 2), slice(1, None, 2), slice(2, None, 2)):
        args = [sol[k][sl] for k in ("vx", "vy", "vz", "mr", "th", "beta")]
        g = _g(ax[sl], ay[sl], az[sl], *args, pi, cfg)
        out.append([np.broadcast_to(v, pi.shape) for v in g])
    return np.array(out, float)
