"""Monte Carlo uncertainty of a design: how likely it meets its requirement.

An uncertainty file (TOML, ``data/uncertainty/*.toml``)::

    description = "The 3U sizing's design under thruster and power uncertainty"
    base = "sizing-3u-default"          # a scenario of the catalog folder
    metrics = ["escape_days", "propellant_kg", "battery_eol_Wh"]   # optional
    in_default_report = true            # optional: a section of the default report

    [uncertainty]
    samples = 40
    seed = 20261216
    requirement_days = 365              # optional; default: objective.max_escape_days
    sampling = "random"                 # optional; or "latin" (a Latin hypercube)

    [[input]]                           # a catalog cell, in its file's unit
    file = "thruster_propellants.csv"
    row = ["CAT", "I2"]                 # the row's key columns
    column = "isp_s"
    distribution = "normal"             # normal (sd), uniform (low, high),
    sd = 50.0                           # triangular (low, mode = nominal, high)

    [[input]]                           # a scenario key
    key = "power.solar_W"
    distribution = "triangular"
    low = 25.0
    high = 31.0

What a sample flies. An escape scenario is flown as it is. A sizing scenario is solved
once (its design is the nominal answer); every sample then flies *that design*, with the
propellant the nominal loads, so that the feasible fraction says how often the chosen
design still works. A sample is the same study without its re-propagation check, and a
perigee design flies the forward policy (the largest feasible burn every orbit: feasible,
a few per cent slower than the NLP optimum, and a second per flight instead of ten); the
nominal sample is flown the same way, beside the study's own number.

The draws come from one ``numpy`` generator seeded by the file, input by input, before
any solve: the table is the same on a process pool, in one process or on a Dask cluster.
A sample whose drawn value leaves the column's range, or whose solve fails, is counted
as failed with its reason and shown; it is never dropped.
"""

from __future__ import annotations

import dataclasses
import json
import math
import re
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np

from sizing.errors import InputError, InputIssue
from sizing.files import line_of

DISTRIBUTIONS = {"normal": ("sd",), "uniform": ("low", "high"), "triangular": ("low", "high")}
"""Each distribution's required parameters (triangular's ``mode`` defaults to the nominal)."""
DEFAULT_METRICS = ("escape_days", "propellant_kg", "battery_eol_Wh")
FIELDS = {  # catalog columns whose record field has another name and unit (file unit x scale = SI)
    "delta_mg_per_Ws": ("delta_kg_per_J", 1e-6),
    "energy_Wh": ("energy_J", 3600.0),
    "deg_A_kJ": ("deg_A_J", 1e3),
    "deg_C_kJ": ("deg_C_J", 1e3),
    "mdot_nom_mg_s": ("mdot_nom_kg_s", 1e-6),
    "thrust_nom_mN": ("thrust_nom_N", 1e-3),
}


@dataclass(frozen=True)
class Input:
    """One uncertain value: a scenario ``key`` or a catalog cell (``file``, ``row``,
    ``column``), its nominal value and its distribution."""

    label: str
    distribution: str
    params: tuple[tuple[str, float], ...]
    nominal: float
    key: str | None = None
    file: str | None = None
    row: tuple | str | None = None
    column: str | None = None
    bounds: tuple[float | None, float | None, bool] = (None, None, False)
    """The column's (minimum, maximum, positive) rule; a draw outside fails its sample."""

    def quantile(self, u: np.ndarray) -> np.ndarray:
        """The value at cumulative probability ``u`` (the inverse CDF)."""
        from scipy.stats import norm

        p = dict(self.params)
        u = np.asarray(u, dtype=float)
        if self.distribution == "normal":
            return self.nominal + p["sd"] * norm.ppf(u)
        lo, hi = p["low"], p["high"]
        if self.distribution == "uniform":
            return lo + (hi - lo) * u
        mode = p.get("mode", self.nominal)
        cut = (mode - lo) / (hi - lo) if hi > lo else 0.0
        return np.where(
            u < cut, lo + np.sqrt(u * (hi - lo) * (mode - lo)), hi - np.sqrt((1 - u) * (hi - lo) * (hi - mode))
        )

    def draw(self, rng: np.random.Generator, n: int) -> np.ndarray:
        p = dict(self.params)
        if self.distribution == "normal":
            return rng.normal(self.nominal, p["sd"], n)
        if self.distribution == "uniform":
            return rng.uniform(p["low"], p["high"], n)
        return rng.triangular(p["low"], p.get("mode", self.nominal), p["high"], n)

    def out_of_range(self, v: float) -> str | None:
        lo, hi, positive = self.bounds
        if positive and v <= 0 or lo is not None and v < lo or hi is not None and v > hi:
            rule = ", ".join(
                s
                for s in (
                    "> 0" if positive else "",
                    f">= {lo:g}" if lo is not None else "",
                    f"<= {hi:g}" if hi is not None else "",
                )
                if s
            )
            return f"{self.label} drawn {v:.6g}, outside its range ({rule})"
        return None


@dataclass(frozen=True)
class UncertaintySpec:
    name: str
    description: str
    base: str
    inputs: tuple[Input, ...]
    samples: int
    seed: int
    metrics: tuple[str, ...]
    requirement_days: float | None
    in_default_report: bool
    path: Path

    sampling: str = "random"
    """``random`` (independent draws) or ``latin`` (a Latin hypercube: each input's range cut
    into ``samples`` strata of equal probability, one draw at each stratum's middle, the
    strata paired across inputs at random)."""

    def draws(self) -> np.ndarray:
        """samples x inputs, from the seed, input by input."""
        rng = np.random.default_rng(self.seed)
        if not self.inputs:
            return np.zeros((self.samples, 0))
        if self.sampling == "latin":
            mid = (np.arange(self.samples) + 0.5) / self.samples
            return np.column_stack([i.quantile(rng.permutation(mid)) for i in self.inputs])
        return np.column_stack([i.draw(rng, self.samples) for i in self.inputs])


# --------------------------------------------------------------------------- reading


def _catalog_rows(cat, file: str):
    """(attribute, rows by key) of a catalog file, or None for a file it does not have."""
    from sizing.catalog import SCHEMAS

    schema = next((s for s in SCHEMAS if s.filename == file), None)
    if schema is None or file == "baselines.csv":
        return None, None
    attr = file.removesuffix(".csv")
    if attr == "components":
        return schema, {(c.vehicle, c.name): c for c in cat.components}
    return schema, getattr(cat, attr)


def _read_input(n: int, raw: dict, text: str, sp: str, cat, scn, issues: list) -> Input | None:
    from sizing.scenario import SECTIONS

    where = f"input {n}"
    anchor = raw.get("key") or raw.get("column") or ""
    line = line_of(text, rf"^\s*(key|column)\s*=\s*\"{re.escape(str(anchor))}\"") if anchor else None

    def bad(what: str, msg: str):
        issues.append(InputIssue(sp, line, f"{where}.{what}", msg))

    dist = raw.get("distribution")
    if dist not in DISTRIBUTIONS:
        bad("distribution", f"expected one of {', '.join(DISTRIBUTIONS)}, got {dist!r}")
        return None
    known = {"key", "file", "row", "column", "distribution", "sd", "low", "mode", "high"}
    for k in raw:
        if k not in known:
            bad(k, f"unknown key; expected {', '.join(sorted(known))}")
    params = {}
    for p in DISTRIBUTIONS[dist] + (("mode",) if dist == "triangular" and "mode" in raw else ()):
        v = raw.get(p)
        if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v):
            bad(p, f"expected a finite number for a {dist} distribution, got {v!r}")
            return None
        params[p] = float(v)
    if "sd" in params and params["sd"] < 0:
        bad("sd", f"expected a standard deviation >= 0, got {params['sd']}")
    if "low" in params and params["low"] > params["high"]:
        bad("low", f"expected low <= high, got {params['low']} > {params['high']}")
    if "key" in raw:
        sec, _, field = str(raw["key"]).partition(".")
        cls = SECTIONS.get(sec)
        fields = {f.name: f for f in dataclasses.fields(cls)} if cls else {}
        meta = fields[field].metadata if field in fields else None
        if meta is None or meta["kind"] != "float":
            bad("key", f"expected a numeric scenario key section.key, got {raw['key']!r}")
            return None
        nominal = float(getattr(getattr(scn, sec), field))
        bounds = (meta["lo"], meta["hi"], meta["positive"])
        return _finish(Input(raw["key"], dist, tuple(params.items()), nominal, key=raw["key"], bounds=bounds), bad)
    file, row, column = raw.get("file"), raw.get("row"), raw.get("column")
    schema, rows = _catalog_rows(cat, str(file))
    if rows is None:
        bad("file", f'expected key = "section.key" or a catalog file (components.csv, ...), got {file!r}')
        return None
    key = tuple(row) if isinstance(row, list) else row
    if key not in rows:
        names = ", ".join(" / ".join(map(str, k)) if isinstance(k, tuple) else str(k) for k in rows)
        bad("row", f"expected a row of {file} ({names}), got {row!r}")
        return None
    col = next((c for c in schema.columns if c.name == column), None)
    if col is None or col.kind != "float":
        bad("column", f"expected a numeric column of {file}, got {column!r}")
        return None
    field, scale = FIELDS.get(column, (column, 1.0))
    value = getattr(rows[key], field)
    if value is None:
        bad("column", f"{file} {row} has no {column} to vary")
        return None
    label = f"{file} {' / '.join(map(str, key)) if isinstance(key, tuple) else key} {column}"
    bounds = (col.minimum, col.maximum, col.positive)
    inp = Input(label, dist, tuple(params.items()), value / scale, file=file, row=key, column=column, bounds=bounds)
    return _finish(inp, bad)


def _finish(inp: Input, bad) -> Input:
    p = dict(inp.params)
    if inp.distribution != "normal" and not p["low"] <= p.get("mode", inp.nominal) <= p["high"]:
        bad("low", f"expected low <= mode <= high around the nominal {inp.nominal:g}")
    return inp


def load_uncertainty(path: str | Path, catalog, catalog_dir: str | Path) -> UncertaintySpec:
    """Read and validate an uncertainty file against its base scenario and the catalog.

    Raises:
        InputError: every problem, each with the file, line and key.
    """
    from sizing.files import read_toml
    from sizing.scenario import load_scenarios, scenario_paths

    path = Path(path)
    sp = str(path)
    text, data = read_toml(path, "an uncertainty file")
    issues: list[InputIssue] = []
    for key in data:
        if key not in ("name", "description", "base", "metrics", "in_default_report", "uncertainty", "input"):
            issues.append(
                InputIssue(
                    sp,
                    line_of(text, rf"^\s*{re.escape(key)}\s*="),
                    key,
                    "unknown key; expected name, description, base, metrics, in_default_report, "
                    "[uncertainty] or [[input]]",
                )
            )
    base = data.get("base")
    if base not in {p.stem for p in scenario_paths(catalog_dir)}:
        raise InputError(
            issues
            + [
                InputIssue(
                    sp,
                    line_of(text, r"^\s*base\s*="),
                    "base",
                    f"expected a scenario of {catalog_dir}/scenarios, got {base!r}",
                )
            ]
        )
    (scn,) = load_scenarios(catalog_dir, catalog, [base])
    u = data.get("uncertainty", {})
    settings = {}
    for k, default, lo in (("samples", None, 1), ("seed", None, 0)):
        v = u.get(k, default)
        if not isinstance(v, int) or isinstance(v, bool) or v < lo or (k == "samples" and v > 100_000):
            issues.append(
                InputIssue(
                    sp,
                    line_of(text, rf"^\s*{k}\s*="),
                    f"uncertainty.{k}",
                    f"expected an integer >= {lo}" + (" and <= 100000" if k == "samples" else "") + f", got {v!r}",
                )
            )
        settings[k] = v
    req = u.get("requirement_days", scn.objective.max_escape_days or None)
    if req is not None and (not isinstance(req, (int, float)) or isinstance(req, bool) or not 0 < req < 1e6):
        issues.append(
            InputIssue(
                sp,
                line_of(text, r"^\s*requirement_days\s*="),
                "uncertainty.requirement_days",
                f"expected a number of days > 0, got {req!r}",
            )
        )
        req = None
    sampling = u.get("sampling", "random")
    if sampling not in ("random", "latin"):
        issues.append(
            InputIssue(
                sp,
                line_of(text, r"^\s*sampling\s*="),
                "uncertainty.sampling",
                f"expected random or latin, got {sampling!r}",
            )
        )
    for k in u:
        if k not in ("samples", "seed", "requirement_days", "sampling"):
            issues.append(
                InputIssue(
                    sp,
                    line_of(text, rf"^\s*{re.escape(k)}\s*="),
                    f"uncertainty.{k}",
                    "unknown key; expected samples, seed, requirement_days or sampling",
                )
            )
    metrics = data.get("metrics", list(DEFAULT_METRICS))
    if not isinstance(metrics, list) or not metrics or not all(isinstance(m, str) for m in metrics):
        issues.append(
            InputIssue(sp, line_of(text, r"^\s*metrics\s*="), "metrics", f"expected a list of names, got {metrics!r}")
        )
        metrics = list(DEFAULT_METRICS)
    raw_inputs = data.get("input")
    if not isinstance(raw_inputs, list) or not raw_inputs:
        issues.append(InputIssue(sp, None, "[[input]]", "expected at least one [[input]] with a distribution"))
        raw_inputs = []
    inputs = [_read_input(n, raw, text, sp, catalog, scn, issues) for n, raw in enumerate(raw_inputs, start=1)]
    if issues:
        raise InputError(issues)
    return UncertaintySpec(
        str(data.get("name") or path.stem),
        str(data.get("description") or path.stem),
        base,
        tuple(i for i in inputs if i is not None),
        settings["samples"],
        settings["seed"],
        tuple(metrics),
        None if req is None else float(req),
        bool(data.get("in_default_report", False)),
        path,
        sampling,
    )


def uncertainty_paths(catalog_dir: str | Path) -> list[Path]:
    return sorted((Path(catalog_dir) / "uncertainty").glob("*.toml"))


# --------------------------------------------------------------------------- one sample


def perturbed_catalog(cat, inputs: tuple[Input, ...], values) -> Any:
    """The catalog with each catalog input's cell set to its value (file units)."""
    for inp, v in zip(inputs, values):
        if inp.file is None:
            continue
        field, scale = FIELDS.get(inp.column, (inp.column, 1.0))
        attr = inp.file.removesuffix(".csv")
        if attr == "components":
            comps = tuple(
                dataclasses.replace(c, **{field: v * scale}) if (c.vehicle, c.name) == inp.row else c
                for c in cat.components
            )
            cat = dataclasses.replace(cat, components=comps)
        else:
            rows = dict(getattr(cat, attr))
            rows[inp.row] = dataclasses.replace(rows[inp.row], **{field: v * scale})
            cat = dataclasses.replace(cat, **{attr: rows})
    return cat


def cell_values(cat, inputs: tuple[Input, ...]) -> list[float | None]:
    """The current value (file units) of each catalog input's cell; None for a scenario key."""
    out = []
    for inp in inputs:
        if inp.file is None:
            out.append(None)
            continue
        field, scale = FIELDS.get(inp.column, (inp.column, 1.0))
        attr = inp.file.removesuffix(".csv")
        row = (
            next(c for c in cat.components if (c.vehicle, c.name) == inp.row)
            if attr == "components"
            else getattr(cat, attr)[inp.row]
        )
        out.append(getattr(row, field) / scale)
    return out


def flight_scenario(scn, result):
    """The scenario every sample flies: ``scn`` itself, or for a sizing the chosen design
    carrying the propellant the nominal loads (with its margins)."""
    if scn.kind != "sizing":
        return scn
    from sizing.studies.design import design_scenario

    d = result.sections["design"]
    s = design_scenario(scn, {**d, "power_W": d.get("power_W", scn.strategy.power_W)})
    return dataclasses.replace(
        s,
        vehicle=dataclasses.replace(s.vehicle, m0_kg=0.0, propellant_kg=loaded_propellant(result.summary)),
        strategy=dataclasses.replace(s.strategy, kind=d["strategy"]),
    )


def loaded_propellant(summary: dict) -> float:
    """The propellant a solved design carries, kg: its load (need, margins, residuals), or
    what it burns when the study reports no load."""
    return float(summary.get("propellant_loaded_kg") or summary["propellant_kg"])


def sample_metrics(res, metrics: tuple[str, ...]) -> dict[str, float | None]:
    """The metrics of one flight: summary keys, ``battery_eol_Wh`` (the storage's energy on
    the last orbit) and ``mass_margin_kg``."""
    out = {}
    for m in metrics:
        if m == "battery_eol_Wh":
            b = (res.schedule or {}).get("battery_J")
            v = float(np.asarray(b)[-1]) / 3600.0 if b is not None and len(b) else None
        elif m == "mass_margin_kg":
            v = res.sections.get("budgets", {}).get("mass_kg", {}).get("margin")
        else:
            v = res.summary.get(m)
        out[m] = float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else None
    return out


def run_sample(catalog_root: str, scn, inputs: tuple[Input, ...], values: tuple, metrics: tuple[str, ...]) -> dict:
    """Fly one sample: ``{status, metrics..., binding, message, wall_s}``. Never raises."""
    from sizing import studies
    from sizing.studies.dispatch import catalog_at
    from sizing.sweep import apply

    t0 = time.perf_counter()
    row: dict[str, Any] = {}
    try:
        why = next((w for i, v in zip(inputs, values) if (w := i.out_of_range(float(v)))), None)
        if why:
            raise ValueError(why)
        cat = perturbed_catalog(catalog_at(catalog_root), inputs, values)
        s = apply(scn, {i.key: float(v) for i, v in zip(inputs, values) if i.key})
        if "dose_krad" not in metrics and s.radiation.enabled:  # the dose only when it is asked for
            s = dataclasses.replace(s, radiation=dataclasses.replace(s.radiation, enabled=False))
        res = studies.run(s, cat, policy="forward", validate=False)
        row["status"] = res.status
        row.update(sample_metrics(res, metrics))
        row["binding"] = "; ".join(b.constraint for b in res.binding)
        row["message"] = res.message if res.status == "error" else ""
    except Exception as exc:  # a failed sample is counted and shown, not fatal
        row.update(
            {"status": "error", **{m: None for m in metrics}, "binding": "", "message": f"{type(exc).__name__}: {exc}"}
        )
    row["wall_s"] = time.perf_counter() - t0
    return row


# --------------------------------------------------------------------------- the study


@dataclass
class UncertaintyResult:
    spec: UncertaintySpec
    nominal: dict
    """The nominal sample (every input at its nominal value) and the study's own numbers."""
    rows: list[dict]
    executor: str
    wall_s: float

    def to_json(self) -> dict:
        from sizing.results import jsonable

        s = self.spec
        return jsonable(
            {
                "name": s.name,
                "description": s.description,
                "base": s.base,
                "samples": s.samples,
                "seed": s.seed,
                "sampling": s.sampling,
                "requirement_days": s.requirement_days,
                "inputs": [
                    {"input": i.label, "nominal": i.nominal, "distribution": i.distribution, **dict(i.params)}
                    for i in s.inputs
                ],
                "metrics": list(s.metrics),
                "nominal": self.nominal,
                "statistics": statistics(self.rows, s),
                "executor": self.executor,
                "wall_s": self.wall_s,
                "rows": self.rows,
            }
        )


def run_uncertainty(
    spec: UncertaintySpec,
    catalog_dir: str | Path,
    *,
    base_result=None,
    workers: int = 2,
    scheduler: str | None = None,
    progress: Callable[[str], None] = lambda s: None,
) -> UncertaintyResult:
    """Solve the base scenario (or take ``base_result``), then fly every sample."""
    from sizing import studies
    from sizing.scenario import load_scenarios
    from sizing.studies.dispatch import catalog_at
    from sizing.sweep import run_all

    t0 = time.perf_counter()
    root = str(Path(catalog_dir).resolve())
    cat = catalog_at(root)
    (scn,) = load_scenarios(catalog_dir, cat, [spec.base])
    if base_result is None:
        progress(f"solving {spec.base} (the nominal design) ...")
        base_result = studies.run(scn, cat)
    if base_result.status != "optimal":
        raise InputError(
            [
                InputIssue(
                    str(spec.path),
                    None,
                    "base",
                    f"{spec.base} is {base_result.status}: {base_result.message or 'no design to sample'}",
                )
            ]
        )
    flight = flight_scenario(scn, base_result)
    nominal_values = tuple(i.nominal for i in spec.inputs)
    nominal = run_sample(root, flight, spec.inputs, nominal_values, spec.metrics)
    nominal["study"] = sample_metrics(base_result, spec.metrics)
    draws = spec.draws()
    args = [(root, flight, spec.inputs, tuple(map(float, d)), spec.metrics) for d in draws]
    rows: list[dict | None] = [None] * len(args)
    step = max(1, len(args) // 10)

    def done(i, row):
        rows[i] = {"sample": i + 1, **{inp.label: float(v) for inp, v in zip(spec.inputs, draws[i])}, **row}
        n = sum(r is not None for r in rows)
        if n % step == 0 or n == len(args):
            failed = sum(r is not None and r["status"] == "error" for r in rows)
            progress(f"  [{n}/{len(args)}] samples flown, {failed} failed ({time.perf_counter() - t0:.0f} s elapsed)")

    executor = run_all(run_sample, args, done, workers=workers, scheduler=scheduler)
    return UncertaintyResult(spec, nominal, rows, executor, time.perf_counter() - t0)


# --------------------------------------------------------------------------- statistics


def statistics(rows: list[dict], spec: UncertaintySpec) -> dict:
    """P10/P50/P90, mean and its standard error per metric; the feasible fraction and the
    probability of meeting the requirement with their standard errors; the rank
    correlation (Spearman) of every input with every metric; the failed samples."""
    from scipy.stats import spearmanr

    flown = [r for r in rows if r["status"] != "error"]
    n = len(flown)
    out: dict[str, Any] = {"samples": len(rows), "failed": len(rows) - n, "flown": n, "metrics": {}, "ranks": {}}

    def share(k: int) -> dict:
        p = k / n if n else None
        return {"p": p, "se": math.sqrt(p * (1 - p) / n) if n else None, "count": k}

    out["feasible"] = share(sum(r["status"] == "optimal" for r in flown))
    binds: dict[str, int] = {}  # how many samples break each constraint
    for r in flown:
        for b in filter(None, (r.get("binding") or "").split("; ")):
            binds[b] = binds.get(b, 0) + 1
    out["binding"] = dict(sorted(binds.items(), key=lambda kv: -kv[1]))
    if spec.requirement_days is not None:
        out["meets_requirement"] = share(
            sum(r["status"] == "optimal" and (r.get("escape_days") or math.inf) <= spec.requirement_days for r in flown)
        )
    for m in spec.metrics:
        v = np.array([r[m] for r in flown if isinstance(r.get(m), (int, float))], dtype=float)
        if not v.size:
            continue
        p10, p50, p90 = np.percentile(v, [10, 50, 90])
        sd = float(v.std(ddof=1)) if v.size > 1 else 0.0
        out["metrics"][m] = {
            "n": int(v.size),
            "mean": float(v.mean()),
            "sd": sd,
            "se_mean": sd / math.sqrt(v.size),
            "p10": float(p10),
            "p50": float(p50),
            "p90": float(p90),
        }
    for inp in spec.inputs:
        out["ranks"][inp.label] = {}
        for m in spec.metrics:
            pairs = [(r[inp.label], r[m]) for r in flown if isinstance(r.get(m), (int, float))]
            x, y = (np.array(c, dtype=float) for c in zip(*pairs)) if len(pairs) > 2 else (np.zeros(0), np.zeros(0))
            ok = x.size > 2 and np.ptp(x) > 0 and np.ptp(y) > 0
            out["ranks"][inp.label][m] = float(spearmanr(x, y).statistic) if ok else None
    return out


# --------------------------------------------------------------------------- writing


def write_uncertainty(result: UncertaintyResult, out_dir: str | Path) -> Path:
    """Write ``<out>/uncertainty/<name>/`` (uncertainty.json, samples.csv, cdf.png,
    tornado.png), put in place in one step like a sweep's folder."""
    from sizing.files import write_folder
    from sizing.report import figures
    from sizing.report.document import write_csv

    doc = result.to_json()

    def fill(tmp: Path) -> None:
        (tmp / "uncertainty.json").write_text(json.dumps(doc, indent=1))
        write_csv(tmp / "samples.csv", result.rows)
        figures.uncertainty_cdfs(doc).savefig(tmp / "cdf.png", dpi=110)
        figures.tornado(doc).savefig(tmp / "tornado.png", dpi=110)

    return write_folder(Path(out_dir) / "uncertainty", result.spec.name, fill)


def load_written(out_dir: str | Path) -> list[dict]:
    root = Path(out_dir) / "uncertainty"
    if not root.is_dir():
        return []
    return [
        json.loads(p.read_text()) for p in sorted(root.glob("*/uncertainty.json")) if not p.parent.name.startswith(".")
    ]


def summary_rows(doc: dict) -> list[dict]:
    """One row per headline number: the statistic, its sampling error, the nominal."""
    st = doc["statistics"]
    rows = []
    for m, v in st["metrics"].items():
        rows.append(
            {
                "quantity": m,
                "nominal": doc["nominal"].get(m),
                "p10": v["p10"],
                "p50": v["p50"],
                "p90": v["p90"],
                "mean": v["mean"],
                "se_mean": v["se_mean"],
                "n": v["n"],
            }
        )
    for what, key in (("feasible (fraction)", "feasible"), ("meets requirement (probability)", "meets_requirement")):
        if key in st:
            rows.append(
                {
                    "quantity": what if key == "feasible" else f"{what}, <= {doc['requirement_days']:g} d",
                    "nominal": None,
                    "p10": None,
                    "p50": None,
                    "p90": None,
                    "mean": st[key]["p"],
                    "se_mean": st[key]["se"],
                    "n": st["flown"],
                }
            )
    return rows


def spec_document(spec: UncertaintySpec) -> dict:
    """What the file says, as data (the cache key's part; the file's path and comments are not)."""
    from sizing.results import jsonable

    doc = dataclasses.asdict(spec)
    doc.pop("path")
    return jsonable(doc)


def default_specs(catalog_dir: str | Path, catalog, bases) -> list[UncertaintySpec]:
    """The uncertainty files of the catalog folder marked ``in_default_report`` whose base
    is one of ``bases`` (the scenarios a report solves); only those are read and checked."""
    from sizing.files import read_toml

    out = []
    for p in uncertainty_paths(catalog_dir):
        _, data = read_toml(p, "an uncertainty file")
        if data.get("in_default_report") and data.get("base") in set(bases):
            out.append(load_uncertainty(p, catalog, catalog_dir))
    return out
