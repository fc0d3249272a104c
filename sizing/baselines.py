"""Baseline reconciliation: every number of the papers we check, against the model.

Each id of ``data/baselines.csv`` gets one :class:`Record` ``{id, paper, model, unit,
rel_dev, status, note}``. A check is a function registered in a :class:`CheckSet` that
computes the model's value from the catalog and the formulations (never from the paper's
number) and may give the computed reason why the paper's number differs.

Status rules:

* ``reproduced``: within 2 % for closed-form results (``kind="closed"``), 10 % for
  simulated or optimized ones (``kind="simulated"``); a range in the paper (``4-5``)
  must contain the model; an ``input`` is a number the model takes as given, and is
  checked against the catalog or constant the model actually uses.
* ``explained``: outside tolerance, and the check's note gives a computed bound or the
  reconciling input (tests assert each of those calculations).
* ``open``: outside tolerance with no explanation, or not modelled yet.
* ``not evaluated``: the check needs a study that this run did not solve (a report of
  the scenarios asked for solves nothing else); counted apart, never as open.
"""

from __future__ import annotations

import functools
import math
import re
from dataclasses import dataclass
from typing import Any, Callable

from sizing.baseline_checks.framework import (  # noqa: F401 - the checks' vocabulary, re-exported
    TOLERANCE,
    Check,
    CheckSet,
    Context,
    NotEvaluated,
    Outcome,
    UndeclaredStudy,
)
from sizing.catalog import Baseline, Catalog

STATUSES = ("reproduced", "explained", "open", "not evaluated")


@dataclass(frozen=True)
class Record:
    id: str
    paper: str
    model: Any
    unit: str
    rel_dev: float | None
    status: str
    note: str
    kind: str = ""

    def to_json(self) -> dict:
        return {
            "id": self.id,
            "paper": self.paper,
            "model": self.model,
            "unit": self.unit,
            "rel_dev": self.rel_dev,
            "status": self.status,
            "note": self.note,
        }


@functools.cache
def registry() -> dict[str, Check]:
    """Every check, by baseline id, from the check modules :mod:`sizing.baseline_checks` lists
    (gathered once: the modules' check sets are fixed when they are imported)."""
    from sizing.baseline_checks import CHECK_SETS

    out: dict[str, Check] = {}
    for checks in CHECK_SETS:
        for id_, chk in checks.checks.items():
            if id_ in out:
                raise ValueError(f"baseline {id_} registered twice")
            out[id_] = chk
    return out


def needed_studies() -> tuple[str, ...]:
    """The shipped scenarios some check reads, sorted."""
    return tuple(sorted({name for chk in registry().values() for name in chk.studies}))


def solve_needed(catalog: Catalog, progress: Callable[[str], None] = lambda s: None) -> dict[str, Any]:
    """Solve the studies the checks read (:func:`needed_studies`) that belong to the default
    run, with the ones they start from, in dependency order; the checks of the others say
    they are not in this run. Returns the results by scenario name."""
    from sizing import studies
    from sizing.scenario import load_scenarios
    from sizing.studies.dispatch import with_dependencies

    wanted = [s for s in load_scenarios(catalog.root, catalog, list(needed_studies())) if s.in_default_report]
    results: dict[str, Any] = {}
    for scn in with_dependencies(wanted, catalog):
        progress(f"  solving {scn.name} for the baselines ...")
        results[scn.name] = studies.run(scn, catalog, upstream=results)
    return results


def parse_paper(value: str) -> float | tuple[float, float] | str:
    """The paper's value: a number, a (lo, hi) range for ``a-b``, or the text itself."""
    text = value.strip()
    try:
        return float(text)
    except ValueError:
        pass
    m = re.fullmatch(r"(-?[\d.]+)\s*-\s*([\d.]+)", text)
    if m:
        return float(m.group(1)), float(m.group(2))
    return text


def deviation(paper, model) -> float | None:
    """Relative deviation of the model from the paper (0 inside a paper's range)."""
    if isinstance(model, bool) or not isinstance(model, (int, float)) or model is None:
        return None
    if isinstance(paper, tuple):
        lo, hi = paper
        if lo <= model <= hi:
            return 0.0
        ref = lo if model < lo else hi
        return (model - ref) / ref
    if isinstance(paper, float):
        if paper == 0:
            return float(model)
        return (model - paper) / paper
    return None


def reconcile_one(b: Baseline, ctx: Context) -> Record:
    chk = registry().get(b.id)
    if chk is None:
        return Record(b.id, b.value, None, b.unit, None, "open", "not modelled yet")
    ctx.reading = chk.studies
    try:
        out = chk.fn(ctx)
    except NotEvaluated as exc:
        return Record(
            b.id,
            b.value,
            None,
            b.unit,
            None,
            "not evaluated",
            f"not evaluated in this run: needs {exc.name} (run the full report, or add --scenario {exc.name})",
            chk.kind,
        )
    except Exception as exc:  # a failing check is reported, not fatal to the table
        return Record(b.id, b.value, None, b.unit, None, "open", f"check failed: {type(exc).__name__}: {exc}", chk.kind)
    finally:
        ctx.reading = None
    paper = parse_paper(b.value)
    model = out.model
    if isinstance(model, float) and not math.isfinite(model):
        model = None
    dev = deviation(paper, model)
    if isinstance(paper, str):
        ok = str(model) == paper
    else:
        ok = dev is not None and abs(dev) <= TOLERANCE[chk.kind] + 1e-12
    if ok:
        status = "reproduced"
    elif out.explained:
        status = "explained"
    else:
        status = "open"
    if isinstance(model, float):
        model = float(f"{model:.6g}")
    return Record(b.id, b.value, model, b.unit, None if dev is None else round(dev, 6), status, out.note, chk.kind)


def reconcile(catalog: Catalog, ctx: Context | None = None) -> list[Record]:
    """One record per baseline id, in file order."""
    ctx = ctx or Context(catalog)
    return [reconcile_one(b, ctx) for b in catalog.baselines.values()]


def counts_text(c: dict[str, int]) -> str:
    """``12 reproduced, 3 explained, 1 open`` (and the ones this run did not evaluate)."""
    text = f"{c['reproduced']} reproduced, {c['explained']} explained, {c['open']} open"
    return text + (f", {c['not evaluated']} not evaluated in this run" if c.get("not evaluated") else "")


def counts(records: list[Record]) -> dict[str, int]:
    out = dict.fromkeys(STATUSES, 0)
    for r in records:
        out[r.status] += 1
    return out
