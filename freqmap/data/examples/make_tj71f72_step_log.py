"""Generate ``tj71f72_step_log.csv``: a synthetic controller log of a TJ71F72 lift step (made by freqmap).

Origin: synthetic, not measured. The drive is stated here and reproduced exactly by running this script
(``python data/examples/make_tj71f72_step_log.py``); ``tests/cli/test_filter_example.py`` checks that the
shipped CSV equals a fresh run and that the README's ``freqmap filter`` command works on it.

Drive (sample time 2 ms, 6 s, 3000 rows), TJ71F72 with the 225 kg gripper and rotator of section 4.3:

- joystick_lift_v: 0 V, a step to 6 V at 0.5 s, back to 0 V at 2.5 s (the operator's step, section 4.5.1);
  joystick_jib_v: 0 V throughout.
- lift stroke: from 0.30 m at 0.02 m/s per volt of the joystick through two cascaded 0.1 s first-order
  lags (valve and flow build-up: a smooth acceleration; 0.12 m/s at 6 V); jib stroke 0.323 m, extension 0 m.
- lift-cylinder force: the rigid-body Newton-Euler moment about J1 of the booms and the tip mass
  (freqmap.runtime.ScalarGeometry.moment_terms_about_j1, eq. 3.44-3.54 for the planar crane) over the
  lift-cylinder moment arm, plus the boom's vibration after each stop: a 2.0 Hz oscillation of 12 kN
  initial amplitude decaying with 5 % damping ratio, started at 2.65 s (the deceleration after the release),
  plus the lift cylinder's friction of the variant's ``[friction]`` section, c v + F_C tanh(v / v_s) (the oil
  pressure that does not reach the boom; 50 kN s/m and no Coulomb friction in tj71f72.toml).
- pressures: rod side 1.0 MPa, piston side (F + A2 p_b) / A1 with the variant's areas.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from freqmap.runtime import ScalarGeometry
from freqmap.variants import load_crane

__all__ = ["make_log"]

HERE = Path(__file__).resolve().parent
H_S = 0.002
N = 3000


def make_log():
    """The log as a dict of numpy arrays (columns of the controller log format)."""
    crane = load_crane("tj71f72")
    geom = ScalarGeometry.from_crane(crane)
    cyl = crane.lift_cylinder
    t = np.arange(N) * H_S
    js = np.where((t >= 0.5) & (t < 2.5), 6.0, 0.0)
    q, v = np.zeros(N), np.zeros(N)
    for k in range(1, N):  # two first-order lags of 0.1 s (explicit Euler, 2 ms steps)
        q[k] = q[k - 1] + H_S / 0.1 * (0.02 * js[k] - q[k - 1])
        v[k] = v[k - 1] + H_S / 0.1 * (q[k] - v[k - 1])
    x = 0.30 + np.concatenate(([0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * H_S)))
    a = np.gradient(v, H_S)
    y, s, m_tip = 0.323, 0.0, 225.0
    force = np.empty(N)
    for k in range(N):
        booms, lever = geom.moment_terms_about_j1(x[k], y, s, v[k], 0.0, 0.0, a[k], 0.0, 0.0)
        force[k] = (booms + m_tip * lever) / geom.lift_moment_arm_m(x[k])
    fr = crane.friction
    force += fr.lift_viscous_n_s_m * v + fr.lift_coulomb_n * np.tanh(v / fr.lift_velocity_scale_m_s)
    tau = np.clip(t - 2.65, 0.0, None)
    zeta, w = 0.05, 2.0 * math.pi * 2.0
    force += np.where(t >= 2.65, 12e3 * np.exp(-zeta * w * tau) * np.sin(w * math.sqrt(1 - zeta**2) * tau), 0.0)
    p_b = np.full(N, 1.0e6)
    p_a = (force + cyl.rod_side_area_m2 * p_b) / cyl.piston_area_m2
    return {"time_s": t, "joystick_lift_v": js, "joystick_jib_v": np.zeros(N), "lift_stroke_m": x,
            "jib_stroke_m": np.full(N, y), "extension_m": np.full(N, s), "lift_pressure_a_pa": p_a,
            "lift_pressure_b_pa": p_b}


def log_csv() -> str:
    """The log as CSV text (9 significant digits)."""
    cols = make_log()
    lines = [",".join(cols)]
    lines += [",".join(f"{v:.9g}" for v in row) for row in zip(*cols.values(), strict=True)]
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    (HERE / "tj71f72_step_log.csv").write_text(log_csv())
    print(f"wrote {HERE / 'tj71f72_step_log.csv'}")
