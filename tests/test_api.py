"""The Python API (sizing/api.py): the command's studies, tables as DataFrames."""

from __future__ import annotations

import pytest

from tests.conftest import DATA


@pytest.mark.solver
def test_the_api_solves_a_changed_scenario_and_gives_dataframes():
    from sizing import api
    from sizing.errors import InputError

    cat = api.catalog(DATA)
    scn = api.scenario("lps-constellation", cat, **{"constellation.satellites": 28})
    assert scn.constellation.satellites == 28
    res = api.solve(scn, cat)
    assert res.status in ("optimal", "infeasible") and res.summary
    if res.status == "infeasible":
        assert len(res.binding) >= 1 and set(res.binding.columns) >= {"constraint", "excess"}
    assert res.to_json()["scenario"] == "lps-constellation"
    with pytest.raises(InputError, match="vehicle.m0_kg"):
        api.scenario("escape-spiral-10w", cat, **{"vehicle.m0_kg": float("nan")})


@pytest.mark.slow
def test_an_escape_result_has_its_schedule_as_a_dataframe(solved_results):
    from sizing import api

    study = solved_results["escape-spiral-20w"]
    res = api.Result(study)
    df = res.schedule
    n = len(next(iter(study.schedule.values())))
    assert len(df) == n and list(df.columns) == list(study.schedule)
    import numpy as np

    for k, v in study.schedule.items():  # the arrays themselves, orbit by orbit
        np.testing.assert_array_equal(df[k].to_numpy(), np.asarray(v))


@pytest.mark.unit
def test_catalog_tables_come_as_dataframes_in_si_with_units_in_the_names():
    """Every catalog table as a DataFrame of its validated records; the CSV's mN and W h come
    converted (ECRA ONERA: 1 mN in thrusters.csv, thrust_nom_N 1e-3)."""
    import csv

    from sizing import api

    cat = api.catalog(DATA)
    for name in api.CATALOG_TABLES:
        assert len(api.catalog_table(cat, name)) >= 1, name
    thr = api.catalog_table(cat, "thrusters").set_index("name")
    with (DATA / "thrusters.csv").open() as fh:
        raw = {r["name"]: r for r in csv.DictReader(fh)}
    assert thr.loc["ECRA ONERA", "thrust_nom_N"] == pytest.approx(float(raw["ECRA ONERA"]["thrust_nom_mN"]) * 1e-3)
    comps = api.catalog_table(cat, "components")
    assert len(comps) == len(cat.components) and "mass_kg" in comps.columns
    with pytest.raises(KeyError, match="expected one of"):
        api.catalog_table(cat, "nope")


@pytest.mark.unit
def test_the_baselines_come_as_a_dataframe_and_a_missing_study_is_not_evaluated():
    """From no results: one row per id; a closed form is computed, a number that needs a
    study is `not evaluated` (nothing was solved to give it)."""
    from sizing import api

    cat = api.catalog(DATA)
    df = api.baselines(cat, results={})
    assert list(df.index) == list(cat.baselines) and df.index.name == "id"
    assert list(df.columns) == ["paper", "model", "unit", "rel_dev", "status", "note"]
    assert df.loc["esc.dv_spiral_500km", "status"] == "reproduced"
    assert df.loc["esc.perigee28_days", "status"] == "not evaluated"
    assert "escape-perigee-28cells" in df.loc["esc.perigee28_days", "note"]


@pytest.mark.slow
def test_a_sizing_design_has_its_bill_of_materials_as_a_dataframe(solved_results):
    """The bill of materials of the 3U design: its lines, then a total that is their sum."""
    from sizing import api

    res = api.Result(solved_results["sizing-3u-default"])
    bom = res.bill_of_materials
    assert bom is not None and bom["item"].iloc[-1] == "total" and len(bom) >= 3
    lines = bom.iloc[:-1]
    for col in ("cbe_kg", "mev_kg", "volume_U"):
        assert bom[col].iloc[-1] == pytest.approx(lines[col].sum(), rel=1e-12)
    assert (lines["mev_kg"] >= lines["cbe_kg"]).all()
    assert api.Result(solved_results["escape-spiral-20w"]).bill_of_materials is None
