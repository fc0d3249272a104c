"""Shared fixtures. Every test carries exactly one of the markers unit, solver, slow."""

from __future__ import annotations

import atexit
import os
import shutil
import tempfile
from pathlib import Path

import pytest

# a lunar solve resumes from a checkpoint of the same study and code (sizing.transfer_checkpoint):
# the suite keeps its own, never one a run outside it left in the user's cache
os.environ["SIZING_CHECKPOINTS"] = tempfile.mkdtemp(prefix="sizing-test-checkpoints-")
atexit.register(shutil.rmtree, os.environ["SIZING_CHECKPOINTS"], True)

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "data"
MARKERS = {"unit", "solver", "slow"}


# Every default scenario is solved on the second core while the tests run on the first: the
# session starts a background process at once, and the tests that need every result run
# last. A test that asks for a scenario the background has not started solves it itself
# (and the background leaves it); one it has started is waited for.
NEEDS_ALL = {"solved_results", "baseline_context", "baseline_records", "records", "background"}
"""Fixtures through which a test may ask for every default scenario's result (or, ``background``,
for a computation registered with :func:`in_background`)."""


def pytest_collection_modifyitems(config, items):
    for item in items:
        found = MARKERS & {m.name for m in item.iter_markers()}
        if len(found) != 1:
            raise pytest.UsageError(f"{item.nodeid}: needs exactly one of {sorted(MARKERS)}, has {sorted(found)}")
    late = [_needs_all(item) for item in items]
    # stable: the other tests keep their order and run while the background solves
    items[:] = [it for it, need in zip(items, late) if not need] + [it for it, need in zip(items, late) if need]


def _needs_all(item) -> bool:
    return bool(NEEDS_ALL & set(getattr(item, "fixturenames", ())))


def pytest_collection_finish(session):
    # after deselection (-m, -k): only a run that has such a test starts the solves
    if not session.config.option.collectonly and any(_needs_all(it) for it in session.items):
        _start_background()


class _Background:
    """One spawned process (as the report's pool, :func:`sizing.studies.dispatch.process_pool`)
    solving scenarios one at a time, in the order given, fed by a thread so that a scenario
    not started yet can still be taken back (:meth:`claim`). A multiprocessing pool, so that a
    session ending early can terminate a solve still running."""

    def __init__(self, scenarios, tasks=None, early=None):
        import multiprocessing
        import threading

        self.pool = multiprocessing.get_context("spawn").Pool(1, initializer=_quiet)
        self.lock = threading.Lock()
        self.todo = list(scenarios)
        # {key: (function, args)} run after the scenarios, in this order: the computations test
        # modules registered (in_background), claimed by key (claim_task), then the report's
        # trade cases (waited for by key, wait_tasks)
        self.tasks = dict(tasks or {})
        # {key: (function, args)} run before the scenarios: computations a test in the middle of
        # the run asks for, which this core would otherwise wait for
        self.early = dict(early or {})
        self.tasks_started: dict = {}
        self.started: dict = {}
        self.stopped = False
        # the session's cache made here, not first in the feeder thread beside a test
        self.args = (str(DATA), study_cache(), cache_solvers())
        self.feeder = threading.Thread(target=self._feed, daemon=True)
        self.feeder.start()

    def _feed(self) -> None:
        from sizing.studies import dispatch

        while True:
            with self.lock:
                if self.stopped or not (self.todo or self.tasks or self.early):
                    return
                if self.early:
                    key = next(iter(self.early))
                    func, args = self.early.pop(key)
                    pending = self.tasks_started[key] = self.pool.apply_async(func, args)
                elif self.todo:
                    scn = self.todo.pop(0)
                    pending = self.pool.apply_async(dispatch.solve_after_earlier, (scn, *self.args))
                    self.started[scn.name] = (scn, pending)
                else:
                    key = next(iter(self.tasks))  # in the order registered: the order the tests ask
                    func, args = self.tasks.pop(key)
                    pending = self.tasks_started[key] = self.pool.apply_async(func, args)
            pending.wait()

    def wait_tasks(self, keys) -> None:
        """Wait for those of the tasks ``keys`` under way, results unused (a failure shows when the
        caller computes it again), and take back those not started (the caller computes them)."""
        with self.lock:
            for key in keys:
                self.tasks.pop(key, None)
                self.early.pop(key, None)
            under_way = [self.tasks_started[key] for key in keys if key in self.tasks_started]
        for pending in under_way:
            pending.wait()

    def claim(self, name: str):
        """``(scenario, result)`` of ``name`` if the background has started it (waited for);
        None if not, and then it never will: the caller solves it."""
        with self.lock:
            if name not in self.started:
                self.todo = [s for s in self.todo if s.name != name]
                return None
            scn, pending = self.started[name]
        return scn, pending.get()

    def claim_task(self, key: str):
        """``(True, result)`` of a registered task the background has started (waited for);
        ``(False, None)`` if not, and then it never will: the caller computes it."""
        with self.lock:
            if key not in self.tasks_started:
                self.tasks.pop(key, None)
                self.early.pop(key, None)
                return False, None
            pending = self.tasks_started[key]
        return True, pending.get()

    def names(self) -> list[str]:
        with self.lock:
            return list(self.started)

    def keys(self) -> list:
        """Keys of every task, started or not."""
        with self.lock:
            return [*self.tasks_started, *self.early, *self.tasks]

    def close(self) -> None:
        with self.lock:
            self.stopped = True
            done = all(p.ready() for p in [*(p for _, p in self.started.values()), *self.tasks_started.values()])
        if done:
            self.pool.close()
        else:
            self.pool.terminate()  # a session ended early: do not wait minutes for a solve
        self.pool.join()


_BACKGROUND: list = []


def _quiet() -> None:
    """The background's progress lines would interleave with pytest's: they go nowhere (a
    failure still comes back with its result)."""
    import os

    fd = os.open(os.devnull, os.O_WRONLY)
    os.dup2(fd, 2)


def _start_background() -> None:
    from sizing.catalog import load_catalog
    from sizing.scenario import load_scenarios
    from sizing.studies import dispatch

    cat = load_catalog(DATA)
    default = [s for s in load_scenarios(DATA, cat) if s.in_default_report]
    # the costliest first: the tests that ask for them by name come late in the run
    todo = dispatch.in_dependency_order(sorted(default, key=dispatch.expected_cost, reverse=True))
    if todo:
        # the report's trade cases last: only the last tests need them
        _BACKGROUND.append(_Background(todo, {**_TASKS, **_report_tasks(default), **_LATE_TASKS}, _EARLY_TASKS))


_EARLY_TASKS: dict = {}
_TASKS: dict = {}
_LATE_TASKS: dict = {}


def in_background(key: str, func, *args, late: bool = False, early: bool = False) -> None:
    """Register a computation a test module will ask for by ``key`` (:func:`from_background`),
    at its import (collection comes before the background starts): the background runs it on
    its core after the scenarios and before the report's trade cases (which only the last
    tests need), where it would otherwise idle while this core computes it. ``func`` is a module
    function and its result picklable. A ``late`` one (read only by the session's last tests,
    through the ``background`` fixture) runs after the report's trade cases, so that the tests
    before those do not wait for it; an ``early`` one (read by a test in the middle of the
    run, which would otherwise wait for it) before the scenarios."""
    (_LATE_TASKS if late else _EARLY_TASKS if early else _TASKS)[key] = (func, args)


def from_background(key: str):
    """The result of a registered computation: the background's if it has started it, else
    computed here (and the background leaves it)."""
    if _BACKGROUND:
        started, result = _BACKGROUND[0].claim_task(key)
        if started:
            return result
    func, args = {**_EARLY_TASKS, **_TASKS, **_LATE_TASKS}[key]
    return func(*args)


@pytest.fixture(scope="session")
def background():
    """:func:`from_background` for a test that reads a registered computation of minutes: the
    test runs with the last ones, by when the background has computed it on its core."""
    return from_background


REPORT_TASK = "report trade case "
"""How the keys of the report's trade-case tasks begin (:func:`_report_tasks`)."""


def _report_tasks(default) -> dict:
    """The default report's battery-size trade cases (seed 000 Fig. 13) as background tasks,
    called as the report's own tasks call them (:func:`sizing.report.run.solve_studies`), into
    the session's cache, results unused: two to three minutes of perigee solves that the
    full-report test finds there instead of making them last."""
    from sizing.report import run
    from sizing.studies import escape

    per = next((s for s in default if s.name == run.TRADE_SCENARIO), None)
    if per is None:
        return {}
    return {
        f"{REPORT_TASK}{k}": (
            run._trade_case,
            (per, str(DATA.resolve()), case, None, study_cache(), cache_solvers(), False),
        )
        for k, case in enumerate(escape.TRADE_CASES)
    }


def pytest_sessionfinish(session, exitstatus):
    for bg in _BACKGROUND:
        bg.close()


@pytest.fixture(scope="session")
def catalog():
    from sizing.catalog import load_catalog

    return load_catalog(DATA)


_SOLVED: dict = {}


def solved(catalog, name: str):
    """A shipped scenario's result, solved once per test session (here, or by the background)."""
    if name not in _SOLVED and _BACKGROUND:
        got = _BACKGROUND[0].claim(name)
        if got is not None:
            _SOLVED[name] = got
    if name not in _SOLVED:
        from sizing.scenario import load_scenarios
        from sizing.studies import dispatch

        (scn,) = load_scenarios(DATA, catalog, [name])
        # through the session's study cache, so that every result has its key and catalog reads
        _SOLVED[name] = (
            scn,
            dispatch.solve_study(
                scn,
                str(DATA),
                lambda s: None,
                upstream=_Upstream(catalog),
                cache=study_cache(),
                solvers=cache_solvers(),
            ),
        )
    return _SOLVED[name]


_CACHE: list = []


def study_cache():
    """The session's study cache (:mod:`sizing.cache`): every study the session solves is
    stored in it, in a temporary folder removed at the end."""
    if not _CACHE:
        from sizing.cache import StudyCache, solver_fingerprint

        folder = tempfile.mkdtemp(prefix="sizing-test-cache-")
        atexit.register(shutil.rmtree, folder, True)
        _CACHE.extend([StudyCache(folder), solver_fingerprint()])
    return _CACHE[0]


def cache_solvers() -> dict:
    study_cache()
    return _CACHE[1]


class _Upstream:
    """Results other studies start from (the LPS fuel budget from a lunar transfer), solved once."""

    def __init__(self, catalog):
        self.catalog = catalog

    def __contains__(self, name):
        return True

    def __getitem__(self, name):
        return solved(self.catalog, name)[1]


@pytest.fixture(scope="session")
def solved_results(catalog):
    """Mapping scenario name -> result, filled lazily and shared by the session."""

    class _Lazy(dict):
        def __missing__(self, name):
            return solved(catalog, name)[1]

        def __contains__(self, name):
            from sizing.scenario import scenario_paths

            return name in {p.stem for p in scenario_paths(DATA)}

        def every_default(self) -> None:
            """Solve every default-report scenario: those the background has not started here,
            while it goes on with its own, then wait for the background's."""
            from sizing.scenario import load_scenarios

            started = set(_BACKGROUND[0].names()) if _BACKGROUND else set()
            names = [s.name for s in load_scenarios(DATA, catalog) if s.in_default_report]
            for name in sorted(names, key=lambda n: n in started):
                solved(catalog, name)

        def so_far(self) -> dict:
            """The results the session has solved until now, and those of the background
            solves (waited for: they are under way, and so are its report trade cases, which
            the report then finds in the session's cache); nothing else is solved to give them."""
            for name in _BACKGROUND[0].names() if _BACKGROUND else ():
                solved(catalog, name)
            if _BACKGROUND:
                bg = _BACKGROUND[0]
                bg.wait_tasks([k for k in bg.keys() if k.startswith(REPORT_TASK)])
            return {name: res for name, (_, res) in _SOLVED.items()}

    return _Lazy()


@pytest.fixture(scope="session")
def baseline_context(catalog, solved_results):
    """The reconciliation's context over every default study of the session; the session's
    study cache keeps what the checks computed themselves from those studies (the dose
    variants: about a minute of AE8/AP8), so that a report on the same cache reuses it."""
    from sizing.baselines import Context

    solved_results.every_default()
    return Context(catalog, results=solved_results, store=study_cache())


@pytest.fixture(scope="session")
def baseline_records(catalog, baseline_context):
    """Every baseline record, from the session's solved studies, by id."""
    from sizing.baselines import reconcile

    return {r.id: r for r in reconcile(catalog, baseline_context)}


@pytest.fixture
def data_copy(tmp_path) -> Path:
    """A private copy of data/ that a test may break."""
    dst = tmp_path / "data"
    shutil.copytree(DATA, dst)
    return dst


@pytest.fixture
def cli(capsys, monkeypatch):
    """Run the sizing command in-process: returns (exit code, stdout, stderr)."""
    from sizing.cli import main

    def run(*args, cwd: Path | None = None):
        if cwd is not None:
            monkeypatch.chdir(cwd)
        code = main([str(a) for a in args])
        out, err = capsys.readouterr()
        return code, out, err

    return run


def edit_csv(path: Path, line: int, column: str, value: str) -> None:
    """Set one cell of a CSV file (line 1 is the header)."""
    import csv

    with path.open(newline="") as fh:
        rows = list(csv.reader(fh))
    col = rows[0].index(column)
    rows[line - 1][col] = value
    with path.open("w", newline="") as fh:
        csv.writer(fh).writerows(rows)


@pytest.fixture(scope="session")
def dask_cluster():
    """One Dask LocalCluster of 2 worker processes for the session's executor tests
    (starting one takes seconds); its scheduler address."""
    from dask.distributed import LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        yield cluster.scheduler_address
