"""The lunar transfer's solve policy: iteration limits, IPOPT options, divergence tests,
continuation steps and mesh-refinement thresholds, in one place. Each says what it sets;
what was measured to choose it is in ``docs/design-notes/2026-12-23-lunar-policy.md``."""

from __future__ import annotations

import math

from formulations import lunar_verify as lv
from sizing.solvers import Divergence

TOLERANCE: lv.Tolerance = lv.Tolerance()
"""The verification rule every shipped transfer meets."""

IPOPT_OPTIONS: dict[str, float | str] = {"mu_strategy": "adaptive", "mu_max": 1e-2, "constr_viol_tol": 1e-9}
"""IPOPT options of the collocation solve beyond the solver layer's defaults."""

WARM_MAX_ITER: int = 1500
"""Iterations a pass on an unchanged mesh gets from the last pass's point (the ``converge``
pass, :func:`pass_starts`: the optimum of the mesh that met the rule, when the refinement pass
that reached it stopped at :data:`INTERMEDIATE_MAX_ITER`)."""

SPLIT_MAX_ITER: int = 1500
"""Iterations one solve gives the every-segment split (from :data:`RESAMPLED_START`, then in
pieces of :data:`SPLIT_PIECE_ITER`)."""

SPLIT_PIECE_ITER: int = 300
"""Iterations of one piece of the every-segment split: a piece that stops short is kept
(``keep``: the progress with ``--store-transfer``, and the checkpoint) and the next piece goes
on from its iterate, from the point alone first (:func:`pass_starts`)."""

INTERMEDIATE_MAX_ITER: int = 500
"""Iterations an intermediate refinement pass gets from the last pass's multipliers."""

ITERATE_INF_PR: float = 1e-2
"""Largest primal infeasibility (DU, DU/TU) of a stopped iterate that a refinement pass hands
on: about what the next pass starts from anyway on a freshly split mesh (resampled from an
optimum: 1.6e-3), so starting again from the last pass's point alone would only lose the
iterations."""

# The compiled bang-bang path (sizing.studies.lunar.fast): a changed problem walked from its neighbour

FROM_POINT: dict[str, float | str] = {
    "mu_strategy": "monotone",
    "mu_init": 1e-9,
    "bound_push": 1e-10,
    "bound_frac": 1e-10,
    "slack_bound_push": 1e-10,
    "slack_bound_frac": 1e-10,
    "bound_mult_init_method": "mu-based",
    "constr_mult_init_max": 1e20,
}
"""IPOPT options of a pass from a neighbouring optimum's primal point: the barrier fixed at
tol/10 from the start and the point pushed only 1e-10 off its bounds, so IPOPT works on the
final barrier problem at once (:data:`sizing.studies.lunar.RESAMPLED_START` is the same for
the AMPL executable)."""

NO_RESTORATION: dict[str, int] = {"max_resto_iter": 0}
"""IPOPT option of every bang-bang pass (in-process only): it never enters the restoration
phase. At 7,000 segments one restoration iteration ran for minutes (the 6.5 kg split,
2026-12-24 design note); a stall that would go there stops as at the iteration limit, and
its structure is handed on."""


NEXT_STRUCTURE: dict[str, float | str] = {
    **FROM_POINT,
    "warm_start_init_point": "yes",
    "warm_start_bound_push": 1e-10,
    "warm_start_bound_frac": 1e-10,
    "warm_start_slack_bound_push": 1e-10,
    "warm_start_slack_bound_frac": 1e-10,
    "warm_start_mult_bound_push": 1e-10,
}
"""IPOPT options of a widened structure's solve: from the last structure's optimum and its
multipliers (a freed throttle starts on its bound, where the last optimum had it)."""


GUESS_MAX_ITER: int = 3000
"""Iterations of a free solve to convergence, every throttle free (a re-laid capture, a plane
turn's step; :func:`sizing.studies.lunar.fast.free_solve`)."""

GUESS_FREE_ITER: int = 300
"""Iterations of the free solve from the built-in guess before its iterate is handed to the
bang-bang structure (:func:`sizing.studies.lunar.fast.solve_from_guess`): run to convergence,
it creeps for thousands (2026-12-24 design note, from the guess)."""

GUESS_ROUND_MAX_ITER: int = 200
"""Iterations of one structure's solve on the first mesh from the guess: its free solve's
iterate is further from a bang-bang optimum than a neighbour's walk step."""

GUESS_HANDED_VIOLATION: float = 1e-2
"""Largest constraint violation of the free solve's stopped iterate that is handed on."""

ROUND_MAX_ITER: int = 80
"""Iterations of one structure's solve. A solve stopped there within
:data:`HANDED_VIOLATION` of feasibility hands its iterate on: the next structure fixes the
throttles that reached a bound, where an interior-point solve would creep on
(:func:`sizing.studies.fast.settled`). On the Isp 1100 s edit the first structure
converged in 43."""


HANDED_VIOLATION: float = 1e-3
"""Largest constraint violation (DU, DU/TU) of a stopped structure's iterate that is handed
on to the next: at 1e-4 a walk step stopped at 2.1e-4 failed and was halved (2026-12-24
design note, from the guess)."""


MAX_ROUNDS: int = 8
"""Structures a pass tries before it keeps the last one's solution."""


STRUCTURE_GAIN: float = 1e-5
"""A pass keeps its structure once its fixed throttles' first-order gain (their bound
multipliers, in m_f/m_0) is below this, a tenth of the rule's 1e-4 on the split's change;
it frees the fewest that leave less than this fixed."""


SETTLED_GAIN: float = 1e-6
"""Two structures in a row stopped at their iteration limit whose m_f/m_0 differ by less than
this (a hundredth of the split rule's 1e-4) end the pass on the second's point: the 6.5 kg
spatial transfer's split spent seven such rounds of 80 iterations for 3e-6 (2026-12-24 design
note on the constellation planes)."""


SETTLED_VIOLATION: float = 1e-8
"""Largest constraint violation of a settled structure's point that ends a pass."""


SETTLED: float = 1e-3
"""A freed throttle this near a bound, inside an arc of that bound, is fixed again."""


MAX_REFINEMENTS: int = 3
"""Refinements of the mesh a re-solve makes before its every-segment split."""


WALKED: tuple[str, ...] = ("m0_kg", "tmax_N", "isp_s", "r_target_m", "band_m")
"""Inputs a walk moves in steps; the others (time bounds, clock) are taken at once."""


STEP_SHARE: float = 0.1
"""Largest relative change of a walked input in one step (mass, thrust, Isp, radius): a
step's optimum must lie near the last one's for the pass from its point to reach it."""


PLANE_STEP_RAD: float = math.radians(10.0)
"""Largest turn of the target orbit plane (the angle between its normals) in one walk step
of the spatial transfer."""


PLANE_STEP_MIN_RAD: float = math.radians(1.25)
"""A plane turn whose step halved below this is given up."""


TURN_DIVERGENCE: Divergence = Divergence(inf_pr=0.1, iterations=200)
"""When a step of a turned target plane is given up and halved
(:func:`sizing.studies.lunar.fast.turn`): 200 iterations in a row over a primal
infeasibility of 0.1. No rule on the objective: the 3 kg transfer's 40 deg step fell from
m_f/m_0 0.951 to 0.66 and came back to 0.9505; the 6.5 kg transfer's first 10 deg step at
5000 km stalled near 0.25 (2026-12-24 design note on the spatial transfer)."""


MIN_STEP_SHARE: float = 0.01
"""A walk whose step halved below this is given up."""


RELAY_JOIN_RATIO: float = 2.0
"""A changed target orbit keeps the neighbour's capture spiral down to the first point whose
osculating semi-major axis is below this times the new radius, and flies the capture law
from there (:func:`sizing.studies.lunar.fast.relay`)."""


RELAY_CAPTURE_SEGMENTS: int = 1500
"""A neighbour's capture phase with more segments than this is merged to about this many
before its capture is re-laid (:func:`formulations.lunar_mesh.coarsened_capture`): the
first mesh's count, on which the free solve of the 5000 km edit took 208 iterations, 23 s."""


TURN_CAPTURE_SEGMENTS: int = 3000
"""A planar transfer with no first mesh has its capture merged to about this many segments
before its plane is turned (:func:`sizing.studies.lunar.spatial.into_plane`). At 1500 the
turn leaned on the coarse mesh's own error (m_f/m_0 0.968 against 0.958) and the first
refined pass failed; at about 2000 it went to 40 deg soundly, 1317 s (2026-12-24 design note
on the constellation planes)."""


RELAY_DIVERGENCE: Divergence = Divergence(inf_pr=1.0, iterations=50, objective_rise=0.02)
"""When the free solve of a re-laid capture is given up: 50 iterations in a row over a primal
infeasibility of 1 or with m_f/m_0 more than 0.02 below the laid guess's. The 3 kg transfer
re-laid for 5000 km rose from 0.942 to 0.961; the 6.5 kg one, on a capture merged four
segments to one, fell from 0.948 to 0.88 within 100 iterations and wandered on."""


RELAY_EFFICIENCY: float = 0.3
"""The capture law's efficiency threshold (:class:`formulations.lunar_guess.CaptureLaw`) on a
re-laid capture: the paper-time scenario's, which thrusts near perilune."""


RESAMPLED_START: dict[str, float | str] = {
    ("OF_" + k if k in ("bound_mult_init_method", "constr_mult_init_max") else k): v for k, v in FROM_POINT.items()
}  # the AMPL driver of IPOPT 3.11 takes those two from an options file only
"""IPOPT options of a pass that starts from the last pass's optimum moved onto a finer mesh
(every refinement pass after the first, and the every-segment split): from the primal point
alone, the constraint multipliers are IPOPT's least-squares estimate, the bound multipliers
mu/slack (which gives back the last optimum's where its points are kept), the point is pushed
only 1e-10 off its bounds, and the barrier is fixed at tol/10 from the start (monotone), so
IPOPT works on the final barrier problem at once."""

SECONDS_PER_SEGMENT_ITERATION: float = 2.5e-4
"""IPOPT's time per iteration and segment on this 2-core machine, idle: 539 s for 1385
iterations on 1670 segments (2.3e-4), 1051 s for 799 on 5250 (2.5e-4)."""

GUARD_FACTOR: float = 10.0
"""How many times the idle rate (:data:`SECONDS_PER_SEGMENT_ITERATION`) a transfer solve may
take before its wall-clock guard stops it."""

WARM_DIVERGENCE: Divergence = Divergence(inf_pr=1.0, iterations=50, objective_rise=0.05)
"""When a mass step on the walk's first mesh (from the multipliers of an optimum, within about
1e-6 of feasibility, with the adaptive barrier) is given up as diverged: 50 iterations in a row
over a primal infeasibility of 1 or with m_f/m_0 more than 0.05 below its start."""

FIXED_BARRIER_DIVERGENCE: Divergence = Divergence(inf_pr=1.0, iterations=50, objective_rise=0.005)
"""When a converge pass (either start, :func:`pass_starts`) or a mass step on a refined mesh
(:data:`MASS_STEP_OPTIONS_REFINED`), each from a barrier fixed at 1e-9, is given up as diverged:
as :data:`WARM_DIVERGENCE`, but m_f/m_0 may fall only 0.005 below its start, since from a fixed
barrier it does not dip."""

OBJECTIVE_SCALING: float = 100.0
"""IPOPT's ``obj_scaling_factor`` in a pass that goes on from its last pass's multipliers
(:data:`CONVERGE_START`)."""

CONVERGE_START: dict[str, float | str] = {
    "mu_strategy": "monotone",
    "mu_init": 1e-9,
    "obj_scaling_factor": OBJECTIVE_SCALING,
}
"""IPOPT options of a ``converge`` pass's second start (the same mesh again, from a stopped
pass's point and multipliers, :func:`pass_starts`) and of a split piece's: the barrier fixed at
tol/10 from the start, so IPOPT goes on from where the stopped pass was instead of re-
centring."""

SMALL_REFINEMENT: float = 0.01
"""Fraction of a stopped pass's segments below which a refinement does not follow it at once
(:func:`next_pass`): the next mesh is almost its own, so that pass would only repeat the stopped
one from a worse start (the primal point)."""

CARRY_BELOW: float = 0.05
"""Largest fraction of a converged pass's segments a refinement may split for the next pass to
try the optimum's multipliers carried onto the new mesh first
(:func:`formulations.lunar_mesh.carry_multipliers`, with :data:`CONVERGE_START`, for at most
:data:`CARRIED_TRIAL_ITER` iterations), before the resampled point alone
(:func:`pass_starts`)."""

CARRIED_TRIAL_ITER: int = 100
"""Iterations a refinement's start from carried multipliers (:data:`CARRY_BELOW`) gets to reach
an optimum before the pass starts again from the resampled point alone (:func:`pass_starts`)."""

PIN_TOL_DAYS: float = 1e-3
"""A free-time pass whose start ends this close to the upper time bound solves with the time
fixed there (:func:`time_pinned`)."""

MASS_STEP_KG: float = 0.25
"""Longest step of a continuation in mass."""

MASS_STEP_GROWTH: float = 1.5
"""A continuation in mass starts with :data:`MASS_STEP_KG`; after a step that does not converge
the next is half as long, after one that does this many times longer, up to :data:`MASS_STEP_KG`
again."""

MASS_STEP_MIN_KG: float = 0.02
"""Shortest mass step tried before the continuation is given up as failed."""

MASS_STEP_MAX_ITER: int = 500
"""Iterations a mass step gets: the steps that converged took 86-386 (the warm start's adaptive
barrier)."""

MASS_WALK_REFINEMENTS: int = 2
"""Times a continuation in mass refines its mesh where it stalls: when no step of
:data:`MASS_STEP_MIN_KG` or more converges, the last optimum is refined at its own mass where
its segments are over :data:`TOLERANCE` (as a refinement pass is, from its primal point,
:data:`RESAMPLED_START`), and the walk goes on on the finer mesh from that optimum's
multipliers, with the step that failed last."""

MASS_REFINE_MAX_ITER: int = 1000
"""Iterations the walk's refinement gets (481 in the measurement of
:data:`MASS_WALK_REFINEMENTS`)."""

MASS_STEP_MAX_ITER_REFINED: int = 200
"""Iterations a mass step gets on a mesh the walk has refined, where a step stopped at this
limit within :data:`ITERATE_INF_PR` of feasibility is handed on (:func:`continue_in_mass`)."""

SETTLED_WINDOW: int = 50
"""Iterations over which a stopped mass step's m_f/m_0 must have settled
(:data:`SETTLED_SWING`)."""

SETTLED_SWING: float = 1e-4
"""A mass step stopped at its limit on a refined mesh is handed on only when its m_f/m_0 has
settled: over its last :data:`SETTLED_WINDOW` iterations it moved within this (the largest less
the smallest, from IPOPT's log)."""

MASS_STEP_OPTIONS_REFINED: dict[str, float | str] = RESAMPLED_START
"""IPOPT options of a mass step on a mesh the walk has refined: from the last step's primal
point alone (no multipliers), with the barrier fixed at 1e-9, as a refinement pass starts
(:data:`RESAMPLED_START`)."""
