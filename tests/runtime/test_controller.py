"""Controller: the filter frequency follows the map at the estimated mass; damping only in its band."""

import math

import numpy as np
import pytest

from freqmap.runtime import Controller
from freqmap.variants import load_crane


@pytest.fixture(scope="module")
def coeffs(tmp_path_factory):
    from freqmap.fit import coeffs_from_fit, save_coeffs
    from freqmap.fit import surface as F
    from freqmap.paths import REFERENCE_DIR

    res = F.fit_surface(F.read_eigendata(REFERENCE_DIR / "thesis_appendix_a.csv"), crane="tj71f72")
    p = tmp_path_factory.mktemp("c") / "tj71f72.json"
    save_coeffs(coeffs_from_fit(res, source_sha256="0" * 64), p)
    return p


def test_known_mass_sets_omega_from_the_map(coeffs):
    from freqmap.runtime import FrequencyMap

    crane = load_crane("tj71f72")
    ctl = Controller(coeffs, crane, 0.001, damping=False)
    fmap = FrequencyMap.load(coeffs)
    out = ctl.step(5.0, 0.0, 0.33, 0.323, 0.0, tip_mass_kg=400.0)
    f_ref = float(fmap.lowest_frequency_hz(0.33, 0.323, 400.0))
    assert out.f1_hz == pytest.approx(f_ref, rel=1e-12)
    assert out.omega_rad_s == pytest.approx(0.25 * 2 * math.pi * f_ref, rel=1e-12)


def test_step_command_settles_with_the_filter_time_scale(coeffs):
    crane = load_crane("tj71f72")
    h = 0.001
    ctl = Controller(coeffs, crane, h, damping=False)
    ys = [ctl.step(5.0, -3.0, 0.33, 0.323, 0.0, tip_mass_kg=200.0).lift_valve_v for _ in range(int(5 / h))]
    omega = ctl.out.omega_rad_s
    assert ys[-1] == pytest.approx(5.0, abs=1e-3)
    assert ctl.out.jib_valve_v == pytest.approx(-3.0, abs=1e-3)
    # a critically damped 2nd-order filter is at ~1-(1+wt)e^(-wt) of the step after t; check at wt = 3
    k = int(3.0 / omega / h)
    assert ys[k] / 5.0 == pytest.approx(1 - 4 * math.exp(-3), abs=0.03)
    assert max(ys) <= 5.0 * (1 + 1e-3)


def test_estimated_mass_from_static_pressures_drives_the_map(coeffs):
    """Static pressures for a known tip mass -> estimator -> the same F as with the mass given."""
    from freqmap.runtime import G_M_S2
    from freqmap.variants import kinematics as kin

    crane = load_crane("tj71f72")
    x, y, m_true = 0.33, 0.323, 500.0
    p = kin.pose(crane, x, y, 0.0)
    x1 = p.j1[0]
    moment = G_M_S2 * (crane.lift_boom.mass_kg * (p.cm1[0] - x1) + crane.jib_boom.mass_kg * (p.cm2[0] - x1)
                       + crane.extension.mass_kg * (p.cm3[0] - x1) + m_true * (p.j5[0] - x1))
    force = float(moment / kin.lift_moment_arm_m(crane, x))
    cyl = crane.lift_cylinder
    p_b = 1e5
    p_a = (force + cyl.rod_side_area_m2 * p_b) / cyl.piston_area_m2
    ctl = Controller(coeffs, crane, 0.001, damping=True)
    for _ in range(1500):
        out = ctl.step(0.0, 0.0, x, y, 0.0, p_a, p_b)
    # the start value (225 kg at a std of the full scale) keeps a share of the information that fades with the
    # forgetting: 0.011 kg after 1.5 s
    assert out.tip_mass_settled and out.tip_mass_kg == out.tip_mass_estimate_kg
    assert out.tip_mass_kg == pytest.approx(m_true, abs=0.05)
    ref = Controller(coeffs, crane, 0.001, damping=False).step(0.0, 0.0, x, y, 0.0, tip_mass_kg=m_true)
    assert out.f1_hz == pytest.approx(ref.f1_hz, rel=1e-5)
    assert abs(out.damping_v) < 1e-9  # a static force has no high-passed part


def test_damping_acts_only_inside_the_joystick_band(coeffs):
    crane = load_crane("tj71f72")
    h = 0.001
    cyl = crane.lift_cylinder
    for joystick, expect_zero in ((1.0, False), (6.0, True)):
        ctl = Controller(coeffs, crane, h, damping=True)
        dv = []
        for k in range(2000):
            p_a = 10e6 + 2e6 * math.sin(2 * math.pi * 2.0 * k * h)  # pressure vibrating at 2 Hz
            dv.append(ctl.step(joystick, 0.0, 0.33, 0.323, 0.0, p_a, 1e5, tip_mass_kg=300.0).damping_v)
        amp = np.max(np.abs(dv[1000:]))
        if expect_zero:
            assert amp == 0.0
        else:
            # U = -10 V (v_h + F_h) / 2.2e5 with F_h ~ A1 * 2 MPa (eq. 3.61 on the valve's 10 V scale)
            assert amp == pytest.approx(min(5.0, 10.0 * cyl.piston_area_m2 * 2e6 / 2.2e5), rel=0.1)


def test_out_of_box_input_is_reported_as_clamped(coeffs):
    ctl = Controller(coeffs, load_crane("tj71f72"), 0.001, damping=False)
    assert not ctl.step(1.0, 0.0, 0.33, 0.323, 0.0, tip_mass_kg=300.0).clamped
    out = ctl.step(1.0, 0.0, 0.70, 0.323, 0.0, tip_mass_kg=300.0)
    assert out.clamped and math.isfinite(out.f1_hz) and out.f1_hz > 0


def _cli(*args, cwd=None):
    import subprocess
    import sys

    return subprocess.run([sys.executable, "-c", "from freqmap.cli.main import app; app()", *args],
                          capture_output=True, text=True, timeout=180, cwd=cwd)


def _log(tmp_path, n=3000, h=0.002, **overrides):
    import pandas as pd

    t = np.arange(n) * h
    df = pd.DataFrame({"time_s": t, "joystick_lift_v": np.where(t > 1.0, 6.0, 0.0),
                       "joystick_jib_v": np.where(t > 2.0, -4.0, 0.0), "lift_stroke_m": 0.33,
                       "jib_stroke_m": 0.323, "extension_m": 0.0,
                       "tip_mass_kg": np.where(t > 3.0, 600.0, 225.0)})
    for k, v in overrides.items():
        if v is None:
            del df[k]
        else:
            df[k] = v
    p = tmp_path / "log.csv"
    df.to_csv(p, index=False)
    return p


def test_cli_filter_runs_a_log_and_plots(coeffs, tmp_path):
    import json

    import pandas as pd

    log = _log(tmp_path)
    out = tmp_path / "out.csv"
    png = tmp_path / "out.png"
    r = _cli("filter", str(coeffs), str(log), "-o", str(out), "--plot", str(png), "--json")
    assert r.returncode == 0, r.stderr
    summary = json.loads(r.stdout)
    res = pd.read_csv(out)
    assert len(res) == 3000 and summary["samples"] == 3000
    assert png.stat().st_size > 10_000
    # the filter frequency drops when the tip mass rises (pick-up at t = 3 s)
    assert res["f1_hz"].iloc[-1] < res["f1_hz"].iloc[1000]
    assert res["lift_valve_v"].iloc[-1] == pytest.approx(6.0, abs=0.05)


@pytest.mark.parametrize("override, message", [
    ({"jib_stroke_m": None}, "missing column(s) ['jib_stroke_m']"),
    ({"tip_mass_kg": None}, "needs lift_pressure_a_pa and lift_pressure_b_pa"),
    ({"time_s": np.r_[0.0, 0.002, 0.001, np.arange(3, 3000) * 0.002]}, "'time_s' is not increasing at row 4"),
    ({"lift_stroke_m": np.r_[np.nan, np.full(2999, 0.33)]}, "column 'lift_stroke_m' row 2"),
])
def test_cli_filter_rejects_bad_logs(coeffs, tmp_path, override, message):
    log = _log(tmp_path, **override)
    r = _cli("filter", str(coeffs), str(log), "-o", str(tmp_path / "o.csv"))
    assert r.returncode == 2
    assert message in r.stderr and "Traceback" not in r.stderr
