"""What a solved transfer reports: the summary figures (:func:`summarize`), the ``nodes``
table of the output contract and the per-segment verification table."""

from __future__ import annotations

import math

import numpy as np

from formulations import lunar_transfer as lt
from formulations.core import pbrfbp as P
from formulations.core.constants import DAY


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
