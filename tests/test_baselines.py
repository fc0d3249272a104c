"""Baseline reconciliation: one record per id, and every `explained` deviation's own
calculation asserted here, independently of the note text."""

from __future__ import annotations

import json

import numpy as np
import pytest

from formulations.core import constants as K
from formulations.core.maneuvers import stage_payload, stage_payload_exact
from formulations.core.propulsion import thruster_efficiency
from formulations.core.spiral import spiral
from sizing.baselines import deviation, parse_paper


@pytest.fixture(scope="module")
def records(baseline_records):
    return baseline_records


@pytest.mark.solver
def test_one_record_per_id(records, catalog):
    assert list(records) == list(catalog.baselines)
    assert {r.status for r in records.values()} <= {"reproduced", "explained", "open"}
    # no check failed (one reading a study it does not declare would: UndeclaredStudy)
    assert [r.id for r in records.values() if r.note.startswith("check failed")] == []


@pytest.mark.unit
def test_a_check_names_the_studies_it_reads_and_reading_solves_nothing(catalog):
    """Every study a check declares is a shipped scenario; the context only reads results:
    a missing one is `not evaluated`, one the running check did not declare is refused."""
    from sizing import baselines
    from sizing.results import StudyResult
    from sizing.scenario import load_scenarios

    needed = baselines.needed_studies()
    assert "escape-perigee-28cells" in needed and "lps-constellation" in needed
    assert {s.name for s in load_scenarios(catalog.root, catalog, list(needed))} == set(needed)
    ctx = baselines.Context(
        catalog, results={"escape-spiral-10w": StudyResult("escape-spiral-10w", "escape", "optimal")}
    )
    ctx.reading = ("escape-spiral-10w", "escape-perigee-28cells")
    assert ctx.study("escape-spiral-10w").status == "optimal"
    with pytest.raises(baselines.NotEvaluated):
        ctx.study("escape-perigee-28cells")
    with pytest.raises(baselines.UndeclaredStudy):
        ctx.study("escape-battery-25wh")
    rec = baselines.reconcile_one(catalog.baselines["esc.perigee28_days"], baselines.Context(catalog))
    assert rec.status == "not evaluated" and "escape-perigee-28cells" in rec.note


@pytest.mark.unit
def test_status_rules():
    assert parse_paper("4-5") == (4.0, 5.0) and parse_paper("60:24/4/1") == "60:24/4/1"
    assert deviation((4.0, 5.0), 4.4) == 0.0
    assert deviation((4.0, 5.0), 5.5) == pytest.approx(0.1)
    assert deviation(100.0, 102.0) == pytest.approx(0.02)


@pytest.mark.parametrize(
    "bid",
    [
        "esc.dv_spiral_500km",
        "esc.t3_prop",
        "esc.beta_eclipse_threshold_500km",
        "lun.t2_ecra_eff",
        "lun.t2_rft_eff",
        "lun.t2_tile_eff",
        "lun.ecr_field",
        "lun.tu_days",
        "lun.pbrfbp_ws",
        "lun.pbrfbp_mu",
        "con.link_max_distance",
        "con.link_max_radius",
        "con.v0",
        "con.plane_change_factor",
        "con.plane_change_dv",
        "con.sk_dv_per_year",
        "con.t4_dry_mass",
        "con.t4_known_cost",
    ],
)
@pytest.mark.solver
def test_closed_forms_reproduce(records, bid):
    r = records[bid]
    assert r.status == "reproduced", r
    assert abs(r.rel_dev) <= 0.02


@pytest.mark.solver
def test_inputs_match_what_the_model_uses(records):
    for bid, r in records.items():
        if r.status == "reproduced" and r.model is not None and isinstance(r.rel_dev, float):
            assert abs(r.rel_dev) <= 0.10, bid


@pytest.mark.solver
def test_table3_times_explained_by_mass_flow(records, catalog):
    """Escape time of a constant-power burn is m_prop / (delta p) whatever the trajectory."""
    perf = catalog.performance("CAT", "I2")
    for p, paper_days in ((10, 269), (20, 134), (25, 108)):
        sp = spiral(K.R_EARTH + 500e3, K.R_SOI, 5.0, perf.delta_kg_per_J, p, perf.isp_s)
        assert sp.t_f == pytest.approx(sp.propellant / (perf.delta_kg_per_J * p), rel=1e-12)
        # With the stated delta the paper's days need less propellant than its own 2.5 kg.
        m_needed = paper_days * K.DAY * p * perf.delta_kg_per_J
        assert m_needed < 2.5 < sp.propellant * 1.01
        r = records[f"esc.t3_{p}w_days"]
        assert r.status == "explained" and r.model == pytest.approx(sp.t_f / K.DAY, rel=1e-5)
        assert 0.07 < r.rel_dev < 0.10


@pytest.mark.solver
def test_table3_orbits_track_the_time_deviation(records):
    for p, days, orbits in ((10, 269, 1322), (20, 134, 681), (25, 108, 545)):
        r = records[f"esc.t3_{p}w_orbits"]
        t = records[f"esc.t3_{p}w_days"]
        per_day_model = r.model / t.model
        assert per_day_model == pytest.approx(orbits / days, rel=0.03)
        assert r.status == "explained"


@pytest.mark.solver
def test_pointing_error_explanation(records):
    for err, paper in ((1, 0.02), (10, 1.5), (20, 6.4)):
        fixed_mass = (1 / np.cos(np.radians(err)) - 1) * 100
        digits = len(str(paper).replace(".", "").lstrip("0"))
        assert float(f"{fixed_mass:.{digits}g}") == paper
        r = records[f"esc.attitude_err_{err}deg"]
        assert r.status == "explained" and 0 < r.model < fixed_mass


@pytest.mark.solver
def test_table1_totals_explanation(records, catalog):
    rows = catalog.vehicle("cat-3u")
    mass = sum(c.mass_kg for c in rows)
    vol = sum(c.volume_U for c in rows)
    assert mass == pytest.approx(3.42) and vol == pytest.approx(1.99)
    iris = next(c for c in rows if c.name.startswith("Iris"))
    assert mass - iris.mass_kg == pytest.approx(3.03, abs=0.015)
    assert vol - iris.volume_U - 0.10 == pytest.approx(1.49)
    assert records["veh.t1_total_mass"].status == "explained"
    # Neither total gives the printed allowances.
    for total in (mass, 3.03):
        assert abs(7 - total - 3.68) > 0.05
    for total in (vol, 1.49):
        assert abs(3.28 - total - 1.48) > 0.05


@pytest.mark.solver
def test_ifm_row_inconsistent(records, catalog):
    t = catalog.thrusters["IFM 350 Nano"]
    eta_mdot = thruster_efficiency(t.thrust_nom_N, t.mdot_nom_kg_s, t.power_nom_W) * 100
    eta_isp = t.thrust_nom_N * K.G0 * t.isp_s / (2 * t.power_nom_W) * 100
    assert t.thrust_nom_N / t.mdot_nom_kg_s > 1.1 * K.G0 * t.isp_s
    assert eta_isp < 16.4 < eta_mdot
    assert records["lun.t2_ifm_eff"].status == "explained"


@pytest.mark.solver
def test_launch_mass_between_two_readings_of_eq12(records):
    printed = stage_payload(160, 1200, 300, 0.2, 9.8)
    exact = stage_payload_exact(160, 1200, 300, 0.2, 9.8)
    assert printed == pytest.approx(85.1, abs=0.1)
    assert exact < 76 < printed and (76 - exact) / 76 < 0.025
    assert records["con.mass_per_launch"].status == "explained"


@pytest.mark.slow
def test_cli_baselines_json(cli, records, baseline_context, monkeypatch):
    """The command's records and JSON, from a fresh context on the session's results and
    the checks' memo (each shipped scenario is solved, and each dose variant
    computed, once per session; computing them is what the other tests check)."""
    from sizing import baselines

    real = baselines.Context
    monkeypatch.setattr(baselines, "solve_needed", lambda catalog, **kw: baseline_context.results)
    monkeypatch.setattr(
        baselines, "Context", lambda catalog, **kw: real(catalog, **{**kw, "memo": baseline_context.memo})
    )
    code, out, _ = cli("baselines", "--format", "json")
    docs = json.loads(out)
    assert code == 0 and len(docs) == len(records)
    assert set(docs[0]) == {"id", "paper", "model", "unit", "rel_dev", "status", "note"}
    assert {d["id"]: d["status"] for d in docs} == {k: r.status for k, r in records.items()}
