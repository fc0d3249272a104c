"""Vehicle sizing: the constant-thrust MINLP certified by enumeration, the
infeasibility diagnosis, the perigee branch and the strategy choice, the Pareto fronts."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from formulations.core.constants import G0
from tests.conftest import DATA, from_background, in_background, solved

DAY = 86400.0


def _open_cfg(catalog):
    from sizing.scenario import load_scenarios
    from sizing.studies import design as S

    (scn,) = load_scenarios(DATA, catalog, ["sizing-open-default"])
    # The physics tests pin the papers' current best estimates; allowances have their own tests.
    return S.config(cbe(scn), catalog)


@pytest.fixture(scope="module")
def open_cfg(catalog):
    return _open_cfg(catalog)


def cbe(scn):
    """The scenario sized on current best estimates (no growth allowance) and on the
    computed need (no margins), as the papers size."""
    return dataclasses.replace(
        scn,
        vehicle=dataclasses.replace(scn.vehicle, use_growth_allowance=False),
        margins=dataclasses.replace(scn.margins, enabled=False),
    )


def _enumerations() -> dict:
    """Every combination's plain NLP: in the MINLP's domain, and without the convexity bound."""
    from sizing.catalog import load_catalog
    from sizing.studies import design as S

    cfg = _open_cfg(load_catalog(DATA))
    return {"domain": S.enumerate_designs(cfg), "free": S.enumerate_designs(cfg, convex_domain=False)}


# a minute of NLPs, on the background's core before its scenarios: after them, this module's
# tests waited 40 s for it (design note 2026-12-23-test-suite-time, section 2026-12-24)
in_background("sizing-enumerations", _enumerations, early=True)


@pytest.fixture(scope="module")
def enumerated():
    return from_background("sizing-enumerations")


def _value(row, objective):
    from formulations.vehicle_sizing import objective_value

    return objective_value(objective, row)


def _best(rows, objective, max_days=math.inf):
    ok = [r for r in rows if r["status"] == "optimal" and r["escape_days"] <= max_days * (1 + 1e-9)]
    return min(ok, key=lambda r: _value(r, objective))


@pytest.mark.solver
def test_fixed_design_nlp_obeys_the_physics(open_cfg):
    """One combination's plain NLP: rocket equation on the dry mass, burn time
    T = m_p / (delta p), power at the Eq. 8 limit of the first orbit, eclipse load covered."""
    from formulations import vehicle_sizing as vs
    from sizing.studies import design as S

    cfg = open_cfg
    d = S.solve_direct(
        cfg, {"form_factor": "6U", "storage": "18650 Li-ion", "propellant": "I2", "n": 6, "thruster": "CAT"}
    )
    assert d["status"] == "optimal"
    i2 = next(k for k in cfg.propellants if (k.thruster, k.name) == ("CAT", "I2"))
    li = next(s for s in cfg.storages if s.name == "18650 Li-ion")
    m_dry = i2.base_mass_kg + 6 * li.unit_mass_kg
    assert d["propellant_kg"] == pytest.approx(m_dry * (math.exp(cfg.dv / (G0 * i2.isp_s)) - 1), rel=1e-7)
    p_eq8 = cfg.p_solar * (cfg.period0_s - cfg.t_e0_s) / cfg.period0_s - cfg.p_bus
    assert d["power_W"] == pytest.approx(p_eq8, rel=1e-6)  # min time: as much power as Eq. 8 allows
    t = d["escape_days"] * DAY
    assert d["propellant_kg"] == pytest.approx(i2.delta_kg_per_J * d["power_W"] * t, rel=1e-6)
    cycles = t / cfg.period0_s
    e_eol = cfg.bus_battery_J * vs.fade(cycles, cfg.bus_fade) + 6 * li.unit_energy_J * vs.fade(cycles, li.fade)
    assert e_eol >= (d["power_W"] + cfg.p_bus) * cfg.t_e0_s * (1 - 1e-6)


@pytest.mark.solver
def test_too_few_cells_cannot_cover_the_faded_eclipse_load(open_cfg):
    """With Eq. 11 fade over ~4800 cycles, four cells (plus the bus battery) are too few at
    any power the thruster allows: the NLP is infeasible, six are enough."""
    from sizing.studies import design as S

    status = {
        n: S.solve_direct(
            open_cfg, {"form_factor": "6U", "storage": "18650 Li-ion", "propellant": "I2", "n": n, "thruster": "CAT"}
        )["status"]
        for n in (4, 6)
    }
    assert status == {4: "infeasible", 6: "optimal"}


@pytest.mark.unit
def test_reformulated_eclipse_function_is_concave_on_every_domain(open_cfg):
    """The property OA's exactness rests on: psi(w) = -ln(w)(a w + b) has psi'' <= 0 on
    each combination's domain of w (numerically, by second differences on a fine grid)."""
    from formulations import vehicle_sizing as vs

    B = open_cfg.fade_rate
    checked = 0
    for c in vs.combinations(open_cfg):
        if not (c.fades and c.possible):
            continue
        w_lo, w_hi = np.exp(-B * np.array([c.t_hi, c.t_lo]) / open_cfg.period0_s)
        w, h = np.linspace(w_lo, w_hi, 401, retstep=True)
        psi = -np.log(w) * (c.a * w + c.b)
        d2 = np.diff(psi, 2) / h**2
        assert np.all(d2 <= 1e-8 * np.abs(psi).max() / h**2), (c.storage, c.n, c.propellant)
        checked += 1
    assert checked > 50


@pytest.mark.solver
@pytest.mark.parametrize(
    "objective,max_days", [("min_time", 0), ("min_propellant", 0), ("min_cells", 300), ("min_volume", 300)]
)
def test_minlp_optimum_equals_best_enumerated_design(open_cfg, enumerated, objective, max_days):
    """Certification: MindtPy OA on the one-hot MINLP returns the best design that solving
    the plain NLP of every combination of the default catalog (496) finds, to 1e-4."""
    from sizing.studies import design as S

    cfg = dataclasses.replace(open_cfg, objective=objective, t_max_s=(max_days or S.DEFAULT_MAX_DAYS) * DAY)
    res, d, _ = S.solve_sizing_minlp(cfg, f"t-{objective}")
    assert res.status == "optimal"
    best = _best(enumerated["domain"], objective, max_days or math.inf)
    assert d["objective"] == pytest.approx(_value(best, objective), rel=1e-4)
    if objective == "min_time":
        assert (d["storage"], d["n_storage_units"], d["thruster"], d["propellant"]) == (
            best["storage"],
            best["n"],
            best["thruster"],
            best["propellant"],
        )


@pytest.mark.solver
def test_convexity_domain_loses_no_optimum_of_the_default_catalog(enumerated):
    """The MINLP leaves out designs slower than their convexity bound (module docstring).
    On the default catalog the ones it leaves out are slower than 400 days (ultracapacitor
    designs, whose floor energy carries the eclipse only at a trickle of power, and ECRA
    designs, which need over 3 years at their 30 W), far from the 277-day optimum, and no
    objective's optimum is among them."""

    def key(r):
        return r["form_factor"], r["storage"], r["n"], r["thruster"], r["propellant"]

    dom = {key(r): r for r in enumerated["domain"]}
    lost = [r for r in enumerated["free"] if r["status"] == "optimal" and dom[key(r)]["status"] != "optimal"]
    assert lost and all(r["escape_days"] > 400 for r in lost)
    assert {r["storage"] for r in lost if r["thruster"] == "CAT"} == {"Ultracapacitor"}
    for objective in ("min_time", "min_propellant", "min_cells", "min_volume"):
        assert _value(_best(enumerated["free"], objective), objective) == pytest.approx(
            _value(_best(enumerated["domain"], objective), objective), rel=1e-9
        )


@pytest.mark.solver
def test_oa_converges_in_few_master_iterations(open_cfg):
    """With the valid tangent cuts the first MILP master already knows the shape of every
    combination: OA closes in a few iterations on the 248 combinations (the benchmark
    compares its time with enumeration; a test counts, it does not time)."""
    from sizing.studies import design as S

    res, d, m = S.solve_sizing_minlp(open_cfg, "t-count")
    assert res.iterations <= 5 and len(m.sizing.combos) == 248


@pytest.mark.solver
def test_3u_constant_thrust_is_infeasible_and_says_what_binds(catalog):
    """On 3U no constant-thrust design exists (every plain NLP fails). The elastic MINLP
    names the binding budgets and by how much (with the margins' propellant, the mass and
    the volume), and that relaxation is enough: the same design with the limits raised to
    the reported figures solves."""
    from formulations import vehicle_sizing as vs
    from sizing.scenario import load_scenarios
    from sizing.studies import design as S

    (scn,) = load_scenarios(DATA, catalog, ["sizing-3u-default"])
    cfg = S.config(scn, catalog)
    assert not [r for r in S.enumerate_designs(cfg) if r["status"] == "optimal"]
    binding, relaxed, text = S.diagnose(cfg)
    by = {b.constraint: b for b in binding}
    assert set(by) == {"mass (3U)", "volume (3U)"}
    assert by["mass (3U)"].used == pytest.approx(relaxed["mass_kg"]) and by["mass (3U)"].limit == 7.0
    assert by["volume (3U)"].used == pytest.approx(relaxed["volume_U"]) and by["volume (3U)"].limit == 3.28
    assert all(b.excess > 0 for b in binding) and "exceeds 7 kg" in text
    raised = vs.FormFactorOption("3U", by["volume (3U)"].used + 1e-9, by["mass (3U)"].used + 1e-9)
    looser = dataclasses.replace(cfg, form_factors=(raised,))
    row = S.solve_direct(
        looser,
        {
            "form_factor": "3U",
            "storage": relaxed["storage"],
            "thruster": relaxed["thruster"],
            "propellant": relaxed["propellant"],
            "n": relaxed["n_storage_units"],
        },
    )
    assert row["status"] == "optimal"


@pytest.mark.solver
def test_strategy_orderings_of_seed_000_conclusions(catalog):
    """Seed 000 Sec VII, on its current best estimates: in a sun-synchronous orbit constant
    thrust is faster and perigee thrusting needs less propellant (about half). From a
    worst-case orbit in 3U perigee thrusting is the only way out (constant thrust breaks the
    mass budget), on CBEs (the paper) and so also with the growth allowances (the shipped
    scenarios). With the allowances constant thrust in the sun-synchronous orbit no longer
    fits 3U either, by the mass its allowance adds."""
    from sizing.studies import design as S

    sso_scn, sso_mev = solved(catalog, "sizing-3u-sso")
    _, worst = solved(catalog, "sizing-3u-default")
    sso = S.solve(cbe(sso_scn), catalog)
    s = sso.summary["strategies"]
    assert sso.status == "optimal" and sso.sections["design"]["strategy"] == "constant"
    assert s["constant"]["escape_days"] < s["perigee"]["escape_days"]
    assert s["perigee"]["propellant_kg"] < 0.6 * s["constant"]["propellant_kg"]
    mass = sso.sections["budgets"]["mass_kg"]
    assert mass["margin"] >= 0 and mass["allowance"] == 0.0 and mass["cbe"] == pytest.approx(mass["used"])
    w = worst.summary["strategies"]
    assert w["constant"]["status"] == "infeasible" and worst.sections["design"]["strategy"] == "perigee"
    for key in ("mass_kg", "volume_U"):
        assert worst.sections["budgets"][key]["margin"] >= 0
    assert sso_mev.summary["strategies"]["constant"]["status"] == "infeasible"
    assert sso_mev.sections["design"]["strategy"] == "perigee"
    assert "mass (3U)" in sso_mev.summary["strategies"]["constant"]["message"]


@pytest.mark.solver
def test_perigee_branch_takes_the_most_cells_that_fit_and_fewer_are_slower(catalog):
    """The perigee branch's rule (Fig. 13: time falls with stored energy): its 3U design
    has the most cells the volume allows (one more breaks it), and fewer cells are slower."""
    from sizing.studies import design as S
    from sizing.studies import escape as E

    scn, worst = solved(catalog, "sizing-3u-default")
    d = worst.artifacts["design"]
    cell = catalog.energy_storage[d["storage"]]
    assert worst.sections["budgets"]["volume_U"]["margin"] < cell.volume_U * 1.5
    fewer = S.design_scenario(scn, {**d, "n_storage_units": d["n_storage_units"] - 5})
    fewer = dataclasses.replace(fewer, strategy=dataclasses.replace(fewer.strategy, kind="perigee"))
    r = E.solve(fewer, catalog)
    assert r.summary["escape_days"] > worst.summary["escape_days"] + 5


@pytest.mark.solver
def test_pareto_front_trades_time_for_propellant(open_cfg):
    """Epsilon-constraint front: every point meets its time bound, propellant never rises as
    the bound loosens, and the ends are the two single-objective optima."""
    from sizing.studies import design as S

    rows = S.pareto(open_cfg, "min_propellant", points=4)
    assert len(rows) == 4 and all(r["status"] == "optimal" for r in rows)
    assert all(r["escape_days"] <= r["epsilon_days"] * (1 + 1e-6) for r in rows)
    prop = [r["propellant_kg"] for r in rows]
    assert all(b <= a + 1e-9 for a, b in zip(prop, prop[1:])) and prop[-1] < prop[0]
    fast = S.solve_sizing_minlp(open_cfg)[1]
    lean = S.solve_sizing_minlp(dataclasses.replace(open_cfg, objective="min_propellant"))[1]
    assert rows[0]["escape_days"] == pytest.approx(fast["escape_days"], rel=1e-6)
    assert prop[-1] == pytest.approx(lean["propellant_kg"], rel=1e-9)


@pytest.mark.solver
def test_solve_json_stdout_is_only_the_document():
    """HiGHS prints warnings from C++ on file descriptor 1; `sizing solve --format json`
    must keep them off stdout so that the output parses (a real process, not capsys)."""
    import json
    import subprocess
    import sys

    proc = subprocess.run(
        [
            sys.executable,
            "-c",
            "from sizing.cli import main; raise SystemExit(main())",
            "solve",
            "sizing-3u-sso",
            "--format",
            "json",
            "--catalog",
            str(DATA),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout)
    assert doc["status"] == "optimal"
    assert set(doc) >= {"scenario", "status", "design", "budgets", "summary", "schedule", "solver"}
    assert isinstance(doc["design"]["n_storage_units"], int)
    assert set(doc["design"]) >= {"form_factor", "storage", "n_storage_units", "propellant", "strategy", "thruster"}
    assert all(set(doc["budgets"][k]) >= {"used", "limit", "margin"} for k in ("mass_kg", "volume_U", "power_W"))
    mass = doc["budgets"]["mass_kg"]  # the maximum expected mass: the CBE plus its growth allowance
    assert mass["used"] == pytest.approx(mass["cbe"] + mass["allowance"]) and mass["allowance"] > 0
    assert set(doc["summary"]["objective"]) == {"name", "value", "unit"} and "escape_days" in doc["summary"]


@pytest.mark.unit
def test_min_dose_goes_to_the_perigee_branch_and_needs_the_radiation_model(catalog):
    """min_dose has no constant-thrust MINLP: that branch says so (the perigee branch answers
    it with the escape study's dose objective); without the radiation model it is bad input."""
    from sizing.errors import InputError
    from sizing.scenario import load_scenarios
    from sizing.studies import design as S

    (scn,) = load_scenarios(DATA, catalog, ["sizing-3u-sso"])
    dose = dataclasses.replace(scn, objective=dataclasses.replace(scn.objective, kind="min_dose"))
    with pytest.raises(InputError, match="radiation.enabled: expected true"):
        S.config(dose, catalog)
    dose = dataclasses.replace(dose, radiation=dataclasses.replace(dose.radiation, enabled=True))
    cfg = S.config(dose, catalog)
    r = S.constant_branch(dose, catalog, cfg)
    assert r.status == "error" and "perigee branch answers it" in r.message


@pytest.mark.solver
def test_the_perigee_branch_prunes_a_candidate_whose_burns_alone_outlast_the_best(catalog):
    """min_time: a candidate whose propellant at the thruster's largest mass flow (Eq. 4 of
    seed 000 at p_max) takes no less than the best escape found is not solved. The bound is
    below every solved candidate's escape time; on the shipped catalog it prunes the ECRA
    with Xe (at least 251 d of burns against the CAT's 226 d) and nothing else."""
    _, res = solved(catalog, "sizing-open-default")
    rows = res.sections["solver"]["perigee"]["candidates"]
    solved_rows = [r for r in rows if r["status"] != "pruned"]
    assert solved_rows and all(r["escape_days"] >= r["escape_days_bound"] for r in solved_rows)
    best = min(r["escape_days"] for r in solved_rows if r["status"] == "optimal")
    pruned = [r for r in rows if r["status"] == "pruned"]
    assert [(r["thruster"], r["propellant"]) for r in pruned] == [("ECRA ONERA", "Xe")]
    assert all(r["escape_days_bound"] >= best and f"{best:.1f} d" in r["message"] for r in pruned)
