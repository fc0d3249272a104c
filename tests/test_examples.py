"""The examples of examples/ run, and the suite's Pyomo blocks have consistent units."""

from __future__ import annotations

import dataclasses
import re
import subprocess
import sys
from pathlib import Path

import pyomo.environ as pyo
import pytest
from pyomo.util.check_units import assert_units_consistent

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.solver
def test_the_burn_cap_example_builds_its_own_model_from_the_perigee_block():
    """examples/perigee_with_burn_cap.py: the user's cap holds and binds, and it costs time."""
    proc = subprocess.run(
        [sys.executable, str(ROOT / "examples" / "perigee_with_burn_cap.py")],
        capture_output=True,
        text=True,
        timeout=600,
        cwd=ROOT,
    )
    assert proc.returncode == 0, proc.stderr
    got = re.findall(r"escape in ([\d.]+) d with (\d+) burns, longest burn ([\d.]+) min", proc.stdout)
    (free_days, _, free_longest), (cap_days, _, cap_longest) = [tuple(map(float, g)) for g in got]
    cap = float(re.search(r"burns <= ([\d.]+) min", proc.stdout).group(1))
    assert cap_longest <= cap + 1e-3 and cap_longest == pytest.approx(cap, abs=1e-3)  # it binds
    assert free_longest > cap and cap_days > free_days


@pytest.mark.unit
def test_the_perigee_block_has_consistent_units():
    sys.path.insert(0, str(ROOT / "examples"))
    try:
        from perigee_with_burn_cap import no_eclipse, problem
    finally:
        sys.path.pop(0)
    from formulations import orbit_raising as OR
    from formulations.core.perigee import simulate_greedy

    prob = problem(3 * 3600.0)
    guess = simulate_greedy(prob, no_eclipse)
    m = pyo.ConcreteModel()
    m.b = pyo.Block()
    OR.build(m.b, OR.PerigeeBlockConfig(prob, len(guess["tau"]), tuple(guess["t_e"])))
    assert_units_consistent(m)
    assert str(pyo.units.get_units(m.b.tau[1])) == "s" and str(pyo.units.get_units(m.b.p[1])) == "W"


@pytest.mark.unit
def test_the_constellation_budget_block_has_consistent_units():
    from formulations import constellation_budget as cb

    cfg = cb.BudgetConfig(
        satellites=24,
        m_dry_kg=4.5,
        m_wet_max_kg=6.5,
        mass_per_launch_kg=60.0,
        launch_price_kusd=5000.0,
        sat_cost_kusd=400.0,
        c_ms=9806.65,
        dv_transfer_ms=2000.0,
        dv_plane_ms=300.0,
        dv_sk_ms_per_year=20.0,
    )
    for objective in cb.OBJECTIVES:
        m = pyo.ConcreteModel()
        m.b = pyo.Block()
        cb.build(m.b, dataclasses.replace(cfg, objective=objective))
        assert_units_consistent(m)
        assert (
            str(pyo.units.get_units(m.b.life)) == "a"
        )  # pint writes the year "a" and str(pyo.units.get_units(m.b.m0)) == "kg"


@pytest.mark.unit
def test_the_sizing_blocks_have_consistent_units(catalog):
    """The sizing MINLP (plain and elastic) and the one-combination NLP of each combination."""
    from formulations import vehicle_sizing as vs
    from sizing.scenario import load_scenarios
    from sizing.studies import design as S
    from tests.conftest import DATA

    (scn,) = load_scenarios(DATA, catalog, ["sizing-open-default"])
    cfg = S.config(scn, catalog)
    for elastic in (False, True):
        m = pyo.ConcreteModel()
        m.b = pyo.Block()
        vs.build(m.b, cfg, elastic=elastic)
        assert_units_consistent(m)
    assert str(pyo.units.get_units(m.b.T[0])) == "a" and str(pyo.units.get_units(m.b.s_volume)) == "l"
    c = next(c for c in vs.combinations(cfg) if c.n == 6 and c.storage == "18650 Li-ion")
    m = pyo.ConcreteModel()
    m.b = pyo.Block()
    fixed = {"form_factor": "6U", "storage": c.storage, "propellant": c.propellant, "n": c.n, "thruster": c.thruster}
    vs.build_direct(m.b, cfg, fixed)
    assert_units_consistent(m)


@pytest.mark.unit
def test_the_lunar_transfer_block_has_consistent_units():
    """Eq. (3) in the Earth-Moon canonical units, named in Pyomo's registry: positions in
    DU, velocities DU/TU, time TU, the gravity gradient DU/TU^2, angles radians."""
    from formulations import lunar_transfer as LT
    from formulations.core import pbrfbp as P

    m = pyo.ConcreteModel()
    m.b = pyo.Block()
    LT.build(m.b, LT.TransferConfig(m0_kg=3.0, tmax_N=1e-3, isp_s=1000.0), LT.Mesh.uniform((2, 3, 2)))
    assert_units_consistent(m)
    assert str(pyo.units.get_units(m.b.th[0])) == "rad" and str(pyo.units.get_units(m.b.phi0)) == "rad"
    assert str(pyo.units.get_units(m.b.x[0])) == "DU" and str(pyo.units.get_units(m.b.vx[0])) == "DU/TU"
    assert str(pyo.units.get_units(m.b.ax[0])) == "DU/TU**2" and str(pyo.units.get_units(m.b.w[0])) == "TU"
    assert str(pyo.units.get_units(m.b.mr[0])) == "dimensionless"
    m.b.x[0].set_value(1.0)
    m.b.t[0].set_value(1.0)
    assert pyo.value(pyo.units.convert(m.b.x[0], pyo.units.m)) == pytest.approx(P.DU, rel=1e-12)
    assert pyo.value(pyo.units.convert(m.b.t[0], pyo.units.s)) == pytest.approx(P.TU, rel=1e-12)
