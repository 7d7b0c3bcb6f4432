"""Calibration (model updating): schema extension, machinery on a cheap Exudyn problem, shipped calibrated variant.

Tolerances are stated at each assertion. The synthetic problems generate their reference with the model itself
at known parameter values, so the calibration must recover them (to the optimiser tolerance).
"""

import math
import tomllib

import numpy as np
import pandas as pd
import pytest

from freqmap.calibration import calibrate as cal
from freqmap.errors import ValidationError
from freqmap.paths import CRANES_DIR
from freqmap.variants import figure_value, load_crane, parse_crane


def _doc(name="tj71f72"):
    with open(CRANES_DIR / f"{name}.toml", "rb") as fh:
        return tomllib.load(fh)


# --------------------------------------------------------------------------------------------------
# Schema: plausible ranges and [calibration]
# --------------------------------------------------------------------------------------------------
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


def test_resolve_parameters_bounds_log_scale_and_errors():
    c = load_crane("tj71f72")
    ps = cal.resolve_parameters(c, ["hydraulics.beta_eff_pa", "lift_cylinder.dead_volume_piston_m3",
                                    "lift_cylinder.bore_diameter_m"])
    assert [p.log for p in ps] == [False, True, False]  # 3x range linear, 100x range in log10
    assert (ps[1].lo, ps[1].hi) == (1e-4, 1e-2)
    assert ps[1].from_x(ps[1].to_x(6e-4)) == pytest.approx(6e-4, rel=1e-12)
    with pytest.raises(ValidationError, match="no plausible range"):
        cal.resolve_parameters(c, ["lift_boom.mass_kg"])
    with pytest.raises(ValidationError, match="not a scalar"):
        cal.resolve_parameters(c, ["lift_boom.jib_pin_m"], bounds={"lift_boom.jib_pin_m": (0, 1)})
    with pytest.raises(ValidationError, match="outside its bounds"):
        cal.resolve_parameters(c, ["hydraulics.beta_eff_pa"], bounds={"hydraulics.beta_eff_pa": (1e9, 2e9)})
    with pytest.raises(ValidationError, match="is a choice"):
        cal.resolve_parameters(c, ["hydraulics.trapped_chambers"])


def test_mass_trend_detector_finds_an_injected_glitch_and_nothing_on_smooth_data():
    # 1-DOF spring-mass data: 1/f^2 exactly linear in m
    rows = []
    for x in (0.2, 0.4):
        for y in (0.2, 0.5):
            k = 4e5 * (1 + x) * (1 + y)
            for m in (0.0, 200.0, 400.0, 600.0, 800.0):
                rows.append((x, y, 0.0, m, math.sqrt(k / (300.0 + m)) / (2 * math.pi)))
    ref = pd.DataFrame(rows, columns=["lift_stroke_m", "jib_stroke_m", "extension_m", "tip_mass_kg", "f1_hz"])
    assert cal.mass_trend_outliers(ref) == {}
    i = int(ref.index[(ref.lift_stroke_m == 0.4) & (ref.jib_stroke_m == 0.2) & (ref.tip_mass_kg == 400.0)][0])
    ref.loc[i, "f1_hz"] *= 0.7
    found = cal.mass_trend_outliers(ref)
    assert list(found) == [i]
    assert found[i]["deviation_hz"] < 0


# --------------------------------------------------------------------------------------------------
# Machinery on a cheap Exudyn problem (12 points, 1 parameter, in-process)
# --------------------------------------------------------------------------------------------------
TRUE_BETA = 1.1e9


@pytest.fixture(scope="module")
def synthetic():
    pts = pd.DataFrame([(x, y, 0.0, m) for m in (0.0, 400.0, 800.0) for x in (0.185, 0.49) for y in (0.134, 0.59)],
                       columns=["lift_stroke_m", "jib_stroke_m", "extension_m", "tip_mass_kg"])
    with cal.PointPool("tj71f72", pts, workers=1) as pool:
        f_true = pool.evaluate([{"hydraulics.beta_eff_pa": TRUE_BETA}])[0]["f1_hz"]
        f_prior = pool.evaluate([{}])[0]["f1_hz"]
    assert np.all(np.isfinite(f_true))
    ref = pts.assign(f1_hz=f_true)
    return ref, f_prior


def test_calibration_recovers_a_known_parameter_and_flags_an_injected_glitch(synthetic):
    ref, f_prior = synthetic
    ref = ref.copy()
    assert np.sqrt(np.mean((f_prior - ref.f1_hz) ** 2)) > 0.1  # the prior is clearly off
    glitch = 5
    ref.loc[glitch, "f1_hz"] += 0.4
    r = cal.calibrate("tj71f72", ["hydraulics.beta_eff_pa"], reference=ref, workers=1, max_nfev=20)
    assert r.fitted["hydraulics.beta_eff_pa"] == pytest.approx(TRUE_BETA, rel=2e-3)
    assert [int(i) for i in np.flatnonzero(r.points.flagged)] == [glitch]
    assert r.metrics["fit_unflagged"]["rms_hz"] < 1e-3
    assert r.metrics["fit_all"]["max_hz"] == pytest.approx(0.4, abs=2e-3)  # the glitch itself, reported
    se = r.std_error["hydraulics.beta_eff_pa"]
    assert 0 <= se["rel_std_error"] < 1e-2 and not se["at_bound"]
    assert r.correlation.shape == (1, 1)


def test_holdout_masses_are_predicted_and_a_wrong_model_fails_the_check(synthetic):
    ref, _ = synthetic
    r = cal.holdout_validation("tj71f72", ["hydraulics.beta_eff_pa"], [800.0], reference=ref, workers=1, max_nfev=20)
    assert r.fit_masses_kg == [0.0, 400.0] and r.holdout_masses_kg == [800.0]
    assert r.metrics["holdout_all"]["n"] == 4
    assert r.metrics["holdout_all"]["rms_hz"] < 2e-3
    # a reference the model cannot follow: +25 % on the held-out mass -> the held-out error must show it
    bad = ref.copy()
    bad.loc[bad.tip_mass_kg == 800.0, "f1_hz"] *= 1.25
    r2 = cal.holdout_validation("tj71f72", ["hydraulics.beta_eff_pa"], [800.0], reference=bad, workers=1,
                                max_nfev=20)
    assert r2.metrics["holdout_all"]["rms_hz"] > 0.15


def test_written_variant_loads_and_records_the_calibration(synthetic, tmp_path):
    ref, _ = synthetic
    r = cal.calibrate("tj71f72", ["hydraulics.beta_eff_pa"], reference=ref, workers=1, max_nfev=20,
                      fixed={cal.TRAPPED_PATH: "both"}, reference_label="thesis Appendix A (synthetic test data)")
    p = cal.write_calibrated_variant(r, tmp_path / "tj71f72-calibrated.toml")
    c = load_crane(str(p))
    assert c.name == "tj71f72-calibrated"
    assert c.hydraulics.beta_eff_pa == pytest.approx(r.fitted["hydraulics.beta_eff_pa"], rel=1e-12)
    fig = c.figure("hydraulics.beta_eff_pa")
    assert fig.source.startswith("calibrated to thesis Appendix A")
    assert "prior 8e+08 Pa" in fig.note and fig.plausible == (5.0e8, 1.5e9)
    assert c.calibration["parameters"]["hydraulics.beta_eff_pa"]["prior"] == 8.0e8
    assert c.calibration["rms_hz"] == pytest.approx(r.metrics["fit_unflagged"]["rms_hz"])
    files = cal.write_report(tmp_path / "rep", r, variant_path=str(p))
    assert (tmp_path / "rep" / "scatter.png").stat().st_size > 1000
    assert "Fitted parameters" in (tmp_path / "rep" / "report.md").read_text()
    assert files["images"]


# --------------------------------------------------------------------------------------------------
# The shipped calibrated TJ71F72 against thesis Appendix A (100 points, one evaluation)
# --------------------------------------------------------------------------------------------------
def test_shipped_calibrated_tj71f72_reproduces_appendix_a():
    c = load_crane("tj71f72-calibrated")
    assert c.calibration, "no [calibration] table"
    for path, rec in c.calibration["parameters"].items():
        lo, hi = c.figure(path).plausible
        assert lo <= figure_value(c, path) <= hi, path
        assert rec["fitted"] == figure_value(c, path)
    chk = cal.check_against_reference(c)
    print(f"\ntj71f72-calibrated vs Appendix A: unflagged RMS {chk['unflagged']['rms_hz']:.4f} Hz, max "
          f"{chk['unflagged']['max_hz']:.4f} Hz ({chk['unflagged']['n']} points); all RMS {chk['all']['rms_hz']:.4f} Hz")
    assert chk["n_failed"] == 0
    assert chk["n_flagged"] <= 12
    assert chk["unflagged"]["rms_hz"] <= 0.03  # acceptance: RMS <= 0.03 Hz on the unflagged points
    assert chk["unflagged"]["max_hz"] <= 0.10  # acceptance: max <= 0.10 Hz
    # the stored figures are what this evaluation gives (same model, same points)
    assert chk["unflagged"]["rms_hz"] == pytest.approx(c.calibration["rms_hz"], abs=1e-4)


def test_cli_calibrate_small_problem(synthetic, tmp_path):
    import json
    import subprocess
    import sys

    ref, _ = synthetic
    csv = tmp_path / "ref.csv"
    ref.assign(crane="tj71f72", status="ok").to_csv(csv, index=False)
    target = tmp_path / "mine-calibrated.toml"
    r = subprocess.run([sys.executable, "-c", "from freqmap.cli.app import app; app()", "calibrate", "tj71f72",
                        "-p", "hydraulics.beta_eff_pa", "--reference", str(csv), "--trapped", "file",
                        "--holdout-mass", "800", "--workers", "1", "--max-nfev", "12", "-o", str(target),
                        "--out", str(tmp_path / "rep"), "--json"], capture_output=True, text=True, timeout=180)
    assert r.returncode == 0, r.stderr[-2000:]
    doc = json.loads(r.stdout)
    beta = [p for p in doc["result"]["parameters"] if p["path"] == "hydraulics.beta_eff_pa"][0]
    assert beta["fitted"] == pytest.approx(TRUE_BETA, rel=2e-3)
    assert doc["holdout"]["holdout_masses_kg"] == [800.0] and doc["holdout"]["holdout_all"]["rms_hz"] < 2e-3
    assert load_crane(str(target)).hydraulics.beta_eff_pa == pytest.approx(beta["fitted"], rel=1e-12)
    assert (tmp_path / "rep" / "residual_maps.png").is_file()
    bad = subprocess.run([sys.executable, "-c", "from freqmap.cli.app import app; app()", "calibrate", "tj71f72",
                          "-p", "lift_boom.mass_kg", "--no-write"], capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2 and "no plausible range" in bad.stderr
