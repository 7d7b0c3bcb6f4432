"""Controller with an input shaper as the command filter (issue 17): the shaper replaces the adaptive low-pass on
both channels, scheduled on the same f1; bad samples, clamped, valve clipping behave as with the low-pass.

The reference is :class:`freqmap.runtime.InputShaper` run on its own over the same commands and the same f1
(the map's scalar path at the logged pose and mass): the controller must reproduce it sample for sample.
"""

from __future__ import annotations

import math
import tracemalloc

import numpy as np
import pandas as pd
import pytest

from freqmap.errors import ValidationError
from freqmap.paths import DATA_DIR
from freqmap.runtime import (
    DEFAULT_SHAPER_ZETA,
    SHAPERS,
    Controller,
    InputShaper,
    shaper_impulses,
)

LOG = DATA_DIR / "examples" / "tj71f72_step_log.csv"
H = 0.002


def _moving_log(n: int = 4000) -> dict[str, np.ndarray]:
    """Lift and jib steps and reversals while the pose sweeps the box and the payload changes: f1 varies."""
    t = np.arange(n) * H
    return {"joystick_lift_v": np.where(t < 2.0, 6.0, np.where(t < 5.0, -4.0, 0.0)),
            "joystick_jib_v": np.where((t > 1.0) & (t < 6.0), -5.0, 2.0),
            "lift_stroke_m": 0.2 + 0.4 * (0.5 + 0.5 * np.sin(0.7 * t)),
            "jib_stroke_m": 0.15 + 0.55 * (0.5 + 0.5 * np.cos(0.5 * t)),
            "tip_mass_kg": np.where(t < 4.0, 150.0, 700.0)}


@pytest.mark.parametrize("kind", SHAPERS)
def test_controller_reproduces_input_shaper_sample_for_sample(fmap, crane, kind):
    log = _moving_log()
    ctl = Controller(fmap, crane, H, damping=False, shaper=kind)
    ref_lift = InputShaper(H, kind, zeta=DEFAULT_SHAPER_ZETA, min_f1_hz=fmap.f_min_hz)
    ref_jib = InputShaper(H, kind, zeta=DEFAULT_SHAPER_ZETA, min_f1_hz=fmap.f_min_hz)
    f1s = []
    for k in range(len(log["tip_mass_kg"])):
        x, y, m = log["lift_stroke_m"][k], log["jib_stroke_m"][k], log["tip_mass_kg"][k]
        o = ctl.step(log["joystick_lift_v"][k], log["joystick_jib_v"][k], x, y, 0.0, tip_mass_kg=m)
        f1 = fmap.lowest_frequency_hz_scalar(x, y, m, 0.0)
        f1s.append(f1)
        assert o.f1_hz == f1
        assert o.omega_rad_s == 2.0 * math.pi * f1  # designed AT f1 (tuning 1.0), not at 25 % of it
        assert o.lift_valve_v == ref_lift.step(log["joystick_lift_v"][k], f1)
        assert o.jib_valve_v == ref_jib.step(log["joystick_jib_v"][k], f1)
    assert max(f1s) / min(f1s) > 1.5  # the log really moves f1
    assert ctl.lift_filter.amplitudes == shaper_impulses(kind, DEFAULT_SHAPER_ZETA)[0]
    assert ctl.tuning == 0.25 and ctl.filter_label == f"shaper {kind}" and ctl.shaper_zeta == DEFAULT_SHAPER_ZETA


def test_controller_with_estimator_on_the_shipped_log(fmap, crane):
    """The shipped step log (pressures, estimator in the loop): the shaped lift command is InputShaper's on the
    f1 the controller scheduled, damping included; the low-pass controller on the same log runs at 25 % of it."""
    df = pd.read_csv(LOG)
    cols = ("joystick_lift_v", "joystick_jib_v", "lift_stroke_m", "jib_stroke_m", "extension_m",
            "lift_pressure_a_pa", "lift_pressure_b_pa")
    rows = df[list(cols)].to_numpy()
    ctl = Controller(fmap, crane, H, shaper="zvd", shaper_zeta=0.02)
    lp = Controller(fmap, crane, H)
    ref = InputShaper(H, "zvd", zeta=0.02, min_f1_hz=fmap.f_min_hz)
    for r in rows:
        o = ctl.step(*r)
        ol = lp.step(*r)
        assert o.f1_hz == ol.f1_hz and o.tip_mass_kg == ol.tip_mass_kg  # same f1 schedule for both filters
        assert ol.omega_rad_s == 0.25 * 2.0 * math.pi * ol.f1_hz
        assert o.lift_valve_v == ref.step(r[0], o.f1_hz) + o.damping_v
    assert o.lift_valve_v - o.damping_v == pytest.approx(df["joystick_lift_v"].iloc[-1], abs=1e-9)


def test_bad_sample_with_a_shaper_is_held_and_does_not_poison(fmap, crane):
    good = dict(joystick_lift_v=3.0, joystick_jib_v=-2.0, lift_stroke_m=0.33, jib_stroke_m=0.323, extension_m=0.0,
                tip_mass_kg=400.0)
    ref, ctl = Controller(fmap, crane, H, shaper="ei"), Controller(fmap, crane, H, shaper="ei")
    for k in range(300):
        cmd = good | {"joystick_lift_v": 3.0 if k < 150 else -1.0}
        ref.step(**cmd)
        ctl.step(**cmd)
    held = ctl.out.as_dict()
    for field, value in (("lift_stroke_m", math.nan), ("joystick_jib_v", math.inf), ("tip_mass_kg", math.nan),
                         ("lift_stroke_m", 5.0)):
        out = ctl.step(**(good | {field: value}))
        assert out.bad_sample and out.bad_field == field
        assert {k: v for k, v in out.as_dict().items() if k not in ("bad_sample", "bad_field")} == \
               {k: v for k, v in held.items() if k not in ("bad_sample", "bad_field")}
    for _ in range(600):
        a, b = ref.step(**good), ctl.step(**good)
        assert b.as_dict() == a.as_dict()  # the rejected samples never reached the shaper's ring buffer


def test_clamped_with_a_shaper(fmap, crane):
    ctl = Controller(fmap, crane, H, damping=False, shaper="zv")
    assert all(ctl.step(1.0, 0.0, 0.33, 0.323, 0.0, tip_mass_kg=5000.0).clamped for _ in range(50))
    assert not ctl.step(1.0, 0.0, 0.33, 0.323, 0.0, tip_mass_kg=400.0).clamped
    o = ctl.step(1.0, 0.0, 0.65, 0.323, 0.0, tip_mass_kg=400.0)  # lift stroke above the box [0.185, 0.61] m
    # the scalar path (the controller's) and the array path sum in another order: equal to 1e-14
    assert o.clamped and not o.bad_sample
    assert o.f1_hz == pytest.approx(ctl.map.lowest_frequency_hz(0.61, 0.323, 400.0), rel=1e-14, abs=0)


def test_valve_clipping_with_a_shaper(fmap, crane):
    ctl = Controller(fmap, crane, H, damping=False, shaper="2hump_ei", valve_limit_v=5.0)
    for _ in range(3000):  # 6 s: longer than the 2-hump EI (1.5 periods of f1 >= 0.44 Hz)
        o = ctl.step(8.0, -9.0, 0.33, 0.323, 0.0, tip_mass_kg=400.0)  # joysticks allowed up to 2 x 5 V
    assert o.lift_valve_v == 5.0 and o.jib_valve_v == -5.0 and o.valve_saturated


def test_shaper_arguments_are_checked(fmap, crane):
    with pytest.raises(ValidationError, match=r"shaper: 'ei2' is not one of zv, mzv, zvd, ei, 2hump_ei"):
        Controller(fmap, crane, H, shaper="ei2")
    with pytest.raises(ValidationError, match=r"zeta = 0.5 is outside the allowed range \[0, 0.3\]"):
        Controller(fmap, crane, H, shaper="zvd", shaper_zeta=0.5)
    with pytest.raises(ValidationError, match="tuning"):
        Controller(fmap, crane, H, shaper="zvd", tuning=0.7)
    lp = Controller(fmap, crane, H)
    assert lp.shaper is None and lp.shaper_zeta is None and lp.filter_label == "low-pass 25 %"


def test_default_shaper_zeta_is_the_cranes_mode_damping():
    """The documented default: inside the TJ71F72 sweep's damping_ratio_1 5-95 % band (0.0087-0.026), and the
    damping mismatch alone leaves at most 1.7 % residual vibration of a ZV over 0.007-0.026 (residual of the
    damped mode after the last impulse, |sum A_i exp(zeta w (t_i - t_n)) exp(j w_d t_i)|)."""
    assert 0.0087 <= DEFAULT_SHAPER_ZETA <= 0.026

    def residual(kind, z_design, z):
        a, t = shaper_impulses(kind, z_design)
        td = [c * 2.0 * math.pi / math.sqrt(1.0 - z_design ** 2) for c in t]  # w = 1 rad/s
        wd = math.sqrt(1.0 - z * z)
        c = sum(ai * math.exp(z * (ti - td[-1])) * math.cos(wd * ti) for ai, ti in zip(a, td, strict=True))
        s = sum(ai * math.exp(z * (ti - td[-1])) * math.sin(wd * ti) for ai, ti in zip(a, td, strict=True))
        return math.hypot(c, s)

    worst = max(residual("zv", DEFAULT_SHAPER_ZETA, z) for z in np.linspace(0.007, 0.026, 39))
    assert 0.015 < worst < 0.017
    assert max(residual("zv", 0.0, z) for z in np.linspace(0.007, 0.026, 39)) > 0.038  # the undamped design


def test_step_allocates_nothing_that_stays(fmap, crane):
    """Per-sample step with a shaper: once the ring buffers hold their own float objects (one buffer length of
    warm-up: reset fills them with one shared float), 5000 more steps leave no allocated memory behind (the
    buffers are allocated in the constructor; a step creates only float and int scalars that replace freed
    ones). The few hundred bytes left are the state's current scalars (counters, read indices) whose objects
    changed; before the warm-up a buffer length of floats, 41 kB here, fills the buffers once."""
    ctl = Controller(fmap, crane, H, damping=False, shaper="2hump_ei")
    for k in range(2 * ctl.lift_filter.buffer_samples):
        ctl.step(1.0 + (k % 5), -1.0 - (k % 3), 0.33, 0.323, 0.0, tip_mass_kg=400.0)
    tracemalloc.start()
    try:
        before = tracemalloc.take_snapshot()
        for k in range(5000):
            ctl.step(1.0 + (k % 7), -1.0, 0.33 + 1e-5 * k, 0.323, 0.0, tip_mass_kg=400.0)
        after = tracemalloc.take_snapshot()
    finally:
        tracemalloc.stop()
    grown = sum(s.size_diff for s in after.compare_to(before, "filename") if "freqmap" in str(s.traceback))
    assert grown < 1024
