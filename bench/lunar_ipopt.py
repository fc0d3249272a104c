"""Benchmark: is the IPOPT 3.11 AMPL executable what stands between the lunar transfer and
its 300 s target? One NL file of the transfer's first mesh, solved side by side
for the same number of IPOPT iterations by

- ``tools/bin/ipopt`` (IPOPT 3.11.9, MUMPS, derivatives by the AMPL solver library), as
  every lunar solve runs, and
- IPOPT 3.14 as CasADi bundles it (``casadi.NlpBuilder.import_nl``: the same NL file, so the
  same problem, with CasADi's derivatives), with MUMPS and with SPRAL.

Each run's time is split as IPOPT reports it: the algorithm without function evaluations
(linear algebra mostly) and the function evaluations (derivatives). What a faster stack
could save per iteration is read from those two parts, not guessed.

The NL file is written from the first-mesh optimum kept with the stored 3 kg paper-time
transfer (1670 segments); from there each solver runs ``ITERATIONS`` iterations with the
study's options (the default start, not a warm start: the same work per iteration in
each). Writes ``bench/lunar-ipopt.json``.

Run: ``.venv/bin/python bench/lunar_ipopt.py`` (needs the bench extra's CasADi), or
``make bench``, which copies its row into ``bench/results.json``.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

ITERATIONS = 40
SCENARIO = "lunar-transfer-3kg-paper-time"


def write_nl(path: Path) -> int:
    """The NL file of SCENARIO's first mesh at its stored optimum; returns the segments."""
    import pyomo.environ as pyo

    from formulations import lunar_transfer as lt
    from sizing import transfer_store
    from sizing.catalog import load_catalog
    from sizing.scenario import load_scenarios
    from sizing.studies import lunar

    cat = load_catalog(ROOT / "data")
    (scn,) = load_scenarios(cat.root, cat, [SCENARIO])
    cfg = lunar.config(scn, cat)
    stored = transfer_store.find(cat.root, cfg)
    if stored is None or stored.coarse is None:
        raise SystemExit(f"no stored first-mesh optimum of {SCENARIO} in data/transfers")
    m = pyo.ConcreteModel()
    m.transfer = pyo.Block()
    lt.build(m.transfer, cfg, lt.mesh_of(stored.coarse))
    lt.initialize(m.transfer, stored.coarse)
    # no symbolic labels: CasADi's NL reader takes no comments
    m.write(str(path), io_options={"symbolic_solver_labels": False})
    return len(stored.coarse["phase"])


def _options() -> dict:
    from sizing.studies import lunar

    return {**lunar.IPOPT_OPTIONS, "tol": 1e-8, "max_iter": ITERATIONS, "print_level": 5, "print_user_options": "yes"}


PIVOT_ORDER = 0
"""MUMPS's AMD ordering, as every solve of the suite has it (``sizing.solvers.REPRODUCIBLE``):
the same fill-reducing ordering in every run, so the runs factorize alike."""


def _objective(log: str) -> float:
    """The last iterate's objective as IPOPT reports it (the runs' paths differ after the
    first iterations: same work per iteration, not the same iterates)."""
    found = re.search(r"Objective\.*:\s*(\S+)", log)
    return float(found.group(1)) if found else float("nan")


def _split(log: str, algorithm_key: str, evals_key: str) -> tuple[float, float]:
    def num(key):
        found = re.search(re.escape(key) + r"[ .]*:?\s*=?\s*([0-9.]+)", log)
        return float(found.group(1)) if found else float("nan")

    return num(algorithm_key), num(evals_key)


def run_ampl(nl: Path, out: Path) -> dict:
    opts = {**_options(), "output_file": str(out)}
    # the AMPL driver of 3.11 takes MUMPS options from an options file only
    (out.parent / "ipopt.opt").write_text(f"mumps_pivot_order {PIVOT_ORDER}\n")
    t0 = time.perf_counter()
    subprocess.run(
        [str(ROOT / "tools" / "bin" / "ipopt"), str(nl), "-AMPL", *(f"{k}={v}" for k, v in opts.items())],
        capture_output=True,
        text=True,
        check=False,
        cwd=out.parent,
    )
    wall = time.perf_counter() - t0
    log = out.read_text()
    algo, evals = _split(
        log, "Total CPU secs in IPOPT (w/o function evaluations)", "Total CPU secs in NLP function evaluations"
    )
    iters = int(re.search(r"Number of Iterations\.*:\s*(\d+)", log).group(1))
    return {
        "stack": "IPOPT 3.11.9 AMPL executable, MUMPS, ASL derivatives",
        "wall_s": wall,
        "iterations": iters,
        "algorithm_cpu_s": algo,
        "evaluations_cpu_s": evals,
        "objective": _objective(log),
    }


def run_casadi(nl: Path, out: Path, linear_solver: str) -> dict:
    import casadi as ca

    t0 = time.perf_counter()
    b = ca.NlpBuilder()
    b.import_nl(str(nl), {"verbose": False})
    prob = {"x": ca.vertcat(*b.x), "f": b.f, "g": ca.vertcat(*b.g)}
    opts = {**_options(), "linear_solver": linear_solver, "output_file": str(out), "print_timing_statistics": "yes"}
    if linear_solver == "mumps":
        opts["mumps_pivot_order"] = PIVOT_ORDER
    solver = ca.nlpsol("S", "ipopt", prob, {"ipopt": opts, "print_time": False})
    setup = time.perf_counter() - t0
    t0 = time.perf_counter()
    solver(x0=b.x_init, lbx=b.x_lb, ubx=b.x_ub, lbg=b.g_lb, ubg=b.g_ub)
    wall = time.perf_counter() - t0
    log = out.read_text()
    overall, evals = _split(log, "OverallAlgorithm", "Function Evaluations")
    return {
        "stack": f"IPOPT 3.14 (CasADi {ca.__version__}), {linear_solver.upper()}, CasADi derivatives of the NL",
        "wall_s": wall,
        "setup_s": setup,
        "iterations": int(solver.stats()["iter_count"]),
        "algorithm_cpu_s": overall - evals,
        "evaluations_cpu_s": evals,
        "objective": _objective(log),
    }


def main() -> list[dict]:
    # SPRAL's OpenMP settings (it refuses to run without cancellation); one thread, as MUMPS
    os.environ.setdefault("OMP_CANCELLATION", "TRUE")
    os.environ.setdefault("OMP_PROC_BIND", "TRUE")
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    with tempfile.TemporaryDirectory() as tmp:
        nl = Path(tmp) / "transfer.nl"
        segments = write_nl(nl)
        runs = [run_ampl(nl, Path(tmp) / "ampl.log")]
        runs += [run_casadi(nl, Path(tmp) / f"casadi-{ls}.log", ls) for ls in ("mumps", "spral")]
    for r in runs:
        r["per_iteration_s"] = (r["algorithm_cpu_s"] + r["evaluations_cpu_s"]) / r["iterations"]
        print(
            f"{r['stack'][:64]:64s} {r['iterations']:>4d} it  wall {r['wall_s']:7.1f} s  algorithm "
            f"{r['algorithm_cpu_s']:6.1f} s  evaluations {r['evaluations_cpu_s']:6.1f} s CPU  objective "
            f"{r['objective']:.6f}",
            flush=True,
        )
    ampl, cas = runs[0], runs[1]
    # the most a faster stack could give per iteration: the faster algorithm part with no
    # evaluation time at all
    best = min(cas["algorithm_cpu_s"], ampl["algorithm_cpu_s"])
    ceiling = (ampl["algorithm_cpu_s"] + ampl["evaluations_cpu_s"]) / best
    rows = [
        {
            "name": f"lunar NLP, {segments} segments: IPOPT 3.14 + MUMPS (CasADi) against the AMPL 3.11",
            "ours_s": ampl["per_iteration_s"],
            "peer": cas["stack"],
            "peer_s": cas["per_iteration_s"],
            "ratio": ampl["per_iteration_s"] / cas["per_iteration_s"],
            "target": "keep the faster stack in the set-up",
            "met": ampl["per_iteration_s"] <= cas["per_iteration_s"],
            "note": (
                f"CPU s per iteration over {ITERATIONS} iterations; the AMPL executable's algorithm part "
                f"{ampl['algorithm_cpu_s']:.1f} s and evaluations {ampl['evaluations_cpu_s']:.1f} s, "
                f"IPOPT 3.14's algorithm part {cas['algorithm_cpu_s']:.1f} s; even with free derivatives "
                f"and 3.14's linear algebra an iteration would be at most {ceiling:.1f}x faster"
            ),
            "runs": runs,
        }
    ]
    (ROOT / "bench" / "lunar-ipopt.json").write_text(json.dumps(rows, indent=1))
    return rows


if __name__ == "__main__":
    main()
