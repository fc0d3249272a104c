"""Benchmark: the default report (`sizing report`) in a fresh process: wall time per study
and in total (issue 7 target: at most 10 minutes on this 2-core machine) and the peak
resident memory of the run, solver processes included (issue 8).

Run: ``.venv/bin/python bench/report.py`` (or ``make bench``).
"""

from __future__ import annotations

import json
import re
import resource
import subprocess
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TARGET_S = 600.0


def main() -> list[dict]:
    with tempfile.TemporaryDirectory() as out:
        t0 = time.perf_counter()
        proc = subprocess.run([str(ROOT / ".venv" / "bin" / "sizing"), "report", "--out", out,
                               "--catalog", str(ROOT / "data")], capture_output=True, text=True, cwd=ROOT)
        wall = time.perf_counter() - t0
    # ru_maxrss of the children: the largest peak of any process waited for (the report and,
    # through it, every IPOPT run), in KiB on Linux
    peak_mb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
    studies = re.findall(r"^\[\d+/\d+\] (\S+): (\w+) in ([\d.]+) s", proc.stderr, re.M)
    other = re.findall(r"^(battery-size trade): (\d+) solves in ([\d.]+) s", proc.stderr, re.M)
    print(f"default report: exit {proc.returncode}, {wall:.0f} s (target {TARGET_S:.0f} s), peak RSS {peak_mb:.0f} MB")
    for name, status, secs in studies:
        print(f"  {name:34s} {status:10s} {float(secs):7.1f} s")
    for name, n, secs in other:
        print(f"  {name:34s} {n} solves  {float(secs):7.1f} s")
    slowest = sorted(studies, key=lambda s: -float(s[2]))[:3]
    note = "slowest: " + ", ".join(f"{n} {float(s):.0f} s" for n, _, s in slowest)
    return [{"name": "default report wall time", "ours_s": wall, "peer": None, "peer_s": None, "ratio": None,
             "target": f"<= {TARGET_S:.0f} s", "met": proc.returncode == 0 and wall <= TARGET_S, "note": note},
            {"name": "default report peak RSS (MB)", "ours_s": None, "peer": None, "peer_s": None,
             "ratio": None, "target": "reported", "met": proc.returncode == 0,
             "note": f"{peak_mb:.0f} MB, largest of the report process and its solver subprocesses"}]


if __name__ == "__main__":
    (ROOT / "bench" / "report.json").write_text(json.dumps(main(), indent=1))
