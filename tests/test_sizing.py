"""Vehicle sizing MINLP, first part (issue 4): constant-thrust escape with discrete choices."""

from __future__ import annotations

import math

import pytest

from formulations.core.constants import G0
from tests.conftest import DATA


@pytest.fixture(scope="module")
def open_cfg(catalog):
    from sizing.scenario import load_scenarios
    from sizing.studies import sizing as S

    (scn,) = load_scenarios(DATA, catalog, ["sizing-open-default"])
    return S.config(scn, catalog)


@pytest.mark.solver
def test_fixed_design_nlp_obeys_the_physics(open_cfg):
    """One discrete combination solved as an NLP: rocket equation on the dry mass, burn time
    T = m_p / (delta p), power at the Eq. 8 limit of the first orbit, eclipse load covered."""
    from formulations import vehicle_sizing as vs
    from sizing.solvers import solve_nlp
    from sizing.studies import sizing as S

    cfg = open_cfg
    m = S._model(cfg, {"form_factor": "6U", "storage": "18650 Li-ion", "propellant": "I2", "n": 6})
    assert solve_nlp(m, name="t-sizing", options={"print_level": 0}).status == "optimal"
    d = vs.design(m.sizing)
    i2 = next(k for k in cfg.propellants if k.name == "I2")
    li = next(s for s in cfg.storages if s.name == "18650 Li-ion")
    m_dry = cfg.base_mass_kg + 6 * li.unit_mass_kg
    assert d["propellant_kg"] == pytest.approx(m_dry * (math.exp(cfg.dv / (G0 * i2.isp_s)) - 1), rel=1e-7)
    p_eq8 = cfg.p_solar * (cfg.period0_s - cfg.t_e0_s) / cfg.period0_s - cfg.p_bus
    assert d["power_W"] == pytest.approx(p_eq8, rel=1e-6)     # min time: as much power as Eq. 8 allows
    t = d["escape_days"] * 86400
    assert d["propellant_kg"] == pytest.approx(i2.delta_kg_per_J * d["power_W"] * t, rel=1e-6)
    cycles = t / cfg.period0_s
    e_eol = (cfg.bus_battery_J * vs.fade(cycles, cfg.bus_fade) + 6 * li.unit_energy_J * vs.fade(cycles, li.fade))
    assert e_eol >= (d["power_W"] + cfg.p_bus) * cfg.t_e0_s * (1 - 1e-6)


@pytest.mark.solver
def test_too_few_cells_cannot_cover_the_faded_eclipse_load(open_cfg):
    """With Eq. 11 fade over ~4800 cycles, four cells (plus the bus battery) are too few at
    any power the thruster allows: the NLP is infeasible, six are enough."""
    from sizing.solvers import solve_nlp
    from sizing.studies import sizing as S

    status = {}
    for n in (4, 6):
        m = S._model(open_cfg, {"form_factor": "6U", "storage": "18650 Li-ion", "propellant": "I2", "n": n})
        status[n] = solve_nlp(m, name="t-sizing", options={"print_level": 0}).status
    assert status == {4: "infeasible", 6: "optimal"}


@pytest.mark.solver
def test_minlp_answer_is_checked_on_its_own_nlp(catalog):
    """On the 3U catalog no combination is feasible (enumeration), so the study must not
    return a design: MindtPy's slack-relaxed answer is rejected by the check NLP."""
    from sizing.scenario import load_scenarios
    from sizing.studies import sizing as S

    (scn,) = load_scenarios(DATA, catalog, ["sizing-3u-default"])
    cfg = S.config(scn, catalog)
    assert not [r for r in S.enumerate_designs(cfg) if r["status"] == "optimal"]
    res = S.solve(scn, catalog)
    assert res.status in ("error", "infeasible") and "design" not in res.sections


@pytest.mark.solver
def test_solve_json_stdout_is_only_the_document():
    """HiGHS prints warnings from C++ on file descriptor 1; `sizing solve --format json`
    must keep them off stdout so that the output parses (a real process, not capsys)."""
    import json
    import subprocess
    import sys

    proc = subprocess.run([sys.executable, "-c", "from sizing.cli import main; raise SystemExit(main())",
                           "solve", "sizing-open-default", "--format", "json", "--catalog", str(DATA)],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout)
    assert doc["status"] == "feasible" and set(doc) >= {"scenario", "status", "design", "budgets", "summary", "solver"}
    assert isinstance(doc["design"]["n_storage_units"], int)
