"""Residual vibration, delay and smoothing of every candidate: analytic vs a simulation of the mode.

The analytic V = |G(p)| (continuous filters) is compared with a 1 ms simulation of the damped mode driven by
the runtime objects (discrete shaper, Tustin low-pass, rate limiter) and fitted after the filter settles;
they agree to 2e-3 absolute (measured: 1e-5 for shapers and ramps, 6e-5 for the low-pass, whose Tustin
warping at omega h <= 0.02 is below 4e-5).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from freqmap.errors import ValidationError
from freqmap.tune import (
    DEFAULT_CANDIDATES,
    LOWPASS_ZETA,
    candidate,
    delay_s,
    residual,
    step_response,
    transition_time_s,
)
from freqmap.tune.simulation import simulated_residual

CASES = [(1.2, 1.2, 0.018), (1.2, 1.32, 0.018), (1.5, 1.2, 0.03)]  # f design, f true [Hz], zeta


@pytest.mark.parametrize("name", DEFAULT_CANDIDATES)
def test_analytic_residual_agrees_with_a_simulation_of_the_mode(name):
    c = candidate(name)
    for fd, ft, z in CASES[: 2 if c.family != "shaper" else 3]:
        assert residual(c, fd, ft, z, z) == pytest.approx(simulated_residual(c, fd, ft, z, z), abs=2e-3)


def test_lowpass_residual_is_the_closed_form():
    """|G(j w)| of eq. 3.12 at the undamped pole: 1 / |1 - r^2 + 2 j zeta r|, r = 1 / tuning."""
    c = candidate("lp25")
    r = 4.0
    assert residual(c, 2.0, 2.0, 0.0) == pytest.approx(1 / abs(1 - r * r + 2j * LOWPASS_ZETA * r), rel=1e-12)


def test_ramp_has_notches_at_multiples_of_its_frequency():
    c = candidate("ramp0.8")
    assert residual(c, 1.0, 1.25, 0.0) < 1e-12  # f T = 1
    assert residual(c, 1.0, 0.625, 0.0) == pytest.approx(2 / math.pi, rel=1e-12)  # f T = 1/2


def test_raw_step_would_be_one_and_perfect_shaper_zero():
    for n in ("zv", "zvd", "2hump_ei"):
        assert residual(candidate(n), 1.7, 1.7, 0.0) < 1e-12
    assert residual(candidate("ramp0.001"), 1.0, 1.0, 0.0) == pytest.approx(1.0, abs=1e-4)


@pytest.mark.parametrize("name", DEFAULT_CANDIDATES)
def test_mean_delay_matches_the_simulated_step_response(name):
    """delay = integral(1 - y) dt of the runtime filter's step response (h = 1 ms: +h/2 of sampling)."""
    c = candidate(name)
    t, y = step_response(c, 1.3)
    sim = float(np.sum(1.0 - y) * (t[1] - t[0]))
    assert sim == pytest.approx(delay_s(c, 1.3), abs=2e-3)


def test_smoothing_figures():
    assert transition_time_s(candidate("zv"), 1.0) == pytest.approx(0.5, abs=2e-3)  # 0.5 periods
    assert transition_time_s(candidate("2hump_ei"), 1.0) == pytest.approx(1.5, abs=2e-3)
    assert transition_time_s(candidate("ramp0.4"), 1.0) == pytest.approx(0.9 * 0.4, abs=2e-3)


@pytest.mark.parametrize("bad", ["lp50", "lp0", "ramp0", "ramp11", "zvdd", "lpx"])
def test_bad_candidate_names(bad):
    with pytest.raises(ValidationError, match="candidate"):
        candidate(bad)
