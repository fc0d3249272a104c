"""The suite from Python: the functions the ``sizing`` command calls, with tables as pandas
DataFrames.

    >>> from sizing import api
    >>> cat = api.catalog("data")
    >>> scn = api.scenario("escape-spiral-20w", cat, **{"strategy.power_W": 25.0})
    >>> res = api.solve(scn, cat)
    >>> res.status, res.summary["escape_days"]
    >>> res.schedule.head()          # one row per orbit, SI, units in the column names
    >>> api.catalog_table(cat, "thrusters")   # a catalog table as the models read it

A scenario made here is checked by the same rules as a scenario file before it is solved
(bad values raise :class:`~sizing.errors.InputError`, naming ``section.key``).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd

from sizing.catalog import KEYED_TABLES, Catalog, load_catalog
from sizing.results import StudyResult
from sizing.scenario import Scenario, check_scenario, load_scenarios


def catalog(folder: str | Path = "data") -> Catalog:
    """The validated catalog of ``folder`` (its CSV files and ``scenarios/``)."""
    return load_catalog(folder)


CATALOG_TABLES = ("components",) + KEYED_TABLES
"""The catalog's tables, by their :class:`~sizing.catalog.Catalog` names."""


def catalog_table(cat: Catalog, name: str) -> pd.DataFrame:
    """Catalog table ``name`` (one of :data:`CATALOG_TABLES`) as a DataFrame of the validated
    records the models read: SI, units in the column names (``thrust_nom_N``, ``energy_J``;
    the CSV's mN, mg/s, W h and kJ converted), one row per record in file order."""
    if name not in CATALOG_TABLES:
        raise KeyError(f"no catalog table {name!r}; expected one of {', '.join(CATALOG_TABLES)}")
    records = getattr(cat, name)
    rows = records if name == "components" else tuple(records.values())
    return pd.DataFrame([dataclasses.asdict(r) for r in rows])


def scenario(name: str, cat: Catalog, **changes: Any) -> Scenario:
    """Shipped scenario ``name`` of ``cat``'s folder, with ``{"section.key": value}`` changes
    (the keys of ``sizing scenarios --keys``), checked."""
    from sizing.sweep import apply

    (scn,) = load_scenarios(cat.root, cat, [name])
    scn = apply(scn, changes)
    check_scenario(scn, cat)
    return scn


@dataclass
class Result:
    """A solved study: ``status``, ``summary`` (a dict, units in the keys) and its tables."""

    study: StudyResult

    @property
    def status(self) -> str:
        return self.study.status

    @property
    def summary(self) -> dict[str, Any]:
        return self.study.summary

    @property
    def message(self) -> str:
        return self.study.message

    @property
    def schedule(self) -> pd.DataFrame | None:
        """Per-orbit (or per-point) arrays of an Earth-escape study, one row each."""
        s = self.study.schedule
        return None if s is None else pd.DataFrame(s)

    @property
    def nodes(self) -> pd.DataFrame | None:
        """Every collocation point of a lunar transfer (synodic frame, DU and DU/TU)."""
        n = self.study.sections.get("nodes")
        return None if n is None else pd.DataFrame(n)

    @property
    def budgets(self) -> pd.DataFrame | None:
        """Mass, volume and power budgets: used, limit and margin per row (the mass also has
        its current best estimate ``cbe`` and growth ``allowance``; ``used`` is their sum)."""
        b = self.study.sections.get("budgets")
        return None if not b else pd.DataFrame.from_dict(b, orient="index").rename_axis("budget")

    @property
    def bill_of_materials(self) -> pd.DataFrame | None:
        """A sizing design's bill of materials (one row per line; masses in kg, volumes in U),
        or None for other studies."""
        bom = self.study.sections.get("bill_of_materials")
        return None if not bom else pd.DataFrame(bom)

    @property
    def binding(self) -> pd.DataFrame:
        """The constraints that bind (or break) the design, with their excess."""
        cols = ["constraint", "used", "limit", "unit", "excess", "where"]
        return pd.DataFrame([b.to_json() for b in self.study.binding], columns=cols)

    def to_json(self) -> dict[str, Any]:
        """The document ``sizing solve --format json`` prints."""
        return self.study.to_json()


def baselines(cat: Catalog, results: dict[str, Any] | None = None, progress=lambda s: None) -> pd.DataFrame:
    """The baseline reconciliation as a DataFrame, one row per id of ``baselines.csv``
    (``id, paper, model, unit, rel_dev, status, note``), from ``results`` (study results by
    scenario name, :attr:`Result.study`) or, when None, from the studies the checks read,
    solved here first (``sizing baselines`` does the same). A check whose study is missing
    from ``results`` is ``not evaluated``."""
    from sizing import baselines as B

    if results is None:
        results = B.solve_needed(cat, progress=progress)
    records = B.reconcile(cat, B.Context(cat, results=dict(results)))
    return pd.DataFrame([r.to_json() for r in records]).set_index("id")


def sweep(path: str | Path, cat: Catalog, workers: int = 2, progress=lambda s: None) -> pd.DataFrame:
    """Run the sweep file ``path`` (as ``sizing sweep``) on ``workers`` local processes and
    return its rows as a DataFrame (:attr:`sizing.sweep.SweepResult.frame`)."""
    from sizing.sweep import load_sweep, run_sweep

    spec = load_sweep(path, cat, cat.root)
    return run_sweep(spec, cat.root, workers=workers, progress=progress).frame


def solve(scn: Scenario | str, cat: Catalog, progress=lambda s: None) -> Result:
    """Solve a scenario (or the shipped one of that name) with the studies the command uses."""
    from sizing import studies

    if isinstance(scn, str):
        scn = scenario(scn, cat)
    return Result(studies.run(scn, cat, progress=progress))
