"""Benchmark: the LPS chain from a cold store, with its time per transfer (issue 53).

``lps-chain`` solved in a copy of the catalog whose stored transfers hold none that the chain
derives (``lunar-transfer-6p5kg@...``, planar or spatial): every transfer at the sized mass
and the searched radius, and the spatial transfer into the first plane, is solved from the
nearest stored transfer and verified. Reports the chain's status, its design and, per
transfer, the time, m_f/m_0 and how it started.

Writes ``bench/lps-cold.json``. Run: ``.venv/bin/python bench/lps_cold.py [--keep=DIR]``
(``--keep``: the catalog copy is kept there, with the verified transfers it solved stored
in it, instead of a temporary folder).
"""

from __future__ import annotations

import json
import shutil
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

OUT = ROOT / "bench" / "lps-cold.json"
CHAIN = "lps-chain"
DERIVED = "lunar-transfer-6p5kg@"


def cold_catalog(dest: Path) -> Path:
    """A copy of ``data/`` without the chain's derived transfers, planar or spatial."""
    shutil.copytree(ROOT / "data", dest, dirs_exist_ok=True)
    for p in list((dest / "transfers").rglob(f"{DERIVED}*.npz")):
        p.unlink()
    return dest


def run(keep: str | None = None) -> list[dict]:
    from sizing.catalog import load_catalog
    from sizing.scenario import load_scenarios
    from sizing.studies import lps, lunar
    from sizing.studies.lunar import spatial

    work = Path(keep) if keep else Path(tempfile.mkdtemp(prefix="lps-chain-cold-"))
    cat = load_catalog(cold_catalog(work / "data"))
    (scn,) = load_scenarios(cat.root, cat, [CHAIN])
    times: list[dict] = []

    def timed(kind, fn, name_of):
        def wrapper(*args, **kw):
            t = time.perf_counter()
            out = fn(*args, **kw)
            times.append({"transfer": name_of(*args), "kind": kind, "wall_s": time.perf_counter() - t, "out": out})
            return out

        return wrapper

    # instrumentation only: the real solvers run, each call timed (the chain imports them late)
    lunar.solve = timed("planar", lunar.solve, lambda s, *a: s.name)
    spatial.into_plane = timed("spatial", spatial.into_plane, lambda cfg, root, i, raan: f"{i:.4f} rad, {raan:g} rad")
    t0 = time.perf_counter()
    res = lps.solve(scn, cat, progress=lambda s: print(f"[{time.perf_counter() - t0:7.1f} s] {s}", flush=True))
    wall = time.perf_counter() - t0
    if keep:  # the verified transfers it solved, kept in the copy (as `sizing solve --store-transfer`)
        from sizing.cli import _store_transfers

        _store_transfers(res, cat.root)
    per = []
    for t in times:
        out = t.pop("out")
        if t["kind"] == "planar":
            t.update(status=out.status, mf_m0=out.summary.get("mf_m0"), message=out.message)
        else:
            t.update(status=out["status"], mf_m0=(out.get("spatial") or {}).get("mf_m0"), message=out.get("message"))
        per.append(t)
    s = res.summary
    verified = res.status == "optimal" and all(t["status"] in ("optimal", "feasible", "ok") for t in per)
    row = {
        "name": "LPS chain from a cold store (every derived transfer solved and verified)",
        "ours_s": wall,
        "peer": None,
        "peer_s": None,
        "ratio": None,
        "target": "reported (issue 53: from a cold store, its time per transfer)",
        "met": bool(verified and s.get("chain_converged")),
        "note": (
            (
                f"{res.status}: {s.get('walker')} at {s.get('radius_km')} km, {s.get('arrival')} arrival, "
                f"m0 {s.get('sized_m0_kg')} kg, {s.get('sized_launches')} launches, "
                f"lifetime {s.get('lifetime_years', 0):.1f} yr; "
                if res.status == "optimal"
                else f"{res.status}: {res.message}; "
            )
            + "; ".join(f"{t['kind']} {t['transfer']}: {t['status']} in {t['wall_s']:.0f} s" for t in per)
        ),
        "transfers": per,
    }
    print(json.dumps(row, indent=1, default=str))
    return [row]


def main(argv=()) -> list[dict]:
    keep = next((a.split("=", 1)[1] for a in argv if a.startswith("--keep=")), None)
    rows = run(keep)
    OUT.write_text(json.dumps(rows, indent=1, default=str))
    return rows


if __name__ == "__main__":
    main(sys.argv[1:])
