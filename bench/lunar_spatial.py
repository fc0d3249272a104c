"""Benchmark: a lunar transfer that arrives in its orbit plane, beside planar + Edelbaum.

The 3 kg transfer of ``lunar-transfer-3kg`` flown into the circular 4000 km orbit of the
paper's 60 deg inclination (seed 002 Sec 4.1.1) by :func:`sizing.studies.lunar.spatial.into_plane`,
from the stored verified planar transfer: the plane turned in steps on its first mesh, then
refined, split and verified by DOP853 on six states. Side by side on the same satellite: the
planar transfer's delta-V plus Edelbaum's plane change at its arrival, against the spatial
transfer's delta-V. Targets (issue 53): a saving of at least 1 km/s of the 1.62 km/s; the
time from the stored planar transfer is reported.

Writes ``bench/lunar-spatial.json`` (and, with ``--save-transfer``, the verified solution to
``bench/lunar-spatial-<inclination>-<raan>.npz``).
Run: ``.venv/bin/python bench/lunar_spatial.py [--inclination=60] [--raan=0] [--save-transfer]``.
"""

from __future__ import annotations

import json
import math
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

OUT = ROOT / "bench" / "lunar-spatial.json"
SAVING_TARGET_MS = 1000.0


def _arg(argv, name: str, default: float) -> float:
    return next((float(a.split("=", 1)[1]) for a in argv if a.startswith(f"--{name}=")), default)


def _time_row(what: str, wall: float, met: bool, note: str, **more) -> dict:
    """The row of the transfer's time from the stored planar transfer."""
    return {
        "name": f"spatial lunar transfer into the {what} plane, from the stored planar transfer",
        "ours_s": wall,
        "peer": None,
        "peer_s": None,
        "ratio": None,
        "target": "reported (issue 53: a cold store's time per transfer)",
        "met": met,
        "note": note,
        **more,
    }


def run(inclination_deg: float, raan_deg: float, save: bool = False) -> list[dict]:
    import numpy as np

    from sizing.catalog import load_catalog
    from sizing.scenario import load_scenarios
    from sizing.studies import lunar
    from sizing.studies.lunar import spatial

    cat = load_catalog(ROOT / "data")
    (scn,) = load_scenarios(cat.root, cat, ["lunar-transfer-3kg"])
    cfg = lunar.config(scn, cat)
    t0 = time.perf_counter()
    res = spatial.into_plane(
        cfg,
        cat.root,
        math.radians(inclination_deg),
        math.radians(raan_deg),
        progress=lambda s: print(f"[{time.perf_counter() - t0:7.1f} s] {s}", flush=True),
    )
    wall = time.perf_counter() - t0
    what = f"{inclination_deg:g} deg, RAAN {raan_deg:g} deg"
    if res["status"] != "ok":
        print(f"{what}: {res['status']}: {res['message']}")
        return [_time_row(what, wall, False, f"{res['status']}: {res['message']}")]
    sol = res.pop("sol")
    if save:
        path = ROOT / "bench" / f"lunar-spatial-{inclination_deg:g}-{raan_deg:g}.npz"
        np.savez(path, **{k: np.asarray(v) for k, v in sol.items()})
    v, sp, pl = res["verification"], res["spatial"], res["planar"]
    verified = not res["failures"]
    steps = [{"share": s["share"], "iterations": s["iterations"], "wall_s": round(s["wall_s"], 1)} for s in res["walk"]]
    checks = (
        f"largest jumps {v['max_position_jump_km']:.3g} km, {v['max_velocity_jump_ms']:.3g} m/s, "
        f"{v['max_mass_jump_rel']:.2g} m0; correction {v['correction_dv_ms']:.3g} m/s; split change "
        f"{v['mf_m0_change_last_refinement']:.2g}; thrust {v['thrust_dv_ms']:.1f} m/s against the Jacobi bound "
        f"{v['thrust_dv_bound_ms']:.1f}; {'verified' if verified else '; '.join(res['failures'])}"
    )
    arrival = (
        f"arrives at inclination {sp['inclination_deg']:.4f} deg, RAAN {sp['raan_deg'] % 360:.4f} deg "
        f"(plane change left {sp['plane_change_dv_ms']:.3g} m/s)"
    )
    rows = [
        {
            "name": f"spatial arrival into the {what} plane: delta-V saved against planar + Edelbaum",
            "ours_s": None,
            "peer": "the same satellite's planar transfer and Edelbaum's plane change at its arrival",
            "peer_s": None,
            "ratio": None,
            "saved_ms": res["saving_ms"],
            "plane_change_ms": pl["plane_change_dv_ms"],
            "target": f">= {SAVING_TARGET_MS:g} m/s saved, verified",
            "met": bool(verified and res["saving_ms"] >= SAVING_TARGET_MS),
            "note": (
                f"spatial m_f/m_0 {sp['mf_m0']:.6f} ({sp['transfer_dv_ms']:.1f} m/s, {sp['transfer_days']:.1f} d, "
                f"{sp['segments']} segments); planar {pl['mf_m0']:.6f} ({pl['transfer_dv_ms']:.1f} m/s) + "
                f"{pl['plane_change_dv_ms']:.0f} m/s plane change = m_f/m_0 {pl['mf_m0_after_plane_change']:.6f}; "
                f"{arrival}; {checks}"
            ),
        },
        _time_row(
            what,
            wall,
            verified,
            (
                f"plane turned in {len(steps)} steps on the first mesh: "
                + ", ".join(f"{s['iterations']} iterations {s['wall_s']} s" for s in steps)
                + f"; {len(res['passes'])} mesh passes after it; {checks}"
            ),
            passes=res["passes"],
        ),
    ]
    print(json.dumps(rows, indent=1))
    return rows


def main(argv=()) -> list[dict]:
    rows = run(_arg(argv, "inclination", 60.0), _arg(argv, "raan", 0.0), "--save-transfer" in argv)
    kept = json.loads(OUT.read_text()) if OUT.exists() else []
    names = {r["name"] for r in rows}
    OUT.write_text(json.dumps([r for r in kept if r["name"] not in names] + rows, indent=1))
    return rows


if __name__ == "__main__":
    main(sys.argv[1:])
