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
        "name": "perigee NLP, 28 cells", "orbits": sol.n_orbits, "escape_days": sol.solution["T"] / 86400,
        "wall_s": wall, "target_s": TARGET_S, "met": wall <= TARGET_S, "build_s": sol.build_s,
        "ipopt_s": sol.solver_s, "other_s": sim_s, "ipopt_iterations": sol.iterations, "solves": len(sol.runs),
        "import_s": t_import,
    }
    print(f"perigee NLP ({sol.n_orbits} orbits): {wall:.2f} s wall (target {TARGET_S:g} s, "
          f"{'met' if out['met'] else 'MISSED'}); build {sol.build_s:.2f} s, IPOPT {sol.solver_s:.2f} s in "
          f"{len(sol.runs)} solves / {sol.iterations} iterations, forward simulation and eclipses {sim_s:.2f} s; "
          f"escape {out['escape_days']:.2f} days")
    return out


if __name__ == "__main__":
    res = main()
    (ROOT / "bench" / "perigee.json").write_text(json.dumps(res, indent=1))
