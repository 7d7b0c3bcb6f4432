"""Tests of the kinematics-independent part of freqmap.runtime.payload: eq. 3.55-3.57, eq. 4.1-4.2, Figure 4.9."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from freqmap.runtime.payload import RunningAverage, VibrationHold, cylinder_force_n

A1 = 7.854e-3
A2 = 5.391e-3

# ---------------------------------------------------------------------------------------------
# cylinder force, eq. 3.55-3.57
# ---------------------------------------------------------------------------------------------


def test_cylinder_force_equals_eq_3_55_with_3_56():
    p1, p2, v, eta, vmax = 1.1e7, 2.0e6, 0.12, 0.9, 0.3
    f_hyd = A1 * p1 - A2 * p2  # eq. 3.58
    f_mu = f_hyd * (1 - eta) * v / vmax  # eq. 3.56
    expected = f_hyd * eta - f_mu  # eq. 3.55
    got = cylinder_force_n(p1, p2, A1, A2, v, efficiency=eta, max_velocity_m_s=vmax)
    assert isinstance(got, float)
    assert got == pytest.approx(expected, rel=1e-14)
    # eq. 3.57 written out
    assert got == pytest.approx(f_hyd * (1 - v / vmax * (1 / eta - 1)) * eta, rel=1e-14)


def test_cylinder_force_limits():
    f_hyd = A1 * 1e7 - A2 * 1e6
    assert cylinder_force_n(1e7, 1e6, A1, A2, efficiency=1.0, velocity_m_s=0.2) == pytest.approx(f_hyd)  # eq. 3.58
    assert cylinder_force_n(1e7, 1e6, A1, A2, 0.0, efficiency=0.9) == pytest.approx(0.9 * f_hyd)  # at rest
    # friction opposes the motion and is capped at the total losses (|v| >= v_max)
    ext = cylinder_force_n(1e7, 1e6, A1, A2, 5.0, efficiency=0.9, max_velocity_m_s=0.3)
    ret = cylinder_force_n(1e7, 1e6, A1, A2, -5.0, efficiency=0.9, max_velocity_m_s=0.3)
    assert ext == pytest.approx(0.8 * f_hyd)
    assert ret == pytest.approx(1.0 * f_hyd)


def test_cylinder_force_vectorised_matches_scalar():
    rng = np.random.default_rng(0)
    p1 = rng.uniform(0, 2e7, 50)
    p2 = rng.uniform(0, 5e6, 50)
    v = rng.uniform(-0.5, 0.5, 50)
    arr = cylinder_force_n(p1, p2, A1, A2, v)
    assert arr.shape == (50,)
    ref = [cylinder_force_n(float(a), float(b), A1, A2, float(c)) for a, b, c in zip(p1, p2, v, strict=True)]
    np.testing.assert_allclose(arr, ref, rtol=1e-14)
    assert cylinder_force_n(p1, 1e6, A1, A2).shape == (50,)  # broadcasting


@pytest.mark.parametrize(
    "kwargs,match",
    [
        ({"piston_area_m2": 0.0}, "piston_area_m2"),
        ({"rod_side_area_m2": -1e-3}, "rod_side_area_m2"),
        ({"rod_side_area_m2": 1e-2}, "rod_side_area_m2"),
        ({"efficiency": 0.0}, "efficiency"),
        ({"efficiency": 1.2}, "efficiency"),
        ({"max_velocity_m_s": 0.0}, "max_velocity_m_s"),
    ],
)
def test_cylinder_force_rejects_bad_parameters(kwargs, match):
    args = {"piston_area_m2": A1, "rod_side_area_m2": A2} | kwargs
    with pytest.raises(ValueError, match=match):
        cylinder_force_n(1e7, 1e6, **args)


# ---------------------------------------------------------------------------------------------
# running average, eq. 4.1-4.2
# ---------------------------------------------------------------------------------------------


@settings(max_examples=100, deadline=None)
@given(st.integers(1, 60), st.lists(st.floats(-1e4, 1e4), min_size=1, max_size=400), st.floats(-1e3, 1e3))
def test_window_form_is_the_exact_moving_mean(n, values, initial):
    ra = RunningAverage(n, initial)
    hist = [initial] * n
    for v in values:
        out = ra.step(v)
        hist.append(v)
        ref = math.fsum(hist[-n:]) / n
        assert out == pytest.approx(ref, rel=1e-12, abs=1e-9)


def test_window_sum_does_not_drift():
    rng = np.random.default_rng(7)
    n = 100
    ra = RunningAverage(n, 0.0)
    x = np.r_[rng.uniform(0, 1e6, 100_000), rng.uniform(0, 1, 10 * n)]  # big values, then small ones
    for v in x.tolist():
        out = ra.step(v)
    assert out == pytest.approx(np.mean(x[-n:]), rel=1e-12)


def test_thesis_form_is_exponential_not_window_mean():
    """Eq. 4.1 as printed subtracts m_avg, not the oldest sample: a first-order average with tau ~ N."""
    n = 50
    win = RunningAverage(n, 0.0, form="window")
    the = RunningAverage(n, 0.0, form="thesis")
    yw = [win.step(1.0) for _ in range(3 * n)]
    yt = [the.step(1.0) for _ in range(3 * n)]
    # window: exact ramp, arrives after N samples
    np.testing.assert_allclose(yw[:n], np.arange(1, n + 1) / n, rtol=1e-14)
    assert yw[n - 1] == 1.0 and yw[-1] == 1.0
    # thesis: m_k = 1 - (1 - 1/N)^k; 63 % after N samples, 95 % after 3 N
    k = np.arange(1, 3 * n + 1)
    np.testing.assert_allclose(yt, 1 - (1 - 1 / n) ** k, rtol=1e-12)
    assert yt[n - 1] == pytest.approx(1 - math.exp(-1), abs=0.005)
    assert yt[-1] < 0.96
    # an impulse: the window forgets it after N samples exactly, the thesis form never quite does
    win.reset(0.0)
    the.reset(0.0)
    win.step(1000.0)
    the.step(1000.0)
    for _ in range(n):
        a = win.step(0.0)
        b = the.step(0.0)
    assert a == 0.0
    assert b == pytest.approx(1000.0 / n * (1 - 1 / n) ** n, rel=1e-12)


def test_running_average_from_duration_and_errors():
    ra = RunningAverage.from_duration(0.05, 0.001, 200.0)
    assert ra.n_samples == 50 and ra.value_kg == 200.0
    with pytest.raises(ValueError, match="n_samples"):
        RunningAverage(0, 0.0)
    with pytest.raises(ValueError, match="n_samples"):
        RunningAverage(2.5, 0.0)
    with pytest.raises(ValueError, match="form"):
        RunningAverage(5, 0.0, form="ewma")
    with pytest.raises(ValueError, match="mass_kg"):
        ra.step(float("nan"))


# ---------------------------------------------------------------------------------------------
# vibration hold, Figure 4.9
# ---------------------------------------------------------------------------------------------


def test_vibration_hold_passes_quiet_and_holds_vibrating():
    h = 0.001
    vh = VibrationHold(h, limit_n=20e3, window_s=1.0, raise_while_holding=False)  # the plain Figure 4.9 logic
    t = np.arange(6000) * h
    # 0-2 s quiet (5 kN amplitude), 2-4 s vibrating at 1.5 Hz with 40 kN amplitude, then quiet again
    amp = np.where((t >= 2.0) & (t < 4.0), 40e3, 5e3)
    force = 1.0e5 + amp * np.sin(2 * np.pi * 1.5 * t)
    mass = 200.0 + np.arange(6000) * 0.01  # every estimate distinct
    out = [vh.step(m, f) for m, f in zip(mass, force, strict=True)]
    m_out = np.array([o[0] for o in out])
    hold = np.array([o[1] for o in out])
    assert not hold[t < 2.0].any()
    np.testing.assert_array_equal(m_out[t < 2.0], mass[t < 2.0])
    first = int(np.argmax(hold))
    # it holds as soon as the amplitude over the window passes 20 kN (within the first 1.5 Hz quarter period)
    assert 2.0 <= t[first] < 2.0 + 1 / (1.5 * 4) + 0.02
    held = m_out[first]
    assert held == mass[first - 1]
    # the whole vibrating interval (after the onset) is held at one value: no release at zero crossings
    seg = (t >= t[first]) & (t < 4.0)
    assert hold[seg].all() and np.all(m_out[seg] == held)
    # released at most one window after the vibration stops, then new values pass
    assert not hold[t >= 5.0 + 2 * h].any()
    np.testing.assert_array_equal(m_out[t >= 5.0 + 2 * h], mass[t >= 5.0 + 2 * h])


def test_vibration_measure_is_half_peak_to_peak_over_window():
    h = 0.01
    vh = VibrationHold(h, window_s=0.1)  # 10 samples
    rng = np.random.default_rng(3)
    f = rng.uniform(-1e5, 1e5, 500)
    for k, v in enumerate(f):
        vh.step(1.0, v)
        w = f[max(0, k - 9) : k + 1]
        assert vh.vibration_n == pytest.approx(0.5 * (w.max() - w.min()), rel=1e-15)


@settings(max_examples=100, deadline=None)
@given(st.integers(1, 30), st.lists(st.floats(-1e6, 1e6), min_size=1, max_size=300))
def test_sliding_peak_to_peak_property(w, forces):
    vh = VibrationHold(0.01, window_s=w * 0.01, limit_n=1.0)
    for k, f in enumerate(forces):
        m, holding = vh.step(float(k), f)
        win = forces[max(0, k - w + 1) : k + 1]
        vib = 0.5 * (max(win) - min(win))
        assert vh.vibration_n == pytest.approx(vib, rel=1e-12, abs=1e-9)
        assert holding == (vib > 1.0 and k > 0)
        if not holding:
            assert m == float(k)


def test_vibration_hold_load_step_holds_one_window_then_tracks():
    h = 0.01
    vh = VibrationHold(h, limit_n=20e3, window_s=0.5, raise_while_holding=False)
    outs = [vh.step(100.0, 5e4) for _ in range(100)]
    assert outs[-1] == (100.0, False)
    # pick-up: force steps by 60 kN (amplitude 30 kN > 20 kN): holds for one window
    res = [vh.step(300.0, 1.1e5) for _ in range(100)]
    held = [r for r in res if r[1]]
    assert len(held) == 49 and all(r[0] == 100.0 for r in held)
    assert res[-1] == (300.0, False)
    # a small step (10 kN) passes immediately
    assert vh.step(320.0, 1.2e5) == (320.0, False)


def test_vibration_hold_initial_value_and_errors():
    vh = VibrationHold(0.01, initial_kg=150.0, window_s=0.05, raise_while_holding=False)
    assert vh.mass_kg == 150.0
    assert vh.step(100.0, 0.0) == (100.0, False)  # one-sample window: amplitude 0
    assert vh.step(999.0, 1e6) == (100.0, True)
    vh.reset()
    assert vh.mass_kg == 150.0
    with pytest.raises(ValueError, match="limit_n"):
        VibrationHold(0.01, limit_n=0.0)
    with pytest.raises(ValueError, match="window_s"):
        VibrationHold(0.01, window_s=0.001)
    with pytest.raises(ValueError, match="sample_time_s"):
        VibrationHold(0.0)
    with pytest.raises(ValueError, match="force_n"):
        vh.step(1.0, float("inf"))
    with pytest.raises(ValueError, match="mass_estimate_kg"):
        vh.step(float("nan"), 1.0)


def test_vibration_hold_is_safe_side_on_pick_up_and_release():
    """Pick-up: the held value rises towards the new (heavier) mean; release: the heavier value is held."""
    from freqmap.runtime.payload import VibrationHold

    h = 0.01
    t = np.arange(0, 6, h)
    m_true = np.where(t < 1.0, 225.0, np.where(t < 4.0, 600.0, 225.0))
    # estimates and force oscillate after each load change (2 Hz, decaying)
    osc = np.exp(-np.maximum(t - 1.0, 0) / 0.8) * (t >= 1.0) + np.exp(-np.maximum(t - 4.0, 0) / 0.8) * (t >= 4.0)
    wave = np.sin(2 * np.pi * 2.0 * t)
    m_est = m_true + 300.0 * osc * wave
    force = 5e4 + 300.0 * m_true + 6e4 * osc * wave
    safe = VibrationHold(h, initial_kg=225.0)
    plain = VibrationHold(h, initial_kg=225.0, raise_while_holding=False)
    out_safe = np.array([safe.step(m, f)[0] for m, f in zip(m_est, force, strict=True)])
    out_plain = np.array([plain.step(m, f)[0] for m, f in zip(m_est, force, strict=True)])
    i = int(2.2 / h)  # 1.2 s after pick-up, still vibrating
    assert out_plain[i] < 300.0            # the plain hold keeps the pre-pick-up (too light) value
    assert out_safe[i] > 500.0             # the safe hold has moved to the heavier window mean
    during_release = (t > 4.0) & (t < 4.6)
    assert np.all(out_safe[during_release] >= out_plain[during_release] - 1e-9)
    assert np.all(out_safe[during_release] > 400.0)  # never lighter than the truth during the release swing
