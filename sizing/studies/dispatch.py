"""Solve many scenarios on a process pool, each after the scenarios it starts from.

A scenario depends on the ones it names as its starting point: a lunar transfer on its
``transfer.continue_from``, an LPS study on its ``constellation.transfer_scenario``. The
report gives every scenario's result to the ones that depend on it (``upstream``), so a
transfer is solved once however many studies start from it.

At most ``workers`` studies are in flight; when one ends, the ready study with the longest
chain of dependants behind it goes next (the lunar transfers, whose chain sets the
report's wall time), then the one expected to take longest (``Task.cost``, so that a long
study does not start last and leave the other workers idle), then the order given. Each
study is solved by the same function from the same inputs whichever process runs it, so
the results do not depend on the worker count. ``workers=1`` solves in this process.
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import multiprocessing
import pickle
import sys
import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Mapping

from sizing import scenario_graph
from sizing.results import StudyResult
from sizing.scenario import Scenario
from sizing.scenario_graph import declared_dependencies


def process_pool(workers: int) -> ProcessPoolExecutor:
    """A pool of ``workers`` fresh processes. Spawned, not forked: a forked child inherits
    HiGHS's thread pool without its threads, and its first MIP then waits for them forever
    (seen when the parent had solved a MINLP before forking)."""
    return ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn"))


def dependencies(scn: Scenario, cat=None) -> tuple[str, ...]:
    """Names of the scenarios whose results ``scn`` starts from. Given the catalog ``cat``,
    a transfer with a stored transfer of its problem there starts from that alone
    (:func:`sizing.studies.lunar.solve`), not from its ``continue_from``."""
    if scn.kind == "lunar" and cat is not None and starts_stored(scn, cat):
        return ()
    return declared_dependencies(scn)


def starts_stored(scn: Scenario, cat) -> bool:
    """Whether lunar transfer ``scn`` starts from a stored transfer in ``cat``: of its own
    problem, or the nearest one (:func:`sizing.transfer_store.nearest`)."""
    return stored_start(scn, cat) is not None


def stored_start(scn: Scenario, cat) -> str | None:
    """Which stored transfer lunar transfer ``scn`` starts from, in words; None when none
    (it then starts from its ``continue_from`` or the built-in guess)."""
    from sizing import transfer_store
    from sizing.studies import lunar

    if scn.kind != "lunar" or not scn.transfer.use_stored:
        return None
    cfg = lunar.config(scn, cat)
    path = transfer_store.stored_path(cat.root, cfg)
    if path is not None:
        return f"the stored transfer of its own problem, {path.name}"
    near = transfer_store.nearest(cat.root, cfg)
    return near.describe() if near is not None else None


@dataclass
class Task:
    """One unit of work: a scenario to solve, or another function (the battery trade)."""

    name: str
    fn: Callable[..., Any]
    args: tuple = ()
    after: tuple[str, ...] = ()
    local: bool = False
    """Run in this process even with a pool (a result at hand, not worth a process)."""
    cost: float = 1.0
    """Expected run time (any unit); it orders the ready tasks only."""
    label: str = ""
    """What the progress lines call it beside its name (a study's kind)."""
    result: Any = None
    wall_s: float = 0.0


def _picklable(v) -> bool:
    try:
        pickle.dumps(v)
    except Exception:
        return False
    return True


def portable(res: StudyResult) -> StudyResult:
    """A copy of ``res`` with only what can cross a process boundary: an artifact that
    cannot be pickled is dropped, or, for a dataclass, kept with its unpicklable fields set
    to None (the Pyomo model a solve keeps, whose rules are local functions). The report
    and the studies downstream use the solutions, never the models."""
    keep = {}
    for k, v in res.artifacts.items():
        if not _picklable(v) and dataclasses.is_dataclass(v) and not isinstance(v, type):
            v = dataclasses.replace(
                v, **{f.name: None for f in dataclasses.fields(v) if f.init and not _picklable(getattr(v, f.name))}
            )
        if _picklable(v):
            keep[k] = v
    return dataclasses.replace(res, artifacts=keep)


def _stderr(prefix: str, line: str) -> None:
    print(f"{prefix}{line}", file=sys.stderr, flush=True)


def worker_progress(prefix: str = "") -> Callable[[str], None]:
    """Progress for a pool worker: each line to standard error at once, after ``prefix``."""
    return functools.partial(_stderr, prefix)


@functools.lru_cache(maxsize=4)
def catalog_at(root: str):
    """The catalog of folder ``root``, loaded once per process."""
    from sizing.catalog import load_catalog

    return load_catalog(root)


def study_inputs(scn: Scenario, cat, upstream: Mapping[str, StudyResult], solvers: dict | None, task: str = "study"):
    """The static part of ``scn``'s cache key (:class:`sizing.cache.Inputs`), or None when a
    result it starts from has no key (it did not come through the cache)."""
    from sizing import cache
    from sizing.scenario import load_scenarios

    if solvers is None:
        return None
    ups = {}
    for name in dependencies(scn, cat):
        if name in upstream:
            if not upstream[name].key:
                return None
            ups[name] = upstream[name].key
        else:  # solved inside the study: its scenario is an input, its catalog reads are traced
            (other,) = load_scenarios(cat.root, cat, [name])
            ups[name] = "unsolved " + cache.digest(cache.scenario_document(other))
    if scn.kind in ("lunar", "lps"):
        # a transfer starts from the stored one of its problem, if any (sizing.transfer_store)
        from sizing import transfer_store

        ups["stored transfers"] = transfer_store.folder_digest(cat.root)
    return cache.Inputs(cache.scenario_document(scn), task, ups, cache.source_fingerprint(), solvers)


def solve_study(
    scn: Scenario,
    catalog_root: str,
    progress: Callable[[str], None] | None = None,
    upstream: dict[str, StudyResult] | None = None,
    cache=None,
    solvers: dict | None = None,
    fresh: bool = False,
) -> StudyResult:
    """Solve one scenario from the given upstream results, or take it from ``cache`` (a
    :class:`sizing.cache.StudyCache`; ``solvers`` is :func:`sizing.cache.solver_fingerprint`,
    computed once by the caller). Without ``progress`` (in a pool worker) its progress lines
    go to standard error, named by the scenario, and the result is made :func:`portable`."""
    from sizing import studies
    from sizing.cache import cached_call

    in_worker = progress is None
    if in_worker:
        progress = worker_progress(f"  [{scn.name}] ")
    cat = catalog_at(catalog_root)
    upstream = upstream or {}
    inputs = study_inputs(scn, cat, upstream, solvers) if cache is not None else None
    res, key, origin = cached_call(
        cache,
        inputs,
        cat,
        scn.name,
        lambda c: studies.run(scn, c, upstream=upstream, progress=progress),
        fresh=fresh,
        keep=lambda r: r.status != "error",
        stored=portable,
    )
    res = dataclasses.replace(res, key=key, origin=origin)
    return portable(res) if in_worker else res


_SOLVED_HERE: dict[str, StudyResult] = {}


def solve_after_earlier(scn: Scenario, catalog_root: str, cache=None, solvers: dict | None = None) -> StudyResult:
    """:func:`solve_study` for a one-process pool given scenarios in dependency order:
    each starts from the results this process solved before it (with everything they
    keep, such as a transfer's multipliers), and an upstream not solved yet is solved
    first, here. Returns the result made :func:`portable`."""
    res = solve_study(
        scn, catalog_root, worker_progress(f"  [{scn.name}] "), upstream=_SOLVED_HERE, cache=cache, solvers=solvers
    )
    _SOLVED_HERE[scn.name] = res
    return portable(res)


def with_dependencies(scenarios: list[Scenario], cat) -> list[Scenario]:
    """``scenarios`` and, before them, every scenario they start from (transitively)."""
    from sizing.scenario import load_scenarios

    out = {s.name: s for s in scenarios}
    todo = [d for s in scenarios for d in dependencies(s, cat)]
    while todo:
        name = todo.pop()
        if name not in out:
            (other,) = load_scenarios(cat.root, cat, [name])
            out[name] = other
            todo.extend(dependencies(other, cat))
    return in_dependency_order(list(out.values()), cat)


def in_dependency_order(scenarios: list[Scenario], cat=None) -> list[Scenario]:
    """``scenarios`` reordered so that each comes after those of the list it starts from
    (:func:`dependencies`, given ``cat``; :func:`sizing.scenario_graph.in_dependency_order`).

    Raises:
        ValueError: the scenarios start from each other in a cycle.
    """
    return scenario_graph.in_dependency_order(scenarios, lambda s: dependencies(s, cat))


def _depth(tasks: dict[str, Task]) -> dict[str, int]:
    """Length of the longest chain of tasks waiting on each task."""
    dependants: dict[str, list[str]] = {n: [] for n in tasks}
    for t in tasks.values():
        for a in t.after:
            if a in dependants:
                dependants[a].append(t.name)

    memo: dict[str, int] = {}

    def depth(n: str, seen: frozenset = frozenset()) -> int:
        if n not in memo:
            # a task on a cycle counts its chain until the cycle closes; run_tasks reports the cycle
            memo[n] = 1 + max((depth(d, seen | {n}) for d in dependants[n] if d not in seen | {n}), default=0)
        return memo[n]

    return {n: depth(n) for n in tasks}


@contextlib.contextmanager
def executor(workers: int, scheduler: str | None = None):
    """``(submit, wait_first, slots)``: a local pool of ``workers`` processes, or the Dask
    distributed cluster at ``scheduler`` (its worker threads are the slots). The catalog
    folder (and a study cache) must be readable at the same path on the cluster's workers."""
    if scheduler:
        try:
            from dask.distributed import Client
            from dask.distributed import wait as dask_wait
        except ImportError:
            from sizing.errors import InputError, InputIssue

            raise InputError(
                [
                    InputIssue(
                        "command line",
                        None,
                        "--scheduler",
                        "running on a Dask cluster needs the dask extra: pip install -e '.[dask]'",
                    )
                ]
            ) from None
        with Client(scheduler, timeout=30) as client:
            slots = max(1, sum(client.nthreads().values()))
            yield (
                (lambda fn, *a, **kw: client.submit(fn, *a, pure=False, **kw)),
                (lambda fs: dask_wait(list(fs), return_when="FIRST_COMPLETED").done),
                slots,
            )
    else:
        with process_pool(workers) as pool:
            yield pool.submit, (lambda fs: wait(fs, return_when=FIRST_COMPLETED)[0]), workers


def run_tasks(
    tasks: list[Task],
    *,
    workers: int = 2,
    on_start: Callable[[Task], None] = lambda t: None,
    on_done: Callable[[Task], None] = lambda t: None,
    scheduler: str | None = None,
) -> dict[str, Task]:
    """Run every task once its ``after`` tasks (those in the list) are done; a task's
    function gets ``upstream=`` (the results of its ``after`` tasks by name) when it has
    any. Tasks run on ``workers`` local processes (1: in this process) or on the Dask
    cluster at ``scheduler``, in the same order. Returns the tasks by name with their results."""
    by_name = {t.name: t for t in tasks}
    order = {t.name: i for i, t in enumerate(tasks)}
    depth = _depth(by_name)
    pending = dict(by_name)
    done: dict[str, Task] = {}

    def ready() -> list[Task]:
        r = [t for t in pending.values() if all(a in done or a not in by_name for a in t.after)]
        return sorted(r, key=lambda t: (-depth[t.name], -t.cost, order[t.name]))

    def call_args(t: Task, remote: bool) -> tuple[tuple, dict]:
        up = {a: done[a].result for a in t.after if a in done}
        if remote:
            up = {a: portable(r) if isinstance(r, StudyResult) else r for a, r in up.items()}
        return t.args, ({"upstream": up} if t.after else {})

    def run_here(t: Task) -> None:
        del pending[t.name]
        on_start(t)
        t0 = time.perf_counter()
        args, kw = call_args(t, remote=False)
        t.result = t.fn(*args, **kw)
        t.wall_s = time.perf_counter() - t0
        done[t.name] = t
        on_done(t)

    def next_ready() -> list[Task]:
        r = ready()
        if not r and pending and not running:
            raise ValueError(f"tasks wait on each other: {sorted(pending)}")
        return r

    running: dict[Any, tuple[Task, float]] = {}
    if workers <= 1 and not scheduler:
        while pending:
            run_here(next_ready()[0])
        return done

    with executor(workers, scheduler) as (submit, wait_first, slots):
        while pending or running:
            while any(t.local for t in ready()):
                run_here(next(t for t in ready() if t.local))
            for t in [t for t in next_ready() if not t.local][: slots - len(running)]:
                del pending[t.name]
                on_start(t)
                args, kw = call_args(t, remote=True)
                running[submit(t.fn, *args, **kw)] = (t, time.perf_counter())
            if not running:
                continue
            finished = wait_first(running)
            for fut in finished:
                t, t0 = running.pop(fut)
                t.result = fut.result()
                t.wall_s = time.perf_counter() - t0
                done[t.name] = t
                on_done(t)
    return done


COST = {"lunar": 100.0, "sizing": 5.0}
"""Expected run time of a study by kind, relative to an Earth-escape or LPS study (about
20 s here): a lunar transfer takes minutes, a vehicle sizing about a minute."""


def solves_transfer(scn: Scenario) -> bool:
    """Whether ``scn`` solves a lunar-transfer NLP (minutes): a lunar study, or an LPS chain,
    which solves the transfer again at the sized mass."""
    return scn.kind == "lunar" or (scn.kind == "lps" and scn.constellation.size_satellite)


def expected_cost(scn: Scenario) -> float:
    if scn.kind == "escape" and scn.strategy.kind == "perigee":
        return 2.0
    if solves_transfer(scn):
        return COST["lunar"]
    if scn.kind == "sizing" and scn.objective.probability > 0:
        return 9.0  # two or three sizings and as many flights of every sample (minutes)
    return COST.get(scn.kind, 1.0)


def study_tasks(
    scenarios: list[Scenario],
    catalog_root: str | Path,
    *,
    progress: Callable[[str], None] | None = None,
    solved: Mapping[str, StudyResult] | None = None,
    cache=None,
    solvers: dict | None = None,
    fresh: bool = False,
) -> list[Task]:
    """A task per scenario (those already in ``solved`` return their result). ``progress``
    is for studies solved in this process; pool workers write to standard error. ``cache``,
    ``solvers`` and ``fresh`` go to :func:`solve_study`."""
    root = str(Path(catalog_root).resolve())
    tasks = []
    for scn in scenarios:
        if solved is not None and scn.name in solved:
            tasks.append(Task(scn.name, _given, (solved[scn.name],), local=True, label=scn.kind))
        else:
            fn = functools.partial(solve_study, cache=cache, solvers=solvers, fresh=fresh)
            tasks.append(
                Task(
                    scn.name,
                    fn,
                    (scn, root, progress),
                    after=dependencies(scn, catalog_at(root)),
                    cost=expected_cost(scn),
                    label=scn.kind,
                )
            )
    return tasks


def _given(res: StudyResult, upstream=None) -> StudyResult:
    return res
