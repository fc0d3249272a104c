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
from dataclasses import dataclass, field
from typing import Any, Callable

from sizing.catalog import Baseline, Catalog

TOLERANCE = {"closed": 0.02, "simulated": 0.10, "input": 1e-9}
STATUSES = ("reproduced", "explained", "open", "not evaluated")


class NotEvaluated(Exception):
    """A check needs the result of a study that this run does not solve."""

    def __init__(self, name: str):
        super().__init__(name)
        self.name = name


@dataclass(frozen=True)
class Outcome:
    """What a check returns.

    Attributes:
        model: the model's value in the baseline's unit (a number or a text).
        note: how it was computed; when the paper differs, why (with the numbers).
        explained: the note holds a computed reason for a deviation beyond tolerance.
    """

    model: Any
    note: str = ""
    explained: bool = False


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


@dataclass(frozen=True)
class Check:
    id: str
    kind: str
    fn: Callable[["Context"], Outcome]
    studies: tuple[str, ...] = ()
    """The shipped scenarios whose results the check reads (:meth:`Context.study`)."""


class CheckSet:
    """The checks of one module: ``check = CheckSet()``, then
    ``@check("esc.perigee28_days", "simulated", studies=("escape-perigee-28cells",))``.

    A check names the studies it reads, so that what a reconciliation needs is known before
    anything runs (:func:`needed_studies`); :meth:`Context.study` refuses a study the running
    check did not name."""

    def __init__(self) -> None:
        self.checks: dict[str, Check] = {}

    def __call__(self, id_: str, kind: str = "closed", studies: tuple[str, ...] = ()):
        if kind not in TOLERANCE:
            raise ValueError(kind)

        def deco(fn):
            if id_ in self.checks:
                raise ValueError(f"baseline {id_} registered twice")
            self.checks[id_] = Check(id_, kind, fn, tuple(studies))
            return fn

        return deco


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


class UndeclaredStudy(Exception):
    """A check read a study it does not name in its ``studies`` (a bug in the check)."""


@dataclass
class Context:
    """What checks share: the catalog, the solved studies they read, and a memo so that each
    value derived from them is computed once."""

    catalog: Catalog
    memo: dict[str, Any] = field(default_factory=dict)
    results: dict[str, Any] = field(default_factory=dict)
    """Study results by scenario name (the report passes its own, so nothing is solved twice)."""
    store: Any = None
    """A :class:`sizing.cache.StudyCache` that keeps costly check values computed from
    cached studies (keyed by the studies' keys), or None."""
    reading: tuple[str, ...] | None = None
    """The studies the running check declares (set by :func:`reconcile_one`; None outside a check)."""

    def cached(self, key: str, make: Callable[[], Any], study: str | None = None) -> Any:
        """``make()`` once per run; when it derives from study ``study`` only, once per that
        study's result (kept in :attr:`store`)."""
        if key not in self.memo:
            r = self.results.get(study) if study else None
            if self.store is not None and r is not None and getattr(r, "key", ""):
                self.memo[key] = self.store.memo(("check", key, r.key), make)
            else:
                self.memo[key] = make()
        return self.memo[key]

    def computed(self, name: str) -> bool:
        """True when the result of ``name`` is already at hand (nothing is solved to tell)."""
        return name in self.results.keys()

    def scenario(self, name: str):
        """Shipped scenario ``name`` as its TOML gives it (read, never solved)."""
        from sizing.scenario import load_scenarios

        (scn,) = load_scenarios(self.catalog.root, self.catalog, [name])
        return scn

    def in_default_run(self, name: str) -> bool:
        """Whether a shipped scenario belongs to the default run (long studies may not)."""
        return self.scenario(name).in_default_report

    def study(self, name: str):
        """The result of shipped scenario ``name``, from ``results``: nothing is solved here
        (:func:`solve_needed` solves what the checks read, before they run).

        Raises:
            NotEvaluated: this run has no result for ``name``.
            UndeclaredStudy: the running check does not name ``name`` in its studies.
        """
        if self.reading is not None and name not in self.reading:
            raise UndeclaredStudy(f"reads study {name!r}, which the check does not declare")
        if name not in self.results:
            raise NotEvaluated(name)
        return self.results[name]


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
