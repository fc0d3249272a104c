"""Solver management: one place that finds, configures and runs IPOPT, HiGHS and MindtPy.

* IPOPT is the AMPL executable: ``$SIZING_IPOPT``, else ``ipopt`` on PATH, else the one
  ``tools/install-ipopt.sh`` built into ``tools/bin``. It is registered with Pyomo's
  executable registry so that MindtPy's sub-solver finds it too.
* HiGHS runs in-process through ``highspy`` (Pyomo's ``appsi_highs``).
* MINLPs go to MindtPy (outer approximation) with HiGHS for the MILP master problems and
  IPOPT for the NLP sub-problems.

Every run writes its log to a file, and returns a :class:`SolveResult` with a status of
``optimal``, ``feasible``, ``infeasible`` or ``error``. :func:`require_solution` turns a
failed run into a :class:`~sizing.errors.SolverError` naming the status and the log.
"""

from __future__ import annotations

import contextlib
import io
import logging
import math
import os
import re
import shutil
import signal
import subprocess
import tempfile
import threading
import time
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Mapping

import pyomo.environ as pyo
from pyomo.common import Executable
from pyomo.opt import SolverStatus, TerminationCondition

from sizing.errors import SolverError

PROJECT_ROOT = Path(__file__).resolve().parents[1]
LOCAL_IPOPT = PROJECT_ROOT / "tools" / "bin" / "ipopt"
DEFAULT_LOG_DIR = Path(tempfile.gettempdir()) / "sizing-logs"


class _DropMindtPyDeprecation(logging.Filter):
    """MindtPy (Pyomo 6.9+) triggers a deprecation notice of Pyomo's own on every solve;
    it says nothing about the user's model, so it is kept out of the output."""

    def filter(self, record: logging.LogRecord) -> bool:
        return "transform_deactivated_blocks" not in record.getMessage()


# The notice is logged under whichever pyomo module raised it, so filter at pyomo's handlers.
for _h in logging.getLogger("pyomo").handlers:
    _h.addFilter(_DropMindtPyDeprecation())


@dataclass(frozen=True)
class SolverInfo:
    """What a solver is: name, version and (IPOPT) linear solver and path."""

    name: str
    version: str
    path: str = ""
    linear_solver: str = ""


@dataclass
class SolveResult:
    """The outcome of one solver run.

    Attributes:
        status: ``optimal``, ``feasible``, ``infeasible`` or ``error``.
        termination: the solver's own termination condition.
        iterations: IPOPT iterations (or MindtPy outer iterations); -1 if unknown.
        wall_s: wall time of the run, s.
        log_path: where the log was written.
        message: solver message, if any.
        multipliers: the solution's multipliers, when asked for (:func:`solve_nlp`).
    """

    status: str
    termination: str
    iterations: int = -1
    wall_s: float = 0.0
    log_path: str | None = None
    message: str = ""
    extra: dict = field(default_factory=dict)
    multipliers: Multipliers | None = None

    @property
    def ok(self) -> bool:
        return self.status in ("optimal", "feasible")

    def to_json(self) -> dict:
        return {
            "status": self.status,
            "termination": self.termination,
            "iterations": self.iterations,
            "wall_s": round(self.wall_s, 4),
            "log_path": self.log_path,
            **self.extra,
        }


# --------------------------------------------------------------------------- discovery


def _runs(path: str) -> bool:
    try:
        out = subprocess.run([path, "-v"], capture_output=True, text=True, timeout=20)
    except (OSError, subprocess.TimeoutExpired):
        return False
    return "Ipopt" in (out.stdout + out.stderr)


REPRODUCIBLE = {"OF_mumps_pivot_order": 0}
"""IPOPT options every solve gets. MUMPS's automatic choice of fill-reducing ordering picks
METIS on the larger NLPs here, and METIS as Debian builds it is not seeded: the same NL file
then takes a different iteration path on every run (measured on the lunar transfer: four
runs, four different iterates at iteration 100; one converged in 1868 iterations, another
stopped at 3000). AMD (0) is deterministic and as fast on these problems (100 lunar
iterations: 15.5 s CPU against 16.7 s with METIS). The AMPL driver of IPOPT 3.11 takes
MUMPS options only from an options file: Pyomo writes one for the ``OF_`` options."""


@lru_cache(maxsize=1)
def ipopt_path() -> str:
    """Path of the IPOPT executable the suite uses; registers it with Pyomo.

    Raises:
        SolverError: when none is found (run ``make setup``).
    """
    candidates = [os.environ.get("SIZING_IPOPT"), shutil.which("ipopt"), str(LOCAL_IPOPT)]
    for c in candidates:
        if c and Path(c).is_file() and _runs(c):
            Executable("ipopt").set_path(c)
            return c
    raise SolverError(
        "no IPOPT executable found: run `make setup` (tools/install-ipopt.sh) or set SIZING_IPOPT", status="missing"
    )


@lru_cache(maxsize=1)
def ipopt_info() -> SolverInfo:
    path = ipopt_path()
    out = subprocess.run([path, "-v"], capture_output=True, text=True, timeout=20)
    m = re.search(r"Ipopt\s+([\d.]+)", out.stdout + out.stderr)
    version = m.group(1) if m else "unknown"
    # The linear solver is only printed when a problem runs: solve a one-variable NLP.
    linear = _probe_linear_solver()
    return SolverInfo("ipopt", version, path, linear)


def log_text(res) -> str:
    """The text of the log a :class:`SolveResult` names ("" when there is none)."""
    return Path(res.log_path).read_text(errors="replace") if res.log_path and Path(res.log_path).exists() else ""


def _probe_linear_solver() -> str:
    m = pyo.ConcreteModel()
    m.x = pyo.Var(initialize=1.0)
    m.o = pyo.Objective(expr=(m.x - 2.0) ** 2)
    res = solve_nlp(m, name="probe")
    hit = re.search(r"running with linear solver (\w+)", log_text(res))
    return hit.group(1) if hit else "unknown"


@lru_cache(maxsize=1)
def highs_info() -> SolverInfo:
    from importlib.metadata import version

    # The package version is HiGHS's own; constructing a Highs object would print a banner.
    return SolverInfo("highs", version("highspy"), "highspy (in-process)")


# --------------------------------------------------------------------------- running


def _log_file(log_dir: Path | None, name: str) -> Path:
    d = Path(log_dir or DEFAULT_LOG_DIR)
    d.mkdir(parents=True, exist_ok=True)
    stamp = time.strftime("%Y%m%d-%H%M%S")
    safe = re.sub(r"[^A-Za-z0-9_.-]+", "_", name)
    return d / f"{safe}-{stamp}-{os.getpid()}.log"


_TERMINATION = {
    TerminationCondition.optimal: "optimal",
    TerminationCondition.locallyOptimal: "optimal",
    TerminationCondition.globallyOptimal: "optimal",
    TerminationCondition.feasible: "feasible",
    TerminationCondition.infeasible: "infeasible",
    TerminationCondition.infeasibleOrUnbounded: "infeasible",
}


def _status_of(results) -> tuple[str, str]:
    tc = results.solver.termination_condition
    status = _TERMINATION.get(tc, "error")
    if (
        status == "error"
        and results.solver.status == SolverStatus.warning
        and tc in (TerminationCondition.maxIterations, TerminationCondition.maxTimeLimit)
    ):
        status = "error"
    return status, str(tc)


@dataclass(frozen=True)
class Multipliers:
    """IPOPT's multipliers at a solution, by component name (``c.name``): of the constraints
    (``dual``) and of the variables' lower and upper bounds (``z_L``, ``z_U``). Given back
    to :func:`solve_nlp`, they warm-start a neighbouring problem built with the same names."""

    constraints: Mapping[str, float]
    lower: Mapping[str, float]
    upper: Mapping[str, float]


WARM_START = {
    "warm_start_init_point": "yes",
    "mu_init": 1e-4,
    "warm_start_bound_push": 1e-6,
    "warm_start_mult_bound_push": 1e-6,
    "OF_warm_start_slack_bound_push": 1e-6,
    "OF_warm_start_bound_frac": 1e-6,
    "OF_warm_start_slack_bound_frac": 1e-6,
}
"""IPOPT options of a solve started from :class:`Multipliers`: the barrier starts small and
the start is pushed only 1e-6 off its bounds, so that the iterates begin at the previous
optimum's active set instead of being pushed back into the interior. Measured on the lunar
mass continuation 3 -> 4.5 kg: 797 iterations, against 2121 from the primal point alone;
with the barrier at 1e-6 and pushes of 1e-9 it took 2707. The AMPL driver of IPOPT 3.11
takes the last three from an options file only (``OF_``)."""


def _multiplier_suffixes(model, start: Multipliers | None) -> None:
    """Declare the suffixes through which the multipliers go to and come back from IPOPT."""
    for name, direction in (
        ("dual", pyo.Suffix.IMPORT_EXPORT),
        ("ipopt_zL_out", pyo.Suffix.IMPORT),
        ("ipopt_zU_out", pyo.Suffix.IMPORT),
        ("ipopt_zL_in", pyo.Suffix.EXPORT),
        ("ipopt_zU_in", pyo.Suffix.EXPORT),
    ):
        if model.component(name) is None:
            model.add_component(name, pyo.Suffix(direction=direction))
        getattr(model, name).clear()
    if start is None:
        return
    for c in model.component_data_objects(pyo.Constraint, active=True):
        if (v := start.constraints.get(c.name)) is not None:
            model.dual[c] = v
    for x in model.component_data_objects(pyo.Var):
        if (v := start.lower.get(x.name)) is not None:
            model.ipopt_zL_in[x] = v
        if (v := start.upper.get(x.name)) is not None:
            model.ipopt_zU_in[x] = v


def _multipliers_of(model) -> Multipliers:
    def named(suffix):
        return {c.name: float(v) for c, v in suffix.items()}  # a plain dict: results are pickled

    return Multipliers(named(model.dual), named(model.ipopt_zL_out), named(model.ipopt_zU_out))


# a restoration-phase line runs its negative objective into the "r" ("  12r-9.4e-01 ...")
_ITERATION_LINE = re.compile(r"^[ \t]*(\d+)r?[ \t]*([-+]?\d\.\d+e[-+]\d+)[ \t]+(\d\.\d+e[-+]\d+)", re.M)


def iterations_in_log(text: str) -> int:
    """The last IPOPT iteration printed in ``text`` (-1 when none was)."""
    rows = iteration_rows(text)
    return rows[-1][0] if rows else -1


def last_infeasibility(text: str) -> float:
    """The primal infeasibility (``inf_pr``) of the last IPOPT iteration printed in ``text``
    (inf when none was)."""
    rows = iteration_rows(text)
    return rows[-1][2] if rows else math.inf


@dataclass(frozen=True)
class Divergence:
    """When a warm-started IPOPT run is given up as diverged: after ``iterations``
    consecutive iterations each either over ``inf_pr`` in primal infeasibility or over its
    first iterate's objective by more than ``objective_rise`` (in the objective's own
    units, as IPOPT prints it). A warm start begins near an optimum, so such a run has left
    its neighbourhood; IPOPT would spend the rest of its iteration limit (or the wall-clock
    guard) getting nowhere. Counted in iterations from IPOPT's own log, so where a run is
    stopped does not depend on the machine's load."""

    inf_pr: float = 1.0
    iterations: int = 50
    objective_rise: float = math.inf

    def describe(self) -> str:
        """What the rule counts, for a message."""
        off = f"a primal infeasibility over {self.inf_pr:g}"
        if math.isfinite(self.objective_rise):
            off += f" or an objective over its start's by {self.objective_rise:g}"
        return f"{self.iterations} iterations in a row with {off}"

    def off_course(self, objective: float, inf_pr: float, start_objective: float) -> bool:
        """Whether one iterate counts towards the run: over :attr:`inf_pr`, or over the start's
        objective by more than :attr:`objective_rise`."""
        return inf_pr > self.inf_pr or objective > start_objective + self.objective_rise

    def tripped_at(self, rows) -> int | None:
        """The iteration at which ``rows`` (``(iteration, objective, inf_pr)`` in log order,
        the first being the start) complete a run of :attr:`iterations` off course, or None."""
        run = 0
        for n, (k, objective, inf_pr) in enumerate(rows):
            off = self.off_course(objective, inf_pr, rows[0][1])
            run = run + 1 if off and n > 0 else 0
            if run >= self.iterations:
                return k
        return None


def iteration_rows(text: str) -> list[tuple[int, float, float]]:
    """``(iteration, objective, inf_pr)`` of every IPOPT iteration line in ``text``."""
    return [(int(k), float(objective), float(inf_pr)) for k, objective, inf_pr in _ITERATION_LINE.findall(text)]


WATCH_PERIOD_S = 2.0
"""How often a run under a :class:`Divergence` rule has its log read."""


def _children_writing(executable: str, live: Path) -> list[int]:
    """Process ids of this process's children running ``executable`` with its log going to
    ``live`` (the ``output_file`` option is on IPOPT's command line), so that a run in
    another thread is left alone (Linux ``/proc``)."""
    me, found, option = os.getpid(), [], f"output_file={live}".encode()
    for d in Path("/proc").glob("[0-9]*"):
        try:
            stat = (d / "stat").read_text()
            ppid = int(stat[stat.rindex(")") + 2 :].split()[1])
            argv = (d / "cmdline").read_bytes().split(b"\0")
        except (OSError, ValueError, IndexError):
            continue  # gone, or not ours to read
        if ppid == me and os.path.realpath(argv[0].decode()) == os.path.realpath(executable) and option in argv:
            found.append(int(d.name))
    return found


class _QuietWhenStopped(logging.Filter):
    """Drops Pyomo's report of a non-zero return code once the watch has stopped IPOPT on
    purpose: the result says so, with the iteration and the log."""

    def __init__(self, watch: _DivergenceWatch):
        super().__init__()
        self.watch = watch

    def filter(self, record: logging.LogRecord) -> bool:
        return self.watch.tripped_at is None


PROGRESS_PERIOD_S = 20.0
"""Longest silence of a watched IPOPT run on its progress channel, s."""


class _DivergenceWatch(threading.Thread):
    """Reads a running IPOPT's log every :data:`WATCH_PERIOD_S`: stops the process when
    ``rule`` trips (IPOPT 3.11's AMPL executable has no callback to stop it from within) and
    hands ``progress`` a line with the last iteration every :data:`PROGRESS_PERIOD_S`."""

    def __init__(self, live: Path, rule: Divergence | None, executable: str, progress=None, label: str = "IPOPT"):
        super().__init__(daemon=True)
        self.live, self.rule, self.executable = live, rule, executable
        self.progress, self.label = progress, label
        self.done = threading.Event()
        self.tripped_at: int | None = None

    def _report(self, rows, t0: float) -> None:
        k, objective, inf_pr = rows[-1]
        self.progress(
            f"    {self.label}: iteration {k}, objective {objective:.7g}, inf_pr {inf_pr:.2g}, "
            f"{time.perf_counter() - t0:.0f} s"
        )

    def run(self) -> None:
        offset, rows, tail = 0, [], ""
        t0 = last = time.perf_counter()
        while not self.done.wait(WATCH_PERIOD_S):
            try:
                with open(self.live, errors="replace") as f:
                    f.seek(offset)
                    chunk = f.read()
                    offset = f.tell()
            except OSError:
                continue  # not written yet
            lines = (tail + chunk).split("\n")
            tail = lines.pop()  # a line still being written
            rows += iteration_rows("\n".join(lines))
            if self.progress is not None and rows and time.perf_counter() - last >= PROGRESS_PERIOD_S:
                self._report(rows, t0)
                last = time.perf_counter()
            if self.rule is None:
                continue
            self.tripped_at = self.rule.tripped_at(rows)
            if self.tripped_at is not None:
                for pid in _children_writing(self.executable, self.live):
                    with contextlib.suppress(ProcessLookupError):
                        os.kill(pid, signal.SIGTERM)
                return


def _kept_log(live: Path, log: Path) -> str:
    """Keep the log IPOPT was writing when its process was stopped; returns its text."""
    text = live.read_text(errors="replace") if live.exists() else ""
    log.write_text(text)
    return text


def solve_nlp(
    model,
    *,
    name: str = "nlp",
    options: dict | None = None,
    max_iter: int = 3000,
    time_limit_s: float = 600.0,
    tol: float = 1e-8,
    log_dir: Path | None = None,
    multipliers: Multipliers | None = None,
    keep_multipliers: bool = False,
    load_last_iterate: bool = False,
    divergence: Divergence | None = None,
    progress=None,
) -> SolveResult:
    """Solve an NLP with IPOPT, loading the solution into the model when one is found.

    Convergence is decided by iterations (``max_iter``), never by the clock, so the answer
    does not depend on machine load: ``time_limit_s`` is only a wall-clock guard (the
    process is stopped there). A solve that hits it is ``error`` with the message
    ``time limit (N s) after K iterations`` (IPOPT writes its own log as it goes, so the
    iterations done are known even when it is stopped).

    Args:
        options: extra IPOPT options (they override the defaults here).
        multipliers: start IPOPT from these multipliers too (with :data:`WARM_START`).
        keep_multipliers: return the solution's multipliers in ``result.multipliers``.
        load_last_iterate: when IPOPT stops at ``max_iter``, load its last iterate (and its
            multipliers) all the same; the status stays ``error`` and ``extra`` holds
            ``last_iterate`` True and the iterate's ``inf_pr`` (a caller that only needs a
            start for another solve, as a mesh-refinement pass does, may use it).
        divergence: stop the run when this rule trips (:class:`Divergence`); it is then
            ``error`` with the termination ``diverged`` and ``iterations`` the iteration
            where the rule tripped.
        progress: called with a line (iteration, objective, inf_pr, elapsed) at least every
            :data:`PROGRESS_PERIOD_S` while IPOPT runs, read from its log.
    """
    executable = ipopt_path()
    ipopt = pyo.SolverFactory("ipopt", executable=executable)
    log = _log_file(log_dir, name)
    live = log.with_suffix(".ipopt.log")
    opts = {
        "max_iter": max_iter,
        "tol": tol,
        "print_level": 5,
        "output_file": str(live),
        "file_print_level": 5,
        **REPRODUCIBLE,
    }
    if multipliers is not None or keep_multipliers:
        _multiplier_suffixes(model, multipliers)
    if multipliers is not None:
        opts.update(WARM_START)
    opts.update(options or {})
    for k, v in opts.items():
        ipopt.options[k] = v
    watched = divergence is not None or progress is not None
    watch = _DivergenceWatch(live, divergence, executable, progress, name) if watched else None
    quiet = _QuietWhenStopped(watch) if watch is not None else None
    t0 = time.perf_counter()
    try:
        if watch is not None:
            logging.getLogger("pyomo.opt").addFilter(quiet)
            watch.start()
        results = ipopt.solve(
            model, tee=False, logfile=str(log), load_solutions=False, timelimit=max(1, int(math.ceil(time_limit_s)))
        )
    except subprocess.TimeoutExpired:
        wall = time.perf_counter() - t0
        k = iterations_in_log(_kept_log(live, log))
        return SolveResult(
            "error",
            "maxTimeLimit",
            k,
            wall,
            str(log),
            f"time limit ({time_limit_s:.0f} s) after {k} iterations (log: {log})",
        )
    except Exception as exc:  # the solver crashed, could not be started, or was stopped as diverged
        if watch is not None and watch.tripped_at is not None:
            # IPOPT wrote no solution: Pyomo reports the stopped process
            wall = time.perf_counter() - t0
            _kept_log(live, log)
            return SolveResult(
                "error",
                "diverged",
                watch.tripped_at,
                wall,
                str(log),
                f"diverged: {divergence.describe()} by iteration {watch.tripped_at} (log: {log}; {type(exc).__name__})",
                extra={"divergence": divergence.describe()},
            )
        return SolveResult(
            "error", type(exc).__name__, wall_s=time.perf_counter() - t0, log_path=str(log), message=str(exc)
        )
    finally:
        if watch is not None:
            watch.done.set()
            logging.getLogger("pyomo.opt").removeFilter(quiet)
        if live.exists() and log.exists() and live != log:
            live.unlink()
    wall = time.perf_counter() - t0
    status, term = _status_of(results)
    kept = None
    extra: dict = {}
    text = log.read_text(errors="replace") if log.exists() else ""
    stopped = load_last_iterate and results.solver.termination_condition == TerminationCondition.maxIterations
    if status in ("optimal", "feasible") or stopped:
        # a stopped iterate is loaded on purpose: Pyomo's warning about its status is not news
        quiet = logging.getLogger("pyomo.core")
        level = quiet.level
        quiet.setLevel(logging.ERROR if stopped else level)
        try:
            model.solutions.load_from(results)
        finally:
            quiet.setLevel(level)
        if keep_multipliers:
            kept = _multipliers_of(model)
        if stopped:
            extra = {"last_iterate": True, "inf_pr": last_infeasibility(text)}
    it = re.search(r"Number of Iterations\.+:\s*(\d+)", text)
    return SolveResult(
        status,
        term,
        int(it.group(1)) if it else -1,
        wall,
        str(log),
        str(results.solver.message or ""),
        extra=extra,
        multipliers=kept,
    )


def solve_lp(
    model, *, name: str = "milp", time_limit_s: float = 600.0, log_dir: Path | None = None, mip_rel_gap: float = 1e-6
) -> SolveResult:
    """Solve an LP or MILP with HiGHS (in-process through highspy)."""
    highs = pyo.SolverFactory("appsi_highs")
    highs.config.time_limit = time_limit_s
    highs.config.load_solution = False
    highs.config.mip_gap = mip_rel_gap
    log = _log_file(log_dir, name)
    t0 = time.perf_counter()
    buf = io.StringIO()
    try:
        with contextlib.redirect_stdout(buf):
            results = highs.solve(model, tee=True)
    except Exception as exc:
        log.write_text(buf.getvalue())
        return SolveResult(
            "error", type(exc).__name__, wall_s=time.perf_counter() - t0, log_path=str(log), message=str(exc)
        )
    log.write_text(buf.getvalue())
    status, term = _status_of(results)
    if status in ("optimal", "feasible"):
        model.solutions.load_from(results)
    return SolveResult(status, term, -1, time.perf_counter() - t0, str(log))


def solve_minlp(
    model,
    *,
    name: str = "minlp",
    strategy: str = "OA",
    time_limit_s: float = 600.0,
    iteration_limit: int = 200,
    log_dir: Path | None = None,
    nlp_options: dict | None = None,
    **config,
) -> SolveResult:
    """Solve a MINLP with MindtPy: HiGHS for the MILP masters, IPOPT for the NLPs.

    Args:
        strategy: MindtPy strategy (``OA``, ``GOA``, ``ECP``, ``FP``).
        config: further MindtPy options (``init_strategy``, ``add_no_good_cuts``, ...).
    """
    ipopt_path()  # registers the executable MindtPy's sub-solver looks up
    log = _log_file(log_dir, name)
    handler = logging.FileHandler(log)
    mlog = logging.getLogger("pyomo.contrib.mindtpy")
    mlog.addHandler(handler)
    t0 = time.perf_counter()
    try:
        nlp_args = {"options": {"max_iter": 3000, "tol": 1e-8, **REPRODUCIBLE, **(nlp_options or {})}}
        results = pyo.SolverFactory("mindtpy").solve(
            model,
            strategy=strategy,
            mip_solver="appsi_highs",
            nlp_solver="ipopt",
            nlp_solver_args=nlp_args,
            time_limit=time_limit_s,
            iteration_limit=iteration_limit,
            logger=mlog,
            **config,
        )
    except Exception as exc:
        return SolveResult(
            "error", type(exc).__name__, wall_s=time.perf_counter() - t0, log_path=str(log), message=str(exc)
        )
    finally:
        mlog.removeHandler(handler)
        handler.close()
    status, term = _status_of(results)
    iters = getattr(results.solver, "iterations", None)
    return SolveResult(status, term, int(iters) if iters is not None else -1, time.perf_counter() - t0, str(log))


def require_solution(result: SolveResult, what: str) -> SolveResult:
    """Raise a clear :class:`SolverError` unless the run found a solution."""
    if not result.ok:
        detail = f": {result.message}" if result.message else ""
        raise SolverError(f"{what} did not solve{detail}", status=result.termination, log_path=result.log_path)
    return result
