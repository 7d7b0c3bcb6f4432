"""Crane variant schema: shipped files load, bad files are rejected with messages naming the field."""

import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from freqmap.errors import UnknownNameError, ValidationError
from freqmap.variants import available_cranes, figure_table, load_crane, parse_crane, replace_figure

SHIPPED = ["patu655", "patu655-calibrated", "tj71f100", "tj71f100-calibrated", "tj71f72", "tj71f72-calibrated"]


def _doc(name="tj71f72"):
    from freqmap.paths import CRANES_DIR

    with open(CRANES_DIR / f"{name}.toml", "rb") as fh:
        return tomllib.load(fh)


def test_registry_lists_the_three_variants():
    assert available_cranes() == SHIPPED


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_variant_loads_and_every_figure_has_a_source(name):
    c = load_crane(name)
    rows = figure_table(c)
    assert len(rows) > 50
    for r in rows:
        assert r["source"].strip(), r["field"]
        if r["printed"] is not None:
            assert r["note"], f"{r['field']} corrected without a note"
    # areas follow from the diameters
    cyl = c.lift_cylinder
    assert cyl.piston_area_m2 == pytest.approx(3.141592653589793 / 4 * cyl.bore_diameter_m**2, rel=1e-15)
    assert 0 < cyl.rod_side_area_m2 < cyl.piston_area_m2


def test_unknown_name_lists_valid_names():
    with pytest.raises(UnknownNameError) as ei:
        load_crane("tj99")
    msg = str(ei.value)
    for n in SHIPPED:
        assert n in msg


def test_user_file_by_path(tmp_path):
    src = Path(load_crane("tj71f72").path).read_text()
    p = tmp_path / "my_crane.toml"
    p.write_text(src.replace('name = "tj71f72"', 'name = "my_crane"'))
    assert load_crane(str(p)).name == "my_crane"
    with pytest.raises(UnknownNameError, match="does not exist"):
        load_crane(str(tmp_path / "missing.toml"))


def _set(doc, path, value):
    d = doc
    parts = path.split(".")
    for p in parts[:-1]:
        d = d[p]
    if value is KeyError:
        del d[parts[-1]]
    else:
        d[parts[-1]] = value
    return doc


@pytest.mark.parametrize("path, value, expected", [
    ("lift_boom.mass_kg", {"value": -3.0, "source": "x"}, r"lift_boom\.mass_kg' = -3 kg is outside the allowed range \[1, 10000\] kg"),
    ("lift_boom.mass_kg", 352.0, r"lift_boom\.mass_kg' = 352\.0: every figure must be a table"),
    ("lift_boom.mass_kg", KeyError, r"lift_boom\.mass_kg': missing"),
    ("lift_boom.mass_kg", {"value": "heavy", "source": "x"}, r"lift_boom\.mass_kg' = 'heavy': expected a number"),
    ("lift_boom.mass_kg", {"value": float("nan"), "source": "x"}, r"expected a finite number"),
    ("lift_boom.mass_kg", {"value": 352.0, "source": ""}, r"mass_kg'\.source = '': expected a non-empty string"),
    ("lift_boom.mass_kg", {"value": 352.0, "source": "x", "printed": 1.0}, r"needs a 'note'"),
    ("lift_boom.jib_pin_m", {"value": [3.55], "source": "x"}, r"jib_pin_m' = \[3\.55\]: expected a list of two numbers"),
    ("lift_cylinder.stroke_range_m", {"value": [0.6, 0.2], "source": "x"}, r"min must not exceed max"),
    ("lift_cylinder.rod_diameter_m", {"value": 0.2, "source": "x"}, r"rod_diameter_m' = 0\.2 m must be smaller than bore"),
    ("lift_cylinder.stroke_range_m", {"value": [0.1, 0.9], "source": "x"}, r"must lie within \[0, stroke_max_m"),
    ("hydraulics.trapped_chambers", {"value": "all", "source": "x"}, r"allowed values are \['both', 'piston', 'rod'\]"),
    ("hydraulics.beta_eff_pa", {"value": 1e12, "source": "x"}, r"beta_eff_pa' = 1e\+12 Pa is outside the allowed range"),
    ("four_bar.link_branch", {"value": 0, "source": "x"}, r"expected \+1 or -1"),
    ("lift_boom.colour", {"value": 1, "source": "x"}, r"lift_boom\.colour': unknown field"),
    ("schema_version", "2.0", r"reads major version 1 only"),
    ("gizmo", {}, r"'gizmo': unknown section"),
])
def test_malformed_file_names_field_value_and_allowed(path, value, expected):
    doc = _set(_doc(), path, value)
    with pytest.raises(ValidationError, match=expected):
        parse_crane(doc, origin="bad.toml")


def test_messages_name_the_file():
    doc = _set(_doc(), "tip.gripper_rotator_mass_kg", {"value": -1.0, "source": "x"})
    with pytest.raises(ValidationError, match=r"^bad\.toml: field 'tip\.gripper_rotator_mass_kg'"):
        parse_crane(doc, origin="bad.toml")


def test_invalid_toml_syntax(tmp_path):
    p = tmp_path / "broken.toml"
    p.write_text("schema_version = \n")
    with pytest.raises(ValidationError, match="not valid TOML"):
        load_crane(str(p))


def test_replace_figure_validates_and_records_override(tj71f72):
    c2 = replace_figure(tj71f72, "hydraulics.beta_eff_pa", 1.0e9)
    assert c2.hydraulics.beta_eff_pa == 1.0e9
    assert tj71f72.hydraulics.beta_eff_pa == 8.0e8  # original untouched
    assert c2.figure("hydraulics.beta_eff_pa").source.startswith("override")
    c3 = replace_figure(tj71f72, "lift_boom.section.ei_n_m2", 3e7)
    assert c3.lift_boom.section.ei_n_m2 == 3e7
    with pytest.raises(ValidationError, match="outside the allowed range"):
        replace_figure(tj71f72, "hydraulics.beta_eff_pa", -1.0)
    with pytest.raises(ValidationError, match="does not exist"):
        replace_figure(tj71f72, "hydraulics.nope", 1.0)


def _cli(*args):
    return subprocess.run([sys.executable, "-c", "from freqmap.cli.app import app; app()", *args],
                          capture_output=True, text=True, timeout=120)


def test_cli_cranes_json_and_show():
    import json

    r = _cli("cranes", "--json")
    assert r.returncode == 0, r.stderr
    assert [c["name"] for c in json.loads(r.stdout)["cranes"]] == SHIPPED
    r = _cli("show", "tj71f72", "--json")
    assert r.returncode == 0, r.stderr
    figs = {f["field"]: f for f in json.loads(r.stdout)["figures"]}
    assert figs["pillar.lift_cylinder_pin_m"]["printed"] == [0.192, 0.6]
    assert figs["lift_boom.mass_kg"]["unit"] == "kg"


def test_cli_bad_input_one_line_error_exit_2():
    r = _cli("show", "nosuch")
    assert r.returncode == 2
    assert r.stderr.strip().count("\n") == 0 and r.stderr.startswith("error: unknown crane 'nosuch'")
    assert "Traceback" not in r.stderr


def test_cli_usage_errors_print_usage_not_a_traceback():
    r = _cli()
    assert "Usage:" in r.stdout + r.stderr and "Traceback" not in r.stderr
    r = _cli("show", "tj71f72", "--bogus")
    assert r.returncode == 2 and "No such option" in r.stderr and "Traceback" not in r.stderr
