"""Results one study starts from that another scenario produces (for example the LPS fuel
budget from a lunar transfer, or the 6.5 kg transfer continued from the 3 kg one)."""

from __future__ import annotations

from sizing.catalog import Catalog
from sizing.errors import InputError, InputIssue
from sizing.results import StudyResult
from sizing.scenario import Scenario


def other_result(
    scn: Scenario,
    cat: Catalog,
    name: str,
    *,
    key: str,
    kind: str | tuple[str, ...],
    upstream=None,
    progress=lambda s: None,
) -> StudyResult:
    """The result of scenario ``name`` (named by ``scn``'s ``key``): taken from ``upstream``
    when it holds it (the report solves in dependency order), else solved here.

    Raises:
        InputError: ``name`` is not a scenario of the catalog folder or not of ``kind``.
    """
    if upstream is not None and name in upstream:
        return upstream[name]
    from sizing import studies

    other = other_scenario(scn, cat, name, key=key, kind=kind)
    progress(f"  solving {name} first ...")
    return studies.run(other, cat, progress=progress)


def other_scenario(scn: Scenario, cat: Catalog, name: str, *, key: str, kind: str | tuple[str, ...]) -> Scenario:
    """Scenario ``name`` of the catalog folder, named by ``scn``'s ``key``.

    Raises:
        InputError: ``name`` is not a scenario of the catalog folder or not of ``kind``.
    """
    from sizing.scenario import load_scenarios

    (other,) = load_scenarios(cat.root, cat, [name])
    kinds = (kind,) if isinstance(kind, str) else kind
    if other.kind not in kinds:
        want = " or ".join(repr(k) for k in kinds)
        raise InputError(
            [InputIssue(str(scn.path), None, key, f"expected a {want} scenario, {name!r} is kind {other.kind!r}")]
        )
    return other
