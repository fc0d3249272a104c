"""Earth-escape studies (seed 000): the perigee NLP against an independent feasible
policy and its own constraints, battery-limited constant thrust, and the Cartesian
re-propagation."""

from __future__ import annotations

import numpy as np
import pytest

from formulations.core import constants as K
from formulations.core.orbits import apogee_after_burn, period
from formulations.core.perigee import simulate_greedy
from formulations.core.propagate import spiral_cartesian
from formulations.core.spiral import spiral
from sizing import studies
from sizing.baseline_checks.escape import perigee_dv_bound
from sizing.scenario import load_scenarios
from sizing.studies import escape
from tests.conftest import DATA, solved


def run(catalog, name, validate: bool = True, **overrides):
    """A shipped scenario solved (once per session), or re-solved with section overrides
    (``validate=False``: without the re-propagation check, for a test that asserts none of it)."""
    if not overrides:
        return solved(catalog, name)
    import dataclasses

    (scn,) = load_scenarios(DATA, catalog, [name])
    for sec, vals in overrides.items():
        scn = dataclasses.replace(scn, **{sec: dataclasses.replace(getattr(scn, sec), **vals)})
    return scn, studies.run(scn, catalog, **({} if validate else {"validate": False}))


@pytest.fixture(scope="module")
def p28(catalog):
    return run(catalog, "escape-perigee-28cells")


@pytest.mark.solver
class TestPerigee28:
    def test_beats_the_forward_policy(self, p28):
        _, res = p28
        sol = res.artifacts["perigee"]
        assert res.summary["escape_days"] < sol.greedy["T"] / K.DAY
        # Both reach the target apogee.
        assert sol.solution["r_a"][-1] >= K.R_SOI * (1 - 1e-7)
        assert sol.greedy["r_a"][-1] >= K.R_SOI * (1 - 1e-9)

    def test_constraints_hold_when_rechecked_with_plain_functions(self, p28):
        scn, res = p28
        prob = res.artifacts["problem"]
        s = res.artifacts["perigee"].solution
        m_prev = np.concatenate([[prob.m0], s["m"][:-1]])
        assert np.allclose(m_prev - s["m"], prob.delta * s["p"] * s["tau"], rtol=1e-7, atol=1e-10)
        assert np.allclose(apogee_after_burn(prob.r_p, s["v_p"]), s["r_a"], rtol=1e-6)
        assert np.allclose(period(0.5 * (prob.r_p + s["r_a"])), s["P"], rtol=1e-7)
        # Eclipses recomputed from the final trajectory match the ones the NLP used (fixed point).
        te = escape.ellipse_eclipse(scn)(np.full(len(s["r_a"]), prob.r_p), s["r_a"], s["t"])
        assert np.max(np.abs(te - s["t_e"])) < 5.0
        balance = prob.p_solar * (s["P"] - te) - s["p"] * s["tau"] - prob.p_bus * s["P"]
        assert balance.min() > -1e-3 * prob.p_solar * s["P"].min()
        cap = prob.storage.capacity(np.arange(1, len(s["tau"]) + 1))
        assert np.all((s["p"] + prob.p_bus) * s["tau"] <= cap * (1 + 1e-7))
        assert np.all((s["p"] >= prob.p_min - 1e-6) & (s["p"] <= prob.p_max + 1e-6))

    def test_propellant_meets_the_two_body_bound(self, p28):
        _, res = p28
        s = res.summary
        bound = s["m0_kg"] * (1 - np.exp(-perigee_dv_bound() / (K.G0 * 1010)))
        assert s["propellant_kg"] == pytest.approx(bound, rel=1e-6)  # idealized burns attain it
        assert 1.35 < bound  # the paper's propellant is below the bound

    def test_number_of_burns_is_the_smallest_feasible(self, p28):
        _, res = p28
        probes = res.sections["solver"]["probes"]
        reach = [p for p in probes if p["kind"] == "max_reach" and p["n"] == res.summary["orbits"]]
        assert reach and reach[-1]["burns_spare"] < 1.5
        assert res.summary["orbits"] <= res.summary["greedy_orbits"]

    def test_more_burns_take_longer(self, p28, catalog):
        """Solve with one more burn than the optimum: the escape time grows."""
        import pyomo.environ as pyo

        from formulations import orbit_raising as OR
        from sizing.studies.perigee import _fixed_point, _set_objective

        scn, res = p28
        prob = res.artifacts["problem"]
        n = res.summary["orbits"]
        sim = simulate_greedy(prob, escape.ellipse_eclipse(scn))
        cfg = OR.PerigeeBlockConfig(prob, n + 1, tuple(np.resize(sim["t_e"], n + 1)))
        m = pyo.ConcreteModel()
        m.b = pyo.Block()
        OR.build(m.b, cfg)
        OR.initialize(m.b, cfg, sim)
        _set_objective(m, m.b, "min_time")
        r = _fixed_point(m, m.b, prob, escape.ellipse_eclipse(scn), [], None, 3000, 1e-8, "t")
        assert r.ok
        assert pyo.value(m.b.T_escape) / K.DAY > res.summary["escape_days"]

    def test_burn_split_is_degenerate_where_only_eq8_binds(self, p28):
        """The paper's 50 W: on orbits with a slack pulse limit, (50 W, p tau / 50) gives the
        same mass, perigee speed and apogee, hence the same escape time."""
        _, res = p28
        prob = res.artifacts["problem"]
        s = res.artifacts["perigee"].solution
        cap = prob.storage.capacity(np.arange(1, len(s["tau"]) + 1))
        energy = s["p"] * s["tau"]
        tau50 = energy / 50.0
        ok = (50.0 + prob.p_bus) * tau50 <= cap
        assert ok.sum() > len(ok) / 4  # many orbits admit the 50 W split
        assert np.allclose(prob.delta * 50.0 * tau50[ok], prob.delta * energy[ok])

    def test_schedule_document(self, p28):
        _, res = p28
        doc = res.to_json()
        sched = doc["schedule"]
        n = doc["summary"]["orbits"]
        assert len(sched["orbit"]) == n + 1 and sched["duration_s"][0] == 0 and sched["power_W"][0] == 0
        assert sched["r_a_m"][-1] >= K.R_SOI * (1 - 1e-7)
        assert doc["solver"]["ipopt_iterations"] > 0

    def test_finite_burn_validation(self, p28):
        _, res = p28
        v = res.sections["validation"]
        # Finite burns lose part of the Oberth gain: the scheduled burns fall short, and
        # the extra burns cost propellant and time; the losses are bounded.
        assert v["apogee_after_schedule_km"] < K.R_SOI / 1e3
        assert 0 < v["propellant_rel_diff"] < 0.10 and 0 < v["time_rel_diff"] < 0.25

    def test_volume_budget_binds(self, p28):
        _, res = p28
        assert res.status == "infeasible"
        (b,) = [b for b in res.binding if b.constraint.startswith("volume")]
        assert b.used == pytest.approx(1.99 + 28 * 0.04 + res.summary["propellant_kg"] / 4930 / 1e-3)
        assert b.limit == 3.28


@pytest.mark.unit
class TestBatteryLimited:
    def test_85wh_is_limited_by_energy_balance_throughout(self, catalog):
        _, res = run(catalog, "escape-battery-85wh")
        lim = res.summary["orbits_limited_by"]
        assert (
            lim["battery depth of discharge (Eq. 10)"] == 0 and lim["energy balance (Eq. 8)"] == res.summary["orbits"]
        )
        assert res.summary["escape_years"] == pytest.approx(0.45, rel=0.03)

    def test_25wh_becomes_battery_limited_late(self, catalog):
        _, res = run(catalog, "escape-battery-25wh")
        assert 0.25 < res.summary["battery_limited_from_years"] < 0.35  # paper: after 0.3 years
        p = np.asarray(res.schedule["power_W"][1:])
        assert p[0] == pytest.approx(30 * (1 - np.arcsin(K.R_EARTH / (K.R_EARTH + 500e3)) / np.pi) - 3, rel=1e-3)

    def test_more_battery_is_faster(self, catalog):
        _, a = run(catalog, "escape-battery-25wh")
        _, b = run(catalog, "escape-battery-85wh")
        assert b.summary["escape_days"] < a.summary["escape_days"]

    def test_with_fade_the_25wh_battery_cannot_escape(self, catalog):
        _, res = run(catalog, "escape-battery-25wh", vehicle={"battery_fade": True})
        assert res.status == "infeasible" and "Eq. 10" in res.message and "below the thruster minimum" in res.message


@pytest.mark.unit
class TestSpiralValidation:
    def test_spiral_agrees_within_3_percent_at_10w(self, catalog):
        _, res = run(catalog, "escape-spiral-10w")
        assert abs(res.sections["validation"]["time_rel_diff"]) < 0.03

    @pytest.mark.parametrize("p", [10, 25])
    def test_orbit_averaged_model_holds_while_thrust_is_small_against_gravity(self, p):
        r0 = K.R_EARTH + 500e3
        near = spiral_cartesian(r0, 100e6, 5.0, 1e-8, p, 1010).t_f / spiral(r0, 100e6, 5.0, 1e-8, p, 1010).t_f
        assert abs(near - 1) < 1e-3
        # At the SOI the thrust acceleration rivals gravity; the quasi-circular Eq. 1 then
        # underestimates the time, more so at higher power: 25 W misses the 3 % bar (4.1 %).
        full = spiral_cartesian(r0, K.R_SOI, 5.0, 1e-8, p, 1010).t_f / spiral(r0, K.R_SOI, 5.0, 1e-8, p, 1010).t_f
        a_thrust = 1e-8 * p * K.G0 * 1010 / 2.5
        g_soi = K.MU_EARTH / K.R_SOI**2
        assert full - 1 > 0 and (full - 1 > 0.03) == (a_thrust / g_soi > 2.0)


@pytest.mark.solver
class TestObjectives:
    def test_min_dose_lowers_the_surrogate_dose_of_the_min_time_schedule(self, catalog, p28):
        _, md = run(catalog, "escape-perigee-min-dose")
        _, mt = p28
        scn, _ = run(catalog, "escape-perigee-min-dose")
        sur = escape.dose_surrogate(scn, K.R_EARTH + 500e3, K.R_SOI)
        d_md = np.sum(sur(md.artifacts["perigee"].solution["r_a"]))
        d_mt = np.sum(sur(mt.artifacts["perigee"].solution["r_a"]))
        assert d_md <= d_mt * (1 + 1e-6)
        assert md.summary["escape_days"] >= mt.summary["escape_days"] - 1e-6
        assert md.summary["objective_unit"] == "krad" and md.summary["objective_value"] == md.summary["dose_krad"]

    def test_min_cells_is_the_smallest_count_meeting_the_bound(self, catalog):
        scn, res = run(catalog, "escape-perigee-min-cells")
        n = res.summary["n_storage_units"]
        assert res.summary["objective_value"] == n and res.summary["escape_days"] <= 250
        assert n - 1 in res.sections["solver"]["storage_counts_tried"]
        _, fewer = run(
            catalog,
            "escape-perigee-min-cells",
            validate=False,
            vehicle={"n_storage_units": n - 1},
            objective={"kind": "min_time"},
        )
        assert fewer.summary["escape_days"] > 250
        # the interpolated steps find it in fewer solves than bisection's 6 (28, 13, 20, 16, 14, 15)
        assert len(res.sections["solver"]["storage_counts_tried"]) <= 4


@pytest.mark.unit
def test_the_count_search_interpolates_the_escape_time_in_one_over_n():
    """Where the escape time is a + b/n, the interpolated count is the answer at once; with
    no escape time at the failing end (a count not solved, or an error) there is none and
    the search bisects."""
    from sizing.results import StudyResult
    from sizing.studies.escape import _next_count

    def at(n):
        return StudyResult("s", "escape", "optimal", {"escape_days": 90 + 2440 / n})

    assert _next_count(13, 28, at, 250.0) == 16  # 2440 / 160 = 15.25 cells
    assert _next_count(15, 28, at, 250.0) == 16
    assert _next_count(-1, 28, at, 250.0) is None
    assert _next_count(13, 28, lambda n: StudyResult("s", "escape", "error") if n == 13 else at(n), 250.0) is None
    # clamped inside the bracket: never the meeting end again
    assert _next_count(15, 16, at, 250.0) == 15


@pytest.mark.solver
def test_a_spiral_beyond_the_horizon_is_infeasible_at_once(catalog):
    """At 1 mW the CAT spiral would take thousands of years and millions of orbits: an
    answer (infeasible, with the time), reached without flying them."""
    _, res = run(catalog, "escape-spiral-10w", strategy={"power_W": 0.001})
    assert res.status == "infeasible" and "schedule" not in res.sections
    assert "beyond the horizon of 3650 days (strategy.horizon_days)" in res.message
    days = float(res.message.split("escape takes ")[1].split(" days")[0])
    # the closed form: propellant / mass flow, 10 000 times the shipped 10 W spiral's time
    _, ten = run(catalog, "escape-spiral-10w")
    assert days == pytest.approx(ten.summary["escape_days"] * 1e4, rel=1e-3)
