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


def _ipopt_split(log_path: str) -> tuple[float, float]:
    """(IPOPT's own CPU s, CPU s in NLP function evaluations) from an IPOPT log."""
    import re

    text = Path(log_path).read_text(errors="replace")
    own = re.search(r"Total CPU secs in IPOPT \(w/o function evaluations\)\s*=\s*([\d.]+)", text)
    ev = re.search(r"Total CPU secs in NLP function evaluations\s*=\s*([\d.]+)", text)
    return (float(own.group(1)) if own else float("nan")), (float(ev.group(1)) if ev else float("nan"))


def peers(max_iter: int | None = None) -> list[dict]:
    """Issue 8, comparison 3: the 3 kg transfer's collocation NLP in this suite (Pyomo block,
    NL file, IPOPT executable) and the same transcription in CasADi with its IPOPT, on the
    study's default mesh from the same sampled guess, with the same options."""
    import dataclasses
    import math

    import lunar_peer

    from formulations import lunar_guess as guess
    from sizing.catalog import load_catalog
    from sizing.scenario import load_scenarios
    from sizing.studies import lunar

    cat = load_catalog(ROOT / "data")
    (scn,) = load_scenarios(ROOT / "data", cat, ["lunar-transfer-3kg"])
    cfg = lunar.config(scn, cat)
    g = lunar.find_guess(scn, cfg)
    n = max(cfg.n_segments, math.ceil(g["sol"].t[-1] / scn.transfer.max_step))   # the study's mesh rule
    cfg = dataclasses.replace(cfg, n_segments=n)
    start = guess.sample(g["sol"], g["law"], cfg.m0_kg, g["arc"].phi0, n)
    its = max_iter or scn.solver.max_iter
    t0 = time.perf_counter()
    m, res, build_s = lunar.solve_collocation(cfg, start, max_iter=its, tol=scn.solver.tol,
                                              time_limit_s=scn.solver.time_limit_s, name="bench-lunar-peer")
    ours_s = time.perf_counter() - t0
    own_cpu, eval_cpu = _ipopt_split(res.log_path)
    mf = float(m.transfer.mr[n].value)
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:   # the NL file's share of our wall time
        t_nl = time.perf_counter()
        m.write(str(Path(tmp) / "lunar.nl"), format="nl")
        nl_s = time.perf_counter() - t_nl
    from sizing.solvers import REPRODUCIBLE

    # the suite's own options, options-file ones (OF_) included, so both use AMD ordering
    same = {**lunar.IPOPT_OPTIONS, **{k.removeprefix("OF_"): v for k, v in REPRODUCIBLE.items()}}
    cas = lunar_peer.solve(cfg, start, tol=scn.solver.tol, max_iter=its, options=same)
    ratio = ours_s / cas["wall_s"]
    print(f"lunar collocation ({n} segments, 3 kg): suite {res.status} {ours_s:.1f} s (build {build_s:.2f} s, "
          f"NL file {nl_s:.1f} s, IPOPT own {own_cpu:.1f} s CPU, function evaluations {eval_cpu:.1f} s CPU), "
          f"{res.iterations} "
          f"iterations, m_f/m_0 {mf:.6f}")
    print(f"  CasADi + IPOPT {cas['status']}: {cas['wall_s']:.1f} s (build {cas['build_s']:.2f} s, IPOPT "
          f"{cas['ipopt_s']:.1f} s, function evaluations {cas['eval_s']:.1f} s), {cas['iterations']} iterations, "
          f"m_f/m_0 {cas['mf_m0']:.6f}; ratio suite/CasADi {ratio:.2f} (target <= 1.5)")
    per_ours, per_cas = ours_s / max(res.iterations, 1), cas["wall_s"] / max(cas["iterations"], 1)
    return [{"name": "lunar collocation vs CasADi", "ours_s": ours_s, "peer": "CasADi + IPOPT",
             "peer_s": cas["wall_s"], "ratio": ratio, "target": "ours <= 1.5x CasADi",
             "met": ratio <= 1.5,
             "note": (f"{n} segments, {cas['n_x']} variables, {cas['n_g']} constraints; ours {res.status} in {res.iterations} "
                      f"iterations (IPOPT own {own_cpu:.1f} s, evaluations {eval_cpu:.1f} s CPU, build "
                      f"{build_s:.2f} s, NL file {nl_s:.1f} s), m_f/m_0 {mf:.6f}; CasADi {cas['version']} {cas['status']} in "
                      f"{cas['iterations']} iterations (IPOPT {cas['ipopt_s']:.1f} s, evaluations "
                      f"{cas['eval_s']:.1f} s, build {cas['build_s']:.2f} s), m_f/m_0 {cas['mf_m0']:.6f}; per "
                      f"iteration {per_ours:.3f} s vs {per_cas:.3f} s: IPOPT's own work "
                      f"{own_cpu / max(res.iterations, 1):.4f} vs {cas['ipopt_s'] / max(cas['iterations'], 1):.4f} s "
                      f"(IPOPT 3.11.9 + Debian MUMPS 5.5 + reference BLAS against CasADi's IPOPT build), function "
                      f"evaluations {eval_cpu / max(res.iterations, 1):.4f} vs "
                      f"{cas['eval_s'] / max(cas['iterations'], 1):.4f} s (ASL's Lagrangian Hessian against "
                      f"CasADi's SX graph)")}]


if __name__ == "__main__":
    if "--peers" in sys.argv:
        rest = [a for a in sys.argv[1:] if a != "--peers"]
        out = peers(int(rest[0]) if rest else None)
        (ROOT / "bench" / "lunar-peers.json").write_text(json.dumps(out, indent=1))
    else:
        main([int(a) for a in sys.argv[1:]] or [300, 600])
