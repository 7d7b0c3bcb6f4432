"""`freqmap identify`: stops, damped-sinusoid fits with uncertainties, the map error, on synthetic logs.

Synthetic lift pressure after each stop: p0 + drift + A e^{-zeta w t} cos(w_d t + phi) + white noise of a
stated fraction of A, 4 s windows at 1 kHz. Tolerances: f within 0.3 % and 4 standard errors, zeta within
10 % (relative) and 4 standard errors; measured errors are below 0.05 % and 3 % at 10 % noise.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from freqmap.paths import MAPS_DIR
from freqmap.runtime import FrequencyMap
from freqmap.tune.identify import IdentifyOptions, find_stops, fit_ringing, identify_log
from freqmap.variants import load_crane

COEFFS = MAPS_DIR / "patu655-appendix-a.json"


@pytest.mark.parametrize("f, zeta, noise", [(1.2, 0.02, 0.05), (2.5, 0.05, 0.1), (0.9, 0.01, 0.2), (3.8, 0.03, 0.1)])
def test_fit_recovers_frequency_and_damping(f, zeta, noise):
    rng = np.random.default_rng(7)
    h = 1e-3
    t = np.arange(0, 4, h)
    w = 2 * math.pi * f
    y = (1.2e7 + 4e4 * t + 1e5 * np.exp(-zeta * w * t) * np.cos(w * math.sqrt(1 - zeta ** 2) * t + 0.4)
         + noise * 1e5 * rng.standard_normal(t.size))
    r = fit_ringing(t, y)
    assert r is not None
    assert abs(r.f_hz - f) <= max(4 * r.f_std_hz, 1e-9) and abs(r.f_hz - f) < 3e-3 * f
    assert abs(r.zeta - zeta) <= max(4 * r.zeta_std, 1e-9) and abs(r.zeta - zeta) < 0.1 * zeta


def test_find_stops():
    h = 0.01
    cmd = np.r_[np.zeros(10), np.full(50, 3.0), np.zeros(100), np.full(5, 2.0), np.zeros(30), np.full(40, -4.0),
                np.zeros(20)]
    stops = find_stops(cmd, h, IdentifyOptions(min_active_s=0.2))
    assert [s for s, _e in stops] == [60, 235]  # the 0.05 s blip is no stop
    assert stops[0][1] == 160


def _synthetic_log(path, fmap, poses, f_true, zeta=0.02, noise=0.05, h=1e-3):
    """Three lift motions and stops at the given (X, Y, m); the pressure rings at f_true after each stop."""
    rng = np.random.default_rng(3)
    cols = {k: [] for k in ("time_s", "joystick_lift_v", "lift_stroke_m", "jib_stroke_m", "tip_mass_kg",
                            "lift_pressure_a_pa")}
    t0 = 0.0
    for (x, y, m), f in zip(poses, f_true, strict=True):
        n_on, n_off = 1000, 5000
        tt = t0 + np.arange(n_on + n_off) * h
        ring_t = np.arange(n_off) * h
        w = 2 * math.pi * f
        ring = 2e5 * np.exp(-zeta * w * ring_t) * np.cos(w * math.sqrt(1 - zeta ** 2) * ring_t)
        p = np.r_[np.full(n_on, 1.3e7), 1.1e7 + ring] + noise * 2e5 * rng.standard_normal(n_on + n_off)
        cols["time_s"] += list(tt)
        cols["joystick_lift_v"] += [5.0] * n_on + [0.0] * n_off
        cols["lift_stroke_m"] += [x] * (n_on + n_off)
        cols["jib_stroke_m"] += [y] * (n_on + n_off)
        cols["tip_mass_kg"] += [m] * (n_on + n_off)
        cols["lift_pressure_a_pa"] += list(p)
        t0 = tt[-1] + h
    pd.DataFrame(cols).to_csv(path, index=False)


def test_identify_log_measures_the_map_error(tmp_path):
    fmap = FrequencyMap.load(COEFFS)
    crane = load_crane("patu655")
    poses = [(0.1, 0.05, 0.0), (0.2, 0.1, 200.0), (0.3, 0.15, 400.0)]
    f_map = [fmap.lowest_frequency_hz(x, y, m) for x, y, m in poses]
    true_rel = [0.05, -0.03, 0.10]  # the crane rings this much below / above the map
    f_true = [fm / (1 + e) for fm, e in zip(f_map, true_rel, strict=True)]
    log = tmp_path / "log.csv"
    _synthetic_log(log, fmap, poses, f_true)
    res = identify_log(fmap, crane, log, IdentifyOptions(window_s=4.0))
    assert res["summary"]["used"] == 3
    for s, fm, ft, e in zip(res["stops"], f_map, f_true, true_rel, strict=True):
        assert s["f_map_hz"] == pytest.approx(fm, rel=1e-12)
        assert s["f_hz"] == pytest.approx(ft, rel=3e-3)
        assert s["relative_error"] == pytest.approx(e, abs=4e-3)
        assert s["zeta"] == pytest.approx(0.02, rel=0.1)


def test_tune_with_a_log_uses_the_measured_error(tmp_path):
    """`freqmap tune --log`: the relative errors measured at the stops replace the model-based error."""
    from freqmap.paths import REFERENCE_DIR
    from freqmap.tune.run import TuneInputs, run_tune

    fmap = FrequencyMap.load(COEFFS)
    crane = load_crane("patu655")
    poses = [(0.1, 0.05, 0.0), (0.2, 0.1, 200.0), (0.3, 0.15, 400.0)]
    true_rel = [0.05, -0.03, 0.10]
    f_true = [fmap.lowest_frequency_hz(x, y, m) / (1 + e) for (x, y, m), e in zip(poses, true_rel, strict=True)]
    log = tmp_path / "log.csv"
    _synthetic_log(log, fmap, poses, f_true)
    inputs = TuneInputs(COEFFS, fmap, crane, REFERENCE_DIR / "thesis_appendix_a.csv", tmp_path / "tune")
    doc = run_tune(inputs, ["zvd", "lp25"], log=log, mode_zeta=0.0, design_zeta=0.0)
    assert doc["error_samples_per_point"] == 3 and "measured in a log (3 stops)" in doc["error_model"]
    zvd = next(r for r in doc["table"] if r["candidate"] == "zvd")
    # undamped ZVD at f_design = f (1 + e): V = cos^2(pi / 2 / (1 + e)), worst at e = +10 %
    assert zvd["worst_pct"] == pytest.approx(100 * math.cos(math.pi / 2 / 1.10) ** 2, abs=0.3)
