"""Analytic residuals against the time-domain crane (freqmap.model.DynamicCrane, hydraulics in the loop).

Three TJ71F72 poses: the lift joystick at 3 V for 1.5 s (-3 V at the top of the stroke, where a lift
would end at the end stop), then released, through each runtime filter at a
10 ms controller sample time. The lift-cylinder piston pressure rings after the stop; a damped-sinusoid
fit (freqmap.tune.identify) gives its amplitude, referred to one common instant (3.5 s) by the fitted
decay, and the ratio to the unfiltered stop is the simulated residual. The filters are scheduled on the
ringing frequency measured after the unfiltered stop (and 10 % above it for ZVD), so that the comparison is
of the filters, not of the map. The analytic figure is |G(p)| at the measured pole.

Tolerance: 4.5 percentage points. Measured (simulated vs analytic, %):

=======================  ============  ============  ============  ============
pose (X, Y, m)           ZVD           ZVD +10 %     EI            low-pass 25 %
=======================  ============  ============  ============  ============
0.33, 0.417, 400 kg      1.44 / 0.00   2.58 / 2.12   4.21 / 5.25   4.31 / 5.99
0.185, 0.134, 0 kg       1.13 / 0.01   4.12 / 2.16   4.32 / 5.35   4.62 / 6.01
0.61, 0.73, 800 kg (-3 V) 1.66 / 0.00  4.05 / 2.14   4.04 / 5.31   4.22 / 6.00
=======================  ============  ============  ============  ============

Within 2.0 points at every pose (with the cavitation floor and end stops of issue 26). The nonlinear valve (orifice flow
~ u sqrt(dp) with dp carrying the ringing load pressure, a 6 Hz spool) turns a shaped *command* into a
slightly unshaped *flow*: a perfectly cancelled command still leaves 1-4 % ringing, and the filters that
leave 5-6 % analytically (EI, low-pass) come out 1-4 points lower. freqmap simulate (issue 16) will run the same through its scenarios; this test uses the model directly.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("exudyn")

from freqmap.model import DynamicCrane  # noqa: E402
from freqmap.model.core.parameters import OperatingPoint  # noqa: E402
from freqmap.tune import candidate, make_filter, residual  # noqa: E402
from freqmap.tune.identify import fit_ringing  # noqa: E402
from freqmap.variants import load_crane  # noqa: E402

H_S = 0.01
T_ON_S, T_END_S, T_REF_S = 1.5, 7.0, 3.5
POSES = [(0.33, 0.417, 0.0, 400.0), (0.185, 0.134, 0.0, 0.0), (0.61, 0.73, 0.0, 800.0)]
DESIGN_ZETA = 0.017


def _run(crane, pose, cand, f_design):
    dc = DynamicCrane(crane, OperatingPoint(*pose))
    # near the top of the stroke the lift lowers: lifting would run into the end stop (issue 26)
    level = -3.0 if pose[0] + 0.1 > crane.lift_cylinder.stroke_max_m else 3.0
    step = None if cand is None else make_filter(cand, H_S, DESIGN_ZETA, 0.3)[1]
    n = int(round(T_END_S / H_S))
    p = np.empty(n)
    for k in range(n):
        j = level if k * H_S < T_ON_S else 0.0
        if step is None:
            v = j
        elif cand.family == "ramp":
            v = 10.0 * step(j / 10.0, f_design)
        else:
            v = step(j, f_design)
        dc.set_valve_commands_v(v, 0.0)
        dc.advance(H_S)
        p[k] = dc.pressures_pa()[0]
    return np.arange(1, n + 1) * H_S, p


def _amplitude_at_ref(t, p, start, w):
    sl = (t > start) & (t < T_END_S - 0.3)
    fit = fit_ringing(t[sl], p[sl])
    return fit, fit.amplitude * math.exp(-fit.zeta * w * (T_REF_S - t[sl][0]))


@pytest.mark.slow
@pytest.mark.parametrize("pose", POSES, ids=lambda p: f"X{p[0]}-Y{p[1]}-m{p[3]:g}")
def test_analytic_residual_agrees_with_the_time_domain_crane(pose):
    crane = load_crane("tj71f72-calibrated")
    t, raw = _run(crane, pose, None, 1.0)
    fr, _ = _amplitude_at_ref(t, raw, T_ON_S + 0.5, 1.0)
    w = 2 * math.pi * fr.f_hz
    a_raw = fr.amplitude * math.exp(-fr.zeta * w * (T_REF_S - t[(t > T_ON_S + 0.5)][0]))
    rows = []
    for name, err in (("zvd", 0.0), ("zvd", 0.10), ("ei", 0.0), ("lp25", 0.0)):
        c = candidate(name)
        fd = fr.f_hz * (1 + err)
        tt, pc = _run(crane, pose, c, fd)
        settle = T_ON_S + (2.0 / fr.f_hz if c.family == "lowpass" else 1.05 / fd) + 0.05
        _fit, a = _amplitude_at_ref(tt, pc, max(settle, T_ON_S + 0.5), w)
        sim = a / a_raw
        ana = residual(c, fd, fr.f_hz, fr.zeta, DESIGN_ZETA)
        rows.append((name, err, sim, ana))
    print(f"\npose {pose}: ringing {fr.f_hz:.4f} Hz, zeta {fr.zeta:.4f}")
    for name, err, sim, ana in rows:
        print(f"  {name:5s} design error {100 * err:+4.0f} %: simulated {100 * sim:6.2f} %, analytic {100 * ana:6.2f} %")
    for name, err, sim, ana in rows:
        assert abs(sim - ana) < 0.045, (name, err, sim, ana)
    assert rows[1][2] > rows[0][2]  # a 10 % map error leaves more ringing than none, as the analytic curve says
