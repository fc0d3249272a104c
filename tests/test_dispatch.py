"""The report's scheduler: dependency order, longest chain first, same results on a pool."""

from __future__ import annotations

import dataclasses
import pickle

import pytest

from sizing.studies import dispatch as S
from tests.conftest import DATA


def _echo(name, upstream=None):
    """A task body: its name and what it was given."""
    return {"name": name, "upstream": {k: v["name"] for k, v in (upstream or {}).items()}}


def _tasks():
    return [
        S.Task("d", _echo, ("d",)),
        S.Task("a", _echo, ("a",)),
        S.Task("b", _echo, ("b",), after=("a",)),
        S.Task("c", _echo, ("c",), after=("b", "elsewhere")),
        S.Task("e", _echo, ("e",)),
    ]


@pytest.mark.unit
@pytest.mark.parametrize("workers", [1, 2])
def test_tasks_run_after_their_upstream_and_the_longest_chain_starts_first(workers):
    started, finished = [], []
    out = S.run_tasks(
        _tasks(), workers=workers, on_start=lambda t: started.append(t.name), on_done=lambda t: finished.append(t.name)
    )
    assert sorted(out) == ["a", "b", "c", "d", "e"]
    # a heads the chain a -> b -> c, so it goes first although d is listed before it
    assert started[0] == "a"
    assert started.index("b") > finished.index("a") and started.index("c") > finished.index("b")
    assert out["b"].result["upstream"] == {"a": "a"}
    # a dependency outside the task list is not waited for (the study solves it itself)
    assert out["c"].result["upstream"] == {"b": "b"}
    assert out["d"].result["upstream"] == {} and out["d"].result["name"] == "d"


@pytest.mark.unit
@pytest.mark.parametrize("workers", [1, 2])
def test_tasks_waiting_on_each_other_are_an_error_not_a_hang(workers):
    tasks = [S.Task("a", _echo, ("a",), after=("b",)), S.Task("b", _echo, ("b",), after=("a",))]
    with pytest.raises(ValueError, match="wait on each other"):
        S.run_tasks(tasks, workers=workers)


@pytest.mark.unit
def test_local_tasks_run_here_and_feed_pool_tasks():
    given = S.Task("given", _echo, ("given",), local=True)
    out = S.run_tasks([given, S.Task("next", _echo, ("next",), after=("given",))], workers=2)
    assert out["next"].result["upstream"] == {"given": "given"}


@pytest.mark.unit
def test_pool_and_serial_give_the_same_results():
    one = S.run_tasks(_tasks(), workers=1)
    two = S.run_tasks(_tasks(), workers=2)
    assert {k: t.result for k, t in one.items()} == {k: t.result for k, t in two.items()}


@pytest.mark.unit
def test_dependencies_of_the_shipped_scenarios(catalog):
    from sizing.scenario import load_scenarios

    scn = {s.name: s for s in load_scenarios(DATA, catalog)}
    assert S.dependencies(scn["lunar-transfer-6p5kg"]) == ()
    assert S.dependencies(scn["lunar-transfer-4p5kg"]) == ("lunar-transfer-6p5kg",)
    assert S.dependencies(scn["lunar-transfer-6p5kg-paper-time"]) == ("lunar-transfer-3kg-paper-time",)
    assert S.dependencies(scn["lps-chain"]) == (scn["lps-chain"].constellation.transfer_scenario,)
    assert S.dependencies(scn["lunar-transfer-3kg"]) == ("lunar-transfer-3kg-paper-time",)
    assert S.dependencies(scn["escape-spiral-10w"]) == ()
    # given the catalog, a transfer stored for its problem starts from that alone
    assert S.dependencies(scn["lunar-transfer-6p5kg-paper-time"], catalog) == ()
    assert S.dependencies(scn["lunar-transfer-4p5kg"], catalog) == ()
    assert [s.name for s in S.with_dependencies([scn["lunar-transfer-6p5kg-paper-time"]], catalog)] == [
        "lunar-transfer-6p5kg-paper-time"
    ]
    unstored = dataclasses.replace(scn["lunar-transfer-6p5kg-paper-time"].transfer, use_stored=False)
    assert S.dependencies(dataclasses.replace(scn["lunar-transfer-6p5kg-paper-time"], transfer=unstored), catalog) == (
        "lunar-transfer-3kg-paper-time",
    )
    # the chain after its transfer, the continuation after its source, the others as given
    chain = S.in_dependency_order(
        [
            scn[n]
            for n in (
                "lps-chain",
                "lunar-transfer-4p5kg",
                "escape-spiral-10w",
                "lunar-transfer-6p5kg-paper-time",
                "lunar-transfer-3kg",
                "lunar-transfer-6p5kg",
            )
        ]
    )
    assert [s.name for s in chain] == [
        "escape-spiral-10w",
        "lunar-transfer-6p5kg-paper-time",
        "lunar-transfer-3kg",
        "lunar-transfer-6p5kg",
        "lps-chain",
        "lunar-transfer-4p5kg",
    ]


@pytest.mark.unit
def test_dependency_order_refuses_a_cycle(catalog):
    from sizing.scenario import load_scenarios

    a, b = load_scenarios(DATA, catalog, ["lunar-transfer-3kg", "lunar-transfer-4p5kg"])
    a = dataclasses.replace(a, transfer=dataclasses.replace(a.transfer, continue_from=b.name))
    b = dataclasses.replace(b, transfer=dataclasses.replace(b.transfer, continue_from=a.name))
    with pytest.raises(ValueError, match="start from each other"):
        S.in_dependency_order([a, b])


class _Unpicklable:
    def __reduce__(self):
        raise TypeError("not across processes")


@dataclasses.dataclass
class _Solve:
    solution: list
    model: object = None


@pytest.mark.unit
def test_portable_drops_only_what_cannot_be_pickled():
    from sizing.results import StudyResult

    r = StudyResult(
        "x",
        "escape",
        "optimal",
        artifacts={"model": _Unpicklable(), "arr": [1.0, 2.0], "solve": _Solve([3.0], _Unpicklable())},
    )
    out = S.portable(r).artifacts
    assert out == {"arr": [1.0, 2.0], "solve": _Solve([3.0], None)}
    pickle.dumps(out)
    assert set(r.artifacts) == {"model", "arr", "solve"}  # a copy: the caller's result keeps its own


def _tiny_minlp_objective(upstream=None) -> float:
    """A task body that solves a MINLP (MindtPy: HiGHS masters, IPOPT sub-problems)."""
    import pyomo.environ as pyo

    from sizing.doctor import tiny_minlp
    from sizing.solvers import solve_minlp

    m, _ = tiny_minlp()
    solve_minlp(m, name="test-pool-minlp")
    return pyo.value(m.obj)


_AFTER_A_MINLP = """
from tests.test_dispatch import _tiny_minlp_objective
from sizing.studies import dispatch as S
first = _tiny_minlp_objective()      # HiGHS's thread pool now exists in this process
out = S.run_tasks([S.Task("a", _tiny_minlp_objective), S.Task("b", _tiny_minlp_objective)], workers=2)
print(first, out["a"].result, out["b"].result)
"""


@pytest.mark.solver
def test_pool_workers_solve_mips_after_the_parent_has():
    """Forked workers inherited HiGHS's thread pool without its threads and hung on their
    first MIP; spawned ones start clean. Run apart, with a timeout, so a hang fails."""
    import subprocess
    import sys

    from sizing.doctor import tiny_minlp

    proc = subprocess.run(
        [sys.executable, "-c", _AFTER_A_MINLP], capture_output=True, text=True, timeout=240, cwd=DATA.parent
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    values = [float(v) for v in proc.stdout.split()[-3:]]
    assert values == pytest.approx([tiny_minlp()[1]] * 3, rel=1e-6)
