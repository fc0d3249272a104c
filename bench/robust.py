"""Benchmark: the three default sizings sized to P >= 0.9 under their uncertainty files.

Each of ``sizing-3u-default-p90``, ``sizing-3u-sso-p90`` and ``sizing-open-default-p90``
is solved from nothing (no study cache) with its samples flown on two local workers; the
record is the wall time against the ten minutes asked, the probability on the fresh
samples with its standard error against 0.9 and 0.03, and what the design costs beside
its nominal twin. ``--only=NAME`` runs one; the rows replace their namesakes in
bench/results.json.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
DATA = ROOT / "data"
SCENARIOS = ("sizing-3u-default-p90", "sizing-3u-sso-p90", "sizing-open-default-p90")
TARGET_S = 600.0
TARGET_P = 0.9
TARGET_SE = 0.03


def run(name: str) -> dict:
    """One robust sizing from nothing: a row of bench/results.json."""
    from sizing import studies
    from sizing.catalog import load_catalog
    from sizing.scenario import load_scenarios

    cat = load_catalog(DATA)
    (scn,) = load_scenarios(DATA, cat, [name])
    t0 = time.perf_counter()
    res = studies.run(scn, cat, progress=lambda s: print(f"  {s}", flush=True))
    wall = time.perf_counter() - t0
    rb = res.sections.get("robust", {})
    rounds = rb.get("rounds", [])
    if res.status == "optimal":
        d, first = res.sections["design"], rounds[0]
        ok = res.summary["probability"] >= TARGET_P and res.summary["probability_se"] <= TARGET_SE
        note = (
            f"{d['n_storage_units']} x {d['storage']}, {d['propellant']}, {d['form_factor']}, {d['strategy']}: "
            f"P = {res.summary['probability']:.3f} +- {res.summary['probability_se']:.3f} on "
            f"{scn.objective.fresh_samples} fresh samples ({rb['required_count']}/{rb['samples']} in the sized "
            f"ones), {res.summary['propellant_loaded_kg']:.3f} kg loaded (nominal {first['propellant_loaded_kg']:.3f} "
            f"kg with {first['n_storage_units']} cells), extra delta-V margin {res.summary['extra_dv_margin_pct']:.1f} "
            f"%, {res.summary['escape_days']:.1f} d; {len(rounds)} rounds"
        )
    else:
        # no design reaches the target: not met, and the answer says which sample constraint binds
        ok = False
        note = f"{res.status}: {res.message}"
    return {
        "name": f"sizing to P >= {TARGET_P}: {name}",
        "ours_s": wall,
        "peer": None,
        "peer_s": None,
        "ratio": None,
        "target": f"<= {TARGET_S:g} s on two workers; P >= {TARGET_P}, SE <= {TARGET_SE} on fresh samples",
        "met": wall <= TARGET_S and ok,
        "note": note,
    }


def main(argv=()) -> list[dict]:
    only = [a.split("=", 1)[1] for a in argv if a.startswith("--only=")]
    rows = []
    for n in only or SCENARIOS:
        rows.append(run(n))
        print(json.dumps(rows[-1]), flush=True)
        _splice(rows)
    return rows


def _splice(rows: list[dict]) -> None:
    """Write ``rows`` over the same-named rows of bench/results.json (a partial run keeps the others)."""
    path = ROOT / "bench" / "results.json"
    kept = json.loads(path.read_text()) if path.exists() else []
    names = {r["name"] for r in rows}
    path.write_text(json.dumps([r for r in kept if r["name"] not in names] + rows, indent=1) + "\n")


if __name__ == "__main__":
    main(sys.argv[1:])
