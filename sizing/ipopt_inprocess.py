"""IPOPT in-process through CasADi, for NLPs built with compiled derivatives (:mod:`formulations.lunar_casadi`).

IPOPT 3.14 with MUMPS as the ``casadi`` wheel bundles it. A run prints its progress
(iteration, objective, largest constraint violation, elapsed time) at least every
:data:`PROGRESS_PERIOD_S`, and stops at its iteration limit; the wall-clock guard only
stops a run that a loaded machine made too slow, and says so. The outcome is the suite's
:class:`~sizing.solvers.SolveResult` with the solution and its multipliers in ``extra``.
"""

from __future__ import annotations

import time

import casadi as ca
import numpy as np

from sizing.solvers import Divergence, SolveResult

PROGRESS_PERIOD_S = 20.0
"""Longest silence of a running solve on the progress channel, s."""

BASE_OPTIONS = {"print_level": 0, "sb": "yes", "mumps_pivot_order": 6}
"""Options of every run: IPOPT's own printing off (the progress lines replace it) and
MUMPS's QAMD ordering, a fixed one (so runs factorize alike) that detects the quasi-dense
rows of the Sun phase and the phase times: with plain AMD the analysis alone of an
11,700-segment transfer took 31 s, with QAMD 1.3 s."""

_STATUS = {
    "Solve_Succeeded": ("optimal", "optimal"),
    "Solved_To_Acceptable_Level": ("feasible", "acceptable"),
    "Maximum_Iterations_Exceeded": ("error", "maxIterations"),
    "User_Requested_Stop": ("error", "maxTimeLimit"),
    "Infeasible_Problem_Detected": ("infeasible", "infeasible"),
}


class _Watch(ca.Callback):
    """IPOPT's intermediate callback: counts iterations, keeps the last iterate, prints a
    progress line every :data:`PROGRESS_PERIOD_S` and asks IPOPT to stop past the guard."""

    def __init__(self, nx: int, ng: int):
        ca.Callback.__init__(self)
        self.nx, self.ng = nx, ng
        self.reset([], [], "IPOPT", lambda s: None, 0.0)
        self.construct("watch", {})

    def reset(self, lbg, ubg, label: str, progress, guard_s: float, divergence: Divergence | None = None):
        self.lbg, self.ubg = np.asarray(lbg), np.asarray(ubg)
        self.label, self.progress, self.guard_s, self.divergence = label, progress, guard_s, divergence
        self.t0 = self.last_print = time.perf_counter()
        self.iterations, self.stopped, self.rows, self.off, self.diverged = 0, False, [], 0, None

    def get_n_in(self):
        return ca.nlpsol_n_out()

    def get_n_out(self):
        return 1

    def get_name_in(self, i):
        return ca.nlpsol_out(i)

    def get_name_out(self, i):
        return "ret"

    def get_sparsity_in(self, i):
        name = ca.nlpsol_out(i)
        size = {"f": 1, "g": self.ng, "lam_g": self.ng, "x": self.nx, "lam_x": self.nx}.get(name, 0)
        return ca.Sparsity.dense(size, 1)

    def eval(self, arg):
        now = time.perf_counter()
        g = np.asarray(arg[ca.nlpsol_out().index("g")]).ravel()
        viol = float(np.max(np.maximum(self.lbg - g, g - self.ubg), initial=0.0))
        f = float(arg[ca.nlpsol_out().index("f")])
        self.rows.append((self.iterations, f, viol))
        if now - self.last_print >= PROGRESS_PERIOD_S:
            self.progress(
                f"    {self.label}: iteration {self.iterations}, objective {f:.7g}, "
                f"largest violation {viol:.2g}, {now - self.t0:.0f} s"
            )
            self.last_print = now
        rule = self.divergence
        if rule is not None and self.iterations > 0:  # counted as Divergence.tripped_at counts
            self.off = self.off + 1 if rule.off_course(f, viol, self.rows[0][1]) else 0
            if self.off >= rule.iterations:
                self.diverged = self.iterations
                return [1]
        self.iterations += 1
        if now - self.t0 > self.guard_s:
            self.stopped = True
            return [1]
        return [0]


class Solver:
    """IPOPT on one NLP, built once and called as often as needed (other starts, other
    variable bounds: a fixed variable is one with equal bounds). ``nlp`` has CasADi
    expressions of the decision vector ``z``, objective ``f`` and constraints ``g``, and
    may have derivative functions ``jac_g`` and ``hess_lag`` in ``nlpsol``'s option
    signatures (else CasADi forms them); ``options`` are IPOPT's, fixed with the solver."""

    def __init__(self, nlp, options: dict | None = None):
        self.watch = _Watch(nlp.z.shape[0], nlp.g.shape[0])
        opts = {**BASE_OPTIONS, **(options or {})}
        nlpsol_opts = {"ipopt": opts, "print_time": False, "iteration_callback": self.watch}
        for name in ("jac_g", "hess_lag"):
            if getattr(nlp, name, None) is not None:
                nlpsol_opts[name] = getattr(nlp, name)
        self.nlpsol = ca.nlpsol("nlp", "ipopt", {"x": nlp.z, "f": nlp.f, "g": nlp.g}, nlpsol_opts)

    def __call__(
        self,
        x0,
        lbx,
        ubx,
        lbg,
        ubg,
        *,
        lam_x0=None,
        lam_g0=None,
        guard_s: float = 3600.0,
        label: str = "IPOPT",
        progress=lambda s: None,
        divergence: Divergence | None = None,
    ) -> SolveResult:
        """Solve from ``x0`` (and multipliers, when given) within the bounds.

        Returns a SolveResult whose ``extra`` holds ``x``, ``lam_x``, ``lam_g``, ``f``, the
        last iterate's largest constraint violation ``violation`` and the per-iteration
        ``rows`` ``(iteration, objective, violation)``; on a stop at the iteration limit the
        last iterate is returned all the same (status ``error``, termination
        ``maxIterations``); a run stopped by ``divergence`` has status ``error`` and
        termination ``diverged``."""
        self.watch.reset(lbg, ubg, label, progress, guard_s, divergence)
        args = {"x0": x0, "lbx": lbx, "ubx": ubx, "lbg": lbg, "ubg": ubg}
        if lam_x0 is not None:
            args["lam_x0"] = lam_x0
        if lam_g0 is not None:
            args["lam_g0"] = lam_g0
        t0 = time.perf_counter()
        out = self.nlpsol(**args)
        wall = time.perf_counter() - t0
        stats = self.nlpsol.stats()
        ret = stats.get("return_status", "")
        status, term = _STATUS.get(ret, ("error", ret))
        g = np.asarray(out["g"]).ravel()
        viol = float(np.max(np.maximum(np.asarray(lbg) - g, g - np.asarray(ubg)), initial=0.0))
        iterations = int(stats.get("iter_count", self.watch.iterations))
        message = ""
        if self.watch.diverged is not None:
            status, term = "error", "diverged"
            message = f"diverged: {divergence.describe()} by iteration {self.watch.diverged}"
        elif self.watch.stopped:
            message = f"stopped by the wall-clock guard ({guard_s:.0f} s) after {iterations} iterations"
        elif status == "error":
            message = f"{ret} after {iterations} iterations (violation {viol:.2g})"
        return SolveResult(
            status,
            term,
            iterations,
            wall,
            None,
            message,
            extra={
                "x": np.asarray(out["x"]).ravel(),
                "lam_x": np.asarray(out["lam_x"]).ravel(),
                "lam_g": np.asarray(out["lam_g"]).ravel(),
                "f": float(out["f"]),
                "violation": viol,
                "rows": self.watch.rows,
            },
        )
