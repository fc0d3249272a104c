"""``sizing report``: solve the scenarios, reconcile the baselines, write the report.

The report is written to a temporary folder inside the output folder and renamed into
place, so a crash never leaves half a report. The run writes a dated folder
(``reports/YYYYmmdd-HHMMSS/``) every time; ``reports/latest/`` is replaced only when
no study failed, so a failed run never overwrites the last good report.
"""

from __future__ import annotations

import hashlib
import json
import os
import platform
import shutil
import sys
import tempfile
import time
from dataclasses import dataclass, field
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Callable

import numpy as np

from formulations.core import constants as K
from formulations.core.propulsion import thruster_efficiency
from sizing import studies
from sizing.baselines import Record, counts, reconcile
from sizing.catalog import SCHEMAS, Catalog, assumptions, load_catalog
from sizing.report import figures
from sizing.report.document import Document
from sizing.results import StudyResult
from sizing.scenario import Scenario, load_scenarios


@dataclass
class ReportOutcome:
    folder: Path
    latest: Path | None
    results: list[StudyResult]
    records: list[Record]
    failed: list[StudyResult] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return not self.failed


def _versions() -> dict[str, str]:
    out = {"python": sys.version.split()[0], "platform": platform.platform()}
    for pkg in ("cubesat-ep-sizing", "pyomo", "numpy", "scipy", "highspy", "matplotlib", "astropy"):
        try:
            out[pkg] = version(pkg)
        except PackageNotFoundError:
            out[pkg] = "not installed"
    return out


def _solver_versions() -> dict[str, str]:
    from sizing import solvers

    try:
        ip = solvers.ipopt_info()
        hi = solvers.highs_info()
        return {"ipopt": f"{ip.version} ({ip.linear_solver}) {ip.path}", "highs": hi.version}
    except Exception as exc:  # the report still records what it could not find
        return {"error": str(exc)}


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _write_inputs(folder: Path, catalog_dir: Path, scenarios: list[Scenario]) -> list[dict]:
    inputs = folder / "inputs"
    (inputs / "scenarios").mkdir(parents=True, exist_ok=True)
    rows = []
    for schema in SCHEMAS:
        src = catalog_dir / schema.filename
        shutil.copy2(src, inputs / schema.filename)
        rows.append({"file": schema.filename, "sha256": _sha256(src)})
    for s in scenarios:
        shutil.copy2(s.path, inputs / "scenarios" / s.path.name)
        rows.append({"file": f"scenarios/{s.path.name}", "sha256": _sha256(s.path)})
    return rows


# --------------------------------------------------------------------------- sections


def _summary_rows(results: list[StudyResult]) -> list[dict]:
    rows = []
    for r in results:
        s = r.summary
        rows.append({
            "scenario": r.scenario, "kind": r.kind, "status": r.status,
            "escape_days": s.get("escape_days"), "orbits": s.get("orbits"),
            "propellant_kg": s.get("propellant_kg"), "m0_kg": s.get("m0_kg"),
            "mf_kg": s.get("mf_kg"), "wall_s": round(r.wall_s, 3), "reason": r.message,
        })
    return rows


def _table1(cat: Catalog) -> list[dict]:
    rows = [{"component": c.name, "mass_kg": c.mass_kg, "volume_U": c.volume_U,
             "power_max_W": c.power_max_W, "source": c.source} for c in cat.vehicle("cat-3u")]
    rows.append({"component": "Total (sum of rows, model)", "mass_kg": sum(r["mass_kg"] for r in rows),
                 "volume_U": sum(r["volume_U"] or 0 for r in rows), "power_max_W": None,
                 "source": "computed; the paper prints 3.03 kg, 1.49 U (see reconciliation)"})
    ff = cat.form_factors["3U"]
    rows.append({"component": "Maximum allowable (3U, waiver)", "mass_kg": ff.mass_max_waiver_kg,
                 "volume_U": ff.volume_usable_U, "power_max_W": None, "source": ff.source})
    return rows


def _table3(results: list[StudyResult]) -> list[dict]:
    rows = []
    for r in results:
        if r.kind == "escape" and r.summary.get("strategy") == "constant":
            s = r.summary
            rows.append({"scenario": r.scenario, "power_W": s["power_W"], "propellant_kg": s["propellant_kg"],
                         "orbits": s["orbits"], "days": s["escape_days"], "status": r.status})
    return rows


def _table2(cat: Catalog) -> list[dict]:
    rows = []
    for t in cat.thrusters.values():
        eta = None
        if t.thrust_nom_N is not None:
            eta = float(thruster_efficiency(t.thrust_nom_N, t.mdot_nom_kg_s, t.power_nom_W)) * 100
        rows.append({"thruster": t.name, "isp_s": t.isp_s, "ttpr_mN_kW": t.ttpr_mN_kW, "power_W": t.power_nom_W,
                     "thrust_mN": None if t.thrust_nom_N is None else t.thrust_nom_N * 1e3,
                     "mdot_mg_s": t.mdot_nom_kg_s * 1e6, "eta_printed_pct": t.efficiency_pct,
                     "eta_eq1_pct": eta})
    return rows


def _table4(cat: Catalog) -> list[dict]:
    rows = [{"item": c.name, "mass_g": c.mass_kg * 1e3, "cost_kusd": c.cost_kusd} for c in cat.vehicle("lps-3u")]
    rows.append({"item": "Total", "mass_g": sum(r["mass_g"] for r in rows),
                 "cost_kusd": sum(r["cost_kusd"] or 0 for r in rows)})
    return rows


def _table5(cat: Catalog) -> list[dict]:
    return [{"platform": v.name, "provider": v.provider, "leo_capacity_kg": v.leo_capacity_kg,
             "price_kusd_per_kg": v.price_kusd_per_kg} for v in cat.launch_vehicles.values()]


def assemble(cat: Catalog, scenarios: list[Scenario], results: list[StudyResult],
             records: list[Record], manifest: dict) -> Document:
    doc = Document("Design-sizing report: small spacecraft with electric propulsion")
    c = counts(records)
    failed = [r for r in results if r.status == "error"]
    doc.text(f"Generated {manifest['generated']} from catalog `{manifest['catalog']}` "
             f"({len(scenarios)} scenarios). Baselines: **{c['reproduced']} reproduced, "
             f"{c['explained']} explained, {c['open']} open**."
             + (f" **{len(failed)} studies failed.**" if failed else ""))

    doc.heading("Studies")
    doc.table("studies", "Scenario results", _summary_rows(results),
              note="status: optimal = solved; infeasible = the design breaks a constraint (reason names "
                   "it and by how much); error = the study could not be solved.")
    for r in results:
        if r.schedule:
            doc.table(f"schedule-{r.scenario}", f"Per-orbit schedule: {r.scenario}",
                      [dict(zip(r.schedule, vals)) for vals in zip(*r.schedule.values())][:: max(
                          1, len(r.schedule["orbit"]) // 40)],
                      note="Every orbit is in the CSV; the table shows a sample.")

    doc.heading("Seed 000: Earth escape")
    doc.table("seed000-table1", "Table 1: mass and volume of the 3U CAT vehicle (from components.csv)",
              _table1(cat))
    t3 = _table3(results)
    if t3:
        doc.table("seed000-table3", "Table 3: constant thrusting (model)", t3,
                  note="Paper: 10 W 1322 orbits 269 d; 20 W 681 orbits 134 d; 25 W 545 orbits 108 d; 2.5 kg.")
    perf = cat.performance("CAT", "I2")
    r0 = K.R_EARTH + 500e3
    doc.figure("fig7a-dv-vs-propellant", "Fig. 7a analogue: delta-V vs propellant mass",
               figures.delta_v_vs_propellant(perf.isp_s, dv_escape=np.sqrt(K.MU_EARTH / r0) - np.sqrt(K.MU_EARTH / K.R_SOI)))
    pts = [(r["scenario"], r["power_W"], r["days"]) for r in t3]
    doc.figure("fig7b-escape-time-vs-power", "Fig. 7b analogue: escape time vs power",
               figures.escape_time_vs_power(r0, 5.0, perf.delta_kg_per_J, perf.isp_s, pts))
    doc.figure("fig8-eclipse-vs-altitude", "Fig. 8 analogue: worst-case (beta 0) eclipses vs altitude",
               figures.eclipse_vs_altitude(0.0))
    esc = [r for r in results if r.kind == "escape" and r.schedule]
    if esc:
        doc.figure("escape-histories", "Escape trajectories: altitude and mass vs time",
                   figures.schedule_history(esc))

    doc.heading("Seed 002: Lunar Positioning System")
    doc.table("seed002-table2", "Table 2: thruster performance, efficiency by Eq. 1", _table2(cat))
    doc.table("seed002-table4", "Table 4: LPS CubeSat mass and hardware cost", _table4(cat))
    doc.table("seed002-table5", "Table 5: very small launch vehicles", _table5(cat))

    doc.heading("Baseline reconciliation")
    doc.text(f"**{c['reproduced']} reproduced, {c['explained']} explained, {c['open']} open** of {len(records)}. "
             "Reproduced: within 2 % (closed form) or 10 % (simulated/optimized); explained: the note gives "
             "the computed reason; open: not modelled yet or unexplained.")
    doc.table("baselines", "Paper baselines against the model",
              [r.to_json() for r in records], columns=["id", "paper", "model", "unit", "rel_dev", "status", "note"])

    doc.heading("Assumptions")
    doc.table("assumptions", "Catalog rows that rest on an assumption", assumptions(cat))

    doc.heading("Inputs")
    doc.table("inputs", "Input files and their SHA-256", manifest["inputs"])
    doc.table("versions", "Package and solver versions",
              [{"component": k, "version": v} for k, v in {**manifest["versions"], **manifest["solvers"]}.items()])
    return doc


# --------------------------------------------------------------------------- run


def build_report(out_dir: str | Path = "reports", catalog_dir: str | Path = "data",
                 names: list[str] | None = None,
                 progress: Callable[[str], None] = lambda s: print(s, file=sys.stderr, flush=True)
                 ) -> ReportOutcome:
    """Solve every scenario (or those named) and write the report.

    Raises:
        InputError: bad catalog or scenarios; nothing is written.
    """
    catalog_dir = Path(catalog_dir)
    out_dir = Path(out_dir)
    cat = load_catalog(catalog_dir)
    scenarios = load_scenarios(catalog_dir, cat, names)
    t_start = time.perf_counter()
    results = []
    for i, scn in enumerate(scenarios, 1):
        progress(f"[{i}/{len(scenarios)}] {scn.name} ({scn.kind}) ...")
        res = studies.run(scn, cat)
        results.append(res)
        extra = f": {res.message}" if res.message else ""
        progress(f"[{i}/{len(scenarios)}] {scn.name}: {res.status} in {res.wall_s:.2f} s{extra}")
    progress("reconciling baselines ...")
    records = reconcile(cat)
    stamp = time.strftime("%Y%m%d-%H%M%S")
    manifest = {"generated": time.strftime("%Y-%m-%d %H:%M:%S %Z"), "catalog": str(catalog_dir),
                "scenarios": [s.name for s in scenarios], "versions": _versions(),
                "solvers": _solver_versions()}
    out_dir.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=".tmp-report-", dir=out_dir))
    try:
        manifest["inputs"] = _write_inputs(tmp, catalog_dir, scenarios)
        doc = assemble(cat, scenarios, results, records, manifest)
        doc.write(tmp)
        (tmp / "inputs" / "manifest.json").write_text(json.dumps(manifest, indent=2))
        (tmp / "results.json").write_text(json.dumps(
            {"results": [r.to_json() for r in results], "baselines": [r.to_json() for r in records],
             "counts": counts(records)}, indent=1))
        dated = out_dir / stamp
        n = 1
        while dated.exists():
            n += 1
            dated = out_dir / f"{stamp}-{n}"
        os.rename(tmp, dated)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    failed = [r for r in results if r.status == "error"]
    latest = None
    if not failed:
        latest = _replace_latest(out_dir, dated)
    progress(f"report: {dated}" + (f" and {latest}" if latest else " (latest/ kept: a study failed)")
             + f" in {time.perf_counter() - t_start:.1f} s")
    return ReportOutcome(dated, latest, results, records, failed)


def _replace_latest(out_dir: Path, dated: Path) -> Path:
    """Point ``latest/`` at a copy of ``dated`` by building it aside and renaming."""
    latest = out_dir / "latest"
    staging = Path(tempfile.mkdtemp(prefix=".tmp-latest-", dir=out_dir))
    shutil.rmtree(staging)
    shutil.copytree(dated, staging)
    old = None
    if latest.exists():
        old = out_dir / f".old-latest-{os.getpid()}"
        os.rename(latest, old)
    os.rename(staging, latest)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)
    return latest
