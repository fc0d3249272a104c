"""Benchmark: the minimum-fuel lunar transfer (seed 002 Sec 3), 3 kg, from the built-in guess.

Target (issue 5): the default mesh (at least 300 segments) converges in at most 120 s on a
2-core machine. Prints scan, guess, build and IPOPT times and iterations, then the fuel
result on coarser and finer meshes (each from the same guess) to show mesh dependence.

Run: ``.venv/bin/python bench/lunar.py [segments ...]`` (or ``make bench``).
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

TARGET_S = 120.0


def main(meshes: list[int]) -> list[dict]:
    import dataclasses

    from formulations import lunar_guess as guess
    from sizing.catalog import load_catalog
    from sizing.scenario import load_scenarios
    from sizing.studies import lunar

    cat = load_catalog(ROOT / "data")
    (scn,) = load_scenarios(ROOT / "data", cat, ["lunar-transfer-3kg"])
    default = scn.transfer.n_segments
    t0 = time.perf_counter()
    cfg = lunar.config(scn, cat)
    g = lunar.find_guess(scn, cfg, progress=print)
    guess_s = time.perf_counter() - t0
    rows = []
    for n in [default] + [m for m in meshes if m != default]:
        c = dataclasses.replace(cfg, n_segments=n)
        sampled = guess.sample(g["sol"], g["law"], c.m0_kg, g["arc"].phi0, n)
        t1 = time.perf_counter()
        m, res, build_s = lunar.solve_collocation(c, sampled, max_iter=scn.solver.max_iter, tol=scn.solver.tol,
                                                  time_limit_s=scn.solver.time_limit_s, name=f"bench-lunar-{n}")
        wall = time.perf_counter() - t1
        row = {"segments": n, "status": res.status, "iterations": res.iterations, "build_s": build_s,
               "ipopt_s": res.wall_s, "wall_s": wall, "guess_s": guess_s}
        if res.status in ("optimal", "feasible"):
            from formulations import lunar_transfer as lt
            sol = lt.solution(m.transfer)
            row.update(lunar.summarize(sol, c))
            chk = lt.reintegrate(sol, c)
            row["reintegrated_r_final_km"] = chk["r_final_m"] / 1e3
            row["reintegrated_mf_m0"] = chk["mf_m0"]
        if n == default:
            row.update({"target_s": TARGET_S, "met": guess_s + wall <= TARGET_S})
        rows.append(row)
        print(json.dumps(row))
    print(f"\n{'segments':>8} {'status':>8} {'iter':>6} {'IPOPT s':>8} {'m_f/m_0':>8} {'days':>7} {'reint km':>9}")
    for r in rows:
        print(f"{r['segments']:>8} {r['status']:>8} {r['iterations']:>6} {r['ipopt_s']:>8.1f} "
              f"{r.get('mf_m0', float('nan')):>8.4f} {r.get('transfer_days', float('nan')):>7.1f} "
              f"{r.get('reintegrated_r_final_km', float('nan')):>9.1f}")
    d = rows[0]
    print(f"\ndefault mesh {d['segments']}: guess {d['guess_s']:.1f} s + solve {d['wall_s']:.1f} s "
          f"against {TARGET_S:.0f} s: {'met' if d['met'] else 'MISSED'}")
    return rows


if __name__ == "__main__":
    main([int(a) for a in sys.argv[1:]] or [300, 600])
