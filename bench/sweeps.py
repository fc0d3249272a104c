"""Benchmark: a 16-point sweep (perigee thrusting, 4 battery sizes x 4 beta angles) run
serially, on a local process pool of 2, and on a Dask LocalCluster of 2 workers, in one
run. Target: at least 1.7x on 2 workers. The rows must be identical.

Run: ``.venv/bin/python bench/sweeps.py`` (or ``make bench``).
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

TARGET = 1.7


def main() -> list[dict]:
    from dask.distributed import LocalCluster

    from sizing.catalog import load_catalog
    from sizing.sweep import load_sweep, run_sweep

    data = ROOT / "data"
    spec = load_sweep(data / "sweeps" / "perigee-battery-beta.toml", load_catalog(data), data)
    runs = {"serial": run_sweep(spec, data, workers=1), "pool": run_sweep(spec, data, workers=2)}
    t0 = time.perf_counter()
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        start = time.perf_counter() - t0
        runs["dask"] = run_sweep(spec, data, scheduler=cluster.scheduler_address)

    def strip(r):
        return [{k: v for k, v in row.items() if k != "wall_s"} for row in r.rows]

    same = strip(runs["serial"]) == strip(runs["pool"]) == strip(runs["dask"])
    busy = sum(r["wall_s"] for r in runs["serial"].rows)
    out = []
    for key, label in (("pool", "process pool (2)"), ("dask", "Dask LocalCluster (2 workers)")):
        ratio = runs["serial"].wall_s / runs[key].wall_s
        note = (
            f"{len(spec.points())} points, serial {runs['serial'].wall_s:.1f} s (sum of point times "
            f"{busy:.1f} s); rows identical across executors: {same}"
        )
        if key == "dask":
            note += f"; cluster start {start:.1f} s, not counted"
        out.append(
            {
                "name": f"16-point sweep: serial vs {label}",
                "ours_s": runs[key].wall_s,
                "peer": "serial",
                "peer_s": runs["serial"].wall_s,
                "ratio": ratio,
                "target": f">= {TARGET}x on 2 workers",
                "met": ratio >= TARGET and same,
                "note": note,
            }
        )
        print(
            f"{label}: {runs[key].wall_s:.1f} s vs serial {runs['serial'].wall_s:.1f} s: {ratio:.2f}x "
            f"(target {TARGET}x); identical rows: {same}"
        )
    return out


if __name__ == "__main__":
    (ROOT / "bench" / "sweeps.json").write_text(json.dumps(main(), indent=1))
