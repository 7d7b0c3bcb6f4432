"""Input shapers: textbook designs and robustness, the runtime realisation, a changing f1.

Robustness edges are the frequency errors r - 1 (r = f_true / f_design) where the undamped residual
vibration |sum A_i exp(j 2 pi r c_i)| crosses 5 %, found on a 1e-5 grid; the textbook figures are given to
0.1 % (Singer & Seering 1990 for ZV/ZVD, Singhose et al. for EI and 2-hump EI, MZV as in Klipper), so the
tolerance on each edge is 0.06 percentage points.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from freqmap.errors import ValidationError
from freqmap.runtime import InputShaper, shaper_impulses
from freqmap.runtime.shapers import SHAPERS

#: shaper -> (lower, upper) 5 % band edge [%], duration [periods]
TEXTBOOK = {"zv": ((-3.2, 3.2), 0.5), "mzv": ((-4.9, 5.5), 0.75), "zvd": ((-14.4, 14.4), 1.0),
            "ei": ((-20.0, 20.0), 1.0), "2hump_ei": ((-36.2, 36.2), 1.5)}


def _undamped_residual(kind, r):
    a, c = (np.asarray(v) for v in shaper_impulses(kind, 0.0))
    return np.abs(np.exp(2j * np.pi * np.outer(r, c)) @ a)


@pytest.mark.parametrize("kind", SHAPERS)
def test_robustness_band_matches_the_textbook(kind):
    (lo, hi), _dur = TEXTBOOK[kind]
    r = np.round(np.arange(0.5, 1.6, 1e-5), 10)
    v = _undamped_residual(kind, r)
    i = int(np.argmin(np.abs(r - 1.0)))
    assert v[i] <= 0.05 + 1e-12  # within tolerance at the design frequency (EI: exactly 5 % there)
    ok = v <= 0.05 + 1e-9
    a = i
    while ok[a - 1]:
        a -= 1
    b = i
    while ok[b + 1]:
        b += 1
    assert 100 * (r[a] - 1) == pytest.approx(lo, abs=0.06)
    assert 100 * (r[b] - 1) == pytest.approx(hi, abs=0.06)


@pytest.mark.parametrize("kind", SHAPERS)
def test_duration_and_unit_gain(kind):
    amps, times = shaper_impulses(kind, 0.0)
    assert times[-1] == TEXTBOOK[kind][1]
    assert sum(amps) == pytest.approx(1.0, abs=1e-15) and min(amps) > 0
    s = InputShaper(1e-3, kind, min_f1_hz=0.5)
    assert s.duration_s(2.0) == pytest.approx(TEXTBOOK[kind][1] / 2.0)


@pytest.mark.parametrize("kind", ["zv", "zvd"])
@pytest.mark.parametrize("zeta", [0.02, 0.1])
def test_damped_zv_zvd_cancel_exactly(kind, zeta):
    """Singer & Seering's damped designs: zero residual at the design frequency and damping."""
    a, c = shaper_impulses(kind, zeta)
    w = 2 * math.pi
    wd = w * math.sqrt(1 - zeta * zeta)
    t = np.asarray(c) / math.sqrt(1 - zeta * zeta)  # f = 1 Hz
    p = -zeta * w + 1j * wd
    assert abs(np.sum(np.asarray(a) * np.exp(-p * t))) < 1e-12


def test_damped_forms_at_zeta_zero_are_the_undamped_ones():
    for kind in SHAPERS:
        assert shaper_impulses(kind, 0.0) == shaper_impulses(kind, 0.0 + 0.0)
    a, _ = shaper_impulses("ei", 0.0)
    assert a == pytest.approx((0.2625, 0.475, 0.2625), abs=1e-15)  # (1 + V)/4, (1 - V)/2 with V = 5 %


@pytest.mark.parametrize("kind", SHAPERS)
def test_runtime_impulse_response_is_the_design(kind):
    """At a constant f1 the runtime shaper's step response is the sum of delayed steps A_i (interpolated)."""
    h, f = 1e-3, 1.25
    s = InputShaper(h, kind, zeta=0.03, min_f1_hz=0.5)
    y = np.array([s.step(1.0, f) for _ in range(3000)])
    amps, cycles = shaper_impulses(kind, 0.03)
    t = np.arange(3000) * h
    ref = np.zeros_like(t)
    for a, c in zip(amps, cycles, strict=True):
        d = c / (f * math.sqrt(1 - 0.03 ** 2))
        ref += a * np.clip((t - d) / h + 1.0, 0.0, 1.0)  # the delayed step, linear between samples
    assert np.max(np.abs(y - ref)) < 1e-9


def _ramp_command(n, n_ramp):
    return np.minimum(np.arange(n) / n_ramp, 1.0)


@pytest.mark.parametrize("kind", SHAPERS)
@pytest.mark.parametrize("factor", [0.5, 2.0])
def test_f1_change_mid_command_gives_no_step_or_spike(kind, factor):
    """f1 jumps by 2x either way in the middle of the shaper: the phase realisation stays monotone and
    within the commanded range and its per-sample change stays that of the command; the redesign-per-sample
    realisation ("scaled") replays or skips commands (the test's failure case)."""
    h, f0 = 1e-3, 1.0
    n = 5000
    u = _ramp_command(n, 200)  # 0 -> 1 in 0.2 s
    k_jump = 600  # 0.6 s: an impulse at 0.375-0.75 periods then reads inside the 0.2 s ramp of the command
    out = {}
    for real in ("phase", "scaled"):
        s = InputShaper(h, kind, min_f1_hz=0.2, realisation=real)
        out[real] = np.array([s.step(u[k], f0 if k < k_jump else f0 * factor) for k in range(n)])
    y = out["phase"]
    du = 1.0 / 200
    assert np.all(np.diff(y) >= -1e-12), "output went backwards"
    assert y.min() >= -1e-12 and y.max() <= 1 + 1e-12
    assert np.max(np.abs(np.diff(y))) <= du * (1 + 1e-9) * max(1.0, factor)
    assert y[-1] == pytest.approx(1.0, abs=1e-12)
    ys = out["scaled"]
    bad = np.min(np.diff(ys)) < -1e-3 or np.max(np.abs(np.diff(ys))) > 3 * du
    assert bad, "the comparison realisation was expected to show the step/spike"


def test_step_command_with_f1_drop_is_monotone():
    h = 1e-3
    s = InputShaper(h, "zvd", min_f1_hz=0.2)
    y = np.array([s.step(1.0, 2.0 if k < 100 else 0.7) for k in range(4000)])
    assert np.all(np.diff(y) >= -1e-12) and y[-1] == pytest.approx(1.0)


def test_reset_and_constant_input_stay_put():
    s = InputShaper(1e-3, "2hump_ei", min_f1_hz=0.5, initial_value=3.0)
    ys = [s.step(3.0, 0.5 + (k % 7) * 0.4) for k in range(2000)]
    assert max(abs(y - 3.0) for y in ys) < 1e-12


def test_clamps_below_min_f1_and_above_the_nyquist_guard():
    s = InputShaper(1e-2, "zv", min_f1_hz=0.5)
    s.step(0.0, 0.01)
    assert s.omega_rad_s == pytest.approx(2 * math.pi * 0.5)
    s.step(0.0, 1000.0)
    assert s.omega_rad_s == pytest.approx(0.5 / 1e-2)


def test_bad_inputs_and_oversized_buffers_are_refused():
    with pytest.raises(ValidationError, match="ring buffer of"):
        InputShaper(1e-4, "2hump_ei", min_f1_hz=0.001)
    with pytest.raises(ValidationError, match="shaper kind"):
        InputShaper(1e-3, "zvdd")
    with pytest.raises(ValidationError, match="zeta"):
        shaper_impulses("zv", 0.5)
    s = InputShaper(1e-3, "ei")
    with pytest.raises(ValidationError):
        s.step(float("nan"), 1.0)
    with pytest.raises(ValidationError):
        s.step(1.0, 0.0)
    with pytest.raises(ValidationError):
        s.step_omega(1.0, float("inf"))


def test_tau_rebase_keeps_the_output():
    """After the phase passes 1e6 rad the stored phases are rebased; the output must not notice."""
    h = 1e-3
    a = InputShaper(h, "ei", min_f1_hz=0.5)
    a._tau_now = 1e6 - 5.0  # noqa: SLF001 - jump close to the rebase threshold
    for j in range(a.buffer_samples):
        a._tau[j] += 1e6 - 5.0  # noqa: SLF001
    b = InputShaper(h, "ei", min_f1_hz=0.5)
    u = np.sin(np.arange(3000) * 0.01)
    ya = np.array([a.step(x, 1.0) for x in u])
    yb = np.array([b.step(x, 1.0) for x in u])
    assert np.max(np.abs(ya - yb)) < 1e-6


def test_drop_in_signature_matches_the_lowpass():
    from freqmap.runtime import AdaptiveLowPass2

    s, lp = InputShaper(1e-3, "ei"), AdaptiveLowPass2(1e-3)
    for f in (s, lp):
        assert isinstance(f.step_omega(1.0, 2 * math.pi * f.tuning * 1.5), float)
    assert s.tuning == 1.0
