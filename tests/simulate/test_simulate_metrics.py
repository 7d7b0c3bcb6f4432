"""Metrics of freqmap.simulate against analytic signals (damped sinusoid, exponential, first-order rise).

References: closed forms and scipy.integrate.quad of the analytic signal (independent of the sampled code).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad

from freqmap.simulate import (
    command_stop_s,
    highpass,
    peak_to_peak,
    rms,
    run_metrics,
    settled_value,
    settling_time_s,
    time_to_fraction_s,
)
from freqmap.simulate.loop import RECORD_FIELDS

H = 1e-3
F_HZ, ZETA, AMP = 1.5, 0.05, 2.0
SIGMA = ZETA * 2 * math.pi * F_HZ
WD = 2 * math.pi * F_HZ * math.sqrt(1 - ZETA**2)


def _ring(t):
    return AMP * np.exp(-SIGMA * t) * np.sin(WD * t)


def test_rms_of_a_damped_sinusoid_is_the_integral():
    t = np.arange(0.0, 10.0 + H / 2, H)
    exact = math.sqrt(quad(lambda s: float(_ring(np.array(s))) ** 2, 0.0, 10.0, limit=400)[0] / 10.0)
    assert rms(_ring(t)) == pytest.approx(exact, rel=2e-3)
    assert rms(np.full(10, 3.0)) == 3.0 and peak_to_peak(np.array([1.0, -2.0, 0.5])) == 3.0


def test_settling_of_an_exponential_is_ln20_over_sigma():
    t = np.arange(0.0, 30.0, H)
    assert settling_time_s(t, 5.0 * np.exp(-SIGMA * t)) == pytest.approx(math.log(20.0) / SIGMA, abs=2 * H)


def test_settling_of_a_damped_sinusoid_lies_within_half_a_period_of_the_envelope():
    """|dev| stays below 5 % of its peak after the envelope crossing; the last excursion above is at most
    half a period before it (the peak magnitude is the first peak, slightly below AMP)."""
    t = np.arange(0.0, 30.0, H)
    x = _ring(t)
    peak = np.abs(x).max()
    t_env = math.log(AMP / (0.05 * peak)) / SIGMA
    ts = settling_time_s(t, x)
    assert t_env - 0.5 / F_HZ - H <= ts <= t_env + H


def test_settled_value_and_time_to_95_percent_of_a_first_order_rise():
    tau = 0.4
    t = np.arange(0.0, 8.0, H)
    x = 0.3 + 0.2 * np.clip(1 - np.exp(-(t - 1.0) / tau), 0.0, None)
    assert settled_value(x) == pytest.approx(0.5, abs=1e-4)
    assert time_to_fraction_s(t, x, 1.0) == pytest.approx(tau * math.log(20.0), abs=2 * H)


def test_highpass_passes_f1_and_removes_a_slow_change():
    """filtfilt of a 2nd-order Butterworth at fc = 0.5 f: gain |H|^2 = (f/fc)^4 / (1 + (f/fc)^4) = 16/17."""
    t = np.arange(0.0, 40.0, H)
    y = highpass(np.sin(2 * math.pi * F_HZ * t), H, 0.5 * F_HZ)
    mid = slice(len(t) // 4, 3 * len(t) // 4)
    assert rms(y[mid]) == pytest.approx(16.0 / 17.0 / math.sqrt(2.0), rel=2e-3)
    slow = 1e6 * np.tanh((t - 20.0) / 3.0)  # a quasi-static pressure change over seconds (0.05 Hz)
    assert rms(highpass(slow, H, 0.5 * F_HZ)[mid]) < 2e-3 * rms(slow[mid] - slow[mid].mean())


def _series(n_s=12.0, stop=2.0):
    t = np.arange(0.0, n_s, 0.01)
    s = {k: np.zeros_like(t) for k in RECORD_FIELDS}
    s["time_s"] = t
    s["joystick_lift_v"] = np.where((t >= 0.5) & (t < stop), 5.0, 0.0)
    s["lift_valve_v"] = s["joystick_lift_v"].copy()
    after = np.clip(t - stop, 0.0, None)
    s["lift_pressure_a_pa"] = 7e6 + np.where(t >= stop, 1e6 * np.exp(-SIGMA * after) * np.sin(WD * after), 0.0)
    s["tip_acceleration_y_m_s2"] = np.where(t >= stop, _ring(after), 0.0)
    s["tip_y_m"] = 1.0 + np.where(t >= stop, 0.01 * np.exp(-SIGMA * after) * np.sin(WD * after), 0.0)
    s["lift_stroke_m"] = 0.3 + 0.1 * np.clip((t - 0.5) / 1.5, 0.0, 1.0)
    s["tip_mass_estimate_kg"] = s["f1_map_hz"] = np.full_like(t, math.nan)
    return s


def test_run_metrics_of_a_synthetic_stop():
    s = _series()
    m = run_metrics(s, 10.0, F_HZ)
    assert (m["start_s"], m["stop_s"]) == pytest.approx((0.5, 2.0))
    assert command_stop_s(s["time_s"], s["joystick_lift_v"], s["joystick_jib_v"]) == pytest.approx((0.5, 2.0))
    exact_acc = math.sqrt(quad(lambda u: float(_ring(np.array(u))) ** 2, 0.0, 10.0, limit=400)[0] / 10.0)
    assert m["tip_acceleration_rms_m_s2"] == pytest.approx(exact_acc, rel=5e-3)
    # the pressure ring (1 MPa, same decay) through the high-pass: ~16/17 of the unfiltered vibration RMS
    assert m["lift_pressure_vibration_rms_pa"] == pytest.approx(m["lift_pressure_rms_pa"] * 16 / 17, rel=0.04)
    t1 = math.atan(WD / SIGMA) / WD  # first maximum of e^(-sigma t) sin(wd t); the minimum half a period later
    pp = 0.01 * math.sin(WD * t1) * (math.exp(-SIGMA * t1) + math.exp(-SIGMA * (t1 + math.pi / WD)))
    assert m["residual_tip_pp_m"] == pytest.approx(pp, rel=1e-3)
    assert m["time_to_95pct_stroke_s"] == pytest.approx(0.95 * 1.5, abs=0.011)
    assert m["peak_lift_valve_v"] == 5.0
