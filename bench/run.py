"""All benchmarks in one run: prints one table, writes bench/results.json
(a list of {name, ours_s, peer, peer_s, ratio, target, met, note}).

Run: ``make bench`` (installs the bench extra: CasADi and Dask).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "bench"))
sys.path.insert(0, str(ROOT))


def main() -> list[dict]:
    import lps_cold
    import lunar
    import lunar_fast
    import lunar_ipopt
    import lunar_spatial
    import minlp
    import perigee
    import report
    import robust
    import sweeps

    rows = []
    perigee.main()
    rows += perigee.peers()
    rows.append(minlp.main())
    rows += sweeps.main()
    rows += lunar.main()
    rows.append(lunar.compiled_from_guess())
    rows += lunar_ipopt.main()
    rows += lunar_fast.main()
    rows += lunar_spatial.main()
    rows += lps_cold.main()
    rows += report.main()
    rows += robust.main()
    (ROOT / "bench" / "results.json").write_text(json.dumps(rows, indent=1))
    print()
    print(f"{'comparison':44s} {'ours s':>8s} {'peer s':>8s} {'ratio':>7s}  met  target")
    for r in rows:

        def f(v, w):
            return f"{v:{w}.2f}" if isinstance(v, (int, float)) else " " * (w - 1) + "-"

        print(
            f"{r['name'][:44]:44s} {f(r['ours_s'], 8)} {f(r['peer_s'], 8)} {f(r['ratio'], 7)}  "
            f"{'yes' if r['met'] else 'NO ':3s}  {r['target']}"
        )
    return rows


if __name__ == "__main__":
    main()
