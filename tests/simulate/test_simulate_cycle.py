"""Loading cycles (freqmap.simulate.cycle, issue 26): the scenario format, the operator model against an
independent plant, payload events, the cycle metrics, and the shipped cycle's target.

The operator is checked on a plant of known behaviour (strokes that move at c x joystick, no dynamics; a tip
that rings at a known amplitude), so that what it does can be computed by hand; the shipped cycle runs the
time-domain crane (slow tests).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from freqmap.errors import ValidationError
from freqmap.simulate import load_scenario, parse_controller
from freqmap.simulate.cycle import (
    DONE,
    CycleSpec,
    Operator,
    Waypoint,
    cycle_metrics,
    parse_cycle,
    tip_jacobian,
)
from freqmap.simulate.loop import resolve_map, simulate_controller
from freqmap.variants import load_crane
from freqmap.variants.kinematics import pose

CRANE = load_crane("tj71f72-calibrated")
H = 0.01


def _spec(**kw) -> CycleSpec:
    wps = (Waypoint("grab", 0.30, 0.35, True, 0.5, 300.0), Waypoint("lift", 0.42, 0.40),
           Waypoint("drop", 0.45, 0.60, True, 0.5, -300.0))
    return CycleSpec(wps, **kw)


def _drive(spec: CycleSpec, ring_m: float = 0.0, decay_s: float = 1.0, delay_s: float = 0.0, t_end: float = 30.0):
    """The operator on an integrator plant: d(stroke)/dt = 0.01 m/s per V of joystick, applied ``delay_s`` late
    (a pure delay, as a filter's); the tip is the rigid kinematics plus a ring of ``ring_m`` that starts at
    each stop and decays with ``decay_s``."""
    op = Operator(spec, CRANE, H, 225.0)
    s = np.array([0.45, 0.66])
    lag = int(round(delay_s / H))
    queue = [np.zeros(2)] * (lag + 1)
    masses, t_ring, phases = [], -1e9, []
    for k in range(int(t_end / H)):
        t = k * H
        tip = np.asarray(pose(CRANE, s[0], s[1]).j5) + ring_m * math.exp(-(t - t_ring) / decay_s) * np.array(
            [0.0, math.sin(2 * math.pi * 1.5 * t)])
        j = np.array(op.step(t, s[0], s[1], tip[0], tip[1], delay_s))
        queue.append(j)
        applied = queue.pop(0)
        if np.any(applied != 0.0):
            t_ring = t  # the ring restarts while the crane is driven
        s = s + 0.01 * applied * H
        masses.append(op.mass_kg)
        phases.append(op.index)
        if op.done_s is not None:
            break
    return op, s, np.array(masses), np.array(phases)


def test_operator_reaches_every_waypoint_and_applies_the_payload_events():
    spec = _spec()
    op, s, masses, phases = _drive(spec)
    assert op.done_s is not None
    # ends within the position tolerance of the last waypoint (rigid tip, the Jacobian's linearisation)
    err = tip_jacobian(CRANE, 0.45, 0.60) @ (s - np.array([0.45, 0.60]))
    assert float(np.hypot(*err)) <= spec.position_tolerance_m
    assert masses.max() == pytest.approx(525.0) and masses[-1] == pytest.approx(225.0)
    assert list(dict.fromkeys(phases.tolist())) == [0, 1, 2, DONE]
    # the joystick never exceeded the operator's full push
    assert max(abs(v) for v in op._joy) <= spec.max_joystick_v


def test_operator_waits_for_the_sway_to_die_out():
    """A tip that rings 0.2 m after each stop and decays with 2 s: the end criterion (sway < 0.03 m) holds no
    earlier than the ring needs to fall under the threshold, about 2 s x ln(0.2 / 0.03) = 3.8 s after the last
    motion; without ringing the cycle ends sooner by about that."""
    calm, *_ = _drive(_spec())
    ringing, *_ = _drive(_spec(), ring_m=0.2, decay_s=2.0)
    assert ringing.done_s - calm.done_s > 2 * 2.0 * math.log(0.2 / 0.03) * 0.8  # two settle waypoints


def test_operator_anticipates_a_delay():
    """With a 0.6 s pure delay (a shaper's) the operator lets go early (s + rate x delay) and the cycle ends;
    without the anticipation (told no delay) he overshoots and needs longer."""
    anticipating, s, *_ = _drive(_spec(), delay_s=0.6)
    assert anticipating.done_s is not None
    err = tip_jacobian(CRANE, 0.45, 0.60) @ (s - np.array([0.45, 0.60]))
    assert float(np.hypot(*err)) <= _spec().position_tolerance_m


def test_cycle_metrics_by_hand():
    t = np.arange(0, 10.0, H)
    n = len(t)
    ring = 0.05 * np.sin(2 * math.pi * 2.0 * t)
    phase = np.where(t < 6.0, 0.0, DONE)
    s = {"time_s": t, "joystick_lift_v": np.where(t < 5.0, 1.0, 0.0), "joystick_jib_v": np.zeros(n),
         "cycle_phase": phase, "tip_x_m": 3.0 + 0.1 * t, "tip_y_m": 1.0 + ring,
         "lift_pressure_a_pa": np.full(n, 5e6), "lift_pressure_b_pa": np.full(n, 1e5),
         "jib_pressure_a_pa": np.linspace(-9e4, 2e7, n), "jib_pressure_b_pa": np.full(n, 3e6),
         "hydraulic_energy_j": 1e3 * t}
    m = cycle_metrics(s, 1.5)
    assert m["cycle_done"] and m["cycle_time_s"] == pytest.approx(6.0)
    # the 2 Hz ring passes the 0.75 Hz high-pass; its RMS is 0.05 / sqrt(2); the 0.1 m/s drift does not count
    assert m["sway_rms_m"] == pytest.approx(0.05 / math.sqrt(2), rel=0.05)
    assert m["peak_chamber_pressure_pa"] == 2e7 and m["min_chamber_pressure_pa"] == -9e4
    assert m["hydraulic_energy_j"] == pytest.approx(6e3)


def test_cycle_scenario_is_validated():
    sec = {"profile": "cycle", "waypoints": [{"name": "a", "lift_stroke_m": 0.3, "jib_stroke_m": 0.4, "settle": True,
                                              "payload_kg": 300.0}]}
    spec = parse_cycle(sec, CRANE, 225.0, "x.toml")
    assert spec.final_mass_kg(225.0) == 525.0
    for bad, msg in ((dict(sec, max_joystick_v=30.0), "max_joystick_v"),
                     (dict(sec, waypoints=[{"lift_stroke_m": 0.3, "jib_stroke_m": 0.4}]), "settle = true"),
                     (dict(sec, waypoints=[{"lift_stroke_m": 3.0, "jib_stroke_m": 0.4, "settle": True}]), "lift_stroke_m"),
                     (dict(sec, waypoints=[{"lift_stroke_m": 0.3, "jib_stroke_m": 0.4, "settle": True,
                                            "payload_kg": 900.0}]), "tip mass after it"),
                     (dict(sec, speed=1.0), "unknown key")):
        with pytest.raises(ValidationError, match=msg):
            parse_cycle(bad, CRANE, 225.0, "x.toml")


def test_shipped_cycle_runs_by_name():
    scn = load_scenario("loading_cycle")
    assert scn.cycle is not None and [w.name for w in scn.cycle.waypoints] == ["grab", "lift", "swing", "drop"]
    assert scn.cycle.final_mass_kg(scn.point.tip_mass_kg) == scn.point.tip_mass_kg


@pytest.mark.slow
def test_shipped_cycle_payload_events_reach_the_estimate_and_the_pressures_hold():
    """af30 on the shipped cycle: the true tip mass steps 225 -> 525 -> 225 kg, the payload estimate moves by
    more than 200 kg after the grab (the estimator sees the log), no chamber below -0.1 MPa gauge."""
    scn = load_scenario("loading_cycle")
    coeffs, _ = resolve_map(scn, scn.crane())
    s = simulate_controller(scn, parse_controller("af30"), coeffs)
    assert s["tip_mass_kg"].max() == pytest.approx(525.0) and s["tip_mass_kg"][-1] == pytest.approx(225.0)
    phase = s["cycle_phase"]
    before = np.nanmedian(s["tip_mass_estimate_kg"][phase == 0][:100])
    lifting = np.nanmedian(s["tip_mass_estimate_kg"][phase == 2])
    assert lifting - before > 200.0, (before, lifting)
    assert min(s[k].min() for k in ("lift_pressure_a_pa", "lift_pressure_b_pa", "jib_pressure_a_pa",
                                    "jib_pressure_b_pa")) >= -0.1e6
    assert (phase == DONE).any()


@pytest.mark.slow
def test_shipped_cycle_a_shaper_beats_the_ramp_by_ten_percent_without_more_sway():
    """Issue 26's target: on the shipped cycle a controller's cycle time <= 0.9 x the 0.4 s ramp's with no more
    residual sway (measured: zvd 13.3 s against 20.2 s, 0.66 x; sway RMS 0.61 x)."""
    scn = load_scenario("loading_cycle")
    coeffs, _ = resolve_map(scn, scn.crane())
    m = {}
    for name in ("ramp0.4", "zvd"):
        m[name] = cycle_metrics(simulate_controller(scn, parse_controller(name), coeffs), 1.3)
    assert m["ramp0.4"]["cycle_done"] and m["zvd"]["cycle_done"]
    assert m["zvd"]["cycle_time_s"] <= 0.9 * m["ramp0.4"]["cycle_time_s"]
    assert m["zvd"]["sway_rms_m"] <= m["ramp0.4"]["sway_rms_m"]
