"""Generate ``tj71f72_step_log.csv``: a synthetic controller log of a TJ71F72 lift step (made by freqmap).

Origin: synthetic, not measured: the time-domain crane (:class:`freqmap.model.DynamicCrane`: the flexible
multibody build the maps are linearised from, with hydraulic cylinders, chamber pressures and proportional
valves) driven by an operator's step, sampled like a controller log, with sensor noise. So the boom rings
after the stop at the crane's own lowest natural frequency at that pose, and ``freqmap identify`` can be
checked against ``freqmap linearize`` there (``tests/tune/test_identify_example.py``: within 2 %).
Reproduced exactly by running this script (``python data/examples/make_tj71f72_step_log.py``; the noise is
seeded); ``tests/cli/test_filter_example.py`` checks that the shipped CSV equals a fresh run (marked slow:
about a minute).

Drive (sample time 2 ms = the integration step, 6 s, 3000 rows), variant ``tj71f72-calibrated`` (TJ71F72
calibrated to the thesis's Appendix A, so the map fitted to Appendix A describes this crane), tip mass 225 kg
(the gripper and rotator of section 4.3), start pose lift stroke 0.30 m, jib stroke 0.323 m, extension 0 m, from
static equilibrium:

- joystick_lift_v: 0 V, a step to 3 V at 0.5 s, back to 0 V at 2.5 s (the operator's step, section 4.5.1),
  sent to the lift valve unfiltered; joystick_jib_v: 0 V throughout (the jib valve closed);
- logged: ``time_s``, both joysticks, the lift and jib strokes, the extension (0), both lift-cylinder
  chamber pressures, as the model has them at each sample;
- sensor noise (numpy ``default_rng(28)``, Gaussian, white): strokes 0.1 mm, pressures 20 kPa (1 sigma).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["CRANE", "H_S", "N", "POSE", "make_log"]

HERE = Path(__file__).resolve().parent
H_S = 0.002
N = 3000
CRANE = "tj71f72-calibrated"
#: start pose: lift stroke [m], jib stroke [m], extension [m], tip mass [kg]
POSE = (0.30, 0.323, 0.0, 225.0)
STEP_V, STEP_ON_S, STEP_OFF_S = 3.0, 0.5, 2.5
NOISE_STROKE_M, NOISE_PRESSURE_PA, SEED = 1e-4, 2e4, 28


def make_log():
    """The log as a dict of numpy arrays (columns of the controller log format)."""
    from freqmap.model import DynamicCrane, OperatingPoint, TimeIntegration
    from freqmap.variants import load_crane

    crane = load_crane(CRANE)
    sim = DynamicCrane(crane, OperatingPoint(*POSE), integration=TimeIntegration(step_s=H_S))
    t = np.arange(N) * H_S
    js = np.where((t >= STEP_ON_S) & (t < STEP_OFF_S), STEP_V, 0.0)
    x, y, pa, pb = (np.empty(N) for _ in range(4))
    for k in range(N):
        if k:
            sim.advance(H_S)
        x[k], y[k] = sim.stroke_m("lift_cylinder"), sim.stroke_m("jib_cylinder")
        pa[k], pb[k] = sim.pressures_pa()[:2]
        sim.set_valve_commands_v(js[k], 0.0)
    rng = np.random.default_rng(SEED)
    x += rng.normal(0.0, NOISE_STROKE_M, N)
    y += rng.normal(0.0, NOISE_STROKE_M, N)
    pa += rng.normal(0.0, NOISE_PRESSURE_PA, N)
    pb += rng.normal(0.0, NOISE_PRESSURE_PA, N)
    return {"time_s": t, "joystick_lift_v": js, "joystick_jib_v": np.zeros(N), "lift_stroke_m": x,
            "jib_stroke_m": y, "extension_m": np.full(N, POSE[2]), "lift_pressure_a_pa": pa,
            "lift_pressure_b_pa": pb}


def log_csv() -> str:
    """The log as CSV text (9 significant digits)."""
    cols = make_log()
    lines = [",".join(cols)]
    lines += [",".join(f"{v:.9g}" for v in row) for row in zip(*cols.values(), strict=True)]
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    (HERE / "tj71f72_step_log.csv").write_text(log_csv())
    print(f"wrote {HERE / 'tj71f72_step_log.csv'}")
