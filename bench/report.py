"""Benchmark: the default report (`sizing report`) in a fresh process: wall time per study
and in total (target: at most 10 minutes on this 2-core machine) and the peak
resident memory of the run, solver processes included, with the peak of the
report process itself per study (sampled every 0.2 s while that study runs), so that the
study that sets the peak is named.

Run: ``.venv/bin/python bench/report.py`` (or ``make bench``).
"""

from __future__ import annotations

import json
import re
import subprocess
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TARGET_S = 600.0


def _run_sampled(cmd: list[str]) -> tuple[int, str, dict[str, float]]:
    """Run ``cmd``; return (exit code, stderr, peak RSS in MB of the process and its children
    at one instant, per set of studies in flight (named by the ``[k/n] NAME (kind) ...`` and
    ``[k/n done] NAME:`` progress lines)."""
    import threading

    import psutil

    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, cwd=ROOT)
    lines: list[str] = []
    running: list[str] = []  # the studies in flight (the report solves two at once)
    phase = ["(start-up)"]

    def read():
        for line in proc.stderr:
            lines.append(line)
            started = re.match(r"^\[\d+/\d+\] (.+?) \(([\w. ]+)\) \.\.\.$", line)
            ended = re.match(r"^\[\d+/\d+ done\] (.+?): ", line)
            if started:
                running.append(started.group(1))
            elif ended and ended.group(1) in running:
                running.remove(ended.group(1))
            elif line.startswith("reconciling baselines"):
                phase[0] = "(baselines, tables, figures, writing)"

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    peaks: dict[str, float] = {}
    ps = psutil.Process(proc.pid)
    while proc.poll() is None:
        try:
            rss = ps.memory_info().rss + sum(c.memory_info().rss for c in ps.children(recursive=True))
        except psutil.Error:
            rss = 0
        key = " + ".join(running) if running else phase[0]
        peaks[key] = max(peaks.get(key, 0.0), rss / 2**20)
        time.sleep(0.2)
    reader.join(10)
    return proc.returncode, "".join(lines), peaks


def main() -> list[dict]:
    with tempfile.TemporaryDirectory() as out:
        t0 = time.perf_counter()
        code, stderr, peaks = _run_sampled(
            [str(ROOT / ".venv" / "bin" / "sizing"), "report", "--out", out, "--catalog", str(ROOT / "data")]
        )
        wall = time.perf_counter() - t0
    proc = subprocess.CompletedProcess([], code, "", stderr)
    # The sampled sum of the report process and its live solver subprocesses. Not
    # RUSAGE_CHILDREN's ru_maxrss: in `make bench` that is the largest peak of any child this
    # benchmark process ever waited for (the SLSQP child's dense Jacobians, sweep workers),
    # which measured 2.6 GB where the report itself never passed 0.6 GB.
    peak_mb = max(peaks.values()) if peaks else float("nan")
    # the report's progress lines (sizing.report.run.solve_studies): "NAME: STATUS, solved in X s"
    studies = re.findall(r"^\[\d+/\d+ done\] (\S+): (\w+), solved in ([\d.]+) s", proc.stderr, re.M)
    other = re.findall(
        r"^\[\d+/\d+ done\] (battery-size trade, .+?): (\d+) solves, solved in ([\d.]+) s", proc.stderr, re.M
    )
    print(f"default report: exit {proc.returncode}, {wall:.0f} s (target {TARGET_S:.0f} s), peak RSS {peak_mb:.0f} MB")
    for name, status, secs in studies:
        print(f"  {name:34s} {status:10s} {float(secs):7.1f} s")
    for name, n, secs in other:
        print(f"  {name:34s} {n} solves  {float(secs):7.1f} s")
    heaviest = sorted(peaks.items(), key=lambda kv: -kv[1])[:4]
    print("  sampled peak RSS (report process, its workers and solvers) while these studies ran:")
    for name, mb in heaviest:
        print(f"    {name:60s} {mb:7.0f} MB")
    slowest = sorted(studies, key=lambda s: -float(s[2]))[:3]
    note = "slowest: " + ", ".join(f"{n} {float(s):.0f} s" for n, _, s in slowest)
    return [
        {
            "name": "default report wall time",
            "ours_s": wall,
            "peer": None,
            "peer_s": None,
            "ratio": None,
            "target": f"<= {TARGET_S:.0f} s",
            "met": proc.returncode == 0 and wall <= TARGET_S,
            "note": note,
        },
        {
            "name": "default report peak RSS (MB)",
            "ours_s": None,
            "peer": None,
            "peer_s": None,
            "ratio": None,
            "target": "reported",
            "met": proc.returncode == 0,
            "note": (
                f"{peak_mb:.0f} MB, the report process, its two workers and their solver subprocesses "
                "together, sampled every 0.2 s; peak while these studies ran: "
                + ", ".join(f"{n} {mb:.0f} MB" for n, mb in heaviest)
            ),
        },
    ]


if __name__ == "__main__":
    (ROOT / "bench" / "report.json").write_text(json.dumps(main(), indent=1))
