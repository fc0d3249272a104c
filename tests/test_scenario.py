"""Scenarios: the shipped ones validate; bad ones get file:line: key: message, exit 2."""

from __future__ import annotations

import pytest

from sizing.errors import InputError
from sizing.scenario import key_reference, load_scenario, load_scenarios, scenario_paths
from tests.conftest import DATA, ROOT

pytestmark = pytest.mark.unit

GOOD = """description = "test scenario"
kind = "escape"

[orbit]
altitude_km = 500
beta_deg = 0

[vehicle]
thruster = "CAT"
propellant = "I2"

[strategy]
kind = "constant"
power_W = 10
"""


def write(folder, name, text):
    p = folder / "scenarios" / f"{name}.toml"
    p.write_text(text)
    return p


def issues(path, catalog):
    with pytest.raises(InputError) as exc:
        load_scenario(path, catalog)
    return [str(i) for i in exc.value.issues]


def test_shipped_scenarios_load(catalog):
    scns = load_scenarios(DATA, catalog)
    assert [s.name for s in scns] == [p.stem for p in scenario_paths(DATA)]
    s10 = next(s for s in scns if s.name == "escape-spiral-10w")
    assert s10.strategy.power_W == 10 and s10.orbit.altitude_km == 500
    assert s10.power.solar_W == 30  # default from the schema


def test_good_scenario(data_copy, catalog):
    scn = load_scenario(write(data_copy, "t", GOOD), catalog)
    assert scn.kind == "escape" and scn.vehicle.thruster == "CAT"


@pytest.mark.parametrize(
    "old,new,expected",
    [
        ("power_W = 10", "power_W = -3", ":14: strategy.power_W: expected a positive number (W), got -3"),
        ("power_W = 10", 'power_W = "ten"', ":14: strategy.power_W: expected a number (W), got 'ten'"),
        ("beta_deg = 0", "beta_deg = 120", ":6: orbit.beta_deg: expected a number in [-90, 90] (deg), got 120"),
        (
            'kind = "constant"',
            'kind = "spiral"',
            ":13: strategy.kind: expected one of 'constant', 'perigee', got 'spiral'",
        ),
        ('thruster = "CAT"', 'thruster = "Warp"', ":9: vehicle.thruster: expected a row of thrusters.csv, got 'Warp'"),
        ("beta_deg = 0", "beta_deg = 0\ncolour = 1", ":7: orbit.colour: unknown key; expected one of altitude_km"),
        (
            'kind = "escape"',
            'kind = "mars"',
            ":2: kind: expected one of 'escape', 'sizing', 'lunar', 'lps', got 'mars'",
        ),
        ("[strategy]", "[warp]", ":12: [warp]: unknown section; expected one of [orbit]"),
        # TOML allows nan and inf; a model would drop the eclipses or size nothing
        ("beta_deg = 0", "beta_deg = nan", ":6: orbit.beta_deg: expected a finite number (deg), got nan"),
        ("power_W = 10", "power_W = inf", ":14: strategy.power_W: expected a finite number (W), got inf"),
        (
            "beta_deg = 0",
            'beta_deg = 0\nstart_date = "2027-02-30"',
            ":7: orbit.start_date: expected a date YYYY-MM-DD that exists, got '2027-02-30'",
        ),
        ("altitude_km = 500", "altitude_km = -inf", ":5: orbit.altitude_km: expected a finite number (km), got -inf"),
        # values each legal alone, or beyond what any study can use
        (
            "beta_deg = 0",
            "beta_deg = 0\ntarget_radius_km = 1",
            ":7: orbit.target_radius_km: expected a radius above the start orbit's, 6878.14 km",
        ),
        ("altitude_km = 500", "altitude_km = 1e6", ":4: orbit.target_radius_km: expected a radius above the start"),
        (
            "beta_deg = 0",
            "beta_deg = 0\ntarget_radius_km = 1e308",
            ":7: orbit.target_radius_km: expected a number in (0, 1.5e+06] (km), got 1e+308",
        ),
        (
            "power_W = 10",
            "power_W = 1e12",
            ":14: strategy.power_W: expected a number in (0, 10000] (W), got 1000000000000.0",
        ),
        (
            'propellant = "I2"',
            'propellant = "I2"\nbus_battery_Wh = 1e308',
            ":11: vehicle.bus_battery_Wh: expected a number in [0, 100000] (W h), got 1e+308",
        ),
        (
            "power_W = 10",
            "power_W = 10\npointing_error_deg = 90",
            ":15: strategy.pointing_error_deg: expected a number in [0, 89] (deg), got 90",
        ),
        (
            'kind = "escape"',
            'kind = "escape"\n[transfer]\ntf_min_days = 200\ntf_max_days = 150',
            ":5: transfer.tf_max_days: expected at least transfer.tf_min_days = 200, got 150",
        ),
    ],
)
def test_bad_values(data_copy, catalog, old, new, expected):
    path = write(data_copy, "bad", GOOD.replace(old, new))
    msgs = issues(path, catalog)
    assert any(expected in m for m in msgs), msgs
    assert all(m.startswith(str(path)) for m in msgs)


def test_name_must_match_file(data_copy, catalog):
    path = write(data_copy, "mine", 'name = "other"\n' + GOOD)
    assert any(":1: name: expected the file name 'mine', got 'other'" in m for m in issues(path, catalog))


def test_invalid_toml(data_copy, catalog):
    path = write(data_copy, "broken", GOOD + "\n[orbit\n")
    msgs = issues(path, catalog)
    assert len(msgs) == 1 and "invalid TOML" in msgs[0] and f"{path}:" in msgs[0]


def test_all_issues_at_once(data_copy, catalog):
    text = GOOD.replace("power_W = 10", "power_W = -1").replace('thruster = "CAT"', 'thruster = "X"')
    msgs = issues(write(data_copy, "two", text), catalog)
    assert len(msgs) == 2


def test_unknown_scenario_name(catalog):
    with pytest.raises(InputError) as exc:
        load_scenarios(DATA, catalog, ["no-such-study"])
    text = str(exc.value)
    assert "no-such-study: no such scenario; known: " in text and "escape-spiral-10w" in text


def test_missing_catalog_row_fails_cli_with_exit_2(cli, data_copy):
    write(data_copy, "bad-ref", GOOD.replace('propellant = "I2"', 'propellant = "Kr"'))
    code, out, err = cli("solve", "bad-ref", "--catalog", data_copy)
    assert code == 2
    assert "bad-ref.toml:10: vehicle.propellant: expected a row of propellants.csv, got 'Kr'" in err


def test_key_reference_documents_every_key():
    rows = key_reference()
    keys = {r["key"] for r in rows}
    assert {"orbit.altitude_km", "strategy.power_W", "vehicle.n_storage_units", "choices.form_factors"} <= keys
    assert all(r["doc"] for r in rows)
    assert next(r for r in rows if r["key"] == "orbit.altitude_km")["unit"] == "km"


def test_cli_scenarios_lists_descriptions(cli):
    code, out, _ = cli("scenarios", "--format", "json")
    import json

    rows = json.loads(out)
    assert code == 0 and {r["name"] for r in rows} >= {"escape-spiral-10w"}
    assert all(r["description"] for r in rows)


def test_in_default_report_flag(data_copy, catalog):
    scn = load_scenario(write(data_copy, "t", "in_default_report = false\n" + GOOD), catalog)
    assert scn.in_default_report is False
    assert load_scenario(write(data_copy, "u", GOOD), catalog).in_default_report is True
    (msg,) = issues(write(data_copy, "v", 'in_default_report = "no"\n' + GOOD), catalog)
    assert msg.endswith(":1: in_default_report: expected true or false, got 'no'")
    # every shipped study is in the default report but the open sizing's robust twin, which
    # bench/robust.py runs (its rounds of perigee solves do not fit the report's ten minutes)
    assert [s.name for s in load_scenarios(DATA, catalog) if not s.in_default_report] == ["sizing-open-default-p90"]
    assert "sizing-open-default-p90" in (ROOT / "bench" / "robust.py").read_text()
    # those in it with a stored transfer take it as stored, verified by DOP853 (seconds)
    from sizing import transfer_store
    from sizing.studies import lunar

    for s in load_scenarios(DATA, catalog):
        if s.kind == "lunar" and s.in_default_report:
            assert not s.transfer.resolve_stored and transfer_store.has_stored(DATA, lunar.config(s, catalog)), s.name


def test_catalog_check_resolves_references_as_a_solve_would(cli, data_copy):
    """`sizing catalog check` refuses what a solve would refuse for an input reason: a
    thruster-propellant pair with no performance row, a `continue_from` naming no scenario,
    the scenario itself or one of the wrong kind, a `transfer_scenario` naming no scenario,
    and a cycle of continuations."""
    scns = data_copy / "scenarios"

    def edit(name, old, new):
        p = scns / f"{name}.toml"
        p.write_text(p.read_text().replace(old, new))

    assert cli("catalog", "check", data_copy)[0] == 0
    edit("lunar-transfer-3kg", 'propellant = "Xe"', 'propellant = "I2"')
    edit("lunar-transfer-4p5kg", 'continue_from = "lunar-transfer-6p5kg"', 'continue_from = "lunar-transfer-9kg"')
    edit("lunar-transfer-6p5kg", "band_km = 50\n", 'band_km = 50\ncontinue_from = "lunar-transfer-6p5kg"\n')
    edit("lps-chain", 'transfer_scenario = "lunar-transfer-6p5kg"', 'transfer_scenario = "escape-spiral-10w"')
    code, _, err = cli("catalog", "check", data_copy)
    assert code == 2 and "Traceback" not in err
    assert (
        "lunar-transfer-3kg.toml:8: vehicle.propellant: thruster_propellants.csv has no row for ECRA ONERA with I2"
        in err
    )
    assert "transfer.continue_from: expected a scenario of this folder, got 'lunar-transfer-9kg'" in err
    assert "transfer.continue_from: expected another scenario, got the scenario itself" in err
    assert "constellation.transfer_scenario: expected a lunar scenario, got 'escape-spiral-10w'" in err
    for name, old, new in (
        ("lunar-transfer-3kg", '"I2"', '"Xe"'),
        ("lunar-transfer-4p5kg", '"lunar-transfer-9kg"', '"lunar-transfer-6p5kg"'),
        ("lunar-transfer-6p5kg", 'continue_from = "lunar-transfer-6p5kg"', 'continue_from = "lps-chain"'),
        ("lps-chain", '"escape-spiral-10w"', '"lunar-transfer-6p5kg"'),
    ):
        edit(name, old, new)
    code, _, err = cli("catalog", "check", data_copy)
    assert code == 2 and "scenarios start from each other" in err


@pytest.mark.unit
def test_a_scenario_made_in_python_is_checked_before_any_solve(catalog):
    """NaN, inf and out-of-range values are refused by studies.run itself (exit 2 through
    the command), not only when a file is read: a sweep point or a Python caller's
    ``dataclasses.replace`` cannot slip one past the checks."""
    import dataclasses

    from sizing import studies
    from sizing.errors import InputError
    from sizing.scenario import load_scenarios

    (scn,) = load_scenarios(DATA, catalog, ["escape-spiral-10w"])
    for section, key, value in (
        ("orbit", "beta_deg", float("nan")),
        ("vehicle", "m0_kg", float("inf")),
        ("radiation", "shield_mil", -1.0),
        ("vehicle", "thruster", "nope"),
    ):
        bad = dataclasses.replace(scn, **{section: dataclasses.replace(getattr(scn, section), **{key: value})})
        with pytest.raises(InputError) as err:
            studies.run(bad, catalog)
        assert f"{section}.{key}" in str(err.value) and "escape-spiral-10w.toml" in str(err.value)


def test_toml_numbers_are_read_as_a_toml_user_writes_them(data_copy, catalog):
    """A leading plus, an exponent and digit separators are TOML numbers; other scripts' digits
    are not TOML at all, and the file is refused naming its line."""
    scn = load_scenario(write(data_copy, "t", GOOD.replace("power_W = 10", "power_W = +1_0.0e0")), catalog)
    assert scn.strategy.power_W == 10.0
    path = write(data_copy, "bad", GOOD.replace("power_W = 10", "power_W = \u0661\u0660"))
    msgs = issues(path, catalog)
    assert len(msgs) == 1 and msgs[0].startswith(f"{path}:14"), msgs
