"""The steppers of freqmap.simulate are the runtime objects, unchanged: same outputs bit for bit."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from freqmap.errors import ValidationError
from freqmap.fit import load_coeffs
from freqmap.paths import MAPS_DIR
from freqmap.runtime import Controller, FrequencyMap, RampLimiter
from freqmap.simulate import ControllerSettings, make_stepper, parse_controller, parse_scenario
from freqmap.variants import load_crane

H = 0.01


def _inputs(n=300):
    rng = np.random.default_rng(3)
    t = np.arange(n) * H
    lift = np.where((t > 0.5) & (t < 2.0), 6.0, 0.0)
    return (lift, 0.5 * lift, 0.2 + 0.05 * t / t[-1], 0.3 + 0.0 * t,
            6e6 + 2e5 * rng.standard_normal(n), 1e6 + 1e4 * rng.standard_normal(n))


def test_adaptive_stepper_is_the_runtime_controller():
    crane = load_crane("patu655")
    fmap = FrequencyMap.from_dict(load_coeffs(MAPS_DIR / "patu655-appendix-a.json"))
    st = make_stepper(parse_controller("af25+sa2"), crane, H, fmap, ControllerSettings())
    ref = Controller(fmap, crane, H, tuning=0.25, zeta=0.95, damping=True, damping_gain=2.0)
    for jl, jj, x, y, pa, pb in zip(*_inputs(), strict=True):
        got = st.step(jl, jj, x, y, 0.0, pa, pb, None)
        o = ref.step(jl, jj, x, y, 0.0, pa, pb)
        assert got == (o.lift_valve_v, o.jib_valve_v, o.damping_v, o.tip_mass_estimate_kg, o.f1_hz, o.tip_mass_std_kg,
                       o.tip_mass_kg)


@pytest.mark.parametrize("name, ramp_s", [("ramp0.4", 0.4), ("ramp0.8", 0.8)])
def test_ramp_stepper_is_the_rate_limiter(name, ramp_s):
    crane = load_crane("tj71f72-calibrated")
    st = make_stepper(parse_controller(name), crane, H, None, ControllerSettings())
    ref = RampLimiter(H, ramp_s, 10.0)
    out = [st.step(jl, jj, 0.3, 0.3, 0.0, 0.0, 0.0, None) for jl, jj, *_ in zip(*_inputs(), strict=True)]
    ramp = [ref.step(jl) for jl in _inputs()[0]]
    assert [o[0] for o in out] == ramp
    assert max(np.diff([o[0] for o in out])) == pytest.approx(10.0 / ramp_s * H)  # full scale in ramp_s
    assert math.isnan(out[0][3])


def test_raw_stepper_passes_the_joystick():
    st = make_stepper(parse_controller("raw"), load_crane("tj71f72-calibrated"), H, None, ControllerSettings())
    assert st.step(3.5, -1.0, 0.3, 0.3, 0.0, 0.0, 0.0, None)[:3] == (3.5, -1.0, 0.0)


@pytest.mark.parametrize("name, shaper, gain", [("zv", "zv", 0.0), ("mzv", "mzv", 0.0), ("zvd", "zvd", 0.0),
                                                ("ei", "ei", 0.0), ("2hump_ei", "2hump_ei", 0.0),
                                                ("zvd+sa1", "zvd", 1.0)])
def test_shaper_stepper_is_the_runtime_controller_with_that_shaper(name, shaper, gain):
    crane = load_crane("patu655")
    fmap = FrequencyMap.from_dict(load_coeffs(MAPS_DIR / "patu655-appendix-a.json"))
    spec = parse_controller(name)
    assert (spec.kind, spec.shaper, spec.damping_gain, spec.needs_map) == ("shaper", shaper, gain, True)
    st = make_stepper(spec, crane, H, fmap, ControllerSettings())
    ref = Controller(fmap, crane, H, shaper=shaper, damping=gain > 0.0, damping_gain=gain or 1.0)
    outs = []
    for jl, jj, x, y, pa, pb in zip(*_inputs(), strict=True):
        got = st.step(jl, jj, x, y, 0.0, pa, pb, None)
        o = ref.step(jl, jj, x, y, 0.0, pa, pb)
        assert got == (o.lift_valve_v, o.jib_valve_v, o.damping_v, o.tip_mass_estimate_kg, o.f1_hz, o.tip_mass_std_kg,
                       o.tip_mass_kg)
        outs.append(got[0])
    # it shapes: the output differs from the joystick while the shaper's impulses arrive, and is no low-pass
    assert max(abs(a - b) for a, b in zip(outs, _inputs()[0], strict=True)) > 1.0


@pytest.mark.parametrize("bad", ["zvdd", "2hump", "afzvd", "zvd+sa0", "zvd+sa20", "ei25"])
def test_bad_shaper_names_are_refused(bad):
    why = "damping gain" if "+sa" in bad else "or a shaper zv/mzv/zvd/ei/2hump_ei"
    with pytest.raises(ValidationError, match=rf"^controllers\[2\] = '{re.escape(bad)}': .*{why}"):
        parse_controller(bad, "controllers[2]")


def test_shaper_controllers_need_a_map_in_a_scenario():
    doc = {"crane": "tj71f72-calibrated", "duration_s": 3.0, "controllers": ["raw", "zvd"],
           "pose": {"lift_stroke_m": 0.25, "jib_stroke_m": 0.4, "tip_mass_kg": 225.0},
           "command": {"profile": "step", "level_v": 3.0, "start_s": 0.2, "hold_s": 1.0}}
    with pytest.raises(ValidationError, match=r"\['zvd'\] need a coefficient file"):
        parse_scenario(doc)
