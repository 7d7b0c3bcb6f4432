"""Controller faults of issue 13: clamped (item 3), bad samples (item 4), valve clipping (item 5), eta (item 6),
sample-time range, crane check and the estimator bypass. Each test fails on the code before the fix."""

from __future__ import annotations

import math

import pytest

from freqmap.errors import ValidationError
from freqmap.runtime import G_M_S2, Controller
from freqmap.runtime.payload import DEFAULT_EFFICIENCY
from freqmap.variants import kinematics as kin
from freqmap.variants import load_crane


def _static_pressures(crane, x, y, m):
    """Piston-side pressure holding tip mass m at rest (rod side 1 MPa), from the vectorised kinematics."""
    p = kin.pose(crane, x, y, 0.0)
    x1 = p.j1[0]
    moment = G_M_S2 * (crane.lift_boom.mass_kg * (p.cm1[0] - x1) + crane.jib_boom.mass_kg * (p.cm2[0] - x1)
                       + crane.extension.mass_kg * (p.cm3[0] - x1) + m * (p.j5[0] - x1))
    force = float(moment / kin.lift_moment_arm_m(crane, x))
    cyl = crane.lift_cylinder
    return (force + cyl.rod_side_area_m2 * 1e6) / cyl.piston_area_m2, 1e6


# ------------------------------------------------------------------------------------------ item 3
@pytest.mark.parametrize("mass", [-300.0, 5000.0])
def test_tip_mass_outside_the_box_is_flagged_every_sample(fmap, crane, mass):
    """Before: the mass was clipped to the crane's range first, so 0 of 500 samples were flagged."""
    ctl = Controller(fmap, crane, 0.002, damping=False)
    flags = [ctl.step(1.0, 0.0, 0.33, 0.323, 0.0, tip_mass_kg=mass).clamped for _ in range(500)]
    assert all(flags)
    assert not ctl.step(1.0, 0.0, 0.33, 0.323, 0.0, tip_mass_kg=400.0).clamped
    # the map is still evaluated at the crane's limit, as before
    assert ctl.out.tip_mass_kg == 400.0


# ------------------------------------------------------------------------------------------ item 4
@pytest.mark.parametrize("field, value", [("lift_stroke_m", math.nan), ("jib_stroke_m", math.inf),
                                          ("lift_pressure_a_pa", math.nan), ("lift_pressure_b_pa", -math.inf),
                                          ("lift_stroke_m", 5.0), ("lift_pressure_a_pa", 1e12),
                                          ("joystick_lift_v", math.nan)])
def test_one_bad_sample_is_held_flagged_and_does_not_poison(fmap, crane, field, value):
    """Reject the sample, hold the last output, flag it, and continue exactly as if it had not been there."""
    pa, pb = _static_pressures(crane, 0.33, 0.323, 400.0)
    good = dict(joystick_lift_v=3.0, joystick_jib_v=-2.0, lift_stroke_m=0.33, jib_stroke_m=0.323, extension_m=0.0,
                lift_pressure_a_pa=pa, lift_pressure_b_pa=pb)
    # damping on: the bad sample must not touch its high-pass state either
    ref, ctl = Controller(fmap, crane, 0.002, damping=True), Controller(fmap, crane, 0.002, damping=True)
    for _ in range(300):
        ref.step(**good)
        ctl.step(**good)
    held = ctl.out.as_dict()
    out = ctl.step(**(good | {field: value}))
    assert out.bad_sample and out.bad_field == field
    assert {k: v for k, v in out.as_dict().items() if k not in ("bad_sample", "bad_field")} == \
           {k: v for k, v in held.items() if k not in ("bad_sample", "bad_field")}
    for _ in range(300):
        a, b = ref.step(**good), ctl.step(**good)
        assert not b.bad_sample and math.isfinite(b.lift_valve_v)
        assert b.as_dict() == a.as_dict()  # bit-identical recovery: the bad sample touched no state


def test_bad_sample_before_the_first_valid_one_holds_the_rest_state(fmap, crane):
    ctl = Controller(fmap, crane, 0.002)
    out = ctl.step(1.0, 0.0, math.nan, 0.323, 0.0, 1e7, 1e6)
    assert out.bad_sample and out.lift_valve_v == 0.0 and out.f1_hz == fmap.f_min_hz


def test_nan_pressures_with_a_given_mass_mean_no_damping(fmap, crane):
    ctl = Controller(fmap, crane, 0.002, damping=True)  # asked for, but there are no pressures to damp on
    out = ctl.step(1.0, 0.0, 0.33, 0.323, 0.0, tip_mass_kg=400.0)
    assert not out.bad_sample and out.damping_v == 0.0
    assert ctl.step(1.0, 0.0, 0.33, 0.323, 0.0, math.inf, 1e6, tip_mass_kg=400.0).bad_field == "lift_pressure_a_pa"


# ------------------------------------------------------------------------------------------ item 5
def test_valve_commands_are_clipped_and_flagged(fmap, crane):
    """Before: lift_valve_v = filtered command + damping reached 10.27 V."""
    ctl = Controller(fmap, crane, 0.002, damping=True, damping_gain=2.0)
    pa, pb = _static_pressures(crane, 0.33, 0.323, 400.0)
    lift: list[float] = []
    sat: list[bool] = []
    for k in range(3000):  # full joystick, then released into the damping band while the pressure oscillates
        js = 10.0 if k < 1500 else 2.0
        o = ctl.step(js, 0.0, 0.33, 0.323, 0.0, pa + 8e6 * math.sin(2 * math.pi * 2.0 * k * 0.002), pb)
        lift.append(o.lift_valve_v)
        sat.append(o.valve_saturated)
        assert abs(o.lift_valve_v) <= 10.0
        assert not o.valve_saturated or abs(o.lift_valve_v) == 10.0
    assert sum(sat[1500:]) > 10  # filtered ~10 V + up to 5 V of damping: clipped, not 15 V
    o = ctl.step(0.0, -12.0, 0.33, 0.323, 0.0, pa, pb)
    for _ in range(2000):
        o = ctl.step(0.0, -12.0, 0.33, 0.323, 0.0, pa, pb)
    assert o.jib_valve_v == -10.0 and o.valve_saturated
    ctl5 = Controller(fmap, crane, 0.002, damping=False, valve_limit_v=5.0)
    for _ in range(2000):
        o = ctl5.step(8.0, 0.0, 0.33, 0.323, 0.0, tip_mass_kg=400.0)
    assert o.lift_valve_v == 5.0 and o.valve_saturated


# ------------------------------------------------------------------------------------------ item 6
def test_default_efficiency_reads_the_model_mass(fmap, crane):
    """Static pressures of the (lossless) model: eta = 1 recovers the mass, 0.95 read it 7-20 % light."""
    assert DEFAULT_EFFICIENCY == 1.0
    for m in (0.0, 225.0, 600.0):
        pa, pb = _static_pressures(crane, 0.33, 0.323, m)
        est = [Controller(fmap, crane, 0.002, damping=False, efficiency=eta, estimator="thesis")
               for eta in (DEFAULT_EFFICIENCY, 0.95)]
        for _ in range(600):
            o1 = est[0].step(0.0, 0.0, 0.33, 0.323, 0.0, pa, pb)
            o2 = est[1].step(0.0, 0.0, 0.33, 0.323, 0.0, pa, pb)
        assert o1.tip_mass_kg == pytest.approx(m, abs=1e-6) or (m == 0.0 and o1.tip_mass_kg == 0.0)
        if m > 0:
            assert 0.05 < (m - o2.tip_mass_kg) / m < 0.25 and o2.f1_hz > o1.f1_hz


# ------------------------------------------------------------------------------------------ refusals
@pytest.mark.parametrize("h", [1e-9, 1e-5, 0.2])
def test_sample_time_outside_the_range_is_refused(fmap, crane, h):
    with pytest.raises(ValidationError, match=r"sample_time_s = .* outside the allowed range \[0.0001, 0.05\] s"):
        Controller(fmap, crane, h)


def test_slow_sample_time_allowed_without_the_estimator(fmap, crane):
    with pytest.raises(ValidationError, match="cutoff_hz"):
        Controller(fmap, crane, 0.025, estimator="thesis")  # its 5 Hz differentiators: h <= 15.9 ms
    with pytest.raises(ValidationError, match="cutoff_hz"):
        Controller(fmap, crane, 0.04)  # the motion estimator's 3 Hz filters: h <= 26.5 ms
    ctl = Controller(fmap, crane, 0.04, estimate_mass=False)
    assert ctl.estimator is None and math.isfinite(ctl.step(1.0, 0.0, 0.33, 0.323, tip_mass_kg=400.0).f1_hz)
    with pytest.raises(ValidationError, match="tip_mass_kg: required"):
        ctl.step(1.0, 0.0, 0.33, 0.323, 0.0, 1e7, 1e6)


def test_map_of_another_crane_is_refused(fmap):
    with pytest.raises(ValidationError, match="crane: the coefficient file is for crane 'tj71f72', the variant is 'patu655'"):
        Controller(fmap, load_crane("patu655"), 0.002)
    Controller(fmap, load_crane("tj71f72-calibrated"), 0.002)  # the calibrated variant is the same crane
    Controller(fmap, load_crane("patu655"), 0.002, allow_crane_mismatch=True)
