"""Lunar-transfer study: minimum-fuel GEO-to-lunar-orbit transfer (seed 002 Sec 3), flown and verified.

Steps: ballistic scan of departures (:func:`formulations.lunar_guess.scan`), a capture
simulation on the best arcs until one reaches the target orbit
(:func:`formulations.lunar_guess.simulate`), laid on the three phases' meshes
(:func:`formulations.lunar_mesh.lay_trajectory`); the multi-phase Hermite-Simpson NLP
(:mod:`formulations.lunar_transfer`) solved with IPOPT and refined where its segments'
error is above the rule of :class:`formulations.lunar_verify.Tolerance`, each pass started
from the last one's solution and multipliers (:func:`refine`); a last solve with every
segment split in two, whose change of m_f/m_0 says the mesh has converged; then the
verification of the final solution segment by segment with DOP853 and against the
Jacobi-constant bound on its thrust delta-V (:func:`formulations.lunar_verify.verify`).
A transfer that fails the verification is an ``error``, with its figures and the reason.
"""

from __future__ import annotations

import dataclasses
import datetime
import math
import time
from pathlib import Path

import numpy as np
import pyomo.environ as pyo

from formulations import lunar_guess as guess
from formulations import lunar_mesh as lm
from formulations import lunar_transfer as lt
from formulations import lunar_verify as lv
from formulations.core import pbrfbp as P
from formulations.core.constants import DAY
from sizing import transfer_checkpoint, transfer_store
from sizing.catalog import Catalog
from sizing.errors import InputError, InputIssue
from sizing.results import StudyResult
from sizing.scenario import Scenario
from sizing.solvers import Divergence, Multipliers, iteration_rows, log_text, solve_nlp
from sizing.studies import lunar_fast
from sizing.studies.upstream import other_result, other_scenario


def thruster_numbers(scn: Scenario, cat: Catalog) -> tuple[float, float]:
    """Maximum thrust (N) and Isp (s) of the scenario's thruster and propellant."""
    thr = cat.thrusters[scn.vehicle.thruster]
    if thr.thrust_nom_N is None:
        raise InputError(
            [
                InputIssue(
                    str(scn.path),
                    None,
                    "vehicle.thruster",
                    f"thruster {thr.name!r} has no thrust in thrusters.csv; the lunar transfer needs T_max",
                )
            ]
        )
    return thr.thrust_nom_N, cat.performance(thr.name, scn.vehicle.propellant).isp_s


def config(scn: Scenario, cat: Catalog) -> lt.TransferConfig:
    tr = scn.transfer
    tmax, isp = thruster_numbers(scn, cat)
    return lt.TransferConfig(
        m0_kg=tr.m0_kg,
        tmax_N=tmax,
        isp_s=isp,
        c0=tr.clock_c0,
        r_target_m=tr.r_target_km * 1e3,
        band_m=tr.band_km * 1e3,
        dv0_max_ms=tr.dv0_max_kms * 1e3 if tr.dv0_max_kms > 0 else None,
        tf_days=(tr.tf_min_days, tr.tf_max_days),
        r_departure_m=tr.r_departure_km * 1e3,
        r_capture_m=tr.r_capture_km * 1e3,
    )


TOLERANCE = lv.Tolerance()
"""The verification rule every shipped transfer meets."""


def find_guess(scn: Scenario, cfg: lt.TransferConfig, progress=lambda s: None) -> dict:
    """Scan, then simulate the capture on the best arcs until one reaches the target orbit."""
    tr = scn.transfer
    w = tuple(tr.scan_window_days)
    if len(w) != 2 or not 0 < w[0] < w[1]:
        raise InputError(
            [
                InputIssue(
                    str(scn.path),
                    None,
                    "transfer.scan_window_days",
                    f"expected two increasing positive days [start, end], got {list(w)}",
                )
            ]
        )
    angles = np.linspace(0.0, 2 * np.pi, tr.scan_angles, endpoint=False)
    t0 = time.perf_counter()
    arcs = guess.scan(angles, np.asarray(tr.scan_dv_ms), angles, window_days=w, c0=cfg.c0)
    scan_s = time.perf_counter() - t0
    near = sorted((a for a in arcs if a.r_min_m < 40000e3), key=lambda a: a.energy)
    progress(f"  scan: {len(arcs)} arcs in {scan_s:.1f} s, {len(near)} pass within 40000 km of the Moon")
    captured = []
    tried = 0
    fixed = cfg.tf_days[0] == cfg.tf_days[1]
    for arc in near[: tr.candidates]:
        # stop within the arrival band (at least 20 km): a wider orbit is perturbed more
        law = guess.CaptureLaw(
            r_target_m=cfg.r_target_m,
            tol_m=max(20e3, cfg.band_m),
            t_on_days=arc.t_min_days - 3.0,
            efficiency=tr.capture_efficiency,
        )
        sol, reached = guess.simulate(
            arc, cfg.m0_kg, cfg.tmax_N, cfg.isp_s, law=law, c0=cfg.c0, t_max_days=cfg.tf_days[1]
        )
        tried += 1
        if reached and fixed:
            # the time of flight is fixed: the guess coasts on the orbit to it (lunar_guess.coast_to)
            sol, law = guess.coast_to(sol, arc, law, cfg.tf_days[1], c0=cfg.c0)
        if reached:
            captured.append((arc, sol, law))
    if not captured:
        return {"arc": None, "scan_arcs": len(arcs), "scan_s": scan_s, "tried": tried, "captured": []}
    captured.sort(key=lambda c: -c[1].y[5, -1])
    arc, sol, law = captured[0]
    t_f = sol.y[0, -1] * P.TU / DAY
    held = f" and coasts on it to {t_f:.1f} d" if math.isfinite(law.t_off_days) else ""
    progress(
        f"  capture guess ({tried} arcs simulated): arc r_min {arc.r_min_m / 1e3:.0f} km at "
        f"{arc.t_min_days:.1f} d reaches the target at {min(t_f, law.t_off_days):.1f} d{held}, "
        f"m_f/m_0 {sol.y[5, -1] / cfg.m0_kg:.4f}, s {sol.t[-1]:.0f}"
    )
    return {
        "arc": arc,
        "sol": sol,
        "law": law,
        "scan_arcs": len(arcs),
        "scan_s": scan_s,
        "tried": tried,
        "tf_days": t_f,
        "mf_m0": sol.y[5, -1] / cfg.m0_kg,
        "captured": captured,
    }


def laid_guess(scn: Scenario, cfg: lt.TransferConfig, captured) -> dict:
    """A captured guess (arc, simulation, law) laid on the initial meshes of the phases."""
    arc, sim, law = captured
    return lm.lay_trajectory(sim.sol, float(sim.t[-1]), cfg.c0, law.control, cfg, arc.phi0, initial_counts(scn))


def best_start(scn: Scenario, cfg: lt.TransferConfig, captured: list, *, log_dir=None, progress=lambda s: None):
    """Solve each of the first ``transfer.starts`` captured guesses on the initial mesh and
    return (laid guess, its optimum, the optimum's multipliers, one record per start) of the
    one that keeps the most mass. The optimum and multipliers are None when no start
    converged (refinement then starts from the best guess as usual)."""
    tr = scn.transfer
    records, best = [], None
    for k, c in enumerate(captured[: tr.starts]):
        start = laid_guess(scn, cfg, c)
        m, res, build_s = solve_from_primal(scn, cfg, start, log_dir=log_dir, name=f"{scn.name}-start{k + 1}")
        arc = c[0]
        rec = {
            "start": k + 1,
            "arc_days": arc.t_min_days,
            "arc_r_min_km": arc.r_min_m / 1e3,
            "sun_phase0_rad": arc.phi0,
            "guess_mf_m0": float(c[1].y[5, -1] / cfg.m0_kg),
            "status": res.status,
            "iterations": res.iterations,
            "wall_s": res.wall_s,
            "mf_m0": float(pyo.value(m.transfer.mf)) if res.ok else None,
        }
        records.append(rec)
        progress(
            f"  start {k + 1} of {min(tr.starts, len(captured))} (arc at {arc.t_min_days:.1f} d, Sun phase "
            f"{arc.phi0:.2f} rad): {res.status} after {res.iterations} iterations in {res.wall_s:.0f} s"
            + (f", m_f/m_0 {rec['mf_m0']:.6f}" if res.ok else "")
        )
        if chosen_start(records) == k:
            best = (start, lt.solution(m.transfer), res.multipliers)
    if best is None:
        return laid_guess(scn, cfg, captured[0]), None, None, records
    records[chosen_start(records)]["chosen"] = True
    return best[0], best[1], best[2], records


def chosen_start(records: list) -> int | None:
    """Index of the start that keeps the most mass among those that converged (the first of
    equals, so that a later start must beat it), or None when none did."""
    ok = [(r["mf_m0"], -k) for k, r in enumerate(records) if r["mf_m0"] is not None]
    return -max(ok)[1] if ok else None


IPOPT_OPTIONS = {"mu_strategy": "adaptive", "mu_max": 1e-2, "constr_viol_tol": 1e-9}
"""IPOPT options of the collocation solve beyond the solver layer's defaults. The cap on the
barrier parameter is measured, not derived: from the same 3 kg guess the transfer converged
in 1135 iterations with ``mu_max`` 1e-2, 1828 without a cap (the adaptive rule raises mu to
about 0.03 in the first ten iterations and the throttles leave their bounds) and more slowly
again with 1e-3 (m_f/m_0 0.945 after 668 iterations, where 1e-2 had 0.951 by 600)."""


WARM_MAX_ITER = 1500
"""Iterations a pass on an unchanged mesh gets from the last pass's point (the ``converge``
pass, :func:`pass_starts`: the optimum of the mesh that met the rule, when the refinement
pass that reached it stopped at :data:`INTERMEDIATE_MAX_ITER`). Measured on the 3 kg
transfer: the 5359-segment mesh's optimum took 366 iterations from its stopped pass's
multipliers.
Before :func:`continue_in_mass` the mass continuation used it too, on the source's
refined mesh."""


SPLIT_MAX_ITER = 1500
"""Iterations one solve gives the every-segment split (from :data:`RESAMPLED_START`, then in
pieces of :data:`SPLIT_PIECE_ITER`). It measures how much m_f/m_0 still moves, so it must
converge; a split that stops here leaves the mesh that met the rule as the result,
unverified, with how far m_f/m_0 had moved, and its last iterate is kept with the progress
(``--store-transfer``), where the next solve goes on with it. Measured on the 3 kg
transfer: the split of the converged 5359-segment mesh (10,718 segments) was optimal after
150 + 3 iterations; the split of the pipeline's 6649-segment optimum (13,298 segments) crept
(m_f/m_0 from 0.949881 to 0.949894 by iteration 372, about 3e-8 an iteration, many
throttles 1e-4 off their bounds, where the objective is nearly flat in them) and was
optimal after 512 iterations, m_f/m_0 0.949898 (+1.8e-5)."""


SPLIT_PIECE_ITER = 300
"""Iterations of one piece of the every-segment split: a piece that stops short is kept
(``keep``: the progress with ``--store-transfer``, and the checkpoint) and the next piece
goes on from its iterate, from the point alone first (:func:`pass_starts`). IPOPT 3.11's AMPL driver
writes no iterate when it is killed, so without pieces a solve stopped during a creeping
split lost all of it: the 3 kg free-time split (11,700 segments, about 5 s an iteration
beside another solve) had moved m_f/m_0 from 0.954262 to 0.954294 by iteration 430, still
creeping at 5e-8 an iteration."""


INTERMEDIATE_MAX_ITER = 500
"""Iterations an intermediate refinement pass gets from the last pass's multipliers. Its
solution is only the start of the next, finer pass, so a pass that stops at this limit
with a feasible iterate (:data:`ITERATE_INF_PR`) hands that iterate on; the mesh that
meets the rule is then solved to optimality before the every-segment split. Measured on
the 3 kg transfer: the first refined mesh (5100 segments) had reached m_f/m_0 0.94986 of
its 0.94990 after 600 of 1400 iterations, the rest spent creeping at mu 1e-11."""

ITERATE_INF_PR = 1e-2
"""Largest primal infeasibility (DU, DU/TU) of a stopped iterate that a refinement pass hands
on: about what the next pass starts from anyway on a freshly split mesh (resampled from an
optimum: 1.6e-3), so starting again from the last pass's point alone would only lose the
iterations. Measured on the 3 kg transfer: near their limit the iterates of the refined
meshes swing between 1e-7 and 4e-4 (3337 segments stopped at 500 iterations with 8.9e-5,
6300 segments with 3.8e-4), while a start from the primal point alone fell back to
m_f/m_0 0.917 and had to climb again."""


RESAMPLED_START = {
    ("OF_" + k if k in ("bound_mult_init_method", "constr_mult_init_max") else k): v
    for k, v in lunar_fast.FROM_POINT.items()
}  # the AMPL driver of IPOPT 3.11 takes those two from an options file only
"""IPOPT options of a pass that starts from the last pass's optimum moved onto a finer mesh
(every refinement pass after the first, and the every-segment split): from the primal
point alone, the constraint multipliers are IPOPT's least-squares estimate, the bound
multipliers mu/slack (which gives back the last optimum's where its points are kept), the
point is pushed only 1e-10 off its bounds, and the barrier is fixed at tol/10 from the start
(monotone), so IPOPT works on the final barrier problem at once.

Why not the last pass's multipliers carried onto the new mesh (as densities; the code did
so until this was measured): a Simpson multiplier is the discrete costate, and in the
capture spiral it turns by about h df/dx, of order one, over a segment, so giving both
pieces their segment's is a poor start. Measured on the 3 kg transfer:

- the converged 5359-segment mesh split to 10,718 segments: from the carried multipliers
  the dual infeasibility started at 2.16 (1.2e-3 on the same mesh) and the run diverged
  (primal infeasibility 1.7-4.2 at iteration 200); from the least-squares multipliers it
  started at 4.3e-2 and, with the adaptive barrier, still wandered (1e-3 after 150
  iterations); with these options it was back within 1e-9 of feasibility by iteration 145
  and `optimal` 3 iterations later, from that iterate, at m_f/m_0 0.949911 (4.2e-6 below
  the coarse optimum);
- the first refinement (1670 -> 3317 segments): from the carried multipliers (dual
  infeasibility 7.0 at the start) IPOPT fell into its restoration phase at m_f/m_0 0.9417
  by iteration 153; with these options m_f/m_0 rose steadily from the first pass's 0.949638
  to 0.949806 at the 500-iteration limit (iterate within 8.9e-4 of feasibility; largest
  jumps 0.175 km and 0.0072 m/s, correction 2.16 m/s), where the carried multipliers had
  given 0.949782 and 4.97 m/s in the last stop's run."""


SECONDS_PER_SEGMENT_ITERATION = 2.5e-4
"""IPOPT's time per iteration and segment on this 2-core machine, idle: 539 s for 1385
iterations on 1670 segments (2.3e-4), 1051 s for 799 on 5250 (2.5e-4)."""


GUARD_FACTOR = 10.0
"""How many times the idle rate (:data:`SECONDS_PER_SEGMENT_ITERATION`) a transfer solve
may take before its wall-clock guard stops it. Three was not enough: beside a test suite and
another transfer solve on this 2-core machine, the paper-time 3 kg transfer's second pass
(3187 segments) ran at 9.7e-4 s a segment-iteration, 3.9 times the idle rate, and its guard
stopped it after 387 of its 500 iterations."""


def guard_s(time_limit_s: float, segments: int, max_iter: int) -> float:
    """The wall-clock guard of a transfer solve: the scenario's ``time_limit_s`` or, when
    larger, :data:`GUARD_FACTOR` times what ``max_iter`` iterations take on this mesh at the
    measured rate, so that the iteration limit, not the clock or the machine's load, ends a
    solve."""
    return max(time_limit_s, GUARD_FACTOR * SECONDS_PER_SEGMENT_ITERATION * segments * max_iter)


WARM_DIVERGENCE = Divergence(inf_pr=1.0, iterations=50, objective_rise=0.05)
"""When a mass step on the walk's first mesh (from the multipliers of an optimum, within about
1e-6 of feasibility, with the adaptive barrier) is given up as diverged: 50 iterations in a
row over a primal infeasibility of 1 or with m_f/m_0 more than 0.05 below its start. Measured
on the IPOPT logs of the 6.5 kg walks: the 13 converged mass steps on 3179 segments had at
most 5 iterations in a row over a primal infeasibility of 1 (14.7 at most) and let m_f/m_0
fall by at most 0.026 (the adaptive barrier's dip), the converge passes 9-12 neither; the
5.397 kg step, which went on to a Hessian perturbation of 1e2 and 30 s an iteration (stopped
by hand at iteration 273, 17 minutes), trips at iteration 148; the 5.728 kg step (m_f/m_0
0.82, primal infeasibility 17) at 124; the 5.152 kg step, which failed at its 1000-iteration
limit, at 439; the 5.903 kg step, feasible to 5e-2 but at m_f/m_0 0.80 from 0.941, at 191;
and the 6.5 kg converge pass 7, which fell into the restoration phase and stayed at 1.35
(stopped by hand at iteration 841), at 721. Refinement passes, which start from a point
moved onto a finer mesh, are not held to it: none of theirs was measured. A run from a
barrier fixed at 1e-9 is held to :data:`FIXED_BARRIER_DIVERGENCE`."""

FIXED_BARRIER_DIVERGENCE = Divergence(inf_pr=1.0, iterations=50, objective_rise=0.005)
"""When a converge pass (either start, :func:`pass_starts`) or a mass step on a refined mesh
(:data:`MASS_STEP_OPTIONS_REFINED`), each from a barrier fixed at 1e-9, is
given up as diverged: as :data:`WARM_DIVERGENCE`, but m_f/m_0 may fall only 0.005 below its
start, since from a fixed barrier it does not dip. Measured on the 6.5 kg logs: the
free-time converge passes 8-16 (and pass 7 run again) never fell below their start by more
than 1.2e-7, the fixed-barrier mass steps 5.827 -> 5.847 -> 5.877 -> 5.907 -> 5.937 kg by
at most 1.5e-4, where the adaptive ones from the same 5.827 kg optimum fell by 0.036-0.136. The
free-time converge pass 17
fell into IPOPT's restoration phase at iteration 129, came back at m_f/m_0 0.934 (0.0105
under its start) with steps of 1e5-1e6, and was stopped by hand at 335 before its limit
could hand that iterate on: this rule trips it at 273, the 0.05 one not at all; pass 7 it
trips at 718."""


def solve_collocation(
    cfg: lt.TransferConfig,
    start: dict,
    *,
    max_iter: int,
    tol: float,
    time_limit_s: float,
    log_dir=None,
    name: str = "lunar",
    multipliers: Multipliers | None = None,
    load_last_iterate: bool = False,
    options: dict | None = None,
    divergence: Divergence | None = None,
    progress=None,
):
    """Build the block on ``start``'s mesh, load it (and, from a neighbouring optimum, its
    multipliers) and solve with IPOPT under the guard of :func:`guard_s`; ``options`` are
    added to :data:`IPOPT_OPTIONS`, and ``divergence`` (:data:`WARM_DIVERGENCE`,
    :data:`FIXED_BARRIER_DIVERGENCE`) stops it where it diverges. Returns (model, SolveResult with the solution's
    multipliers, build_s)."""
    t0 = time.perf_counter()
    m = pyo.ConcreteModel()
    m.transfer = pyo.Block()
    lt.build(m.transfer, cfg, lt.mesh_of(start))
    lt.initialize(m.transfer, start)
    build_s = time.perf_counter() - t0
    guard = guard_s(time_limit_s, len(start["phase"]), max_iter)
    res = solve_nlp(
        m,
        name=name,
        max_iter=max_iter,
        tol=tol,
        time_limit_s=guard,
        log_dir=log_dir,
        options={**IPOPT_OPTIONS, **(options or {})},
        multipliers=multipliers,
        keep_multipliers=True,
        load_last_iterate=load_last_iterate,
        divergence=divergence,
        progress=progress,
    )
    return m, res, build_s


def stopped_by(res) -> str:
    """What ended an unconverged solve, for a progress line: the wall-clock guard of
    :func:`guard_s` (the machine was slower than measured) or the solver itself."""
    if res.termination == "maxTimeLimit":
        return "stopped by the wall-clock guard"
    if res.termination == "diverged":
        return f"diverged: {res.extra['divergence']}"
    return res.termination


def solve_from_primal(
    scn: Scenario, cfg: lt.TransferConfig, start: dict, *, log_dir, name: str, load_last_iterate: bool = False
):
    """:func:`solve_collocation` from a primal point alone, with the scenario's solver limits."""
    return solve_collocation(
        cfg,
        start,
        max_iter=scn.solver.max_iter,
        tol=scn.solver.tol,
        time_limit_s=scn.solver.time_limit_s,
        log_dir=log_dir,
        name=name,
        load_last_iterate=load_last_iterate,
    )


OBJECTIVE_SCALING = 100.0
"""IPOPT's ``obj_scaling_factor`` in a pass that goes on from its last pass's multipliers
(:data:`CONVERGE_START`). A throttle's gradient of the objective is about its segment's
``mdot h``, 1e-5 to 1e-4, so its bound multiplier is as small, and at a barrier of 1e-9 a
throttle on a bound sits mu/z, 1e-5 to 1e-4, inside it, where the objective is nearly flat
in it. Scaling the objective scales those multipliers with it, so that the same barrier
holds the throttles 100 times nearer their bounds. Measured side by side from the 6.5 kg
free-time transfer's pass 6 (6342 segments, m_f/m_0 0.943690, inf_pr 3.6e-3), 300
iterations with :data:`CONVERGE_START` each: unscaled, m_f/m_0 0.943863 bought with
infeasibility (inf_pr 3.0e-3); scaled by 100, 0.943769 at inf_pr 2.2e-5, 234 segments
over the rule and an estimated correction of 0.74 m/s (0.943875, 2.1e-5, 235, 0.75 m/s at
900 iterations). From the 3 kg free-time transfer's first-mesh optimum (1670 segments),
re-solved from its point to 0.953958: optimal again after 1 iteration unscaled, after 12
scaled, at 0.953960 (the stored optimum's figure). Not in :data:`RESAMPLED_START`: the 3 kg
transfer's first refinement (3307 segments, from that optimum's point) stopped at its
500 iterations at m_f/m_0 0.954084 with it, 0.954105 without, feasible to 4.2e-8 against
6.2e-3 but 2233 segments over the rule; nor larger: 1e4 from the 6.5 kg pass 7 crept at the
same rate as 100 (0.943942 and 0.943941 after 150 iterations)."""

CONVERGE_START = {"mu_strategy": "monotone", "mu_init": 1e-9, "obj_scaling_factor": OBJECTIVE_SCALING}
"""IPOPT options of a ``converge`` pass's second start (the same mesh again, from a stopped
pass's point and multipliers, :func:`pass_starts`) and of a split piece's: the barrier
fixed at tol/10 from the start, so IPOPT goes on from where the stopped pass was instead of
re-centring. Measured from the 3 kg transfer's pass 4 (5815
segments, stopped at its limit within 9e-6 of feasibility): with the adaptive barrier the
barrier rose from 1e-11 to 1e-6 by iteration 2 and the run diverged (primal infeasibility
9.7 by iteration 38, 15.6 by 118, m_f/m_0 down to 0.9446), and so did the 6.5 kg pass 4's
(493 by iteration 96); with these options the 3 kg run stayed within 3e-3 of feasibility,
m_f/m_0 rising slowly (0.954194 to 0.954228 by iteration 500), and was optimal after 1045
iterations at 0.954262 (before :data:`OBJECTIVE_SCALING`)."""


SMALL_REFINEMENT = 0.01
"""Fraction of a stopped pass's segments below which a refinement does not follow it at
once (:func:`next_pass`): the next mesh is almost its own, so that pass would only repeat
the stopped one from a worse start (the primal point). Measured: the three refinements that
added under 1 % of the segments all stopped at their 500-iteration limit (3 kg: 21 segments
added to 5815, then 2 to 5836; 6.5 kg: 24 to 6318), the last two swinging out to 5.5e-3 and
8.2e-3 of infeasibility, while the 5359-segment mesh's optimum took 366 iterations from its
stopped pass's multipliers (:data:`WARM_MAX_ITER`); the refinements that added 3.5-98 %
were no such repeats."""


def before_split(passes: list[dict], over: bool, handed: int | None, max_passes: int) -> str:
    """What :func:`refine` does next before its every-segment split, ``over`` saying whether
    segments of the last pass are over the rule: ``refine`` while they are and passes are left
    (the pass's kind then from :func:`next_pass`), ``unmeasured`` when they are and none are
    left; on a mesh within the rule, ``split`` from a converged pass, else ``converge``: the
    stopped pass's optimum first, on its own mesh. The rule is checked again on that
    optimum, which may move segments over it; when the converge pass (``handed``, the pass
    count after it) stops too, it is handed on to the split as it is."""
    if over:
        return "refine" if len(passes) < max_passes else "unmeasured"
    if passes[-1]["converged"] or len(passes) == handed:
        return "split"
    return "converge"


def next_pass(passes: list[dict], added: int) -> str:
    """The kind of the next pass while segments are over the rule, when the refinement would
    add ``added`` segments: ``refine`` (split where the error is, from the primal point) or
    ``converge`` (the same mesh again, from the last pass's multipliers), when the last pass
    was a ``converge`` pass that stopped at its limit, or a refinement that stopped at its
    limit and either

    - the refinement is small (:data:`SMALL_REFINEMENT`), or
    - it left a larger share of its segments over the rule than the pass before it (a share:
      a finer mesh has more segments to be over). A stopped pass is handed on at any primal
      infeasibility within :data:`ITERATE_INF_PR`, and the iterate it stops on may be
      mid-swing, buying m_f/m_0 with infeasibility; the error estimate then measures the
      infeasibility, not the mesh. Measured: the 3 kg transfer's pass 6 stopped at inf_pr
      5.5e-3 with 2018 segments over the rule where pass 5 had left 2, the 6.5 kg transfer's
      pass 4 at 8.2e-3 with 4219 where pass 3 had left 24; splitting on them would have grown
      the meshes by a third or more.
    """
    last = passes[-1]
    if last["converged"]:
        return "refine"
    if last["kind"] == "converge":
        return "converge"  # stopped at its limit: on from where it stopped, its state kept
    if last["kind"] != "refine":
        return "refine"
    if added < SMALL_REFINEMENT * last["segments"]:
        return "converge"
    if len(passes) >= 2:
        share = [p["segments_over_tolerance"] / p["segments"] for p in passes[-2:]]
        if share[1] > share[0]:
            return "converge"
    return "refine"


CARRY_BELOW = 0.05
"""Largest fraction of a converged pass's segments a refinement may split for the next pass
to try the optimum's multipliers carried onto the new mesh first
(:func:`formulations.lunar_mesh.carry_multipliers`, with :data:`CONVERGE_START`, for at most
:data:`CARRIED_TRIAL_ITER` iterations), before the resampled point alone
(:func:`pass_starts`). Below it almost every constraint keeps its exact multiplier. Measured
on the 3 kg free-time transfer: from the primal point, refinements of 21 and then 2 of
about 5800 segments each stopped at their 500-iteration limit; the large first refinements
(a third to a half of the segments split) keep the measured primal start."""


CARRIED_TRIAL_ITER = 100
"""Iterations a refinement's start from carried multipliers (:data:`CARRY_BELOW`) gets to
reach an optimum before the pass starts again from the resampled point alone
(:func:`pass_starts`). Measured: on the 3 kg free-time transfer (32 of 5400 segments split)
the carried start was optimal after 15 iterations, where the point alone was still swinging
(primal infeasibility 5e-3) at iteration 86; on the 6.5 kg paper-time transfer (21 of 5536
split) the carried start was still creeping 166 iterations in (dual infeasibility 12-14,
steps of 1e-3), as pass 2 had to its 500-iteration limit (161 split), where the point alone
was optimal after 127 iterations (about 270 s) at m_f/m_0 0.937451."""


def carried_start(passes: list[dict], multipliers: Multipliers | None, mesh: lt.Mesh, pieces) -> Multipliers | None:
    """The multipliers a refinement pass tries first (:func:`pass_starts`): the last pass's,
    carried onto ``mesh.split(pieces)``, when that pass converged (its optimum's) and the
    refinement splits under :data:`CARRY_BELOW` of its segments; else None (the primal
    start)."""
    k = np.asarray(pieces, int)
    if multipliers is None or not passes[-1]["converged"] or (k > 1).mean() >= CARRY_BELOW:
        return None
    return Multipliers(
        *(lm.carry_multipliers(getattr(multipliers, f), mesh, k) for f in ("constraints", "lower", "upper"))
    )


def _pass_record(k: int, kind: str, sol: dict, res, build_s: float, start: str, est: dict, ratio: np.ndarray) -> dict:
    return {
        "pass": k,
        "kind": kind,
        "segments": int(len(sol["phase"])),
        "segments_per_phase": [int(c) for c in lt.mesh_of(sol).counts],
        "iterations": res.iterations,
        "wall_s": res.wall_s,
        "build_s": build_s,
        "status": res.status if res.ok else f"iteration limit (inf_pr {res.extra['inf_pr']:.1e})",
        "converged": res.ok,
        "start": start,
        "mf_m0": float(sol["mr"][-1]),
        "max_position_jump_km": float(est["position_km"].max()),
        "max_velocity_jump_ms": float(est["velocity_ms"].max()),
        "correction_dv_ms": float(est["velocity_ms"].sum()),
        "segments_over_tolerance": int((ratio > 1).sum()),
    }


PassStart = tuple[Multipliers | None, dict | None, Divergence | None, str, int | None]


def stopped_feasible(res) -> bool:
    """An optimum, or a run stopped at its iteration limit on an iterate within
    :data:`ITERATE_INF_PR` of feasible: an intermediate pass hands it on (INTERMEDIATE_MAX_ITER)."""
    return res.ok or bool(res.extra.get("last_iterate") and res.extra["inf_pr"] <= ITERATE_INF_PR)


def start_taken(kind: str, res, *, trial, warm: bool, last: bool) -> bool:
    """Whether a pass of ``kind`` takes the run ``res`` of one of its starts
    (:func:`pass_starts`) or goes on to the next: a trial (``trial`` iterations) must reach an
    optimum, any other start may stop on a feasible iterate (:func:`stopped_feasible`). A
    split's start from its point alone (not ``warm``) is kept whenever it stops at its
    iteration limit (a piece: the next goes on from it), and a split's ``last`` start is kept
    as it ends; a split's point start that fails otherwise goes on to its kept multipliers."""
    if res.ok:
        return True
    if trial:
        return False
    if stopped_feasible(res):
        return True
    return kind == "split" and ((bool(res.extra.get("last_iterate")) and not warm) or last)


def pass_starts(kind: str, multipliers, resampled: bool, carried: bool, origin: str) -> list[PassStart]:
    """The starts a pass of :func:`refine` tries in turn, each as (multipliers, IPOPT options,
    divergence rule, the record's ``start``, a trial's iteration limit), before IPOPT's default
    start from the primal point (``cold``). A start is left for the next when its run fails,
    is cut as diverged, or stops beyond :data:`ITERATE_INF_PR`; a trial (a limit given) when
    it is not optimal within that limit.

    - ``converge`` (the same mesh again): from the stopped pass's point alone
      (:data:`RESAMPLED_START`), then from its multipliers (:data:`CONVERGE_START`), each held
      to :data:`FIXED_BARRIER_DIVERGENCE`, as the walk's steps on a refined mesh are
      (:data:`MASS_STEP_OPTIONS_REFINED`). Measured on the 6.5 kg paper-time transfer (5375
      and 5536 segments): from the point alone, the walk's last step's problem and then pass
      2's (stopped at 500 iterations, inf_pr 1.1e-4) each reached IPOPT's acceptable level,
      after 69 iterations (m_f/m_0 0.937206 -> 0.937228) and 67 (0.937421 -> 0.937426); from
      their multipliers, both crept, dual infeasibility 0.3-16: 800 iterations later at
      0.937480, 100 later at 0.937442. The creep finds better neighbours (the problem is
      nonconvex), but never an optimum to verify.
    - a refinement with multipliers ``carried`` onto it (:func:`carried_start`): from them
      (:data:`CONVERGE_START`) as a trial of :data:`CARRIED_TRIAL_ITER`, then from the
      resampled point alone.
    - another refinement: from the multipliers given (the last pass's, on its own mesh, with
      the adaptive barrier) or, when ``resampled`` (an optimum moved onto a finer mesh), from
      its point alone.
    - ``split``: from its point alone (:data:`RESAMPLED_START`), which is kept even when it
      stops (a piece), then, if that run fails, from the kept split's multipliers when given
      (:data:`CONVERGE_START`). The same order as a converge pass, for the same reason:
      measured on the 4.5 kg free-time split (13,338 segments), four pieces of 300 iterations
      each from the last piece's multipliers crept from m_f/m_0 0.951175 to 0.951203 (about
      1e-8 an iteration, inertia corrected at every iteration), and 114 more from them were
      still creeping into the restoration phase; from that iterate's point alone the split was
      optimal after 49 iterations (381 s), at 0.951189.
    """
    point = (None, RESAMPLED_START, None, origin, None)
    if kind == "converge":
        held = FIXED_BARRIER_DIVERGENCE
        warm = [(multipliers, CONVERGE_START, held, "warm", None)] if multipliers is not None else []
        return [(None, RESAMPLED_START, held, "point", None), *warm]
    if carried:
        return [(multipliers, CONVERGE_START, None, "carried", CARRIED_TRIAL_ITER), point]
    if kind == "split":
        warm = [(multipliers, CONVERGE_START, None, "warm", None)] if multipliers is not None else []
        return [point, *warm]
    if multipliers is not None:
        return [(multipliers, None, None, "warm", None)]
    return [point] if resampled else []


def refine(
    cfg: lt.TransferConfig,
    start: dict,
    multipliers: Multipliers | None,
    scn: Scenario,
    *,
    log_dir=None,
    progress=lambda s: None,
    on_pass=None,
    stored: transfer_store.StoredTransfer | None = None,
    resume: dict | None = None,
    keep=None,
    first: str = "refine",
) -> dict:
    """Solve, refine where the segments' error is above :data:`TOLERANCE`, solve again from the
    last solution and multipliers, until no segment is above it (or ``refine_passes``); then
    once more with every segment split in two, to measure how much m_f/m_0 still moves.

    With ``stored`` (a verified transfer of this problem; ``start`` is then its parent) the
    first pass starts from that optimum's point as a refined pass does (:data:`RESAMPLED_START`)
    and the split from the stored split, when the first pass kept the parent's mesh.

    Returns ``{status, passes}`` and either ``message`` (a solve failed) or ``sol``,
    ``multipliers`` and ``mf_change``: the split's change of m_f/m_0, None when the passes
    ran out before every segment met the rule (so no split was solved) or when the split's
    solve failed (then ``split`` says how). ``sol`` is the last solution: the split's when
    it was solved, and then ``parent`` is the solution it was split from; ``coarse`` is the
    first pass's optimum with its multipliers (None when that pass stopped short).
    ``on_pass(record, sol, multipliers)``, when
    given, sees every pass as it ends (to keep or plot it).

    ``first`` is the first pass's kind (:func:`first_pass`): ``converge`` solves ``start``
    again on its own mesh, first from its point alone (:func:`pass_starts`).

    A pass solved with the time pinned at its upper bound (:func:`time_pinned`) whose
    optimum shows the bound does not bind (:func:`bound_released`) is followed by a
    ``converge`` pass on its mesh with the time free, and every later pass is free too.

    ``keep(passes=, sol=, multipliers=, coarse=)``, when given, sees the state after every
    pass before the split, and after every piece of the split that stops short, with
    ``split=`` (its ``sol`` and ``multipliers``); ``resume`` (such a state) goes on from it
    instead of from ``start`` (:mod:`sizing.transfer_checkpoint`), with the split when it
    has one.
    """
    tr = scn.transfer
    passes: list[dict] = []
    freed = []  # the bound a pinned optimum showed not to bind: every pass after it solves with the time free

    def run(pass_cfg, sol_in, mult_in, k, kind, resampled, origin, carried):
        cap = {"refine": INTERMEDIATE_MAX_ITER, "converge": WARM_MAX_ITER, "split": SPLIT_PIECE_ITER}[kind]
        limit = min(scn.solver.max_iter, cap)

        common = dict(
            max_iter=limit,
            tol=scn.solver.tol,
            time_limit_s=scn.solver.time_limit_s,
            log_dir=log_dir,
            name=f"{scn.name}-pass{k}",
            # a stopped split is kept to say how far m_f/m_0 had moved, never as the result;
            # a stopped converge pass is handed on to be converged further (next_pass)
            load_last_iterate=True,
            progress=progress,
        )
        starts = pass_starts(kind, mult_in, resampled, carried, origin)
        for n, (mult_try, opts, held, label, trial) in enumerate(starts):
            m, res, build_s = solve_collocation(
                pass_cfg,
                sol_in,
                multipliers=mult_try,
                options=opts,
                divergence=held,
                **{**common, "max_iter": min(limit, trial or limit)},
            )
            if start_taken(kind, res, trial=trial, warm=mult_try is not None, last=n == len(starts) - 1):
                return m, res, build_s, label
            progress(f"  pass {k}: {label} start {res.status} ({stopped_by(res)}) after {res.iterations} iterations")
        # again from the primal point alone, with IPOPT's default start; a refinement pass that
        # stops there on a feasible iterate hands it on as any intermediate pass does (the
        # first pass from a guess included: it would otherwise lose the whole iteration limit)
        m, res, build_s = solve_from_primal(
            scn, pass_cfg, sol_in, log_dir=log_dir, name=f"{scn.name}-pass{k}", load_last_iterate=True
        )
        if res.extra.get("last_iterate") and not stopped_feasible(res):
            res = dataclasses.replace(res, extra={**res.extra, "last_iterate": False})
        return m, res, build_s, "cold"

    def solve_pass(sol_in, mult_in, kind, resampled=True, origin="resampled", carried=False):
        k = len(passes) + 1
        pinned = cfg if freed else time_pinned(cfg, sol_in)
        m, res, build_s, begun = run(pinned, sol_in, mult_in, k, kind, resampled, origin, carried)
        if not (res.ok or res.extra.get("last_iterate")):
            return (
                None,
                None,
                None,
                (
                    f"IPOPT {res.status} ({res.termination}) on pass {k} "
                    f"({len(sol_in['phase'])} segments) after {res.iterations} iterations; "
                    f"log {res.log_path}"
                ),
            )
        sol = lt.solution(m.transfer)
        est = lv.fast_segment_errors(sol, cfg)
        ratio = TOLERANCE.error_ratio(est)
        rec = _pass_record(k, kind, sol, res, build_s, begun, est, ratio)
        if pinned is not cfg:
            rec["time_pinned_days"] = pinned.tf_days[1]
        elif freed and not any("time_freed_from_days" in p for p in passes):
            rec["time_freed_from_days"] = freed[0]
        passes.append(rec)
        progress(
            f"  pass {k} ({kind}): {rec['segments']} segments {rec['segments_per_phase']}, {rec['status']} "
            f"after {res.iterations} IPOPT iterations in {res.wall_s:.1f} s ({begun} start); "
            f"m_f/m_0 {rec['mf_m0']:.6f}; estimated largest jumps {rec['max_position_jump_km']:.3g} km, "
            f"{rec['max_velocity_jump_ms']:.3g} m/s, correction {rec['correction_dv_ms']:.3g} m/s; "
            f"{rec['segments_over_tolerance']} segments over tolerance"
        )
        if on_pass is not None:
            on_pass(rec, sol, res.multipliers)
        return sol, res.multipliers, ratio, None

    def kept(sol, mult):
        if keep is not None:
            keep(passes=passes, sol=sol, multipliers=mult, coarse=coarse)

    def unpinned(sol, mult, ratio, err):
        # a pinned optimum whose bound does not bind: the same mesh again with the time free
        if err is None and not freed and bound_released(passes[-1], mult):
            freed.append(passes[-1]["time_pinned_days"])
            progress(
                f"  pass {passes[-1]['pass']}: one more day at the {freed[0]:g} d bound would change m_f/m_0 by "
                f"{time_bound_gain(mult):+.2g}: the bound does not bind, so the passes from here solve with the "
                "time free"
            )
            sol, mult, ratio, err = solve_pass(sol, mult, "converge")
            if err is None:
                kept(sol, mult)
        return sol, mult, ratio, err

    def unmeasured(**why):
        # the mesh reached so far as the result, its convergence of m_f/m_0 unmeasured
        return {
            "status": "ok",
            "passes": passes,
            "sol": sol,
            "multipliers": mult,
            "mf_change": None,
            "coarse": coarse,
            **why,
        }

    split = None
    if resume is not None:
        passes.extend(resume["passes"])
        freed.extend(p["time_freed_from_days"] for p in passes if p.get("time_freed_from_days") is not None)
        sol, mult, coarse, err = resume["sol"], resume["multipliers"], resume["coarse"], None
        split = resume.get("split")
        if split is not None and bound_released(passes[-1], mult):
            split = None  # begun with the time pinned at a bound that does not bind: begun again free
        # a resumed split was begun on a mesh within the rule: no refinement to decide
        ratio = TOLERANCE.error_ratio(lv.fast_segment_errors(sol, cfg)) if split is None else None
        if split is None:
            sol, mult, ratio, err = unpinned(sol, mult, ratio, err)
    else:
        if stored is None:
            sol, mult, ratio, err = solve_pass(start, multipliers, first, resampled=False)
        else:
            sol, mult, ratio, err = solve_pass(start, None, "refine", origin="stored")
        # the first mesh's optimum: where a continuation in mass from this transfer is cheap
        coarse = {"solution": sol, "multipliers": mult} if err is None and passes[-1]["converged"] else None
        if err is None:
            kept(sol, mult)
            sol, mult, ratio, err = unpinned(sol, mult, ratio, err)
    if err is not None:
        return {"status": "error", "passes": passes, "message": err}
    if split is None:
        handed = None  # the pass count after a converge pass on a stopped pass's mesh
        while (step := before_split(passes, bool((ratio > 1).any()), handed, tr.refine_passes)) != "split":
            if step == "unmeasured":
                # out of passes: no convergence check to make on a mesh that is not yet within the rule
                return unmeasured()
            pieces = lm.refine_pieces(ratio, max_pieces=tr.refine_max_pieces) if step == "refine" else None
            if step == "converge" or next_pass(passes, int(pieces.sum()) - len(pieces)) == "converge":
                sol, mult, ratio, err = solve_pass(sol, mult, "converge")
                if step == "converge":
                    handed = len(passes)
            else:
                carried = carried_start(passes, mult, lt.mesh_of(sol), pieces)
                start = lm.resample(sol, cfg, pieces)
                sol, mult, ratio, err = solve_pass(start, carried, "refine", carried=carried is not None)
            if err is None:
                kept(sol, mult)
                sol, mult, ratio, err = unpinned(sol, mult, ratio, err)
            if err is not None:
                return {"status": "error", "passes": passes, "message": err}
        split_in, split_mult, origin = lm.resample(sol, cfg, np.full(len(sol["phase"]), 2)), None, "resampled"
        if stored is not None and lt.mesh_of(split_in).same_as(lt.mesh_of(stored.fine)):
            split_in, origin = stored.fine, "stored"
    else:  # a stopped split resumed: on from its iterate and multipliers
        split_in, split_mult, origin = split["sol"], split["multipliers"], "kept"
    spent = 0
    while True:
        # in pieces of SPLIT_PIECE_ITER, each stopped piece kept: a long split goes on where
        # a stopped or killed solve left it
        fine, fine_mult, _, err = solve_pass(split_in, split_mult, "split", origin=origin)
        if err is not None or passes[-1]["converged"]:
            break
        spent += passes[-1]["iterations"]
        split_in, split_mult, origin = fine, fine_mult, "kept"
        if keep is not None:
            keep(passes=passes, sol=sol, multipliers=mult, coarse=coarse, split={"sol": fine, "multipliers": fine_mult})
        if spent >= SPLIT_MAX_ITER:
            break
    if err is None and not passes[-1]["converged"]:
        rec = passes[-1]
        err = (
            f"{rec['status']} after {rec['iterations']} iterations on {rec['segments']} segments; "
            f"m_f/m_0 had moved {fine['mr'][-1] - sol['mr'][-1]:+.1e} and was still moving"
        )
    if err is not None:
        # the mesh within the rule stands; its convergence is what stays unmeasured
        return unmeasured(split=err)
    return {
        "status": "ok",
        "passes": passes,
        "sol": fine,
        "parent": sol,
        "multipliers": fine_mult,
        "mf_change": float(fine["mr"][-1] - sol["mr"][-1]),
        "coarse": coarse,
    }


def first_pass(solver: dict) -> str:
    """The kind of a refinement's first pass (:func:`refine`): ``converge`` after a continuation in
    mass that refined its mesh or walked on a mesh finer than the first
    (``solver["mass_steps"]``, a step with ``refined_segments`` or ``fine_mesh``), else
    ``refine``. Such a walk ends on its fine mesh with a step from the last one's point
    alone (:data:`MASS_STEP_OPTIONS_REFINED`), optimal or stopped at its limit and handed
    on; the first pass solves that step's problem once more, on the same mesh, the same way
    (:data:`RESAMPLED_START`, as every converge pass begins: :func:`pass_starts`). Measured
    on the 6.5 kg paper-time walk's last step (5375 segments, stopped at 200 iterations at
    m_f/m_0 0.937206, creeping 3e-7 an iteration), side by side: from its primal point,
    IPOPT's acceptable level (an NLP error of 1.4e-8) after 69 iterations (228 s) at
    0.937228; from its multipliers with the barrier fixed (:data:`CONVERGE_START`), 800
    iterations (20 minutes) later still creeping, dual infeasibility 0.3-16, at 0.937480.
    Before that, the adaptive barrier of a warm-started refinement pass had re-centred the
    walk's steps on that mesh off their active set (m_f/m_0 down to 0.91 in 189 iterations)."""
    steps = solver.get("mass_steps", ())
    return "converge" if any("refined_segments" in s or s.get("fine_mesh") for s in steps) else "refine"


PIN_TOL_DAYS = 1e-3
"""A free-time pass whose start ends this close to the upper time bound solves with the time
fixed there (:func:`time_pinned`)."""


def time_pinned(cfg: lt.TransferConfig, start: dict) -> lt.TransferConfig:
    """``cfg`` with the time fixed at its upper bound when the time is free and ``start`` ends
    within :data:`PIN_TOL_DAYS` of that bound; else ``cfg`` itself.

    Why: at such an optimum the bound is weakly active (measured on the 6.5 kg free-time
    transfer at 240 d: one more day is worth about 4e-5 of m_f/m_0, against the barrier's
    1e-9), and the time of the last node is held by its variable bound and the time
    constraint at once, so the active constraints' gradients are dependent; IPOPT crept there
    from pass 15, which reached the bound, to pass 18 (m_f/m_0 +1e-7 an iteration, primal
    infeasibility up to 5e-3), where the problem with the time fixed was optimal after 62
    iterations from the same point (pass 18, 6342 segments, 0.944788). Fixing the time there
    is an active-set choice, not a new problem: the result is the free-time optimum only if
    the bound binds, which :func:`time_bound_gain` measures from the solution's multipliers
    and the result reports."""
    lo, hi = cfg.tf_days
    if lo == hi or float(start["t"][-1]) * P.TU / DAY < hi - PIN_TOL_DAYS:
        return cfg
    return dataclasses.replace(cfg, tf_days=(hi, hi))


def bound_released(rec: dict, multipliers: Multipliers | None) -> bool:
    """True when the pass ``rec`` was solved with the time pinned at its upper bound
    (:func:`time_pinned`), converged, and its multipliers say one more day would lose mass
    (:func:`time_bound_gain` negative): the free-time optimum lies inside the bounds, so
    :func:`refine` solves the same mesh again with the time free. Measured on the 4.5 kg
    transfer walked down from the 6.5 kg one at 240 d: its pass 4 (6645 segments, optimal,
    pinned since the walk) had -5.3e-5 a day, and its split -5.6e-5."""
    if rec.get("time_pinned_days") is None or not rec.get("converged") or multipliers is None:
        return False
    return time_bound_gain(multipliers) < 0


def time_bound_gain(multipliers: Multipliers) -> float:
    """How much m_f/m_0 one more day would buy at a pinned time (:func:`time_pinned`), from
    the multipliers of the solve that pinned it: the sensitivity of the optimum to the time
    bound is the time constraint's multiplier plus the upper-bound multipliers of every time
    variable (the bound raised with it), each IPOPT's d(objective)/d(bound) (AMPL's sign
    convention, unscaled); the objective is -m_f/m_0 in TU. Positive: the bound binds and
    the pinned optimum is a KKT point of the free-time problem."""
    d_obj = multipliers.constraints.get("transfer.tf_fixed", 0.0) + sum(
        v for k, v in multipliers.upper.items() if k.startswith(("transfer.t[", "transfer.t_c["))
    )
    return -d_obj / (P.TU / DAY)


def summarize(sol: dict, cfg: lt.TransferConfig) -> dict:
    """The issue's summary keys from a collocation solution."""
    state0 = np.array([sol[k][0] for k in ("x", "y", "vx", "vy")])
    return {
        "dv0_kms": P.departure_impulse(state0) / 1e3,
        "transfer_days": float(sol["t"][-1] * P.TU / DAY),
        "mf_m0": float(sol["mr"][-1]),
        "m0_kg": cfg.m0_kg,
        "tmax_N": cfg.tmax_N,
        "isp_s": cfg.isp_s,
        "sun_phase0_rad": float(sol["phi0"] % (2 * math.pi)),
        "propellant_kg": cfg.m0_kg * (1 - float(sol["mr"][-1])),
        "mesh_segments": int(len(sol["phase"])),
        "segments_per_phase": {p: int(c) for p, c in zip(lt.PHASES, lt.mesh_of(sol).counts)},
        "r_final_target_km": cfg.r_target_m / 1e3,
        "band_km": cfg.band_m / 1e3,
        "fixed_time": cfg.tf_days[0] == cfg.tf_days[1],
    }


def nodes(sol: dict, cfg: lt.TransferConfig) -> dict:
    """Every collocation point of every phase in time order (node, midpoint, node, ...; a
    phase boundary once), in the synodic frame: ``phase`` names the phase of the segment a
    point starts or lies in, ``s`` is the point's regularized time within its phase."""
    mesh = lt.mesh_of(sol)
    n = mesh.n_segments
    ds = lt.segment_ds(sol)
    seg_start = np.concatenate([[0.0], np.cumsum(ds)])
    phase_start = np.array([seg_start[np.flatnonzero(mesh.phase == p)[0]] for p in range(len(lt.PHASES))])
    local = seg_start[:-1] - phase_start[mesh.phase]
    s = np.empty(2 * n + 1)
    s[0:-1:2], s[1::2], s[-1] = local, local + ds / 2, local[-1] + ds[-1]
    ph = lt.point_phase(mesh)
    return {
        "s": s,
        "t": sol["t"],
        "x": sol["x"],
        "y": sol["y"],
        "vx": sol["vx"],
        "vy": sol["vy"],
        "m": sol["mr"] * cfg.m0_kg,
        "throttle": sol["pi"],
        "theta": sol["th"],
        "is_midpoint": (np.arange(2 * n + 1) % 2 == 1),
        "phase": [lt.PHASES[p] for p in ph],
    }


def segment_table(sol: dict, jumps: dict) -> dict:
    """Every segment's start time, phase and verification jumps (the report plots them)."""
    return {
        "t_days": (sol["t"][0:-1:2] * P.TU / DAY).tolist(),
        "phase": [lt.PHASES[p] for p in sol["phase"]],
        "position_jump_km": jumps["position_km"].tolist(),
        "velocity_jump_ms": jumps["velocity_ms"].tolist(),
        "mass_jump_rel": jumps["mass_rel"].tolist(),
    }


def initial_counts(scn: Scenario) -> tuple[int, int, int]:
    tr = scn.transfer
    return tr.departure_segments, tr.cruise_segments, tr.capture_segments


def continuation_source(scn: Scenario, cat: Catalog, upstream, progress) -> StudyResult:
    """The transfer ``transfer.continue_from`` names: a lunar study's, or the one an LPS
    chain solved at its sized wet mass.

    Raises:
        InputError: the name is not a lunar scenario nor an LPS chain (``size_satellite``).
    """
    key, name = "transfer.continue_from", scn.transfer.continue_from
    base = upstream[name] if upstream is not None and name in upstream else None
    # a transfer handed on in upstream may have no scenario file (an LPS chain's own
    # transfer at a sized mass continues from the one before it): only check the others
    if base is None or base.kind != "lunar":
        src = other_scenario(scn, cat, name, key=key, kind=("lunar", "lps"))
        if src.kind == "lps" and not src.constellation.size_satellite:
            raise InputError(
                [
                    InputIssue(
                        str(scn.path),
                        None,
                        key,
                        f"expected a lunar scenario or an LPS chain (size_satellite = true), "
                        f"{name!r} solves no transfer",
                    )
                ]
            )
        if base is None:
            base = other_result(scn, cat, name, key=key, kind=src.kind, progress=progress)
    # a chain whose design misses a requirement (coverage, say) still solved its transfer
    return base.artifacts.get("transfer", base) if base.kind == "lps" else base


MASS_STEP_KG = 0.25
"""Longest step of a continuation in mass. Measured on the 3 kg transfer's first mesh (1670
segments, each step from the last one's multipliers, adaptive barrier): converged 3 ->
3.5 kg after 299 iterations, 3 -> 3.25 after 140, 3.25 ->
3.4375 after 225, 3.5 -> 3.625 after 224, 3.625 -> 3.75 after 269; not within 300-400:
3.5 -> 4, 3.5 -> 3.75, 3.25 -> 3.625, 3.4375 -> 3.71875. Steps over 0.25 kg failed more
often than not, each failure costing its whole iteration limit (m_f/m_0 0.949638 at 3 kg,
0.948339 at 3.25, 0.947049 at 3.5, 0.945725 at 3.75). On the refined meshes a step is
worse: 3 -> 4.5 kg from the 5359-segment optimum's multipliers diverged (dual
infeasibility 8e7 by iteration 87)."""

MASS_STEP_GROWTH = 1.5
"""A continuation in mass starts with :data:`MASS_STEP_KG`; after a step that does not
converge the next is half as long, after one that does this many times longer, up to
:data:`MASS_STEP_KG` again. Measured against a rule that starts at 0.125 kg and scales
each step by 200 over the last one's iterations (0.5-1.5 times), from the same 3 kg
optimum: that rule stopped at 3.211 kg (3 -> 3.125 in 146 iterations, 3.125 -> 3.296
failed, -> 3.211 in 229, then 3.285 and 3.248 failed and the step fell below
:data:`MASS_STEP_MIN_KG`), where this one reached 3.99 kg: small steps follow an optimum
to where its branch ends, longer ones reach another."""

MASS_STEP_MIN_KG = 0.02
"""Shortest mass step tried before the continuation is given up as failed."""

MASS_STEP_MAX_ITER = 500
"""Iterations a mass step gets: the steps that converged took 86-386 (the warm start's adaptive barrier)."""

MASS_WALK_REFINEMENTS = 2
"""Times a continuation in mass refines its mesh where it stalls: when no step of
:data:`MASS_STEP_MIN_KG` or more converges, the last optimum is refined at its own mass
where its segments are over :data:`TOLERANCE` (as a refinement pass is, from its primal
point, :data:`RESAMPLED_START`), and the walk goes on on the finer mesh from that optimum's
multipliers, with the step that failed last. Measured on the 6.5 kg paper-time walk, stalled
at 4.688 kg on the 3 kg transfer's first mesh (1670 segments; 4.688 -> 4.712 kg stopped at
500 iterations, scaled objective or not): refined once (3179 segments) it was optimal after
481 iterations (m_f/m_0 0.945822), and from there the same step was optimal after 571
(:data:`MASS_STEP_MAX_ITER_REFINED`)."""

MASS_REFINE_MAX_ITER = 1000
"""Iterations the walk's refinement gets (481 in the measurement of :data:`MASS_WALK_REFINEMENTS`)."""

MASS_STEP_MAX_ITER_REFINED = 200
"""Iterations a mass step gets on a mesh the walk has refined, where a step stopped at this
limit within :data:`ITERATE_INF_PR` of feasibility is handed on (:func:`continue_in_mass`).
There a step's m_f/m_0 is settled long before IPOPT's tolerance is met: the rest is the creep
of the converge passes. With the barrier fixed (:data:`MASS_STEP_OPTIONS_REFINED`), measured
on the 6.5 kg paper-time walk's steps of 0.03 kg on 5375 segments, run to 400 iterations
(11-15 minutes): at iteration 200 the steps to 5.877, 5.907 and 5.937 kg were within 1.1e-5,
3e-6 and 1e-6 of the m_f/m_0 where they stopped, had moved at most 2.3e-6 over the 50
iterations before (:func:`settled`) and were within 1e-5 of feasibility; the step to 5.967 kg,
0.011 under its start at iteration 150 and climbing 1e-3 per 50 iterations, was not settled at
any of them. Before, with the adaptive barrier and 1000 iterations a step (3179 and 5375
segments): of the ten that ran past 400, nine
were at iteration 400 within 1.1e-4 of the m_f/m_0 where they ended (six within 1e-5) at a
primal infeasibility of at most 2e-3; the tenth (to 5.152 kg) was diverging there
(infeasibility 20, stopped by :data:`WARM_DIVERGENCE` at 439). The step to 5.796 kg was at
0.940830 by iteration 300 and ended, at 1000, at 0.940831 (28 minutes). The walk's first
refinement needed 571 iterations for the step that had failed, but then a stopped step
failed; now it is handed on."""

SETTLED_WINDOW = 50
SETTLED_SWING = 1e-4
"""A mass step stopped at its limit on a refined mesh is handed on only when its m_f/m_0 has
settled: over its last :data:`SETTLED_WINDOW` iterations it moved within this (the largest
less the smallest, from IPOPT's log). Measured at iteration 400 on the 6.5 kg paper-time
walk's steps that ran past it (:data:`MASS_STEP_MAX_ITER_REFINED`): the nine that went on to
converge, or crept, had moved 4e-7 to 2.1e-5 over their last 50 iterations; the one that
diverged 6.9e-3; and the step 5.796 -> 5.832 kg, 3.3e-3 below its start's m_f/m_0 by
iteration 230 and climbing 5e-6 an iteration, about 2.5e-4."""


def settled(res) -> bool:
    """Whether the run of ``res`` ended with its objective within :data:`SETTLED_SWING` over
    its last :data:`SETTLED_WINDOW` iterations."""
    tail = [objective for _, objective, _ in iteration_rows(log_text(res))[-(SETTLED_WINDOW + 1) :]]
    return len(tail) > SETTLED_WINDOW and max(tail) - min(tail) <= SETTLED_SWING


MASS_STEP_OPTIONS_REFINED = RESAMPLED_START
"""IPOPT options of a mass step on a mesh the walk has refined: from the last step's primal
point alone (no multipliers), with the barrier fixed at 1e-9, as a refinement pass starts
(:data:`RESAMPLED_START`). Measured on the 6.5 kg paper-time walk's second refined mesh
(5375 segments), from the 5.937 kg step (m_f/m_0 0.940181), where from its multipliers with
the barrier fixed (:data:`CONVERGE_START`) the step to 5.967 kg and then the half step to
5.952 kg diverged (dual infeasibility 1e3-1e6, then IPOPT's restoration phase; cut by
:data:`FIXED_BARRIER_DIVERGENCE` at iterations 124 and 99): from the primal point the step
to 5.952 kg was optimal after 71 iterations (263 s, 0.940105), to 5.967 kg after 65 (206 s,
0.940032) and to 5.997 kg after 90 (281 s, 0.939887). From multipliers, the steps there had
taken 180 iterations when optimal (5.827 -> 5.847 kg) and had otherwise stopped at their
limit, handed on settled (5.877, 5.907, 5.937 kg: 400 iterations, 11-15 minutes each). Before
that, from multipliers with the adaptive barrier of a warm start, steps of
0.01-0.036 kg from 5.796-5.827 kg had diverged, m_f/m_0 falling to 0.91 (the barrier
re-centres a step off the optimum's active set). On the first mesh the warm start stays
(the warm start's adaptive barrier)."""


def continue_in_mass(
    scn: Scenario,
    cfg: lt.TransferConfig,
    sol: dict,
    multipliers: Multipliers | None,
    m_from_kg: float,
    *,
    log_dir=None,
    progress=lambda s: None,
    resume: dict | None = None,
    keep=None,
) -> dict:
    """Walk an optimum at ``m_from_kg`` to ``cfg.m0_kg`` in steps of mass on its own mesh,
    each from the last step's solution and multipliers (:data:`MASS_STEP_KG`; after a
    refinement from its solution alone, below). A primal
    point alone (a stored first-mesh optimum) is first solved again at its own mass, for its
    multipliers, under this problem's time bounds and the study's iteration limit: a source
    of the same mass and another time of flight (the paper-time optimum for the free-time
    transfer) is continued in time by that solve alone. Returns ``{status, steps}`` and
    ``sol`` and ``multipliers``, or ``message`` when a step shorter than
    :data:`MASS_STEP_MIN_KG` fails.

    ``keep(m_kg=, step_kg=, sol=, multipliers=, steps=)``, when given, sees the state after
    every converged step (and after the re-solve of a primal point); ``resume`` (such a
    state) goes on from it instead of from ``sol`` (:mod:`sizing.transfer_checkpoint`).

    Where no step of :data:`MASS_STEP_MIN_KG` or more converges, the mesh is refined at the
    last optimum's mass, up to :data:`MASS_WALK_REFINEMENTS` times (a step record with
    ``refined_segments``), and the walk goes on on the finer mesh. There a step that stops at
    its iteration limit (:data:`MASS_STEP_MAX_ITER_REFINED`) on an iterate within
    :data:`ITERATE_INF_PR` of feasibility, its m_f/m_0 settled (:func:`settled`), is handed
    on as the next step's start (the next step no longer), as an intermediate refinement
    pass is, for there the steps creep as the converge passes do; and there a step starts
    from the last one's primal point alone with a barrier fixed at 1e-9
    (:data:`MASS_STEP_OPTIONS_REFINED`), not from its multipliers. Measured on the 6.5 kg
    paper-time walk, refined a second time at 5.76 kg (5375 segments, optimal after 60
    iterations at m_f/m_0 0.940993): the step to 5.796 kg was feasible to 3e-9 by iteration
    803 and then crept at a barrier of 1e-9 to 1e-11 (m_f/m_0 0.940824 -> 0.940831) to its
    1000-iteration limit (primal infeasibility 3.2e-5), where the walk, its refinements
    used, failed. On the first mesh a stopped step is a failed one: the walk's refinement
    follows.

    A source finer than the scenario's first mesh (:func:`initial_counts`: a stored transfer's
    first-pass optimum, as the LPS chain's transfer at its sized mass starts from) is walked
    as a refined mesh from its first step (a step record with ``fine_mesh``). Measured from the
    6.5 kg paper-time transfer's (5375 segments) to 6.25 kg, from its multipliers with the
    adaptive barrier: still creeping at a barrier of 1e-11 after 247 iterations (m_f/m_0
    0.938673, primal infeasibility 2e-4, dual 0.1-0.3)."""
    steps: list[dict] = list(resume["steps"]) if resume is not None else []
    common = dict(tol=scn.solver.tol, time_limit_s=scn.solver.time_limit_s, log_dir=log_dir, progress=progress)

    def step_to(
        m_kg: float, start: dict, mult, accept_stopped=False, settle=False, refining=False, fine_mesh=False, **kw
    ):
        # a step from an optimum at the upper time bound pins it there, as a mesh pass does
        step_cfg = time_pinned(dataclasses.replace(cfg, m0_kg=m_kg), start)
        model, res, _ = solve_collocation(
            step_cfg,
            start,
            multipliers=mult,
            name=f"{scn.name}-mass{m_kg:.4g}" + ("-refined" if refining else ""),
            load_last_iterate=accept_stopped,
            **{**common, **kw},
        )
        # a stopped feasible iterate is handed on where the refinement's first pass follows,
        # as a stopped refinement pass is, and by a step on a refined mesh
        handed = res.ok or bool(
            accept_stopped
            and res.extra.get("last_iterate")
            and res.extra["inf_pr"] <= ITERATE_INF_PR
            and (not settle or settled(res))
        )
        rec = {"m0_kg": m_kg, "status": res.status, "iterations": res.iterations, "wall_s": res.wall_s}
        if refining:
            rec["refined_segments"] = len(start["phase"])
        if fine_mesh:
            rec["fine_mesh"] = True
        if step_cfg.tf_days != cfg.tf_days:
            rec["time_pinned_days"] = step_cfg.tf_days[1]
        if handed:
            rec["mf_m0"] = float(pyo.value(model.transfer.mf))
        steps.append(rec)
        progress(
            f"  {'mesh refined at' if refining else 'mass step to'} {m_kg:.4g} kg "
            f"({len(lt.mesh_of(start).phase)} segments): "
            + (f"{res.status}" if res.ok else f"{res.status} ({stopped_by(res)})")
            + f" after {res.iterations} iterations in {res.wall_s:.0f} s"
            + (f", m_f/m_0 {rec['mf_m0']:.6f}" if handed else "")
            + (" (a feasible iterate, handed on)" if handed and not res.ok else "")
        )
        return (lt.solution(model.transfer), res.multipliers) if handed else (None, None)

    if resume is not None:
        sol, multipliers, m, step = resume["sol"], resume["multipliers"], resume["m_kg"], resume["step_kg"]
    else:
        if multipliers is None:
            # the study's own limit, not a step's: the source's problem may differ in more than
            # mass (a fixed-time optimum with its time freed climbed for 500 iterations)
            sol, multipliers = step_to(
                m_from_kg,
                sol,
                None,
                options=RESAMPLED_START,
                max_iter=scn.solver.max_iter,
                accept_stopped=m_from_kg == cfg.m0_kg,
            )
            if sol is None:
                return {
                    "status": "error",
                    "steps": steps,
                    "message": f"the source's optimum at {m_from_kg:g} kg did not converge again",
                }
        m, step = m_from_kg, MASS_STEP_KG
        if keep is not None:  # a resume then skips this re-solve too (5-8 minutes on 1670 segments)
            keep(m_kg=m, step_kg=step, sol=sol, multipliers=multipliers, steps=steps)
    refined = sum("refined_segments" in s for s in steps)
    first_mesh = sum(initial_counts(scn))

    def step_rules() -> dict:
        # on the first mesh from the last optimum's multipliers, a stopped step a failed one; on
        # a refined mesh (by this walk, or a source finer than the first mesh) from the last
        # step's point alone, a settled stopped step handed on
        if refined or len(sol["phase"]) > first_mesh:
            return dict(
                mult=None,
                fine_mesh=True,
                options=MASS_STEP_OPTIONS_REFINED,
                max_iter=MASS_STEP_MAX_ITER_REFINED,
                divergence=FIXED_BARRIER_DIVERGENCE,
                accept_stopped=True,
            )
        # the adaptive barrier of every warm start (sizing.solvers.WARM_START): see the design notes
        return dict(mult=multipliers, options={}, max_iter=MASS_STEP_MAX_ITER, divergence=WARM_DIVERGENCE)

    while m != cfg.m0_kg:
        # within a rounding of the step, the last one ends at the mass itself (not 1e-15 short)
        nxt = cfg.m0_kg if abs(cfg.m0_kg - m) <= step * (1 + 1e-9) else m + math.copysign(step, cfg.m0_kg - m)
        new, new_mult = step_to(nxt, sol, settle=True, **step_rules())
        if new is not None:
            # a step handed on stopped at its limit (its status an error) is not made longer
            grow = MASS_STEP_GROWTH if steps[-1]["status"] != "error" else 1.0
            sol, multipliers, m, step = new, new_mult, nxt, min(grow * step, MASS_STEP_KG)
            if keep is not None:
                keep(m_kg=m, step_kg=step, sol=sol, multipliers=multipliers, steps=steps)
            continue
        step /= 2
        if step >= MASS_STEP_MIN_KG:
            continue
        failed = (
            f"no mass step of {2 * step:.3g} kg or more from {m:.4g} kg converged within {step_rules()['max_iter']} "
            f"iterations on {len(sol['phase'])} segments (on the way from {m_from_kg:g} to {cfg.m0_kg:g} kg)"
        )
        m_cfg = dataclasses.replace(cfg, m0_kg=m)
        pieces = lm.refine_pieces(
            TOLERANCE.error_ratio(lv.fast_segment_errors(sol, m_cfg)), max_pieces=scn.transfer.refine_max_pieces
        )
        if refined >= MASS_WALK_REFINEMENTS or (pieces == 1).all():
            return {"status": "error", "steps": steps, "message": failed}
        new, new_mult = step_to(
            m,
            lm.resample(sol, m_cfg, pieces),
            None,
            options=RESAMPLED_START,
            max_iter=MASS_REFINE_MAX_ITER,
            refining=True,
        )
        if new is None:
            return {
                "status": "error",
                "steps": steps,
                "message": f"{failed}; the mesh refined there ({int(pieces.sum())} segments) did not converge "
                f"within {MASS_REFINE_MAX_ITER} iterations",
            }
        sol, multipliers, step, refined = new, new_mult, 2 * step, refined + 1
        if keep is not None:
            keep(m_kg=m, step_kg=step, sol=sol, multipliers=multipliers, steps=steps)
    return {"status": "ok", "steps": steps, "sol": sol, "multipliers": multipliers}


def checkpoint_of(scn: Scenario, cat: Catalog, cfg: lt.TransferConfig):
    """The :mod:`sizing.transfer_checkpoint` checkpoint of this study, or None when switched off."""
    from sizing import cache
    from sizing.solvers import ipopt_info

    source = scn.transfer.continue_from
    if source:
        try:
            source = cache.scenario_document(
                other_scenario(scn, cat, source, key="transfer.continue_from", kind=("lunar", "lps"))
            )
        except InputError:  # a transfer an LPS chain hands on has no scenario file
            pass
    ip = ipopt_info()
    return transfer_checkpoint.for_study(
        scn.name,
        {
            "scenario": cache.scenario_document(scn),
            "continue_from": source,
            "problem": transfer_store.problem_of(cfg),
            # progress included: newer progress pulled from elsewhere must win over this checkpoint
            "stored transfers": transfer_store.folder_digest(cat.root),
            "ipopt": f"{ip.version} {ip.linear_solver} {cache.file_digest(ip.path)}",
        },
    )


def _begin(scn, cat, cfg, stored, upstream, log_dir, progress, ck, state, keep_progress=False):
    """Where the refinement starts: ``begun`` (``solver``, ``g`` the guess's summary,
    ``start_origin``, ``laid``, ``stored_coarse``) with ``start`` and ``multipliers``, or a
    StudyResult when there is no start (no guess, a failed continuation). ``state`` is a
    mass step to resume from; ``keep_progress`` keeps every mass step in the catalog."""
    tr = scn.transfer
    solver: dict = {}
    stored_coarse = None
    if stored is not None:
        # a verified transfer of this very problem: solved and verified again from it
        rec = stored.record
        progress(
            f"  starting from the stored transfer {stored.path.name} "
            f"({lt.mesh_of(stored.parent).n_segments} and {lt.mesh_of(stored.fine).n_segments} segments, "
            f"made {rec.get('date', '?')} in {rec.get('nlp_iterations', '?')} IPOPT iterations)"
        )
        start = laid = stored.parent
        multipliers = None
        g = dict(rec.get("guess", {}))
        stored_coarse = {"solution": stored.coarse, "multipliers": None} if stored.coarse is not None else None
        solver["stored_start"] = {"file": str(stored.path.relative_to(cat.root)), **rec}
        start_origin = f"stored transfer {solver['stored_start']['file']} (made {rec.get('date', '?')})"
    elif tr.continue_from:
        # continuation in mass: a heavier spacecraft brakes too slowly for the capture law, so
        # its guess is the optimum of a lighter one (same trajectory family, less thrust per kg)
        if state is not None:  # resumed at a mass step: the source is not needed again
            begun, m_from = state["begun"], state["m_from_kg"]
            solver = begun["solver"]
            src = {"solution": None, "multipliers": None}
        else:
            base = continuation_source(scn, cat, upstream, progress)
            if base.status not in ("optimal", "feasible"):
                return StudyResult(
                    scn.name,
                    "lunar",
                    "error",
                    message=f"continuation source {tr.continue_from}: {base.status}: {base.message}",
                )
            # on the source's first mesh, where a step is cheap (the refined meshes are 4-8 times
            # larger), then refined at this mass as from a guess
            # with no first mesh (a transfer stored without one), on the mesh before its split
            src = base.artifacts.get("coarse") or (
                {"solution": base.artifacts["parent"], "multipliers": None}
                if base.artifacts.get("parent") is not None
                else {"solution": base.artifacts["solution"], "multipliers": base.artifacts.get("multipliers")}
            )
            m_from = base.summary["m0_kg"]
            solver["continued_from"] = tr.continue_from
            g = {
                k: base.summary[k]
                for k in (
                    "guess_days",
                    "guess_mf_m0",
                    "guess_m0_kg",
                    "guess_arc_r_min_km",
                    "guess_arc_days",
                    "scan_arcs",
                )
            }
            begun = {
                "solver": solver,
                "g": g,
                "start_origin": f"continued in mass from {tr.continue_from}",
                "laid": src["solution"],
                "stored_coarse": None,
            }

        def keep(**step):
            if ck is not None:
                ck.save("mass", begun=begun, m_from_kg=m_from, **step)
            if keep_progress:
                _keep_mass_progress(scn, cat.root, cfg, begun, m_from, **step)

        walked = continue_in_mass(
            scn,
            cfg,
            src["solution"],
            src["multipliers"],
            m_from,
            log_dir=log_dir,
            progress=progress,
            resume=state,
            keep=keep if ck is not None or keep_progress else None,
        )
        solver["mass_steps"] = walked["steps"]
        if walked["status"] != "ok":
            return StudyResult(
                scn.name,
                "lunar",
                "error",
                sections={"solver": solver},
                message=f"continuation from {tr.continue_from}: {walked['message']}",
            )
        return begun, walked["sol"], walked["multipliers"]
    else:
        found = find_guess(scn, cfg, progress)
        if found["arc"] is None:
            return StudyResult(
                scn.name,
                "lunar",
                "error",
                message=f"no initial guess: none of the {found['tried']} best scan arcs was captured "
                f"into the {cfg.r_target_m / 1e3:g} km orbit by the feedback law at "
                f"{cfg.m0_kg:g} kg; widen [transfer] scan_*, raise candidates or set "
                "continue_from",
                summary={"scan_arcs": found["scan_arcs"]},
            )
        if tr.starts > 1:
            laid, optimum, mult, records = best_start(scn, cfg, found["captured"], log_dir=log_dir, progress=progress)
            solver["starts"] = records
            # the refinement's first pass starts from the best start's optimum and multipliers
            start, multipliers = (optimum, mult) if optimum is not None else (laid, None)
        else:
            laid = start = laid_guess(scn, cfg, found["captured"][0])
            multipliers = None
        solver["scan_s"] = found["scan_s"]
        start_origin = "built-in guess (scan and capture law)"
        g = {
            "guess_days": found["tf_days"],
            "guess_mf_m0": found["mf_m0"],
            "guess_m0_kg": cfg.m0_kg,
            "guess_arc_r_min_km": found["arc"].r_min_m / 1e3,
            "guess_arc_days": found["arc"].t_min_days,
            "scan_arcs": found["scan_arcs"],
        }
    begun = {"solver": solver, "g": g, "start_origin": start_origin, "laid": laid, "stored_coarse": stored_coarse}
    return begun, start, multipliers


def solve(
    scn: Scenario,
    cat: Catalog,
    *,
    log_dir=None,
    progress=lambda s: None,
    upstream=None,
    keep_progress: bool = False,
    **_,
) -> StudyResult:
    """A verified transfer of ``scn`` (module docstring). It starts from, in this order: this
    study's checkpoint (:mod:`sizing.transfer_checkpoint`), the stored transfer of its
    problem, the stored progress of a stopped solve of it (:mod:`sizing.transfer_store`), a
    continuation (``continue_from``) or the built-in guess. ``keep_progress`` keeps the
    progress in the catalog after every mesh pass (``sizing solve --store-transfer``)."""
    t_start = time.perf_counter()
    cfg = config(scn, cat)
    tr = scn.transfer
    stored = transfer_store.find(cat.root, cfg) if tr.use_stored else None
    ck = checkpoint_of(scn, cat, cfg)
    state = ck.load() if ck is not None else None
    said = None
    if state is not None:
        where = transfer_checkpoint.describe(state)
        said = f"the checkpoint {ck.path} ({where})"
    elif stored is None and tr.use_stored:
        kept_progress = transfer_store.find_progress(cat.root, cfg)
        if kept_progress is not None:
            state, where = _state_of(kept_progress), kept_progress.describe()
            said = where
    if said is not None:
        progress(f"  resuming from {said}")
        state["begun"]["solver"].setdefault("resumed_from", []).append(where)
    near = None
    if state is None and stored is None and tr.use_stored:
        near = transfer_store.nearest(cat.root, cfg)
    elif state is None and stored is not None and tr.resolve_stored:
        near = transfer_store.Neighbour(stored.path, stored.problem, 0.0, {})  # solved again from itself
    if near is not None:
        out = _from_neighbour(scn, cfg, near, progress)
        if out["status"] == "ok":
            begun = _neighbour_begun(near)
        else:
            progress(f"  the continuation from {near.path.name} failed ({out['message']}): solved as without it")
            near = None
    if near is not None:
        start = multipliers = None
    elif state is not None and state["stage"] == "pass":
        begun, start, multipliers = state["begun"], None, None
    else:
        began = _begin(scn, cat, cfg, stored, upstream, log_dir, progress, ck, state, keep_progress)
        if isinstance(began, StudyResult):
            began.wall_s = time.perf_counter() - t_start
            return began
        begun, start, multipliers = began
    solver, g, start_origin, laid = begun["solver"], begun["g"], begun["start_origin"], begun["laid"]

    def keep(**state_now):
        if ck is not None:
            ck.save("pass", begun=begun, **state_now)
        if keep_progress:
            _keep_progress(scn, cat.root, cfg, begun, **state_now)

    if near is not None:
        solver["continued_from_stored"] = {"file": near.path.name, "changed": near.changed, "walk": out["walk"]}
        solver["path"] = "compiled derivatives, bang-bang structure (sizing.studies.lunar_fast)"
    elif stored is not None and not tr.resolve_stored and state is None:
        progress("  not solved again (resolve_stored = false): its split is verified as stored")
        out = as_stored(stored)
        solver["resolved"] = False
    else:
        out = refine(
            cfg,
            start,
            multipliers,
            scn,
            log_dir=log_dir,
            progress=progress,
            stored=stored,
            resume=state if state is not None and state["stage"] == "pass" else None,
            keep=keep if ck is not None or keep_progress else None,
            first=first_pass(solver),
        )
    passes = out["passes"]
    solver.update(
        {
            "passes": passes,
            "nlp_iterations": sum(p["iterations"] for p in passes),
            "nlp_wall_s": sum(p["wall_s"] for p in passes),
        }
    )
    if out["status"] != "ok":
        return StudyResult(
            scn.name,
            "lunar",
            "error",
            sections={"solver": solver},
            message=out["message"],
            wall_s=time.perf_counter() - t_start,
        )
    sol = out["sol"]
    summary = summarize(sol, cfg)
    t0 = time.perf_counter()
    check = lv.verify(sol, cfg)
    solver["verify_s"] = time.perf_counter() - t0
    jumps = check.pop("jumps")
    check["mf_m0_change_last_refinement"] = out["mf_change"]
    failures = TOLERANCE.failures(check)
    if out.get("split"):
        failures.append(f"the every-segment split did not converge: {out['split']}")
    summary.update({k: v for k, v in check.items() if k != "bound_phases"})
    summary.update(
        {
            "mesh_passes": len(passes),
            "verified": not failures,
            **g,
            "nlp_iterations": solver["nlp_iterations"],
            "start": start_origin,
        }
    )
    progress(
        f"  verification (DOP853 per segment, {solver['verify_s']:.0f} s): largest jumps "
        f"{check['max_position_jump_km']:.3g} km, {check['max_velocity_jump_ms']:.3g} m/s; correction "
        f"{check['correction_dv_ms']:.3g} m/s; thrust {check['thrust_dv_ms']:.1f} m/s against the bound "
        f"{check['thrust_dv_bound_ms']:.1f}; " + ("passed" if not failures else "FAILED: " + "; ".join(failures))
    )
    sections = {
        "nodes": nodes(sol, cfg),
        "solver": solver,
        "segments": segment_table(sol, jumps),
        "bound": check["bound_phases"],
    }
    status, message = ("error", "verification failed: " + "; ".join(failures)) if failures else ("optimal", "")
    pinned = passes[-1].get("time_pinned_days")
    gain = out.get("time_bound_gain")
    if pinned is not None and out["multipliers"]:
        gain = time_bound_gain(out["multipliers"])
    # whether the bound binds is judged here once: the report and the baseline note read it
    binds = (gain is not None and gain > 0) if pinned is not None else None
    summary.update(
        {"time_pinned_at_bound": pinned is not None, "mf_m0_gain_per_day_at_bound": gain, "time_bound_binds": binds}
    )
    if pinned is not None:
        said = f"{gain:+.2g}" if gain is not None else "(no multipliers to tell)"
        progress(
            f"  the time was fixed at its {pinned:g} d bound (lunar.time_pinned): one more day would change "
            f"m_f/m_0 by {said}: " + ("the bound binds" if binds else "it does NOT bind")
        )
        if status == "optimal" and not binds:
            # a verified trajectory, optimal at the bound, but not shown to be the free-time optimum
            status = "feasible"
            message = (
                f"optimal with the time fixed at its {pinned:g} d bound, which does not bind (one more day "
                f"would change m_f/m_0 by {said}): a free-time optimum lies inside the bounds"
            )
    if ck is not None:  # a finished transfer, verified or not: nothing left to resume
        ck.remove()
    return StudyResult(
        scn.name,
        "lunar",
        status,
        summary,
        sections=sections,
        wall_s=time.perf_counter() - t_start,
        message=message,
        artifacts={
            "solution": sol,
            "parent": out.get("parent"),
            "guess": laid,
            "config": cfg,
            "multipliers": out["multipliers"],
            "coarse": begun["stored_coarse"] if stored is not None or near is not None else out.get("coarse"),
            "guess_summary": g,
        },
    )


def _from_neighbour(scn: Scenario, cfg: lt.TransferConfig, near: transfer_store.Neighbour, progress) -> dict:
    """:func:`sizing.studies.lunar_fast.refine_from_neighbour` from the stored transfer
    ``near``: its mesh before the split, walked to ``cfg`` in steps."""
    progress(f"  starting from {near.describe()}")
    stored = transfer_store.load(near.path)
    return lunar_fast.refine_from_neighbour(
        cfg,
        near.config(),
        stored.parent,
        TOLERANCE,
        progress=progress,
        guard_s=guard_s(scn.solver.time_limit_s, 2 * len(stored.parent["phase"]), WARM_MAX_ITER),
        max_pieces=scn.transfer.refine_max_pieces,
    )


def _neighbour_begun(near: transfer_store.Neighbour) -> dict:
    """What :func:`_begin` says of a start, for a solve from a stored transfer: its own
    problem's (whose first-mesh optimum stays the start of a mass continuation from it) or
    a neighbour's."""
    stored = transfer_store.load(near.path)
    rec = stored.record
    own = not near.changed
    solver = {"stored_start": {"file": near.path.name, **rec}} if own else {}
    return {
        "solver": solver,
        "g": dict(rec.get("guess", {})),
        "start_origin": (
            f"stored transfer {near.path.name} (made {rec.get('date', '?')})"
            if own
            else f"continued from {near.describe()}"
        ),
        "laid": None,
        "stored_coarse": {"solution": stored.coarse, "multipliers": None}
        if own and stored.coarse is not None
        else None,
    }


def as_stored(stored: transfer_store.StoredTransfer) -> dict:
    """A stored transfer as :func:`refine` would return it, solved no further
    (``resolve_stored = false``): its split as the solution, the mesh passes of the run that
    made it, the split's change of m_f/m_0 between its two stored meshes, and the time
    bound's worth that run measured (:func:`time_bound_gain`). The solve verifies the split
    by DOP853 segment by segment like any other."""
    rec = stored.record
    return {
        "status": "ok",
        "passes": rec.get("passes", []),
        "sol": stored.fine,
        "parent": stored.parent,
        "multipliers": None,
        "mf_change": float(stored.fine["mr"][-1] - stored.parent["mr"][-1]),
        "coarse": None,
        "time_bound_gain": rec.get("verification", {}).get("mf_m0_gain_per_day_at_bound"),
    }


def _keep_progress(scn, root, cfg, begun, *, passes, sol, multipliers, coarse, split=None) -> None:
    """The state after a mesh pass as :func:`sizing.transfer_store.save_progress` keeps it,
    with the pass's multipliers: a ``converge`` pass on its mesh starts from those of a pass
    that stopped short (:func:`next_pass`), a small refinement from those of a converged one
    (:func:`carried_start`); ``split`` (``sol``, ``multipliers``): a stopped every-segment
    split of ``sol``, which the next solve goes on with."""
    began = {k: begun[k] for k in ("solver", "g", "start_origin")}
    record = {"date": datetime.date.today().isoformat(), "passes": passes, "began": began}
    laid = begun["laid"] if begun["laid"] is not None and begun["laid"] is not sol else None
    split = split or {}
    transfer_store.save_progress(
        root,
        scn.name,
        cfg,
        sol,
        record,
        (coarse or {}).get("solution"),
        laid,
        multipliers,
        split=split.get("sol"),
        split_multipliers=split.get("multipliers"),
    )


def _keep_mass_progress(scn, root, cfg, begun, m_from_kg, *, m_kg, step_kg, sol, multipliers, steps) -> None:
    """The state after a mass step of a continuation (:func:`continue_in_mass`'s ``keep``)
    as :func:`sizing.transfer_store.save_progress` keeps it, with the step's multipliers."""
    record = {
        "date": datetime.date.today().isoformat(),
        "mass": {"m_from_kg": m_from_kg, "m_kg": m_kg, "step_kg": step_kg, "steps": steps},
        "began": {k: begun[k] for k in ("solver", "g", "start_origin")},
    }
    transfer_store.save_progress(root, scn.name, cfg, sol, record, laid=begun["laid"], multipliers=multipliers)


def _state_of(kept: transfer_store.Progress) -> dict:
    """A checkpoint's state (what :func:`refine` or, for a mass step, :func:`continue_in_mass`
    resumes from) from stored progress."""
    began = kept.record["began"]
    begun = {**began, "solver": dict(began["solver"]), "laid": kept.laid, "stored_coarse": None}
    if kept.stage == "mass":
        m = kept.record["mass"]
        return {
            "stage": "mass",
            "begun": begun,
            "m_from_kg": m["m_from_kg"],
            "m_kg": m["m_kg"],
            "step_kg": m["step_kg"],
            "steps": list(m["steps"]),
            "sol": kept.sol,
            "multipliers": kept.multipliers,
        }
    return {
        "stage": "pass",
        "begun": begun,
        "passes": list(kept.record["passes"]),
        "sol": kept.sol,
        "multipliers": kept.multipliers,
        "coarse": {"solution": kept.coarse, "multipliers": None} if kept.coarse is not None else None,
        "split": {"sol": kept.split, "multipliers": kept.split_multipliers} if kept.split is not None else None,
    }


VERIFICATION_KEYS = (
    "max_position_jump_km",
    "max_velocity_jump_ms",
    "max_mass_jump_rel",
    "correction_dv_ms",
    "thrust_dv_ms",
    "thrust_dv_bound_ms",
    "mf_m0_change_last_refinement",
    "mf_m0_gain_per_day_at_bound",
)


def store(res: StudyResult, root) -> Path:
    """Keep a verified transfer in ``root``'s :data:`sizing.transfer_store.FOLDER` as the start
    of the next solve of its problem (``sizing solve NAME --store-transfer``).

    Raises:
        ValueError: ``res`` is not a verified transfer whose every-segment split was solved, or
            it was taken as stored (``resolve_stored = false``).
    """
    parent = res.artifacts.get("parent")
    if res.sections.get("solver", {}).get("resolved") is False:
        raise ValueError(
            f"{res.scenario}: taken as stored (resolve_stored = false), nothing new to store; "
            "`--resolve-stored` solves it again"
        )
    if res.kind != "lunar" or res.status != "optimal" or parent is None:
        raise ValueError(
            f"{res.scenario}: only a verified transfer whose every-segment split was solved is stored "
            f"(this one is {res.status}{': ' + res.message if res.message else ''})"
        )
    solver = res.sections["solver"]
    record = {
        "made_by": "sizing.studies.lunar.solve, " + res.summary["start"],
        "date": datetime.date.today().isoformat(),
        "scenario": res.scenario,
        "passes": solver["passes"],
        "nlp_iterations": solver["nlp_iterations"],
        "nlp_wall_s": solver["nlp_wall_s"],
        "verification": {k: res.summary.get(k) for k in VERIFICATION_KEYS},
        "guess": res.artifacts["guess_summary"],
    }
    # the continuation it came by; the run that made its start; the checkpoints it resumed from
    for key in ("mass_steps", "stored_start", "resumed_from"):
        if key in solver:
            record[key] = solver[key]
    path = transfer_store.folder(root) / f"{res.scenario}.npz"
    coarse = (res.artifacts.get("coarse") or {}).get("solution")
    return transfer_store.save(path, res.artifacts["config"], parent, res.artifacts["solution"], record, coarse)
