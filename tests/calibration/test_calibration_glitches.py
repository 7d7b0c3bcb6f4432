"""Reference glitches: the mass-trend detector (reference data only) and the robust residual outlier rule."""

import math

import numpy as np
import pandas as pd

from freqmap import calibration as cal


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


def test_residual_outliers_threshold_is_floor_or_k_robust_sigmas():
    r = np.array([0.0, 0.001, -0.001, 0.002, -0.002, 0.5, 0.3])
    use = np.array([True, True, True, True, True, True, False])
    flags, thr = cal.residual_outliers(r, use)
    assert thr == cal.RESIDUAL_FLOOR_HZ  # 4 x 1.4826 x MAD is below the floor here
    assert flags.tolist() == [False, False, False, False, False, True, False]  # the unused point is never flagged
