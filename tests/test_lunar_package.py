"""The lunar study's package: its modules in pipeline order, its policy in one place, and the
pieces of the fast path that need no solve (a mesh's refinement, settled throttles)."""

from __future__ import annotations

import ast
from pathlib import Path

import numpy as np
import pytest

from formulations import lunar_mesh as lm
from formulations import lunar_transfer as lt

PACKAGE = Path(__file__).resolve().parents[1] / "sizing" / "studies" / "lunar"

ORDER = ("policy", "collocation", "start", "refinement", "fast", "spatial", "mass", "summary", "persist", "study")
"""The package's modules, each importing only those before it."""


def _package_imports(path: Path) -> set[str]:
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module == "sizing.studies.lunar":
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and (node.module or "").startswith("sizing.studies.lunar."):
            out.add(node.module.rsplit(".", 1)[1])
    return out


@pytest.mark.unit
def test_the_package_modules_import_only_the_stages_before_them():
    modules = {p.stem for p in PACKAGE.glob("*.py")} - {"__init__"}
    assert modules == set(ORDER)
    for k, name in enumerate(ORDER):
        used = _package_imports(PACKAGE / f"{name}.py")
        later = used - set(ORDER[:k])
        assert not later, f"{name} imports {sorted(later)}, which come after it in the pipeline"
    assert "policy" not in _package_imports(PACKAGE / "policy.py")


def _constants(path: Path, body: list | None = None) -> dict[str, ast.AST]:
    out = {}
    for node in ast.parse(path.read_text()).body if body is None else body:
        target = node.target if isinstance(node, ast.AnnAssign) else None
        if isinstance(node, ast.Assign) and isinstance(node.targets[0], ast.Name):
            target = node.targets[0]
        if target is not None and target.id.isupper():
            out[target.id] = node
    return out


@pytest.mark.unit
def test_every_tuned_number_of_the_package_is_a_typed_documented_policy_constant():
    """A number or an options dict that sets how a transfer is solved lives in policy.py,
    with a type and a docstring; other modules hold only vocabularies (tuples of names)."""
    tree = ast.parse((PACKAGE / "policy.py").read_text()).body
    policy = _constants(PACKAGE / "policy.py", tree)
    assert len(policy) >= 30
    for name, node in policy.items():
        assert isinstance(node, ast.AnnAssign), f"policy.{name} has no type"
        k = tree.index(node)
        doc = tree[k + 1] if k + 1 < len(tree) else None
        assert isinstance(doc, ast.Expr) and isinstance(doc.value, ast.Constant), f"policy.{name} has no docstring"
    for path in PACKAGE.glob("*.py"):
        if path.stem in ("policy", "__init__"):
            continue
        for name, node in _constants(path).items():
            assert isinstance(node.value, ast.Tuple), f"{path.stem}.{name} is a tuned constant outside the policy"
            assert all(isinstance(e, ast.Constant) and isinstance(e.value, str) for e in node.value.elts), name


@pytest.mark.unit
def test_the_package_reads_its_policy_when_it_runs():
    """A constant replaced in the policy module is what the fast path uses (a test that
    patches ``lunar.policy`` changes the solve, not a copy)."""
    from sizing.studies import lunar
    from sizing.studies.lunar import fast, policy

    assert lunar.STRUCTURE_GAIN is policy.STRUCTURE_GAIN
    assert lunar.solve is lunar.study.solve
    a = lt.TransferConfig(m0_kg=3.0, tmax_N=1e-3, isp_s=1000.0)
    b = lt.TransferConfig(m0_kg=3.6, tmax_N=1e-3, isp_s=1000.0)
    n = fast.steps(a, b)
    old = policy.STEP_SHARE
    try:
        policy.STEP_SHARE = old / 2
        assert fast.steps(a, b) > n
    finally:
        policy.STEP_SHARE = old


@pytest.mark.unit
def test_the_refinement_of_a_mesh_is_counted_piece_by_piece():
    coarse = lt.Mesh.uniform((2, 3, 4))
    pieces = np.array([1, 3, 2, 1, 2, 4, 1, 1, 2])
    fine = coarse.split(pieces)
    assert np.array_equal(lm.pieces_within(coarse, fine), pieces)
    assert np.array_equal(lm.pieces_within(coarse, coarse), np.ones(coarse.n_segments, int))
    with pytest.raises(ValueError, match="does not refine"):
        lm.pieces_within(fine, coarse)
    shifted = lt.Mesh(coarse.phase, np.array([0.6, 0.4, 1 / 3, 1 / 3, 1 / 3, 0.25, 0.25, 0.25, 0.25]))
    with pytest.raises(ValueError, match="phase departure"):
        lm.pieces_within(coarse, shifted)


@pytest.mark.unit
def test_a_free_throttle_settled_inside_an_arc_is_fixed_again_and_a_switching_one_is_not():
    from formulations import lunar_switching as sw

    pi = np.array([0.0, 1e-4, 0.0, 0.0, 0.5, 1.0, 1 - 1e-4, 1.0, 1e-4, 0.0])
    free = np.array([False, True, True, False, True, True, True, False, True, True])
    got = sw.settled(pi, free, 1e-3)
    # 1 and 2 sit at 0 between zeros; 4 is in between; 5 borders the in-between 4; 6 sits at 1
    # inside the arc; 8 borders the arc's end (a switch); 9 is the last, at 0 beside a 0
    assert got.tolist() == [False, True, True, False, False, False, True, False, False, True]
    assert not sw.settled(pi, np.zeros(pi.size, bool), 1e-3).any()
