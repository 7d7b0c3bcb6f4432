"""Variant writing: figure overrides in memory, the TOML emitter round trip, calibrated documents and files."""

import tomllib

import pytest

from freqmap.errors import ValidationError
from freqmap.paths import CRANES_DIR
from freqmap.variants import (
    available_cranes,
    calibrated_document,
    dump_variant,
    load_crane,
    read_document,
    render_variant,
    replace_figure,
)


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


@pytest.mark.parametrize("name", available_cranes())
def test_dump_variant_reads_back_to_the_same_document(name):
    doc = read_document(CRANES_DIR / f"{name}.toml")
    assert tomllib.loads(dump_variant(doc, "a header\nof two lines")) == doc


def test_calibrated_document_and_render_variant(tmp_path):
    src = read_document(CRANES_DIR / "tj71f72.toml")
    cal = {"reference": "test", "date": "2024-01-01", "method": "by hand",
           "parameters": {"hydraulics.beta_eff_pa": {"prior": 8e8, "fitted": 9e8}}}
    doc = calibrated_document(src, name="mine-calibrated", description="d",
                              figures={"hydraulics.beta_eff_pa": {"value": 9e8, "source": "fitted", "printed": None}},
                              calibration=cal)
    assert src["hydraulics"]["beta_eff_pa"]["value"] == 8e8  # the source is not changed
    assert doc["meta"]["title"].endswith(" (calibrated)") and list(doc)[-1] == "calibration"
    text = render_variant(doc, origin="mine-calibrated.toml", header="generated")
    assert text.startswith("# generated\n")
    p = tmp_path / "mine-calibrated.toml"
    p.write_text(text)
    c = load_crane(str(p))
    assert c.name == "mine-calibrated" and c.hydraulics.beta_eff_pa == 9e8
    assert c.figure("hydraulics.beta_eff_pa").source == "fitted"
    doc["calibration"]["parameters"]["hydraulics.beta_eff_pa"]["fitted"] = 1e9  # disagrees with the figure
    with pytest.raises(ValidationError, match=r"^bad\.toml: .*differs from the figure's value"):
        render_variant(doc, origin="bad.toml")
