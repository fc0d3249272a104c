"""The input contract over a few hundred mutated catalogs and scenarios (tests/fuzzing.py)."""

from __future__ import annotations

import random

import pytest

from tests.conftest import DATA
from tests.fuzzing import contract_breaks, make_case, run_case

CASES = 300
SEED = 20261216


@pytest.mark.unit
def test_no_mutated_input_gives_a_traceback_or_a_nameless_error(tmp_path):
    """Every case: exit 0 or 2, no traceback, an exit 2 that names the broken file. A
    broken catalog is refused by a solve too, before any solving."""
    rng = random.Random(SEED)
    broken, refused = [], 0
    for i in range(CASES):
        folder = tmp_path / f"case{i}"
        case = make_case(rng, i, DATA, folder)
        try:
            code, out, err = run_case(folder)
        except BaseException as exc:  # an exception escaping the command is a traceback
            broken.append((case, f"{type(exc).__name__}: {exc}"))
            continue
        why = contract_breaks(case, code, out, err)
        if why:
            broken.append((case, why))
        refused += code == 2
    assert not broken, "\n".join(f"{c.file} ({c.fault}): {why}" for c, why in broken[:20])
    assert refused > CASES // 3  # the generator does break things
