"""``sizing report``: solve the scenarios, reconcile the baselines, write the report.

The report is written to a temporary folder inside the output folder and renamed into
place, so a crash never leaves half a report. The run writes a dated folder
(``reports/YYYYmmdd-HHMMSS/``) every time; ``reports/latest`` is a symbolic link to the
last good one, switched in one rename only when no study failed, so a failed or killed
run never overwrites the last good report nor leaves ``latest`` missing. Temporary
entries that a killed run left are removed by the next run.
"""

from __future__ import annotations

import dataclasses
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
from typing import Callable, Mapping

from sizing.baselines import Context, Record, counts, reconcile
from sizing.catalog import SCHEMAS, Catalog, load_catalog
from sizing.report.document import Document
from sizing.report.run import select_scenarios, solve_studies
from sizing.report.sections.escape import _escape_models_section, _escape_studies_section
from sizing.report.sections.lps import _lps_section
from sizing.report.sections.lunar import _lunar_section
from sizing.report.sections.overview import (
    _baselines_section,
    _inputs_section,
    _overview,
    _studies_section,
    _sweeps_section,
)
from sizing.report.sections.vehicle import _sizing_section
from sizing.results import StudyResult
from sizing.scenario import Scenario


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


def compose(
    cat: Catalog,
    scenarios: list[Scenario],
    results: list[StudyResult],
    records: list[Record],
    manifest: dict,
    trade: list[dict] | None = None,
    sweeps: list[dict] = (),
    left_out: list[Scenario] = (),
    uncertainty: list[dict] = (),
) -> Document:
    """The report document. ``left_out``: shipped scenarios not in this run (the report
    names those whose tables or figures it lacks)."""
    doc = Document("Design-sizing report: small spacecraft with electric propulsion")
    c = counts(records)
    _overview(doc, manifest, scenarios, results, c)
    _studies_section(doc, results)
    _escape_models_section(doc, cat, results)
    _escape_studies_section(doc, cat, results, trade)
    _sizing_section(doc, cat, results, uncertainty)
    _lunar_section(doc, cat, scenarios, results, left_out)
    _lps_section(doc, cat, results)
    _sweeps_section(doc, sweeps)
    _baselines_section(doc, records, c)
    _inputs_section(doc, cat, manifest)
    return doc


def build_report(
    out_dir: str | Path = "reports",
    catalog_dir: str | Path = "data",
    names: list[str] | None = None,
    progress: Callable[[str], None] = lambda s: print(s, file=sys.stderr, flush=True),
    solved: Mapping[str, StudyResult] | None = None,
    workers: int = 2,
    everything: bool = False,
    cache_dir: str | Path | None = None,
    fresh: bool = False,
    use_cache: bool = True,
    scheduler: str | None = None,
    samples: int | None = None,
) -> ReportOutcome:
    """Solve every scenario (or those named, with the scenarios they start from) and write
    the report.

    ``solved`` supplies results already computed by name (the tests pass the session's, so
    that each study is solved once); every other scenario is solved here, on ``workers``
    processes (:mod:`sizing.studies.dispatch`; 1 = in this process) or on the Dask cluster
    at ``scheduler``. Without ``names`` the report has the scenarios marked
    ``in_default_report``, or, with ``everything``, all. A report of named scenarios
    solves nothing else: a baseline that needs another study is ``not evaluated``.

    Studies go through the study cache (:mod:`sizing.cache`) in ``cache_dir`` (default
    ``<out_dir>/.cache``) unless ``use_cache`` is False; ``fresh`` solves everything again
    and refreshes the cache. ``samples`` replaces the sample count of every Monte Carlo
    (:mod:`sizing.uncertainty`; a quick look at fewer samples).

    Raises:
        InputError: bad catalog or scenarios, or an output folder that cannot be written
            (checked before any solving); nothing is written.
    """
    from sizing.files import clean_leftovers, ensure_writable

    catalog_dir = Path(catalog_dir)
    out_dir = Path(out_dir)
    cat = load_catalog(catalog_dir)
    scenarios, left_out = select_scenarios(catalog_dir, cat, names, everything)
    ensure_writable(out_dir, "--out")
    for p in clean_leftovers(out_dir):
        progress(f"removed {p.name}, left by a run that was stopped")
    if left_out:
        progress("not in this report (run with --all, or --scenario NAME): " + ", ".join(s.name for s in left_out))
    t_start = time.perf_counter()
    cache = None
    if use_cache:
        from sizing.cache import StudyCache

        cache = StudyCache(Path(cache_dir) if cache_dir else out_dir / ".cache")
    trade_runs: list[dict] = []
    from sizing.uncertainty import default_specs

    mc_docs: list[dict] = []
    results, trade = solve_studies(
        scenarios,
        catalog_dir,
        workers=workers,
        progress=progress,
        solved=solved,
        cache=cache,
        fresh=fresh,
        scheduler=scheduler,
        trade_runs=trade_runs,
        uncertainty=[
            dataclasses.replace(u, samples=samples or u.samples)
            for u in default_specs(catalog_dir, cat, [s.name for s in scenarios])
        ],
        uncertainty_docs=mc_docs,
    )
    reused = sum(r.origin == "cached" for r in results)
    progress(
        f"studies: {len(results) - reused} solved, {reused} from the cache"
        + (f" ({cache.folder})" if cache is not None else "")
    )
    progress("reconciling baselines ...")
    records = reconcile(
        cat,
        Context(cat, results={r.scenario: r for r in results}, store=cache),
    )
    stamp = time.strftime("%Y%m%d-%H%M%S")
    manifest = {
        "generated": time.strftime("%Y-%m-%d %H:%M:%S %Z"),
        "catalog": str(catalog_dir),
        "scenarios": [s.name for s in scenarios],
        "versions": _versions(),
        "solvers": _solver_versions(),
        "cache": str(cache.folder) if cache is not None else None,
        "studies": [{"scenario": r.scenario, "origin": r.origin, "key": r.key, "wall_s": r.wall_s} for r in results]
        + trade_runs,
    }
    out_dir.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".tmp-report-{os.getpid()}-", dir=out_dir))
    try:
        manifest["inputs"] = _write_inputs(tmp, catalog_dir, scenarios)
        from sizing.sweep import load_written

        doc = compose(cat, scenarios, results, records, manifest, trade, load_written(out_dir), left_out, mc_docs)
        doc.write(tmp)
        (tmp / "inputs" / "manifest.json").write_text(json.dumps(manifest, indent=2))
        (tmp / "results.json").write_text(
            json.dumps(
                {
                    "results": [r.to_json() for r in results],
                    "baselines": [r.to_json() for r in records],
                    "counts": counts(records),
                    "uncertainty": mc_docs,
                },
                indent=1,
            )
        )
        dated = out_dir / stamp
        n = 1
        while dated.exists():
            n += 1
            dated = out_dir / f"{stamp}-{n}"
        os.rename(tmp, dated)
        os.chmod(dated, 0o755)  # mkdtemp made it private; latest now points at it
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    failed = [r for r in results if r.status == "error"]
    latest = None
    if not failed:
        latest = _replace_latest(out_dir, dated)
    progress(
        f"report: {dated}"
        + (f" and {latest}" if latest else " (latest/ kept: a study failed)")
        + f" in {time.perf_counter() - t_start:.1f} s"
    )
    return ReportOutcome(dated, latest, results, records, failed)


def _replace_latest(out_dir: Path, dated: Path) -> Path:
    """Point ``latest`` at ``dated``: a symbolic link switched in one rename."""
    from sizing.files import point_link

    return point_link(out_dir / "latest", dated.name)
