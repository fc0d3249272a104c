"""Where a lunar transfer starts from the built-in guess: the problem of a scenario
(:func:`config`), the ballistic scan and the capture simulation (:func:`find_guess`), laid on
the phases' meshes (:func:`laid_guess`) and the best of the captured arcs after a first solve
(:func:`best_start`)."""

from __future__ import annotations

import math
import time

import numpy as np
import pyomo.environ as pyo

from formulations import lunar_guess as guess
from formulations import lunar_mesh as lm
from formulations import lunar_transfer as lt
from formulations.core import pbrfbp as P
from formulations.core.constants import DAY
from sizing.catalog import Catalog
from sizing.errors import InputError, InputIssue
from sizing.scenario import Scenario
from sizing.studies.lunar import collocation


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
            sol, law = guess.coast_to(sol, arc.phi0, law, cfg.tf_days[1], c0=cfg.c0)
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
        m, res, build_s = collocation.solve_from_primal(
            scn, cfg, start, log_dir=log_dir, name=f"{scn.name}-start{k + 1}"
        )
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


def initial_counts(scn: Scenario) -> tuple[int, int, int]:
    tr = scn.transfer
    return tr.departure_segments, tr.cruise_segments, tr.capture_segments
