"""Calibration machinery on a cheap Exudyn problem (12 points, 1 parameter, in-process): the fit recovers a known
parameter, flags an injected glitch, predicts held-out masses, writes a variant that loads; the CLI on the same.

Tolerances are stated at each assertion. The synthetic problems generate their reference with the model itself
at known parameter values, so the calibration must recover them (to the optimiser tolerance).
"""

import json
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from freqmap import calibration as cal
from freqmap.variants import load_crane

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


@pytest.mark.slow
def test_cli_calibrate_small_problem(synthetic, tmp_path):
    ref, _ = synthetic
    csv = tmp_path / "ref.csv"
    ref.assign(crane="tj71f72", status="ok").to_csv(csv, index=False)
    target = tmp_path / "mine-calibrated.toml"
    r = subprocess.run([sys.executable, "-c", "from freqmap.cli.main import app; app()", "calibrate", "--crane", "tj71f72",
                        "-p", "hydraulics.beta_eff_pa", "--reference", str(csv), "--trapped", "file",
                        "--holdout-mass", "800", "--workers", "1", "--max-nfev", "12", "--variant-file", str(target),
                        "--out", str(tmp_path / "rep"), "--json"], capture_output=True, text=True, timeout=180)
    assert r.returncode == 0, r.stderr[-2000:]
    doc = json.loads(r.stdout)
    beta = [p for p in doc["result"]["parameters"] if p["path"] == "hydraulics.beta_eff_pa"][0]
    assert beta["fitted"] == pytest.approx(TRUE_BETA, rel=2e-3)
    assert doc["holdout"]["holdout_masses_kg"] == [800.0] and doc["holdout"]["holdout_all"]["rms_hz"] < 2e-3
    assert load_crane(str(target)).hydraulics.beta_eff_pa == pytest.approx(beta["fitted"], rel=1e-12)
    assert (tmp_path / "rep" / "residual_maps.png").is_file()
    bad = subprocess.run([sys.executable, "-c", "from freqmap.cli.main import app; app()", "calibrate", "--crane", "tj71f72",
                          "-p", "lift_boom.mass_kg", "--no-write"], capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2 and "no plausible range" in bad.stderr
