"""Cavitation floor, relief valve, end stops (freqmap.model.dynamic.hydraulics, issue 26).

Pure functions against their defining equations (oil mass balance, the implicit relief step); the crane in
time against the issue's targets: the raw step never below -0.1 MPa gauge, a lift step at the top of the
stroke stopping within 2 mm of the stroke.
"""

from __future__ import annotations

import numpy as np
import pytest

from freqmap.model import DynamicCrane, OperatingPoint
from freqmap.model.dynamic.hydraulics import DEFAULTS, cylinder_limits, end_stop, relief_step, volume_step
from freqmap.variants import load_crane

BETA, V, PV = 1.0e9, 2.0e-3, -0.095e6


def test_volume_step_conserves_the_oil_through_a_cavitation():
    """Expand a chamber far past the floor and compress it back by the same volume: the pressure is the
    start pressure again (oil mass conserved), and the pressure never went below the vapour pressure."""
    p, void = 1.0e6, 0.0
    dvs = np.r_[np.full(50, 2e-5), np.full(50, -2e-5)]
    ps = []
    for dv in dvs:
        p, void = volume_step(p, void, dv, V, BETA, PV)
        ps.append(p)
    assert min(ps) == PV
    assert p == pytest.approx(1.0e6, rel=1e-9) and void == 0.0
    # the void holds exactly the volume that the oil could not fill: 1e-3 m^3 of growth minus what the
    # pressure drop from 1 MPa to the floor took up
    p, void = volume_step(1.0e6, 0.0, 1e-3, V, BETA, PV)
    assert void == pytest.approx(1e-3 - (1.0e6 - PV) * V / BETA, rel=1e-12)


def test_relief_step_solves_its_implicit_equation():
    h, q_n, p_r, dp_o = 2e-3, 1e-3, 25.2e6, 2e6
    p0 = 30e6
    p1, dv = relief_step(p0, V, BETA, h, p_r, dp_o, q_n)
    assert p_r < p1 < p0
    # implicit Euler: p1 = p0 - beta/V h Q(p1), Q(p) = Q_N (p - p_r) / dp_o
    assert p1 == pytest.approx(p0 - BETA / V * h * q_n * (p1 - p_r) / dp_o, rel=1e-12)
    assert dv == pytest.approx(h * q_n * (p1 - p_r) / dp_o, rel=1e-9)
    assert relief_step(20e6, V, BETA, h, p_r, dp_o, q_n) == (20e6, 0.0)


def test_end_stop_pushes_back_and_never_pulls():
    c = load_crane("tj71f72")
    lim = cylinder_limits(c.lift_cylinder, c.hydraulics)
    s_max = c.lift_cylinder.stroke_max_m
    top = end_stop(s_max + 1e-3, 0.05, s_max, lim)
    assert top.contact == 1 and top.tension_n == pytest.approx(lim.end_stop_stiffness_n_m * 1e-3)
    bottom = end_stop(-1e-3, -0.05, s_max, lim)
    assert bottom.contact == -1 and bottom.tension_n == pytest.approx(-lim.end_stop_stiffness_n_m * 1e-3)
    leaving = end_stop(s_max + 1e-6, -1.0, s_max, lim)  # damping would pull: dropped
    assert leaving.damping_n_s_m == 0.0
    assert end_stop(0.3, 0.1, s_max, lim).contact == 0
    cushioned = end_stop(s_max - 0.01, 0.1, s_max, lim.__class__(**{**vars(lim), "cushion_length_m": 0.02,
                                                                      "cushion_damping_n_s_m": 1e5}))
    assert cushioned.damping_n_s_m == 1e5 and cushioned.tension_n == 0.0


def test_variant_figures_and_defaults():
    c = load_crane("tj71f72-calibrated")
    lim = cylinder_limits(c.lift_cylinder, c.hydraulics)
    assert lim.relief_pressure_pa == pytest.approx(1.2 * c.hydraulics.supply_pressure_pa)
    assert lim.vapour_pressure_pa >= -0.1e6
    assert c.figure("hydraulics.vapour_pressure_pa").source.startswith("assumption")
    assert DEFAULTS["vapour_pressure_pa"] == lim.vapour_pressure_pa


def _run(crane, point, commands, n):
    dyn = DynamicCrane(crane, point)
    rows = []
    for k in range(n):
        dyn.set_valve_commands_v(*commands(k))
        dyn.advance(0.01)
        rows.append(dyn.sample())
    return np.array(rows)


def test_raw_step_never_pulls_a_chamber_below_minus_0_1_mpa():
    """The step_stop scenario's raw command (8 V lift for 2 s from X = 0.25 m, Y = 0.40 m, 425 kg), 4.5 s
    after it: every chamber stays at or above -0.1 MPa gauge (before the floor: -0.55 and -3.9 MPa)."""
    crane = load_crane("tj71f72-calibrated")
    rows = _run(crane, OperatingPoint(0.25, 0.40, 0.0, 425.0), lambda k: (8.0 if 50 <= k < 250 else 0.0, 0.0), 700)
    p = rows[:, 3:7]
    assert p.min() >= -0.1e6, p.min(axis=0)
    assert abs(rows[-1, 2] - 0.40) < 0.005  # the jib holds its stroke (no run-away through a cavitated chamber)


def test_lift_step_at_the_top_of_the_stroke_stops_at_the_end_stop():
    """Full lift command from 0.58 m on a 0.65 m stroke: the stroke ends within 2 mm of stroke_max_m, the
    run ends normally, and the lift chamber pressure stays below the relief setting."""
    crane = load_crane("tj71f72-calibrated")
    rows = _run(crane, OperatingPoint(0.58, 0.40, 0.0, 425.0), lambda k: (10.0 if 50 <= k < 300 else 0.0, 0.0), 450)
    s_max = crane.lift_cylinder.stroke_max_m
    assert rows[:, 1].max() <= s_max + 2e-3
    assert abs(rows[-1, 1] - s_max) <= 2e-3
    assert rows[:, 3].max() <= crane.hydraulics.relief_pressure_pa + crane.hydraulics.relief_override_pa
