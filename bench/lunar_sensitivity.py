"""Analysis: can the DOP853 re-integration of issue 5 ever land in the 3950-4050 km band?

Solves ``lunar-transfer-3kg`` (default mesh), measures the Hermite-Simpson truncation
error of every segment and how much an error at a node grows by the arrival (largest
singular value of the state-to-arrival sensitivity at a few nodes), and prints the
predicted arrival error sum_k sigma(k) e_k (sigma interpolated between sampled nodes in
log space) against the band's half-width, and the per-node accuracy the band would need.

Run: ``.venv/bin/python bench/lunar_sensitivity.py`` (about 10 minutes).
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def main() -> dict:
    from formulations import lunar_transfer as lt
    from formulations.core import pbrfbp as P
    from sizing.catalog import load_catalog
    from sizing.scenario import load_scenarios
    from sizing.studies import lunar

    cat = load_catalog(ROOT / "data")
    (scn,) = load_scenarios(ROOT / "data", cat, ["lunar-transfer-3kg"])
    t0 = time.perf_counter()
    res = lunar.solve(scn, cat, progress=print)
    print(f"solve: {res.status} in {time.perf_counter() - t0:.0f} s; {res.summary.get('mf_m0')}")
    sol, cfg = res.artifacts["solution"], res.artifacts["config"]
    e = lt.segment_errors(sol, cfg)
    n = cfg.n_segments
    nodes = sorted({int(k) for k in np.linspace(0, n - 1, 9)})
    sens = lt.arrival_sensitivity(sol, cfg, nodes)
    for s in sens:
        print(f"  node {s['node']:5d} (day {s['t_days']:6.1f}): sigma_max {s['sigma_max']:.3e}")
    sig = np.exp(np.interp(np.arange(n), [s["node"] for s in sens], np.log([s["sigma_max"] for s in sens])))
    predicted_du = float(np.sum(sig * e))
    band_du = cfg.band_m / P.DU
    need = band_du / float(np.sum(sig))
    out = {"segments": n, "segment_error_max": float(e.max()), "segment_error_median": float(np.median(e)),
           "sensitivity": sens, "predicted_arrival_error_DU": predicted_du,
           "predicted_arrival_error_km": predicted_du * P.DU / 1e3, "band_half_width_km": cfg.band_m / 1e3,
           "segment_error_needed": need, "reintegration": res.summary.get("reintegrated_r_final_km"),
           "mf_m0": res.summary.get("mf_m0")}
    print(f"predicted arrival error {out['predicted_arrival_error_km']:.3g} km (band +/- {cfg.band_m / 1e3:g} km); "
          f"segment errors max {e.max():.2e}, median {np.median(e):.2e} DU/TU; the band needs every segment "
          f"below about {need:.1e}")
    (ROOT / "bench" / "lunar-sensitivity.json").write_text(json.dumps(out, indent=1))
    return out


if __name__ == "__main__":
    main()
