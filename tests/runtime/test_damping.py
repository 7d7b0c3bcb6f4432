"""Tests of freqmap.runtime.damping (section 3.3): high-pass against scipy, eq. 3.58-3.61 by hand, switching logic."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
import scipy.signal as sg
from hypothesis import given, settings
from hypothesis import strategies as st

from freqmap.runtime.damping import (
    DEFAULT_CUTOFF_HZ,
    HighPass2,
    SemiActiveDamper,
    highpass_tustin_coefficients,
)

A1 = 7.854e-3  # PATU 655 lift cylinder, bore 100 mm (shared/notes)
A2 = 5.391e-3  # rod side, rod 56 mm


def make_damper(**kw):
    args = {"piston_area_m2": A1, "rod_side_area_m2": A2} | kw
    return SemiActiveDamper(0.001, **args)


# ---------------------------------------------------------------------------------------------
# HighPass2
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("cutoff_hz", [0.1, 0.3, 2.0, 7.0])
@pytest.mark.parametrize("zeta", [0.5, 0.707, 1.0])
@pytest.mark.parametrize("h", [0.001, 0.01])
def test_highpass_coefficients_equal_scipy_bilinear(cutoff_hz, zeta, h):
    w = 2 * math.pi * cutoff_hz
    b, a = highpass_tustin_coefficients(w, zeta, h)
    bs, as_ = sg.bilinear([1.0, 0.0, 0.0], [1.0, 2 * zeta * w, w * w], fs=1 / h)
    np.testing.assert_allclose(b, bs / as_[0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(a, as_ / as_[0], rtol=0, atol=1e-12)
    assert abs(np.sum(b)) < 1e-12  # DC gain exactly 0 (numerator 1 - 2 + 1)


@pytest.mark.parametrize("cutoff_hz,h", [(0.3, 0.001), (2.0, 0.01)])
def test_highpass_output_matches_lfilter(cutoff_hz, h):
    rng = np.random.default_rng(5)
    u = 1e5 + 2e4 * rng.standard_normal(4000)  # a force with a large static part
    hp = HighPass2(h, cutoff_hz, initial_input=0.0)
    y = np.array([hp.step(v) for v in u])
    b, a = highpass_tustin_coefficients(2 * math.pi * cutoff_hz, 0.707, h)
    # Poles near z = 1 (w h = 2e-3) amplify rounding: against a 50-digit decimal evaluation both this
    # direct form I and lfilter are off by ~1e-6 N on a 1.3e5 N signal (1e-11 relative).
    ref = sg.lfilter(b, a, u)
    np.testing.assert_allclose(y, ref, rtol=0, atol=1e-10 * np.max(np.abs(ref)))


def test_highpass_steady_input_decays_to_zero_and_reset_is_steady():
    h = 0.001
    hp = HighPass2(h, DEFAULT_CUTOFF_HZ)
    y = np.array([hp.step(5e4) for _ in range(20000)])  # 20 s, ~ 28 time constants 1/(zeta w)
    assert abs(y[0]) == pytest.approx(5e4 * hp._b0 * 1.0, rel=1e-12)  # first sample: b0 * step
    assert abs(y[-1]) < 1e-6 * 5e4
    hp.reset(7e4)
    assert all(hp.step(7e4) == 0.0 for _ in range(100))


def test_highpass_gain_and_phase_at_f1():
    """0.3 Hz Butterworth: gain 0.996 / lead 25 deg at 1 Hz, 1.000 / 5 deg at 4.7 Hz (module docstring)."""
    h = 0.001
    b, a = highpass_tustin_coefficients(2 * math.pi * 0.3, 0.707, h)
    _, resp = sg.freqz(b, a, worN=[1.0, 4.7, 0.1], fs=1 / h)
    assert abs(resp[0]) == pytest.approx(0.996, abs=2e-3)
    assert math.degrees(np.angle(resp[0])) == pytest.approx(25.0, abs=0.5)
    assert abs(resp[1]) == pytest.approx(1.0, abs=1e-3)
    assert math.degrees(np.angle(resp[1])) == pytest.approx(5.2, abs=0.3)
    assert abs(resp[2]) == pytest.approx(0.110, abs=3e-3)


def test_highpass_rejects_bad_arguments():
    with pytest.raises(ValueError, match="cutoff_hz"):
        HighPass2(0.01, 0.0)
    with pytest.raises(ValueError, match="cutoff_hz"):
        HighPass2(0.01, 20.0)  # w h = 1.26 > 0.5
    with pytest.raises(ValueError, match="zeta"):
        HighPass2(0.01, 1.0, zeta=3.0)
    with pytest.raises(ValueError, match="sample_time_s"):
        HighPass2(0.0, 1.0)
    with pytest.raises(ValueError, match="value"):
        HighPass2(0.01, 1.0).step(float("nan"))


# ---------------------------------------------------------------------------------------------
# SemiActiveDamper
# ---------------------------------------------------------------------------------------------


def test_damper_equals_eq_3_58_to_3_61_by_hand():
    h = 0.001
    n = 3000
    t = np.arange(n) * h
    rng = np.random.default_rng(2)
    stroke = 0.3 + 0.02 * np.sin(2 * np.pi * 1.5 * t)
    pa = 9e6 + 2e6 * np.sin(2 * np.pi * 1.5 * t + 0.4) + 1e5 * rng.standard_normal(n)
    pb = 1.5e6 + 2e5 * rng.standard_normal(n)
    gain, fmax = 2.0, 2.2e5
    d = SemiActiveDamper(h, piston_area_m2=A1, rod_side_area_m2=A2, gain=gain, f_hpmax_n=fmax, saturation_v=1e9)
    out = np.array([d.step(0.0, x, p1, p2) for x, p1, p2 in zip(stroke, pa, pb, strict=True)])
    force = A1 * pa - A2 * pb  # eq. 3.58
    vel = np.diff(stroke, prepend=stroke[0]) / h  # eq. 3.59 (first sample: v = 0)
    b, a = highpass_tustin_coefficients(2 * math.pi * DEFAULT_CUTOFF_HZ, 0.707, h)
    zi = sg.lfilter_zi(b, a)  # steady state at the first sample, as the damper primes itself
    f_h = sg.lfilter(b, a, force, zi=zi * force[0])[0]
    v_h = sg.lfilter(b, a, vel)
    expected = -gain * 10.0 * (v_h + f_h) / fmax  # eq. 3.61 [-] on the valve's 10 V scale (reading B)
    np.testing.assert_allclose(out, expected, rtol=0, atol=1e-9)
    assert d.force_n == pytest.approx(force[-1])
    # the thesis's point: v_h [m/s] added to F_h [N] as numbers is negligible
    assert np.max(np.abs(v_h)) < 1e-5 * np.max(np.abs(f_h))


def test_damper_saturates_and_switches_with_joystick_band():
    d = make_damper(saturation_v=5.0, active_band_v=2.0)
    d.step(0.0, 0.3, 8e6, 1e6)  # primes the filters
    u = d.step(0.0, 0.3, 8e6 - 5e8, 1e6)  # huge force drop -> large positive damping command
    assert u == 5.0 and d.damping_raw_v == 5.0 and d.active
    u = d.step(0.0, 0.3, 8e6 + 5e8, 1e6)
    assert u == -5.0
    # outside the band: output 0 but the filters keep running
    for js in (2.0001, -3.0, 10.0):
        assert d.step(js, 0.3, 8e6, 1e6) == 0.0
        assert not d.active
        assert d.damping_raw_v != 0.0
    assert d.step(2.0, 0.3, 8e6, 1e6) == d.damping_raw_v  # |joystick| <= band is active (closed interval)


def test_damper_filters_keep_running_outside_band():
    """Same inputs with and without a joystick excursion: outputs equal once back in the band."""
    h = 0.001
    n = 2000
    t = np.arange(n) * h
    pa = 8e6 + 1e6 * np.sin(2 * np.pi * 2.0 * t)
    js = np.where((t > 0.3) & (t < 0.9), 6.0, 0.5)
    a = make_damper()
    b = make_damper()
    ya = np.array([a.step(0.5, 0.3, p, 1e6) for p in pa])
    yb = np.array([b.step(j, 0.3, p, 1e6) for j, p in zip(js, pa, strict=True)])
    inside = js <= 2.0
    np.testing.assert_array_equal(ya[inside], yb[inside])
    assert np.all(yb[~inside] == 0.0)


def test_damper_static_load_gives_no_command_and_oscillation_is_opposed():
    d = make_damper()
    assert all(d.step(0.0, 0.25, 1.2e7, 2e6) == 0.0 for _ in range(500))  # primed: no start-up kick
    h = 0.001
    t = np.arange(5000) * h
    f_osc = 2.0
    pa = 1.2e7 + 1e6 * np.sin(2 * np.pi * f_osc * t)
    out = np.array([d.step(0.0, 0.25, p, 2e6) for p in pa])
    # steady state: damping command is the force oscillation shifted by 180 deg (+ small HP lead)
    force_ac = A1 * 1e6 * np.sin(2 * np.pi * f_osc * t)
    tail = slice(3000, None)
    corr = np.corrcoef(out[tail], force_ac[tail])[0, 1]
    r = f_osc / DEFAULT_CUTOFF_HZ
    lead = math.atan2(2 * 0.707 * r, r * r - 1)  # analytic high-pass phase lead at f_osc (12 deg)
    assert corr == pytest.approx(-math.cos(lead), abs=2e-3)
    assert np.max(np.abs(out[tail])) == pytest.approx(10.0 * A1 * 1e6 / 2.2e5, rel=0.02)  # reading B


@settings(max_examples=60, deadline=None)
@given(
    st.lists(st.tuples(st.floats(-10, 10), st.floats(0.0, 1.0), st.floats(0.0, 3e7), st.floats(0.0, 3e7)), min_size=1, max_size=200)
)
def test_damper_output_always_within_saturation(samples):
    d = make_damper()
    for js, x, p1, p2 in samples:
        u = d.step(js, x, p1, p2)
        assert math.isfinite(u) and abs(u) <= 5.0
        if abs(js) > 2.0:
            assert u == 0.0


def test_damper_argument_checks():
    with pytest.raises(ValueError, match="gain"):
        make_damper(gain=-1.0)
    with pytest.warns(UserWarning, match="gain"):
        make_damper(gain=3.0)
    with pytest.warns(UserWarning, match="gain"):
        make_damper(gain=0.5)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        make_damper(gain=1.0)
        make_damper(gain=2.0)
    with pytest.raises(ValueError, match="rod_side_area_m2"):
        make_damper(rod_side_area_m2=2 * A1)
    with pytest.raises(ValueError, match="f_hpmax_n"):
        make_damper(f_hpmax_n=0.0)
    with pytest.raises(ValueError, match="saturation_v"):
        make_damper(saturation_v=-5.0)
    with pytest.raises(ValueError, match="active_band_v"):
        make_damper(active_band_v=-1.0)
    with pytest.raises(ValueError, match="cutoff_hz"):
        make_damper(cutoff_hz=0.0)
    with pytest.raises(TypeError):
        SemiActiveDamper(0.001)  # areas are required
    d = make_damper()
    for i, name in enumerate(["joystick_v", "stroke_m", "pressure_a_pa", "pressure_b_pa"]):
        args = [0.0, 0.3, 8e6, 1e6]
        args[i] = float("nan")
        with pytest.raises(ValueError, match=name):
            d.step(*args)


# ---------------------------------------------------------------------------------------------
# issue 13, item 7: the scale of eq. 3.61 (module docstring: readings A and B)
@pytest.mark.parametrize("gain, full_scale_v, saturates", [(2.0, 10.0, True), (2.0, 1.0, False), (1.0, 10.0, False)])
def test_saturation_is_reached_by_a_plausible_pressure_oscillation(gain, full_scale_v, saturates):
    """TJ71F72 lift cylinder (140 mm bore), a +/-5 MPa chamber-pressure oscillation at 2 Hz (a third of the
    14 MPa the F_hpmax preset corresponds to on this piston): with reading B (10 V per unit of U_damp) gain 2
    reaches the +/-5 V saturation; with reading A (1 V) the command stays at gain x 0.35 V."""
    a1, a2 = math.pi * 0.07**2, math.pi * (0.07**2 - 0.04**2)
    d = SemiActiveDamper(0.001, piston_area_m2=a1, rod_side_area_m2=a2, gain=gain, full_scale_v=full_scale_v)
    t = np.arange(4000) * 0.001
    u = np.array([d.step(0.0, 0.3, 15e6 + 5e6 * math.sin(2 * math.pi * 2.0 * x), 1e6) for x in t])
    peak = np.max(np.abs(u[2000:]))
    expected = gain * full_scale_v * a1 * 5e6 / 2.2e5  # high-pass gain ~1 at 2 Hz
    assert d.force_gain_v_per_n == pytest.approx(gain * full_scale_v / 2.2e5, rel=1e-12)
    if saturates:
        assert peak == 5.0 and expected > 5.0
    else:
        assert peak == pytest.approx(expected, rel=0.03) and peak < 5.0
