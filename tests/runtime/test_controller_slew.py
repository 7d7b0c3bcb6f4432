"""Controller slew channel (issue 18): joystick_slew_v filtered on the lateral map f_lat(X, Y, m, s_E).

The coefficient file has two synthetic maps of TJ71F72 fitted with ``fit_surface`` (vertical
f = 1.2 + 0.8 X - 0.3 Y + 150 / (m + 250), lateral f = 1 + 0.3 X - 0.2 Y - 0.0005 m [Hz]). The references are
computed independently: f_lat from the SurfaceFit (not the FrequencyMap), fed to a standalone filter.
"""

from __future__ import annotations

import math
import tracemalloc

import numpy as np
import pandas as pd
import pytest

from freqmap.errors import ValidationError
from freqmap.fit import coeffs_from_fits, fit_surface, save_coeffs
from freqmap.runtime import AdaptiveLowPass2, Controller, FrequencyMap, InputShaper

H = 0.002  # sample time [s]


def _fit(f):
    x, y, m = np.meshgrid(np.linspace(0.185, 0.61, 6), np.linspace(0.134, 0.73, 6), [0.0, 200.0, 400.0, 600.0, 800.0],
                          indexing="ij")
    x, y, m = x.ravel(), y.ravel(), m.ravel()
    t = pd.DataFrame({"crane": "tj71f72", "lift_stroke_m": x, "jib_stroke_m": y, "tip_mass_kg": m,
                      "f1_hz": f(x, y, m), "status": "ok"})
    return fit_surface(t, extension_jib_stroke_range_m=(0.2, 0.6), extension_range_m=(0.0, 1.0))


@pytest.fixture(scope="module")
def two():
    fits = {"vertical": _fit(lambda x, y, m: 1.2 + 0.8 * x - 0.3 * y + 150.0 / (m + 250.0)),
            "lateral": _fit(lambda x, y, m: 1.0 + 0.3 * x - 0.2 * y - 0.0005 * m)}
    doc = coeffs_from_fits(fits, source_sha256="0" * 64, model={"dimension": "3d", "slew_angle_deg": 0.0})
    return fits, doc


@pytest.fixture(scope="module")
def path(two, tmp_path_factory):
    return save_coeffs(two[1], tmp_path_factory.mktemp("slew") / "two.json")


def _trajectory(n):
    """Pose, mass and joysticks per sample: strokes and mass sweep inside the box, slew steps and reverses."""
    k = np.arange(n)
    x = 0.2 + 0.4 * (0.5 + 0.5 * np.sin(2 * np.pi * k / n))
    y = 0.15 + 0.55 * k / n
    m = 100.0 + 600.0 * (k > n // 3)  # a payload picked up: f_lat jumps
    s = np.where((y >= 0.2) & (y <= 0.6), 0.5, 0.0)
    slew = np.where(k < n // 2, 6.0, -4.0) + 0.5 * np.sin(k / 7.0)
    lift = 3.0 * np.cos(k / 50.0)
    return x, y, m, s, slew, lift


@pytest.mark.parametrize("shaper", [None, "zvd"])
def test_slew_output_is_a_standalone_filter_on_f_lateral(two, path, crane, shaper):
    fits, doc = two
    tuning = 0.3
    kw = {"tuning": tuning} if shaper is None else {"shaper": shaper}
    ctl = Controller.from_file(path, crane, H, damping=False, **kw)
    assert ctl.lateral_map.family == "lateral" and ctl.map.family == "vertical"
    plain = Controller(FrequencyMap.from_dict(doc), crane, H, damping=False, **kw)  # no slew channel
    f_min = FrequencyMap.from_dict(doc, "lateral").f_min_hz
    ref = (AdaptiveLowPass2(H, zeta=0.95, tuning=tuning) if shaper is None
           else InputShaper(H, shaper, zeta=ctl.shaper_zeta, min_f1_hz=f_min))
    omega_per_hz = (tuning if shaper is None else 1.0) * 2.0 * math.pi
    n = 3000
    x, y, m, s, slew, lift = _trajectory(n)
    f_lat = fits["lateral"].evaluate(x, y, m, s)  # independent of FrequencyMap
    worst = 0.0
    for i in range(n):
        o = ctl.step(lift[i], 0.0, x[i], y[i], s[i], tip_mass_kg=m[i], joystick_slew_v=slew[i])
        r = ref.step_omega(slew[i], omega_per_hz * f_lat[i])
        worst = max(worst, abs(o.slew_valve_v - r))
        assert o.f_lateral_hz == pytest.approx(f_lat[i], rel=1e-12)
        assert o.omega_lateral_rad_s == pytest.approx(omega_per_hz * f_lat[i], rel=1e-12)
        assert not o.lateral_clamped and not o.bad_sample
        p = plain.step(lift[i], 0.0, x[i], y[i], s[i], tip_mass_kg=m[i])
        assert (o.lift_valve_v, o.jib_valve_v, o.f1_hz) == (p.lift_valve_v, p.jib_valve_v, p.f1_hz)
    assert worst < 1e-9, worst  # the map's f_lat differs from the fit's by rounding only
    assert abs(ctl.out.slew_valve_v) > 1.0  # the channel did carry the command


def test_bad_slew_sample_is_held(path, crane):
    ctl = Controller.from_file(path, crane, H, damping=False)
    twin = Controller.from_file(path, crane, H, damping=False)  # never sees the bad samples
    for k in range(200):
        ctl.step(1.0, 0.0, 0.3, 0.4, 0.0, tip_mass_kg=300.0, joystick_slew_v=2.0 + 0.01 * k)
        twin.step(1.0, 0.0, 0.3, 0.4, 0.0, tip_mass_kg=300.0, joystick_slew_v=2.0 + 0.01 * k)
    held = ctl.out.as_dict()
    for bad in (math.nan, math.inf, 25.0, -20.5):  # 2 x the 10 V valve range is the most a joystick may give
        o = ctl.step(1.0, 0.0, 0.3, 0.4, 0.0, tip_mass_kg=300.0, joystick_slew_v=bad)
        assert o.bad_sample and o.bad_field == "joystick_slew_v"
        assert {k: v for k, v in o.as_dict().items() if k not in ("bad_sample", "bad_field")} == {
            k: v for k, v in held.items() if k not in ("bad_sample", "bad_field")}
    assert ctl.allowed_range("joystick_slew_v") == (-20.0, 20.0)
    for _ in range(50):  # continues as if the bad samples had not existed
        o = ctl.step(1.0, 0.0, 0.3, 0.4, 0.0, tip_mass_kg=300.0, joystick_slew_v=-3.0)
        t = twin.step(1.0, 0.0, 0.3, 0.4, 0.0, tip_mass_kg=300.0, joystick_slew_v=-3.0)
        assert not o.bad_sample and o.slew_valve_v == t.slew_valve_v


def test_slew_valve_is_clipped_and_flagged(path, crane):
    ctl = Controller.from_file(path, crane, H, damping=False, valve_limit_v=5.0)
    for _ in range(3000):  # 6 s: f_lat >= 0.6 Hz, the 25 % low-pass has settled
        o = ctl.step(0.0, 0.0, 0.3, 0.4, 0.0, tip_mass_kg=300.0, joystick_slew_v=8.0)
    assert o.slew_valve_v == 5.0 and o.valve_saturated and o.lift_valve_v == pytest.approx(0.0, abs=1e-12)
    for _ in range(3000):
        o = ctl.step(0.0, 0.0, 0.3, 0.4, 0.0, tip_mass_kg=300.0, joystick_slew_v=-9.0)
    assert o.slew_valve_v == -5.0 and o.valve_saturated
    for _ in range(3000):
        o = ctl.step(0.0, 0.0, 0.3, 0.4, 0.0, tip_mass_kg=300.0, joystick_slew_v=4.0)
    # inside the range again: not clipped (the filter is still settling from -9 V: within 0.1 % of the 13 V step)
    assert not o.valve_saturated and o.slew_valve_v == pytest.approx(4.0, abs=0.013)


def test_lateral_clamped(path, crane):
    ctl = Controller.from_file(path, crane, H, damping=False)
    o = ctl.step(0.0, 0.0, 0.3, 0.4, 0.0, tip_mass_kg=300.0, joystick_slew_v=1.0)
    assert not o.lateral_clamped and not o.clamped
    o = ctl.step(0.0, 0.0, 0.65, 0.4, 0.0, tip_mass_kg=300.0, joystick_slew_v=1.0)  # X above the box [0.185, 0.61]
    assert o.lateral_clamped and o.clamped and not o.bad_sample
    assert o.f_lateral_hz == pytest.approx(ctl.lateral_map.lowest_frequency_hz(0.61, 0.4, 300.0), rel=1e-14)
    o = ctl.step(0.0, 0.0, 0.3, 0.4, 0.0, tip_mass_kg=900.0, joystick_slew_v=1.0)  # above the crane's 800 kg
    assert o.lateral_clamped


def test_without_a_lateral_map_slew_must_be_zero(two, crane):
    _, doc = two
    ctl = Controller(FrequencyMap.from_dict(doc), crane, H, damping=False)
    assert ctl.lateral_map is None and ctl.slew_filter is None
    o = ctl.step(1.0, 0.0, 0.3, 0.4, 0.0, tip_mass_kg=300.0)
    assert o.slew_valve_v == 0.0 and math.isnan(o.f_lateral_hz) and not o.lateral_clamped
    with pytest.raises(ValidationError, match=r"joystick_slew_v = 2.0 V: this Controller has no slew channel"):
        ctl.step(1.0, 0.0, 0.3, 0.4, 0.0, tip_mass_kg=300.0, joystick_slew_v=2.0)
    o = ctl.step(1.0, 0.0, 0.3, 0.4, 0.0, tip_mass_kg=300.0, joystick_slew_v=math.nan)  # still a bad sample
    assert o.bad_sample and o.bad_field == "joystick_slew_v"
    with pytest.raises(ValidationError, match="lateral_map: a map of family 'vertical', expected 'lateral'"):
        Controller(FrequencyMap.from_dict(doc), crane, H, lateral_map=FrequencyMap.from_dict(doc))
    with pytest.raises(ValidationError, match="frequency_map: a map of family 'lateral'"):
        Controller(FrequencyMap.from_dict(doc, "lateral"), crane, H)


def test_slew_step_allocates_nothing_that_stays(path, crane):
    """As tests/runtime/test_controller_shaper.py: after a warm-up, 5000 steps with the slew channel leave no
    allocated memory behind (float scalars replace freed ones)."""
    ctl = Controller.from_file(path, crane, H, damping=False)
    for k in range(500):
        ctl.step(1.0 + (k % 5), -1.0, 0.33, 0.323, 0.0, tip_mass_kg=400.0, joystick_slew_v=2.0 - (k % 3))
    tracemalloc.start()
    try:
        before = tracemalloc.take_snapshot()
        for k in range(5000):
            ctl.step(1.0 + (k % 7), -1.0, 0.33 + 1e-5 * k, 0.323, 0.0, tip_mass_kg=400.0,
                     joystick_slew_v=1.0 - (k % 4))
        after = tracemalloc.take_snapshot()
    finally:
        tracemalloc.stop()
    grown = sum(s.size_diff for s in after.compare_to(before, "filename") if "freqmap" in str(s.traceback))
    assert grown < 1024
