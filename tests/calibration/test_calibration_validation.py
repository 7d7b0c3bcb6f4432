"""The shipped calibrated TJ71F72 against thesis Appendix A (100 points, one evaluation)."""

import pytest

from freqmap import calibration as cal
from freqmap.variants import figure_value, load_crane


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
