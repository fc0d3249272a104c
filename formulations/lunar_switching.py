"""The bang-bang structure of a minimum-fuel throttle: which segments coast, which thrust at
full throttle, and where the switches between them may move.

A minimum-fuel throttle sits on one of its bounds except at its switches (primer-vector
theory; seed 002 solves Eq. (4) with a throttle in [0, 1]). An interior-point solve holds
such a throttle just off its bound, where the objective is nearly flat, and spends its
iterations creeping there. Here the throttles that are clearly on a bound are fixed on it,
the segments about every switch stay free (a window the switch can move in), and the
thrust angle is fixed where no thrust acts on either side of a point (it is undetermined
there, and a free undetermined variable makes the KKT matrix singular). The solve on that
structure has no variable near a bound but the switching ones; :func:`moved` says which
windows a switch reached the edge of, so that the structure is widened and solved again
(a discrete form of the switch-time refinement of Agamawi, Hager and Rao 2019,
arXiv 1905.11895).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

ON_BOUND = 1e-2
"""A throttle within this of 0 or 1 is taken to be on that bound."""

WINDOW = 0
"""Segments left free on each side of a switch."""


@dataclass(frozen=True)
class Structure:
    """Per segment: ``coast`` (fixed at 0), ``full`` (fixed at 1), the rest free."""

    coast: np.ndarray
    full: np.ndarray

    @property
    def free(self) -> np.ndarray:
        return ~(self.coast | self.full)

    def counts(self) -> dict:
        return {"coast": int(self.coast.sum()), "full": int(self.full.sum()), "free": int(self.free.sum())}

    def fixed_angle_points(self) -> np.ndarray:
        """Collocation points (node, midpoint, node, ...) whose thrust angle acts on no
        segment: the midpoints of coasting segments and the nodes between two of them (the
        first and last node: of the one segment they bound)."""
        n = self.coast.size
        out = np.zeros(2 * n + 1, bool)
        out[1::2] = self.coast
        node = np.ones(n + 1, bool)
        node[:-1] &= self.coast
        node[1:] &= self.coast
        out[0::2] = node
        return out


def _grow(mask: np.ndarray, k: int) -> np.ndarray:
    """``mask`` widened by ``k`` segments on each side."""
    out = mask.copy()
    for d in range(1, k + 1):
        out[d:] |= mask[:-d]
        out[:-d] |= mask[d:]
    return out


def _levels(pi: np.ndarray) -> np.ndarray:
    """Per segment: 0 on the lower bound, 2 on the upper, 1 in between (:data:`ON_BOUND`)."""
    return np.where(pi <= ON_BOUND, 0, np.where(pi >= 1 - ON_BOUND, 2, 1))


def structure(pi: np.ndarray, phase: np.ndarray, keep_free=None, window: int = WINDOW, sides: bool = True) -> Structure:
    """The structure of segment throttles ``pi``: on a bound within :data:`ON_BOUND`, free
    within ``window`` segments of a switch (a change of bound, or an in-between throttle)
    and wherever ``keep_free`` is set; the segments next to a phase boundary are free too,
    since the mesh is cut there."""
    pi = np.asarray(pi, float)
    lo, hi = pi <= ON_BOUND, pi >= 1 - ON_BOUND
    level = _levels(pi)
    switch = level == 1
    if sides:
        change = np.flatnonzero(np.diff(level) != 0)
        switch[change] = switch[change + 1] = True
    cut = np.flatnonzero(np.diff(np.asarray(phase)) != 0)
    switch[cut] = switch[cut + 1] = True
    free = _grow(switch, window)
    if keep_free is not None:
        free |= np.asarray(keep_free, bool)
    return Structure(lo & ~free, hi & ~free)


def switching(pi: np.ndarray) -> np.ndarray:
    """Segments whose throttle ``pi`` is between its bounds (:data:`ON_BOUND`): on a coarse
    mesh, a switch the segment averages, somewhere inside it."""
    return _levels(pi) == 1


def settled(pi: np.ndarray, free: np.ndarray, near: float) -> np.ndarray:
    """Free segments whose throttle has settled on a bound inside an arc: within ``near`` of 0
    or 1 with both neighbours on the same bound. A window freed about a switch that has moved
    on is fixed again, so that the free throttles are the switching ones and not a crowd
    creeping on their bounds."""
    pi = np.asarray(pi, float)
    level = _levels(pi)
    close = (pi <= near) | (pi >= 1 - near)
    same = np.ones(pi.size, bool)
    same[1:] &= level[1:] == level[:-1]
    same[:-1] &= level[:-1] == level[1:]
    return np.asarray(free, bool) & close & same & (level != 1)


def stretched(pi: np.ndarray, stretch: float) -> np.ndarray:
    """Segments to free before a solve in which every full-thrust arc must lengthen by the
    share ``stretch`` (a heavier spacecraft or a weaker thruster: the ratio of the
    full-throttle accelerations less one): the coasting segments within
    ``ceil(stretch * length) + 1`` of each end of every arc of throttles at 1."""
    pi = np.asarray(pi, float)
    full = pi >= 1 - ON_BOUND
    out = np.zeros(pi.size, bool)
    if stretch <= 0 or not full.any():
        return out
    edges = np.flatnonzero(np.diff(np.concatenate([[0], full.astype(int), [0]])))
    for a, e in zip(edges[0::2], edges[1::2]):  # arc [a, e)
        k = int(np.ceil(stretch * (e - a))) + 1
        out[max(0, a - k) : a] = True
        out[e : min(pi.size, e + k)] = True
    return out & ~full


def moved(pi: np.ndarray, s: Structure, reach: int = 1) -> np.ndarray:
    """Segments to free next: the fixed neighbours of a free segment that a switch went past,
    i.e. where the free segment's solved throttle is on the other bound than its fixed
    neighbour's (a switch in between stays inside its window). Empty when every switch
    stayed inside its window. ``reach`` frees that many segments past each such edge, and
    widens the window by ``reach - 1`` on its other side (a switch that moved one segment
    may move several)."""
    pi = np.asarray(pi, float)
    fixed_val = np.where(s.coast, 0.0, np.where(s.full, 1.0, np.nan))
    out = np.zeros(pi.size, bool)
    free = s.free
    for d in (-1, 1):
        nb = np.roll(np.arange(pi.size), -d)  # index of the neighbour on side d
        valid = np.ones(pi.size, bool)
        valid[-1 if d == 1 else 0] = False
        edge = free & valid & ~free[nb]
        reached = edge & (np.abs(pi - fixed_val[nb]) >= 1 - ON_BOUND)
        out[nb[reached]] = True
    return _grow(out, reach - 1) & ~free if reach > 1 else out


def first_order_gain(lam_pi: np.ndarray, s: Structure) -> np.ndarray:
    """Per segment, what leaving its fixed bound would gain in the objective to first order:
    the bound multiplier where it pulls off the bound (a throttle at 0 with a positive one,
    at 1 with a negative one, in CasADi's sign: a lower bound's multiplier is negative),
    zero elsewhere and on free segments. The throttle spans [0, 1], so it is the gain of
    moving it all the way."""
    lam = np.asarray(lam_pi, float)
    return np.where(s.coast, np.maximum(lam, 0.0), np.where(s.full, np.maximum(-lam, 0.0), 0.0))


def wants_off(lam_pi: np.ndarray, s: Structure, budget: float) -> np.ndarray:
    """Fixed throttles to free: the fewest, largest first, whose first-order gain
    (:func:`first_order_gain`) leaves less than ``budget`` in the fixed ones; none when the
    fixed throttles' whole first-order gain is below ``budget``."""
    gain = first_order_gain(lam_pi, s)
    order = np.argsort(-gain, kind="stable")
    left = gain.sum() - np.cumsum(gain[order])  # what stays fixed after freeing order[: k + 1]
    k = int(np.searchsorted(-left, -budget))  # first k with left[k] < budget
    out = np.zeros(gain.size, bool)
    if gain.sum() >= budget:
        out[order[: k + 1]] = True
    return out
