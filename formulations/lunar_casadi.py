"""The lunar-transfer NLP of :mod:`formulations.lunar_transfer` with CasADi's compiled derivatives.

The same problem as the Pyomo block, built from the same functions of numbers: Eq. (3) of
seed 002 (:func:`formulations.core.pbrfbp.accel_gravity` and the block's right-hand side),
each phase's Sundman clock, the Hermite-Simpson residuals
(:func:`~formulations.lunar_transfer.hermite_simpson`) and the boundary conditions
(:func:`~formulations.lunar_transfer.boundary_conditions`); the spatial problem of
:mod:`formulations.lunar_spatial` likewise, from its :class:`Layout`. One segment's residuals
are a CasADi ``Function`` of scalars, ``map``-ped over each phase's segments, so that its
derivatives are generated once and evaluated at compiled speed over the mesh; IPOPT then
solves the NLP in-process.

The Pyomo block names the gravity gradient and the clock as variables (an ASL evaluation
is cheaper so); here they are expressions, which the mapped function evaluates once per
point. The constraint residuals at a point are the same: ``tests/test_lunar_casadi.py``
holds the two equal.

Decision vector, in this order: the states of :data:`~formulations.lunar_transfer.STATES`
and the angle ``th`` at every collocation point (point after point, seven values each; in
space the ten of :data:`SPATIAL`), each segment's throttle, each phase's total regularized time ``S`` and the Sun phase
``phi0``. :meth:`TransferNLP.pack` and :meth:`TransferNLP.unpack` translate to and from the
solution layout of :mod:`formulations.lunar_transfer`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from formulations import lunar_spatial as ls
from formulations import lunar_transfer as lt
from formulations import native_functions
from formulations.core import pbrfbp as P


@dataclass(frozen=True)
class Layout:
    """The values at every collocation point: the states, then the thrust angles."""

    states: tuple
    angles: tuple

    @property
    def names(self) -> tuple:
        """In the order of the decision vector."""
        return self.states + self.angles

    @property
    def n_point(self) -> int:
        return len(self.names)

    @property
    def n_residuals(self) -> int:
        """A segment's interpolation and quadrature residuals (one pair per state)."""
        return 2 * len(self.states)

    @property
    def segment_inputs(self) -> int:
        """A segment's local variables: its first node, midpoint and end node, its throttle,
        its phase's ``S_p`` and ``phi0``."""
        return 3 * self.n_point + 3


PLANAR = Layout(lt.STATES, ("th",))
SPATIAL = Layout(ls.STATES, ls.ANGLES)


def layout_of(cfg: lt.TransferConfig) -> Layout:
    return SPATIAL if ls.is_spatial(cfg) else PLANAR


POINT_NAMES = PLANAR.names
"""The values at every collocation point of the planar problem, in the order of the decision vector."""

N_POINT = len(POINT_NAMES)


def _derivative(z, pi, sn, phi0, cfg, phase: int, layout: Layout = PLANAR) -> list:
    """d/dsigma of the states at a point ``z`` (the values of ``layout``) under throttle ``pi``,
    with phase ``phase``'s clock scaled by ``sn = S_p / n_p``; ``cfg`` is a
    :class:`~formulations.lunar_transfer.TransferConfig` or its :class:`ProblemNumbers`."""
    math_ = {"sqrt": ca.sqrt, "cos": ca.cos, "sin": ca.sin}
    if layout is SPATIAL:
        x, y, zz, vx, vy, vz, mr, t, th, beta = (z[k] for k in range(layout.n_point))
        ax, ay, az = P.accel_gravity(x, y, t, phi0, z=zz, **math_)
        w = sn * cfg.clock(phase, x, y, sqrt=ca.sqrt, z=zz)
        return [w * g for g in ls._g(ax, ay, az, vx, vy, vz, mr, th, beta, pi, cfg, ca.cos, ca.sin)]
    x, y, vx, vy, mr, t, th = (z[k] for k in range(N_POINT))
    ax, ay = P.accel_gravity(x, y, t, phi0, **math_)
    w = sn * cfg.clock(phase, x, y, sqrt=ca.sqrt)
    return [w * g for g in lt._g(ax, ay, vx, vy, mr, th, pi, cfg, ca.cos, ca.sin)]


@dataclass(frozen=True)
class ProblemNumbers:
    """The numbers of a problem the segment dynamics read (Eq. 3 of seed 002 and the phase
    clocks), as symbols: one segment function, and one compiled library, for every thrust,
    Isp, mass and clock."""

    a_max: ca.SX
    mdot: ca.SX
    c0: ca.SX
    clock = lt.TransferConfig.clock


SEGMENT_INPUTS = PLANAR.segment_inputs
"""A planar segment's local variables: its first node, midpoint and end node (seven values
each), its throttle, its phase's ``S_p`` and ``phi0``."""

SEGMENT_PARAMS = 5
"""A segment's parameters: its width ``h`` in sigma, ``1 / n_p`` of its phase, and the
problem's ``a_max``, ``mdot`` and ``c0`` (:class:`ProblemNumbers`)."""


def segment_params(cfg: lt.TransferConfig, width, count: int) -> np.ndarray:
    """The :data:`SEGMENT_PARAMS` rows of a phase's segments of widths ``width`` in sigma."""
    n = np.size(width)
    cols = [np.asarray(width, float), np.full(n, 1.0 / count)]
    return np.vstack(cols + [np.full(n, v) for v in (cfg.a_max, cfg.mdot, cfg.c0)])


def segment_function(phase: int, layout: Layout = PLANAR) -> ca.Function:
    """One segment's Hermite-Simpson residuals (one interpolation per state, then one
    quadrature per state) as a CasADi Function of its local variables
    (``layout.segment_inputs``) and its parameters (:data:`SEGMENT_PARAMS`) in phase ``phase``."""
    n_point, n_states = layout.n_point, len(layout.states)
    u = ca.SX.sym("u", layout.segment_inputs)
    q = ca.SX.sym("q", SEGMENT_PARAMS)
    z0, zc, z1 = (u[k * n_point : (k + 1) * n_point] for k in range(3))
    pi, s_p, phi0 = u[3 * n_point], u[3 * n_point + 1], u[3 * n_point + 2]
    h, sn = q[0], s_p * q[1]
    numbers = ProblemNumbers(q[2], q[3], q[4])
    f0, fc, f1 = (_derivative(z, pi, sn, phi0, numbers, phase, layout) for z in (z0, zc, z1))
    pairs = [lt.hermite_simpson(z0[k], zc[k], z1[k], f0[k], fc[k], f1[k], h) for k in range(n_states)]
    out = ca.vertcat(*(p[0] for p in pairs), *(p[1] for p in pairs))
    prefix = "segment" if layout is PLANAR else "segment3d"
    return ca.Function(f"{prefix}_{lt.PHASES[phase]}", [u, q], [out])


def boundary_names(cfg: lt.TransferConfig) -> tuple:
    return ls.BOUNDARY if ls.is_spatial(cfg) else lt.BOUNDARY


def boundary_function(cfg: lt.TransferConfig) -> tuple[ca.Function, np.ndarray, np.ndarray]:
    """The boundary conditions' bodies (:func:`boundary_names` order) as a CasADi Function of
    the first and last node's states and the two phase events' positions (16 values in the
    plane, 22 in space), with an empty parameter, and their lower and upper bounds (infinite
    where there is none)."""
    k, e = (8, 3) if ls.is_spatial(cfg) else (6, 2)
    u = ca.SX.sym("u", 2 * (k + e))
    q = ca.SX.sym("q", 0)
    v = ca.vertsplit(u)
    conditions = ls.boundary_conditions if ls.is_spatial(cfg) else lt.boundary_conditions
    cond = conditions(cfg, v[0:k], v[k : 2 * k], v[2 * k : 2 * k + e], v[2 * k + e :], sqrt=ca.sqrt)
    lo = np.array([-np.inf if lo is None else lo for lo, _, _ in cond.values()])
    hi = np.array([np.inf if hi is None else hi for _, _, hi in cond.values()])
    return ca.Function("boundary", [u, q], [ca.vertcat(*(body for _, body, _ in cond.values()))]), lo, hi


@dataclass(frozen=True, eq=False)
class LocalBlock:
    """Instances of one small function of a few of the NLP's variables: ``fn(u, q)`` at every
    column of ``index`` (the variables' global indices, ``n_u`` by instances) and ``params``;
    their residuals fill consecutive constraint rows from ``row``, instance after instance."""

    fn: ca.Function
    index: np.ndarray
    params: np.ndarray
    row: int
    compiled: bool = False
    """Whether its derivatives are evaluated from compiled code
    (:func:`formulations.native_functions.native`): a function that is the same for every
    problem, so that its library is built once."""

    @property
    def count(self) -> int:
        return int(self.index.shape[1])

    @property
    def n_out(self) -> int:
        return int(self.fn.size1_out(0))


def _scatter(rows, cols, n_rows: int, n_cols: int, values: ca.MX) -> ca.MX:
    """The sparse matrix with ``values`` at ``(rows, cols)``, duplicates summed."""
    keys = np.asarray(cols, np.int64) * n_rows + np.asarray(rows, np.int64)
    unique, slot = np.unique(keys, return_inverse=True)  # column-major, the order of CCS nonzeros
    sp = ca.Sparsity.triplet(n_rows, n_cols, (unique % n_rows).tolist(), (unique // n_rows).tolist())
    add = ca.DM(ca.Sparsity.triplet(unique.size, keys.size, slot.tolist(), list(range(keys.size))), 1.0)
    return ca.MX(sp, ca.mtimes(add, values))


def assembled_derivatives(blocks, z: ca.MX, n_g: int) -> tuple[ca.MX, ca.Function, ca.Function]:
    """Constraints, their Jacobian and the constraints' part of the Lagrangian's Hessian
    (upper triangle) from the blocks' own small derivatives, ``map``-ped over their instances
    and scattered into the NLP's sparsity: no derivative of the whole NLP is formed, so that
    building the derivatives costs as little on 20,000 segments as on 20. Returns
    ``(g, jac_g, hess_lag)`` in the signatures of CasADi's ``nlpsol`` options."""
    n_x = z.shape[0]
    lam_f, lam_g, p = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", n_g), ca.MX.sym("p", 0)
    derivs = []
    for b in blocks:
        u, q = ca.SX.sym("u", b.fn.size1_in(0)), ca.SX.sym("q", b.fn.size1_in(1))
        lam = ca.SX.sym("lam", b.n_out)
        r = b.fn(u, q)
        jac = ca.jacobian(r, u)
        hess = ca.triu(ca.hessian(ca.dot(lam, r), u)[0])
        jfun = ca.Function(f"j_{b.fn.name()}", [u, q], [ca.vertcat(*jac.nonzeros())])
        hfun = ca.Function(f"h_{b.fn.name()}", [u, q, lam], [ca.vertcat(*hess.nonzeros())])
        derivs.append([jac.sparsity().get_triplet(), hess.sparsity().get_triplet(), jfun, hfun])
    fast = [k for k, b in enumerate(blocks) if b.compiled]
    loaded = iter(native_functions.native([f for k in fast for f in derivs[k][2:]]))
    for k in fast:
        derivs[k][2:] = [next(loaded), next(loaded)]
    g_parts, j_rows, j_cols, j_vals, h_rows, h_cols, h_vals = [], [], [], [], [], [], []
    for b, ((jr, jc), (hr, hc), jfun, hfun) in zip(blocks, derivs):
        m = b.count
        U = ca.reshape(z[b.index.ravel(order="F").tolist()], b.index.shape[0], m)
        Q = ca.DM(b.params)
        L = ca.reshape(lam_g[b.row : b.row + b.n_out * m], b.n_out, m)
        g_parts.append(ca.vec(b.fn.map(m)(U, Q)))
        inst = np.arange(m)
        j_rows.append((b.row + inst[None, :] * b.n_out + np.asarray(jr)[:, None]).ravel(order="F"))
        j_cols.append(b.index[np.asarray(jc)[:, None], inst[None, :]].ravel(order="F"))
        j_vals.append(ca.vec(jfun.map(m)(U, Q)))
        gi, gk = b.index[np.asarray(hr)[:, None], inst[None, :]], b.index[np.asarray(hc)[:, None], inst[None, :]]
        h_rows.append(np.minimum(gi, gk).ravel(order="F"))
        h_cols.append(np.maximum(gi, gk).ravel(order="F"))
        h_vals.append(ca.vec(hfun.map(m)(U, Q, L)))
    g = ca.vertcat(*g_parts)
    J = _scatter(np.concatenate(j_rows), np.concatenate(j_cols), n_g, n_x, ca.vertcat(*j_vals))
    H = _scatter(np.concatenate(h_rows), np.concatenate(h_cols), n_x, n_x, ca.vertcat(*h_vals))
    jac_g = ca.Function("jac_g", [z, p], [g, J], ["x", "p"], ["g", "jac_g_x"])
    hess_lag = ca.Function("hess_lag", [z, p, lam_f, lam_g], [H], ["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"])
    return g, jac_g, hess_lag


@dataclass(eq=False)
class TransferNLP:
    """The transfer NLP on one mesh: CasADi expressions of its objective and constraints, their
    bounds (``lbx``, ``ubx``, ``lbg``, ``ubg``) and the assembled derivative functions
    ``jac_g`` and ``hess_lag`` (:func:`assembled_derivatives`).

    Constraints, in this order: for every segment its interpolation and quadrature
    residuals (six each in the plane, eight in space; segment after segment), then the
    boundary conditions of :func:`boundary_names`.
    """

    cfg: lt.TransferConfig
    mesh: lt.Mesh
    z: ca.MX = field(init=False)
    f: ca.MX = field(init=False)
    g: ca.MX = field(init=False)
    lbx: np.ndarray = field(init=False)
    ubx: np.ndarray = field(init=False)
    lbg: np.ndarray = field(init=False)
    ubg: np.ndarray = field(init=False)

    def __post_init__(self):
        cfg, mesh = self.cfg, self.mesh
        n = mesh.n_segments
        self.layout = lay = layout_of(cfg)
        n_res = lay.n_residuals
        self.n_points = 2 * n + 1
        self.z = ca.MX.sym("z", self.size)
        width, counts = mesh.sigma_width(), mesh.counts
        point = np.arange(self.n_points * lay.n_point).reshape(self.n_points, lay.n_point)
        blocks = []
        for p in range(len(lt.PHASES)):
            (on,) = np.nonzero(mesh.phase == p)
            index = np.vstack(
                [
                    point[2 * on].T,
                    point[2 * on + 1].T,
                    point[2 * on + 2].T,
                    self._pi_slice.start + on[None, :],
                    np.full((1, on.size), self._s_slice.start + p),
                    np.full((1, on.size), self.size - 1),
                ]
            )
            params = segment_params(cfg, width[on], int(counts[p]))
            blocks.append(LocalBlock(segment_function(p, lay), index, params, n_res * int(on[0]), compiled=True))
        i_dep, i_cap = mesh.boundaries
        k, e = len(lay.states), lay.states.index("vx")  # the states, and the position's components
        b_index = np.concatenate([point[0, :k], point[2 * n, :k], point[2 * i_dep, :e], point[2 * i_cap, :e]])
        fn, b_lo, b_hi = boundary_function(cfg)
        blocks.append(LocalBlock(fn, b_index[:, None], np.zeros((0, 1)), n_res * n))
        self.g, self.jac_g, self.hess_lag = assembled_derivatives(blocks, self.z, n_res * n + b_lo.size)
        self.lbg = np.concatenate([np.zeros(n_res * n), b_lo])
        self.ubg = np.concatenate([np.zeros(n_res * n), b_hi])
        self.f = -self.z[int(point[-1, lay.states.index("mr")])]
        self.lbx, self.ubx = self._bounds()

    @property
    def size(self) -> int:
        """Length of the decision vector."""
        return layout_of(self.cfg).n_point * (2 * self.mesh.n_segments + 1) + self.mesh.n_segments + len(lt.PHASES) + 1

    @property
    def _pi_slice(self) -> slice:
        a = self.layout.n_point * self.n_points
        return slice(a, a + self.mesh.n_segments)

    @property
    def _s_slice(self) -> slice:
        a = self._pi_slice.stop
        return slice(a, a + len(lt.PHASES))

    def _bounds(self) -> tuple[np.ndarray, np.ndarray]:
        lay = self.layout
        box = ls.state_bounds(self.cfg) if lay is SPATIAL else lt.state_bounds(self.cfg)
        box = {**box, **ls.ANGLE_BOUNDS}
        lo = np.full((self.n_points, lay.n_point), -np.inf)
        hi = np.full((self.n_points, lay.n_point), np.inf)
        for k, name in enumerate(lay.names):
            lo[:, k], hi[:, k] = box[name]
        n = self.mesh.n_segments
        lbx = np.concatenate([lo.ravel(), np.zeros(n), np.full(3, 1e-3), [-np.inf]])
        ubx = np.concatenate([hi.ravel(), np.ones(n), np.full(3, 1e5), [np.inf]])
        return lbx, ubx

    def throttles(self, z) -> np.ndarray:
        """Every segment's throttle in a decision vector."""
        return np.asarray(z, float).ravel()[self._pi_slice]

    def angle_index(self, name: str = "th") -> np.ndarray:
        """Index of thrust angle ``name`` at every collocation point."""
        return np.arange(self.n_points) * self.layout.n_point + self.layout.names.index(name)

    def bounds_fixing(self, z, coast, full, angle_points) -> tuple[np.ndarray, np.ndarray]:
        """Variable bounds with the throttles of ``coast`` segments fixed at 0 and of ``full``
        ones at 1, and the angle fixed at its value in ``z`` at ``angle_points``."""
        lbx, ubx = self.lbx.copy(), self.ubx.copy()
        i_pi = np.arange(self._pi_slice.start, self._pi_slice.stop)
        lbx[i_pi[coast]] = ubx[i_pi[coast]] = 0.0
        lbx[i_pi[full]] = ubx[i_pi[full]] = 1.0
        for name in self.layout.angles:
            i_th = self.angle_index(name)[angle_points]
            lbx[i_th] = ubx[i_th] = np.clip(np.asarray(z, float)[i_th], self.lbx[i_th], self.ubx[i_th])
        return lbx, ubx

    def pack(self, sol: dict) -> np.ndarray:
        """The decision vector of a solution or guess laid on this mesh (clipped into the bounds);
        a planar one lifted into the spatial problem (:func:`formulations.lunar_spatial.lifted`)."""
        if not self.mesh.same_as(lt.mesh_of(sol)):
            raise ValueError("the solution is laid on another mesh")
        if self.layout is SPATIAL:
            sol = ls.lifted(sol)
        pts = np.stack([np.asarray(sol[name], float) for name in self.layout.names], axis=1)
        z = np.concatenate([pts.ravel(), lt.segment_throttle(sol), np.asarray(sol["S"], float), [float(sol["phi0"])]])
        return np.clip(z, self.lbx, self.ubx)

    def unpack(self, z) -> dict:
        """The solution layout of :mod:`formulations.lunar_transfer` from a decision vector."""
        z = np.asarray(z, float).ravel()
        lay = self.layout
        pts = z[: lay.n_point * self.n_points].reshape(self.n_points, lay.n_point)
        out = {name: pts[:, k].copy() for k, name in enumerate(lay.names)}
        out["th"] = np.unwrap(out["th"])  # as lt.solution: the angle turns the short way between points
        out["pi"] = lt.throttle_at_points(z[self._pi_slice])
        out["S"] = z[self._s_slice].copy()
        out["phi0"] = np.array(z[-1])
        out["phase"] = self.mesh.phase.copy()
        out["ell"] = self.mesh.ell.copy()
        return out

    def functions(self) -> ca.Function:
        """``(z) -> (f, g)``: objective and constraint bodies at a decision vector."""
        return ca.Function("transfer", [self.z], [self.f, self.g])

    def boundary_index(self, name: str) -> int:
        """Index in ``g`` of the boundary condition ``name``."""
        return self.layout.n_residuals * self.mesh.n_segments + boundary_names(self.cfg).index(name)


def carried_multipliers(mesh: lt.Mesh, lam_x, lam_g, pieces, layout: Layout = PLANAR) -> tuple[np.ndarray, np.ndarray]:
    """An optimum's multipliers on ``mesh`` (in :class:`TransferNLP`'s order) moved onto
    ``mesh.split(pieces)``, the start of a solve on its refinement; the scales follow
    :func:`formulations.lunar_mesh.carry_multipliers`. Simpson's defect multipliers are the
    discrete costates: every piece keeps its segment's. The interpolation defects' and the
    throttle bounds' enter through the segment's width: each piece gets 1/p. A node that stays
    keeps its bound multipliers; the new points start with none. The boundary conditions'
    and the phase times' and Sun phase's multipliers stay."""
    k = np.asarray(pieces, int)
    n, n_new = mesh.n_segments, int(k.sum())
    r, w = layout.n_residuals, layout.n_point
    lam_x, lam_g = np.asarray(lam_x, float).ravel(), np.asarray(lam_g, float).ravel()
    seg = np.repeat(lam_g[: r * n].reshape(n, r), k, axis=0)
    seg[:, : r // 2] /= np.repeat(k, k)[:, None]
    g = np.concatenate([seg.ravel(), lam_g[r * n :]])
    n_pts, n_pts_new = 2 * n + 1, 2 * n_new + 1
    pts = np.zeros((n_pts_new, w))
    old_nodes = 2 * np.concatenate([[0], np.cumsum(k)])  # new index of every old node
    pts[old_nodes] = lam_x[: w * n_pts].reshape(n_pts, w)[0::2]
    a = w * n_pts
    pi = np.repeat(lam_x[a : a + n] / k, k)
    x = np.concatenate([pts.ravel(), pi, lam_x[a + n :]])
    return x, g
