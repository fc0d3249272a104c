"""Meshes of the multi-phase lunar transfer: laying a simulated guess on one, and refining one.

- :func:`lay_trajectory` cuts a forward simulation (:func:`formulations.lunar_guess.simulate`)
  into the phases of :mod:`formulations.lunar_transfer` at its events (the departure phase
  ends where the trajectory first leaves the ``r_departure_m`` sphere about the Earth; the
  capture phase starts where it last enters the ``r_capture_m`` sphere about the Moon) and
  samples it on a mesh uniform in each phase's own clock (found by integrating
  ``dt`` on fine samples: Simpson's rule, cubic splines to invert it).
- :func:`refine_pieces` is the refinement rule: a segment whose error is ``e`` times the
  tolerance is cut into ``ceil(e^(1/order))`` equal pieces (the piece count that brings a
  local error of that order under the tolerance; de Boor's equidistribution on one
  segment), capped at ``max_pieces`` per pass, as Betts caps point insertion.
- :func:`resample` moves a solution onto the refined mesh: states by the cubic Hermite
  interpolant of the segment (node values and node derivatives: the interpolant that
  Hermite-Simpson collocation itself assumes, so its midpoint condition holds on the old
  segment), the angle by the segment's quadratic and the throttle as the segment's own
  (constant over it), so the refined NLP starts where the coarse one ended.
- :func:`carry_multipliers` moves the block's multipliers onto the refined mesh the same
  way (by component name), so that a small refinement of an optimum starts from its dual
  point too (module docstring of :mod:`formulations.lunar_transfer` for the names).
"""

from __future__ import annotations

import re
from collections.abc import Mapping

import numpy as np
from scipy.integrate import cumulative_simpson
from scipy.interpolate import CubicSpline

from formulations import lunar_spatial as ls
from formulations import lunar_transfer as lt
from formulations.core import pbrfbp as P


def _names(sol: dict) -> tuple[tuple, tuple]:
    """The states and thrust angles of a solution: the planar problem's, or the spatial one's."""
    return (ls.STATES, ls.ANGLES) if "z" in sol else (lt.STATES, ("th",))


def _cumulative(y: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Cumulative integral of samples ``y`` over ``x`` (Simpson's rule, fourth order)."""
    return cumulative_simpson(y, x=x, initial=0.0)


def phase_breaks(s: np.ndarray, z: np.ndarray, cfg: lt.TransferConfig) -> tuple[float, float]:
    """Values of the simulation's independent variable where the departure phase ends and
    the capture phase starts (linear interpolation between samples ``s`` of states ``z``,
    rows ``(t, x, y, ...)``)."""
    r1 = np.hypot(z[1] + P.MU, z[2]) * P.DU
    r2 = np.hypot(z[1] - 1 + P.MU, z[2]) * P.DU
    out = np.flatnonzero((r1[:-1] < cfg.r_departure_m) & (r1[1:] >= cfg.r_departure_m))
    inn = np.flatnonzero((r2[:-1] > cfg.r_capture_m) & (r2[1:] <= cfg.r_capture_m))
    if out.size == 0 or inn.size == 0 or inn[-1] <= out[0]:
        raise ValueError("the trajectory does not leave the departure sphere before it enters the capture sphere")

    def cross(r, i, level):
        return float(s[i] + (level - r[i]) / (r[i + 1] - r[i]) * (s[i + 1] - s[i]))

    return cross(r1, out[0], cfg.r_departure_m), cross(r2, inn[-1], cfg.r_capture_m)


def lay_trajectory(
    dense, s_end: float, sim_c0: float, controls, cfg: lt.TransferConfig, phi0: float, counts, fine: int = 400_000
) -> dict:
    """Sample a simulated trajectory on a mesh of ``counts[p]`` segments per phase.

    ``dense(s)`` gives ``(t, x, y, vx, vy, m)`` (m in kg) of a simulation whose clock is
    :func:`~formulations.core.pbrfbp.sundman_rate` with ``sim_c0``, over ``[0, s_end]``;
    ``controls(t, state)`` its throttle and angle. Each phase's mesh is uniform in the
    phase's own regularized time, found by integrating ``dt`` on ``fine`` samples.
    Returns a guess in :mod:`formulations.lunar_transfer`'s layout.
    """
    s = np.linspace(0.0, s_end, fine)
    z = dense(s)
    b1, b2 = phase_breaks(s, z, cfg)
    mesh = lt.Mesh.uniform(counts)
    rate_sim = P.sundman_rate(z[1], z[2], sim_c0)
    points, S = [], []
    for p, (lo, hi) in enumerate(((0.0, b1), (b1, b2), (b2, s_end))):
        # s_p(s) = integral of (dt/ds) / (dt/ds_p): the phase's own regularized time
        sp = _cumulative(rate_sim / cfg.clock(p, z[1], z[2]), s)
        a, b = CubicSpline(s, sp)([lo, hi])
        S.append(b - a)
        n = int(counts[p])
        target = np.linspace(a, b, 2 * n + 1)
        pts = CubicSpline(sp, s)(target)
        points.append(pts if p == 0 else pts[1:])
    s_pts = np.concatenate(points)
    zp = dense(s_pts)
    pi, th = np.array([controls(zp[0, k], zp[1:5, k]) for k in range(s_pts.size)]).T
    return {
        "S": np.array(S),
        "phi0": phi0,
        "t": zp[0],
        "x": zp[1],
        "y": zp[2],
        "vx": zp[3],
        "vy": zp[4],
        "mr": zp[5] / zp[5, 0],
        # one throttle a segment: the law's at its midpoint
        "pi": lt.throttle_at_points(pi[1::2]),
        "th": np.unwrap(th),
        "phase": mesh.phase,
        "ell": mesh.ell,
    }


def capture_join(sol: dict, r_target_m: float, ratio: float) -> int:
    """Node where a capture phase laid anew for the target radius ``r_target_m`` joins
    ``sol``: the first node of its capture phase bound to the Moon with an osculating
    semi-major axis below ``ratio`` times that radius (the spiral down to there serves any
    smaller orbit), else the phase's first node."""
    first = lt.mesh_of(sol).boundaries[-1]
    nodes = np.arange(first, len(sol["phase"]) + 1)
    state = np.array([np.asarray(sol[k])[2 * nodes] for k in ("x", "y", "vx", "vy")])
    *_, energy = P.moon_relative(state)
    a = np.where(energy < 0, -P.MU / (2 * np.minimum(energy, -1e-300)), np.inf) * P.DU
    below = np.flatnonzero(a < ratio * r_target_m)
    return int(nodes[below[0]]) if below.size else first


def relaid_capture(sol: dict, join: int, dense, s_end: float, controls, m0_kg: float) -> dict:
    """``sol`` kept up to node ``join`` of its capture phase and the rest of that phase laid
    anew from a simulation that starts there: ``dense(s)`` gives ``(t, x, y, vx, vy, m)`` (m
    in kg) over ``[0, s_end]`` of the capture phase's own regularized time
    (:func:`formulations.lunar_guess.capture_from`), ``controls(t, state)`` its throttle and
    angle. The new segments are as long in that time as the kept capture segments were on
    average, so a uniform capture mesh stays about uniform; the angle is unwrapped on from
    the kept one. Returns a guess in :mod:`formulations.lunar_transfer`'s layout."""
    mesh = lt.mesh_of(sol)
    first = mesh.boundaries[-1]
    if not first <= join < mesh.n_segments:
        raise ValueError(f"node {join} is not a node of the capture phase before its end")
    ds = lt.segment_ds(sol)
    width = float(ds[first:].mean())
    m = max(1, int(round(s_end / width)))
    s_pts = np.linspace(0.0, s_end, 2 * m + 1)[1:]
    zp = dense(s_pts)
    pi, th = np.array([controls(zp[0, k], zp[1:5, k]) for k in range(s_pts.size)]).T
    keep = 2 * join + 1
    out = {"phi0": sol["phi0"]}
    for r, name in enumerate(("t", "x", "y", "vx", "vy")):
        out[name] = np.concatenate([np.asarray(sol[name])[:keep], zp[r]])
    out["mr"] = np.concatenate([np.asarray(sol["mr"])[:keep], zp[5] / m0_kg])
    kept_th = np.asarray(sol["th"])[:keep]
    tail_th = np.unwrap(np.concatenate([[kept_th[-1]], th]))[1:]
    out["th"] = np.concatenate([kept_th, tail_th])
    out["pi"] = lt.throttle_at_points(np.concatenate([lt.segment_throttle(sol)[:join], pi[0::2]]))
    seg_ds = np.concatenate([ds[:join], np.full(m, s_end / m)])
    phase = np.concatenate([mesh.phase[:join], np.full(m, len(lt.PHASES) - 1)])
    S = np.array([seg_ds[phase == p].sum() for p in range(len(lt.PHASES))])
    out.update({"S": S, "phase": phase, "ell": seg_ds / S[phase]})
    return out


def coarsened_capture(sol: dict, cfg: lt.TransferConfig, factor: int) -> dict:
    """``sol`` with its capture phase's segments merged ``factor`` at a time (the phase's last
    group may hold fewer): a merged segment keeps its first and last node, takes as its
    midpoint ``sol`` at the middle of its regularized time (the old segment's interpolant,
    :func:`_within`), and the length-weighted mean of its throttles (the impulse is kept). A
    start for a re-laid capture on a mesh as coarse as a first mesh (:func:`relaid_capture`);
    its edges are ``sol``'s, so :func:`pieces_within` maps it back."""
    mesh = lt.mesh_of(sol)
    first = mesh.boundaries[-1]
    n = mesh.n_segments
    starts = np.concatenate([np.arange(first), np.arange(first, n, factor)])
    ends = np.append(starts[1:], n)  # segment j of the new mesh spans old segments starts[j]:ends[j]
    ds = lt.segment_ds(sol)
    edge = np.concatenate([[0.0], np.cumsum(ds)])  # s along the whole mesh (phases joined)
    mid_s = (edge[starts] + edge[ends]) / 2
    seg = np.clip(np.searchsorted(edge, mid_s, side="right") - 1, starts, ends - 1)  # old segment holding it
    mid = _within(sol, cfg, seg, (mid_s - edge[seg]) / ds[seg])
    # where the middle is an old point (a segment kept, or the middle of an odd group on a
    # uniform mesh), that point itself
    point_s = np.empty(2 * n + 1)
    point_s[0::2], point_s[1::2] = edge, edge[:-1] + ds / 2
    near = np.searchsorted(point_s, mid_s).clip(0, 2 * n)
    near = np.where(np.abs(point_s[near - 1] - mid_s) < np.abs(point_s[near] - mid_s), near - 1, near)
    on_point = np.abs(point_s[near] - mid_s) <= 1e-9 * ds[seg]
    nodes = np.append(2 * starts, 2 * n)
    out = {}
    for k in (*_names(sol)[0], *_names(sol)[1]):
        v = np.empty(2 * starts.size + 1)
        v[0::2], v[1::2] = np.asarray(sol[k])[nodes], np.where(on_point, np.asarray(sol[k])[near], mid[k])
        out[k] = v
    seg_pi = lt.segment_throttle(sol)
    merged_ds = np.add.reduceat(ds, starts)
    mean = np.add.reduceat(seg_pi * ds, starts) / merged_ds
    out["pi"] = lt.throttle_at_points(np.where(ends - starts == 1, seg_pi[starts], mean))
    phase = mesh.phase[starts]
    S = np.asarray(sol["S"], float)
    out.update({"S": S.copy(), "phi0": sol["phi0"], "phase": phase, "ell": merged_ds / S[phase]})
    return out


def relaid_pieces(pieces, mesh: lt.Mesh, join: int, n_segments: int) -> np.ndarray:
    """Pieces for a mesh of ``n_segments`` whose capture phase was laid anew from node
    ``join`` of ``mesh`` (:func:`relaid_capture`), from ``pieces`` that refine ``mesh``: the
    kept segments keep theirs, the new ones take those of ``mesh``'s capture segments counted
    from its end (the spiral's last revolutions are alike whatever its radius; the first
    capture segment's count repeats where the new spiral is the longer)."""
    k = np.asarray(pieces, int)
    cap = k[mesh.boundaries[-1] :]
    tail = n_segments - join
    if tail <= cap.size:
        new = cap[cap.size - tail :]
    else:
        new = np.concatenate([np.full(tail - cap.size, cap[0]), cap])
    return np.concatenate([k[:join], new])


def refine_pieces(error_ratio: np.ndarray, order: float = 4.0, max_pieces: int = 4) -> np.ndarray:
    """Pieces to cut every segment into: ``ceil(e^(1/order))`` where its error is ``e`` > 1
    times the tolerance, at most ``max_pieces``; 1 (kept) where ``e <= 1``."""
    e = np.asarray(error_ratio, float)
    k = np.ceil(np.maximum(e, 1.0) ** (1.0 / order) - 1e-12)
    return np.clip(k, 1, max_pieces).astype(int)


def pieces_within(coarse: lt.Mesh, fine: lt.Mesh) -> np.ndarray:
    """Segments of ``fine`` inside every segment of ``coarse``, a mesh it refines (every
    segment edge of ``coarse`` is one of ``fine``'s, to 1e-9 of a phase): the pieces that
    cut ``coarse`` into as many segments as ``fine`` has there."""
    out = []
    for p in range(len(lt.PHASES)):
        ec = np.cumsum(coarse.ell[coarse.phase == p])
        ef = np.cumsum(fine.ell[fine.phase == p])
        at = np.searchsorted(ef, ec - 1e-9)
        if ec.size and (np.any(at >= ef.size) or np.any(np.abs(ef[np.minimum(at, ef.size - 1)] - ec) > 1e-9)):
            raise ValueError(f"phase {lt.PHASES[p]}: the fine mesh does not refine the coarse one")
        out.append(np.diff(np.concatenate([[-1], at])))
    return np.concatenate(out).astype(int)


def sharpened(pi_segment, pieces) -> np.ndarray:
    """Throttles of the pieces of every segment cut into ``pieces[j]``, bang-bang within it:
    a segment's throttle p over k pieces becomes floor(p k) pieces at full throttle, one at
    the remainder and the rest coasting, the full ones on the side of the neighbour that
    thrusts more. The impulse of every segment is kept; a minimum-fuel throttle that a
    coarse segment averaged becomes the switch it stands for."""
    pi = np.asarray(pi_segment, float)
    k = np.asarray(pieces, int)
    out = []
    for j, (p, n) in enumerate(zip(pi, k)):
        full = p * n
        whole = min(int(np.floor(full + 1e-12)), n)
        row = np.zeros(n)
        row[:whole] = 1.0
        if whole < n:
            row[whole] = full - whole
        left = pi[j - 1] if j > 0 else p
        right = pi[j + 1] if j + 1 < pi.size else p
        out.append(row if left >= right else row[::-1])
    return np.concatenate(out)


def _within(sol: dict, cfg: lt.TransferConfig, jp, tau) -> dict:
    """States and angle of ``sol`` at fraction ``tau`` of its segments ``jp``: the states by
    the segment's cubic Hermite interpolant (node values and derivatives, as Hermite-Simpson
    collocation assumes), the angle by the segment's quadratic."""
    # derivative in the segment's fraction tau: ds/dtau * dt/ds * dz/dt
    states, angles = _names(sol)
    d_start, _, d_end = (ls.segment_derivatives if "z" in sol else lt.segment_derivatives)(sol, cfg)
    ds = lt.segment_ds(sol)
    rate0, _, rate1 = lt.segment_clocks(sol, cfg)  # dt/ds at each segment's start and end node
    h00, h10 = 2 * tau**3 - 3 * tau**2 + 1, tau**3 - 2 * tau**2 + tau
    h01, h11 = -2 * tau**3 + 3 * tau**2, tau**3 - tau**2
    out = {}
    for r, name in enumerate(states):
        z0, z1 = sol[name][2 * jp], sol[name][2 * jp + 2]
        d0 = ds[jp] * rate0[jp] * d_start[r, jp]
        d1 = ds[jp] * rate1[jp] * d_end[r, jp]
        out[name] = h00 * z0 + h10 * d0 + h01 * z1 + h11 * d1
    l0, l1, l2 = 2 * (tau - 0.5) * (tau - 1), -4 * tau * (tau - 1), 2 * tau * (tau - 0.5)
    for name in angles:
        a = np.asarray(sol[name])
        out[name] = l0 * a[2 * jp] + l1 * a[2 * jp + 1] + l2 * a[2 * jp + 2]
    return out


def resample(sol: dict, cfg: lt.TransferConfig, pieces, sharpen: bool = False) -> dict:
    """``sol`` on its mesh with every segment j cut into ``pieces[j]`` equal segments; each
    piece keeps its segment's throttle, or with ``sharpen`` the bang-bang split of it
    (:func:`sharpened`)."""
    old = lt.mesh_of(sol)
    new = old.split(pieces)
    k = np.asarray(pieces, int)
    seg = np.repeat(np.arange(old.n_segments), k)  # old segment of each new one
    first = np.concatenate([[0], np.cumsum(k)[:-1]])
    within = np.arange(new.n_segments) - np.repeat(first, k)  # index inside its old segment
    # fraction of the old segment at each new point (node, midpoint, ...), and its segment
    frac = np.empty(2 * new.n_segments + 1)
    frac[0:-1:2] = within / k[seg]
    frac[1::2] = (within + 0.5) / k[seg]
    frac[-1] = 1.0
    jp = np.empty(2 * new.n_segments + 1, int)
    jp[0:-1:2], jp[1::2], jp[-1] = seg, seg, seg[-1]
    out = {"S": np.asarray(sol["S"], float).copy(), "phi0": sol["phi0"], "phase": new.phase, "ell": new.ell}
    out.update(_within(sol, cfg, jp, frac))
    seg_pi = lt.segment_throttle(sol)
    out["pi"] = lt.throttle_at_points(sharpened(seg_pi, k) if sharpen else np.repeat(seg_pi, k))
    return out


SEGMENT_FAMILIES = frozenset(
    {"interp", "simpson", "grav_c", "clock_c", "pi", "th_c", "ax_c", "ay_c", "w_c", *(n + "_c" for n in lt.STATES)}
)
"""Block components indexed by segment (constraints, and variables whose bounds have multipliers)."""
NODE_FAMILIES = frozenset({"grav", "clock", "clock_e", "w_e", "th", "ax", "ay", "w", *lt.STATES})
"""Block components indexed by node (the first index)."""
_NAME = re.compile(r"^(?P<prefix>(?:.*\.)?)(?P<base>\w+)\[(?P<first>\d+)(?P<rest>(?:,\d+)*)\]$")


def carry_multipliers(values: Mapping[str, float], mesh: lt.Mesh, pieces) -> dict[str, float]:
    """Multipliers by component name (``prefix.base[i, ...]``) on ``mesh``, moved onto
    ``mesh.split(pieces)``: the start of a solve on a refinement of an optimum.

    The scale of each family follows from where its multiplier comes from in the KKT
    conditions of the separated Hermite-Simpson block. Simpson's defect multipliers are the
    discrete costates: every piece keeps its segment's. Those of the interpolation, gravity
    and clock definitions at a midpoint and of a segment's throttle bounds enter through
    terms proportional to the segment's width: a piece gets its segment's share, 1/p of it;
    the clock definitions also scale with the phase's segment count (the width in sigma is
    ell n_p). A node that stays keeps its values; a new node inside a split segment takes the
    segment's midpoint value of the same family over 2p (a node carries the width/6 of two
    pieces where the midpoint carried 4/6 of the segment) and no bound multipliers.
    Everything not indexed by segment or node (boundary conditions, ``S``, ``phi0``) stays.
    Unsplit segments and their nodes therefore keep their values exactly, up to the clock's
    count factor."""
    k = np.asarray(pieces, int)
    new = mesh.split(k)
    first = np.concatenate([[0], np.cumsum(k)])  # new index of every old node
    grow = new.counts / mesh.counts  # each phase's segment-count factor
    node_phase = mesh.node_phase()
    out: dict[str, float] = {}
    for name, v in values.items():
        m = _NAME.match(name)
        if m is None or m["base"] not in SEGMENT_FAMILIES | NODE_FAMILIES:
            out[name] = v
            continue
        pre, base, i, rest = m["prefix"], m["base"], int(m["first"]), m["rest"]
        if base in SEGMENT_FAMILIES:
            share = 1.0 if base == "simpson" else 1.0 / k[i]
            if base == "clock_c":
                share *= grow[mesh.phase[i]]
            for q in range(k[i]):
                out[f"{pre}{base}[{first[i] + q}{rest}]"] = v * share
            # the new nodes inside a split segment, from its midpoint value of the same family
            node = {"grav_c": "grav", "clock_c": "clock"}.get(base)
            for q in range(1, k[i] if node else 1):
                out[f"{pre}{node}[{first[i] + q}{rest}]"] = v * share / 2
            continue
        # a boundary node's clock_e is the clock of the phase that ends there
        scale = {"clock": grow[node_phase[i]], "clock_e": grow[node_phase[i] - 1]}.get(base, 1.0)
        out[f"{pre}{base}[{first[i]}{rest}]"] = v * scale
    return out
