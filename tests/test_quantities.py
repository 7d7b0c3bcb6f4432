"""Units at the boundary (issue 28, item 1): freqmap.quantities and the commands that use it."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from freqmap.errors import ValidationError
from freqmap.paths import DATA_DIR, REFERENCE_DIR
from freqmap.quantities import (
    PRESSURE_RATING_FACTOR,
    STROKE_MARGIN_FRACTION,
    STROKE_MARGIN_MIN_M,
    check_log_columns,
    check_value,
    convert_units,
    crane_ranges,
    likely_mistake,
)
from freqmap.runtime import controller as C
from freqmap.variants import load_crane

FREQMAP = Path(sys.executable).parent / "freqmap"
LOG = DATA_DIR / "examples" / "tj71f72_step_log.csv"
MAP = DATA_DIR / "maps" / "patu655-appendix-a.json"


@pytest.fixture(scope="module")
def crane():
    return load_crane("tj71f72")


@pytest.fixture(scope="module")
def coeffs_tj71f72(tmp_path_factory) -> Path:
    """A TJ71F72 coefficient file fitted to the thesis's Appendix A (as `freqmap fit ... --crane tj71f72`)."""
    p = tmp_path_factory.mktemp("c") / "tj71f72.json"
    r = _run("fit", REFERENCE_DIR / "thesis_appendix_a.csv", "--crane", "tj71f72", "-o", p)
    assert r.returncode == 0, r.stderr
    return p


def test_ranges_come_from_the_crane(crane):
    r = crane_ranges(crane)
    lo, hi = crane.lift_cylinder.stroke_range_m
    m = max(STROKE_MARGIN_FRACTION * (hi - lo), STROKE_MARGIN_MIN_M)
    assert (r["lift_stroke_m"].lo, r["lift_stroke_m"].hi) == pytest.approx((lo - m, hi + m))
    assert r["lift_pressure_a_pa"].hi == PRESSURE_RATING_FACTOR * crane.hydraulics.supply_pressure_pa
    assert r["tip_mass_kg"].hi == 3 * crane.tip.tip_mass_range_kg[1]
    # the same stroke margin as the runtime controller's glitch rule
    assert (STROKE_MARGIN_FRACTION, STROKE_MARGIN_MIN_M) == (C.STROKE_MARGIN_FRACTION, C._STROKE_MARGIN_MIN_M)


@pytest.mark.parametrize("kind, value, lo, hi, says", [
    ("length", 330.0, 0.1, 0.7, "mm (330 mm = 0.33 m)"),
    ("pressure", 63.0, -1e5, 4.2e7, "bar (63 bar = 6.3e+06 Pa)"),
    ("pressure", 6.3, 1e5, 4.2e7, "bar"),
    ("mass", -300.0, 0.0, 2400.0, "wrong sign"),
    ("mass", 5000.0, 0.0, 2400.0, ""),
])
def test_likely_mistake(kind, value, lo, hi, says):
    got = likely_mistake(kind, value, lo, hi)
    assert (says in got) if says else got == ""


@pytest.mark.parametrize("field, value, parts", [
    ("lift_stroke_m", 330.0, ["lift_stroke_m = 330 m", "plausible range", "looks like mm"]),
    ("tip_mass_kg", 0.225, ["tip_mass_kg = 0.225 kg", "looks like t"]),
    ("tip_mass_kg", -225.0, ["wrong sign", "[0, 2400] kg"]),
    ("jib_stroke_m", float("nan"), ["non-finite"]),
])
def test_check_value_refuses_with_field_value_unit_range_and_mistake(crane, field, value, parts):
    with pytest.raises(ValidationError) as e:
        check_value(crane_ranges(crane)[field], value, origin="--x: ")
    assert all(p in str(e.value) for p in parts), str(e.value)
    assert len(str(e.value).splitlines()) == 1


def test_clamp_passes_implausible_values_on_but_never_a_unit(crane):
    r = crane_ranges(crane)
    assert check_value(r["lift_stroke_m"], 330.0, clamp=True) == 330.0
    with pytest.raises(ValidationError, match="looks like t"):
        check_value(r["tip_mass_kg"], 0.5, clamp=True)


def test_log_columns_in_bar_and_t_are_refused_and_converted_on_request(crane):
    df = pd.read_csv(LOG)
    cols = {c: df[c].to_numpy() for c in ("lift_stroke_m", "jib_stroke_m", "lift_pressure_a_pa", "lift_pressure_b_pa")}
    check_log_columns(cols, crane)  # the shipped log is in SI
    bar = {k: v / 1e5 if k.endswith("_pa") else v for k, v in cols.items()}
    with pytest.raises(ValidationError, match=r"lift_pressure_a_pa.*looks like bar.*--pressure-unit bar"):
        check_log_columns(bar, crane)
    back = convert_units(bar, pressure_unit="bar")
    assert np.allclose(back["lift_pressure_a_pa"], cols["lift_pressure_a_pa"], rtol=1e-12)
    with pytest.raises(ValidationError, match=r"column 'tip_mass_kg' stays below 10 kg.*--mass-unit t"):
        check_log_columns({"tip_mass_kg": np.full(50, 0.3)}, crane)
    mm = dict(cols, lift_stroke_m=cols["lift_stroke_m"] * 1000)
    with pytest.raises(ValidationError, match=r"column 'lift_stroke_m' .*median.*looks like mm"):
        check_log_columns(mm, crane)
    glitch = dict(cols, lift_stroke_m=cols["lift_stroke_m"].copy())
    glitch["lift_stroke_m"][100] = 5.0  # one glitch is the controller's bad sample, not a unit mistake
    assert check_log_columns(glitch, crane)[1] == {"lift_stroke_m": 1}


def _run(*args):
    """The freqmap CLI in-process (the console script's code path, without a 2 s interpreter start)."""
    from freqmap.cli import invoke

    return invoke(*args)


def test_filter_refuses_a_log_in_bar_and_reads_it_with_pressure_unit(coeffs_tj71f72, tmp_path):
    df = pd.read_csv(LOG)
    for c in ("lift_pressure_a_pa", "lift_pressure_b_pa"):
        df[c] = df[c] / 1e5
    log = tmp_path / "bar.csv"
    df.to_csv(log, index=False, float_format="%.17g")
    r = _run("filter", coeffs_tj71f72, log, "-o", tmp_path / "o.csv")
    assert r.returncode == 2 and r.stderr.startswith("error: ") and len(r.stderr.splitlines()) == 1
    assert "looks like bar" in r.stderr and "--pressure-unit bar" in r.stderr
    assert not (tmp_path / "o.csv").exists()
    r = _run("filter", coeffs_tj71f72, log, "-o", tmp_path / "o.csv", "--pressure-unit", "bar")
    assert r.returncode == 0, r.stderr
    r0 = _run("filter", coeffs_tj71f72, LOG, "-o", tmp_path / "ref.csv")
    assert r0.returncode == 0, r0.stderr
    a, b = pd.read_csv(tmp_path / "o.csv"), pd.read_csv(tmp_path / "ref.csv")
    assert np.allclose(a["tip_mass_estimate_kg"], b["tip_mass_estimate_kg"], rtol=1e-9, atol=1e-6)


def test_eval_refuses_strokes_in_mm():
    r = _run("eval", MAP, "--lift-stroke", "330", "--jib-stroke", "323", "--mass", "300")
    assert r.returncode == 2 and len(r.stderr.splitlines()) == 1
    assert r.stderr.startswith("error: --lift-stroke: lift_stroke_m = 330 m") and "looks like mm" in r.stderr
    r = _run("eval", MAP, "--lift-stroke", "330", "--jib-stroke", "323", "--mass", "300", "--clamp", "--json")
    assert r.returncode == 0 and json.loads(r.stdout)["clamped"] is True


def test_variant_figure_in_bar_names_the_unit(tmp_path):
    src = (DATA_DIR / "cranes" / "tj71f72.toml").read_text()
    assert "supply_pressure_pa = { value = 2.1e7" in src
    p = tmp_path / "bar.toml"
    p.write_text(src.replace("supply_pressure_pa = { value = 2.1e7", "supply_pressure_pa = { value = 210"))
    with pytest.raises(ValidationError, match=r"supply_pressure_pa.* = 210 Pa is outside .*looks like bar"):
        load_crane(p)


def test_a_map_in_mm_or_of_another_crane_is_refused_against_the_crane(crane, coeffs_tj71f72, tmp_path):
    from freqmap.quantities import check_box

    d = json.loads(coeffs_tj71f72.read_text())
    box = d["maps"]["vertical"]["validity_box"]
    check_box(box, crane_ranges(crane))
    with pytest.raises(ValidationError, match=r"validity_box.lift_stroke_m = \[185, 610\] m.*looks like mm"):
        check_box(dict(box, lift_stroke_m=[185.0, 610.0]), crane_ranges(crane))
    patu = load_crane("patu655")
    with pytest.raises(ValidationError, match="lies outside the crane's plausible range"):
        check_box(dict(box, tip_mass_kg=[0.0, 3000.0]), crane_ranges(patu))
