"""Benchmark: the ~700-orbit perigee-thrusting problem (seed 000 Sec V.B, 28 cells),
cold start, model build included. Target: at most 10 s wall on a 2-core machine.

Run: ``.venv/bin/python bench/perigee.py`` (or ``make bench``). Prints the phases
side by side: forward simulation, model build, IPOPT solves and iterations.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

TARGET_S = 10.0


def main() -> dict:
    t0 = time.perf_counter()
    from sizing.catalog import load_catalog
    from sizing.scenario import load_scenarios
    from sizing.studies import escape
    from sizing.studies import perigee as solver
    from sizing.vehicle import assemble

    t_import = time.perf_counter() - t0
    cat = load_catalog(ROOT / "data")
    (scn,) = load_scenarios(ROOT / "data", cat, ["escape-perigee-28cells"])
    veh = assemble(scn, cat)
    prob = escape.perigee_problem(scn, veh, scn.vehicle.m0_kg)
    t1 = time.perf_counter()
    sol = solver.optimize(prob, escape.ellipse_eclipse(scn))
    wall = time.perf_counter() - t1
    sim_s = wall - sol.build_s - sol.solver_s
    out = {
        "name": "perigee NLP, 28 cells",
        "orbits": sol.n_orbits,
        "escape_days": sol.solution["T"] / 86400,
        "wall_s": wall,
        "target_s": TARGET_S,
        "met": wall <= TARGET_S,
        "build_s": sol.build_s,
        "ipopt_s": sol.solver_s,
        "other_s": sim_s,
        "ipopt_iterations": sol.iterations,
        "solves": len(sol.runs),
        "import_s": t_import,
    }
    print(
        f"perigee NLP ({sol.n_orbits} orbits): {wall:.2f} s wall (target {TARGET_S:g} s, "
        f"{'met' if out['met'] else 'MISSED'}); build {sol.build_s:.2f} s, IPOPT {sol.solver_s:.2f} s in "
        f"{len(sol.runs)} solves / {sol.iterations} iterations, forward simulation and eclipses {sim_s:.2f} s; "
        f"escape {out['escape_days']:.2f} days"
    )
    return out


def fixed_nlp_suite(prob, t_e, greedy, n):
    """The suite's Pyomo block for the fixed NLP (n burns, these eclipses), built and solved
    from the forward simulation: (wall s, build s, iterations, objective s, status)."""
    import pyomo.environ as pyo

    from formulations import orbit_raising as OR
    from sizing.studies import perigee as solver

    t0 = time.perf_counter()
    cfg = OR.PerigeeBlockConfig(prob, n, tuple(float(x) for x in t_e))
    m = pyo.ConcreteModel()
    m.b = pyo.Block()
    OR.build(m.b, cfg)
    OR.initialize(m.b, cfg, greedy)
    solver._set_objective(m, m.b, "min_time")
    build = time.perf_counter() - t0
    res = solver._solve(m, "bench-perigee-fixed", None, 3000, 1e-8)
    wall = time.perf_counter() - t0
    obj = float(pyo.value(m.b.T_escape + OR.BURN_TIE_BREAK * m.b.burn_time))
    return wall, build, res.iterations, obj, res.status


def peers(slsqp_limit_s: float = 300.0) -> list[dict]:
    """Comparison 1: the same fixed perigee NLP in this suite, CasADi and SLSQP."""
    import peers as P

    from formulations.core.perigee import simulate_greedy
    from sizing.catalog import load_catalog
    from sizing.scenario import load_scenarios
    from sizing.studies import escape
    from sizing.studies import perigee as solver
    from sizing.vehicle import assemble

    cat = load_catalog(ROOT / "data")
    (scn,) = load_scenarios(ROOT / "data", cat, ["escape-perigee-28cells"])
    prob = escape.perigee_problem(scn, assemble(scn, cat), scn.vehicle.m0_kg)
    ecl = escape.ellipse_eclipse(scn)
    sol = solver.optimize(prob, ecl)
    n, t_e = sol.n_orbits, sol.solution["t_e"]
    greedy = simulate_greedy(prob, ecl)
    d = P.problem_data(prob, t_e, greedy, n)
    ours, cas_runs = [], []
    for _ in range(5):  # alternated, so that machine noise hits both alike; medians reported
        ours.append(fixed_nlp_suite(prob, t_e, greedy, n))
        cas_runs.append(P.solve_casadi(d))
    wall, build, its, obj, status = sorted(ours)[2]
    cas = sorted(cas_runs, key=lambda r: r.wall_s)[2]
    print(
        f"fixed perigee NLP ({n} burns): suite (Pyomo + IPOPT {status}) {wall:.2f} s "
        f"(build {build:.2f} s), {its} iterations, objective {obj / 86400:.6f} d"
    )
    print(
        f"  CasADi Opti/nlpsol + IPOPT ({cas.status}): {cas.wall_s:.2f} s (build {cas.build_s:.2f} s), "
        f"{cas.iterations} iterations, objective {cas.objective / 86400:.6f} d; ratio suite/CasADi "
        f"{wall / cas.wall_s:.2f} (target <= 1.5)"
    )
    rows = [
        {
            "name": "perigee NLP vs CasADi",
            "ours_s": wall,
            "peer": "CasADi + IPOPT",
            "peer_s": cas.wall_s,
            "ratio": wall / cas.wall_s,
            "target": "ours <= 1.5x CasADi, same objective 1e-4",
            "met": wall <= 1.5 * cas.wall_s and abs(obj - cas.objective) <= 1e-4 * obj,
            "note": (
                f"{n} burns; iterations ours {its}, CasADi {cas.iterations}; objective ours "
                f"{obj:.6e} s, CasADi {cas.objective:.6e} s; {cas.note}"
            ),
        }
    ]
    sl = P.solve_slsqp(d, slsqp_limit_s)
    print(
        f"  SciPy SLSQP ({sl.status}): {sl.wall_s:.1f} s, {sl.iterations} iterations, objective "
        f"{sl.objective / 86400:.6f} d; {sl.note}; ratio SLSQP/suite {sl.wall_s / wall:.1f} (target >= 10)"
    )
    converged = sl.status == "optimal"
    rows.append(
        {
            "name": "perigee NLP vs SLSQP",
            "ours_s": wall,
            "peer": "SciPy SLSQP",
            "peer_s": sl.wall_s,
            "ratio": sl.wall_s / wall,
            "target": "SLSQP >= 10x slower, same objective 1e-4",
            "met": sl.wall_s >= 10 * wall and (not converged or abs(obj - sl.objective) <= 1e-4 * obj),
            "note": (
                f"SLSQP {sl.status} after {sl.iterations} iterations, objective {sl.objective:.6e} s "
                f"({'converged' if converged else 'not converged: the ratio is a lower bound'}); "
                f"{sl.note}"
            ),
        }
    )
    return rows


if __name__ == "__main__":
    res = main()
    (ROOT / "bench" / "perigee.json").write_text(json.dumps(res, indent=1))
    if "--peers" in sys.argv:
        out = peers()
        (ROOT / "bench" / "perigee-peers.json").write_text(json.dumps(out, indent=1))
