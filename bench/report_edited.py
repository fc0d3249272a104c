"""Benchmark: the report after an edit that every lunar transfer reads (issue 54's third target).

The ECRA row of ``data/thruster_propellants.csv`` at 1100 s instead of 1000 s, in a copy of
``data/``, and ``sizing report`` on it with a fresh output folder (so a fresh study cache):
every transfer and the LPS chain are solved again, each from the nearest stored transfer,
and verified. Target: at most 20 minutes on this 2-core machine, every transfer verified.

Writes ``bench/report-edited.json``; its row goes into ``bench/results.json``.
Run: ``.venv/bin/python bench/report_edited.py``.
"""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TARGET_S = 1200.0
OUT = ROOT / "bench" / "report-edited.json"
EDIT = ("thruster_propellants.csv", r"^(ECRA ONERA,Xe,)1000,", r"\g<1>1100,")


def main() -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        data = Path(tmp) / "data"
        shutil.copytree(ROOT / "data", data)
        path = data / EDIT[0]
        text, n = re.subn(EDIT[1], EDIT[2], path.read_text(), count=1, flags=re.M)
        if n != 1:
            raise SystemExit(f"the ECRA row was not found in {path}")
        path.write_text(text)
        out = Path(tmp) / "report"
        cmd = [str(ROOT / ".venv" / "bin" / "sizing"), "report", "--catalog", str(data), "--out", str(out)]
        t0 = time.perf_counter()
        lines = []
        with subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True) as proc:
            for line in proc.stderr:  # the report's progress, shown as it comes
                lines.append(line)
                print(f"[{time.perf_counter() - t0:7.1f} s] {line}", end="", flush=True)
        wall = time.perf_counter() - t0
        done = re.findall(r"^\[\d+/\d+ done\] (.+?): (.*)$", "".join(lines), flags=re.M)
        # the dated folder the run wrote (latest/ moves only when no study failed)
        dated = sorted(p for p in out.glob("2*") if p.is_dir())
        results = json.loads((dated[-1] / "results.json").read_text())["results"] if dated else []
    transfers = {
        r["scenario"]: r for r in results if r["scenario"].startswith("lunar-transfer") or r["scenario"] == "lps-chain"
    }
    lunar = {k: v for k, v in transfers.items() if k.startswith("lunar-transfer")}
    verified = bool(lunar) and all(r["status"] == "optimal" and r["summary"].get("verified") for r in lunar.values())
    figures = "; ".join(
        f"{k} {r['status']}, m_f/m_0 {r['summary'].get('mf_m0', float('nan')):.6f}" for k, r in sorted(lunar.items())
    )
    row = {
        "name": "sizing report after the ECRA Isp edit (1000 -> 1100 s): every transfer and the LPS chain solved again",
        "ours_s": wall,
        "peer": "the same edit through the previous sitting's fast path (2123 s; before it, back to the guess)",
        "peer_s": 2123.0,
        "ratio": 2123.0 / wall,
        "target": f"<= {TARGET_S:g} s, every transfer verified",
        "met": bool(proc.returncode == 0 and verified and wall <= TARGET_S),
        "note": f"exit {proc.returncode}; {figures}; studies: "
        + "; ".join(f"{name}: {what}" for name, what in done if "lunar" in name or "lps-chain" in name),
    }
    OUT.write_text(json.dumps(row, indent=1))
    print(json.dumps(row, indent=1))
    return row


if __name__ == "__main__":
    main()
    sys.exit(0)
