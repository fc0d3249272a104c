"""The input contract over a few hundred mutated catalogs and scenarios (tests/fuzzing.py)."""

from __future__ import annotations

import random

import pytest

from tests.conftest import DATA, in_background
from tests.fuzzing import REPORTED, contract_breaks, magnitude_breaks, make_case, run_case, suite_magnitudes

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


MAGNITUDE_SEED = 20261223
MAGNITUDES = suite_magnitudes(MAGNITUDE_SEED, per_scenario=6)
in_background("magnitude fuzz", magnitude_breaks, str(DATA), MAGNITUDES, late=True)


@pytest.mark.unit
def test_no_magnitude_at_or_beyond_a_keys_edges_gives_a_traceback(background):
    """Every numeric key of the escape studies at its bounds, a step past each, 0, 1e-300,
    +-1e308 and the thruster's power limits (a fixed-seed sample, and every value once
    reported), through `sizing solve`: exit 0, 1 or 2 with no traceback, exit 2 naming the
    key, and for exit 0 a status its binding constraints agree with."""
    broken, outcomes = background("magnitude fuzz")
    assert not broken, "\n".join(broken)
    codes = [code for code, _ in outcomes]
    assert codes.count(2) >= 5 and codes.count(0) >= 5, codes  # the sample refuses and solves
    # each value once reported is refused naming its key, or an infeasible study naming what binds
    for case, (code, status) in zip(REPORTED, outcomes):
        assert code == 2 or (code == 0 and status == "infeasible"), (case, code, status)
