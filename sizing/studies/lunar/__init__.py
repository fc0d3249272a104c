"""Lunar-transfer study: minimum-fuel GEO-to-lunar-orbit transfer (seed 002 Sec 3), flown and verified.

The package's modules follow the pipeline:

- :mod:`~sizing.studies.lunar.policy`: every tuned constant, typed and documented in one place;
- :mod:`~sizing.studies.lunar.start`: the problem of a scenario and the start from the
  built-in guess (ballistic scan, capture simulation, laid on the meshes);
- :mod:`~sizing.studies.lunar.collocation`: one solve of the Pyomo block by the AMPL executable;
- :mod:`~sizing.studies.lunar.refinement`: the mesh refinement and the every-segment split;
- :mod:`~sizing.studies.lunar.fast`: a changed problem walked from the nearest stored transfer
  with compiled derivatives and the bang-bang structure;
- :mod:`~sizing.studies.lunar.mass`: the continuation in mass of the AMPL path;
- :mod:`~sizing.studies.lunar.persist`: checkpoints, kept progress, the transfer store;
- :mod:`~sizing.studies.lunar.summary`: the figures and tables a solved transfer reports;
- :mod:`~sizing.studies.lunar.study`: :func:`solve`, which chains them and verifies the result
  segment by segment with DOP853 and against the Jacobi-type bound. A transfer that fails the
  verification is an ``error``, with its figures and the reason.

The names below are re-exported so that ``sizing.studies.lunar.X`` reads as it did when this
was one module; a test that replaces a constant or a function patches its own module.
"""

# ruff: noqa: F401 - the package re-exports its modules' names

from sizing.studies.lunar.collocation import guard_s, solve_collocation, solve_from_primal, stopped_by
from sizing.studies.lunar.mass import continuation_source, continue_in_mass, settled
from sizing.studies.lunar.persist import (
    VERIFICATION_KEYS,
    _keep_mass_progress,
    _keep_progress,
    _state_of,
    as_stored,
    checkpoint_of,
    store,
)
from sizing.studies.lunar.policy import *  # noqa: F403 - the policy's constants, read as lunar.NAME
from sizing.studies.lunar.refinement import (
    PassStart,
    before_split,
    bound_released,
    carried_start,
    first_pass,
    next_pass,
    pass_starts,
    refine,
    start_taken,
    stopped_feasible,
    time_bound_gain,
    time_pinned,
)
from sizing.studies.lunar.start import (
    best_start,
    chosen_start,
    config,
    find_guess,
    initial_counts,
    laid_guess,
    thruster_numbers,
)
from sizing.studies.lunar.study import solve
from sizing.studies.lunar.summary import nodes, segment_table, summarize
