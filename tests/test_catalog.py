"""Catalog schemas: the shipped catalog is valid; every kind of bad input is reported
with file, line, column and what was expected, all at once, with exit code 2."""

from __future__ import annotations

import csv

import pytest

from sizing.catalog import SCHEMAS, THRUSTERS, load_catalog
from sizing.errors import InputError
from sizing.tables import read_frame
from tests.conftest import DATA, edit_csv

pytestmark = pytest.mark.unit


def issues_of(folder):
    with pytest.raises(InputError) as exc:
        load_catalog(folder)
    return [str(i) for i in exc.value.issues]


def test_shipped_catalog_is_valid(catalog):
    assert {"CAT", "ECRA ONERA"} <= set(catalog.thrusters)
    assert set(catalog.propellants) == {"I2", "Xe", "Ar"}
    assert len(catalog.vehicle("cat-3u")) == 8  # every row of seed 000 Table 1
    assert len(catalog.vehicle("lps-3u")) == 14  # every row of seed 002 Table 4
    assert len(catalog.launch_vehicles) == 6  # Table 5 of seed 002
    cat_i2 = catalog.performance("CAT", "I2")
    assert cat_i2.isp_s == 1010 and cat_i2.delta_kg_per_J == pytest.approx(1e-8)  # 0.1 mg/s at 10 W
    cell = catalog.energy_storage["18650 Li-ion"]
    assert cell.energy_J == pytest.approx(15 * 3600) and cell.degrades
    assert not catalog.energy_storage["Ultracapacitor"].degrades


def test_baselines_copy_has_every_shared_id(catalog):
    shared = DATA.parent.parent / "shared" / "paper-baselines.csv"
    ids = [r["id"] for r in csv.DictReader((DATA / "baselines.csv").open())]
    assert len(ids) == len(set(ids)) == len(catalog.baselines)
    if shared.exists():  # a fresh checkout has no ../shared
        assert ids == [r["id"] for r in csv.DictReader(shared.open())]


def test_every_file_has_a_declared_schema():
    names = {s.filename for s in SCHEMAS}
    assert names == {p.name for p in DATA.glob("*.csv")}


def test_non_numeric_value_message_format(data_copy):
    edit_csv(data_copy / "thrusters.csv", 4, "isp_s", "abc")
    assert f"{data_copy}/thrusters.csv:4: isp_s: expected a positive number <= 20000 (s), got 'abc'" in issues_of(
        data_copy
    )


def test_negative_value(data_copy):
    edit_csv(data_copy / "components.csv", 3, "mass_kg", "-0.25")
    msgs = issues_of(data_copy)
    assert any(m.endswith("components.csv:3: mass_kg: expected a number in [0, 500] (kg), got '-0.25'") for m in msgs)


def test_out_of_range_value(data_copy):
    edit_csv(data_copy / "energy_storage.csv", 2, "max_dod", "1.5")
    msgs = issues_of(data_copy)
    assert any("energy_storage.csv:2: max_dod: expected a number in [0.01, 1], got '1.5'" in m for m in msgs)


def test_missing_file(data_copy):
    (data_copy / "propellants.csv").unlink()
    msgs = issues_of(data_copy)
    assert any(
        m.endswith("propellants.csv: missing file: expected the propellant catalog (Table 1 of seed 002 plus storage)")
        for m in msgs
    )


def test_missing_column(data_copy):
    path = data_copy / "form_factors.csv"
    rows = list(csv.reader(path.open()))
    keep = [i for i, c in enumerate(rows[0]) if c != "mass_max_kg"]
    with path.open("w", newline="") as fh:
        csv.writer(fh).writerows([[r[i] for i in keep] for r in rows])
    msgs = issues_of(data_copy)
    assert any(
        "form_factors.csv:1: mass_max_kg: missing column: expected a positive number <= 500 (kg)" in m for m in msgs
    )


def test_unknown_column(data_copy):
    path = data_copy / "launch_vehicles.csv"
    rows = list(csv.reader(path.open()))
    rows = [r + (["colour"] if i == 0 else ["red"]) for i, r in enumerate(rows)]
    with path.open("w", newline="") as fh:
        csv.writer(fh).writerows(rows)
    msgs = issues_of(data_copy)
    assert any("launch_vehicles.csv:1: colour: unknown column; expected one of name, provider" in m for m in msgs)


def test_wrong_unit_header(data_copy):
    path = data_copy / "components.csv"
    text = path.read_text().replace("mass_kg", "mass_g", 1)
    path.write_text(text)
    msgs = issues_of(data_copy)
    assert any("components.csv:1: mass_g: wrong unit in header: expected 'mass_kg' (kg)" in m for m in msgs)
    # The wrong-unit column is not also reported as missing.
    assert not any("mass_kg: missing column" in m for m in msgs)


@pytest.mark.parametrize("content", ["", "\n\n"])
def test_empty_file(data_copy, content):
    (data_copy / "thrusters.csv").write_text(content)
    msgs = issues_of(data_copy)
    assert any(
        "thrusters.csv: empty file: expected a header row with columns name, technology, isp_s" in m for m in msgs
    )


def test_header_only_file(data_copy):
    path = data_copy / "launch_vehicles.csv"
    path.write_text(path.read_text().splitlines()[0] + "\n")
    assert any("launch_vehicles.csv: empty file: a header but no rows" in m for m in issues_of(data_copy))


def test_duplicate_key(data_copy):
    path = data_copy / "propellants.csv"
    lines = path.read_text().splitlines()
    path.write_text("\n".join(lines + [lines[2]]) + "\n")
    msgs = issues_of(data_copy)
    assert any(f"propellants.csv:{len(lines) + 1}: name: duplicate key 'Xe' (first at line 3)" in m for m in msgs)


def test_bad_enum(data_copy):
    edit_csv(data_copy / "energy_storage.csv", 3, "technology", "flywheel")
    msgs = issues_of(data_copy)
    assert any(
        "energy_storage.csv:3: technology: expected one of 'li-ion', 'ultracapacitor', got 'flywheel'" in m
        for m in msgs
    )


def test_cross_reference(data_copy):
    edit_csv(data_copy / "thruster_propellants.csv", 2, "propellant", "Kr")
    msgs = issues_of(data_copy)
    assert any(
        "thruster_propellants.csv:2: propellant: expected a name in propellants.csv, got 'Kr'" in m for m in msgs
    )


def test_liion_needs_degradation(data_copy):
    edit_csv(data_copy / "energy_storage.csv", 2, "deg_B_per_cycle", "")
    assert any(
        "energy_storage.csv:2: deg_B_per_cycle: expected a number for a li-ion unit" in m for m in issues_of(data_copy)
    )


def test_every_violation_is_reported_not_just_the_first(data_copy):
    edit_csv(data_copy / "thrusters.csv", 2, "isp_s", "abc")
    edit_csv(data_copy / "thrusters.csv", 3, "mdot_nom_mg_s", "-1")
    edit_csv(data_copy / "form_factors.csv", 2, "volume_usable_U", "x")
    msgs = issues_of(data_copy)
    assert len(msgs) == 3
    assert {m.split(": ")[1] for m in msgs} == {"isp_s", "mdot_nom_mg_s", "volume_usable_U"}


def test_cli_catalog_check_exit_codes(cli, data_copy):
    code, out, err = cli("catalog", "check", DATA)
    assert code == 0 and "catalog valid" in out
    edit_csv(data_copy / "thrusters.csv", 4, "isp_s", "abc")
    code, out, err = cli("catalog", "check", data_copy)
    assert code == 2
    assert "thrusters.csv:4: isp_s: expected a positive number <= 20000 (s), got 'abc'" in err


def test_bytes_that_are_not_utf8_name_their_line(cli, data_copy):
    """A Latin-1 export or a gzip by mistake, in a catalog file or a scenario: exit 2 with
    the file and the line of the first bad byte, never a traceback."""
    path = data_copy / "thrusters.csv"
    lines = path.read_bytes().split(b"\n")
    lines[2] = lines[2].replace(b"ECR", "ÉCR".encode("latin-1"), 1)
    path.write_bytes(b"\n".join(lines))
    assert any(m.startswith(f"{path}:3: byte 0xc9") and "expected UTF-8 text" in m for m in issues_of(data_copy))
    code, out, err = cli("catalog", "check", data_copy)
    assert code == 2 and "thrusters.csv:3: byte 0xc9" in err and "Traceback" not in err
    good = b"\n".join(lines).replace("ÉCR".encode("latin-1"), b"ECR")
    path.write_bytes(good + b"\x00\n")
    assert any("NUL byte" in m for m in issues_of(data_copy))
    path.write_bytes(good)
    import gzip

    scn = data_copy / "scenarios" / "escape-spiral-10w.toml"
    scn.write_bytes(gzip.compress(scn.read_bytes()))
    code, out, err = cli("catalog", "check", data_copy)
    assert code == 2 and "escape-spiral-10w.toml:1: byte 0x8b" in err and "Traceback" not in err


def test_line_numbers_count_physical_lines_after_a_multiline_cell(data_copy):
    """A quoted cell holding a newline: a later error still names its own physical line."""
    path = data_copy / "thrusters.csv"
    rows = list(csv.reader(path.open(newline="")))
    src = rows[0].index("source")
    rows[1][src] = rows[1][src] + "\nsecond line of the note"
    rows[3][rows[0].index("isp_s")] = "abc"
    with path.open("w", newline="") as fh:
        csv.writer(fh).writerows(rows)
    # header 1, row 2 spans lines 2-3, row 3 is line 4, row 4 is line 5
    assert any(m.startswith(f"{path}:5: isp_s: expected a positive number") for m in issues_of(data_copy))


def test_a_missing_key_column_or_a_short_row_is_a_schema_error(cli, data_copy):
    """The `name` column removed from thrusters.csv is a missing column (exit 2, no
    traceback from the tables that refer to it); a row one cell short is refused like a row
    one cell long."""
    path = data_copy / "thrusters.csv"
    rows = list(csv.reader(path.open(newline="")))
    good = [list(r) for r in rows]
    i = rows[0].index("name")
    with path.open("w", newline="") as fh:
        csv.writer(fh).writerows([r[:i] + r[i + 1 :] for r in rows])
    code, _, err = cli("catalog", "check", data_copy)
    assert code == 2 and "thrusters.csv:1: name: missing column" in err and "Traceback" not in err
    good[3] = good[3][:-1]
    with path.open("w", newline="") as fh:
        csv.writer(fh).writerows(good)
    n = len(good[0])
    assert any(m.endswith(f"thrusters.csv:4: expected {n} cells, got {n - 1}") for m in issues_of(data_copy))


def test_cross_column_rules(data_copy):
    """A thruster's minimum, nominal and maximum power may not decrease, nor a form factor's
    waiver limit fall below its standard limit."""
    edit_csv(data_copy / "thrusters.csv", 2, "power_min_W", "400")
    edit_csv(data_copy / "form_factors.csv", 2, "mass_max_waiver_kg", "4")
    msgs = issues_of(data_copy)
    assert any(m.endswith("thrusters.csv:2: power_nom_W: expected at least power_min_W (400), got 10") for m in msgs)
    assert any(
        m.endswith("form_factors.csv:2: mass_max_waiver_kg: expected at least mass_max_kg (5), got 4") for m in msgs
    )


def test_numbers_no_real_part_has_are_refused(data_copy):
    """A typing slip far outside any small spacecraft's parts: a 1e300 kg
    component, a mass flow per power of 1.8e308, a depth of discharge of 1e-9."""
    edit_csv(data_copy / "components.csv", 3, "mass_kg", "1e300")
    edit_csv(data_copy / "thruster_propellants.csv", 2, "delta_mg_per_Ws", "1.8e308")
    edit_csv(data_copy / "energy_storage.csv", 2, "max_dod", "1e-9")
    msgs = issues_of(data_copy)
    assert any(m.endswith("components.csv:3: mass_kg: expected a number in [0, 500] (kg), got '1e300'") for m in msgs)
    assert any(
        m.endswith(
            "thruster_propellants.csv:2: delta_mg_per_Ws: expected a positive number <= 10 (mg/(W s)), got '1.8e308'"
        )
        for m in msgs
    )
    assert any(m.endswith("energy_storage.csv:2: max_dod: expected a number in [0.01, 1], got '1e-9'") for m in msgs)


def test_a_catalog_file_reads_into_a_typed_frame_indexed_by_its_lines(data_copy):
    """read_frame: the schema's columns in order, typed values, the index the file line a
    record starts on (after a two-line cell), and a refused cell None with its row not ok."""
    path = data_copy / "thrusters.csv"
    rows = list(csv.reader(path.open(newline="")))
    header = rows[0]
    rows[1][header.index("source")] += "\nsecond line"
    rows[2][header.index("isp_s")] = "abc"
    with path.open("w", newline="") as fh:
        csv.writer(fh).writerows(rows)
    frame, ok, issues = read_frame(path, THRUSTERS)
    assert list(frame.columns) == [c.name for c in THRUSTERS.columns]
    assert frame.index.name == "line" and list(frame.index[:3]) == [2, 4, 5]
    assert frame.loc[2, "name"] == rows[1][header.index("name")]
    assert frame.loc[2, "source"].endswith("\nsecond line")
    assert isinstance(frame.loc[5, "isp_s"], float) and frame.loc[5, "isp_s"] == float(rows[3][header.index("isp_s")])
    assert frame.loc[4, "isp_s"] is None and not ok[4] and ok[2] and ok[5]
    assert [str(i) for i in issues] == [f"{path}:4: isp_s: expected a positive number <= 20000 (s), got 'abc'"]


def test_numbers_are_ascii_numbers_and_physical(data_copy):
    """The forms a CSV user writes are read (a leading sign, an exponent, a bare point); other
    scripts' digits, which Python's float() would read, and underscores are refused with the
    reason; an ionization energy of 1.8e308 eV is beyond any element's."""
    edit_csv(data_copy / "thrusters.csv", 2, "isp_s", "+1.01e3")
    edit_csv(data_copy / "propellants.csv", 2, "ionization_energy_eV", "1.8e308")
    edit_csv(data_copy / "propellants.csv", 3, "atomic_mass_u", "\u0661\u0663\u0661")  # Arabic-Indic 131
    edit_csv(data_copy / "form_factors.csv", 2, "mass_max_kg", "\uff14")  # full-width 4
    edit_csv(data_copy / "launch_vehicles.csv", 2, "leo_capacity_kg", "1_000")
    msgs = issues_of(data_copy)
    assert not any("thrusters.csv:2:" in m for m in msgs), msgs
    assert any(
        m.endswith("propellants.csv:2: ionization_energy_eV: expected a positive number <= 30 (eV), got '1.8e308'")
        for m in msgs
    ), msgs
    assert any("propellants.csv:3: atomic_mass_u:" in m and "(digits 0-9 only)" in m for m in msgs), msgs
    assert any("form_factors.csv:2: mass_max_kg:" in m and "(digits 0-9 only)" in m for m in msgs), msgs
    assert any("launch_vehicles.csv:2: leo_capacity_kg:" in m and "'1_000'" in m for m in msgs), msgs
    from sizing.catalog import load_catalog

    edit_csv(data_copy / "propellants.csv", 2, "ionization_energy_eV", "10.45")
    edit_csv(data_copy / "propellants.csv", 3, "atomic_mass_u", "131")
    edit_csv(data_copy / "form_factors.csv", 2, "mass_max_kg", "4")
    edit_csv(data_copy / "launch_vehicles.csv", 2, "leo_capacity_kg", "1000")
    assert load_catalog(data_copy).thrusters["CAT"].isp_s == 1010.0
