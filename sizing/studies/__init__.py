"""One module per study kind; :func:`run` dispatches a scenario to its solver.

A study takes a validated scenario and catalog and returns a
:class:`~sizing.results.StudyResult`. Bad input raises
:class:`~sizing.errors.InputError`; an infeasible design is a result with status
``infeasible`` and its binding constraints; a solver failure is a result with status
``error`` (or a :class:`~sizing.errors.SolverError`, which :func:`run` folds into one).
Any other failure inside a study is also an ``error`` result, with its reason and where it
was raised: a value the validation lets through never ends in a traceback.
"""

from __future__ import annotations

import importlib
import time
import traceback
from pathlib import Path
from typing import Callable

from sizing.catalog import Catalog
from sizing.errors import InputError, SolverError
from sizing.results import StudyResult
from sizing.scenario import Scenario, check_scenario

SOLVERS: dict[str, str] = {"escape": "escape", "lps": "lps", "lunar": "lunar", "sizing": "design"}
"""The module of :mod:`sizing.studies` whose ``solve`` solves each scenario kind, imported when a
study of its kind runs: a study that starts from another's result (an LPS chain from a lunar
transfer, a transfer from a chain) runs it through :func:`run`, which so depends on no
study module at import."""


def solver(kind: str, scn: Scenario | None = None) -> Callable[..., StudyResult] | None:
    """The ``solve`` function of study kind ``kind``, or None for a kind with no study; a
    sizing to a probability (``[objective] probability``) is :mod:`sizing.studies.robust`'s."""
    module = SOLVERS.get(kind)
    if module == "design" and scn is not None and scn.objective.probability > 0:
        module = "robust"
    return importlib.import_module(f"sizing.studies.{module}").solve if module else None


def run(scn: Scenario, cat: Catalog, **options) -> StudyResult:
    """Solve one scenario; never raises for solver trouble (InputError still propagates,
    also for a scenario made in Python with a value its file could not hold)."""
    check_scenario(scn, cat)
    t0 = time.perf_counter()
    solve = solver(scn.kind, scn)
    if solve is None:
        return StudyResult(scn.name, scn.kind, "error", message=f"study kind {scn.kind!r} is not implemented yet")
    try:
        res = solve(scn, cat, **options)
    except SolverError as exc:
        res = StudyResult(scn.name, scn.kind, "error", message=str(exc))
    except InputError:
        raise
    except Exception as exc:  # noqa: BLE001 - every other failure is an answer with its reason
        res = StudyResult(scn.name, scn.kind, "error", message=internal_failure(exc))
    res.wall_s = time.perf_counter() - t0
    return res


def internal_failure(exc: BaseException) -> str:
    """One line for a failure inside a study: what was raised and the last frame of the
    project's code it came from (``formulations/core/propagate.py:68``)."""
    where = ""
    for f in reversed(traceback.extract_tb(exc.__traceback__)):
        parts = Path(f.filename).parts
        roots = [i for i, part in enumerate(parts) if part in ("sizing", "formulations")]
        if roots and "site-packages" not in parts:
            where = f" (at {'/'.join(parts[roots[-1] :])}:{f.lineno})"
            break
    text = " ".join(str(exc).split()) or "no message"
    return f"internal failure: {type(exc).__name__}: {text}{where}"
