"""Growth allowances by maturity: budgets on maximum expected values."""

from __future__ import annotations

import csv
import dataclasses

import pytest

from tests.conftest import DATA

# Three lines of different maturities, with the per cents of data/growth_allowances.csv
# (ESA SRE-PA/2011.097: 5 % off-the-shelf, 10 % modified, 20 % new design).
LINES = (("Bus", "off-the-shelf", 2.0), ("Radio", "modified", 0.6), ("Thruster head", "new-design", 0.4))
CBE = 2.0 + 0.6 + 0.4
MEV = 2.0 * 1.05 + 0.6 * 1.10 + 0.4 * 1.20  # 3.24 kg: 0.24 kg of allowance


def _three_line_catalog(data_copy, mass_limit_kg: float = 12.0):
    """The shipped catalog plus vehicle ``t3`` (the three lines) and form factor ``T``."""
    from sizing.catalog import load_catalog

    with (data_copy / "components.csv").open("a", newline="") as fh:
        w = csv.writer(fh)
        for name, maturity, kg in LINES:
            w.writerow(["t3", name, "bus", "fixed", kg, 0.5, "", "", "", maturity, "test row"])
    with (data_copy / "form_factors.csv").open("a", newline="") as fh:
        csv.writer(fh).writerow(["T", 10.0, mass_limit_kg, mass_limit_kg, "test row"])
    return load_catalog(data_copy)


def _t3_spiral(cat, growth: bool):
    """The 10 W spiral flown by vehicle t3, wet mass = dry mass x the rocket-equation ratio."""
    from sizing.scenario import load_scenarios

    (scn,) = load_scenarios(DATA, cat, ["escape-spiral-10w"])
    return dataclasses.replace(
        scn,
        vehicle=dataclasses.replace(
            scn.vehicle,
            components="t3",
            form_factor="T",
            mass_limit="standard",
            m0_kg=0.0,
            n_storage_units=0,
            use_growth_allowance=growth,
        ),
        orbit=dataclasses.replace(scn.orbit, eclipse="beta", beta_deg=90.0),  # no eclipse: only mass can bind
        radiation=dataclasses.replace(scn.radiation, enabled=False),
    )


@pytest.mark.unit
def test_a_three_line_budget_carries_each_lines_allowance(data_copy):
    from sizing.vehicle import assemble

    cat = _three_line_catalog(data_copy)
    veh = assemble(_t3_spiral(cat, growth=True), cat)
    lines = {ln["line"]: ln for ln in veh.mass_lines(m_prop=0.5)}
    assert [lines[n]["allowance_pct"] for n, _, _ in LINES] == [5.0, 10.0, 20.0]
    assert [lines[n]["allowance_kg"] for n, _, _ in LINES] == pytest.approx([0.10, 0.06, 0.08])
    assert [lines[n]["mev_kg"] for n, _, _ in LINES] == pytest.approx([2.10, 0.66, 0.48])
    prop = lines["propellant (I2)"]  # the propellant is the mission model's, with no allowance
    assert (prop["allowance_kg"], prop["mev_kg"]) == (0.0, 0.5)
    assert veh.base_mass_kg == pytest.approx(MEV) and veh.base_mass_cbe_kg == pytest.approx(CBE)
    assert veh.bus_power_W == pytest.approx(3.0 * 1.05)  # the bus load, off-the-shelf: 5 %
    off = assemble(_t3_spiral(cat, growth=False), cat)
    assert off.base_mass_kg == pytest.approx(CBE) and off.bus_power_W == 3.0


@pytest.mark.solver
def test_a_design_that_fits_only_without_its_allowance_is_infeasible_by_the_amount(data_copy):
    """Sized on CBEs the wet mass is 3.00 kg x R (R the rocket-equation ratio of the spiral);
    on MEVs 3.24 kg x R. With the limit half-way, the CBE design fits and the MEV design is
    infeasible, the mass binding by MEV x R - limit."""
    import shutil

    from sizing.studies import escape as E

    tight = data_copy.parent / "tight"
    shutil.copytree(DATA, tight)
    cat = _three_line_catalog(data_copy)
    # the budgets are the point here, not the re-propagation check of each spiral
    ratio = E.solve(_t3_spiral(cat, growth=False), cat, validate=False).summary["m0_kg"] / CBE
    limit = round(0.5 * (CBE + MEV) * ratio, 6)
    cat = _three_line_catalog(tight, mass_limit_kg=limit)
    fits = E.solve(_t3_spiral(cat, growth=False), cat, validate=False)
    grown = E.solve(_t3_spiral(cat, growth=True), cat, validate=False)
    assert fits.status == "optimal" and fits.sections["budgets"]["mass_kg"]["margin"] > 0
    assert grown.status == "infeasible"
    (mass,) = [b for b in grown.binding if b.constraint.startswith("mass")]
    assert grown.summary["m0_kg"] == pytest.approx(MEV * ratio, rel=1e-9)
    assert (mass.used, mass.limit) == (pytest.approx(MEV * ratio, rel=1e-9), limit)
    budget = grown.sections["budgets"]["mass_kg"]
    assert budget["cbe"] + budget["allowance"] == pytest.approx(budget["used"])
    assert budget["allowance"] == pytest.approx(MEV - CBE, rel=1e-9)  # the propellant carries none
