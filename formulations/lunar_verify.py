"""Independent checks of a collocated lunar transfer (:mod:`formulations.lunar_transfer`).

- :func:`segment_jumps`: every segment re-propagated by DOP853 from its own first node with
  the collocated controls (the segment's constant throttle, the angle's quadratic through
  node, midpoint and node in the segment's regularized time), compared with its end node. The jumps
  are what a spacecraft flying the published nodes would have to correct: the sum of the
  velocity jumps is the correction delta-V. Whole-arc propagation cannot check a 240-day
  weak-stability-boundary transfer (an error at departure grows about 1e20-fold by the
  arrival, as measured in the design notes); segment by segment it can.
- :func:`fast_segment_errors`: the same jumps by classical RK4 vectorized over all segments
  (fixed steps): a cheap estimate for mesh refinement, not the verification.
- :func:`thrust_dv_bound`: a lower bound on the thrust delta-V from the Earth-Moon Jacobi
  constant along the trajectory. Along Eq. (3) of seed 002 ``dC/dt = -2 v . a_sun - 2 v . a_T``
  (the Coriolis term does no work), so over a window ``|Delta C + 2 int v . a_sun dt|
  = 2 |int v . a_T dt| <= 2 v_max int |a_T| dt``: the thrust delta-V of the window is at least
  ``|Delta C - W_sun| / (2 v_max)`` with ``W_sun = -2 int v . a_sun dt``. Summed over
  windows of the phases (a finer partition, a tighter bound). A transfer whose thrust
  delta-V is below it is not a trajectory of the dynamics.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from formulations import lunar_spatial as ls
from formulations import lunar_transfer as lt
from formulations.core import pbrfbp as P
from formulations.core.constants import G0

STATE_ROWS = ("t", "x", "y", "vx", "vy")
SPATIAL_ROWS = ("t", "x", "y", "z", "vx", "vy", "vz")
"""The propagated states before the mass (kg), in the plane and in space."""


def _rows(cfg: lt.TransferConfig) -> tuple:
    return SPATIAL_ROWS if ls.is_spatial(cfg) else STATE_ROWS


@dataclass(frozen=True)
class Tolerance:
    """The verification rule a flown transfer must meet.

    Attributes:
        position_km, velocity_ms, mass_rel: largest jump of any segment (mass as a share of m0).
        correction_dv_ms: largest sum of the velocity jumps (the correction delta-V).
        mf_change: largest change of m_f/m_0 when every segment is split in two once more.
    """

    position_km: float = 0.1
    velocity_ms: float = 0.01
    mass_rel: float = 1e-6
    correction_dv_ms: float = 1.0
    mf_change: float = 1e-4

    def error_ratio(self, jumps: dict, share: float = 0.5) -> np.ndarray:
        """Every segment's jumps against the rule, as one ratio (above 1: refine it).

        ``share`` of the correction budget goes to the segments that are kept: the velocity
        tolerance of a segment is the largest jump such that all jumps up to it sum to at
        most that share (but never below an even spread of it, ``share x budget / n``, nor
        above the per-segment rule). Accurate segments are then left alone and the
        refinement goes where the error is, instead of cutting every segment once the
        budget per segment falls below the bulk's error."""
        v = np.asarray(jumps["velocity_ms"], float)
        budget = share * self.correction_dv_ms
        ordered = np.sort(v)
        # all jumps up to ordered[i], ties included
        upto = np.cumsum(ordered)[np.searchsorted(ordered, ordered, side="right") - 1]
        kept = ordered[upto <= budget]
        v_tol = min(self.velocity_ms, max(budget / v.size, float(kept[-1]) if kept.size else 0.0))
        return np.maximum.reduce(
            [jumps["position_km"] / self.position_km, v / v_tol, jumps["mass_rel"] / self.mass_rel]
        )

    def failures(self, v: dict) -> list[str]:
        """What a verification (:func:`verify`) breaks of the rule, as sentences; empty if none."""
        out = []
        for key, lim, what in (
            ("max_position_jump_km", self.position_km, "km position jump"),
            ("max_velocity_jump_ms", self.velocity_ms, "m/s velocity jump"),
            ("max_mass_jump_rel", self.mass_rel, "m0 mass jump"),
            ("correction_dv_ms", self.correction_dv_ms, "m/s correction delta-V"),
        ):
            if not v[key] <= lim:
                out.append(f"{what} {v[key]:.3g} exceeds {lim:g}")
        change = v.get("mf_m0_change_last_refinement")
        if change is None:
            out.append("no every-segment split was solved, so the mesh's convergence of m_f/m_0 is unmeasured")
        elif not abs(change) <= self.mf_change:
            out.append(f"m_f/m_0 changed by {change:.2g} in the last refinement (at most {self.mf_change:g})")
        if v["thrust_dv_ms"] < v["thrust_dv_bound_ms"]:
            out.append(
                f"thrust delta-V {v['thrust_dv_ms']:.1f} m/s is below the Jacobi bound "
                f"{v['thrust_dv_bound_ms']:.1f} m/s"
            )
        return out


def _starts(sol: dict, cfg: lt.TransferConfig) -> np.ndarray:
    """(t, x, y, vx, vy, m in kg) at every segment's first node, shape (6, N); in space
    (t, x, y, z, vx, vy, vz, m), shape (8, N)."""
    return np.array([sol[k][0:-1:2] for k in _rows(cfg)] + [sol["mr"][0:-1:2] * cfg.m0_kg])


def _ends(sol: dict, cfg: lt.TransferConfig) -> np.ndarray:
    return np.array([sol[k][2::2] for k in _rows(cfg)] + [sol["mr"][2::2] * cfg.m0_kg])


def _rhs_s(z, rate, pi, angles, phi0, cfg: lt.TransferConfig):
    """d/ds of the propagated states at clock rate ``rate = dt/ds``, the thrust at ``angles``
    (``th``, and ``beta`` in space): pbrfbp's own right-hand side, not the collocation's."""
    if ls.is_spatial(cfg):
        d = P.rhs_spatial(z[0], z[1:8], phi0, pi, angles[0], angles[1], cfg.tmax_N, cfg.isp_s)
    else:
        d = P.rhs(z[0], z[1:6], phi0, pi, angles[0], cfg.tmax_N, cfg.isp_s)
    return rate * np.concatenate([np.ones((1,) + np.shape(z[0])), d])


def _controls(sol: dict, cfg: lt.TransferConfig, j, tau):
    """Throttle and thrust angles at fraction ``tau`` of segments ``j``
    (:func:`formulations.lunar_transfer.segment_controls`)."""
    pi, th = lt.segment_controls(sol["pi"], sol["th"], j, tau)
    if not ls.is_spatial(cfg):
        return pi, (th,)
    return pi, (th, lt.segment_controls(sol["pi"], sol["beta"], j, tau)[1])


def _clock(cfg: lt.TransferConfig, phase, z):
    """dt/ds of the propagated states ``z`` (rows of :func:`_starts`) with the clock of ``phase``."""
    zz = z[3] if ls.is_spatial(cfg) else None
    if np.ndim(phase) == 0:
        return cfg.clock(int(phase), z[1], z[2], z=zz)
    return lt.clock_of(cfg, phase, z[1], z[2], zz)


def propagate_segment(sol: dict, cfg: lt.TransferConfig, j: int, z0=None, rtol: float = 1e-12) -> np.ndarray:
    """The propagated states (:func:`_starts`' rows) at the end of segment j, by DOP853 from
    ``z0`` (default: its first node) under the segment's collocated controls."""
    ds = float(lt.segment_ds(sol)[j])
    p = int(sol["phase"][j])
    phi0 = float(sol["phi0"])

    def f(s, z):
        pi, angles = _controls(sol, cfg, j, s / ds)
        return _rhs_s(z, _clock(cfg, p, z), pi, angles, phi0, cfg)

    z = _starts(sol, cfg)[:, j] if z0 is None else np.asarray(z0, float)
    return solve_ivp(f, (0.0, ds), z, method="DOP853", rtol=rtol, atol=rtol * 1e-3).y[:, -1]


def _jumps(ends: np.ndarray, sol: dict, cfg: lt.TransferConfig) -> dict:
    d = ends - _ends(sol, cfg)
    k = (len(d) - 2) // 2  # position components
    return {
        "position_km": np.sqrt(np.sum(d[1 : 1 + k] ** 2, axis=0)) * P.DU / 1e3,
        # a synodic velocity difference at (nearly) one point: the inertial one to
        # within omega x (position jump), under 0.3 mm/s per 100 m
        "velocity_ms": np.sqrt(np.sum(d[1 + k : 1 + 2 * k] ** 2, axis=0)) * P.VU,
        "mass_rel": np.abs(d[-1]) / cfg.m0_kg,
        "time_s": np.abs(d[0]) * P.TU,
    }


def segment_jumps(sol: dict, cfg: lt.TransferConfig, rtol: float = 1e-12) -> dict:
    """Per segment: position (km), velocity (m/s), mass (fraction of m0) and time (s) jumps
    of the DOP853 re-propagation against the end node. See the module docstring."""
    ends = np.array([propagate_segment(sol, cfg, j, rtol=rtol) for j in range(len(sol["phase"]))]).T
    return _jumps(ends, sol, cfg)


def fast_segment_errors(sol: dict, cfg: lt.TransferConfig, substeps: int = 64) -> dict:
    """The jumps of :func:`segment_jumps` by vectorized RK4 with ``substeps`` steps per segment."""
    z = _starts(sol, cfg)
    n = z.shape[1]
    j = np.arange(n)
    ds = lt.segment_ds(sol)
    ph = np.asarray(sol["phase"])
    phi0 = float(sol["phi0"])

    def f(tau, z):
        pi, angles = _controls(sol, cfg, j, tau)
        return ds * _rhs_s(z, _clock(cfg, ph, z), pi, angles, phi0, cfg)

    d = 1.0 / substeps
    for k in range(substeps):
        tau = k * d
        k1 = f(tau, z)
        k2 = f(tau + d / 2, z + d / 2 * k1)
        k3 = f(tau + d / 2, z + d / 2 * k2)
        k4 = f(tau + d, z + d * k3)
        z = z + d / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return _jumps(z, sol, cfg)


def thrust_dv(sol: dict, cfg: lt.TransferConfig) -> float:
    """Thrust delta-V, m/s: ``g0 Isp ln(m0 / m_f)`` (the integral of the thrust acceleration)."""
    return G0 * cfg.isp_s * math.log(1.0 / float(sol["mr"][-1]))


def thrust_dv_bound(sol: dict, cfg: lt.TransferConfig, windows: int = 16) -> dict:
    """Lower bound on the thrust delta-V from the Jacobi constant (module docstring), m/s.

    Each phase is cut into ``windows`` windows of consecutive segments (any partition gives
    a valid bound; a finer one a tighter bound, since each window has its own ``v_max``); the
    bound is the sum over all windows, given per phase."""
    x, y, vx, vy, t = (np.asarray(sol[k]) for k in ("x", "y", "vx", "vy", "t"))
    if ls.is_spatial(cfg):
        z, vz = np.asarray(sol["z"]), np.asarray(sol["vz"])
        sx, sy, sz = P.accel_sun(x, y, t, float(sol["phi0"]), z=z)
        power = vx * sx + vy * sy + vz * sz  # v . a_sun, DU^2/TU^3
        C = P.jacobi(x, y, vx, vy, z, vz)
        speed = np.sqrt(vx**2 + vy**2 + vz**2)
    else:
        sx, sy = P.accel_sun(x, y, t, float(sol["phi0"]))
        power = vx * sx + vy * sy  # v . a_sun, DU^2/TU^3
        C = P.jacobi(x, y, vx, vy)
        speed = np.hypot(vx, vy)
    ph = np.asarray(sol["phase"])
    ds = lt.segment_ds(sol)
    # Simpson per segment of v . a_sun dt, every point with its segment's phase clock
    r0, rc, r1 = lt.segment_clocks(sol, cfg)
    seg_int = ds / 6 * (power[0:-1:2] * r0 + 4 * power[1::2] * rc + power[2::2] * r1)
    phases = []
    total = 0.0
    for p in range(len(lt.PHASES)):
        seg = np.flatnonzero(ph == p)
        parts = []
        for idx in np.array_split(seg, min(windows, seg.size)):
            a, b = 2 * idx[0], 2 * idx[-1] + 2
            dC = float(C[b] - C[a])
            w_sun = float(-2 * seg_int[idx].sum())
            vmax = float(speed[a : b + 1].max())
            parts.append((dC, w_sun, vmax, abs(dC - w_sun) / (2 * vmax) * P.VU))
        dv = sum(q[3] for q in parts)
        total += dv
        phases.append(
            {
                "phase": lt.PHASES[p],
                "delta_C": sum(q[0] for q in parts),
                "sun_work": sum(q[1] for q in parts),
                "v_max_ms": max(q[2] for q in parts) * P.VU,
                "bound_ms": dv,
            }
        )
    return {"bound_ms": total, "phases": phases, "windows_per_phase": windows}


def verify(sol: dict, cfg: lt.TransferConfig, rtol: float = 1e-12) -> dict:
    """The figures of the issue's verification rule, with the per-segment jumps."""
    j = segment_jumps(sol, cfg, rtol)
    bound = thrust_dv_bound(sol, cfg)
    return {
        "max_position_jump_km": float(j["position_km"].max()),
        "max_velocity_jump_ms": float(j["velocity_ms"].max()),
        "max_mass_jump_rel": float(j["mass_rel"].max()),
        "correction_dv_ms": float(j["velocity_ms"].sum()),
        "thrust_dv_ms": thrust_dv(sol, cfg),
        "thrust_dv_bound_ms": bound["bound_ms"],
        "bound_phases": bound["phases"],
        "jumps": j,
    }
