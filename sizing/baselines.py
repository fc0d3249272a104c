"""Baseline reconciliation: every number of the papers we check, against the model.

Each id of ``data/baselines.csv`` gets one :class:`Record` ``{id, paper, model, unit,
rel_dev, status, note}``. A check is a function registered with :func:`check` that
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
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from typing import Any, Callable

from sizing.catalog import Baseline, Catalog

TOLERANCE = {"closed": 0.02, "simulated": 0.10, "input": 1e-9}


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
        return {"id": self.id, "paper": self.paper, "model": self.model, "unit": self.unit,
                "rel_dev": self.rel_dev, "status": self.status, "note": self.note}


@dataclass(frozen=True)
class Check:
    id: str
    kind: str
    fn: Callable[["Context"], Outcome]
    issue: str = ""


REGISTRY: dict[str, Check] = {}
PENDING: dict[str, str] = {}
"""Ids not modelled yet, with the issue that will model them."""


def check(id_: str, kind: str = "closed"):
    """Register a baseline check: ``@check("esc.dv_spiral_500km", "closed")``."""
    if kind not in TOLERANCE:
        raise ValueError(kind)

    def deco(fn):
        if id_ in REGISTRY:
            raise ValueError(f"baseline {id_} registered twice")
        REGISTRY[id_] = Check(id_, kind, fn)
        return fn

    return deco


def pending(issue: str, *ids: str) -> None:
    """Declare ids that a later issue models (reported ``open`` with that pointer)."""
    for i in ids:
        PENDING[i] = issue


@dataclass
class Context:
    """What checks share: the catalog, and a memo so that each study is computed once."""

    catalog: Catalog
    memo: dict[str, Any] = field(default_factory=dict)
    results: dict[str, Any] = field(default_factory=dict)
    """Study results by scenario name (the report passes its own, so nothing is solved twice)."""

    def cached(self, key: str, make: Callable[[], Any]) -> Any:
        if key not in self.memo:
            self.memo[key] = make()
        return self.memo[key]

    def computed(self, name: str) -> bool:
        """True when the result of ``name`` is already at hand (nothing is solved to tell)."""
        return name in self.results.keys()

    def in_default_run(self, name: str) -> bool:
        """Whether a shipped scenario belongs to the default run (long studies may not)."""
        from sizing.scenario import load_scenarios

        (scn,) = load_scenarios(self.catalog.root, self.catalog, [name])
        return scn.in_default_report

    def study(self, name: str):
        """The result of a shipped scenario of the catalog folder, solved once."""
        if name not in self.results:
            from sizing import studies
            from sizing.scenario import load_scenarios

            (scn,) = load_scenarios(self.catalog.root, self.catalog, [name])
            self.results[name] = studies.run(scn, self.catalog, upstream=_Upstream(self))
        return self.results[name]


class _Upstream:
    """Studies another study starts from, solved once through the context."""

    def __init__(self, ctx: Context):
        self.ctx = ctx

    def __contains__(self, name: str) -> bool:
        return True

    def __getitem__(self, name: str):
        return self.ctx.study(name)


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
    chk = REGISTRY.get(b.id)
    if chk is None:
        where = PENDING.get(b.id)
        note = f"not modelled yet ({where})" if where else "not modelled yet"
        return Record(b.id, b.value, None, b.unit, None, "open", note)
    try:
        out = chk.fn(ctx)
    except Exception as exc:  # a failing check is reported, not fatal to the table
        return Record(b.id, b.value, None, b.unit, None, "open",
                      f"check failed: {type(exc).__name__}: {exc}", chk.kind)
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
    return Record(b.id, b.value, model, b.unit, None if dev is None else round(dev, 6), status,
                  out.note, chk.kind)


def reconcile(catalog: Catalog, ctx: Context | None = None) -> list[Record]:
    """One record per baseline id, in file order."""
    # Importing the check modules registers their checks.
    from sizing import baseline_checks  # noqa: F401

    ctx = ctx or Context(catalog)
    return [reconcile_one(b, ctx) for b in catalog.baselines.values()]


def counts(records: list[Record]) -> dict[str, int]:
    out = {"reproduced": 0, "explained": 0, "open": 0}
    for r in records:
        out[r.status] += 1
    return out
