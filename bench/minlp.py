"""Benchmark: the sizing MINLP against exhaustive enumeration of the same catalog.

The default sizing MINLP (constant-thrust branch of ``sizing-open-default``:
2 form factors x 2 storage technologies x 31 unit counts x 4 thruster-propellant pairs) solves in at
most 120 s; print the ratio of its time to solving the plain NLP of every combination.
The target for the same pair: at least 5x faster, same optimum. Both are run here,
side by side, ``repeats`` times each (the machines are noisy: the median is reported).

Run: ``.venv/bin/python bench/minlp.py [repeats]`` (or ``make bench``).
"""

from __future__ import annotations

import json
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

TARGET_S = 120.0
TARGET_RATIO = 5.0


def main(repeats: int = 3) -> dict:
    from sizing.catalog import load_catalog
    from sizing.scenario import load_scenarios
    from sizing.studies import design as S

    cat = load_catalog(ROOT / "data")
    (scn,) = load_scenarios(ROOT / "data", cat, ["sizing-open-default"])
    cfg = S.config(scn, cat)
    minlp, enum = [], []
    for _ in range(repeats):
        t0 = time.perf_counter()
        res, d, _ = S.solve_sizing_minlp(cfg, "bench-sizing")  # model build included
        minlp.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        rows = S.enumerate_designs(cfg)
        enum.append(time.perf_counter() - t0)
    best = S.best_enumerated(rows)
    ours, peer = statistics.median(minlp), statistics.median(enum)
    same = abs(d["objective"] - best["objective"]) <= 1e-4 * abs(best["objective"])
    out = {
        "name": "sizing MINLP vs enumeration",
        "ours_s": ours,
        "peer": f"enumeration ({len(rows)} NLPs)",
        "peer_s": peer,
        "ratio": peer / ours,
        "target": f"<= {TARGET_S:g} s and >= {TARGET_RATIO:g}x",
        "met": ours <= TARGET_S and peer / ours >= TARGET_RATIO and same,
        "note": (
            f"OA iterations {res.iterations}; optimum {d['n_storage_units']} x {d['storage']}, "
            f"{d['propellant']}, {d['form_factor']}, {d['escape_days']:.3f} d; enumeration best "
            f"{best['escape_days']:.3f} d (same: {same})"
        ),
    }
    print(
        f"sizing MINLP (MindtPy OA, build included): median {ours:.2f} s of {repeats} "
        f"({', '.join(f'{t:.2f}' for t in minlp)})"
    )
    print(f"enumeration of {len(rows)} plain NLPs:        median {peer:.2f} s ({', '.join(f'{t:.2f}' for t in enum)})")
    print(
        f"ratio enumeration / MINLP: {peer / ours:.1f}x (target >= {TARGET_RATIO:g}x); MINLP "
        f"{'meets' if ours <= TARGET_S else 'misses'} the {TARGET_S:g} s target; {out['note']}"
    )
    (ROOT / "bench" / "minlp.json").write_text(json.dumps(out, indent=1))
    return out


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 3)
