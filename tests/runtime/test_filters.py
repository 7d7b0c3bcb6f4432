"""Command filters (freqmap.runtime: lowpass, first_order, ramp, signals) vs scipy, analytic responses, hypothesis."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
import scipy.signal as sg
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from freqmap.bench.runtime import bench_filter_step
from freqmap.runtime import (
    REALISATIONS,
    AdaptiveLowPass2,
    FirstOrderLowPass,
    RampLimiter,
    derivatives,
    first_order_tustin_coefficients,
    simulate,
    tustin_coefficients,
)


def l1_excess(zeta: float) -> float:
    """Continuous filter's ||g||_1 - 1 for eq. 3.12: the largest relative excursion outside the input range."""
    if zeta >= 1.0:
        return 0.0
    r = math.exp(-math.pi * zeta / math.sqrt(1.0 - zeta * zeta))
    return 2.0 * r / (1.0 - r)


def run_omega(flt, u, w):
    return np.array([flt.step_omega(float(a), float(b)) for a, b in zip(u, w, strict=True)])


def excursion(y, u, y0):
    lo = min(float(np.min(u)), y0)
    hi = max(float(np.max(u)), y0)
    return max(float(np.max(y)) - hi, lo - float(np.min(y)), 0.0), hi - lo


# ---------------------------------------------------------------------------------------------
# eq. 3.27 coefficients
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("omega", [0.3, 2.0, 7.4, 20.0, 150.0])
@pytest.mark.parametrize("zeta", [0.5, 0.95, 1.0, 2.0])
@pytest.mark.parametrize("h", [0.001, 0.01])
def test_tustin_coefficients_equal_scipy_bilinear(omega, zeta, h):
    b, a = tustin_coefficients(omega, zeta, h)
    bs, as_ = sg.bilinear([omega**2], [1.0, 2.0 * zeta * omega, omega**2], fs=1.0 / h)
    bs, as_ = bs / as_[0], as_ / as_[0]
    assert a[0] == 1.0
    np.testing.assert_allclose(b, bs, rtol=0, atol=1e-12 * max(1.0, np.max(np.abs(bs))))
    np.testing.assert_allclose(a, as_, rtol=0, atol=1e-12)
    # DC gain 1; 1 + a1 + a2 = 4 w^2 / B* is a small difference of O(1) numbers, hence the scaled tolerance
    assert np.sum(b) / np.sum(a) == pytest.approx(1.0, abs=1e-14 / abs(np.sum(a)))


def test_tustin_coefficients_reject_bad_arguments():
    with pytest.raises(ValueError, match="omega_rad_s"):
        tustin_coefficients(0.0, 0.95, 0.01)
    with pytest.raises(ValueError, match="zeta"):
        tustin_coefficients(1.0, 0.0, 0.01)
    with pytest.raises(ValueError, match="sample_time_s"):
        tustin_coefficients(1.0, 0.95, -0.01)


# ---------------------------------------------------------------------------------------------
# fixed omega: every realisation is the bilinear transform (scipy.lfilter)
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("realisation", REALISATIONS)
@pytest.mark.parametrize("omega,h", [(2.0, 0.01), (20.0, 0.01), (7.0, 0.001), (49.0, 0.01)])
def test_fixed_omega_matches_lfilter(realisation, omega, h):
    rng = np.random.default_rng(1)
    u = np.cumsum(rng.standard_normal(3000)) * 0.1 + rng.uniform(-1, 1, 3000)
    b, a = tustin_coefficients(omega, 0.95, h)
    ref = sg.lfilter(b, a, u)
    flt = AdaptiveLowPass2(h, realisation=realisation)
    y = run_omega(flt, u, np.full(u.size, omega))
    np.testing.assert_allclose(y, ref, rtol=0, atol=1e-10 * max(1.0, np.max(np.abs(ref))))


def test_step_uses_tuning_times_f1():
    h, f1, tuning = 0.01, 2.3, 0.25
    omega = tuning * 2.0 * math.pi * f1
    u = np.sin(np.arange(500) * 0.05) + 0.3
    b, a = tustin_coefficients(omega, 0.95, h)
    flt = AdaptiveLowPass2(h, tuning=tuning)
    y = simulate(flt, u, f1)
    np.testing.assert_allclose(y, sg.lfilter(b, a, u), atol=1e-12)
    assert flt.omega_rad_s == pytest.approx(omega, rel=1e-15)


# ---------------------------------------------------------------------------------------------
# analytic continuous responses
# ---------------------------------------------------------------------------------------------


def _ramp_response(t, omega, zeta):
    """Continuous response of eq. 3.12 to a unit-slope ramp starting at t = 0 (zeta < 1)."""
    t = np.maximum(t, 0.0)
    wd = omega * math.sqrt(1.0 - zeta * zeta)
    return t - 2 * zeta / omega + np.exp(-zeta * omega * t) * (
        2 * zeta / omega * np.cos(wd * t) + (2 * zeta * zeta - 1) / wd * np.sin(wd * t)
    )


@pytest.mark.parametrize("zeta", [0.7, 0.95])
@pytest.mark.parametrize("omega_h", [0.01, 0.05, 0.2, 0.5])
def test_step_response_matches_continuous_filter(zeta, omega_h):
    """Tustin interpolates the input linearly: the input 0 at t = -h, 1 from t = 0 on.

    The continuous answer is (R(t + h) - R(t)) / h with R the analytic ramp response. The Tustin
    error is second order in omega * h; tolerance 0.1 (omega h)^2 (measured 0.03-0.08).
    """
    h = 0.01
    omega = omega_h / h
    n = int(40.0 / omega_h)
    flt = AdaptiveLowPass2(h, zeta=zeta) if zeta >= 0.9 else None
    if flt is None:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            flt = AdaptiveLowPass2(h, zeta=zeta)
    y = run_omega(flt, np.ones(n), np.full(n, omega))
    t = np.arange(n) * h
    yc = (_ramp_response(t + h, omega, zeta) - _ramp_response(t, omega, zeta)) / h
    assert np.max(np.abs(y - yc)) <= 0.1 * omega_h**2 + 1e-9
    # overshoot equals the continuous one, exp(-pi zeta / sqrt(1 - zeta^2)), within the same tolerance
    overshoot = math.exp(-math.pi * zeta / math.sqrt(1 - zeta * zeta))
    assert y.max() - 1.0 == pytest.approx(overshoot, abs=0.1 * omega_h**2 + 1e-6)
    assert y[-1] == pytest.approx(1.0, abs=1e-6)  # DC gain 1


@pytest.mark.parametrize("realisation", REALISATIONS)
@pytest.mark.parametrize("zeta", [1.0, 1.5, 2.0])
def test_step_response_without_overshoot_for_zeta_ge_1(realisation, zeta):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        flt = AdaptiveLowPass2(0.01, zeta=zeta, realisation=realisation)
    y = run_omega(flt, np.ones(2000), np.full(2000, 30.0))
    assert y.max() <= 1.0 + 1e-12
    assert np.all(np.diff(y) >= -1e-15)  # monotone
    assert y[-1] == pytest.approx(1.0, abs=1e-9)


@pytest.mark.parametrize("realisation", REALISATIONS)
def test_reset_gives_steady_state(realisation):
    flt = AdaptiveLowPass2(0.005, realisation=realisation)
    flt.step(3.0, 2.0)
    flt.step(-1.0, 4.0)
    flt.reset(2.5)
    rng = np.random.default_rng(3)
    for f1 in rng.uniform(0.5, 30.0, 200):  # omega jumps every sample
        assert flt.step(2.5, f1) == pytest.approx(2.5, abs=1e-12)


# ---------------------------------------------------------------------------------------------
# omega jumps: measurements and property tests
# ---------------------------------------------------------------------------------------------


def _cases(h):
    n = int(6 / h)
    t = np.arange(n) * h
    k = np.arange(n)
    return {
        "const_toggle": (np.ones(n), np.where((t // 0.5) % 2 == 0, 2.0, 20.0), 1.0),
        "step_20_to_2": (np.ones(n), np.where(t < 0.08, 20.0, 2.0), 0.0),
        "step_2_to_20": (np.ones(n), np.where(t < 0.3, 2.0, 20.0), 0.0),
        "step_toggle7": (np.ones(n), np.where((k // 7) % 2 == 0, 2.0, 20.0), 0.0),
    }


# excursion outside the input range, h = 0.01 s, zeta = 0.95 (the table in the freqmap.runtime.lowpass docstring)
_TABLE_H10MS = {
    "const_toggle": {"direct": 0.0, "physical": 0.0, "warped": 0.0},
    "step_20_to_2": {"direct": 0.965, "physical": 0.951, "warped": 7.10e-5},
    "step_2_to_20": {"direct": 6.68e-5, "physical": 6.61e-5, "warped": 7.50e-5},
    "step_toggle7": {"direct": 4.79e-2, "physical": 4.78e-2, "warped": 7.48e-5},
}


@pytest.mark.parametrize("case", list(_TABLE_H10MS))
@pytest.mark.parametrize("realisation", REALISATIONS)
def test_realisation_comparison_numbers(case, realisation):
    u, w, y0 = _cases(0.01)[case]
    flt = AdaptiveLowPass2(0.01, realisation=realisation, initial_value=y0)
    exc, _ = excursion(run_omega(flt, u, w), u, y0)
    expected = _TABLE_H10MS[case][realisation]
    assert exc == pytest.approx(expected, rel=0.02, abs=1e-12)


def test_direct_form_overshoots_on_omega_drop_but_warped_does_not():
    for h in (0.01, 0.001):
        u, w, y0 = _cases(h)["step_20_to_2"]
        exc = {}
        for r in REALISATIONS:
            exc[r], _ = excursion(run_omega(AdaptiveLowPass2(h, realisation=r), u, w), u, y0)
        assert exc["direct"] > 0.9 and exc["physical"] > 0.9
        assert exc["warped"] <= l1_excess(0.95)


def test_warped_is_accurate_at_small_omega_h_where_direct_form_is_ill_conditioned():
    h, w = 0.0005, 0.5  # omega h = 2.5e-4
    err = {}
    for r in ("direct", "warped"):
        flt = AdaptiveLowPass2(h, realisation=r)
        for _ in range(int(60 / (w * h))):
            y = flt.step_omega(7.3, w)
        err[r] = abs(y - 7.3) / 7.3
    assert err["warped"] < 1e-12
    assert err["direct"] > 1e-10  # measured 1.6e-9: documents why "direct" is not the default


_H = st.sampled_from([0.001, 0.005, 0.01, 0.02])


@st.composite
def jumping_scenario(draw):
    h = draw(_H)
    zeta = draw(st.floats(0.7, 2.0))
    # omega: piecewise constant, levels log-uniform from 0.05 rad/s to 4x the Nyquist clamp
    log_w = st.floats(math.log10(0.05), math.log10(2.0 / h))
    base = draw(log_w)
    segs = draw(
        st.lists(
            st.tuples(
                st.one_of(st.sampled_from([-1.0, 0.0, 1.0]), log_w.map(lambda x: x - base)),  # x10 jumps or free
                st.integers(1, 60),
            ),
            min_size=1,
            max_size=25,
        )
    )
    w = np.concatenate([np.full(n, 10.0 ** (base + d)) for d, n in segs])
    usegs = draw(st.lists(st.tuples(st.floats(-10.0, 10.0), st.integers(1, 80)), min_size=1, max_size=25))
    u = np.concatenate([np.full(n, v) for v, n in usegs])
    n = min(u.size, w.size)
    y0 = draw(st.floats(-10.0, 10.0))
    return h, zeta, u[:n], w[:n], y0


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(jumping_scenario())
def test_warped_output_stays_in_input_range_under_omega_jumps(scenario):
    """The property behind the choice of realisation.

    The output stays inside [min, max] of the past inputs and the initial state. The only excess
    allowed is the filter's own L1-excess, which is 0 for zeta >= 1 (1.5x the continuous value for
    the discretisation at omega h = 0.5; measured 1.44x).
    """
    h, zeta, u, w, y0 = scenario
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        flt = AdaptiveLowPass2(h, zeta=zeta, initial_value=y0)
    y = run_omega(flt, u, w)
    assert np.all(np.isfinite(y))
    exc, rng = excursion(y, u, y0)
    assert exc <= rng * 1.5 * l1_excess(zeta) + 1e-9 * max(1.0, rng)


@settings(max_examples=100, deadline=None)
@given(jumping_scenario(), st.sampled_from(REALISATIONS))
def test_all_realisations_finite_and_bounded(scenario, realisation):
    h, zeta, u, w, y0 = scenario
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        flt = AdaptiveLowPass2(h, zeta=zeta, realisation=realisation, initial_value=y0)
    y = run_omega(flt, u, w)
    assert np.all(np.isfinite(y))
    _, rng = excursion(y, u, y0)
    assert np.max(np.abs(y)) <= 10.0 + 50.0 * max(rng, 1e-9)


@settings(max_examples=100, deadline=None)
@given(_H, st.lists(st.floats(0.01, 1e4), min_size=1, max_size=300), st.floats(-5.0, 5.0))
def test_constant_input_stays_constant_for_any_omega_sequence(h, omegas, value):
    for r in REALISATIONS:
        flt = AdaptiveLowPass2(h, realisation=r, initial_value=value)
        for w in omegas:
            assert flt.step_omega(value, w) == pytest.approx(value, abs=1e-12 * max(1.0, abs(value)))


# ---------------------------------------------------------------------------------------------
# Nyquist guard and argument checks
# ---------------------------------------------------------------------------------------------


def test_omega_is_clamped_below_nyquist():
    h = 0.01
    flt = AdaptiveLowPass2(h)
    assert flt.max_omega_rad_s == pytest.approx(0.5 / h)
    flt.step(1.0, 1e9)
    assert flt.omega_rad_s == pytest.approx(0.5 / h)
    assert flt.omega_rad_s * h < math.pi / 4
    # clamped output equals the output at the clamp frequency
    ref = AdaptiveLowPass2(h)
    ref.step_omega(1.0, 0.5 / h)
    assert flt.output == ref.output
    with pytest.raises(ValueError, match="max_omega_h"):
        AdaptiveLowPass2(h, max_omega_h=3.2)


@pytest.mark.parametrize(
    "kwargs,match",
    [
        ({"sample_time_s": 0.0}, "sample_time_s"),
        ({"sample_time_s": -1e-3}, "sample_time_s"),
        ({"sample_time_s": float("nan")}, "sample_time_s"),
        ({"zeta": 0.0}, r"zeta must be in \(0, 2\]"),
        ({"zeta": 2.5}, r"zeta must be in \(0, 2\]"),
        ({"tuning": 0.5}, r"tuning must be in \(0.0, 0.5\)"),
        ({"tuning": 0.0}, "tuning"),
        ({"tuning": -0.1}, "tuning"),
        ({"realisation": "df2"}, "realisation"),
    ],
)
def test_constructor_rejects_bad_arguments(kwargs, match):
    args = {"sample_time_s": 0.01} | kwargs
    with pytest.raises(ValueError, match=match):
        AdaptiveLowPass2(**args)


def test_constructor_warns_outside_recommended_ranges():
    with pytest.warns(UserWarning, match="tuning"):
        AdaptiveLowPass2(0.01, tuning=0.4)
    with pytest.warns(UserWarning, match="tuning"):
        AdaptiveLowPass2(0.01, tuning=0.1)
    with pytest.warns(UserWarning, match="zeta"):
        AdaptiveLowPass2(0.01, zeta=0.7)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        AdaptiveLowPass2(0.01, zeta=0.9, tuning=0.2)
        AdaptiveLowPass2(0.01, zeta=1.0, tuning=0.3)


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), -float("inf")])
def test_step_rejects_non_finite_inputs(bad):
    flt = AdaptiveLowPass2(0.01)
    with pytest.raises(ValueError, match="command"):
        flt.step(bad, 2.0)
    with pytest.raises(ValueError, match="f1_hz"):
        flt.step(1.0, bad)
    with pytest.raises(ValueError, match="omega_rad_s"):
        flt.step_omega(1.0, bad)
    with pytest.raises(ValueError, match="f1_hz"):
        flt.step(1.0, 0.0)
    with pytest.raises(ValueError, match="f1_hz"):
        flt.step(1.0, -2.0)
    assert flt.output == 0.0  # state untouched by the rejected samples


# ---------------------------------------------------------------------------------------------
# first-order filter (corrected eq. 3.11)
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("omega,h", [(1.0, 0.01), (12.0, 0.001), (40.0, 0.01)])
def test_first_order_coefficients_and_output_match_scipy(omega, h):
    b, a = first_order_tustin_coefficients(omega, h)
    bs, as_ = sg.bilinear([omega], [1.0, omega], fs=1.0 / h)
    np.testing.assert_allclose(b, bs / as_[0], atol=1e-12)
    np.testing.assert_allclose(a, as_ / as_[0], atol=1e-12)
    u = np.random.default_rng(0).uniform(-1, 1, 2000)
    flt = FirstOrderLowPass(h, cutoff_hz=omega / (2 * math.pi))
    np.testing.assert_allclose(simulate(flt, u), sg.lfilter(b, a, u), atol=1e-12)


def test_first_order_time_constant_and_dc_gain():
    h, f_c = 0.001, 1.0
    omega = 2 * math.pi * f_c
    flt = FirstOrderLowPass(h, cutoff_hz=f_c)
    y = simulate(flt, np.ones(5000))
    # Tustin's linear interpolation of the step: the continuous answer at t_k is 1 - exp(-w (t_k + h/2))
    # up to O(h^2); at t = 1/w it is 1 - 1/e.
    k = round(1.0 / omega / h)
    assert y[k] == pytest.approx(1 - math.exp(-omega * (k * h + h / 2)), abs=1e-6)
    assert y[k] == pytest.approx(1 - math.exp(-1), abs=5e-3)
    assert y[-1] == pytest.approx(1.0, abs=1e-9)


def test_first_order_per_sample_omega_and_errors():
    flt = FirstOrderLowPass(0.01, tuning=0.25)
    with pytest.raises(ValueError, match="f1_hz"):
        flt.step(1.0)  # no fixed cutoff
    y = simulate(flt, np.ones(3000), np.where(np.arange(3000) % 20 < 10, 1.0, 10.0))
    assert np.all(np.diff(y) >= 0) and y.max() <= 1.0 + 1e-12  # first order never overshoots
    with pytest.raises(ValueError, match="cutoff_hz"):
        FirstOrderLowPass(0.01, cutoff_hz=100.0)
    with pytest.raises(ValueError, match="command"):
        flt.step(float("nan"), 1.0)


# ---------------------------------------------------------------------------------------------
# ramp limiter (section 4.2)
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("ramp_time_s", [0.4, 0.8])
def test_ramp_limiter_full_scale_step_takes_ramp_time(ramp_time_s):
    h = 0.01
    rl = RampLimiter(h, ramp_time_s)
    assert rl.rate_v_s == pytest.approx(10.0 / ramp_time_s)
    y = simulate(rl, np.full(200, 10.0))
    n_ramp = round(ramp_time_s / h)
    assert y[n_ramp - 2] < 10.0
    assert y[n_ramp - 1] == pytest.approx(10.0, abs=1e-9)
    np.testing.assert_allclose(np.diff(y[:n_ramp]), 10.0 / ramp_time_s * h, rtol=1e-9)
    # down again, and a small change inside one sample's allowance passes straight through
    y2 = simulate(rl, np.full(200, -10.0))
    assert y2[-1] == -10.0
    assert rl.step(-9.99) == -9.99
    with pytest.raises(ValueError, match="ramp_time_s"):
        RampLimiter(h, 0.0)
    with pytest.raises(ValueError, match="command_v"):
        rl.step(float("inf"))


# ---------------------------------------------------------------------------------------------
# offline helpers
# ---------------------------------------------------------------------------------------------


def test_derivatives_of_polynomials():
    h = 0.01
    t = np.arange(400) * h
    d = derivatives(3.0 * t**3, h)
    # backward differences of a cubic: third difference is exactly 6 * 3 = 18 once 3 samples are in
    np.testing.assert_allclose(d.third[3:], 18.0, rtol=1e-6)
    np.testing.assert_allclose(d.second[2:], 18.0 * (t[2:] - h), rtol=1e-6, atol=1e-6)
    d1 = derivatives(2.0 * t, h)
    assert d1.first[0] == 0.0
    np.testing.assert_allclose(d1.first[1:], 2.0, rtol=1e-9)
    np.testing.assert_allclose(d1.second[2:], 0.0, atol=1e-9)


def test_jerk_of_filtered_step_is_bounded_unlike_ramp():
    """Figures 3.4/3.5: the ramp's jerk is an impulse of order rate/h; the second-order filter's is finite."""
    h = 0.001
    u = np.r_[np.zeros(10), np.full(3000, 10.0)]
    ramp = simulate(RampLimiter(h, 0.4), u)
    filt = simulate(AdaptiveLowPass2(h), u, 2.0)
    j_ramp = np.abs(derivatives(ramp, h).second).max()
    j_filt = np.abs(derivatives(filt, h).second).max()
    assert j_ramp == pytest.approx(25.0 / h, rel=1e-6)  # rate 25 V/s switched on within one sample
    omega = 0.25 * 2 * math.pi * 2.0
    assert j_filt < 10.0 * omega**2 * 1.5  # continuous jerk of a step: w^2 x step at t = 0
    assert j_filt < j_ramp / 10


def test_simulate_matches_manual_loop_and_initial():
    u = np.linspace(-1, 1, 100)
    a = AdaptiveLowPass2(0.01)
    b = AdaptiveLowPass2(0.01)
    y = simulate(a, u, np.linspace(1, 4, 100), initial=-1.0)
    b.reset(-1.0)
    ref = [b.step(c, f) for c, f in zip(u, np.linspace(1, 4, 100), strict=True)]
    np.testing.assert_array_equal(y, ref)


def test_bench_filter_step_returns_timings():
    res = bench_filter_step(n=200, repeats=1)
    assert res["n"] == 200
    keys = [k for k in res if k.endswith("_us")]
    assert "adaptive_lowpass2_warped_us" in keys and "semi_active_damper_us" in keys
    assert all(res[k] > 0 and math.isfinite(res[k]) for k in keys)
