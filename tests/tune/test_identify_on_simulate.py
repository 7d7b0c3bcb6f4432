"""`freqmap identify` on `freqmap simulate` output, where the true f1 is known.

Three TJ71F72 poses (tj71f72-calibrated): the raw lift command at 3 V for 1.5 s, released, 4.8 s after the
stop. The simulated time series is written as a controller log in the `freqmap filter` format (time_s,
joystick_lift_v, joystick_jib_v, lift/jib strokes, extension_m, both lift pressures: the payload comes from
the estimator, as on a machine), and identify's ringing frequency after the stop is compared with the
linearised model's f1 (freqmap.model.linearize_model) at the logged stop pose (identify's mean strokes over
its window) and the true tip mass.

Tolerance: 0.5 % of f1. Measured (identify / linearised f1): 1.5467 / 1.5462 Hz (+0.03 %), 2.3402 / 2.3399 Hz
(+0.01 %), 1.5827 / 1.5843 Hz (-0.10 %, the third pose lowered from the top of the stroke: a lift would end at
the end stop); damping ratios 0.0157, 0.0215, 0.0183. Not the fit's standard error
(below 1e-4 Hz): the free ringing of the hydraulic crane is not exactly the linearised mode (the valve's flow
gain and the oil stiffness change with the ringing pressure, the pose drifts a little after the stop), which
0.5 % allows and a map error of the size identify is for (several %) would not pass.
"""

from __future__ import annotations

import pandas as pd
import pytest

pytest.importorskip("exudyn")

from freqmap.model import CraneModel, OperatingPoint, linearize_model  # noqa: E402
from freqmap.paths import REFERENCE_DIR  # noqa: E402
from freqmap.runtime import FrequencyMap  # noqa: E402
from freqmap.simulate import parse_scenario, resolve_map, simulate_controller  # noqa: E402
from freqmap.tune.identify import IdentifyOptions, identify_log  # noqa: E402

POSES = [(0.33, 0.417, 400.0), (0.185, 0.134, 0.0), (0.61, 0.73, 800.0)]


def _level(lift_stroke_m: float) -> float:
    """Lift joystick [V]: 3 V up, but -3 V (down) within 0.1 m of the 0.65 m stroke, where a lift would end
    at the end stop (issue 26) instead of ringing freely."""
    return -3.0 if lift_stroke_m + 0.1 > 0.65 else 3.0
START_S, HOLD_S, DURATION_S = 0.2, 1.5, 6.5
LOG_COLUMNS = ("time_s", "joystick_lift_v", "joystick_jib_v", "lift_stroke_m", "jib_stroke_m",
               "lift_pressure_a_pa", "lift_pressure_b_pa")
TOLERANCE = 0.005


@pytest.mark.slow
@pytest.mark.parametrize("pose", POSES, ids=lambda p: f"X{p[0]}-Y{p[1]}-m{p[2]:g}")
def test_identify_finds_the_linearised_f1_in_a_simulated_log(pose, tmp_path):
    x, y, m = pose
    scn = parse_scenario({
        "crane": "tj71f72-calibrated", "duration_s": DURATION_S, "sample_time_s": 0.01, "controllers": ["raw"],
        "pose": {"lift_stroke_m": x, "jib_stroke_m": y, "tip_mass_kg": m},
        "command": {"profile": "step", "channel": "lift", "level_v": _level(x), "start_s": START_S, "hold_s": HOLD_S},
        "map": {"eigendata": str(REFERENCE_DIR / "thesis_appendix_a.csv")}}, default_name="identify-on-simulate")
    crane = scn.crane()
    coeffs, _info = resolve_map(scn, crane)
    cols = simulate_controller(scn, scn.controllers[0], coeffs)
    log = tmp_path / "log.csv"
    df = pd.DataFrame({c: cols[c] for c in LOG_COLUMNS})
    df.insert(5, "extension_m", 0.0)
    df.to_csv(log, index=False)
    res = identify_log(FrequencyMap.from_dict(coeffs), crane, log, IdentifyOptions())
    assert res["summary"]["stops"] == 1 and res["summary"]["used"] == 1, res
    stop = res["stops"][0]
    assert abs(stop["stop_time_s"] - (START_S + HOLD_S)) <= 0.011
    f1 = float(linearize_model(CraneModel(crane, point=OperatingPoint(stop["lift_stroke_m"], stop["jib_stroke_m"],
                                                                      0.0, m)), n_modes=1).f1_hz)
    print(f"\npose {pose}: identify {stop['f_hz']:.4f} +/- {stop['f_std_hz']:.4f} Hz, zeta {stop['zeta']:.4f}; "
          f"linearised f1 {f1:.4f} Hz ({100 * (stop['f_hz'] / f1 - 1):+.2f} %); map {stop['f_map_hz']:.4f} Hz "
          f"at the estimated {stop['tip_mass_kg']:.0f} kg")
    assert abs(stop["f_hz"] - f1) < TOLERANCE * f1
    assert 0.0 < stop["zeta"] < 0.1
