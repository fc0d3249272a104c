"""What a baseline check is written with: :class:`CheckSet` registers a module's checks,
:class:`Context` gives them the catalog and the studies they read, :class:`Outcome` is what
each returns. The reconciliation that runs them is :mod:`sizing.baselines`; the checks are
the other modules of this package."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable

from sizing.catalog import Catalog

TOLERANCE = {"closed": 0.02, "simulated": 0.10, "input": 1e-9}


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
    anything runs (:func:`sizing.baselines.needed_studies`); :meth:`Context.study` refuses a study the running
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
    """The studies the running check declares (set by :func:`sizing.baselines.reconcile_one`; None outside a check)."""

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
        (:func:`sizing.baselines.solve_needed` solves what the checks read, before they run).

        Raises:
            NotEvaluated: this run has no result for ``name``.
            UndeclaredStudy: the running check does not name ``name`` in its studies.
        """
        if self.reading is not None and name not in self.reading:
            raise UndeclaredStudy(f"reads study {name!r}, which the check does not declare")
        if name not in self.results:
            raise NotEvaluated(name)
        return self.results[name]
