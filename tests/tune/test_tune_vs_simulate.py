"""`freqmap tune`'s analytic residuals against `freqmap simulate` (the crane in time, controllers in the loop).

Three TJ71F72 poses (tj71f72-calibrated, the map fitted from thesis Appendix A as the shipped scenarios do):
the lift joystick at 3 V for 1.5 s, then released, through ``raw``, ``zvd`` and ``af25`` at a 10 ms
controller sample time, the true tip mass given to the controller (``estimate_mass = false``: this is a
test of the filters, not of the payload estimator). The residual is the metric of :func:`freqmap.tune.residual`:
the amplitude of the free ringing after the stop relative to the unfiltered stop's. Here it is measured on
the lift-cylinder piston pressure by a damped-sinusoid fit (:func:`freqmap.tune.identify.fit_ringing`), after
the filter has settled, referred to one common instant (3.5 s) by the fitted decay. The analytic figure is
``residual(candidate, f_design, f_true, zeta_true, DEFAULT_SHAPER_ZETA)`` with f_design the map's f1 the
controller ran on at the stop (``f1_map_hz``, so the map error is in both) and f_true, zeta_true the ringing
measured after the raw stop.

Tolerance: 4.5 percentage points (as tests/tune/test_tune_vs_dynamics.py). Measured (simulated / analytic, %):

=======================  ======================  ======================  ==============  ==============
pose (X, Y, m)           ringing f, zeta         map f1, stop (zvd run)  zvd             af25 (lp25)
=======================  ======================  ======================  ==============  ==============
0.33, 0.417, 400 kg      1.5466 Hz, 0.0157       1.6054 Hz (+3.8 %)      1.43 / 0.35     4.73 / 6.42
0.185, 0.134, 0 kg       2.3403 Hz, 0.0214       2.2709 Hz (-3.0 %)      1.23 / 0.26     3.99 / 5.47
0.61, 0.73, 800 kg (-3 V) 1.5838 Hz, 0.0172      1.4266 Hz (-9.9 %)      4.28 / 3.15     3.32 / 4.80
=======================  ======================  ======================  ==============  ==============

Largest difference 1.7 points (af25, first pose; the third pose lowers from the top of the stroke since the end stops of
issue 26; lifting there ran into the end stop); the low-pass within 2.5. Why not closer: the analytic
score treats the crane as the linear lowest mode driven by the command, but the valve is nonlinear (orifice
flow ~ u sqrt(dp), dp carrying the ringing load pressure; a 6 Hz spool), so a shaped *command* becomes a
slightly unshaped *flow*: a command the analysis cancels to 0.3-0.4 % still leaves 1-5 % ringing, and the
low-pass that leaves 5.5-6.5 % analytically comes out 1.5-2.5 points lower. Both filters must also cut the
raw ringing by more than 10x in the simulation, as the analysis says (a filter that does nothing fails).
"""

from __future__ import annotations

import math

import pytest

pytest.importorskip("exudyn")

from freqmap.paths import REFERENCE_DIR  # noqa: E402
from freqmap.runtime.shapers import DEFAULT_SHAPER_ZETA  # noqa: E402
from freqmap.simulate import parse_scenario, resolve_map, simulate_controller  # noqa: E402
from freqmap.tune import candidate, residual  # noqa: E402
from freqmap.tune.identify import fit_ringing  # noqa: E402

H_S = 0.01
START_S, HOLD_S, DURATION_S, T_REF_S = 0.2, 1.5, 6.5, 3.5
STOP_S = START_S + HOLD_S
POSES = [(0.33, 0.417, 400.0), (0.185, 0.134, 0.0), (0.61, 0.73, 800.0)]


def _level(lift_stroke_m: float) -> float:
    """Lift joystick [V]: 3 V up, but -3 V (down) within 0.1 m of the 0.65 m stroke, where a lift would end
    at the end stop (issue 26) instead of ringing freely."""
    return -3.0 if lift_stroke_m + 0.1 > 0.65 else 3.0
CANDIDATES = (("zvd", "zvd"), ("af25", "lp25"))  # simulate controller name, tune candidate name
TOLERANCE = 0.045


def _scenario(x, y, m, controllers):
    return parse_scenario({
        "crane": "tj71f72-calibrated", "duration_s": DURATION_S, "sample_time_s": H_S, "controllers": controllers,
        "pose": {"lift_stroke_m": x, "jib_stroke_m": y, "tip_mass_kg": m},
        "command": {"profile": "step", "channel": "lift", "level_v": _level(x), "start_s": START_S, "hold_s": HOLD_S},
        "map": {"eigendata": str(REFERENCE_DIR / "thesis_appendix_a.csv")},
        "controller": {"estimate_mass": False}}, default_name="tune-vs-simulate")


def _ringing_at_ref(cols, start_s):
    t = cols["time_s"]
    sl = (t > start_s) & (t < DURATION_S - 0.3)
    fit = fit_ringing(t[sl], cols["lift_pressure_a_pa"][sl])
    assert fit is not None and fit.r2 > 0.5
    return fit, fit.amplitude * math.exp(-fit.zeta * 2.0 * math.pi * fit.f_hz * (T_REF_S - t[sl][0]))


@pytest.mark.slow
@pytest.mark.parametrize("pose", POSES, ids=lambda p: f"X{p[0]}-Y{p[1]}-m{p[2]:g}")
def test_analytic_residual_agrees_with_freqmap_simulate(pose):
    scn = _scenario(*pose, ["raw", *(s for s, _c in CANDIDATES)])
    coeffs, _info = resolve_map(scn, scn.crane())
    runs = {spec.name: simulate_controller(scn, spec, coeffs) for spec in scn.controllers}
    f_raw, a_raw = _ringing_at_ref(runs["raw"], STOP_S + 0.5)
    k_stop = int(round(STOP_S / H_S))
    print(f"\npose {pose}: ringing {f_raw.f_hz:.4f} Hz, zeta {f_raw.zeta:.4f}")
    rows = []
    for sim_name, cand_name in CANDIDATES:
        cols = runs[sim_name]
        f_design = float(cols["f1_map_hz"][k_stop])
        c = candidate(cand_name)
        settle = STOP_S + (2.0 / f_raw.f_hz if c.family == "lowpass" else 1.05 / f_design) + 0.05
        _fit, a = _ringing_at_ref(cols, max(settle, STOP_S + 0.5))
        sim = a / a_raw
        ana = residual(c, f_design, f_raw.f_hz, f_raw.zeta, DEFAULT_SHAPER_ZETA)
        print(f"  {sim_name:5s} map f1 {f_design:.4f} Hz: simulated {100 * sim:5.2f} %, analytic {100 * ana:5.2f} %")
        rows.append((sim_name, f_design, sim, ana))
    for sim_name, _fd, sim, ana in rows:
        assert abs(sim - ana) < TOLERANCE, (sim_name, sim, ana)
        assert sim < 0.1 and ana < 0.1, (sim_name, sim, ana)
