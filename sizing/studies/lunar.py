"""Lunar-transfer study: minimum-fuel GEO-to-lunar-orbit transfer (seed 002 Sec 3).

Steps: ballistic scan of departures (:func:`formulations.lunar_guess.scan`), a capture
simulation on the best arcs until one reaches the target orbit
(:func:`formulations.lunar_guess.simulate`), the Hermite-Simpson NLP from that guess
(:mod:`formulations.lunar_transfer`) with IPOPT, then an independent DOP853 re-integration
of the optimized controls (:func:`formulations.lunar_transfer.reintegrate`).
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np
import pyomo.environ as pyo

from formulations import lunar_guess as guess
from formulations import lunar_transfer as lt
from formulations.core import pbrfbp as P
from sizing.catalog import Catalog
from sizing.errors import InputError, InputIssue
from sizing.results import StudyResult
from sizing.scenario import Scenario
from sizing.studies.upstream import other_result, other_scenario
from sizing.solvers import Multipliers, solve_nlp


def thruster_numbers(scn: Scenario, cat: Catalog) -> tuple[float, float]:
    """Maximum thrust (N) and Isp (s) of the scenario's thruster and propellant."""
    thr = cat.thrusters[scn.vehicle.thruster]
    if thr.thrust_nom_N is None:
        raise InputError([InputIssue(str(scn.path), None, "vehicle.thruster",
                                     f"thruster {thr.name!r} has no thrust in thrusters.csv; "
                                     "the lunar transfer needs T_max")])
    return thr.thrust_nom_N, cat.performance(thr.name, scn.vehicle.propellant).isp_s


def config(scn: Scenario, cat: Catalog, n_segments: int | None = None) -> lt.TransferConfig:
    tr = scn.transfer
    tmax, isp = thruster_numbers(scn, cat)
    return lt.TransferConfig(m0_kg=tr.m0_kg, tmax_N=tmax, isp_s=isp,
                             n_segments=n_segments or tr.n_segments, c0=tr.clock_c0,
                             r_target_m=tr.r_target_km * 1e3, band_m=tr.band_km * 1e3,
                             dv0_max_ms=tr.dv0_max_kms * 1e3 if tr.dv0_max_kms > 0 else None,
                             tf_days=(tr.tf_min_days, tr.tf_max_days))


def find_guess(scn: Scenario, cfg: lt.TransferConfig, progress=lambda s: None) -> dict:
    """Scan, then simulate the capture on the best arcs until one reaches the target orbit."""
    tr = scn.transfer
    w = tuple(tr.scan_window_days)
    if len(w) != 2 or not 0 < w[0] < w[1]:
        raise InputError([InputIssue(str(scn.path), None, "transfer.scan_window_days",
                                     f"expected two increasing positive days [start, end], got {list(w)}")])
    angles = np.linspace(0.0, 2 * np.pi, tr.scan_angles, endpoint=False)
    t0 = time.perf_counter()
    arcs = guess.scan(angles, np.asarray(tr.scan_dv_ms), angles, window_days=w,
                      c0=cfg.c0)
    scan_s = time.perf_counter() - t0
    near = sorted((a for a in arcs if a.r_min_m < 40000e3), key=lambda a: a.energy)
    progress(f"  scan: {len(arcs)} arcs in {scan_s:.1f} s, {len(near)} pass within 40000 km of the Moon")
    best = None
    tried = 0
    for arc in near[: tr.candidates]:
        law = guess.CaptureLaw(r_target_m=cfg.r_target_m, t_on_days=arc.t_min_days - 3.0)
        sol, reached = guess.simulate(arc, cfg.m0_kg, cfg.tmax_N, cfg.isp_s, law=law, c0=cfg.c0,
                                      t_max_days=cfg.tf_days[1])
        tried += 1
        if reached and (best is None or sol.y[5, -1] > best[1].y[5, -1]):
            best = (arc, sol, law)
    if best is None:
        return {"arc": None, "scan_arcs": len(arcs), "scan_s": scan_s, "tried": tried}
    arc, sol, law = best
    t_f = sol.y[0, -1] * P.TU / 86400
    progress(f"  capture guess ({tried} arcs simulated): arc r_min {arc.r_min_m / 1e3:.0f} km at "
             f"{arc.t_min_days:.1f} d reaches the target at {t_f:.1f} d, m_f/m_0 {sol.y[5, -1] / cfg.m0_kg:.4f}, "
             f"s {sol.t[-1]:.0f}")
    return {"arc": arc, "sol": sol, "law": law, "scan_arcs": len(arcs), "scan_s": scan_s,
            "tried": tried, "tf_days": t_f, "mf_m0": sol.y[5, -1] / cfg.m0_kg}


IPOPT_OPTIONS = {"mu_strategy": "adaptive", "mu_max": 1e-2, "constr_viol_tol": 1e-9}
"""IPOPT options of the collocation solve beyond the solver layer's defaults. The cap on the
barrier parameter is measured, not derived: from the same 3 kg guess the transfer converged
in 1135 iterations with ``mu_max`` 1e-2, 1828 without a cap (the adaptive rule raises mu to
about 0.03 in the first ten iterations and the throttles leave their bounds) and more slowly
again with 1e-3 (m_f/m_0 0.945 after 668 iterations, where 1e-2 had 0.951 by 600)."""


WARM_MAX_ITER = 1500
"""Iterations a continuation gets from the source's multipliers before it starts again from
the source's primal point alone. The warm path is fast when it works (3 -> 4.5 kg in 797
iterations against 2121 without the multipliers, 6.2 -> 6.5 kg in 132 against 414) but
chaotic: 4.5 -> 6.2007 kg took 701 iterations, 911 at the chain's sized 6.20072 kg, and
had not converged after 3000 at 6.200724907429314 kg (with the barrier's adaptive or
monotone rule). With :data:`~sizing.solvers.WARM_START` every warm run that converged did
so in under 1000; the cold runs of the same steps took 414 to 2227."""


def solve_collocation(cfg: lt.TransferConfig, sampled: dict, *, max_iter: int, tol: float,
                      time_limit_s: float, log_dir=None, name: str = "lunar",
                      multipliers: Multipliers | None = None):
    """Build the block, load the guess (and, from a neighbouring optimum, its multipliers)
    and solve with IPOPT; returns (model, SolveResult with the solution's multipliers, build_s)."""
    t0 = time.perf_counter()
    m = pyo.ConcreteModel()
    m.transfer = pyo.Block()
    lt.build(m.transfer, cfg)
    lt.initialize(m.transfer, sampled)
    build_s = time.perf_counter() - t0
    res = solve_nlp(m, name=name, max_iter=max_iter, tol=tol, time_limit_s=time_limit_s, log_dir=log_dir,
                    options=IPOPT_OPTIONS, multipliers=multipliers, keep_multipliers=True)
    return m, res, build_s


def summarize(sol: dict, cfg: lt.TransferConfig) -> dict:
    """The issue's summary keys from a collocation solution."""
    state0 = np.array([sol[k][0] for k in ("x", "y", "vx", "vy")])
    return {"dv0_kms": P.departure_impulse(state0) / 1e3,
            "transfer_days": float(sol["t"][-1] * P.TU / 86400),
            "mf_m0": float(sol["mr"][-1]), "m0_kg": cfg.m0_kg, "tmax_N": cfg.tmax_N, "isp_s": cfg.isp_s,
            "sun_phase0_rad": float(sol["phi0"] % (2 * math.pi)),
            "propellant_kg": cfg.m0_kg * (1 - float(sol["mr"][-1])),
            "n_segments": cfg.n_segments, "r_final_target_km": cfg.r_target_m / 1e3,
            "band_km": cfg.band_m / 1e3}


def nodes(sol: dict, cfg: lt.TransferConfig) -> dict:
    """Every collocation point (mesh nodes and segment midpoints interleaved, departure first)."""
    n = cfg.n_segments
    return {"s": np.linspace(0.0, float(sol["S"]), 2 * n + 1), "t": sol["t"], "x": sol["x"], "y": sol["y"],
            "vx": sol["vx"], "vy": sol["vy"], "m": sol["mr"] * cfg.m0_kg, "throttle": sol["pi"],
            "theta": sol["th"], "is_midpoint": (np.arange(2 * n + 1) % 2 == 1)}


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
            raise InputError([InputIssue(str(scn.path), None, key,
                                         f"expected a lunar scenario or an LPS chain (size_satellite = true), "
                                         f"{name!r} solves no transfer")])
        if base is None:
            base = other_result(scn, cat, name, key=key, kind=src.kind, progress=progress)
    # a chain whose design misses a requirement (coverage, say) still solved its transfer
    return base.artifacts.get("transfer", base) if base.kind == "lps" else base


def solve(scn: Scenario, cat: Catalog, *, log_dir=None, progress=lambda s: None, upstream=None, **_) -> StudyResult:
    t_start = time.perf_counter()
    cfg = config(scn, cat)
    tr = scn.transfer
    solver: dict = {"stages": []}
    if tr.continue_from:
        # continuation in mass: a heavier spacecraft brakes too slowly for the capture law, so
        # its guess is the optimum of a lighter one (same trajectory family, less thrust per kg)
        base = continuation_source(scn, cat, upstream, progress)
        if base.status not in ("optimal", "feasible"):
            return StudyResult(scn.name, "lunar", "error",
                               message=f"continuation source {tr.continue_from}: {base.status}: {base.message}")
        cfg = dataclasses.replace(cfg, n_segments=base.artifacts["config"].n_segments)
        start = base.artifacts["solution"]
        # the source's multipliers too: from its primal point alone IPOPT's barrier pushes
        # the iterates off the optimum's active set and the step took 2.7 times as long
        multipliers = base.artifacts.get("multipliers")
        g = {k: base.summary[k] for k in ("guess_days", "guess_mf_m0", "guess_m0_kg", "guess_arc_r_min_km",
                                           "guess_arc_days", "scan_arcs")}
        solver["continued_from"] = tr.continue_from
    else:
        found = find_guess(scn, cfg, progress)
        if found["arc"] is None:
            return StudyResult(scn.name, "lunar", "error",
                               message=f"no initial guess: none of the {found['tried']} best scan arcs was captured "
                                       f"into the {cfg.r_target_m / 1e3:g} km orbit by the feedback law at "
                                       f"{cfg.m0_kg:g} kg; widen [transfer] scan_*, raise candidates or set "
                                       "continue_from", summary={"scan_arcs": found["scan_arcs"]})
        # enough segments that none spans more than max_step of the clock (about a sixth of
        # a revolution near the Moon): a coarser mesh cannot represent the guess's spiral
        n = max(cfg.n_segments, math.ceil(found["sol"].t[-1] / tr.max_step))
        cfg = dataclasses.replace(cfg, n_segments=n)
        start = guess.sample(found["sol"], found["law"], cfg.m0_kg, found["arc"].phi0, cfg.n_segments)
        multipliers = None
        solver["scan_s"] = found["scan_s"]
        g = {"guess_days": found["tf_days"], "guess_mf_m0": found["mf_m0"], "guess_m0_kg": cfg.m0_kg,
             "guess_arc_r_min_km": found["arc"].r_min_m / 1e3, "guess_arc_days": found["arc"].t_min_days,
             "scan_arcs": found["scan_arcs"]}

    def collocate(multipliers, max_iter):
        m, res, build_s = solve_collocation(cfg, start, max_iter=max_iter, tol=scn.solver.tol,
                                            time_limit_s=scn.solver.time_limit_s, log_dir=log_dir, name=scn.name,
                                            multipliers=multipliers)
        progress(f"  collocation: {res.status} after {res.iterations} IPOPT iterations in {res.wall_s:.1f} s"
                 + (" (warm start)" if multipliers is not None else ""))
        return m, res, build_s

    # from the source's multipliers first; if that path gets lost, from its primal point alone
    warm = None
    if multipliers is not None:
        m, res, build_s = collocate(multipliers, min(scn.solver.max_iter, WARM_MAX_ITER))
        warm = {"status": res.status, "iterations": res.iterations, "wall_s": res.wall_s, "log": res.log_path}
    if warm is None or res.status not in ("optimal", "feasible"):
        m, res, build_s = collocate(None, scn.solver.max_iter)
    solver.update({"nlp_iterations": res.iterations, "nlp_wall_s": res.wall_s, "build_s": build_s,
                   "log": res.log_path, "warm_start": warm})
    if res.status not in ("optimal", "feasible"):
        return StudyResult(scn.name, "lunar", "error", sections={"solver": solver},
                           message=f"IPOPT {res.status} ({res.termination}); log {res.log_path}")
    sol = lt.solution(m.transfer)
    summary = summarize(sol, cfg)
    check = lt.reintegrate(sol, cfg)
    seg = lt.segment_errors(sol, cfg)
    summary.update({"segment_error_max": float(seg.max()), "segment_error_median": float(np.median(seg)),
                    "reintegrated_r_final_km": check["r_final_m"] / 1e3,
                    "reintegrated_v_residual_ms": check["v_residual_ms"],
                    "reintegrated_mf_m0": check["mf_m0"], **g, "nlp_iterations": res.iterations})
    return StudyResult(scn.name, "lunar", res.status, summary,
                       sections={"nodes": nodes(sol, cfg), "solver": solver},
                       wall_s=time.perf_counter() - t_start,
                       artifacts={"solution": sol, "guess": start, "config": cfg, "check": check,
                                  "multipliers": res.multipliers})
