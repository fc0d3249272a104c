"""A lunar transfer that arrives in its orbit plane, beside the planar transfer and Edelbaum.

The planar transfer arrives in the Moon's orbital plane and then turns to its constellation
plane at the final radius, Edelbaum's Eq. (11) of seed 002 (1.62 km/s for the paper's 60
deg at 4000 km). :func:`into_plane` solves the same satellite's transfer with the target
orbit in that plane (:mod:`formulations.lunar_spatial`), from the stored verified planar
transfer of the same problem: the plane turned in steps on its first mesh
(:func:`sizing.studies.lunar.fast.turn`), then the refinement rule, the every-segment split
and the DOP853 verification on six states as for every transfer. Its figures are the
spatial transfer's propellant against the planar one's plus the plane change. A verified
one can be kept in the catalog's ``transfers/spatial/`` (``store=True``), from where the same
problem is read and verified again by propagation, not solved.
"""

from __future__ import annotations

import dataclasses
import json
import math
import time

import numpy as np

from formulations import lunar_mesh as lm
from formulations import lunar_spatial as ls
from formulations import lunar_transfer as lt
from formulations import lunar_verify as lv
from formulations.core import pbrfbp as P
from formulations.core.constants import DAY, G0
from sizing import transfer_store
from sizing.studies.lunar import fast, policy

FINAL = ("x", "y", "z", "vx", "vy", "vz")


def final_state(sol: dict) -> np.ndarray:
    """The last node's ``(x, y, z, vx, vy, vz)`` (a planar solution's with ``z = vz = 0``)."""
    sol = ls.lifted(sol) if "z" not in sol else sol
    return np.array([float(np.asarray(sol[k])[-1]) for k in FINAL])


def planar_and_edelbaum(cfg: lt.TransferConfig, planar: dict, inclination_rad: float, raan_rad: float) -> dict:
    """The planar transfer's figures with the plane change left after its arrival (Edelbaum at
    the final radius, :func:`formulations.core.pbrfbp.plane_change_left`)."""
    mf = float(planar["mr"][-1])
    dv = P.plane_change_left(final_state(planar), inclination_rad, raan_rad)
    return {
        "mf_m0": mf,
        "transfer_dv_ms": lv.thrust_dv(planar, cfg),
        "plane_change_dv_ms": dv,
        "mf_m0_after_plane_change": mf * math.exp(-dv / (G0 * cfg.isp_s)),
        "transfer_days": float(planar["t"][-1]) * P.TU / DAY,
    }


def into_plane(
    cfg: lt.TransferConfig,
    root,
    inclination_rad: float,
    raan_rad: float,
    *,
    tolerance: lv.Tolerance = policy.TOLERANCE,
    progress=lambda s: None,
    guard_s: float = 7200.0,
    store: bool = False,
    solved=None,
) -> dict:
    """The transfer of ``cfg``'s satellite into the circular orbit of its radius in the plane
    ``(inclination_rad, raan_rad)``, from the stored verified planar transfer of ``cfg`` in
    the catalog at ``root``; verified. Returns ``status`` (``ok``, ``failed`` or
    ``no stored transfer``), ``message``, ``sol`` (the split's solution), ``verification``
    (the figures of :func:`formulations.lunar_verify.verify` without the per-segment jumps),
    ``failures`` (of ``tolerance``'s rule), ``spatial`` and ``planar`` (the two arrivals'
    figures side by side: m_f/m_0, delta-V, plane change left, days), ``saving_ms`` (the
    planar transfer's delta-V plus its plane change, less the spatial one's), ``passes``,
    ``walk``, ``wall_s``, ``path`` (the stored file read or written, else None) and
    ``to_store`` (a verified transfer solved here and not stored: :func:`keep` stores it).

    A stored spatial transfer into the same plane of a neighbouring problem (another Isp,
    thrust, mass or radius: :func:`sizing.transfer_store.nearest`) is walked to this one;
    else the plane is turned from the planar transfer. ``solved`` (a
    :class:`sizing.transfer_store.StoredTransfer`) is the planar transfer when the store has
    none. The plane turns on its first mesh, or on its capture merged to
    :data:`TURN_CAPTURE_SEGMENTS` segments when it has none."""
    t0 = time.perf_counter()
    stored = transfer_store.find(root, cfg) or solved
    if stored is None:
        return {"status": "no stored transfer", "message": "no stored planar transfer of this problem"}
    if stored.coarse is None:  # walked on a refined mesh: its capture merged to a first mesh's count
        n_capture = int(lt.mesh_of(stored.parent).counts[-1])
        factor = max(1, math.ceil(n_capture / policy.TURN_CAPTURE_SEGMENTS))
        stored = dataclasses.replace(stored, coarse=lm.coarsened_capture(stored.parent, cfg, factor))
    target = ls.spatial(cfg, inclination_rad, raan_rad)
    planar = planar_and_edelbaum(cfg, stored.fine, inclination_rad, raan_rad)
    own = transfer_store.find(root, target)
    where = f"the plane of inclination {math.degrees(inclination_rad):g} deg, RAAN {math.degrees(raan_rad):g} deg"
    path = None
    if own is not None:  # verified again by propagation, as stored
        progress(f"  into {where}: the stored transfer {own.path.name}")
        sol, path = own.fine, own.path
        res = {"planar": planar, "passes": own.record.get("passes", []), "walk": own.record.get("walk", [])}
        change = float(sol["mr"][-1] - own.parent["mr"][-1])
    else:
        near = transfer_store.nearest(root, target)
        if near is not None:  # into the same plane from a neighbouring problem: a walk
            progress(f"  into {where}, from {near.describe()}")
            st = transfer_store.load(near.path)
            start_cfg, start, coarse = near.config(), st.parent, st.coarse
        else:
            progress(f"  into {where}, from the stored planar transfer")
            start_cfg, start, coarse = cfg, stored.parent, stored.coarse
        out = fast.refine_from_neighbour(
            target, start_cfg, start, tolerance, coarse=coarse, progress=progress, guard_s=guard_s
        )
        res = {"planar": planar, "passes": out["passes"], "walk": out["walk"]}
        if out["status"] != "ok":
            return {**res, "status": "failed", "message": out["message"], "wall_s": time.perf_counter() - t0}
        sol, change = out["sol"], out["mf_change"]
    t_v = time.perf_counter()
    v = lv.verify(sol, target)
    v["mf_m0_change_last_refinement"] = change
    failures = tolerance.failures(v)
    progress(
        f"  verification (DOP853 per segment on six states, {time.perf_counter() - t_v:.0f} s): largest jumps "
        f"{v['max_position_jump_km']:.3g} km, {v['max_velocity_jump_ms']:.3g} m/s; correction "
        f"{v['correction_dv_ms']:.3g} m/s; {'passed' if not failures else '; '.join(failures)}"
    )
    inc, raan = P.lunar_plane(final_state(sol))
    mf = float(sol["mr"][-1])
    spatial = {
        "mf_m0": mf,
        "transfer_dv_ms": lv.thrust_dv(sol, target),
        "plane_change_dv_ms": P.plane_change_left(final_state(sol), inclination_rad, raan_rad),
        "transfer_days": float(sol["t"][-1]) * P.TU / DAY,
        "inclination_deg": math.degrees(inc),
        "raan_deg": math.degrees(raan),
        "segments": len(sol["phase"]),
    }
    spent = spatial["transfer_dv_ms"] + spatial["plane_change_dv_ms"]
    to_store = None
    if own is None and not failures:
        to_store = {
            "name": f"{stored.path.stem}@{math.degrees(inclination_rad):g}deg@{math.degrees(raan_rad):g}deg.npz",
            "target": target,
            "parent": out["parent"],
            "sol": sol,
            "record": {"passes": res["passes"], "walk": _plain(res["walk"]), "wall_s": time.perf_counter() - t0},
            "coarse": out.get("walked"),
        }
        if store:
            path, to_store = keep(root, to_store), None
            progress(f"  kept as {path}")
    return {
        "to_store": to_store,
        **res,
        "status": "ok",
        "message": "",
        "sol": sol,
        "verification": {k: x for k, x in v.items() if k != "jumps"},
        "failures": failures,
        "spatial": spatial,
        "saving_ms": planar["transfer_dv_ms"] + planar["plane_change_dv_ms"] - spent,
        "wall_s": time.perf_counter() - t0,
        "path": path,
    }


def keep(root, to_store: dict):
    """Save a verified spatial transfer (``into_plane``'s ``to_store``) in the store at ``root``;
    returns its path."""
    path = transfer_store.folder(root) / transfer_store.SPATIAL / to_store["name"]
    path.parent.mkdir(parents=True, exist_ok=True)
    t = to_store
    transfer_store.save(path, t["target"], t["parent"], t["sol"], t["record"], coarse=t["coarse"])
    return path


def _plain(steps: list) -> list:
    """A walk's steps as JSON numbers and strings (its rounds' records hold numpy scalars)."""
    return json.loads(json.dumps(steps, default=float))
