"""A changed lunar problem starts from the nearest stored transfer and walks to its own."""

from __future__ import annotations

import dataclasses
import shutil

import numpy as np
import pytest

from tests.conftest import DATA, from_background, in_background


def _edited_catalog(tmp_path, file: str, old: str, new: str):
    from sizing.catalog import load_catalog

    data = tmp_path / "data"
    shutil.copytree(DATA, data)
    path = data / file
    text = path.read_text()
    assert text.count(old) == 1, old
    path.write_text(text.replace(old, new))
    return load_catalog(data)


@pytest.mark.unit
def test_the_distance_between_problems_walks_mass_thrust_isp_radius_and_time_and_nothing_else():
    from formulations import lunar_transfer as lt
    from sizing import transfer_store as ts

    base = lt.TransferConfig(m0_kg=3.0, tmax_N=1e-3, isp_s=1000.0, tf_days=(100.0, 240.0))
    a = ts.problem_of(base)
    assert ts.neighbour_distance(a, a) == 0.0
    isp = ts.problem_of(dataclasses.replace(base, isp_s=1100.0))
    assert ts.neighbour_distance(a, isp) == pytest.approx(np.log(1.1))
    both = ts.problem_of(dataclasses.replace(base, isp_s=1100.0, m0_kg=3.5, tf_days=(100.0, 200.0)))
    assert ts.neighbour_distance(a, both) == pytest.approx(np.log(1.1) + np.log(3.5 / 3) + np.log(240 / 200))
    # a change no walk makes (the clock, the phase spheres) is no neighbour
    assert ts.neighbour_distance(a, ts.problem_of(dataclasses.replace(base, c0=2.0))) is None
    assert ts.neighbour_distance(a, ts.problem_of(dataclasses.replace(base, r_capture_m=50000e3))) is None


@pytest.mark.unit
def test_an_edited_isp_starts_from_the_nearest_stored_transfer_and_no_longer_from_its_continuation(tmp_path):
    from sizing.scenario import load_scenarios
    from sizing.studies import dispatch, lunar

    cat = _edited_catalog(tmp_path, "thruster_propellants.csv", "ECRA ONERA,Xe,1000,", "ECRA ONERA,Xe,1100,")
    (scn,) = load_scenarios(cat.root, cat, ["lunar-transfer-4p5kg"])
    from sizing import transfer_store

    near = transfer_store.nearest(cat.root, lunar.config(scn, cat))
    # the 4.5 kg transfer's own stored one, at the old Isp: nearer than the 3 kg ones
    assert near.path.name == "lunar-transfer-4p5kg.npz"
    assert near.changed == {"isp_s": (1000.0, 1100.0)}
    said = dispatch.stored_start(scn, cat)
    assert said == "the nearest stored transfer lunar-transfer-4p5kg.npz (isp_s 1000 -> 1100)"
    # it starts from the stored neighbour, not from the 3 kg transfer it continues from
    assert dispatch.dependencies(scn, cat) == ()
    assert near.config().isp_s == 1000.0 and near.config().tf_days == (100.0, 240.0)


@pytest.mark.unit
def test_an_unchanged_problem_takes_its_own_stored_transfer_and_a_far_one_none(tmp_path, catalog):
    from sizing import transfer_store
    from sizing.scenario import load_scenarios
    from sizing.studies import dispatch, lunar

    (scn,) = load_scenarios(catalog.root, catalog, ["lunar-transfer-3kg"])
    cfg = lunar.config(scn, catalog)
    assert transfer_store.nearest(catalog.root, cfg) is None  # its own is stored
    assert dispatch.stored_start(scn, catalog) == "the stored transfer of its own problem, lunar-transfer-3kg.npz"
    far = dataclasses.replace(cfg, m0_kg=30.0)
    assert transfer_store.nearest(catalog.root, far) is None  # beyond the reach: from the guess


@pytest.mark.unit
def test_a_walk_takes_steps_of_at_most_a_tenth_and_ends_on_the_problem_itself():
    from formulations import lunar_transfer as lt
    from sizing.studies.lunar import fast as lunar_fast

    a = lt.TransferConfig(m0_kg=3.0, tmax_N=1e-3, isp_s=1000.0, r_target_m=4000e3)
    b = dataclasses.replace(a, isp_s=1100.0, r_target_m=5000e3, tf_days=(100.0, 180.0))
    n = lunar_fast.steps(a, b)
    assert n == int(np.ceil(np.log(1.25) / np.log(1.1)))  # the radius moves most: 25 %
    mid = lunar_fast.between(a, b, 0.5)
    assert mid.r_target_m == pytest.approx(np.sqrt(4000e3 * 5000e3))
    assert mid.tf_days == b.tf_days  # the time bounds are taken at once
    assert lunar_fast.between(a, b, 1.0) == b
    assert lunar_fast.steps(a, dataclasses.replace(a, isp_s=1050.0)) == 1
    assert lunar_fast.changed(a, b) == {
        "isp_s": (1000.0, 1100.0),
        "r_target_m": (4000e3, 5000e3),
        "tf_days": ((100.0, 200.0), (100.0, 180.0)),
    }


def _isp_step_on_the_first_mesh() -> dict:
    """The stored 3 kg transfer's first mesh (1670 segments) re-solved by a bang-bang pass at
    its own Isp and at Isp 1050 s, from its point: what the test below asserts on."""
    from formulations import lunar_casadi as lc
    from formulations import lunar_transfer as lt
    from sizing import transfer_store
    from sizing.catalog import load_catalog
    from sizing.scenario import load_scenarios
    from sizing.studies import lunar
    from sizing.studies.lunar import fast as lunar_fast

    cat = load_catalog(DATA)
    (scn,) = load_scenarios(cat.root, cat, ["lunar-transfer-3kg"])
    cfg = lunar.config(scn, cat)
    coarse = transfer_store.find(cat.root, cfg).coarse
    out = {"stored_mf": float(coarse["mr"][-1])}
    for key, c in (("same", cfg), ("isp", dataclasses.replace(cfg, isp_s=1050.0))):
        bb = lunar_fast.bang_bang_pass(c, coarse, label=key)
        sol = bb["sol"]
        nlp = lc.TransferNLP(c, lt.mesh_of(sol))
        f, g = (np.asarray(v).ravel() for v in nlp.functions()(nlp.pack(sol)))
        viol = np.max(np.maximum(nlp.lbg - g, g - nlp.ubg))
        out[key] = {
            "ok": bb["ok"],
            "mf": float(sol["mr"][-1]),
            "violation": float(viol),
            "pi": lt.segment_throttle(sol),
            "iterations": bb["iterations"],
            "rounds": bb["rounds"],
        }
    out["split"] = _first_structure_of_a_split(c, bb)
    return out


def _first_structure_of_a_split(cfg, bb) -> dict:
    """The last 400 segments of a bang-bang pass's optimum ``bb`` cut in two, the split's
    first structure solved once from the point alone and once from the optimum's multipliers
    carried onto it (:func:`formulations.lunar_casadi.carried_multipliers`)."""
    from formulations import lunar_casadi as lc
    from formulations import lunar_mesh as lm
    from formulations import lunar_switching as sw
    from formulations import lunar_transfer as lt
    from sizing import ipopt_inprocess
    from sizing.studies.lunar import policy

    sol = bb["sol"]
    n = len(sol["phase"])
    pieces = np.ones(n, int)
    pieces[-400:] = 2
    fine = lm.resample(sol, cfg, pieces, sharpen=True)
    nlp = lc.TransferNLP(cfg, lt.mesh_of(fine))
    z = nlp.pack(fine)
    s = sw.structure(nlp.throttles(z), nlp.mesh.phase, np.repeat(bb["keep_free"], pieces), sides=False)
    lbx, ubx = nlp.bounds_fixing(z, s.coast, s.full, s.fixed_angle_points())
    limits = {"max_iter": 200, "tol": 1e-8, "constr_viol_tol": 1e-9}
    lam_x, lam_g = lc.carried_multipliers(lt.mesh_of(sol), *bb["multipliers"], pieces)
    out = {}
    for key, options, given in (
        ("point", policy.FROM_POINT, {}),
        ("carried", policy.NEXT_STRUCTURE, {"lam_x0": lam_x, "lam_g0": lam_g}),
    ):
        res = ipopt_inprocess.Solver(nlp, {**options, **limits})(
            np.clip(z, lbx, ubx), lbx, ubx, nlp.lbg, nlp.ubg, **given
        )
        out[key] = {"ok": res.ok, "iterations": res.iterations, "mf": -res.extra["f"]}
    return out


in_background("lunar-bang-bang-pass", _isp_step_on_the_first_mesh)


@pytest.mark.solver
def test_a_bang_bang_pass_puts_every_arc_on_its_bound_and_walks_to_a_changed_isp():
    """On the stored 3 kg first mesh: re-solved at its own Isp, the pass keeps the stored
    optimum's m_f/m_0 to within the first-order gain it leaves in its fixed arcs
    (``STRUCTURE_GAIN``) with every coasting and full-thrust throttle exactly on its bound;
    at Isp 1050 s the same family keeps more mass, feasible to 1e-8."""
    from sizing.studies import lunar

    got = from_background("lunar-bang-bang-pass")
    same, isp = got["same"], got["isp"]
    assert same["ok"] and isp["ok"], (same["rounds"], isp["rounds"])
    assert same["mf"] >= got["stored_mf"] - lunar.STRUCTURE_GAIN, (same["mf"], got["stored_mf"])
    for run in (same, isp):
        pi = run["pi"]
        on_bound = (pi == 0.0) | (pi == 1.0)
        assert on_bound.mean() > 0.9, on_bound.mean()
        assert run["violation"] < 1e-8
    # Isp up 5 %: the propellant of the same trajectory falls by ~1/1.05
    used, used_isp = 1 - same["mf"], 1 - isp["mf"]
    assert used_isp < used and used_isp == pytest.approx(used / 1.05, rel=0.02)


@pytest.mark.solver
def test_a_refined_mesh_starts_from_its_parents_multipliers_and_reaches_the_same_optimum_sooner():
    """The Isp 1050 s optimum's last 400 segments cut in two: from the optimum's multipliers
    carried onto the cut mesh (each piece keeps its segment's Simpson multipliers and half of
    the rest), the first structure reaches the optimum it reaches from the point alone, in
    fewer iterations."""
    split = from_background("lunar-bang-bang-pass")["split"]
    point, carried = split["point"], split["carried"]
    assert point["ok"] and carried["ok"], split
    assert carried["mf"] == pytest.approx(point["mf"], abs=1e-9)
    assert carried["iterations"] < point["iterations"], split


@pytest.mark.unit
def test_multipliers_carried_onto_a_cut_mesh_keep_costates_and_share_the_width_terms():
    """On an uncut mesh the carried multipliers are the parent's (but a midpoint's bound
    multipliers, whose point moves); cut in pieces, Simpson's rows are copied to every piece,
    the interpolation rows and the throttle bounds' are shared 1/p, and the boundary
    conditions' and the global variables' are kept."""
    from formulations import lunar_casadi as lc
    from formulations import lunar_transfer as lt

    mesh = lt.Mesh(np.array([0, 0, 1, 1, 2, 2, 2]), np.array([0.5, 0.5, 0.5, 0.5, 0.2, 0.3, 0.5]))
    n, w = mesh.n_segments, lc.N_POINT
    rng = np.random.default_rng(7)
    lam_x, lam_g = rng.normal(size=w * (2 * n + 1) + n + 4), rng.normal(size=12 * n + len(lt.BOUNDARY))
    x, g = lc.carried_multipliers(mesh, lam_x, lam_g, np.ones(n, int))
    kept = lam_x.copy()
    kept[: w * (2 * n + 1)].reshape(2 * n + 1, w)[1::2] = 0.0
    assert np.array_equal(g, lam_g) and np.array_equal(x, kept)
    pieces = np.array([1, 3, 1, 2, 1, 1, 2])
    x, g = lc.carried_multipliers(mesh, lam_x, lam_g, pieces)
    new = mesh.split(pieces)
    assert x.size == w * (2 * new.n_segments + 1) + new.n_segments + 4
    rows = g[: 12 * new.n_segments].reshape(-1, 12)
    parent = np.repeat(lam_g[: 12 * n].reshape(n, 12), pieces, axis=0)
    share = np.repeat(pieces, pieces)[:, None]
    assert np.allclose(rows[:, 6:], parent[:, 6:]) and np.allclose(rows[:, :6] * share, parent[:, :6])
    assert np.array_equal(g[12 * new.n_segments :], lam_g[12 * n :])
    a, b = w * (2 * n + 1), w * (2 * new.n_segments + 1)
    assert np.allclose(x[b : b + new.n_segments] * share[:, 0], np.repeat(lam_x[a : a + n], pieces))
    assert np.array_equal(x[-4:], lam_x[-4:])
    # every old node keeps its bound multipliers at its new place, the new points none
    nodes = 2 * np.concatenate([[0], np.cumsum(pieces)])
    pts = x[:b].reshape(-1, w)
    assert np.array_equal(pts[nodes], lam_x[:a].reshape(-1, w)[0::2])
    assert not np.delete(pts, nodes, axis=0).any()


def _heavier_walk_on_the_first_mesh() -> dict:
    """The stored 3 kg transfer's first mesh walked to 3.1 kg (a weaker full throttle: every
    thrust arc must lengthen), and the walk's optimum cut as finely as the stored refined mesh."""
    from formulations import lunar_casadi as lc
    from formulations import lunar_mesh as lm
    from formulations import lunar_transfer as lt
    from sizing import transfer_store
    from sizing.catalog import load_catalog
    from sizing.scenario import load_scenarios
    from sizing.studies import lunar
    from sizing.studies.lunar import fast as lunar_fast

    cat = load_catalog(DATA)
    (scn,) = load_scenarios(cat.root, cat, ["lunar-transfer-3kg"])
    cfg = lunar.config(scn, cat)
    stored = transfer_store.find(cat.root, cfg)
    heavier = dataclasses.replace(cfg, m0_kg=3.1)
    walked = lunar_fast.walk(cfg, heavier, stored.coarse)
    sol = walked["sol"]
    nlp = lc.TransferNLP(heavier, lt.mesh_of(sol))
    _, g = (np.asarray(v).ravel() for v in nlp.functions()(nlp.pack(sol)))
    pieces = lm.pieces_within(lt.mesh_of(stored.coarse), lt.mesh_of(stored.parent))
    onto = lm.resample(sol, heavier, pieces, sharpen=True)
    return {
        "coarse": lunar_fast.walks_coarse(cfg, heavier),
        "ok": walked["ok"],
        "stored_mf": float(stored.coarse["mr"][-1]),
        "mf": float(sol["mr"][-1]),
        "violation": float(np.max(np.maximum(nlp.lbg - g, g - nlp.ubg))),
        "pi": lt.segment_throttle(sol),
        "onto_counts": (lt.mesh_of(onto).counts.tolist(), lt.mesh_of(stored.parent).counts.tolist()),
        "impulse": (lt.segment_throttle(sol) @ lt.mesh_of(sol).ell, lt.segment_throttle(onto) @ lt.mesh_of(onto).ell),
    }


in_background("lunar-heavier-walk", _heavier_walk_on_the_first_mesh)


@pytest.mark.solver
def test_a_heavier_spacecraft_walks_on_the_first_mesh_and_lands_on_the_refined_one_bang_bang():
    """3 kg to 3.1 kg: the walk runs on the stored first mesh and converges, feasible to 1e-8,
    bang-bang and with less mass kept (the same thrust moves more mass); cut as finely as the
    stored refined mesh, it has its segment counts and keeps every segment's impulse."""
    got = from_background("lunar-heavier-walk")
    assert got["coarse"] and got["ok"]
    assert got["violation"] < 1e-8
    assert got["mf"] < got["stored_mf"]
    pi = got["pi"]
    # bang-bang: the throttles sit on a bound (the free ones about the switches within 1e-3
    # of it), and hardly any in between
    near = (pi <= 1e-3) | (pi >= 1 - 1e-3)
    assert near.mean() > 0.95, near.mean()
    assert ((pi > 0.01) & (pi < 0.99)).mean() < 0.01
    assert got["onto_counts"][0] == got["onto_counts"][1]  # as many segments as the refined mesh, phase by phase
    assert got["impulse"][1] == pytest.approx(got["impulse"][0], rel=1e-12)


def _relaid_to(r_target_m: float) -> dict:
    """The stored 3 kg first mesh with its capture phase laid anew for ``r_target_m`` by the
    capture law from the join (:func:`fast.relaid`, no solve)."""
    from sizing import transfer_store
    from sizing.catalog import load_catalog
    from sizing.scenario import load_scenarios
    from sizing.studies import lunar
    from sizing.studies.lunar import fast as lunar_fast

    cat = load_catalog(DATA)
    (scn,) = load_scenarios(cat.root, cat, ["lunar-transfer-3kg"])
    cfg = lunar.config(scn, cat)
    coarse = transfer_store.find(cat.root, cfg).coarse
    new = dataclasses.replace(cfg, r_target_m=r_target_m)
    got = lunar_fast.relaid(cfg, new, coarse)
    return {"cfg": cfg, "new": new, "coarse": coarse, "join": got["join"], "laid": got["laid"]}


@pytest.mark.unit
def test_a_new_target_radius_lays_the_capture_anew_from_the_neighbours_spiral():
    """5000 km from the stored 4000 km transfer: the neighbour is kept exactly down to the
    first node whose osculating semi-major axis is below 10,000 km; the capture law flown from
    there ends in the new Eq. (8) band on a circular orbit (Eq. 9); the re-laid guess satisfies
    the collocation defects (to what a segment's throttle held constant can leave), where the
    neighbour itself misses the new band by about 950 km."""
    from formulations import lunar_casadi as lc
    from formulations import lunar_transfer as lt
    from formulations.core import pbrfbp as P

    got = _relaid_to(5000e3)
    laid, coarse, join, new = got["laid"], got["coarse"], got["join"], got["new"]
    assert laid is not None  # the law reached the orbit in time
    first = lt.mesh_of(coarse).boundaries[-1]
    a = [
        P.lunar_elements(np.array([coarse[k][2 * i] for k in ("x", "y", "vx", "vy")]))[0] * P.DU
        for i in (join - 1, join)
    ]
    assert first < join and a[0] >= 10000e3 > a[1]
    for k in ("t", "x", "y", "vx", "vy", "mr", "th"):
        assert np.array_equal(laid[k][: 2 * join + 1], coarse[k][: 2 * join + 1]), k
    mesh = lt.mesh_of(laid)  # a valid mesh: every phase's shares sum to 1
    assert np.array_equal(mesh.counts[:2], lt.mesh_of(coarse).counts[:2])
    end = np.array([laid[k][-1] for k in ("x", "y", "vx", "vy")])
    r_m, dv_ms = P.arrival_residual(end)
    # the law stops once |a - a_t| and a e are within the band: at most e v_c off circular
    v_c = np.sqrt(P.MU / (r_m / P.DU)) * P.VU
    assert abs(r_m - 5000e3) <= new.band_m and dv_ms < 1.05 * new.band_m / (5000e3 - new.band_m) * v_c
    nlp = lc.TransferNLP(new, mesh)
    _, g = (np.asarray(v).ravel() for v in nlp.functions()(nlp.pack(laid)))
    # per re-laid segment its twelve defects (interpolation, then Simpson; x, y, vx, vy, mr, t):
    # the law's throttle held at its midpoint value over a segment leaves at most what a
    # segment of full thrust can do, and the clock (t) only the truncation error
    d = np.abs(g[: 12 * mesh.n_segments].reshape(-1, 12)[join:]).reshape(-1, 2, 6).max(axis=1)
    dt = np.diff(laid["t"][::2])[join:]
    assert np.all(d[:, 2:4].max(axis=1) <= new.a_max * dt)
    assert np.all(d[:, 0:2].max(axis=1) <= new.a_max * dt**2)
    assert np.all(d[:, 4] <= new.mdot * dt)
    assert d[:, 5].max() < 1e-5
    old_end = np.array([coarse[k][-1] for k in ("x", "y", "vx", "vy")])
    assert abs(P.arrival_residual(old_end)[0] - 5000e3) > 900e3


def _radius_relay() -> dict:
    """The stored 3 kg first mesh re-laid for 5000 km and solved (:func:`fast.relay`)."""
    from formulations import lunar_casadi as lc
    from formulations import lunar_transfer as lt
    from sizing.studies.lunar import fast as lunar_fast

    got = _relaid_to(5000e3)
    out = lunar_fast.relay(got["cfg"], got["new"], got["coarse"], guard_s=600.0)
    sol = out["sol"]
    nlp = lc.TransferNLP(got["new"], lt.mesh_of(sol))
    _, g = (np.asarray(v).ravel() for v in nlp.functions()(nlp.pack(sol)))
    return {
        "ok": out["ok"],
        "join": out["join"],
        "laid_mf": float(got["laid"]["mr"][-1]),
        "stored_mf": float(got["coarse"]["mr"][-1]),
        "mf": float(sol["mr"][-1]),
        "violation": float(np.max(np.maximum(nlp.lbg - g, g - nlp.ubg))),
        "pi": lt.segment_throttle(sol),
        "rounds": out["steps"][0]["rounds"],
    }


in_background("lunar-radius-relay", _radius_relay, late=True)


@pytest.mark.solver
def test_a_re_laid_capture_solves_to_a_bang_bang_optimum_at_the_new_radius(background):
    """The re-laid 5000 km guess, solved with every throttle free and then bang-bang on its
    mesh: feasible to 1e-8, far above the capture law's mass (a fuel-optimal spiral thrusts
    only where it pays) and above the 4000 km neighbour's (a higher orbit needs less of the
    spiral), with its throttles on their bounds (40 s of solves: the background's, read with
    the last tests)."""
    got = background("lunar-radius-relay")
    assert got["ok"], got["rounds"]
    assert got["violation"] < 1e-8
    assert got["mf"] > got["laid_mf"] + 0.01
    assert got["mf"] > got["stored_mf"]
    pi = got["pi"]
    assert ((pi <= 1e-3) | (pi >= 1 - 1e-3)).mean() > 0.95
    assert got["rounds"][0]["free"] == len(pi) and got["rounds"][0]["iterations"] > 0


@pytest.mark.unit
def test_a_transfer_continued_on_its_neighbours_first_mesh_keeps_that_mesh_for_its_successors():
    """What a stored transfer keeps as its first mesh: a stored one its own; a continuation
    whose walk (or re-laid capture) ran on the neighbour's first mesh, the walk's optimum
    there (a first mesh of its own problem, from which the next edit walks cheaply); one
    walked on the neighbour's refined mesh, none; from the guess, the refinement's."""
    from sizing.studies.lunar import study

    own = {"solution": "stored first mesh", "multipliers": None}
    begun = {"stored_coarse": own}
    assert study._first_mesh(begun, {}, stored=True, near=False) is own
    walked = {"walked_on": "first, capture re-laid", "walked": "walk optimum"}
    assert study._first_mesh({"stored_coarse": None}, walked, stored=False, near=True)["solution"] == "walk optimum"
    assert study._first_mesh({"stored_coarse": None}, {"walked_on": "parent"}, stored=False, near=True) is None
    assert study._first_mesh({"stored_coarse": None}, {"coarse": own}, stored=False, near=False) is own
