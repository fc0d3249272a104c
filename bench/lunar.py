"""Benchmark: a verified minimum-fuel lunar transfer (seed 002 Sec 3), 3 kg, from the built-in guess.

Target (issue 17): the study of ``lunar-transfer-3kg`` (scan, capture guess, the multi-phase
collocation refined until every segment meets the verification rule, the every-segment
split and the DOP853 verification) in at most 300 s on this 2-core machine. Prints
iterations and time per mesh pass and writes ``bench/lunar.json``.

Run: ``.venv/bin/python bench/lunar.py`` (or ``make bench``).
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

TARGET_S = 300.0


def main(name: str = "lunar-transfer-3kg") -> list[dict]:
    from sizing.catalog import load_catalog
    from sizing.scenario import load_scenarios
    from sizing.studies import lunar

    cat = load_catalog(ROOT / "data")
    (scn,) = load_scenarios(ROOT / "data", cat, [name])
    t0 = time.perf_counter()
    res = lunar.solve(scn, cat, progress=lambda s: print(f"[{time.perf_counter() - t0:7.1f} s] {s}", flush=True))
    wall = time.perf_counter() - t0
    s = res.summary
    passes = res.sections.get("solver", {}).get("passes", [])
    print(
        f"\n{'pass':>4} {'segments':>8} {'status':>8} {'iter':>6} {'IPOPT s':>8} {'m_f/m_0':>9} "
        f"{'max km':>8} {'max m/s':>8} {'corr m/s':>9}"
    )
    for p in passes:
        print(
            f"{p['pass']:>4} {p['segments']:>8} {p['status']:>8} {p['iterations']:>6} {p['wall_s']:>8.1f} "
            f"{p['mf_m0']:>9.6f} {p['max_position_jump_km']:>8.3g} {p['max_velocity_jump_ms']:>8.3g} "
            f"{p['correction_dv_ms']:>9.3g}"
        )
    met = res.status == "optimal" and wall <= TARGET_S
    print(
        f"\n{name}: {res.status} {res.message} in {wall:.0f} s against {TARGET_S:.0f} s: {'met' if met else 'MISSED'}"
    )
    row = {
        "name": f"verified lunar transfer ({name})",
        "ours_s": wall,
        "peer": None,
        "peer_s": None,
        "ratio": None,
        "target": f"<= {TARGET_S:.0f} s, verified",
        "met": met,
        "note": (
            f"{res.status}; {s.get('mesh_segments')} segments after {s.get('mesh_passes')} passes, "
            f"{s.get('nlp_iterations')} IPOPT iterations; m_f/m_0 {s.get('mf_m0')}; largest jumps "
            f"{s.get('max_position_jump_km')} km, {s.get('max_velocity_jump_ms')} m/s; correction "
            f"{s.get('correction_dv_ms')} m/s"
        ),
        "passes": passes,
    }
    (ROOT / "bench" / "lunar.json").write_text(json.dumps(row, indent=1, default=str))
    return [row]


if __name__ == "__main__":
    main(*sys.argv[1:2])
