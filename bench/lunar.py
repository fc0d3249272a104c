"""Benchmark: a verified minimum-fuel lunar transfer (seed 002 Sec 3), 3 kg, side by side from
the built-in guess and from the stored verified transfer of the same problem.

Target: the study of ``lunar-transfer-3kg`` from the built-in guess (scan, capture
guess, the multi-phase collocation refined until every segment meets the verification rule,
the every-segment split and the DOP853 verification) in at most 300 s on this 2-core
machine. The same study from the stored transfer (``data/transfers``, solved and verified
again) runs beside it, with the ratio. Prints iterations and time per mesh pass of both and
writes ``bench/lunar.json``; the run from the guess is also stored (``bench/lunar-store/``)
and compared with the shipped store.

Run: ``.venv/bin/python bench/lunar.py [--stored-only | --compiled-guess]`` (or ``make bench``). From the guess
on the AMPL path it takes about 110 minutes here (6622 s, 2581 IPOPT iterations, in
``bench/results.json``) and finds the guess's own family (m_f/m_0 0.9499 at 240 d), not the
shipped transfer's (the paper-time optimum with its time freed, ``continue_from``); on the
compiled path (``--compiled-guess``, also in ``bench/run.py``) about 16 minutes.
"""

from __future__ import annotations

import dataclasses
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

TARGET_S = 300.0


def _run(scn, cat, label: str) -> dict:
    from sizing.studies import lunar

    t0 = time.perf_counter()
    res = lunar.solve(
        scn, cat, progress=lambda s: print(f"[{label} {time.perf_counter() - t0:7.1f} s] {s}", flush=True)
    )
    wall = time.perf_counter() - t0
    passes = res.sections.get("solver", {}).get("passes", [])
    print(
        f"\n{label}: {'pass':>4} {'segments':>8} {'status':>8} {'iter':>6} {'IPOPT s':>8} {'m_f/m_0':>9} "
        f"{'max km':>8} {'max m/s':>8} {'corr m/s':>9}"
    )
    for p in passes:
        print(
            f"{label}: {p['pass']:>4} {p['segments']:>8} {p['status'][:8]:>8} {p['iterations']:>6} "
            f"{p['wall_s']:>8.1f} {p['mf_m0']:>9.6f} {p['max_position_jump_km']:>8.3g} "
            f"{p['max_velocity_jump_ms']:>8.3g} {p['correction_dv_ms']:>9.3g}"
        )
    print(f"{label}: {res.status} {res.message} in {wall:.0f} s\n", flush=True)
    return {"res": res, "wall_s": wall, "passes": passes}


def _note(r: dict) -> str:
    s = r["res"].summary
    return (
        f"{r['res'].status}; {s.get('mesh_segments')} segments after {s.get('mesh_passes')} passes, "
        f"{s.get('nlp_iterations')} IPOPT iterations; m_f/m_0 {s.get('mf_m0')}; largest jumps "
        f"{s.get('max_position_jump_km')} km, {s.get('max_velocity_jump_ms')} m/s; correction "
        f"{s.get('correction_dv_ms')} m/s; split change {s.get('mf_m0_change_last_refinement')}"
    )


def main(name: str = "lunar-transfer-3kg", stored_only: bool = False) -> list[dict]:
    from sizing import transfer_store
    from sizing.catalog import load_catalog
    from sizing.scenario import load_scenarios
    from sizing.studies import lunar

    cat = load_catalog(ROOT / "data")
    (scn,) = load_scenarios(ROOT / "data", cat, [name])
    # from the store, both meshes solved again (the shipped scenario only re-propagates them)
    scn = dataclasses.replace(scn, transfer=dataclasses.replace(scn.transfer, resolve_stored=True))
    # from the built-in guess: neither the stored transfer nor a continuation from another's
    guess_scn = dataclasses.replace(
        scn, transfer=dataclasses.replace(scn.transfer, use_stored=False, continue_from=None)
    )
    stored = _run(scn, cat, "stored")
    guess = None if stored_only else _run(guess_scn, cat, "guess")
    rows = []
    if guess is not None:
        met = guess["res"].status == "optimal" and guess["wall_s"] <= TARGET_S
        row = {
            "name": f"verified lunar transfer from the built-in guess ({name})",
            "ours_s": guess["wall_s"],
            "peer": "the same study from the stored verified transfer",
            "peer_s": stored["wall_s"],
            "ratio": guess["wall_s"] / stored["wall_s"],
            "target": f"<= {TARGET_S:.0f} s from the guess, verified",
            "met": met,
            "note": "from the guess: " + _note(guess) + ". From the store: " + _note(stored),
            "passes": guess["passes"],
            "stored_passes": stored["passes"],
        }
        if guess["res"].status == "optimal":
            path = lunar.store(guess["res"], ROOT / "bench" / "lunar-store")
            shipped = transfer_store.find(ROOT / "data", lunar.config(scn, cat))
            mine = transfer_store.load(path)
            row["store"] = {
                "file": str(path.relative_to(ROOT)),
                "mf_m0": float(mine.fine["mr"][-1]),
                "shipped_mf_m0": float(shipped.fine["mr"][-1]) if shipped else None,
            }
        rows.append(row)
    rows.append(
        {
            "name": f"verified lunar transfer from the stored transfer ({name})",
            "ours_s": stored["wall_s"],
            "peer": None,
            "peer_s": None,
            "ratio": None,
            "target": f"<= {TARGET_S:.0f} s, verified",
            "met": stored["res"].status == "optimal" and stored["wall_s"] <= TARGET_S,
            "note": _note(stored),
            "passes": stored["passes"],
        }
    )
    for r in rows:
        print(f"{r['name']}: {r['ours_s']:.0f} s, target {r['target']}: {'met' if r['met'] else 'MISSED'}")
    out = ROOT / "bench" / "lunar.json"
    out.write_text(json.dumps(rows, indent=1, default=str))
    return rows


AMPL_FROM_GUESS_S = 6622.0
"""The AMPL path's verified 3 kg transfer from the built-in guess (``bench/results.json``,
2026-12-22): the peer of :func:`compiled_from_guess`, too long to run beside it again."""


def compiled_from_guess(name: str = "lunar-transfer-3kg", source: str = "lunar-transfer-3kg-paper-time") -> dict:
    """The same study from the built-in guess on the compiled path (``[transfer] compiled``),
    its guess laid with the scan settings of ``source`` (the family of the shipped transfer:
    a lunar pass by about 100 d, the capture law at 0.3), the time free. Writes
    ``bench/lunar-guess-compiled.json``."""
    from sizing.catalog import load_catalog
    from sizing.scenario import load_scenarios

    cat = load_catalog(ROOT / "data")
    scn, src = load_scenarios(ROOT / "data", cat, [name, source])
    tr = dataclasses.replace(
        scn.transfer,
        use_stored=False,
        continue_from=None,
        compiled=True,
        scan_window_days=src.transfer.scan_window_days,
        capture_efficiency=src.transfer.capture_efficiency,
    )
    run = _run(dataclasses.replace(scn, transfer=tr), cat, "compiled guess")
    s = run["res"].summary
    verified = run["res"].status == "optimal" and bool(s.get("verified"))
    row = {
        "name": f"verified lunar transfer from the built-in guess on the compiled path ({name})",
        "ours_s": run["wall_s"],
        "peer": "the AMPL path from the built-in guess (its own scan settings; bench/lunar.py, 2026-12-22)",
        "peer_s": AMPL_FROM_GUESS_S,
        "ratio": AMPL_FROM_GUESS_S / run["wall_s"],
        "target": f"<= {TARGET_S:.0f} s from the guess, verified, m_f/m_0 >= 0.9543",
        "met": bool(verified and run["wall_s"] <= TARGET_S and s.get("mf_m0", 0) >= 0.9543),
        "note": f"scan window {list(tr.scan_window_days)} d and capture efficiency {tr.capture_efficiency} "
        f"(those of {source}); " + _note(run),
        "passes": run["passes"],
    }
    (ROOT / "bench" / "lunar-guess-compiled.json").write_text(json.dumps(row, indent=1, default=str))
    print(f"{row['name']}: {row['ours_s']:.0f} s, target {row['target']}: {'met' if row['met'] else 'MISSED'}")
    return row


if __name__ == "__main__":
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    if "--compiled-guess" in sys.argv:
        compiled_from_guess(*args[:1])
    else:
        main(*args[:1], stored_only="--stored-only" in sys.argv)
