"""Minimum-fuel GEO-to-lunar-orbit low-thrust transfer as a Pyomo collocation block (seed 002 Sec 3).

Dynamics: the planar bicircular restricted four-body problem, Eq. (3) of seed 002
(:mod:`formulations.core.pbrfbp`), state ``(x, y, vx, vy)`` in DU and DU/TU, mass as
``mr = m / m0`` (-), controls throttle ``pi`` in [0, 1] and thrust angle ``theta`` (rad from
the synodic x axis; unbounded so that it can turn continuously through the lunar spiral).

Transcription: **separated** Hermite-Simpson collocation (states and controls at every
node and every segment midpoint are variables; the midpoint interpolation and Simpson
quadrature are separate constraints), on a uniform mesh of a regularized independent
variable ``s`` with ``dt/ds = 1 / (c0 + n_E + n_M)``
(:func:`~formulations.core.pbrfbp.sundman_rate`). Time ``t`` (TU) is a state; the total
``S`` of ``s`` is free, so the final time is free. A uniform mesh in ``s`` puts equal steps
in time on the long coast and equal angles per revolution at GEO departure and through the
lunar spiral, where the dynamics are fastest. The dynamics are written in the segment index
``sigma = n s / S`` (one unit per segment), with the clock variable
``w = dt/dsigma = (S / n) dt/ds``: ``S`` then enters only the clock equalities, not every
collocation constraint, which cuts the Lagrangian Hessian from 166 000 to 54 000 nonzeros
on the 624-segment transfer and IPOPT's time per iteration by about 40 %.

Boundary conditions: Eq. (5) start on the GEO radius, Eq. (6) impulse parallel to the GEO
velocity (no radial inertial velocity), Eq. (7) impulse at most ``V_GEO / 2``; Eq. (8)
final radius in the band about the Moon, Eq. (9) circular velocity at the final radius
(imposed as two equalities: the paper's epsilon is the solver tolerance here). The Sun's
phase ``phi0`` at departure is free (the departure date is free). Objective: Eq. (4),
J = -m_f, here ``-mr[N]``.

:func:`initialize` loads a forward simulation (:mod:`formulations.lunar_guess`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pyomo.environ as pyo

from formulations.core import pbrfbp as P
from formulations.core.constants import G0


@dataclass(frozen=True)
class TransferConfig:
    """Configuration of a lunar-transfer block.

    Attributes:
        m0_kg: wet mass after the departure impulse, kg.
        tmax_N: maximum thrust, N.
        isp_s: specific impulse, s.
        n_segments: Hermite-Simpson segments of the uniform mesh in s.
        c0: weight of physical time in the regularized clock, 1/TU.
        r_target_m: final lunar-orbit radius, m, and ``band_m`` its half-width (Eq. 8).
        r_geo_m: departure radius, m (Eq. 5).
        dv0_max_ms: bound on the departure impulse, m/s (Eq. 7: V_GEO / 2 in the paper).
        tf_days: bounds on the transfer time, days.
    """

    m0_kg: float
    tmax_N: float
    isp_s: float
    n_segments: int = 400
    c0: float = 3.0
    r_target_m: float = 4000e3
    band_m: float = 50e3
    r_geo_m: float = P.R_GEO_M
    dv0_max_ms: float | None = None
    tf_days: tuple[float, float] = (100.0, 200.0)

    @property
    def a_max(self) -> float:
        """Thrust acceleration at full throttle and m0, DU/TU^2."""
        return self.tmax_N / self.m0_kg / P.AU_ACC

    @property
    def mdot(self) -> float:
        """Mass-ratio flow at full throttle, 1/TU."""
        return self.tmax_N / (self.isp_s * G0) * P.TU / self.m0_kg

    @property
    def v_geo(self) -> float:
        """GEO circular speed, DU/TU (Eq. 7)."""
        return math.sqrt((1 - P.MU) / (self.r_geo_m / P.DU))


def _f(w, ax, ay, vx, vy, mr, th, pi, cfg: TransferConfig):
    """Right side in sigma of ``(x, y, vx, vy, mr, t)``: dz/dsigma = w dz/dt with
    ``w = dt/dsigma`` (TU), Eq. (3) of seed 002."""
    at = pi * cfg.a_max / mr
    return (w * vx, w * vy, w * (ax + 2 * vy + at * pyo.cos(th)), w * (ay - 2 * vx + at * pyo.sin(th)),
            -w * pi * cfg.mdot, w)


STATES = ("x", "y", "vx", "vy", "mr", "t")


def _clock(b: pyo.Block, x, y):
    """``w = (S / n) dt/ds`` at a point (x, y) of block ``b``, TU per segment."""
    return b.S / b.cfg.n_segments * P.sundman_rate(x, y, b.cfg.c0, sqrt=pyo.sqrt)


def build(b: pyo.Block, cfg: TransferConfig) -> None:
    """Add variables, collocation constraints, boundary conditions and the objective to ``b``."""
    n = cfg.n_segments
    b.cfg = cfg
    b.K = pyo.RangeSet(0, n)          # nodes
    b.J = pyo.RangeSet(0, n - 1)      # segments (midpoints)
    big = 10.0
    # states at nodes (suffix n) and midpoints (suffix c); DU, DU/TU, -, TU
    bounds = {"x": (-big, big), "y": (-big, big), "vx": (-big, big), "vy": (-big, big),
              "mr": (0.3, 1.0), "t": (0.0, cfg.tf_days[1] * 86400 / P.TU)}
    for s in STATES:
        setattr(b, s, pyo.Var(b.K, bounds=bounds[s], initialize=0.5))
        setattr(b, s + "_c", pyo.Var(b.J, bounds=bounds[s], initialize=0.5))
    b.pi = pyo.Var(b.K, bounds=(0.0, 1.0), initialize=0.0, doc="throttle, -")
    b.pi_c = pyo.Var(b.J, bounds=(0.0, 1.0), initialize=0.0)
    b.th = pyo.Var(b.K, initialize=0.0, doc="thrust angle from the synodic x axis, rad")
    b.th_c = pyo.Var(b.J, initialize=0.0)
    b.phi0 = pyo.Var(initialize=0.0, doc="Sun phase at departure, rad")
    b.S = pyo.Var(bounds=(1.0, 1e5), initialize=100.0, doc="total regularized time s, -")

    # The gravity gradient and the clock rate at every point are variables defined by
    # equalities, so each is written (and differentiated) once, not in every constraint
    # that uses it: this cuts IPOPT's function-evaluation time several-fold.
    for suffix, idx in (("", b.K), ("_c", b.J)):
        setattr(b, "w" + suffix, pyo.Var(idx, bounds=(0.0, None), initialize=0.1,
                                         doc="clock rate dt/dsigma = (S / n) dt/ds, TU per segment"))
        setattr(b, "ax" + suffix, pyo.Var(idx, initialize=0.0, doc="dOmega4/dx, DU/TU^2"))
        setattr(b, "ay" + suffix, pyo.Var(idx, initialize=0.0, doc="dOmega4/dy, DU/TU^2"))
        x, y, t = (getattr(b, v + suffix) for v in ("x", "y", "t"))
        w, ax, ay = (getattr(b, v + suffix) for v in ("w", "ax", "ay"))

        def grav(_, i, k, x=x, y=y, t=t, ax=ax, ay=ay):
            g = P.accel_gravity(x[i], y[i], t[i], b.phi0, sqrt=pyo.sqrt, cos=pyo.cos, sin=pyo.sin)
            return (ax, ay)[k][i] == g[k]
        setattr(b, "grav" + suffix, pyo.Constraint(idx, range(2), rule=grav))
        # w = (S / n) dt/ds: the only place S enters the dynamics
        setattr(b, "clock" + suffix, pyo.Constraint(
            idx, rule=lambda _, i, x=x, y=y, w=w: w[i] == _clock(b, x[i], y[i])))

    def node(i):
        return (b.x[i], b.y[i], b.vx[i], b.vy[i], b.mr[i], b.t[i])

    def mid(j):
        return (b.x_c[j], b.y_c[j], b.vx_c[j], b.vy_c[j], b.mr_c[j], b.t_c[j])

    b.f = pyo.Expression(b.K, range(6), initialize=lambda _, i, k: 0)
    b.f_c = pyo.Expression(b.J, range(6), initialize=lambda _, j, k: 0)
    for i in b.K:
        for k, e in enumerate(_f(b.w[i], b.ax[i], b.ay[i], b.vx[i], b.vy[i], b.mr[i], b.th[i], b.pi[i], cfg)):
            b.f[i, k] = e
    for j in b.J:
        for k, e in enumerate(_f(b.w_c[j], b.ax_c[j], b.ay_c[j], b.vx_c[j], b.vy_c[j], b.mr_c[j],
                                 b.th_c[j], b.pi_c[j], cfg)):
            b.f_c[j, k] = e

    # Hermite-Simpson on a unit step in sigma
    b.interp = pyo.Constraint(b.J, range(6), rule=lambda _, j, k: mid(j)[k] == 0.5 * (node(j)[k] + node(j + 1)[k])
                              + (b.f[j, k] - b.f[j + 1, k]) / 8)
    b.simpson = pyo.Constraint(b.J, range(6), rule=lambda _, j, k: node(j + 1)[k] - node(j)[k]
                               == (b.f[j, k] + 4 * b.f_c[j, k] + b.f[j + 1, k]) / 6)

    # departure: Eqs. (5)-(7) of seed 002
    r_geo = cfg.r_geo_m / P.DU
    x0, y0, vx0, vy0 = b.x[0], b.y[0], b.vx[0], b.vy[0]
    b.t0 = pyo.Constraint(expr=b.t[0] == 0)
    b.m0 = pyo.Constraint(expr=b.mr[0] == 1)
    b.geo_radius = pyo.Constraint(expr=(x0 + P.MU) ** 2 + y0**2 == r_geo**2)
    b.geo_tangent = pyo.Constraint(expr=(x0 + P.MU) * (vx0 - y0) + y0 * (vy0 + x0 + P.MU) == 0)
    # impulse vector = inertial velocity - GEO velocity (-V sin g, V cos g), with
    # (cos g, sin g) = ((x0 + mu), y0) / r_geo on the GEO circle
    v_geo = cfg.v_geo
    dv_max = (cfg.dv0_max_ms / P.VU) if cfg.dv0_max_ms is not None else 0.5 * v_geo
    b.dvx0 = pyo.Expression(expr=vx0 - y0 + v_geo * y0 / r_geo)
    b.dvy0 = pyo.Expression(expr=vy0 + x0 + P.MU - v_geo * (x0 + P.MU) / r_geo)
    b.impulse_bound = pyo.Constraint(expr=b.dvx0**2 + b.dvy0**2 <= dv_max**2)
    # prograde: the impulse points along the GEO velocity
    b.prograde = pyo.Constraint(expr=b.dvx0 * (-y0) + b.dvy0 * (x0 + P.MU) >= 0)

    # arrival: Eqs. (8)-(9)
    xf, yf, vxf, vyf = b.x[n], b.y[n], b.vx[n], b.vy[n]
    dxf = xf - 1 + P.MU
    r2sq = dxf**2 + yf**2
    lo, hi = (cfg.r_target_m - cfg.band_m) / P.DU, (cfg.r_target_m + cfg.band_m) / P.DU
    b.arrival_band = pyo.Constraint(expr=pyo.inequality(lo**2, r2sq, hi**2))
    # circular velocity (-Vc sin g, Vc cos g) with Vc = sqrt(mu / r): multiply through by r
    # so that w r = sqrt(mu r) (-sin g, cos g) r / r = sqrt(mu / r) (-dy, dx)
    rf = pyo.sqrt(r2sq)
    b.circ_x = pyo.Constraint(expr=(vxf - yf) * rf + pyo.sqrt(P.MU / rf) * yf == 0)
    b.circ_y = pyo.Constraint(expr=(vyf + dxf) * rf - pyo.sqrt(P.MU / rf) * dxf == 0)
    t_lo, t_hi = (d * 86400 / P.TU for d in cfg.tf_days)
    b.tf_bounds = pyo.Constraint(expr=pyo.inequality(t_lo, b.t[n], t_hi))

    b.mf = pyo.Expression(expr=b.mr[n], doc="final to initial mass, -")
    b.obj = pyo.Objective(expr=-b.mr[n])


def _set_within_bounds(var, value: float) -> None:
    lb, ub = var.bounds
    var.set_value(min(max(value, lb if lb is not None else value), ub if ub is not None else value))


def initialize(b: pyo.Block, guess: dict[str, np.ndarray]) -> None:
    """Load a guess sampled at the nodes and midpoints of the mesh.

    ``guess`` holds ``S``, ``phi0`` and, for every name in :data:`STATES` plus ``pi`` and
    ``th``, an array of length ``2 n + 1`` (node, midpoint, node, ...).
    """
    n = b.cfg.n_segments
    b.S.set_value(float(guess["S"]))
    b.phi0.set_value(float(guess["phi0"]))
    for name in STATES + ("pi", "th"):
        arr = np.asarray(guess[name], float)
        if arr.size != 2 * n + 1:
            raise ValueError(f"guess {name!r} has {arr.size} samples for {2 * n + 1}")
        node, mid = getattr(b, name), getattr(b, name + "_c")
        for i in range(n + 1):
            _set_within_bounds(node[i], arr[2 * i])
        for j in range(n):
            _set_within_bounds(mid[j], arr[2 * j + 1])
    phi0 = b.phi0.value
    for suffix, idx in (("", b.K), ("_c", b.J)):
        x, y, t = (getattr(b, v + suffix) for v in ("x", "y", "t"))
        for i in idx:
            xi, yi, ti = x[i].value, y[i].value, t[i].value
            ax, ay = P.accel_gravity(xi, yi, ti, phi0)
            getattr(b, "ax" + suffix)[i].set_value(float(ax))
            getattr(b, "ay" + suffix)[i].set_value(float(ay))
            # the clock's own expression, so that its equality holds exactly
            getattr(b, "w" + suffix)[i].set_value(pyo.value(_clock(b, x[i], y[i])))


def solution(b: pyo.Block) -> dict[str, np.ndarray]:
    """Nodes and midpoints interleaved (length 2 n + 1) of every state and control, plus scalars."""
    n = b.cfg.n_segments
    out: dict[str, np.ndarray] = {}
    for name in STATES + ("pi", "th"):
        node, mid = getattr(b, name), getattr(b, name + "_c")
        arr = np.empty(2 * n + 1)
        arr[0::2] = [pyo.value(node[i]) for i in range(n + 1)]
        arr[1::2] = [pyo.value(mid[j]) for j in range(n)]
        out[name] = arr
    out["S"] = np.array(pyo.value(b.S))
    out["phi0"] = np.array(pyo.value(b.phi0))
    return out


STEERING = ("theta", "psi")
"""How the optimized thrust direction is held when the controls are re-integrated: ``theta``
fixed in the synodic frame (as the NLP has it), or ``psi``, the same thrust expressed as
its angle to the synodic velocity at the nodes, so that it turns with the velocity."""


def control_interpolant(sol: dict[str, np.ndarray], steering: str = "theta"):
    """Throttle and angle as functions of s: the quadratic through node, midpoint, node of
    each segment (the control representation Hermite-Simpson assumes). The angle is theta
    or, with ``steering="psi"``, the thrust-to-velocity angle (unwrapped)."""
    n = (sol["pi"].size - 1) // 2
    h = float(sol["S"]) / n
    angle = sol["th"] if steering == "theta" else np.unwrap(sol["th"] - np.arctan2(sol["vy"], sol["vx"]))

    def u(s: float) -> tuple[float, float]:
        j = min(max(int(s // h), 0), n - 1)
        return _segment_controls(sol["pi"], angle, j, s / h - j)
    return u


def _segment_controls(pi, angle, j, tau):
    """Throttle (clipped to [0, 1]) and angle at fraction ``tau`` (0 .. 1) of segment(s) ``j``:
    the quadratic through its node, midpoint and next node. ``j`` and ``tau`` may be arrays."""
    l0, l1, l2 = 2 * (tau - 0.5) * (tau - 1), -4 * tau * (tau - 1), 2 * tau * (tau - 0.5)
    out = [l0 * a[2 * j] + l1 * a[2 * j + 1] + l2 * a[2 * j + 2] for a in (pi, angle)]
    return np.clip(out[0], 0.0, 1.0), out[1]


def _controlled_rhs(sol: dict[str, np.ndarray], cfg: TransferConfig, steering: str = "theta"):
    """d/ds of ``(t, x, y, vx, vy, m)`` (m in kg) under the solution's interpolated controls."""
    if steering not in STEERING:
        raise ValueError(f"steering {steering!r} not in {STEERING}")
    u = control_interpolant(sol, steering)
    phi0 = float(sol["phi0"])

    def f(s, z):
        pi, a = u(s)
        th = a if steering == "theta" else a + np.arctan2(z[4], z[3])
        w = P.sundman_rate(z[1], z[2], cfg.c0)
        return np.concatenate([[w], w * P.rhs(z[0], z[1:], phi0, pi, th, cfg.tmax_N, cfg.isp_s)])
    return f


def _segment_end(f, sol, cfg: TransferConfig, j: int, rtol: float, dz=None) -> np.ndarray:
    """(x, y, vx, vy) at the end of segment j, propagated by DOP853 from its first node
    (plus ``dz`` on (x, y, vx, vy)) with the segment's controls."""
    from scipy.integrate import solve_ivp

    h = float(sol["S"]) / cfg.n_segments
    k = 2 * j
    z = np.array([sol["t"][k], sol["x"][k], sol["y"][k], sol["vx"][k], sol["vy"][k], sol["mr"][k] * cfg.m0_kg])
    if dz is not None:
        z[1:5] += dz
    return solve_ivp(f, (j * h, (j + 1) * h), z, method="DOP853", rtol=rtol, atol=rtol * 1e-2).y[1:5, -1]


def _node(sol, j: int) -> np.ndarray:
    return np.array([sol[name][2 * j] for name in ("x", "y", "vx", "vy")])


def segment_errors(sol: dict[str, np.ndarray], cfg: TransferConfig, substeps: int = 1000) -> np.ndarray:
    """Truncation error of every segment: the dynamics integrated from each node with the
    segment's controls, against the next node. Largest position (DU) or velocity (DU/TU)
    difference.

    Small everywhere means the collocation solution is a trajectory of the dynamics; the
    whole-arc re-integration (:func:`reintegrate`) then also tests how the errors grow.
    All segments are integrated at once, by classical RK4 with ``substeps`` equal steps
    each, vectorized over the segments: 1 s for the 624 segments of the 3 kg optimum, where
    DOP853 (rtol 1e-11) one segment at a time took 12 s. The two agree to 3e-8 on every
    segment but those where the throttle's quadratic is clipped to [0, 1] inside the segment
    (a kink neither integrator steps onto), and to 3e-5 there, against errors of 7e-3.
    """
    n = cfg.n_segments
    h = float(sol["S"]) / n
    j = np.arange(n)
    phi0 = float(sol["phi0"])
    z = np.array([sol["t"][0:-1:2], sol["x"][0:-1:2], sol["y"][0:-1:2], sol["vx"][0:-1:2], sol["vy"][0:-1:2],
                  sol["mr"][0:-1:2] * cfg.m0_kg])

    def f(tau, z):
        pi, th = _segment_controls(sol["pi"], sol["th"], j, tau)
        w = P.sundman_rate(z[1], z[2], cfg.c0)
        return h * w * np.vstack([np.ones(n), P.rhs(z[0], z[1:], phi0, pi, th, cfg.tmax_N, cfg.isp_s)])

    d = 1.0 / substeps
    for k in range(substeps):
        tau = k * d
        k1 = f(tau, z)
        k2 = f(tau + d / 2, z + d / 2 * k1)
        k3 = f(tau + d / 2, z + d / 2 * k2)
        k4 = f(tau + d, z + d * k3)
        z = z + d / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    ends = np.array([sol[k][2::2] for k in ("x", "y", "vx", "vy")])
    return np.max(np.abs(z[1:5] - ends), axis=0)


def error_budget(sol: dict[str, np.ndarray], cfg: TransferConfig, eps: float = 1e-7,
                 rtol: float = 1e-11, steering: str = "theta") -> dict:
    """What the re-integration's arrival error is made of, to first order.

    Along the collocated trajectory, each segment j has a truncation error e_j (DOP853
    from node j against node j+1) and a state-transition matrix Phi_j (central differences
    of DOP853 over that segment, controls held). An error at the end of segment j reaches
    the arrival multiplied by M_j = Phi_{n-1} ... Phi_{j+1}, so the re-integration's arrival
    error is about sum_j M_j e_j. Returns that sum (x, y, vx, vy in DU, DU/TU), the bound
    sum_j |M_j e_j|, and sigma_max(M_j) along the way (how strongly each point amplifies).
    ``steering``: see :data:`STEERING`.
    """
    f = _controlled_rhs(sol, cfg, steering)
    n = cfg.n_segments
    e = np.zeros((n, 4))
    phi = np.zeros((n, 4, 4))
    for j in range(n):
        e[j] = _segment_end(f, sol, cfg, j, rtol) - _node(sol, j + 1)
        for i in range(4):
            dz = np.zeros(4)
            dz[i] = eps
            phi[j][:, i] = (_segment_end(f, sol, cfg, j, rtol, dz) - _segment_end(f, sol, cfg, j, rtol, -dz)) / (2 * eps)
    M = np.eye(4)
    total = np.zeros(4)
    bound = 0.0
    sigma = np.zeros(n)
    for j in range(n - 1, -1, -1):
        contrib = M @ e[j]
        total += contrib
        bound += float(np.linalg.norm(contrib[:2]))
        sigma[j] = float(np.linalg.svd(M, compute_uv=False)[0])
        M = M @ phi[j]
    return {"arrival_error": total, "arrival_position_error_DU": float(np.linalg.norm(total[:2])),
            "position_bound_DU": bound, "sigma_max": sigma, "segment_error": np.max(np.abs(e), axis=1),
            "sigma_from_start": float(np.linalg.svd(M, compute_uv=False)[0])}


def reintegrate(sol: dict[str, np.ndarray], cfg: TransferConfig, rtol: float = 1e-12,
                steering: str = "theta") -> dict[str, float]:
    """Propagate the optimized controls from the optimized initial state with DOP853.

    Same dynamics (Eq. 3 of seed 002) and clock; returns the propagated final radius about
    the Moon (m), the Eq. (9) velocity residual (m/s), final mass ratio and time (days), with
    the collocation's values beside them.
    """
    from scipy.integrate import solve_ivp

    f = _controlled_rhs(sol, cfg, steering)
    z0 = np.array([sol["t"][0], sol["x"][0], sol["y"][0], sol["vx"][0], sol["vy"][0], sol["mr"][0] * cfg.m0_kg])

    # the controls have kinks at the mesh points: integrate segment by segment
    n = cfg.n_segments
    h = float(sol["S"]) / n
    z = z0
    for j in range(n):
        r = solve_ivp(f, (j * h, (j + 1) * h), z, method="DOP853", rtol=rtol, atol=rtol * 1e-2)
        z = r.y[:, -1]
    r_f, dv_res = P.arrival_residual(z[1:5])
    col = np.array([sol[k][-1] for k in ("x", "y", "vx", "vy")])
    r_col, dv_col = P.arrival_residual(col)
    return {"r_final_m": r_f, "v_residual_ms": dv_res, "mf_m0": z[5] / cfg.m0_kg,
            "tf_days": z[0] * P.TU / 86400, "r_final_col_m": r_col, "v_residual_col_ms": dv_col,
            "mf_m0_col": float(sol["mr"][-1]), "tf_days_col": float(sol["t"][-1] * P.TU / 86400)}

