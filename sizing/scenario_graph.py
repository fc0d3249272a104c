"""Which scenarios start from which: the order a set of scenarios must be solved in.

A lunar transfer may start from another transfer's optimum (``transfer.continue_from``) and
an LPS study from a transfer (``constellation.transfer_scenario``). These functions read the
scenarios only; :func:`sizing.studies.dispatch.dependencies` adds what the catalog says (a
transfer with a stored start does not wait for its ``continue_from``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Callable

if TYPE_CHECKING:
    from sizing.scenario import Scenario


def declared_dependencies(scn: "Scenario") -> tuple[str, ...]:
    """Names of the scenarios ``scn`` says it starts from."""
    names = []
    if scn.kind == "lunar" and scn.transfer.continue_from:
        names.append(scn.transfer.continue_from)
    if scn.kind == "lps" and scn.constellation.transfer_scenario:
        names.append(scn.constellation.transfer_scenario)
    return tuple(names)


def in_dependency_order(
    scenarios: list["Scenario"], dependencies: Callable[["Scenario"], tuple[str, ...]] = declared_dependencies
) -> list["Scenario"]:
    """``scenarios`` reordered so that each comes after those of the list it starts from
    (``dependencies``; otherwise in the order given).

    Raises:
        ValueError: the scenarios start from each other in a cycle.
    """
    names = {s.name for s in scenarios}
    deps = {s.name: dependencies(s) for s in scenarios}
    out: list["Scenario"] = []
    left = list(scenarios)
    while left:
        placed = {s.name for s in out}
        ready = [s for s in left if all(d in placed or d not in names for d in deps[s.name])]
        if not ready:
            raise ValueError(f"scenarios start from each other: {sorted(s.name for s in left)}")
        out.append(ready[0])
        left.remove(ready[0])
    return out
