"""The input-contract fuzz test at length: ``python bench/fuzz.py [CASES] [SEED]``
(default 5000 cases). The suite runs 300 of the same generator (tests/test_fuzz.py); this
run prints every case that breaks the contract (exit 0 or 2, no traceback, an exit 2 that
names the file) and the count of refused and accepted cases. Exit 1 when any breaks.

``python bench/fuzz.py --magnitudes`` solves every magnitude case of the escape studies
(each numeric key at and beyond its edges; the suite runs a sample) and of the LPS
constellation through ``sizing solve``: exit 0, 1 or 2, no traceback, a consistent status."""

from __future__ import annotations

import collections
import random
import shutil
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def main(cases: int = 5000, seed: int = 1) -> int:
    from tests.fuzzing import contract_breaks, make_case, run_case

    rng = random.Random(seed)
    tmp = Path(tempfile.mkdtemp(prefix="sizing-fuzz-"))
    codes: collections.Counter = collections.Counter()
    broken = 0
    t0 = time.perf_counter()
    try:
        for i in range(cases):
            folder = tmp / f"case{i}"
            case = make_case(rng, i, ROOT / "data", folder)
            try:
                code, out, err = run_case(folder)
                why = contract_breaks(case, code, out, err)
            except BaseException as exc:
                code, why = -1, f"{type(exc).__name__}: {exc}"
            codes[code] += 1
            if why:
                broken += 1
                print(f"case {i}: {case.file} ({case.fault}): {why}")
            shutil.rmtree(folder)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    print(
        f"{cases} cases in {time.perf_counter() - t0:.0f} s: {codes[2]} refused (exit 2), {codes[0]} accepted, "
        f"{broken} break the contract"
    )
    return 1 if broken else 0


def magnitudes() -> int:
    from tests.fuzzing import cheap_magnitudes, magnitude_breaks

    cases = [c for per_scenario in cheap_magnitudes() for c in per_scenario]
    t0 = time.perf_counter()
    broken, outcomes = magnitude_breaks(str(ROOT / "data"), tuple(cases))
    for line in broken:
        print(line)
    codes = collections.Counter(code for code, _ in outcomes)
    print(
        f"{len(cases)} magnitude cases in {time.perf_counter() - t0:.0f} s: {codes[2]} refused (exit 2), "
        f"{codes[0]} answered, {codes[1]} errors (exit 1), {len(broken)} break the contract"
    )
    return 1 if broken else 0


if __name__ == "__main__":
    if sys.argv[1:2] == ["--magnitudes"]:
        sys.exit(magnitudes())
    sys.exit(main(*(int(a) for a in sys.argv[1:3])))
