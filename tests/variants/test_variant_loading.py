"""Variant loading: shipped files load, bad files are rejected with messages naming the field; plausible
ranges and the ``[calibration]`` table are checked against the figures."""

import tomllib

import pytest

from freqmap.errors import ValidationError
from freqmap.paths import CRANES_DIR
from freqmap.variants import figure_table, load_crane, parse_crane

SHIPPED = ["patu655", "patu655-calibrated", "tj71f100", "tj71f100-calibrated", "tj71f72", "tj71f72-calibrated"]


def _doc(name="tj71f72"):
    with open(CRANES_DIR / f"{name}.toml", "rb") as fh:
        return tomllib.load(fh)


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


def test_plausible_ranges_load_and_are_validated():
    c = load_crane("tj71f72")
    fig = c.figure("hydraulics.beta_eff_pa")
    assert fig.plausible == (5.0e8, 1.5e9)
    assert "plausible" in fig.note
    doc = _doc()
    doc["hydraulics"]["beta_eff_pa"]["plausible"] = [1.0e9, 1.5e9]  # value 8e8 outside
    with pytest.raises(ValidationError, match=r"hydraulics.beta_eff_pa.*outside its stated plausible range"):
        parse_crane(doc)
    doc = _doc()
    doc["hydraulics"]["beta_eff_pa"]["plausible"] = [1.5e9, 5.0e8]
    with pytest.raises(ValidationError, match="lo must be below hi"):
        parse_crane(doc)
    doc = _doc()
    doc["hydraulics"]["beta_eff_pa"]["plausible"] = [5.0e8, 3.0e9]  # above the field's hard range
    with pytest.raises(ValidationError, match=r"plausible\[1\].*outside the allowed range"):
        parse_crane(doc)
    doc = _doc()
    del doc["hydraulics"]["beta_eff_pa"]["note"]
    with pytest.raises(ValidationError, match="needs a 'note'"):
        parse_crane(doc)
    doc = _doc()
    doc["lift_boom"]["jib_pin_m"]["plausible"] = [0.0, 1.0]
    doc["lift_boom"]["jib_pin_m"]["note"] = "x"
    with pytest.raises(ValidationError, match="only allowed on scalar figures"):
        parse_crane(doc)


def test_calibration_section_is_checked_against_the_figures():
    doc = _doc()
    doc["calibration"] = {"reference": "thesis Appendix A", "date": "2024-01-01", "method": "test",
                          "parameters": {"hydraulics.beta_eff_pa": {"prior": 8e8, "fitted": 8e8}}}
    c = parse_crane(doc)
    assert c.calibration["parameters"]["hydraulics.beta_eff_pa"]["fitted"] == 8e8
    doc["calibration"]["parameters"]["hydraulics.beta_eff_pa"]["fitted"] = 9e8
    with pytest.raises(ValidationError, match="differs from the figure's value"):
        parse_crane(doc)
    doc["calibration"]["parameters"] = {"hydraulics.nope": {"prior": 1.0, "fitted": 1.0}}
    with pytest.raises(ValidationError, match="no such figure"):
        parse_crane(doc)
    del doc["calibration"]["date"]
    with pytest.raises(ValidationError, match=r"calibration.date.*missing"):
        parse_crane(doc)
