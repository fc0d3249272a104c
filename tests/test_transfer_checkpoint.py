"""Checkpoints of a lunar-transfer solve (sizing.transfer_checkpoint): a stopped solve
resumes from its latest mass step or mesh pass, and only with the same inputs and code."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from formulations import lunar_transfer as lt
from formulations import lunar_verify as lv
from formulations.core.constants import DAY
from sizing import transfer_checkpoint as TC
from sizing import transfer_store
from tests.test_lunar import _laid


@pytest.fixture
def here(tmp_path, monkeypatch):
    monkeypatch.setenv("SIZING_CHECKPOINTS", str(tmp_path / "ck"))
    return tmp_path / "ck"


@pytest.mark.unit
def test_a_checkpoint_reads_back_only_under_its_own_key_and_a_damaged_one_is_a_miss(here, monkeypatch):
    sol, _ = _laid((4, 6, 4))
    ck = TC.for_study("t", {"scenario": {"m0_kg": 3.0}})
    assert ck.path.parent == here and ck.load() is None
    ck.save("mass", m_kg=3.25, step_kg=0.25, sol=sol, multipliers=None, steps=[{"m0_kg": 3.25}])
    got = ck.load()
    assert got["stage"] == "mass" and got["m_kg"] == 3.25 and np.array_equal(got["sol"]["x"], sol["x"])
    assert TC.describe(got).startswith("a mass step at 3.25 kg saved ")
    # the first re-solve of a continuation's source (for its multipliers) is kept too
    assert TC.describe({**got, "m_kg": 3.0, "m_from_kg": 3.0}).startswith("the source's optimum at 3 kg solved again")
    # other inputs: another key, another file; the same inputs with other transfer code: a miss
    other = TC.for_study("t", {"scenario": {"m0_kg": 3.5}})
    assert other.path != ck.path and other.load() is None
    monkeypatch.setattr(TC, "source_hash", lambda root=None: "edited")
    assert TC.for_study("t", {"scenario": {"m0_kg": 3.0}}).load() is None
    monkeypatch.undo()
    monkeypatch.setenv("SIZING_CHECKPOINTS", str(here))
    assert TC.for_study("t", {"scenario": {"m0_kg": 3.0}}).load() is not None
    ck.path.write_bytes(ck.path.read_bytes()[:100])  # a stop mid-write of another tool
    assert ck.load() is None
    ck.remove()
    assert not ck.path.exists()
    monkeypatch.setenv("SIZING_CHECKPOINTS", "off")
    assert TC.folder() is None and TC.for_study("t", {}) is None
    monkeypatch.delenv("SIZING_CHECKPOINTS")
    monkeypatch.setenv("XDG_CACHE_HOME", str(here / "xdg"))
    assert TC.folder() == here / "xdg" / "sizing" / "checkpoints"


@pytest.mark.unit
def test_a_lunar_solve_resumes_from_its_latest_mesh_pass_and_then_removes_the_checkpoint(here, catalog):
    """A checkpoint after the last mesh pass allowed: the solve goes straight on to the
    verification (no IPOPT), says where it resumed, and keeps the passes made before."""
    from formulations import lunar_verify as LV
    from sizing.scenario import load_scenarios
    from sizing.studies import lunar

    (scn,) = load_scenarios(catalog.root, catalog, ["lunar-transfer-3kg"])
    scn = dataclasses.replace(scn, transfer=dataclasses.replace(scn.transfer, refine_passes=1, use_stored=False))
    cfg = lunar.config(scn, catalog)
    sol, _ = _laid((4, 6, 4))
    sol = {**sol, "x": sol["x"] + np.where(np.arange(sol["x"].size) == 10, 1e-3, 0.0)}  # a 384 km jump
    assert (lunar.TOLERANCE.error_ratio(LV.fast_segment_errors(sol, cfg)) > 1).any()
    passes = [{"pass": 1, "kind": "refine", "segments": 14, "iterations": 321, "wall_s": 60.0, "converged": False}]
    begun = {
        "solver": {"scan_s": 12.0},
        "g": {"guess_days": 227.2},
        "start_origin": "built-in guess (scan and capture law)",
        "laid": sol,
        "stored_coarse": None,
    }
    ck = lunar.checkpoint_of(scn, catalog, cfg)
    ck.save("pass", begun=begun, passes=passes, sol=sol, multipliers=None, coarse=None)
    # another mass is another problem: it finds no checkpoint
    heavier = dataclasses.replace(scn, transfer=dataclasses.replace(scn.transfer, m0_kg=3.5))
    assert lunar.checkpoint_of(heavier, catalog, lunar.config(heavier, catalog)).load() is None

    lines: list[str] = []
    res = lunar.solve(scn, catalog, progress=lines.append)
    assert lines[0].startswith(f"  resuming from the checkpoint {ck.path} (mesh pass 1 (14 segments) saved ")
    solver = res.sections["solver"]
    assert solver["passes"] == passes and solver["nlp_iterations"] == 321 and solver["scan_s"] == 12.0
    assert solver["resumed_from"] == [lines[0].split("(", 1)[1][:-1]]
    assert res.summary["start"] == "built-in guess (scan and capture law)" and res.summary["guess_days"] == 227.2
    # out of passes with segments over the rule: a finished answer (unverified), nothing to resume
    assert res.status == "error" and "verification failed" in res.message
    assert not ck.path.exists()


@pytest.mark.unit
def test_the_code_hash_ignores_docstrings_and_comments_but_not_code(tmp_path):
    import shutil

    for rel in TC.SOURCES:
        (tmp_path / rel).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(TC.PACKAGE_ROOT / rel, tmp_path / rel)
    base = TC.source_hash(tmp_path)
    assert base == TC.source_hash()
    lunar = tmp_path / "sizing/studies/lunar/policy.py"
    text = lunar.read_text()
    assert '"""Iterations a mass step gets' in text
    lunar.write_text(
        text.replace('"""Iterations a mass step gets', '"""How many iterations a mass step gets') + "# x\n"
    )
    assert TC.source_hash(tmp_path) == base
    lunar.write_text(text.replace("MASS_STEP_MAX_ITER: int = 500", "MASS_STEP_MAX_ITER: int = 501"))
    assert TC.source_hash(tmp_path) != base


@pytest.mark.unit
def test_a_continuation_in_mass_goes_on_from_a_resumed_step_and_not_from_its_source(catalog):
    """Resumed at the last step (the target mass): the walk returns that step's point and
    the steps made before the stop, with no solve and whatever source it is given."""
    from sizing.studies import lunar

    scn = _continuation(catalog.root, catalog)
    cfg = lunar.config(scn, catalog)
    sol, _ = _laid((4, 6, 4))
    steps = [{"m0_kg": 4.25, "status": "optimal", "iterations": 190}, {"m0_kg": 4.5, "status": "optimal"}]
    state = {"m_kg": 4.5, "step_kg": 0.125, "sol": sol, "multipliers": None, "steps": steps}
    out = lunar.continue_in_mass(scn, cfg, None, None, 3.0, resume=state, keep=lambda **kw: pytest.fail("kept"))
    assert out["status"] == "ok" and out["sol"] is sol and out["steps"] == steps and out["steps"] is not steps


@pytest.mark.solver
def test_the_re_solve_of_a_continuations_source_gets_the_studys_iteration_limit(catalog):
    """The source's primal point is solved again under this study's own limit, not a mass
    step's 500: a source that differs in its time of flight (a fixed-time optimum freed) is
    a first solve, not a step. With ``max_iter = 3`` the re-solve stops at 3 iterations, far
    from feasible, and the walk fails; stopped on a feasible iterate it is handed on."""
    from sizing.studies import lunar

    scn = _continuation(catalog.root, catalog)
    scn = dataclasses.replace(scn, solver=dataclasses.replace(scn.solver, max_iter=3))
    cfg = lunar.config(scn, catalog)
    sol, _ = _laid((4, 6, 4))
    out = lunar.continue_in_mass(scn, cfg, sol, None, cfg.m0_kg)
    assert out["status"] == "error" and out["message"].endswith("did not converge again")
    assert [(s["m0_kg"], s["status"], s["iterations"]) for s in out["steps"]] == [(cfg.m0_kg, "error", 3)]
    # stopped at 380 of the 390 iterations it takes, on a feasible iterate (primal
    # infeasibility 3e-13): at the same mass nothing follows but the refinement, so it is handed on
    scn = dataclasses.replace(scn, solver=dataclasses.replace(scn.solver, max_iter=380))
    out = lunar.continue_in_mass(scn, cfg, sol, None, cfg.m0_kg)
    assert out["status"] == "ok" and out["sol"] is not None and out["multipliers"] is not None
    ((step),) = out["steps"]
    assert step["iterations"] <= 380 and step["mf_m0"] == pytest.approx(float(out["sol"]["mr"][-1]), abs=1e-12)


@pytest.mark.solver
def test_a_solve_goes_on_from_the_stored_progress_of_a_stopped_one(data_copy, monkeypatch):
    """With no checkpoint (another machine), a solve finds the progress a stopped solve kept
    in the catalog and goes on with the next mesh pass: pass 2 here, which one IPOPT
    iteration cannot finish, and the study says it resumed from that file."""
    passes = [{"pass": 1, "kind": "refine", "segments": 14, "converged": False, "iterations": 40, "wall_s": 2.0}]
    *_, res, _ = _resumed_from_progress(data_copy, monkeypatch, passes, None, jump=False)
    assert res.status == "error" and res.message.startswith("IPOPT error (maxIterations) on pass 2 ("), res.message
    (where,) = res.sections["solver"]["resumed_from"]
    assert where.startswith("the stored progress partial/lunar-transfer-4p5kg.npz (mesh pass 1, 14 segments")
    assert res.sections["solver"]["passes"][0] == passes[0]


@pytest.mark.solver
@pytest.mark.parametrize(
    "over_after, small, kind",
    [(9, 0.01, "converge"), (1, 0.01, "refine"), (1, 1.0, "converge")],
    ids=["more-over", "fewer-over", "small-refinement"],
)
def test_a_stopped_pass_is_converged_on_its_mesh_when_splitting_on_it_would_not_pay(
    data_copy, monkeypatch, over_after, small, kind
):
    """Resumed from stored progress whose last pass stopped at its limit. When that pass left
    a larger share of its segments over the rule than the pass before it (9 of 14 against 3;
    its iterate was mid-swing), or when the refinement would add fewer segments than
    SMALL_REFINEMENT of them, the next solve is on the same mesh from the multipliers kept
    with it (a ``converge`` pass: from its point alone with RESAMPLED_START, then from its
    multipliers with CONVERGE_START, each held to FIXED_BARRIER_DIVERGENCE); otherwise (1 of
    14, a refinement above the share) it splits where the error is, from the primal point.
    One IPOPT iteration finishes neither: the error names the pass and its mesh."""
    from sizing.solvers import Multipliers
    from sizing.studies import lunar

    monkeypatch.setattr(lunar.policy, "SMALL_REFINEMENT", small)
    mult = Multipliers({"transfer.tf": 1.0}, {}, {})
    stopped = {"kind": "refine", "segments": 14, "converged": False, "iterations": 500, "wall_s": 2.0}
    passes = [{**stopped, "pass": 1, "segments_over_tolerance": 3}]
    passes.append({**stopped, "pass": 2, "segments_over_tolerance": over_after})
    scn, cat, cfg, begun, sol, res, seen = _resumed_from_progress(data_copy, monkeypatch, passes, mult)
    ((start, kw), *_) = seen
    starts = [(k.get("multipliers"), k.get("options"), k.get("divergence")) for _, k in seen]
    assert res.status == "error"
    if kind == "converge":
        assert lt.mesh_of(start).same_as(lt.mesh_of(sol)) and np.array_equal(start["x"], sol["x"])
        held = lunar.FIXED_BARRIER_DIVERGENCE
        assert starts[:2] == [(None, lunar.RESAMPLED_START, held), (mult, lunar.CONVERGE_START, held)]
        assert all(lt.mesh_of(s).same_as(lt.mesh_of(sol)) for s, _ in seen)
        assert res.message.startswith("IPOPT error (maxIterations) on pass 3 (14 segments)"), res.message
    else:
        assert lt.mesh_of(start).n_segments > 14 and kw.get("multipliers") is None
        assert res.message.startswith("IPOPT error (maxIterations) on pass 3 ("), res.message
        assert not res.message.startswith("IPOPT error (maxIterations) on pass 3 (14 segments)")
    # the rule itself: a converged pass is followed by a refinement, however small
    assert lunar.next_pass(passes, 0) == "converge"
    # a converge pass stopped at its limit goes on converging, however the shares moved
    assert lunar.next_pass([*passes, {**passes[-1], "kind": "converge", "segments_over_tolerance": 0}], 14) == (
        "converge"
    )
    done = [{**p, "converged": True} for p in passes]
    assert lunar.next_pass(done, 0) == "refine"
    # a converged pass's multipliers start a small refinement only (1 of 14 split: 7 %)
    monkeypatch.setattr(lunar.policy, "CARRY_BELOW", 0.1)
    pieces = np.r_[np.full(13, 1), 2]
    assert lunar.carried_start(done, mult, lt.mesh_of(sol), pieces) == mult
    assert lunar.carried_start(passes, mult, lt.mesh_of(sol), pieces) is None
    assert lunar.carried_start(done, mult, lt.mesh_of(sol), np.full(14, 2)) is None
    # and keeps its multipliers in the file, for a small refinement to start from
    lunar._keep_progress(scn, cat.root, cfg, begun, passes=done, sol=sol, multipliers=mult, coarse=None)
    assert transfer_store.find_progress(cat.root, cfg).multipliers == mult


@pytest.mark.solver
def test_a_continuation_goes_on_from_the_stored_progress_of_its_mass_steps(data_copy, monkeypatch):
    """With no checkpoint, a continuation in mass finds the mass step a stopped solve kept in
    the catalog and takes the next step from that step's point and multipliers, not from its
    source: with one IPOPT iteration a step, every step from 4.25 kg fails, down to the
    shortest. Its 14 segments are within the rule, so the walk stops there; held to a rule
    they are over, it first refines its mesh at 4.25 kg, which one iteration cannot solve either."""
    from sizing.studies import lunar

    steps = [{"m0_kg": 4.25, "status": "optimal", "iterations": 190, "mf_m0": 0.94}]
    scn, cat, sol, mult = _kept_walk(data_copy, monkeypatch, steps, 4.25)
    seen = _spy_on_solves(monkeypatch)
    monkeypatch.setattr(lunar.mass, "continuation_source", lambda *a: pytest.fail("the source was solved again"))
    monkeypatch.setattr(lunar.policy, "MASS_STEP_MAX_ITER", 1)
    monkeypatch.setattr(lunar.policy, "MASS_REFINE_MAX_ITER", 1)
    res = lunar.solve(scn, cat)
    assert res.status == "error" and "no mass step of 0.0312 kg or more from 4.25 kg" in res.message, res.message
    assert "within 1 iterations on 14 segments" in res.message and "refined" not in res.message
    solver = res.sections["solver"]
    (where,) = solver["resumed_from"]
    assert where.startswith("the stored progress partial/lunar-transfer-4p5kg.npz (mass step at 4.25 kg")
    assert solver["mass_steps"][0] == steps[0] and [s["m0_kg"] for s in solver["mass_steps"][1:]] == [
        4.5,
        4.375,
        4.3125,
        4.28125,
    ]
    assert seen[0][0].m0_kg == 4.5 and seen[0][1] is not sol and np.array_equal(seen[0][1]["x"], sol["x"])
    assert seen[0][2]["multipliers"] == mult
    # the refinement: at the last optimum's mass, on a finer mesh, from its primal point alone
    seen.clear()
    monkeypatch.setattr(lunar.policy, "TOLERANCE", lv.Tolerance(position_km=1e-6, velocity_ms=1e-9))
    res = lunar.solve(scn, cat)
    assert "within 1 iterations on 14 segments" in res.message and "; the mesh refined there (" in res.message
    solver = res.sections["solver"]
    assert [s["m0_kg"] for s in solver["mass_steps"][1:]] == [4.5, 4.375, 4.3125, 4.28125, 4.25]
    refined = solver["mass_steps"][-1]
    assert refined["refined_segments"] > 14 and refined["status"] != "optimal" and "mf_m0" not in refined
    assert seen[-1][0].m0_kg == 4.25 and len(seen[-1][1]["phase"]) == refined["refined_segments"]
    assert seen[-1][2]["multipliers"] is None


@pytest.mark.solver
def test_a_walk_hands_on_a_stopped_step_only_on_a_mesh_it_has_refined(catalog, monkeypatch, tmp_path):
    """One IPOPT iteration a step, every step stops at its limit. After a refinement of the
    walk's (a step record with refined_segments), or from a source finer than the scenario's
    first mesh (each step record with fine_mesh), each stopped step within ITERATE_INF_PR of
    feasibility is the next one's start, the step no longer: 4.25 -> 4.5 kg in five equal
    steps. Before one, on the first mesh, a stopped step is a failed one and the step halves;
    so is one whose m_f/m_0 was not seen to settle (SETTLED_WINDOW), after a refinement too."""
    from sizing.solvers import Multipliers
    from sizing.studies import lunar

    scn = _continuation(catalog.root, catalog)
    cfg = lunar.config(scn, catalog)
    sol, _ = _laid((4, 6, 4))
    monkeypatch.setattr(lunar.policy, "MASS_STEP_MAX_ITER", 1)
    monkeypatch.setattr(lunar.policy, "MASS_STEP_MAX_ITER_REFINED", 1)
    monkeypatch.setattr(lunar.policy, "ITERATE_INF_PR", 1e6)  # the laid start is far from feasible
    monkeypatch.setattr(lunar.policy, "SETTLED_WINDOW", 1)  # a one-iteration run has two rows
    monkeypatch.setattr(lunar.policy, "SETTLED_SWING", math.inf)
    refinement = {"m0_kg": 4.25, "status": "optimal", "iterations": 60, "refined_segments": 14, "mf_m0": 0.94}
    mult = Multipliers({"transfer.tf": 1.0}, {}, {})
    resume = dict(sol=sol, multipliers=mult, m_kg=4.25, step_kg=0.05)
    seen = _spy_on_solves(monkeypatch)

    def starts():
        return [(kw["multipliers"], kw["options"]) for _, _, kw in seen]

    walked = lunar.continue_in_mass(
        scn, cfg, sol, None, 3.0, resume={**resume, "steps": [refinement]}, log_dir=tmp_path / "refined"
    )
    assert walked["status"] == "ok" and walked["sol"] is not sol
    handed = walked["steps"][1:]
    assert [s["m0_kg"] for s in handed] == pytest.approx([4.3, 4.35, 4.4, 4.45, 4.5])
    assert all(s["status"] == "error" and s["iterations"] == 1 and "mf_m0" in s for s in handed)
    # on the refined mesh each step from the last one's point alone (MASS_STEP_OPTIONS_REFINED)
    assert starts() == [(None, lunar.RESAMPLED_START)] * 5
    seen.clear()

    # a source finer than the scenario's first mesh (7 segments here) is walked so at once
    counts = dict(departure_segments=2, cruise_segments=3, capture_segments=2)
    coarse = dataclasses.replace(scn, transfer=dataclasses.replace(scn.transfer, **counts))
    walked = lunar.continue_in_mass(
        coarse, cfg, sol, None, 3.0, resume={**resume, "steps": []}, log_dir=tmp_path / "fine"
    )
    assert walked["status"] == "ok" and [s["m0_kg"] for s in walked["steps"]] == pytest.approx(
        [4.3, 4.35, 4.4, 4.45, 4.5]
    )
    assert all(s["fine_mesh"] and "refined_segments" not in s for s in walked["steps"])
    assert starts() == [(None, lunar.RESAMPLED_START)] * 5
    assert lunar.first_pass({"mass_steps": walked["steps"]}) == "converge"
    seen.clear()

    walked = lunar.continue_in_mass(
        scn, cfg, sol, None, 3.0, resume={**resume, "steps": []}, log_dir=tmp_path / "first"
    )
    assert not any(s.get("fine_mesh") for s in walked["steps"])
    assert walked["status"] == "error" and "no mass step of 0.025 kg or more from 4.25 kg" in walked["message"]
    assert [s["m0_kg"] for s in walked["steps"]] == pytest.approx([4.3, 4.275])
    # on the first mesh from the last optimum's multipliers and the warm start's adaptive
    # barrier; on a refined one from a barrier fixed at 1e-9
    assert _first_barriers(tmp_path / "refined") == [-9.0] * 5
    first = _first_barriers(tmp_path / "first")
    assert len(first) == 2 and -9.0 not in first  # IPOPT prints 0.0 there for the adaptive barrier
    assert starts() == [(mult, {})] * 2  # the warm start's own adaptive barrier

    # a stopped step not seen to settle is not handed on, refined mesh or not: a one-iteration
    # run is shorter than a window of two
    monkeypatch.setattr(lunar.policy, "SETTLED_WINDOW", 2)
    monkeypatch.setattr(lunar.policy, "MASS_WALK_REFINEMENTS", 1)
    walked = lunar.continue_in_mass(scn, cfg, sol, None, 3.0, resume={**resume, "steps": [refinement]})
    assert walked["status"] == "error" and "no mass step of 0.025 kg or more from 4.25 kg" in walked["message"]
    assert [s["m0_kg"] for s in walked["steps"][1:]] == pytest.approx([4.3, 4.275])


@pytest.mark.solver
def test_a_mass_step_from_an_optimum_at_its_upper_time_bound_fixes_the_time_there(catalog, monkeypatch):
    """A walk down from the 6.5 kg free-time transfer starts at its 240 d bound, where a free
    time creeps (:func:`lunar.time_pinned`): each step from a start that ends at the upper
    bound is solved with the time fixed there and says so; a start inside the bounds is not."""
    from formulations.core import pbrfbp as P
    from sizing.studies import lunar

    scn = _continuation(catalog.root, catalog)
    sol, _ = _laid((4, 6, 4))
    end_days = float(sol["t"][-1]) * P.TU / DAY
    monkeypatch.setattr(lunar.policy, "MASS_STEP_MAX_ITER", 1)
    monkeypatch.setattr(lunar.policy, "MASS_WALK_REFINEMENTS", 0)
    resume = dict(sol=sol, multipliers=None, m_kg=4.25, step_kg=0.25, steps=[])
    seen = _spy_on_solves(monkeypatch)
    for hi, pinned in ((end_days, True), (end_days + 10 * lunar.PIN_TOL_DAYS, False)):
        cfg = dataclasses.replace(lunar.config(scn, catalog), tf_days=(5.0, hi))
        seen.clear()
        walked = lunar.continue_in_mass(scn, cfg, sol, None, 3.0, resume=resume)
        assert walked["status"] == "error" and len(seen) == len(walked["steps"]) >= 2  # halved to the least step
        assert {c.tf_days for c, _, _ in seen} == ({(hi, hi)} if pinned else {(5.0, hi)})
        assert all(s.get("time_pinned_days") == (hi if pinned else None) for s in walked["steps"])


def _spy_on_solves(monkeypatch) -> list:
    """Every lunar collocation solve from here on, as ``(cfg, start, keywords)``, each still solved."""
    from sizing.studies import lunar

    seen = []
    solve_collocation = lunar.collocation.solve_collocation

    def spy(cfg_, start, **kw):
        seen.append((cfg_, start, kw))
        return solve_collocation(cfg_, start, **kw)

    monkeypatch.setattr(lunar.collocation, "solve_collocation", spy)
    return seen


def _kept_walk(data_copy, monkeypatch, steps: list, m_kg: float, **transfer):
    """The 4.5 kg continuation's catalog with a walk's progress kept at ``m_kg`` after
    ``steps``: the 14-segment laid transfer with a marker for multipliers, and no checkpoint.
    Returns the scenario (``transfer`` fields replaced), catalog, laid solution and multipliers."""
    from sizing.catalog import load_catalog
    from sizing.solvers import Multipliers
    from sizing.studies import lunar

    monkeypatch.setenv("SIZING_CHECKPOINTS", "off")
    cat = load_catalog(data_copy)
    scn = _unstored_continuation(data_copy, cat)
    scn = dataclasses.replace(scn, transfer=dataclasses.replace(scn.transfer, **transfer))
    cfg = lunar.config(scn, cat)
    sol, _ = _laid((4, 6, 4))
    mult = Multipliers({"transfer.tf": 1.0}, {}, {})
    begun = {"solver": {"continued_from": "lunar-transfer-3kg"}, "g": {}, "start_origin": "continued in mass"}
    begun = {**begun, "laid": sol, "stored_coarse": None}
    lunar._keep_mass_progress(
        scn, cat.root, cfg, begun, 3.0, m_kg=m_kg, step_kg=0.25, sol=sol, multipliers=mult, steps=steps
    )
    return scn, cat, sol, mult


def _first_barriers(log_dir) -> list[float]:
    """lg(mu) of iteration 0 (the barrier a run starts from) in each IPOPT log of ``log_dir``."""
    found = []
    for log in sorted(log_dir.glob("*.log")):
        (row,) = [ln.split() for ln in log.read_text().splitlines() if ln.split()[:1] == ["0"]]
        found.append(float(row[4]))
    return found


@pytest.mark.unit
def test_a_run_from_a_fixed_barrier_is_cut_when_it_falls_where_a_warm_start_may_dip():
    """Pass 17's course in short: a fall of 0.0105 in m_f/m_0 at a primal infeasibility of
    5e-2 trips FIXED_BARRIER_DIVERGENCE after 50 iterations and not WARM_DIVERGENCE, whose
    adaptive barrier may dip 0.026 (the mass steps on the first mesh); a creep up trips neither."""
    from sizing.studies import lunar

    start = (0, -0.944678, 5.5e-5)
    fallen = [start] + [(k, -0.934, 5e-2) for k in range(1, 80)]
    creep = [start] + [(k, -0.944678 - 1e-7 * k, 1e-3) for k in range(1, 80)]
    assert lunar.FIXED_BARRIER_DIVERGENCE.tripped_at(fallen) == 50
    assert lunar.WARM_DIVERGENCE.tripped_at(fallen) is None
    assert lunar.FIXED_BARRIER_DIVERGENCE.tripped_at(creep) is None


@pytest.mark.unit
def test_a_stopped_step_has_settled_when_its_objective_stays_within_the_swing(tmp_path, monkeypatch):
    """settled() reads the objective of the last SETTLED_WINDOW + 1 iteration lines of the log."""
    from sizing.solvers import SolveResult
    from sizing.studies import lunar

    monkeypatch.setattr(lunar.policy, "SETTLED_WINDOW", 3)
    monkeypatch.setattr(lunar.policy, "SETTLED_SWING", 1e-4)

    def run(*objectives):
        log = tmp_path / f"run{len(objectives)}-{objectives[-1]}.log"
        lines = [
            f"{k:4d} {-f:.7e} 1.00e-06 1.00e-03  -9.0 1.00e-01  -7.0 1.00e+00 1.00e+00h  1"
            for k, f in enumerate(objectives)
        ]
        log.write_text(
            "iter    objective    inf_pr   inf_du lg(mu)  ||d||  lg(rg) alpha_du alpha_pr  ls\n" + "\n".join(lines)
        )
        return SolveResult("error", "maxIterations", len(objectives) - 1, 1.0, str(log))

    assert lunar.settled(run(0.90, 0.94, 0.94005, 0.94009, 0.94001))  # early climb outside the window
    assert not lunar.settled(run(0.94, 0.94005, 0.94009, 0.94011, 0.94030))  # still climbing
    assert not lunar.settled(run(0.94, 0.94, 0.94))  # fewer iterations than the window
    assert not lunar.settled(SolveResult("error", "maxIterations", 5, 1.0, str(tmp_path / "none.log")))


@pytest.mark.solver
def test_a_first_pass_that_fails_is_an_error_study_that_says_so(here, catalog):
    """Resumed at its last mass step on a small mesh, with one IPOPT iteration allowed: the
    first pass stops far from feasible (a primal infeasibility of 20, where a stopped pass is
    handed on only within ITERATE_INF_PR), and the study is an error naming the pass, not a
    traceback; the checkpoint stays for a rerun with more iterations."""
    from sizing.studies import lunar

    scn = _continuation(catalog.root, catalog)
    scn = dataclasses.replace(scn, solver=dataclasses.replace(scn.solver, max_iter=1))
    cfg = lunar.config(scn, catalog)
    sol, _ = _laid((4, 6, 4))
    begun = {"solver": {}, "g": {}, "start_origin": "continued in mass", "laid": sol, "stored_coarse": None}
    ck = lunar.checkpoint_of(scn, catalog, cfg)
    ck.save("mass", begun=begun, m_from_kg=3.0, m_kg=4.5, step_kg=0.25, sol=sol, multipliers=None, steps=[])
    res = lunar.solve(scn, catalog)
    assert res.status == "error" and res.message.startswith("IPOPT error (maxIterations) on pass 1 (14 segments)")
    assert ck.path.exists()


@pytest.mark.solver
@pytest.mark.parametrize("carry_below, carried", [(1.0, True), (0.0, False)], ids=["small", "large"])
def test_a_small_refinement_of_a_converged_pass_tries_its_multipliers_carried_first(
    data_copy, monkeypatch, carry_below, carried
):
    """Resumed from stored progress whose last pass converged, with its multipliers kept: a
    refinement splitting under CARRY_BELOW of the segments tries those multipliers carried
    onto the new mesh (a Simpson multiplier of an unsplit segment under its new index) with
    CONVERGE_START for CARRIED_TRIAL_ITER, then, not optimal there, the resampled point alone
    (RESAMPLED_START); a larger one starts from the resampled point."""
    from sizing.solvers import Multipliers
    from sizing.studies import lunar

    monkeypatch.setattr(lunar.policy, "CARRY_BELOW", carry_below)
    mult = Multipliers({"transfer.tf": 1.0, "transfer.simpson[13,0]": 2.0}, {}, {})
    passes = [{"kind": "refine", "segments": 14, "converged": True, "iterations": 50, "wall_s": 2.0, "pass": 1}]
    passes[0]["segments_over_tolerance"] = 2
    # every stopped iterate is feasible enough to hand on: only a trial's stop is not
    monkeypatch.setattr(lunar.policy, "ITERATE_INF_PR", 1e6)
    monkeypatch.setattr(lunar.policy, "CARRIED_TRIAL_ITER", 1)
    monkeypatch.setattr(lunar.policy, "SPLIT_MAX_ITER", 1)
    *_, res, seen = _resumed_from_progress(data_copy, monkeypatch, passes, mult)
    (start, kw), (then_start, then), *_ = seen
    added = lt.mesh_of(start).n_segments - 14
    assert added > 0
    p2 = res.sections["solver"]["passes"][1]
    if carried:
        assert kw["options"] == lunar.CONVERGE_START and kw["max_iter"] == 1
        assert kw["multipliers"].constraints == {"transfer.tf": 1.0, f"transfer.simpson[{13 + added},0]": 2.0}
        # stopped short of an optimum, the trial gives way to the point alone, on the same mesh
        assert then.get("multipliers") is None and then["options"] == lunar.RESAMPLED_START
        assert np.array_equal(then_start["x"], start["x"]) and p2["start"] == "resampled"
    else:
        assert kw.get("multipliers") is None and kw["options"] == lunar.RESAMPLED_START
        assert p2["start"] == "resampled" and p2["iterations"] == 1  # one start: the point's


@pytest.mark.solver
def test_a_stopped_split_goes_on_in_pieces_from_its_kept_iterate_and_keeps_each(data_copy, monkeypatch):
    """Resumed from stored progress that holds a stopped every-segment split: the solve goes
    straight on with the split, from the split's kept iterate, not from a new resampling:
    from its point alone (RESAMPLED_START), as a converge pass. With one IPOPT iteration a
    piece and two a solve (SPLIT_MAX_ITER), it solves two pieces, keeps the last one's iterate
    and multipliers for the next solve, and the study is an unverified result that says the
    split did not converge."""
    from formulations import lunar_mesh as lm
    from sizing.solvers import Multipliers
    from sizing.studies import lunar

    monkeypatch.setattr(lunar.policy, "SPLIT_MAX_ITER", 2)
    sol, cfg = _laid((4, 6, 4))
    fine = lm.resample(sol, cfg, np.full(14, 2))
    fine_mult = Multipliers({"transfer.tf": 1.0}, {}, {})
    passes = [
        {"pass": 1, "kind": "refine", "segments": 14, "converged": True, "iterations": 50, "wall_s": 2.0},
        {"pass": 2, "kind": "split", "segments": 28, "converged": False, "iterations": 300, "wall_s": 9.0},
    ]
    split = {"sol": fine, "multipliers": fine_mult}
    scn, cat, cfg, _, sol, res, seen = _resumed_from_progress(
        data_copy, monkeypatch, passes, None, jump=False, split=split
    )
    start, kw = seen[0]
    assert start is not fine and np.array_equal(start["x"], fine["x"])
    assert kw.get("multipliers") is None and kw["options"] == lunar.RESAMPLED_START and kw["max_iter"] == 1
    assert all(lt.mesh_of(s).n_segments == 28 for s, _ in seen)
    got = res.sections["solver"]["passes"]
    assert got[:2] == passes and [p["kind"] for p in got[2:]] == ["split", "split"]
    assert not any(p["converged"] for p in got[2:])
    assert res.status == "error" and "the every-segment split did not converge" in res.message, res.message
    kept = transfer_store.find_progress(cat.root, cfg)
    assert kept.record["passes"] == got and kept.split is not None and kept.split_multipliers is not None
    assert np.array_equal(kept.sol["x"], sol["x"]) and lt.mesh_of(kept.split).n_segments == 28
    # each piece from the last one's point alone, kept though it stopped: the kept split's
    # multipliers are only the start after a failed run
    assert [k["options"] for _, k in seen] == [lunar.RESAMPLED_START] * 2
    assert all(k.get("multipliers") is None for _, k in seen)
    assert kept.split_multipliers != fine_mult  # the last piece's own, kept with its iterate


def _continuation(root, cat):
    """The shipped continuation in mass, ``lunar-transfer-4p5kg``, as a solve sees it that
    does not use stored transfers (``use_stored = false``: it has one since 2026-12-22), so
    that these solves walk and refine from a checkpoint instead of verifying that transfer."""
    from sizing.scenario import load_scenarios

    (scn,) = load_scenarios(root, cat, ["lunar-transfer-4p5kg"])
    return dataclasses.replace(scn, transfer=dataclasses.replace(scn.transfer, use_stored=False))


def _unstored_continuation(data_copy, cat):
    """``lunar-transfer-4p5kg`` in a copy of the data without its stored transfer, as it was
    before 2026-12-22: a solve of it then goes on from its stored progress."""
    from sizing.scenario import load_scenarios

    (data_copy / "transfers" / "lunar-transfer-4p5kg.npz").unlink()
    (scn,) = load_scenarios(data_copy, cat, ["lunar-transfer-4p5kg"])
    return scn


def _resumed_from_progress(data_copy, monkeypatch, passes, mult, jump=True, split=None, max_iter=1):
    """A 14-segment laid transfer, with a 384 km jump at node 5 (segments 4 and 5 over the
    rule) when ``jump``, kept as the progress of ``passes`` with ``mult`` (and ``split``, a
    stopped split of it), resumed by ``max_iter`` IPOPT iterations a solve, keeping its progress.
    Returns the scenario, catalog, config, how it began, the kept solution, the result and
    every solve's start and keywords."""
    from sizing.catalog import load_catalog
    from sizing.studies import lunar

    monkeypatch.setenv("SIZING_CHECKPOINTS", "off")
    cat = load_catalog(data_copy)
    scn = _unstored_continuation(data_copy, cat)
    scn = dataclasses.replace(scn, solver=dataclasses.replace(scn.solver, max_iter=max_iter))
    cfg = lunar.config(scn, cat)
    sol, _ = _laid((4, 6, 4))
    if jump:
        sol = {**sol, "x": sol["x"] + np.where(np.arange(sol["x"].size) == 10, 1e-3, 0.0)}
    begun = {"solver": {}, "g": {}, "start_origin": "continued in mass", "laid": None, "stored_coarse": None}
    lunar._keep_progress(scn, cat.root, cfg, begun, passes=passes, sol=sol, multipliers=mult, coarse=None, split=split)
    seen = _spy_on_solves(monkeypatch)
    res = lunar.solve(scn, cat, keep_progress=True)
    return scn, cat, cfg, begun, sol, res, [(start, kw) for _, start, kw in seen]


@pytest.mark.solver
@pytest.mark.parametrize("refined", [True, False])
def test_after_a_walk_that_refined_its_mesh_the_first_pass_is_a_converge_pass(data_copy, monkeypatch, refined):
    """Resumed at the walk's last step (the target mass): when the walk had refined its mesh
    the refinement's first pass is a converge pass (WARM_MAX_ITER) from the step's point alone
    (RESAMPLED_START, held to FIXED_BARRIER_DIVERGENCE), as the walk's steps there; when it
    had not, a refinement pass from the step's multipliers (the warm start's adaptive barrier,
    INTERMEDIATE_MAX_ITER, no divergence rule)."""
    from sizing.studies import lunar

    steps = [{"m0_kg": 4.25, "status": "optimal", "iterations": 60, "mf_m0": 0.94}]
    if refined:
        steps[0]["refined_segments"] = 14
    steps.append({"m0_kg": 4.5, "status": "error", "iterations": 200, "mf_m0": 0.93})
    scn, cat, _, mult = _kept_walk(data_copy, monkeypatch, steps, 4.5, refine_passes=1)
    seen = _spy_on_solves(monkeypatch)
    monkeypatch.setattr(lunar.policy, "WARM_MAX_ITER", 2)
    monkeypatch.setattr(lunar.policy, "INTERMEDIATE_MAX_ITER", 1)
    monkeypatch.setattr(lunar.policy, "ITERATE_INF_PR", 1e6)  # the laid start is far from feasible
    res = lunar.solve(scn, cat)
    first = res.sections["solver"]["passes"][0]
    assert lunar.first_pass(res.sections["solver"]) == first["kind"] == ("converge" if refined else "refine")
    starts = [(kw.get("multipliers"), kw.get("options"), kw.get("divergence"), kw["max_iter"]) for *_, kw in seen]
    if refined:
        held = lunar.FIXED_BARRIER_DIVERGENCE
        # feasible enough here (ITERATE_INF_PR) to be handed on: the multipliers are not needed
        assert starts[0] == (None, lunar.RESAMPLED_START, held, 2) and first["start"] == "point"
    else:
        assert starts[0] == (mult, None, None, 1)


@pytest.mark.solver
def test_a_resumed_pass_pinned_at_a_bound_that_does_not_bind_is_solved_again_with_the_time_free(data_copy, monkeypatch):
    """Resumed from progress whose last pass was optimal with the time pinned at the 240 d
    bound and multipliers saying one more day loses mass (``bound_released``): the next pass
    is a converge pass on the same mesh with the scenario's own time bounds, its record says
    where the time was freed, and the progress kept after it holds that pass's own solution
    (not the one it started from)."""
    from sizing.solvers import Multipliers
    from sizing.studies import lunar

    monkeypatch.setattr(lunar.policy, "ITERATE_INF_PR", 1e6)  # a stopped pass is handed on and kept
    monkeypatch.setattr(lunar.policy, "SPLIT_MAX_ITER", 1)
    kept, seen = [], []
    keep_progress, solve_collocation = lunar.persist._keep_progress, lunar.collocation.solve_collocation

    def keep_spy(*a, **kw):
        kept.append((kw["passes"][-1]["pass"], kw["sol"]["x"].copy()))
        return keep_progress(*a, **kw)

    def solve_spy(cfg_, start, **kw):  # wrapped by the helper's own spy
        m, res, build_s = solve_collocation(cfg_, start, **kw)
        seen.append((cfg_, start, lt.solution(m.transfer)["x"].copy()))
        return m, res, build_s

    monkeypatch.setattr(lunar.persist, "_keep_progress", keep_spy)
    monkeypatch.setattr(lunar.collocation, "solve_collocation", solve_spy)
    mult = Multipliers({"transfer.tf_fixed": 1e-3}, {}, {})
    pinned = {"kind": "converge", "segments": 14, "converged": True, "iterations": 400, "wall_s": 2.0}
    passes = [{**pinned, "pass": 1, "segments_over_tolerance": 0, "time_pinned_days": 240.0}]
    _, _, cfg, _, sol, res, _ = _resumed_from_progress(data_copy, monkeypatch, passes, mult, jump=False, max_iter=5)
    assert lunar.bound_released(passes[0], mult)
    second = res.sections["solver"]["passes"][1]
    assert second["kind"] == "converge" and second["time_freed_from_days"] == 240.0
    assert "time_pinned_days" not in second
    assert seen[0][0].tf_days == cfg.tf_days and lt.mesh_of(seen[0][1]).same_as(lt.mesh_of(sol))
    (after,) = [x for k, x in kept if k == 2]
    assert np.array_equal(after, seen[0][2]) and not np.array_equal(after, sol["x"])
