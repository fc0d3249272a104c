"""Sensitivity sweeps: one base scenario, axes of overridden keys, every point solved.

A sweep file (TOML, ``data/sweeps/*.toml``)::

    description = "Constant-thrust escape time against thrust power and initial mass"
    base = "escape-spiral-10w"                 # a scenario of the catalog folder
    metrics = ["escape_days", "propellant_kg"] # summary keys to tabulate (optional)

    [[axis]]
    key = "strategy.power_W"                   # section.key of the scenario
    values = [5, 10, 15, 20, 25]

    [[axis]]
    key = "vehicle.m0_kg"
    values = [4.0, 5.0, 6.0]

The points are the Cartesian product of the axes. Each override is validated like the
scenario key it replaces (type, range, catalog reference); a bad one is an input error
naming the sweep file, line and key. A point whose study fails or raises is recorded with
its reason and the sweep goes on.

Executors: a local process pool (default; ``workers`` processes), or an existing Dask
distributed cluster (``scheduler = "tcp://HOST:PORT"``). Every point is solved by the same
function from the same inputs whichever executor runs it, so the rows are identical (only
the per-point wall time differs); the rows come back in point order.
"""

from __future__ import annotations

import dataclasses
import functools
import itertools
import json
import re
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

from sizing.errors import InputError, InputIssue
from sizing.files import line_of

DEFAULT_METRICS = ("escape_days", "propellant_kg", "orbits")


@dataclass(frozen=True)
class Axis:
    key: str  # "section.key" of the scenario
    values: tuple


@dataclass(frozen=True)
class SweepSpec:
    name: str
    description: str
    base: str
    axes: tuple[Axis, ...]
    metrics: tuple[str, ...]
    path: Path

    def points(self) -> list[dict[str, Any]]:
        """Every combination of the axis values, the first axis varying slowest."""
        keys = [a.key for a in self.axes]
        return [dict(zip(keys, combo)) for combo in itertools.product(*(a.values for a in self.axes))]


def load_sweep(path: str | Path, catalog, catalog_dir: str | Path) -> SweepSpec:
    """Read and validate a sweep file against its base scenario and the catalog.

    Raises:
        InputError: every problem, each with the file, line and key.
    """
    from sizing.files import read_toml
    from sizing.scenario import SECTIONS, _check_value, load_scenarios, scenario_paths

    path = Path(path)
    sp = str(path)
    text, data = read_toml(path, "a sweep")
    issues = []
    for key in data:
        if key not in ("name", "description", "base", "metrics", "axis"):
            issues.append(
                InputIssue(
                    sp,
                    line_of(text, rf"^\s*{re.escape(key)}\s*="),
                    key,
                    "unknown key; expected name, description, base, metrics or [[axis]]",
                )
            )
    base = data.get("base")
    known = {p.stem for p in scenario_paths(catalog_dir)}
    if base not in known:
        issues.append(
            InputIssue(
                sp,
                line_of(text, r"^\s*base\s*="),
                "base",
                f"expected a scenario of {catalog_dir}/scenarios, got {base!r}",
            )
        )
    metrics = data.get("metrics", list(DEFAULT_METRICS))
    if not isinstance(metrics, list) or not metrics or not all(isinstance(m, str) for m in metrics):
        issues.append(
            InputIssue(
                sp, line_of(text, r"^\s*metrics\s*="), "metrics", f"expected a list of summary keys, got {metrics!r}"
            )
        )
        metrics = list(DEFAULT_METRICS)
    raw_axes = data.get("axis")
    axes = []
    if not isinstance(raw_axes, list) or not raw_axes:
        issues.append(InputIssue(sp, None, "[[axis]]", "expected at least one [[axis]] with key and values"))
        raw_axes = []
    for n, ax in enumerate(raw_axes, start=1):
        key, values = ax.get("key"), ax.get("values")
        line = line_of(text, rf"^\s*key\s*=\s*\"{re.escape(str(key))}\"") if key else None
        after = text.splitlines()[line:] if line else []
        v_line = next((line + 1 + i for i, t in enumerate(after) if re.match(r"^\s*values\s*=", t)), line)
        where = f"axis {n}"
        sec, _, field = str(key).partition(".")
        cls = SECTIONS.get(sec)
        fields = {f.name: f for f in dataclasses.fields(cls)} if cls else {}
        if not key or cls is None or field not in fields:
            issues.append(
                InputIssue(
                    sp,
                    line,
                    f"{where}.key",
                    f"expected a scenario key section.key (see `sizing scenarios --keys`), got {key!r}",
                )
            )
            continue
        if not isinstance(values, list) or not values:
            issues.append(InputIssue(sp, v_line, f"{where}.values", f"expected a non-empty list, got {values!r}"))
            continue
        for v in values:
            err = _check_value(fields[field].metadata, list(v) if isinstance(v, list) else v, catalog)
            if err:
                issues.append(InputIssue(sp, v_line, f"{where}.values ({key})", err))
        axes.append(Axis(key, tuple(tuple(v) if isinstance(v, list) else v for v in values)))
    if issues:
        raise InputError(issues)
    load_scenarios(catalog_dir, catalog, [base])  # the base itself must be valid
    return SweepSpec(
        str(data.get("name") or path.stem),
        str(data.get("description") or path.stem),
        base,
        tuple(axes),
        tuple(metrics),
        path,
    )


def apply(scn, overrides: dict[str, Any]):
    """The scenario with ``{"section.key": value}`` replaced (values already validated)."""
    for key, value in overrides.items():
        sec, _, field = key.partition(".")
        scn = dataclasses.replace(scn, **{sec: dataclasses.replace(getattr(scn, sec), **{field: value})})
    return scn


@functools.lru_cache(maxsize=4)
def _inputs(catalog_dir: str, base: str):
    """The catalog and base scenario, loaded once per worker process."""
    from sizing.catalog import load_catalog
    from sizing.scenario import load_scenarios

    cat = load_catalog(catalog_dir)
    (scn,) = load_scenarios(catalog_dir, cat, [base])
    return cat, scn


def run_point(catalog_dir: str, base: str, overrides: dict[str, Any], metrics: tuple[str, ...]) -> dict:
    """Solve one sweep point: a row ``{overrides..., status, metrics..., message, wall_s}``.

    Never raises: a failure is a row with status ``error`` and the reason."""
    t0 = time.perf_counter()
    row: dict[str, Any] = dict(overrides)
    try:
        from sizing import studies

        cat, scn = _inputs(catalog_dir, base)
        res = studies.run(apply(scn, overrides), cat)
        row["status"] = res.status
        for m in metrics:
            v = res.summary.get(m)
            row[m] = float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else v
        row["message"] = res.message
    except Exception as exc:  # a failed point is recorded, not fatal
        row.update({"status": "error", **{m: None for m in metrics}, "message": f"{type(exc).__name__}: {exc}"})
    row["wall_s"] = time.perf_counter() - t0
    return row


@dataclass
class SweepResult:
    spec: SweepSpec
    rows: list[dict]
    executor: str
    wall_s: float

    @property
    def frame(self):
        """The rows as a pandas DataFrame: one per point, in point order; the swept keys
        (``strategy.power_W``), status, message, wall_s and the metrics (summary keys, units
        in their names)."""
        import pandas as pd

        return pd.DataFrame(self.rows)

    def to_json(self) -> dict:
        from sizing.results import jsonable

        return jsonable(
            {
                "name": self.spec.name,
                "description": self.spec.description,
                "base": self.spec.base,
                "axes": [{"key": a.key, "values": list(a.values)} for a in self.spec.axes],
                "metrics": list(self.spec.metrics),
                "executor": self.executor,
                "wall_s": self.wall_s,
                "rows": self.rows,
            }
        )


def run_sweep(
    spec: SweepSpec,
    catalog_dir: str | Path,
    *,
    scheduler: str | None = None,
    workers: int = 2,
    progress: Callable[[str], None] = lambda s: None,
) -> SweepResult:
    """Solve every point on a process pool (``workers``; 1 = in this process) or, with
    ``scheduler``, on the Dask cluster at that address."""
    pts = spec.points()
    args = [(str(Path(catalog_dir).resolve()), spec.base, p, spec.metrics) for p in pts]
    t0 = time.perf_counter()
    rows: list[dict | None] = [None] * len(pts)

    def done(i, row):
        rows[i] = row
        n = sum(r is not None for r in rows)
        point = ", ".join(f"{k}={v}" for k, v in pts[i].items())
        progress(
            f"  [{n}/{len(pts)}] {point}: {row['status']} ({row['wall_s']:.1f} s, "
            f"{time.perf_counter() - t0:.0f} s elapsed)"
        )

    executor = run_all(run_point, args, done, workers=workers, scheduler=scheduler)
    return SweepResult(spec, rows, executor, time.perf_counter() - t0)


def run_all(fn, args: list[tuple], done, *, workers: int = 2, scheduler: str | None = None) -> str:
    """``fn(*a)`` for every ``a`` of ``args``, calling ``done(i, value)`` as each finishes:
    in this process (``workers`` 1), on a local process pool, or on the Dask cluster at
    ``scheduler``. Returns the executor's name."""
    if workers <= 1 and not scheduler:
        for i, a in enumerate(args):
            done(i, fn(*a))
        return "serial"
    from sizing.studies.dispatch import executor as open_executor

    with open_executor(workers, scheduler) as (submit, wait_first, _):
        running = {submit(fn, *a): i for i, a in enumerate(args)}
        while running:
            for fut in wait_first(running):
                done(running.pop(fut), fut.result())
    return f"dask {scheduler}" if scheduler else f"process pool ({workers})"


def write_sweep(result: SweepResult, out_dir: str | Path) -> Path:
    """Write ``<out>/sweeps/<name>/`` (sweep.json, table.csv, figure.png) through a
    temporary folder put in place in one step (:func:`sizing.files.swap_into_place`): a
    failed or killed write leaves the previous one, and the next write removes its leftovers."""
    from sizing.files import write_folder
    from sizing.report import figures
    from sizing.report.document import write_csv

    def fill(tmp: Path) -> None:
        (tmp / "sweep.json").write_text(json.dumps(result.to_json(), indent=1))
        write_csv(tmp / "table.csv", result.rows)
        figures.sweep(result.to_json()).savefig(tmp / "figure.png", dpi=110)

    return write_folder(Path(out_dir) / "sweeps", result.spec.name, fill)


def load_written(out_dir: str | Path) -> list[dict]:
    """Every sweep written under ``<out>/sweeps/`` (for the report), by name."""
    root = Path(out_dir) / "sweeps"
    if not root.is_dir():
        return []
    # each sweep is a link to its current version (a hidden folder, not listed itself)
    return [json.loads(p.read_text()) for p in sorted(root.glob("*/sweep.json")) if not p.parent.name.startswith(".")]
