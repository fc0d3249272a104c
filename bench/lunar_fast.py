"""Benchmark: a lunar transfer re-solved after an edit, from the nearest stored transfer.

Two parts, each side by side in one run on this machine:

1. **Time per iteration on the same mesh**: the 3 kg paper-time transfer's first mesh (1670
   segments) and its mesh before the split (5691 segments), ``ITERATIONS`` IPOPT iterations
   each from the stored point with the study's options, by today's path (Pyomo, an NL file,
   the IPOPT 3.11 AMPL executable, ASL derivatives) and the compiled path
   (:mod:`formulations.lunar_casadi`: IPOPT 3.14 in-process, assembled CasADi derivatives).
2. **Changed problems** (the issue's four edits), each made in a copy of the catalog as a
   user would make it (a CSV cell, a scenario key) and solved by ``lunar.solve`` with
   nothing else changed: it finds the nearest stored transfer, walks to the new problem,
   refines, splits and verifies by DOP853. Target: each at most 120 s, verified.

Writes ``bench/lunar-fast.json``; ``make bench`` copies its rows into ``bench/results.json``.
Run: ``.venv/bin/python bench/lunar_fast.py [--edits-only | --iterations-only] [--only=LABEL ...]``.
"""

from __future__ import annotations

import json
import re
import shutil
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

ITERATIONS = 40
TARGET_S = 120.0

EDITS = (
    ("ECRA Isp 1100 s", "lunar-transfer-3kg", "thruster_propellants.csv", r"^(ECRA ONERA,Xe,)1000,", r"\g<1>1100,"),
    (
        "thrust 1.1 mN",
        "lunar-transfer-3kg",
        "thrusters.csv",
        r"^(ECRA ONERA,electron cyclotron resonance,1000,10,30,30,)1\.0,",
        r"\g<1>1.1,",
    ),
    ("m0 3.5 kg", "lunar-transfer-3kg", "scenarios/lunar-transfer-3kg.toml", r"(?m)^m0_kg = 3\.0$", "m0_kg = 3.5"),
    (
        "target radius 5000 km",
        "lunar-transfer-3kg",
        "scenarios/lunar-transfer-3kg.toml",
        r"(?m)^r_target_km = 4000$",
        "r_target_km = 5000",
    ),
)
"""(label, scenario, file in the catalog, pattern, replacement): one edit each."""


def _stored(mesh: str):
    from sizing import transfer_store
    from sizing.catalog import load_catalog
    from sizing.scenario import load_scenarios
    from sizing.studies import lunar

    cat = load_catalog(ROOT / "data")
    (scn,) = load_scenarios(cat.root, cat, ["lunar-transfer-3kg-paper-time"])
    cfg = lunar.config(scn, cat)
    return cfg, getattr(transfer_store.find(cat.root, cfg), mesh)


def _ampl(cfg, sol, work: Path) -> dict:
    """Today's path: the NL file of the Pyomo block, the AMPL executable."""
    import lunar_ipopt
    import pyomo.environ as pyo

    from formulations import lunar_transfer as lt

    m = pyo.ConcreteModel()
    m.transfer = pyo.Block()
    lt.build(m.transfer, cfg, lt.mesh_of(sol))
    lt.initialize(m.transfer, sol)
    nl = work / "transfer.nl"
    m.write(str(nl), io_options={"symbolic_solver_labels": False})
    lunar_ipopt.ITERATIONS = ITERATIONS
    run = lunar_ipopt.run_ampl(nl, work / "ampl.log")
    return {**run, "per_iteration_s": run["wall_s"] / max(1, run["iterations"])}


def _compiled(cfg, sol) -> dict:
    """The compiled path on the same mesh, from the same point, with the same options."""
    from formulations import lunar_casadi as lc
    from formulations import lunar_transfer as lt
    from sizing import ipopt_inprocess
    from sizing.studies import lunar

    t0 = time.perf_counter()
    nlp = lc.TransferNLP(cfg, lt.mesh_of(sol))
    solver = ipopt_inprocess.Solver(nlp, {**lunar.IPOPT_OPTIONS, "tol": 1e-8, "max_iter": ITERATIONS})
    setup = time.perf_counter() - t0
    res = solver(nlp.pack(sol), nlp.lbx, nlp.ubx, nlp.lbg, nlp.ubg)
    return {
        "stack": "IPOPT 3.14 in-process (CasADi), MUMPS (QAMD), assembled CasADi derivatives",
        "wall_s": res.wall_s,
        "setup_s": setup,
        "iterations": res.iterations,
        "objective": res.extra["f"],
        "per_iteration_s": res.wall_s / max(1, res.iterations),
    }


def iterations() -> list[dict]:
    rows = []
    for mesh in ("coarse", "parent"):
        cfg, sol = _stored(mesh)
        with tempfile.TemporaryDirectory() as tmp:
            ampl = _ampl(cfg, sol, Path(tmp))
        fast = _compiled(cfg, sol)
        n = len(sol["phase"])
        print(f"{n} segments: AMPL {ampl['per_iteration_s']:.3f} s/iteration, compiled {fast['per_iteration_s']:.3f}")
        rows.append(
            {
                "name": f"lunar NLP, {n} segments: s per IPOPT iteration, compiled path against ASL",
                "ours_s": fast["per_iteration_s"],
                "peer": "Pyomo NL + IPOPT 3.11 AMPL executable (ASL), the same mesh, point and options",
                "peer_s": ampl["per_iteration_s"],
                "ratio": ampl["per_iteration_s"] / fast["per_iteration_s"],
                "target": "reported (issue: time per iteration beside today's path)",
                "met": True,
                "note": f"{ITERATIONS} iterations each (wall); AMPL {ampl['iterations']} iterations "
                f"{ampl['wall_s']:.1f} s; compiled {fast['iterations']} iterations {fast['wall_s']:.1f} s "
                f"plus {fast['setup_s']:.1f} s to build",
                "runs": [ampl, fast],
            }
        )
    return rows


def _edited(tmp: Path, file: str, pattern: str, repl: str) -> Path:
    data = tmp / "data"
    shutil.copytree(ROOT / "data", data)
    path = data / file
    text = path.read_text()
    new, n = re.subn(pattern, repl, text, count=1, flags=re.M)
    if n != 1:
        raise SystemExit(f"edit {pattern!r} not found in {file}")
    path.write_text(new)
    return data


def edits(saved=lambda row: None, only=()) -> list[dict]:
    from sizing.catalog import load_catalog
    from sizing.scenario import load_scenarios
    from sizing.studies import lunar

    rows = []
    for label, name, file, pattern, repl in EDITS:
        if only and label not in only:
            continue
        with tempfile.TemporaryDirectory() as tmp:
            data = _edited(Path(tmp), file, pattern, repl)
            cat = load_catalog(data)
            (scn,) = load_scenarios(cat.root, cat, [name])
            t0 = time.perf_counter()
            res = lunar.solve(
                scn,
                cat,
                progress=lambda s, t0=t0: print(f"[{label} {time.perf_counter() - t0:6.1f} s] {s}", flush=True),
            )
            wall = time.perf_counter() - t0
        s = res.summary
        verified = res.status == "optimal" and bool(s.get("verified"))
        solver = res.sections.get("solver", {})
        passes = solver.get("passes", [])
        print(f"{label}: {res.status} in {wall:.1f} s, m_f/m_0 {s.get('mf_m0')}")
        rows.append(
            {
                "name": f"verified lunar transfer after an edit, from the nearest stored: {label}",
                "ours_s": wall,
                "peer": None,
                "peer_s": None,
                "ratio": None,
                "target": f"<= {TARGET_S:g} s, verified",
                "met": bool(verified and wall <= TARGET_S),
                "note": f"{res.status}{': ' + res.message if res.message else ''}; "
                f"{s.get('start', '')}; m_f/m_0 {s.get('mf_m0', float('nan')):.6f}, "
                f"{s.get('transfer_days', float('nan')):.1f} d; "
                f"{len(passes)} passes, {solver.get('nlp_iterations', 0)} IPOPT iterations, "
                f"{s.get('mesh_segments', 0)} segments; largest jumps "
                f"{s.get('max_position_jump_km', float('nan')):.3g} km, "
                f"{s.get('max_velocity_jump_ms', float('nan')):.3g} m/s; correction "
                f"{s.get('correction_dv_ms', float('nan')):.3g} m/s; split change "
                f"{s.get('mf_m0_change_last_refinement', float('nan')):.2g}; "
                f"verification {solver.get('verify_s', 0):.0f} s",
                "passes": passes,
            }
        )
        saved(rows[-1])
    return rows


OUT = ROOT / "bench" / "lunar-fast.json"


def _save(rows: list[dict]) -> list[dict]:
    """Write ``rows`` over the same-named rows of the last run (a partial run, or one stopped
    part way, keeps the others)."""
    kept = json.loads(OUT.read_text()) if OUT.exists() else []
    names = {x["name"] for x in rows}
    out = [r for r in kept if r["name"] not in names] + rows
    OUT.write_text(json.dumps(out, indent=1))
    return out


def main(argv=()) -> list[dict]:
    rows = []
    if "--edits-only" not in argv:
        rows += iterations()
        _save(rows)
    if "--iterations-only" not in argv:
        only = [a.split("=", 1)[1] for a in argv if a.startswith("--only=")]
        rows += edits(lambda row: _save(rows + [row]), only)
    return _save(rows)


if __name__ == "__main__":
    main(sys.argv[1:])
