"""Margins by the standard and sizing to a probability (sizing.studies.robust): the closed
forms of the load, the analytic quantile of a normal Isp, the zero-spread case and an
impossible target."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from formulations.core.constants import G0

ROBUST = """description = "test: constant thrust without eclipses, sized to a probability"
kind = "sizing"
in_default_report = false

[orbit]
altitude_km = 500
eclipse = "beta"
beta_deg = 90
target_radius_km = 9000

[vehicle]
components = "cat-3u"
thruster = "CAT"
propellant = "I2"
storage = "18650 Li-ion"
form_factor = "6U"

[objective]
kind = "min_time"
probability = {p}
uncertainty = "t-spread"
samples = {n}
seed = 5
confidence = 0.5
fresh_samples = 20

[choices]
form_factors = ["6U"]
storages = ["18650 Li-ion"]
propellants = ["I2"]
strategies = ["constant"]
n_storage_max = 2

[radiation]
enabled = false
"""

SPREAD = """description = "test: {what}"
base = "t-robust"

[uncertainty]
samples = 10
seed = 5
sampling = "latin"

[[input]]
{input}
"""

ISP = """file = "thruster_propellants.csv"
row = ["CAT", "I2"]
column = "isp_s"
distribution = "normal"
sd = {sd}"""

BUS = """key = "power.bus_W"
distribution = "triangular"
low = 2.9
high = 3.6"""


def _robust(data, p: float, n: int, spread: str, what: str):
    """The test scenario sized to probability ``p`` on ``n`` samples of ``spread``, solved."""
    from sizing import studies
    from sizing.catalog import load_catalog
    from sizing.scenario import load_scenarios

    (data / "scenarios" / "t-robust.toml").write_text(ROBUST.format(p=p, n=n))
    (data / "uncertainty" / "t-spread.toml").write_text(SPREAD.format(what=what, input=spread))
    cat = load_catalog(data)
    (scn,) = load_scenarios(data, cat, ["t-robust"])
    return scn, cat, studies.run(scn, cat)


@pytest.mark.unit
def test_margined_load_and_required_load_are_inverse():
    """The load a margined delta-V needs, flown over exactly that delta-V, is the least load
    that flight requires; with no margins it is the rocket equation."""
    from formulations.core.propulsion import margined_dv, margined_load, required_load

    dry, c, dv = 4.2, G0 * 1010.0, 3100.0
    for residual in (0.0, 0.02, 0.1):
        dv_m = float(margined_dv(dv, 0.10, 0.0, 0.03))
        load = float(margined_load(dry, dv_m, c, residual))
        burned = (dry + load) * (1 - math.exp(-dv_m / c))
        assert load - burned == pytest.approx(residual * burned, rel=1e-12)  # the residual rides along
        assert float(required_load(dry, burned / (dry + load), residual)) == pytest.approx(load, rel=1e-12)
    assert float(margined_load(dry, dv, c)) == pytest.approx(dry * math.expm1(dv / c), rel=1e-15)
    assert float(margined_dv(100.0, 0.05, 10.0)) == 110.0 and float(margined_dv(1000.0, 0.05, 10.0)) == 1050.0
    assert math.isinf(float(required_load(dry, 0.99, 0.02)))


@pytest.mark.solver
def test_a_sizing_carries_the_standards_margins_as_budget_lines(catalog):
    """A constant-thrust vehicle sized on its need, with the default margins, loads the need
    of 1.1 x its delta-V plus 2 % residuals, its flight burns the unmargined need, and the
    budget's lines add up; margins off, it carries what it burns."""
    from formulations.core.propulsion import margined_load
    from sizing.scenario import load_scenarios
    from sizing.studies import escape
    from sizing.vehicle import assemble, propellant_margins
    from tests.conftest import DATA

    (paper,) = load_scenarios(DATA, catalog, ["escape-spiral-20w"])
    scn = dataclasses.replace(paper, vehicle=dataclasses.replace(paper.vehicle, m0_kg=0.0))  # sized on its need
    on = dataclasses.replace(scn, margins=dataclasses.replace(scn.margins, enabled=True))
    off, res = escape.solve(scn, catalog), escape.solve(on, catalog)
    veh = assemble(on, catalog)
    mg = propellant_margins(on, catalog)
    assert (mg.dv_fraction, mg.residual) == (0.10, 0.02)
    c = escape.useful_exhaust_velocity(on, veh)
    dv = res.summary["dv_kms"] * 1e3
    loaded = res.summary["propellant_loaded_kg"]
    assert loaded == pytest.approx(float(margined_load(veh.dry_mass_kg, 1.1 * dv, c, 0.02)), rel=1e-12)
    b = res.sections["propellant_budget"]
    assert b["need_kg"] + b["margin_kg"] + b["residual_kg"] == pytest.approx(b["loaded_kg"], rel=1e-12)
    assert b["residual_kg"] == pytest.approx(0.02 / 1.02 * loaded, rel=1e-12) and b["margin_kg"] > 0
    assert res.summary["propellant_kg"] == pytest.approx(res.summary["m0_kg"] * (1 - math.exp(-dv / c)), rel=1e-9)
    assert res.sections["budgets"]["mass_kg"]["used"] == pytest.approx(veh.dry_mass_kg + loaded, rel=1e-12)
    # the paper reproduction, margins off, carries exactly what it burns
    assert off.summary["propellant_loaded_kg"] == pytest.approx(off.summary["propellant_kg"], rel=1e-9)


@pytest.mark.solver
def test_the_load_at_a_probability_is_the_normal_quantile(data_copy):
    """With a normal Isp and constant thrust the propellant is a function of the Isp alone,
    so the load at probability p is the rocket equation at the Isp quantile of 1 - p: the
    search lands on it to 1e-3 (a Latin hypercube of 500 samples puts a draw within 0.001
    of the quantile: 6.9e-4 of the load), and the chosen design is the nominal one with more
    propellant."""
    from scipy.stats import norm

    from formulations.core.propulsion import required_load
    from formulations.core.spiral import spiral_dv

    scn, cat, res = _robust(data_copy, 0.9, 500, ISP.format(sd=100.0), "a normal Isp")
    assert res.status == "optimal", res.message
    rb = res.sections["robust"]
    assert rb["required_count"] == 450 and rb["rounds"][rb["chosen_round"] - 1]["feasible"] >= 450
    first = rb["rounds"][0]
    dry = first["dry_mass_kg"]
    isp = cat.performance("CAT", "I2").isp_s + 100.0 * norm.ppf(0.1)
    f = 1 - math.exp(-float(spiral_dv(scn.orbit.r0_m, scn.orbit.target_m)) / (G0 * isp))
    analytic = float(required_load(dry, f, 0.02))
    assert res.summary["propellant_loaded_kg"] == pytest.approx(analytic, rel=1e-3)
    assert res.summary["propellant_loaded_kg"] > first["propellant_loaded_kg"]  # more than the standard's
    assert res.summary["extra_dv_margin_pct"] > 0
    assert {k: res.sections["design"][k] for k in ("form_factor", "n_storage_units", "propellant")} == {
        k: first[k] for k in ("form_factor", "n_storage_units", "propellant")
    }
    assert rb["fresh"]["n"] == 20 and rb["fresh"]["seed"] == 6
    # the curve the report draws reaches the target at the chosen load
    curve = rb["curve"]
    at = np.searchsorted(curve["load_kg"], res.summary["propellant_loaded_kg"] * (1 + 1e-9), side="right") - 1
    assert curve["probability"][at] >= 0.9


@pytest.mark.solver
def test_no_spread_gives_the_deterministic_design_exactly(data_copy, catalog):
    """With a spread of zero every sample is the nominal: the standard's margins already
    carry it, and the answer is the deterministic design, load and all."""
    from sizing import studies

    scn, cat, res = _robust(data_copy, 0.9, 10, ISP.format(sd=0.0), "no spread")
    nominal = studies.run(dataclasses.replace(scn, objective=dataclasses.replace(scn.objective, probability=0.0)), cat)
    assert res.status == nominal.status == "optimal"
    assert res.sections["design"] == nominal.sections["design"]
    assert res.summary["propellant_loaded_kg"] == nominal.summary["propellant_loaded_kg"]
    assert res.summary["escape_days"] == nominal.summary["escape_days"]
    assert res.summary["extra_dv_margin_pct"] == 0.0 and res.summary["probability"] == 1.0
    assert len(res.sections["robust"]["rounds"]) == 1


@pytest.mark.solver
def test_an_impossible_target_names_the_sample_constraint_that_binds(data_copy):
    """Every sample must fly (P = 1), but a bus load drawn above its nominal breaks the energy
    balance of the first orbit at the design's power whatever the propellant: an infeasible
    answer that names that constraint, how many samples break it, and the best probability."""
    scn, cat, res = _robust(data_copy, 1.0, 20, BUS, "a bus load above nominal")
    assert res.status == "infeasible"
    (b,) = res.binding
    assert b.constraint.startswith("samples flying feasibly (of 20") and b.used == 20 and b.limit < 20
    assert "energy balance (Eq. 8)" in b.where and "whatever the propellant load" in b.where
    assert "energy balance (Eq. 8)" in res.message
