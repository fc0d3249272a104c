"""Minimum-fuel GEO-to-lunar-orbit low-thrust transfer as a multi-phase Pyomo collocation block (seed 002 Sec 3).

Dynamics: the planar bicircular restricted four-body problem, Eq. (3) of seed 002
(:mod:`formulations.core.pbrfbp`), state ``(x, y, vx, vy)`` in DU and DU/TU in the synodic
Earth-Moon frame, mass as ``mr = m / m0`` (-), controls throttle ``pi`` in [0, 1] and thrust
angle ``theta`` (rad from the synodic x axis; unbounded so that it can turn continuously
through the lunar spiral).

Phases (:data:`PHASES`), linked by continuity of state, mass and time (a phase boundary is
one node shared by both phases, so the link is exact):

1. ``departure``: GEO out to ``r_departure_m`` from the Earth, clock ``dt/ds = 1/(c0 + n_E)``
   (equal angles about the Earth at GEO);
2. ``cruise``: out past the Sun-Earth weak stability boundary and back to the Moon, clock
   ``1/(c0 + n_E + n_M)`` (equal steps in time far from both bodies);
3. ``capture``: from ``r_capture_m`` of the Moon down to the target orbit, clock
   ``1/(c0 + n_M)``, a Sundman clock about the Moon: equal angles per revolution through the
   whole spiral, whose final orbit has a period of hours against a transfer of months.

Each phase has its own regularized time ``s`` with a free total ``S_p``
(:func:`~formulations.core.pbrfbp.sundman_rate` with the phase's weights) and its own mesh,
so error-driven refinement (:mod:`formulations.lunar_mesh`) adds segments where the error
is, not uniformly. Boundaries are events: the departure phase ends on the
``r_departure_m`` sphere about the Earth and the capture phase starts on the ``r_capture_m``
sphere about the Moon (equalities), which fixes where each phase's mesh lies on the
trajectory.

Transcription: **separated** Hermite-Simpson collocation (states and controls at every
node and every segment midpoint are variables; the midpoint interpolation and Simpson
quadrature are separate constraints) on the mesh of :class:`Mesh`. Within phase ``p`` of
``n_p`` segments the dynamics are written in ``sigma = n_p s / S_p`` (segment ``j`` spans
``ell_j n_p`` of it, about 1) with the clock variable ``w = dt/dsigma = (S_p / n_p) dt/ds``:
``S_p`` enters only the clock equalities, which keeps the Lagrangian Hessian sparse. A
boundary node carries one clock variable per phase it ends or starts.

Boundary conditions: Eq. (5) start on the GEO radius, Eq. (6) impulse parallel to the GEO
velocity, Eq. (7) impulse at most ``V_GEO / 2``; Eq. (8) final radius in the band about the
Moon, Eq. (9) circular velocity at the final radius (two equalities). The Sun's phase
``phi0`` at departure is free. Objective: Eq. (4), J = -m_f, here ``-mr[N]``.

The solution (:func:`solution`) and a guess (:func:`initialize`) share one layout: arrays
over the collocation points in time order (node, midpoint, node, ...; length ``2 N + 1``)
for every name in :data:`STATES` plus ``pi`` and ``th``, ``S`` (per phase), ``phi0``, and
the mesh as ``phase`` and ``ell`` per segment. ``pi`` at a midpoint is its segment's
throttle, at a node the throttle of the segment that starts there (the last node: the
last segment's); a guess's midpoint values are the ones loaded.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pyomo.environ as pyo

from formulations.core import pbrfbp as P
from formulations.core.constants import DAY, G0

PHASES = ("departure", "cruise", "capture")
"""The phases in time order."""

PHASE_CLOCK_WEIGHTS = ((1.0, 0.0), (1.0, 1.0), (0.0, 1.0))
"""(k_E, k_M) of each phase's clock ``dt/ds = 1/(c0 + k_E n_E + k_M n_M)``."""

STATES = ("x", "y", "vx", "vy", "mr", "t")


@dataclass(frozen=True)
class TransferConfig:
    """Configuration of a lunar-transfer block.

    Attributes:
        m0_kg: wet mass after the departure impulse, kg.
        tmax_N: maximum thrust, N.
        isp_s: specific impulse, s.
        c0: weight of physical time in the regularized clocks, 1/TU.
        r_target_m: final lunar-orbit radius, m, and ``band_m`` its half-width (Eq. 8).
        r_geo_m: departure radius, m (Eq. 5).
        dv0_max_ms: bound on the departure impulse, m/s (Eq. 7: V_GEO / 2 in the paper).
        tf_days: bounds on the transfer time, days (equal bounds fix it).
        r_departure_m: distance from the Earth where the departure phase ends, m.
        r_capture_m: distance from the Moon where the capture phase starts, m.
    """

    m0_kg: float
    tmax_N: float
    isp_s: float
    c0: float = 3.0
    r_target_m: float = 4000e3
    band_m: float = 50e3
    r_geo_m: float = P.R_GEO_M
    dv0_max_ms: float | None = None
    tf_days: tuple[float, float] = (100.0, 200.0)
    r_departure_m: float = 100000e3
    r_capture_m: float = 66000e3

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

    def clock(self, phase: int, x, y, sqrt=np.sqrt, z=None):
        """dt/ds of phase ``phase`` at (x, y) (and ``z`` in the spatial problem), TU per unit of s."""
        k_e, k_m = PHASE_CLOCK_WEIGHTS[phase]
        return P.sundman_rate(x, y, self.c0, sqrt=sqrt, k_earth=k_e, k_moon=k_m, z=z)


@dataclass(frozen=True, eq=False)
class Mesh:
    """Segments of the collocation mesh in time order.

    Attributes:
        phase: index in :data:`PHASES` of every segment (non-decreasing, every phase present).
        ell: every segment's share of its phase's regularized time (each phase sums to 1).
    """

    phase: np.ndarray
    ell: np.ndarray

    def __post_init__(self):
        ph, ell = np.asarray(self.phase, int), np.asarray(self.ell, float)
        if ph.shape != ell.shape or ph.ndim != 1 or ph.size == 0:
            raise ValueError("phase and ell must be 1-D arrays of one length")
        if np.any(np.diff(ph) < 0) or set(ph.tolist()) != set(range(len(PHASES))):
            raise ValueError(f"every phase 0..{len(PHASES) - 1} must appear, in order")
        if np.any(ell <= 0):
            raise ValueError("segment shares must be positive")
        sums = np.bincount(ph, weights=ell)
        if not np.allclose(sums, 1.0, rtol=0, atol=1e-9):
            raise ValueError(f"segment shares of each phase must sum to 1, got {sums}")
        object.__setattr__(self, "phase", ph)
        object.__setattr__(self, "ell", ell)

    @classmethod
    def uniform(cls, counts) -> Mesh:
        """``counts[p]`` equal segments in phase p."""
        return cls(np.repeat(np.arange(len(counts)), counts), np.concatenate([np.full(c, 1.0 / c) for c in counts]))

    @property
    def n_segments(self) -> int:
        return int(self.phase.size)

    @property
    def counts(self) -> np.ndarray:
        """Segments per phase."""
        return np.bincount(self.phase, minlength=len(PHASES))

    @property
    def boundaries(self) -> list[int]:
        """Node index where each phase after the first starts."""
        return [int(i) for i in np.flatnonzero(np.diff(self.phase)) + 1]

    def node_phase(self) -> np.ndarray:
        """Phase whose segment starts at each node (the last node: the last phase)."""
        return np.append(self.phase, self.phase[-1])

    def sigma_width(self) -> np.ndarray:
        """Every segment's width in its phase's sigma = n_p s / S_p (about 1)."""
        return self.ell * self.counts[self.phase]

    def same_as(self, other: Mesh) -> bool:
        """The same segments (shares equal to rounding: a mesh written and read back)."""
        return bool(np.array_equal(self.phase, other.phase) and np.allclose(self.ell, other.ell, rtol=1e-12, atol=0.0))

    def split(self, pieces) -> Mesh:
        """Every segment j cut into ``pieces[j]`` equal segments."""
        k = np.asarray(pieces, int)
        if k.shape != self.phase.shape or np.any(k < 1):
            raise ValueError("pieces: one count >= 1 per segment")
        return Mesh(np.repeat(self.phase, k), np.repeat(self.ell / k, k))


def mesh_of(sol: dict) -> Mesh:
    """The mesh a solution or guess is laid on."""
    return Mesh(sol["phase"], sol["ell"])


def segment_ds(sol: dict) -> np.ndarray:
    """Every segment's length in its phase's regularized time s."""
    return np.asarray(sol["ell"]) * np.asarray(sol["S"])[np.asarray(sol["phase"])]


def point_phase(mesh: Mesh) -> np.ndarray:
    """Phase of every collocation point (node, midpoint, node, ...): that of the segment the
    point starts or lies in; the last node, the last phase."""
    out = np.empty(2 * mesh.n_segments + 1, int)
    out[0:-1:2], out[1::2], out[-1] = mesh.phase, mesh.phase, mesh.phase[-1]
    return out


def clock_of(cfg: TransferConfig, phase: np.ndarray, x, y, z=None) -> np.ndarray:
    """dt/ds at points (x, y) (and ``z`` in space), each with the clock of its own ``phase``."""
    x, y, phase = np.asarray(x, float), np.asarray(y, float), np.asarray(phase)
    out = np.empty(np.broadcast(x, phase).shape)
    for p in range(len(PHASES)):
        on = phase == p
        out[on] = cfg.clock(p, x[on], y[on], z=None if z is None else np.asarray(z, float)[on])
    return out


def segment_clocks(sol: dict, cfg: TransferConfig) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """dt/ds of every segment at its first node, midpoint and end node, all with the
    segment's own phase clock (a boundary node ends one phase and starts the next)."""
    ph = np.asarray(sol["phase"])
    x, y = np.asarray(sol["x"]), np.asarray(sol["y"])
    z = sol.get("z")  # a spatial solution's
    return tuple(
        clock_of(cfg, ph, x[sl], y[sl], None if z is None else np.asarray(z)[sl])
        for sl in (slice(0, -1, 2), slice(1, None, 2), slice(2, None, 2))
    )


def _g(ax, ay, vx, vy, mr, th, pi, cfg: TransferConfig, cos=np.cos, sin=np.sin):
    """Time derivative of ``(x, y, vx, vy, mr, t)``, Eq. (3) of seed 002, TU^-1 units."""
    at = pi * cfg.a_max / mr
    return (vx, vy, ax + 2 * vy + at * cos(th), ay - 2 * vx + at * sin(th), -pi * cfg.mdot, 1.0)


def state_bounds(cfg: TransferConfig) -> dict[str, tuple[float, float]]:
    """Bounds of every state in :data:`STATES` (DU, DU/TU, -, TU): wide boxes that only keep
    the iterates finite, and the mass ratio and time of the problem."""
    big = 10.0
    return {
        "x": (-big, big),
        "y": (-big, big),
        "vx": (-big, big),
        "vy": (-big, big),
        "mr": (0.3, 1.0),
        "t": (0.0, cfg.tf_days[1] * DAY / P.TU),
    }


def hermite_simpson(z0, zc, z1, f0, fc, f1, h):
    """Residuals ``(interpolation, quadrature)`` of separated Hermite-Simpson collocation on one
    segment of width ``h``: the midpoint state against the cubic through the end states and
    slopes, and the end state against Simpson's rule. Each argument is one state's value (or
    slope d/dsigma) at the first node, the midpoint and the end node, of any numeric type."""
    return zc - 0.5 * (z0 + z1) - h / 8 * (f0 - f1), z1 - z0 - h / 6 * (f0 + 4 * fc + f1)


BOUNDARY = (
    "departure_end",
    "capture_start",
    "t0",
    "m0",
    "geo_radius",
    "geo_tangent",
    "impulse_bound",
    "prograde",
    "arrival_band",
    "circ_x",
    "circ_y",
    "tf",
)
"""Names of the boundary conditions of :func:`boundary_conditions`, in its order."""


def boundary_conditions(cfg: TransferConfig, first, last, departure, capture, sqrt=np.sqrt) -> dict:
    """Every boundary condition as ``name: (lower, body, upper)`` (a bound None where there is
    none; equal bounds an equality), from the states ``(x, y, vx, vy, mr, t)`` at the first
    and last node and ``(x, y)`` at the nodes where the departure phase ends and the capture
    phase starts. Eqs. (5)-(9) of seed 002; ``sqrt`` of the expressions' type."""
    x0, y0, vx0, vy0, mr0, t0 = first
    xf, yf, vxf, vyf, _, tf = last
    r_geo = cfg.r_geo_m / P.DU
    v_geo = cfg.v_geo
    dv_max = (cfg.dv0_max_ms / P.VU) if cfg.dv0_max_ms is not None else 0.5 * v_geo
    # impulse vector = inertial velocity - GEO velocity (-V sin g, V cos g), with
    # (cos g, sin g) = ((x0 + mu), y0) / r_geo on the GEO circle
    dvx0 = vx0 - y0 + v_geo * y0 / r_geo
    dvy0 = vy0 + x0 + P.MU - v_geo * (x0 + P.MU) / r_geo
    dxf = xf - 1 + P.MU
    r2sq = dxf**2 + yf**2
    rf = sqrt(r2sq)
    lo, hi = (cfg.r_target_m - cfg.band_m) / P.DU, (cfg.r_target_m + cfg.band_m) / P.DU
    t_lo, t_hi = (d * DAY / P.TU for d in cfg.tf_days)
    r_dep, r_cap = cfg.r_departure_m / P.DU, cfg.r_capture_m / P.DU
    return {
        # phase boundaries: departure ends on the r_departure sphere about the Earth,
        # capture starts on the r_capture sphere about the Moon
        "departure_end": (r_dep**2, (departure[0] + P.MU) ** 2 + departure[1] ** 2, r_dep**2),
        "capture_start": (r_cap**2, (capture[0] - 1 + P.MU) ** 2 + capture[1] ** 2, r_cap**2),
        # departure: Eqs. (5)-(7)
        "t0": (0.0, t0, 0.0),
        "m0": (1.0, mr0, 1.0),
        "geo_radius": (r_geo**2, (x0 + P.MU) ** 2 + y0**2, r_geo**2),
        "geo_tangent": (0.0, (x0 + P.MU) * (vx0 - y0) + y0 * (vy0 + x0 + P.MU), 0.0),
        "impulse_bound": (None, dvx0**2 + dvy0**2, dv_max**2),
        # prograde: the impulse points along the GEO velocity
        "prograde": (0.0, dvx0 * (-y0) + dvy0 * (x0 + P.MU), None),
        # arrival: Eqs. (8)-(9); circular velocity (-Vc sin g, Vc cos g) with
        # Vc = sqrt(mu / r), multiplied through by r
        "arrival_band": (lo**2, r2sq, hi**2),
        "circ_x": (0.0, (vxf - yf) * rf + sqrt(P.MU / rf) * yf, 0.0),
        "circ_y": (0.0, (vyf + dxf) * rf - sqrt(P.MU / rf) * dxf, 0.0),
        "tf": (t_lo, tf, t_hi),
    }


def segment_throttle(sol: dict) -> np.ndarray:
    """Every segment's throttle (constant over it), -."""
    return np.asarray(sol["pi"], float)[1::2]


def throttle_at_points(pi_segment) -> np.ndarray:
    """The layout's ``pi`` over the points from one throttle per segment (module docstring)."""
    pi = np.asarray(pi_segment, float)
    out = np.empty(2 * pi.size + 1)
    out[0:-1:2], out[1::2], out[-1] = pi, pi, pi[-1]
    return out


def segment_derivatives(sol: dict, cfg: TransferConfig) -> np.ndarray:
    """d/dt of every state at every segment's first node, midpoint and end node under the
    segment's throttle, shape (3, 6, N)."""
    ax, ay = P.accel_gravity(sol["x"], sol["y"], sol["t"], float(sol["phi0"]))
    pi = segment_throttle(sol)
    out = []
    for sl in (slice(0, -1, 2), slice(1, None, 2), slice(2, None, 2)):
        g = _g(ax[sl], ay[sl], sol["vx"][sl], sol["vy"][sl], sol["mr"][sl], sol["th"][sl], pi, cfg)
        out.append([np.broadcast_to(v, pi.shape) for v in g])
    return np.array(out, float)


def canonical_units():
    """The Earth-Moon canonical units as named Pyomo units ``(DU, TU)``: DU the Earth-Moon
    distance and TU the time unit of :mod:`formulations.core.pbrfbp`, defined once in Pyomo's
    unit registry, so that a variable in DU converts to metres like any other."""
    u = pyo.units
    try:
        return u.DU, u.TU
    except AttributeError:
        u.load_definitions_from_strings([f"DU = {P.DU!r} * m", f"TU = {P.TU!r} * s"])
        return u.DU, u.TU


def build(b: pyo.Block, cfg: TransferConfig, mesh: Mesh) -> None:
    """Add variables, collocation constraints, boundary conditions and the objective to ``b``."""
    n = mesh.n_segments
    b.cfg, b.mesh = cfg, mesh
    b.K = pyo.RangeSet(0, n)  # nodes
    b.J = pyo.RangeSet(0, n - 1)  # segments (midpoints)
    b.PH = pyo.RangeSet(0, len(PHASES) - 1)
    bounds = state_bounds(cfg)
    du, tu = canonical_units()
    one, rad = pyo.units.dimensionless, pyo.units.rad
    unit = {"x": du, "y": du, "vx": du / tu, "vy": du / tu, "mr": one, "t": tu}
    for s in STATES:
        doc = f"{s} at the nodes, {unit[s]}"
        setattr(b, s, pyo.Var(b.K, bounds=bounds[s], initialize=0.5, units=unit[s], doc=doc))
        setattr(
            b,
            s + "_c",
            pyo.Var(b.J, bounds=bounds[s], initialize=0.5, units=unit[s], doc=doc.replace("nodes", "midpoints")),
        )
    b.pi = pyo.Var(b.J, bounds=(0.0, 1.0), initialize=0.0, units=one, doc="throttle of segment j, constant over it, -")
    b.th = pyo.Var(b.K, initialize=0.0, units=rad, doc="thrust angle from the synodic x axis, rad")
    b.th_c = pyo.Var(b.J, initialize=0.0, units=rad)
    b.phi0 = pyo.Var(initialize=0.0, units=rad, doc="Sun phase at departure, rad")
    b.S = pyo.Var(b.PH, bounds=(1e-3, 1e5), initialize=10.0, units=one, doc="each phase's total regularized time s, -")

    # Eq. (3) and the boundary conditions are functions of numbers in canonical units: they
    # are called with every variable divided by its unit and their results given the unit
    # of what they define, so the formulas exist once and the block's units check.
    def pure(v, name):
        return v / unit[name]

    phi0 = b.phi0 / rad
    acc = du / tu**2
    counts = mesh.counts
    own = mesh.node_phase()
    bnd = mesh.boundaries
    b.B = pyo.Set(initialize=bnd, ordered=True)  # phase boundary nodes
    # The gravity gradient and the clock rate at every point are variables defined by
    # equalities, so each is written (and differentiated) once, not in every constraint
    # that uses it: this cuts IPOPT's function-evaluation time several-fold.
    for suffix, idx in (("", b.K), ("_c", b.J)):
        b.add_component("ax" + suffix, pyo.Var(idx, initialize=0.0, units=acc, doc="dOmega4/dx, DU/TU^2"))
        b.add_component("ay" + suffix, pyo.Var(idx, initialize=0.0, units=acc, doc="dOmega4/dy, DU/TU^2"))
        x, y, t = (getattr(b, v + suffix) for v in ("x", "y", "t"))
        ax, ay = getattr(b, "ax" + suffix), getattr(b, "ay" + suffix)

        def grav(_, i, k, x=x, y=y, t=t, ax=ax, ay=ay):
            xi, yi, ti = pure(x[i], "x"), pure(y[i], "y"), pure(t[i], "t")
            g = P.accel_gravity(xi, yi, ti, phi0, sqrt=pyo.sqrt, cos=pyo.cos, sin=pyo.sin)
            return (ax, ay)[k][i] == g[k] * acc

        b.add_component("grav" + suffix, pyo.Constraint(idx, range(2), rule=grav))

    def clock(p, x, y):
        """w = (S_p / n_p) dt/ds of phase p: the only place S_p enters the dynamics."""
        return b.S[p] / int(counts[p]) * cfg.clock(p, pure(x, "x"), pure(y, "y"), sqrt=pyo.sqrt) * tu

    b.w = pyo.Var(b.K, bounds=(0.0, None), initialize=0.1, units=tu, doc="clock dt/dsigma of the node's phase, TU")
    b.w_c = pyo.Var(b.J, bounds=(0.0, None), initialize=0.1, units=tu)
    b.w_e = pyo.Var(
        b.B, bounds=(0.0, None), initialize=0.1, units=tu, doc="clock of the phase a boundary node ends, TU"
    )
    b.clock = pyo.Constraint(b.K, rule=lambda _, i: b.w[i] == clock(int(own[i]), b.x[i], b.y[i]))
    b.clock_c = pyo.Constraint(b.J, rule=lambda _, j: b.w_c[j] == clock(int(mesh.phase[j]), b.x_c[j], b.y_c[j]))
    b.clock_e = pyo.Constraint(b.B, rule=lambda _, i: b.w_e[i] == clock(int(own[i]) - 1, b.x[i], b.y[i]))

    def g_at(ax, ay, vx, vy, mr, th, j):
        """d/dt of every state, in its unit per TU."""
        g = _g(ax / acc, ay / acc, pure(vx, "vx"), pure(vy, "vy"), mr, th, b.pi[j], cfg, pyo.cos, pyo.sin)
        return [gk * unit[s] / tu for gk, s in zip(g, STATES)]

    # d/dt at every segment's first node, midpoint and end node, all under its own throttle
    # (a node between two segments has one derivative for each)
    b.g = pyo.Expression(
        b.J,
        range(6),
        initialize=lambda _, j, k: g_at(b.ax[j], b.ay[j], b.vx[j], b.vy[j], b.mr[j], b.th[j], j)[k],
        doc="d/dt at segment j's first node",
    )
    b.g_c = pyo.Expression(
        b.J,
        range(6),
        initialize=lambda _, j, k: g_at(b.ax_c[j], b.ay_c[j], b.vx_c[j], b.vy_c[j], b.mr_c[j], b.th_c[j], j)[k],
    )
    b.g_e = pyo.Expression(
        b.J,
        range(6),
        initialize=lambda _, j, k: g_at(
            b.ax[j + 1], b.ay[j + 1], b.vx[j + 1], b.vy[j + 1], b.mr[j + 1], b.th[j + 1], j
        )[k],
        doc="d/dt at segment j's end node",
    )

    def node(i):
        return (b.x[i], b.y[i], b.vx[i], b.vy[i], b.mr[i], b.t[i])

    def mid(j):
        return (b.x_c[j], b.y_c[j], b.vx_c[j], b.vy_c[j], b.mr_c[j], b.t_c[j])

    def f_end(j, k):
        """d/dsigma at the end node of segment j, with segment j's phase clock."""
        w = b.w_e[j + 1] if (j + 1) in bnd else b.w[j + 1]
        return w * b.g_e[j, k]

    width = mesh.sigma_width()

    def collocation(j, k):
        """Eq. (3)'s Hermite-Simpson residuals on segment j, of width width[j] in its phase's sigma."""
        f0, fc = b.w[j] * b.g[j, k], b.w_c[j] * b.g_c[j, k]
        return hermite_simpson(node(j)[k], mid(j)[k], node(j + 1)[k], f0, fc, f_end(j, k), width[j])

    b.interp = pyo.Constraint(b.J, range(6), rule=lambda _, j, k: collocation(j, k)[0] == 0)
    b.simpson = pyo.Constraint(b.J, range(6), rule=lambda _, j, k: collocation(j, k)[1] == 0)

    def pure_node(i):
        return tuple(pure(v, s) for v, s in zip(node(i), STATES))

    def pure_xy(i):
        return (pure(b.x[i], "x"), pure(b.y[i], "y"))

    i_dep, i_cap = bnd
    conditions = boundary_conditions(cfg, pure_node(0), pure_node(n), pure_xy(i_dep), pure_xy(i_cap), sqrt=pyo.sqrt)
    for name, (lo, body, hi) in conditions.items():
        if name == "tf":  # the name tells a fixed time from a bounded one
            name = "tf_fixed" if lo == hi else "tf_bounds"
        if lo is not None and lo == hi:
            b.add_component(name, pyo.Constraint(expr=body == lo))
        else:
            b.add_component(name, pyo.Constraint(expr=pyo.inequality(lo, body, hi)))

    b.mf = pyo.Expression(expr=b.mr[n], doc="final to initial mass, -")
    b.obj = pyo.Objective(expr=-b.mr[n])


def _set_within_bounds(var, value: float) -> None:
    lb, ub = var.bounds
    var.set_value(min(max(value, lb if lb is not None else value), ub if ub is not None else value))


def initialize(b: pyo.Block, guess: dict) -> None:
    """Load a guess laid on the block's mesh (the layout of the module docstring)."""
    mesh: Mesh = b.mesh
    n = mesh.n_segments
    if not (
        np.array_equal(np.asarray(guess["phase"]), mesh.phase)
        and np.allclose(np.asarray(guess["ell"]), mesh.ell, rtol=1e-12, atol=0)
    ):
        raise ValueError("the guess is laid on another mesh")
    S = np.asarray(guess["S"], float)
    for p in b.PH:
        b.S[p].set_value(float(S[p]))
    b.phi0.set_value(float(guess["phi0"]))
    for name in STATES + ("pi", "th"):
        arr = np.asarray(guess[name], float)
        if arr.size != 2 * n + 1:
            raise ValueError(f"guess {name!r} has {arr.size} samples for {2 * n + 1}")
        if name == "pi":
            for j in range(n):
                _set_within_bounds(b.pi[j], arr[2 * j + 1])
            continue
        node, mid = getattr(b, name), getattr(b, name + "_c")
        for i in range(n + 1):
            _set_within_bounds(node[i], arr[2 * i])
        for j in range(n):
            _set_within_bounds(mid[j], arr[2 * j + 1])
    phi0 = b.phi0.value
    for suffix, idx in (("", b.K), ("_c", b.J)):
        x, y, t = (getattr(b, v + suffix) for v in ("x", "y", "t"))
        for i in idx:
            ax, ay = P.accel_gravity(x[i].value, y[i].value, t[i].value, phi0)
            getattr(b, "ax" + suffix)[i].set_value(float(ax))
            getattr(b, "ay" + suffix)[i].set_value(float(ay))
    # the clocks' own expressions, so that their equalities hold exactly
    counts, own = mesh.counts, mesh.node_phase()

    def w(p, x, y):
        return float(S[p] / counts[p] * b.cfg.clock(p, x.value, y.value))

    for i in b.K:
        b.w[i].set_value(w(own[i], b.x[i], b.y[i]))
    for j in b.J:
        b.w_c[j].set_value(w(mesh.phase[j], b.x_c[j], b.y_c[j]))
    for i in b.B:
        b.w_e[i].set_value(w(own[i] - 1, b.x[i], b.y[i]))


def solution(b: pyo.Block) -> dict:
    """Every state and control at the collocation points in time order, the scalars and the mesh."""
    n = b.mesh.n_segments
    out: dict = {"pi": throttle_at_points([pyo.value(b.pi[j]) for j in range(n)])}
    for name in STATES + ("th",):
        node, mid = getattr(b, name), getattr(b, name + "_c")
        arr = np.empty(2 * n + 1)
        arr[0::2] = [pyo.value(node[i]) for i in range(n + 1)]
        arr[1::2] = [pyo.value(mid[j]) for j in range(n)]
        out[name] = arr
    # The NLP fixes the thrust direction at its points only, so it may put a whole turn
    # (2 pi) between two of them for free; the published angle turns the short way between
    # points, which is the direction history the quadratic interpolant must follow
    # (measured: 222 such wraps on the 3 kg spiral, each a 0.01-0.1 m/s jump with thrust on).
    out["th"] = np.unwrap(out["th"])
    out["S"] = np.array([pyo.value(b.S[p]) for p in b.PH])
    out["phi0"] = np.array(pyo.value(b.phi0))
    out["phase"] = b.mesh.phase.copy()
    out["ell"] = b.mesh.ell.copy()
    return out


def segment_controls(pi, angle, j, tau):
    """Throttle and angle at fraction ``tau`` (0 .. 1) of segment(s) ``j``: the segment's
    throttle (its midpoint value, constant over it) and the angle's quadratic through its
    node, midpoint and next node (the representation Hermite-Simpson assumes, in the
    segment's regularized time). ``j`` and ``tau`` may be arrays."""
    l0, l1, l2 = 2 * (tau - 0.5) * (tau - 1), -4 * tau * (tau - 1), 2 * tau * (tau - 0.5)
    pi = np.asarray(pi)
    return pi[2 * j + 1] + 0.0 * tau, l0 * angle[2 * j] + l1 * angle[2 * j + 1] + l2 * angle[2 * j + 2]
