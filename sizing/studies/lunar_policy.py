"""The lunar transfer's solve policy: iteration limits, IPOPT options, divergence tests,
continuation steps and mesh-refinement thresholds, in one place. Each says what it sets;
what was measured to choose it is in ``docs/design-notes/2026-12-23-lunar-policy.md``."""

from __future__ import annotations

from formulations import lunar_verify as lv
from sizing.solvers import Divergence
from sizing.studies import lunar_fast

TOLERANCE = lv.Tolerance()
"""The verification rule every shipped transfer meets."""

IPOPT_OPTIONS = {"mu_strategy": "adaptive", "mu_max": 1e-2, "constr_viol_tol": 1e-9}
"""IPOPT options of the collocation solve beyond the solver layer's defaults."""

WARM_MAX_ITER = 1500
"""Iterations a pass on an unchanged mesh gets from the last pass's point (the ``converge``
pass, :func:`pass_starts`: the optimum of the mesh that met the rule, when the refinement pass
that reached it stopped at :data:`INTERMEDIATE_MAX_ITER`)."""

SPLIT_MAX_ITER = 1500
"""Iterations one solve gives the every-segment split (from :data:`RESAMPLED_START`, then in
pieces of :data:`SPLIT_PIECE_ITER`)."""

SPLIT_PIECE_ITER = 300
"""Iterations of one piece of the every-segment split: a piece that stops short is kept
(``keep``: the progress with ``--store-transfer``, and the checkpoint) and the next piece goes
on from its iterate, from the point alone first (:func:`pass_starts`)."""

INTERMEDIATE_MAX_ITER = 500
"""Iterations an intermediate refinement pass gets from the last pass's multipliers."""

ITERATE_INF_PR = 1e-2
"""Largest primal infeasibility (DU, DU/TU) of a stopped iterate that a refinement pass hands
on: about what the next pass starts from anyway on a freshly split mesh (resampled from an
optimum: 1.6e-3), so starting again from the last pass's point alone would only lose the
iterations."""

RESAMPLED_START = {
    ("OF_" + k if k in ("bound_mult_init_method", "constr_mult_init_max") else k): v
    for k, v in lunar_fast.FROM_POINT.items()
}  # the AMPL driver of IPOPT 3.11 takes those two from an options file only
"""IPOPT options of a pass that starts from the last pass's optimum moved onto a finer mesh
(every refinement pass after the first, and the every-segment split): from the primal point
alone, the constraint multipliers are IPOPT's least-squares estimate, the bound multipliers
mu/slack (which gives back the last optimum's where its points are kept), the point is pushed
only 1e-10 off its bounds, and the barrier is fixed at tol/10 from the start (monotone), so
IPOPT works on the final barrier problem at once."""

SECONDS_PER_SEGMENT_ITERATION = 2.5e-4
"""IPOPT's time per iteration and segment on this 2-core machine, idle: 539 s for 1385
iterations on 1670 segments (2.3e-4), 1051 s for 799 on 5250 (2.5e-4)."""

GUARD_FACTOR = 10.0
"""How many times the idle rate (:data:`SECONDS_PER_SEGMENT_ITERATION`) a transfer solve may
take before its wall-clock guard stops it."""

WARM_DIVERGENCE = Divergence(inf_pr=1.0, iterations=50, objective_rise=0.05)
"""When a mass step on the walk's first mesh (from the multipliers of an optimum, within about
1e-6 of feasibility, with the adaptive barrier) is given up as diverged: 50 iterations in a row
over a primal infeasibility of 1 or with m_f/m_0 more than 0.05 below its start."""

FIXED_BARRIER_DIVERGENCE = Divergence(inf_pr=1.0, iterations=50, objective_rise=0.005)
"""When a converge pass (either start, :func:`pass_starts`) or a mass step on a refined mesh
(:data:`MASS_STEP_OPTIONS_REFINED`), each from a barrier fixed at 1e-9, is given up as diverged:
as :data:`WARM_DIVERGENCE`, but m_f/m_0 may fall only 0.005 below its start, since from a fixed
barrier it does not dip."""

OBJECTIVE_SCALING = 100.0
"""IPOPT's ``obj_scaling_factor`` in a pass that goes on from its last pass's multipliers
(:data:`CONVERGE_START`)."""

CONVERGE_START = {"mu_strategy": "monotone", "mu_init": 1e-9, "obj_scaling_factor": OBJECTIVE_SCALING}
"""IPOPT options of a ``converge`` pass's second start (the same mesh again, from a stopped
pass's point and multipliers, :func:`pass_starts`) and of a split piece's: the barrier fixed at
tol/10 from the start, so IPOPT goes on from where the stopped pass was instead of re-
centring."""

SMALL_REFINEMENT = 0.01
"""Fraction of a stopped pass's segments below which a refinement does not follow it at once
(:func:`next_pass`): the next mesh is almost its own, so that pass would only repeat the stopped
one from a worse start (the primal point)."""

CARRY_BELOW = 0.05
"""Largest fraction of a converged pass's segments a refinement may split for the next pass to
try the optimum's multipliers carried onto the new mesh first
(:func:`formulations.lunar_mesh.carry_multipliers`, with :data:`CONVERGE_START`, for at most
:data:`CARRIED_TRIAL_ITER` iterations), before the resampled point alone
(:func:`pass_starts`)."""

CARRIED_TRIAL_ITER = 100
"""Iterations a refinement's start from carried multipliers (:data:`CARRY_BELOW`) gets to reach
an optimum before the pass starts again from the resampled point alone (:func:`pass_starts`)."""

PIN_TOL_DAYS = 1e-3
"""A free-time pass whose start ends this close to the upper time bound solves with the time
fixed there (:func:`time_pinned`)."""

MASS_STEP_KG = 0.25
"""Longest step of a continuation in mass."""

MASS_STEP_GROWTH = 1.5
"""A continuation in mass starts with :data:`MASS_STEP_KG`; after a step that does not converge
the next is half as long, after one that does this many times longer, up to :data:`MASS_STEP_KG`
again."""

MASS_STEP_MIN_KG = 0.02
"""Shortest mass step tried before the continuation is given up as failed."""

MASS_STEP_MAX_ITER = 500
"""Iterations a mass step gets: the steps that converged took 86-386 (the warm start's adaptive
barrier)."""

MASS_WALK_REFINEMENTS = 2
"""Times a continuation in mass refines its mesh where it stalls: when no step of
:data:`MASS_STEP_MIN_KG` or more converges, the last optimum is refined at its own mass where
its segments are over :data:`TOLERANCE` (as a refinement pass is, from its primal point,
:data:`RESAMPLED_START`), and the walk goes on on the finer mesh from that optimum's
multipliers, with the step that failed last."""

MASS_REFINE_MAX_ITER = 1000
"""Iterations the walk's refinement gets (481 in the measurement of
:data:`MASS_WALK_REFINEMENTS`)."""

MASS_STEP_MAX_ITER_REFINED = 200
"""Iterations a mass step gets on a mesh the walk has refined, where a step stopped at this
limit within :data:`ITERATE_INF_PR` of feasibility is handed on (:func:`continue_in_mass`)."""

SETTLED_WINDOW = 50

SETTLED_SWING = 1e-4
"""A mass step stopped at its limit on a refined mesh is handed on only when its m_f/m_0 has
settled: over its last :data:`SETTLED_WINDOW` iterations it moved within this (the largest less
the smallest, from IPOPT's log)."""

MASS_STEP_OPTIONS_REFINED = RESAMPLED_START
"""IPOPT options of a mass step on a mesh the walk has refined: from the last step's primal
point alone (no multipliers), with the barrier fixed at 1e-9, as a refinement pass starts
(:data:`RESAMPLED_START`)."""
