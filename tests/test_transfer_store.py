"""Stored verified lunar transfers (sizing.transfer_store): written, read back, found by problem."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from formulations.core import pbrfbp as P
from sizing import transfer_store as TS
from sizing.errors import InputError
from tests.test_lunar import _laid


def _pair(counts=(4, 6, 4)):
    from formulations import lunar_mesh as LM

    parent, cfg = _laid(counts)
    fine = LM.resample(parent, cfg, np.full(sum(counts), 2))
    return parent, fine, cfg


@pytest.mark.unit
def test_a_stored_transfer_reads_back_exactly_and_is_found_by_its_problem_only(tmp_path):
    parent, fine, cfg = _pair()
    path = TS.save(TS.folder(tmp_path) / "t.npz", cfg, parent, fine, {"date": "2026-12-17", "passes": [{"pass": 1}]})
    st = TS.load(path)
    for name, sol in (("parent", parent), ("fine", fine)):
        for k in TS.SOLUTION_KEYS:
            assert np.array_equal(np.asarray(getattr(st, name)[k]), np.asarray(sol[k])), (name, k)
    assert st.record["passes"] == [{"pass": 1}] and TS.same_problem(st.problem, TS.problem_of(cfg))
    assert TS.find(tmp_path, cfg).path == path
    # another mass, thrust or time of flight is another problem
    for change in ({"m0_kg": cfg.m0_kg * (1 + 1e-9)}, {"tmax_N": 2e-3}, {"tf_days": (155.7, 155.7)}):
        assert TS.find(tmp_path, dataclasses.replace(cfg, **change)) is None, change
    assert TS.find(tmp_path / "elsewhere", cfg) is None and st.coarse is None
    # the first mesh's optimum, when kept, comes back too
    coarse, _ = _laid((2, 3, 2))
    st = TS.load(TS.save(tmp_path / "c.npz", cfg, parent, fine, {}, coarse))
    assert all(np.array_equal(np.asarray(st.coarse[k]), np.asarray(coarse[k])) for k in TS.SOLUTION_KEYS)


@pytest.mark.unit
def test_save_refuses_a_fine_solution_that_is_not_the_parents_split(tmp_path):
    parent, _, cfg = _pair()
    other, _, _ = _pair((4, 7, 4))
    with pytest.raises(ValueError, match="every-segment split"):
        TS.save(tmp_path / "t.npz", cfg, parent, other, {})
    assert not (tmp_path / "t.npz").exists()


@pytest.mark.unit
def test_a_damaged_or_foreign_store_file_is_an_input_error_naming_it(tmp_path):
    parent, fine, cfg = _pair()
    good = TS.save(tmp_path / "good.npz", cfg, parent, fine, {})
    cut = tmp_path / "cut.npz"
    cut.write_bytes(good.read_bytes()[:5000])
    other = tmp_path / "other.npz"
    with open(other, "wb") as fh:
        np.savez(fh, meta=np.array(json.dumps({"format": 99})))
    short = tmp_path / "short.npz"
    arrays = {f"{m}.{k}": np.asarray(s[k]) for m, s in (("parent", parent), ("fine", fine)) for k in TS.SOLUTION_KEYS}
    arrays["fine.x"] = arrays["fine.x"][:-2]
    with open(short, "wb") as fh:
        np.savez(fh, meta=np.array(json.dumps({"format": TS.FORMAT, "problem": TS.problem_of(cfg)})), **arrays)
    for path, what in ((cut, "BadZipFile"), (other, "format 99"), (short, "fine.x has shape")):
        with pytest.raises(InputError) as exc:
            TS.load(path)
        assert str(path) in str(exc.value) and what in str(exc.value), str(exc.value)
    # finding a transfer reads only the problems, and a foreign file among them is named too
    TS.folder(tmp_path).mkdir()
    moved = good.replace(TS.folder(tmp_path) / "good.npz")
    assert TS.has_stored(tmp_path, cfg) and TS.find(tmp_path, cfg).path == moved
    for path, what in ((cut, "BadZipFile"), (other, "format 99")):
        bad = path.replace(TS.folder(tmp_path) / f"a-{path.name}")
        for look in (TS.find, TS.has_stored):
            with pytest.raises(InputError) as exc:
                look(tmp_path, cfg)
            assert str(bad) in str(exc.value) and what in str(exc.value), str(exc.value)
        bad.unlink()


@pytest.mark.unit
def test_the_shipped_3kg_transfer_is_stored_for_the_shipped_scenario(catalog):
    """The stored start in data/transfers is of the problem the 3 kg scenario defines, and it
    records how it was made and verified."""
    from sizing.scenario import load_scenarios
    from sizing.studies import lunar

    (scn,) = load_scenarios(catalog.root, catalog, ["lunar-transfer-3kg"])
    st = TS.find(catalog.root, lunar.config(scn, catalog))
    assert st is not None and st.path.name == "lunar-transfer-3kg.npz"
    ver = st.record["verification"]
    assert ver["max_position_jump_km"] <= 0.1 and ver["correction_dv_ms"] <= 1.0
    assert abs(ver["mf_m0_change_last_refinement"]) <= 1e-4
    assert st.record["passes"][-1]["kind"] == "split" and st.record["guess"]["guess_m0_kg"] == 3.0
    assert float(st.fine["mr"][-1]) == pytest.approx(st.record["passes"][-1]["mf_m0"], abs=1e-12)
    # the first pass's optimum is kept for a continuation in mass
    first = st.record["passes"][0]
    assert first["converged"] and len(st.coarse["phase"]) == first["segments"]
    assert float(st.coarse["mr"][-1]) == pytest.approx(first["mf_m0"], abs=1e-12)


@pytest.mark.slow
def test_every_shipped_transfer_is_its_scenarios_and_passes_the_rule_when_propagated_again(catalog, solved_results):
    """Each file in data/transfers is the stored transfer of the scenario it is named after
    (the problem that scenario defines finds it, and the study started from it), and this
    session's study of it, which re-propagated its split with DOP853 segment by segment from
    each segment's first node, meets every figure of the rule: jumps, correction delta-V,
    the split's change of m_f/m_0 against its parent, and thrust delta-V at or above the
    Jacobi bound. The record's own figures are not trusted. A chain's transfer at its sized
    mass (NAME@M.MMMMkg) is the LPS chain's."""
    from sizing.scenario import load_scenarios
    from sizing.studies import lps_chain, lunar

    shipped = sorted(TS.folder(catalog.root).glob("*.npz"))
    assert {p.stem for p in shipped} >= {"lunar-transfer-3kg", "lunar-transfer-6p5kg-paper-time"}
    for path in shipped:
        name, _, at = path.stem.partition("@")
        mass, _, radius = at.partition("@")  # the chain's: REF@M.MMMMkg, or REF@M.MMMMkg@Rkm
        (scn,) = load_scenarios(catalog.root, catalog, [name])
        if mass:
            radius_km = float(radius.removesuffix("km")) if radius else None
            scn = lps_chain.derived_scenario(scn, float(mass.removesuffix("kg")), name, radius_km)
            assert scn.name == path.stem, path.name
            res = solved_results["lps-chain"].artifacts["transfer"]
        else:
            res = solved_results[name]
        assert scn.in_default_report and not scn.transfer.resolve_stored, path.name
        st = TS.find(catalog.root, lunar.config(scn, catalog))
        assert st is not None and st.path == path, path.name
        s = res.summary
        assert res.scenario == scn.name and res.sections["solver"]["stored_start"]["file"].endswith(path.name)
        assert res.status == "optimal" and s["verified"], (path.name, res.message)
        assert lunar.TOLERANCE.failures(s) == [], (path.name, lunar.TOLERANCE.failures(s))
        assert s["max_position_jump_km"] <= 0.1 and s["max_velocity_jump_ms"] <= 0.01, path.name
        assert s["thrust_dv_ms"] >= s["thrust_dv_bound_ms"] and abs(s["mf_m0_change_last_refinement"]) <= 1e-4
        assert s["mf_m0"] == float(st.fine["mr"][-1]), path.name
        if scn.transfer.tf_min_days == scn.transfer.tf_max_days:
            assert s["transfer_days"] == pytest.approx(scn.transfer.tf_min_days, abs=1e-6), path.name


@pytest.mark.unit
def test_only_a_verified_transfer_with_its_split_is_stored_and_its_record_says_how_it_was_made(tmp_path):
    from sizing.results import StudyResult
    from sizing.studies import lunar

    parent, fine, cfg = _pair()
    summary = {k: 0.001 for k in lunar.VERIFICATION_KEYS} | {"start": "built-in guess (scan and capture law)"}
    passes = [{"pass": 1, "kind": "refine", "segments": 14}, {"pass": 2, "kind": "split", "segments": 28}]
    res = StudyResult(
        "coast",
        "lunar",
        "optimal",
        summary,
        sections={"solver": {"passes": passes, "nlp_iterations": 7, "nlp_wall_s": 1.5, "mass_steps": [{"m0_kg": 3.2}]}},
        artifacts={"solution": fine, "parent": parent, "config": cfg, "guess_summary": {"guess_m0_kg": 3.0}},
    )
    path = lunar.store(res, tmp_path)
    assert path == tmp_path / "transfers" / "coast.npz"
    st = TS.find(tmp_path, cfg)
    assert st.path == path and st.coarse is None and st.record["passes"] == passes
    assert st.record["made_by"].endswith("built-in guess (scan and capture law)")
    assert st.record["mass_steps"] == [{"m0_kg": 3.2}] and st.record["verification"]["correction_dv_ms"] == 0.001
    for bad in (
        dataclasses.replace(res, status="error", message="verification failed: correction 42 m/s"),
        dataclasses.replace(res, artifacts={**res.artifacts, "parent": None}),
    ):
        with pytest.raises(ValueError, match="only a verified transfer"):
            lunar.store(bad, tmp_path / "other")
    assert not (tmp_path / "other").exists()


@pytest.mark.unit
def test_a_stopped_solves_progress_reads_back_is_found_by_its_problem_and_is_no_stored_transfer(tmp_path, catalog):
    """What ``--store-transfer`` keeps after a mesh pass (sizing.studies.lunar._keep_progress)
    comes back as the pass state the refinement resumes from; it is found by its problem,
    never taken for a verified transfer, and enters the cache key."""
    from sizing.scenario import load_scenarios
    from sizing.studies import lunar

    (scn,) = load_scenarios(catalog.root, catalog, ["lunar-transfer-4p5kg"])
    cfg = lunar.config(scn, catalog)
    sol, _ = _laid((4, 6, 4))
    coarse, _ = _laid((2, 3, 2))
    passes = [{"pass": 1, "kind": "refine", "segments": 7, "converged": True}, {"pass": 2, "segments": 14}]
    begun = {
        "solver": {"scan_s": 15.5},
        "g": {"guess_m0_kg": 4.5},
        "start_origin": "built-in guess (scan and capture law)",
        "laid": coarse,
        "stored_coarse": None,
    }
    digest = TS.folder_digest(tmp_path)
    lunar._keep_progress(
        scn, tmp_path, cfg, begun, passes=passes, sol=sol, multipliers=None, coarse={"solution": coarse}
    )
    assert TS.find(tmp_path, cfg) is None and TS.folder_digest(tmp_path) != digest
    kept = TS.find_progress(tmp_path, cfg)
    assert kept.path == TS.partial_path(tmp_path, scn.name) == tmp_path / "transfers/partial/lunar-transfer-4p5kg.npz"
    assert kept.describe().startswith("the stored progress partial/lunar-transfer-4p5kg.npz (mesh pass 2, 14 segments")
    assert TS.find_progress(tmp_path, dataclasses.replace(cfg, m0_kg=6.5)) is None
    state = lunar._state_of(kept)
    assert state["stage"] == "pass" and state["passes"] == passes and state["multipliers"] is None
    assert state["begun"]["start_origin"] == begun["start_origin"] and state["begun"]["g"] == begun["g"]
    for got, want in ((state["sol"], sol), (state["coarse"]["solution"], coarse), (state["begun"]["laid"], coarse)):
        assert all(np.array_equal(np.asarray(got[k]), np.asarray(want[k])) for k in TS.SOLUTION_KEYS)
    # a file without its passes is refused, naming the file
    bad = TS._write(tmp_path / "transfers/partial/bad.npz", cfg, {"sol": sol}, {"passes": []})
    with pytest.raises(InputError) as exc:
        TS.load_progress(bad)
    assert str(bad) in str(exc.value) and "passes" in str(exc.value)
    with pytest.raises(ValueError, match="after a mesh pass"):
        TS.save_progress(tmp_path, "x", cfg, sol, {"passes": []})


@pytest.mark.unit
def test_a_stopped_split_is_kept_with_its_iterate_and_multipliers_beside_its_parent(tmp_path, catalog):
    """A piece of the every-segment split that stopped short is kept with the progress: the
    split's iterate and multipliers beside the parent's (each set under its own names), so
    the next solve goes on with the split; a split that is not the parent's is refused."""
    from formulations import lunar_mesh as lm
    from sizing.scenario import load_scenarios
    from sizing.solvers import Multipliers
    from sizing.studies import lunar

    (scn,) = load_scenarios(catalog.root, catalog, ["lunar-transfer-4p5kg"])
    cfg = lunar.config(scn, catalog)
    sol, _ = _laid((4, 6, 4))
    fine = lm.resample(sol, cfg, np.full(14, 2))
    mult = Multipliers({"transfer.tf": 1.0}, {"transfer.u[3]": 0.5}, {})
    fine_mult = Multipliers({"transfer.tf": 2.0, "transfer.simpson[27,0]": 3.0}, {}, {"transfer.u[1]": 0.25})
    passes = [
        {"pass": 1, "kind": "refine", "segments": 14, "converged": True},
        {"pass": 2, "kind": "split", "segments": 28, "converged": False},
    ]
    begun = {"solver": {}, "g": {}, "start_origin": "built-in guess", "laid": None, "stored_coarse": None}
    split = {"sol": fine, "multipliers": fine_mult}
    lunar._keep_progress(scn, tmp_path, cfg, begun, passes=passes, sol=sol, multipliers=mult, coarse=None, split=split)
    kept = TS.find_progress(tmp_path, cfg)
    assert kept.multipliers == mult and kept.split_multipliers == fine_mult
    assert kept.describe().startswith(
        "the stored progress partial/lunar-transfer-4p5kg.npz (every-segment split, stopped at pass 2, 28 segments"
    )
    state = lunar._state_of(kept)
    assert state["split"]["multipliers"] == fine_mult and state["multipliers"] == mult
    assert all(np.array_equal(np.asarray(state["split"]["sol"][k]), np.asarray(fine[k])) for k in TS.SOLUTION_KEYS)
    assert all(np.array_equal(np.asarray(state["sol"][k]), np.asarray(sol[k])) for k in TS.SOLUTION_KEYS)
    # progress without a split reads back without one
    lunar._keep_progress(scn, tmp_path, cfg, begun, passes=passes[:1], sol=sol, multipliers=mult, coarse=None)
    kept = TS.find_progress(tmp_path, cfg)
    assert kept.split is None and kept.split_multipliers is None and lunar._state_of(kept)["split"] is None
    with pytest.raises(ValueError, match="every-segment split"):
        TS.save_progress(tmp_path, "x", cfg, sol, {"passes": passes, "began": {}}, split=sol)


@pytest.mark.unit
def test_a_continuations_mass_step_is_kept_with_its_multipliers(tmp_path, catalog):
    """What ``--store-transfer`` keeps after a mass step of a continuation
    (sizing.studies.lunar._keep_mass_progress) comes back as the mass state the walk resumes
    from, multipliers included (a step starts from them); without them it is refused."""
    from sizing.scenario import load_scenarios
    from sizing.solvers import Multipliers
    from sizing.studies import lunar

    (scn,) = load_scenarios(catalog.root, catalog, ["lunar-transfer-4p5kg"])
    cfg = lunar.config(scn, catalog)
    sol, _ = _laid((2, 3, 2))
    source, _ = _laid((4, 6, 4))
    mult = Multipliers({"transfer.defect_x[3]": -1.5e-3, "transfer.tf": 2.0}, {"transfer.mr[1]": 0.25}, {})
    steps = [{"m0_kg": 3.25, "status": "optimal", "iterations": 140, "mf_m0": 0.948339}]
    begun = {"solver": {"continued_from": "lunar-transfer-3kg"}, "g": {"guess_m0_kg": 3.0}, "start_origin": "c"}
    begun = {**begun, "laid": source, "stored_coarse": None}
    lunar._keep_mass_progress(
        scn, tmp_path, cfg, begun, 3.0, m_kg=3.25, step_kg=0.25, sol=sol, multipliers=mult, steps=steps
    )
    kept = TS.find_progress(tmp_path, cfg)
    assert kept.stage == "mass" and kept.multipliers == mult
    assert kept.describe().startswith(
        "the stored progress partial/lunar-transfer-4p5kg.npz (mass step at 3.25 kg on the way from 3 kg, 7 segments"
    )
    state = lunar._state_of(kept)
    assert state["stage"] == "mass" and (state["m_from_kg"], state["m_kg"], state["step_kg"]) == (3.0, 3.25, 0.25)
    assert state["steps"] == steps and state["multipliers"] == mult and state["begun"]["g"] == begun["g"]
    for got, want in ((state["sol"], sol), (state["begun"]["laid"], source)):
        assert all(np.array_equal(np.asarray(got[k]), np.asarray(want[k])) for k in TS.SOLUTION_KEYS)
    record = {"mass": {"m_from_kg": 3.0, "m_kg": 3.25, "step_kg": 0.25, "steps": []}, "began": {}}
    with pytest.raises(ValueError, match="its multipliers"):
        TS.save_progress(tmp_path, "x", cfg, sol, record)
    bad = TS._write(tmp_path / "transfers/partial/bad.npz", cfg, {"sol": sol}, record)
    with pytest.raises(InputError) as exc:
        TS.load_progress(bad)
    assert str(bad) in str(exc.value) and "multipliers" in str(exc.value)


@pytest.mark.slow
def test_a_stored_transfer_taken_as_stored_is_verified_by_propagation_and_a_doctored_one_fails(
    data_copy, solved_results
):
    """``resolve_stored = false`` (the shipped scenarios): no IPOPT run; the stored split is
    the solution and DOP853 verifies it segment by segment, the split's change of m_f/m_0 is
    the file's two meshes' and the time bound's worth that of the run that made it. A split
    moved off the dynamics (one node's velocity by 1 m/s) fails the verification: an error
    study, not a number."""
    from sizing.catalog import load_catalog
    from sizing.scenario import load_scenarios
    from sizing.studies import lunar

    cat = load_catalog(data_copy)
    (scn,) = load_scenarios(data_copy, cat, ["lunar-transfer-6p5kg"])
    assert not scn.transfer.resolve_stored
    cfg = lunar.config(scn, cat)
    st = TS.find(data_copy, cfg)
    res = solved_results["lunar-transfer-6p5kg"]  # this session's study of the shipped file
    s = res.summary
    assert res.status == "optimal" and s["verified"] and res.sections["solver"]["resolved"] is False
    assert s["mf_m0"] == float(st.fine["mr"][-1]) and s["mesh_segments"] == len(st.fine["phase"])
    assert s["mf_m0_change_last_refinement"] == pytest.approx(float(st.fine["mr"][-1] - st.parent["mr"][-1]))
    assert s["time_pinned_at_bound"] and s["mf_m0_gain_per_day_at_bound"] > 0 and s["time_bound_binds"]
    assert s["mf_m0_gain_per_day_at_bound"] == st.record["verification"]["mf_m0_gain_per_day_at_bound"]
    assert s["max_velocity_jump_ms"] <= 0.01 and s["correction_dv_ms"] <= 1.0
    # nothing new to store: `solve --store-transfer` says so and leaves the file as it was
    from sizing.cli import _store_transfers

    with pytest.raises(ValueError, match="taken as stored"):
        lunar.store(res, data_copy)
    made = st.path.read_bytes()
    assert _store_transfers(res, data_copy) is True and st.path.read_bytes() == made
    fine = {k: np.array(v, copy=True) for k, v in st.fine.items()}
    k = 2 * (len(fine["phase"]) // 2)  # a node (the points are node, midpoint, node, ...)
    fine["vx"][k] += 1.0 / P.VU  # 1 m/s at a node
    TS.save(st.path, cfg, st.parent, fine, st.record, st.coarse)
    bad = lunar.solve(scn, cat)
    assert bad.status == "error" and "verification failed" in bad.message, bad.message
    assert bad.summary["max_velocity_jump_ms"] > 0.5
