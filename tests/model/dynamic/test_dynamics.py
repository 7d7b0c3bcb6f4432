"""The crane in time (freqmap.model.dynamic.crane, issue 16): pluck frequency, static hold, valve flow, reproducibility.

Independent references: the pluck test against the linearisation of the same build (``linearize_model``,
which is what ``freqmap linearize`` prints), the flow test against the orifice equation evaluated by hand from
the simulated pressures, the implicit orifice step against its defining equation.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from freqmap.errors import ValidationError
from freqmap.model import CraneModel, OperatingPoint, linearize_model
from freqmap.model.dynamic.crane import (
    SAMPLE_FIELDS,
    DynamicCrane,
    TimeIntegration,
    _implicit_orifice_pressure_pa,
    orifice_flow_m3_s,
    spool_opening,
)
from freqmap.variants import load_crane

SAMPLE_S = 0.01


def _ringing_frequency_hz(t: np.ndarray, y: np.ndarray, n_half_periods: int = 8) -> float:
    """Mean frequency [Hz] from linearly interpolated zero crossings of y about its late mean."""
    yy = y - y[len(y) // 2:].mean()
    s = np.sign(yy)
    i = np.where(s[1:] != s[:-1])[0]
    tz = t[i] - yy[i] * (t[i + 1] - t[i]) / (yy[i + 1] - yy[i])
    tz = tz[: n_half_periods + 1]
    return 1.0 / (2.0 * float(np.mean(np.diff(tz))))


def _pose(crane, fx: float, fy: float, mass_kg: float) -> OperatingPoint:
    lx, hx = crane.lift_cylinder.stroke_range_m
    ly, hy = crane.jib_cylinder.stroke_range_m
    return OperatingPoint(lx + fx * (hx - lx), ly + fy * (hy - ly), 0.0, mass_kg)


@pytest.mark.parametrize("name", ["tj71f72", "tj71f100", "patu655"])
@pytest.mark.parametrize("pose", [(0.3, 0.3, 200.0), (0.7, 0.6, 400.0)])
def test_pluck_rings_at_the_linearised_f1(name, pose):
    """A small tip-load step from the static equilibrium, valve closed: the free vibration about the offset
    equilibrium (a release from that offset, run backwards; linear regime) rings at f1 within 2 %."""
    crane = load_crane(name)
    point = _pose(crane, *pose)
    f1 = linearize_model(CraneModel(crane, point=point), n_modes=2).f1_hz
    dyn = DynamicCrane(crane, point)
    dyn.set_tip_force_n(0.0, -0.02 * 9.81 * max(point.tip_mass_kg, 100.0))
    n = int(round(max(3.0, 6.0 / f1) / SAMPLE_S))
    t, y = np.empty(n), np.empty(n)
    for k in range(n):
        dyn.advance(SAMPLE_S)
        t[k], y[k] = dyn.time_s, dyn.tip_position_m()[1]
    f_ring = _ringing_frequency_hz(t, y)
    assert f_ring == pytest.approx(f1, rel=0.02), (name, point, f_ring, f1)


def test_after_a_tip_mass_change_it_rings_at_the_new_masss_f1():
    """A sudden release (800 -> 200 kg, valve closed): the crane rings at the linearised f1 of the new mass
    within 2 %, not at the old one (Exudyn's reuse of constant mass matrices kept the old inertia: it rang at
    the 800 kg f1, 37 % lower)."""
    crane = load_crane("tj71f72")
    point = _pose(crane, 0.5, 0.5, 800.0)
    f_old = linearize_model(CraneModel(crane, point=point), n_modes=2).f1_hz
    f_new = linearize_model(CraneModel(crane, point=_pose(crane, 0.5, 0.5, 200.0)), n_modes=2).f1_hz
    assert f_new > 1.3 * f_old
    dyn = DynamicCrane(crane, point)
    dyn.set_tip_mass_kg(200.0)
    n = int(round(6.0 / f_new / SAMPLE_S))
    t, y = np.empty(n), np.empty(n)
    for k in range(n):
        dyn.advance(SAMPLE_S)
        t[k], y[k] = dyn.time_s, dyn.tip_position_m()[1]
    f_ring = _ringing_frequency_hz(t, y)
    assert f_ring == pytest.approx(f_new, rel=0.02), (f_ring, f_new, f_old)


def test_static_hold_drifts_less_than_a_millimetre_in_ten_seconds():
    crane = load_crane("tj71f72")
    dyn = DynamicCrane(crane, _pose(crane, 0.5, 0.5, 400.0))
    y0 = dyn.tip_position_m().copy()
    for _ in range(int(round(10.0 / SAMPLE_S))):
        dyn.advance(SAMPLE_S)
    drift = float(np.hypot(*(dyn.tip_position_m() - y0)))
    assert dyn.time_s == pytest.approx(10.0)
    assert drift < 1e-3, drift


def test_valve_at_a_fixed_opening_drives_the_cylinder_at_q_over_a():
    """Steady lift at 30 % opening: stroke rate = Q_A / A_A = Q_B / A_B (orifice flows from the simulated
    pressures, by hand) within 2 %."""
    crane = load_crane("tj71f72")
    v = crane.valves
    cyl = crane.lift_cylinder
    dyn = DynamicCrane(crane, _pose(crane, 0.3, 0.5, 400.0))
    dyn.set_valve_commands_v(0.3 * v.command_range_v[1], 0.0)
    strokes, times = [], []
    for _ in range(int(round(2.5 / SAMPLE_S))):
        dyn.advance(SAMPLE_S)
        strokes.append(dyn.stroke_m("lift_cylinder"))
        times.append(dyn.time_s)
    rate = (strokes[-1] - strokes[-21]) / (times[-1] - times[-21])  # mean over the last 0.2 s
    pa, pb = dyn.pressures_pa()[:2]
    u = spool_opening(0.3 * v.command_range_v[1], v)
    assert u == pytest.approx(0.3)
    qa = orifice_flow_m3_s(u, crane.hydraulics.supply_pressure_pa - pa, v.lift_nominal_flow_m3_s,
                           v.nominal_pressure_drop_pa)
    qb = orifice_flow_m3_s(u, pb - v.tank_pressure_pa, v.lift_nominal_flow_m3_s, v.nominal_pressure_drop_pa)
    assert rate > 0.0
    assert rate == pytest.approx(qa / cyl.piston_area_m2, rel=0.02)
    assert rate == pytest.approx(qb / cyl.rod_side_area_m2, rel=0.02)


def test_a_run_is_bit_reproducible():
    crane = load_crane("tj71f72")
    point = _pose(crane, 0.4, 0.5, 300.0)

    def run() -> np.ndarray:
        dyn = DynamicCrane(crane, point)
        rows = []
        for k in range(100):
            dyn.set_valve_commands_v(5.0 if 10 <= k < 50 else 0.0, -2.0 if k < 30 else 0.0)
            dyn.advance(SAMPLE_S)
            rows.append(dyn.sample())
        return np.array(rows)

    a, b = run(), run()
    assert a.shape == (100, len(SAMPLE_FIELDS))
    assert np.array_equal(a, b)


@pytest.mark.parametrize("p, source, c", [(5e6, 2.1e7, 300.0), (2.2e7, 2.1e7, 300.0), (1e5, 1e5, 50.0),
                                          (3e6, 1e5, 1e3)])
def test_implicit_orifice_step_solves_its_equation(p, source, c):
    q = _implicit_orifice_pressure_pa(p, source, c)
    d = source - q
    assert q == pytest.approx(p + c * math.copysign(math.sqrt(abs(d)), d), rel=1e-12, abs=1e-6)


def test_spool_opening_and_settings_are_checked():
    v = load_crane("tj71f72").valves
    assert spool_opening(20.0, v) == 1.0 and spool_opening(-5.0, v) == pytest.approx(-0.5)
    with pytest.raises(ValidationError, match="step_s"):
        TimeIntegration(step_s=0.1)
    crane = load_crane("tj71f72")
    dyn = DynamicCrane(crane, _pose(crane, 0.5, 0.5, 0.0))
    with pytest.raises(ValidationError, match="multiple of the step"):
        dyn.advance(0.003)


def test_tip_mass_change_settles_on_the_static_force_of_the_new_mass():
    """A grab during a run (valve closed): the lift cylinder's mean force after the change equals the static
    force of a fresh model built at the new mass (independent static solve) within 1 %, and a release back to
    the first mass returns to the first static force."""
    crane = load_crane("tj71f72")
    p0 = OperatingPoint(0.35, 0.45, 0.0, 400.0)
    dyn = DynamicCrane(crane, p0)
    force0 = -dyn.actuators["lift_cylinder"].tension_n()
    fresh = DynamicCrane(crane, OperatingPoint(0.35, 0.45, 0.0, 600.0))
    force_fresh = -fresh.actuators["lift_cylinder"].tension_n()
    assert force_fresh > force0 * 1.2  # the change is large enough to see

    def mean_lift_force(seconds: float) -> float:
        f = []
        for _ in range(int(round(seconds / SAMPLE_S))):
            dyn.advance(SAMPLE_S)
            p = dyn.pressures_pa()
            f.append(p[0] * crane.lift_cylinder.piston_area_m2 - p[1] * crane.lift_cylinder.rod_side_area_m2)
        # mean over the whole ringing periods of the last half (between its first and last upward crossings
        # of the mean): the ringing decays slowly, so a window of any other length keeps a part of a swing
        g = np.asarray(f[len(f) // 2:])
        up = np.nonzero((g[:-1] < g.mean()) & (g[1:] >= g.mean()))[0]
        return float(np.mean(g[up[0]:up[-1]]))

    dyn.set_tip_mass_kg(600.0)
    assert dyn.tip_mass_kg == 600.0 and dyn.sample()[SAMPLE_FIELDS.index("tip_mass_kg")] == 600.0
    assert mean_lift_force(3.0) == pytest.approx(force_fresh, rel=0.01)
    dyn.set_tip_mass_kg(400.0)
    assert mean_lift_force(3.0) == pytest.approx(force0, rel=0.01)
    with pytest.raises(ValidationError, match="tip mass"):
        dyn.set_tip_mass_kg(-1.0)
