"""Analysis: can the DOP853 re-integration of issue 5 land in the 3950-4050 km band?

Solves ``lunar-transfer-3kg`` (default mesh), then along the collocated trajectory takes
every segment's truncation error and state-transition matrix
(:func:`formulations.lunar_transfer.error_budget`): the first-order prediction of the
re-integration's arrival error, how strongly each point of the transfer amplifies an
error (sigma_max of the transition to the arrival), and the segment accuracy the band
would need. Compares the prediction with the actual re-integration.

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
    from sizing.catalog import load_catalog
    from sizing.scenario import load_scenarios
    from sizing.studies import lunar

    cat = load_catalog(ROOT / "data")
    (scn,) = load_scenarios(ROOT / "data", cat, ["lunar-transfer-3kg"])
    t0 = time.perf_counter()
    res = lunar.solve(scn, cat, progress=print)
    print(f"solve: {res.status} in {time.perf_counter() - t0:.0f} s; m_f/m_0 {res.summary.get('mf_m0')}")
    sol, cfg = res.artifacts["solution"], res.artifacts["config"]
    np.savez(ROOT / "bench" / "lunar-solution.npz", **{k: np.asarray(v) for k, v in sol.items()})
    return analyse(sol, cfg, res.summary)


def analyse(sol, cfg, summary: dict) -> dict:
    from formulations import lunar_transfer as lt
    from formulations.core import pbrfbp as P

    out = {}
    for steering in lt.STEERING:
        print(f"steering {steering}:")
        out[steering] = _one(lt, P, sol, cfg, summary, steering)
    (ROOT / "bench" / "lunar-sensitivity.json").write_text(json.dumps(out, indent=1, default=float))
    return out


def _one(lt, P, sol, cfg, summary, steering):
    t1 = time.perf_counter()
    b = lt.error_budget(sol, cfg, steering=steering)
    n = cfg.n_segments
    days = np.asarray(sol["t"][0:2 * n:2]) * P.TU / 86400
    for j in np.linspace(0, n - 1, 9).astype(int):
        print(f"  segment {j:4d} (day {days[j]:6.1f}): error {b['segment_error'][j]:.2e}, "
              f"amplification to arrival {b['sigma_max'][j]:.3e}")
    band_du = cfg.band_m / P.DU
    need = band_du / float(np.sum(b["sigma_max"]))
    out = {"segments": n, "analysis_s": time.perf_counter() - t1,
           "segment_error_max": float(b["segment_error"].max()),
           "segment_error_median": float(np.median(b["segment_error"])),
           "amplification_from_departure": b["sigma_from_start"],
           "amplification_max": float(b["sigma_max"].max()),
           "predicted_arrival_error_km": b["arrival_position_error_DU"] * P.DU / 1e3,
           "predicted_bound_km": b["position_bound_DU"] * P.DU / 1e3,
           "band_half_width_km": cfg.band_m / 1e3, "segment_error_needed": need,
           "reintegration": lt.reintegrate(sol, cfg, steering=steering),
           "mf_m0": summary.get("mf_m0"), "transfer_days": summary.get("transfer_days")}
    print(f"amplification departure -> arrival {b['sigma_from_start']:.3e} (largest along the way "
          f"{out['amplification_max']:.3e}); predicted arrival error {out['predicted_arrival_error_km']:.4g} km "
          f"(bound {out['predicted_bound_km']:.4g} km) against the +/- {cfg.band_m / 1e3:g} km band; "
          f"the band needs segment errors below about {need:.1e} DU (now max {out['segment_error_max']:.1e}, "
          f"median {out['segment_error_median']:.1e}); re-integration: {out['reintegration']}")
    return out


if __name__ == "__main__":
    main()
