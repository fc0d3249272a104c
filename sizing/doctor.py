"""``sizing doctor``: which solvers are in use, and a real solve of a tiny NLP and MINLP.

Both reference problems carry their known optimum, so the check can fail.
"""

from __future__ import annotations

import platform
import sys

import pyomo
import pyomo.environ as pyo

from sizing import solvers


def tiny_nlp() -> tuple[pyo.ConcreteModel, float]:
    """Rosenbrock's function on the disc x^2 + y^2 <= 2: optimum 0 at (1, 1) (the disc edge)."""
    m = pyo.ConcreteModel()
    m.x = pyo.Var(initialize=-1.2)
    m.y = pyo.Var(initialize=1.0)
    m.disc = pyo.Constraint(expr=m.x**2 + m.y**2 <= 2.0)
    m.obj = pyo.Objective(expr=(1 - m.x) ** 2 + 100 * (m.y - m.x**2) ** 2)
    return m, 0.0


def tiny_minlp() -> tuple[pyo.ConcreteModel, float]:
    """min (x-2)^2 + n + b/2 s.t. x^2 + n >= 3.5 + 2b, x <= 1.5 + 3b; n integer, b binary.

    With b = 1, x = sqrt(5.5) and n = 0 the cost is (sqrt(5.5) - 2)^2 + 0.5 = 0.6192, which
    beats the best b = 0 point (x = 1.5, n = 2: 2.25).
    """
    m = pyo.ConcreteModel()
    m.x = pyo.Var(bounds=(0, 10), initialize=1.0)
    m.n = pyo.Var(domain=pyo.Integers, bounds=(0, 10), initialize=1)
    m.b = pyo.Var(domain=pyo.Binary, initialize=0)
    m.c1 = pyo.Constraint(expr=m.x**2 + m.n >= 3.5 + 2 * m.b)
    m.c2 = pyo.Constraint(expr=m.x <= 1.5 + 3 * m.b)
    m.obj = pyo.Objective(expr=(m.x - 2) ** 2 + m.n + 0.5 * m.b)
    return m, (5.5**0.5 - 2) ** 2 + 0.5


def run() -> dict:
    """Solve both reference problems; return a report dict with ``ok`` set."""
    out: dict = {"python": sys.version.split()[0], "platform": platform.platform(), "pyomo": pyomo.version.version}
    ip = solvers.ipopt_info()
    hi = solvers.highs_info()
    out["ipopt"] = {"version": ip.version, "path": ip.path, "linear_solver": ip.linear_solver}
    out["highs"] = {"version": hi.version, "path": hi.path}
    checks = []
    for problem, build, solve, tol in (
        ("NLP (IPOPT): Rosenbrock on a disc", tiny_nlp, solvers.solve_nlp, 1e-6),
        ("MINLP (MindtPy OA: HiGHS + IPOPT)", tiny_minlp, solvers.solve_minlp, 1e-5),
    ):
        m, best = build()
        r = solve(m, name="doctor")
        val = pyo.value(m.obj) if r.ok else None
        checks.append(
            {
                "problem": problem,
                "status": r.status,
                "iterations": r.iterations,
                "objective": val,
                "expected": best,
                "ok": r.ok and abs(val - best) < tol,
                "wall_s": round(r.wall_s, 3),
            }
        )
    out["checks"] = checks
    out["ok"] = all(c["ok"] for c in checks)
    return out
