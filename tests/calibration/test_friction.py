"""Lift-cylinder friction from a log (freqmap.calibration.friction): a synthetic rigid crane with known friction, and
the time-domain crane, whose only friction is its cylinder damping (damping.cylinder_damping_n_s_m)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from freqmap.bench import payload as bp
from freqmap.calibration.friction import identify_lift_friction
from freqmap.errors import ValidationError
from freqmap.runtime import ScalarGeometry
from freqmap.variants import load_crane

H = 0.01


def _rigid_log(crane, c_n_s_m, fc_n, mass_kg=400.0, vs=0.002):
    """A rigid crane swinging its lift cylinder (analytic rates), pressures from the moment balance + friction."""
    g = ScalarGeometry.from_crane(crane)
    t = np.arange(0.0, 6.0, H)
    w = 2 * math.pi * 0.4
    x = 0.40 + 0.04 * np.sin(w * t)
    xd, xdd = 0.04 * w * np.cos(w * t), -0.04 * w * w * np.sin(w * t)
    y = np.full_like(t, 0.30)
    pa = np.empty_like(t)
    cyl = crane.lift_cylinder
    for k in range(len(t)):
        booms, lever = g.moment_terms_about_j1(x[k], 0.30, 0.0, xd[k], 0.0, 0.0, xdd[k], 0.0, 0.0)
        f = (booms + mass_kg * lever) / g.lift_moment_arm_m(x[k]) + c_n_s_m * xd[k] + fc_n * math.tanh(xd[k] / vs)
        pa[k] = (f + cyl.rod_side_area_m2 * 1e6) / cyl.piston_area_m2
    return {"lift_stroke_m": x, "jib_stroke_m": y, "lift_pressure_a_pa": pa,
            "lift_pressure_b_pa": np.full_like(t, 1e6), "tip_mass_kg": np.full_like(t, mass_kg)}


def test_recovers_known_viscous_and_coulomb_friction():
    crane = load_crane("tj71f72")
    r = identify_lift_friction(crane, _rigid_log(crane, 1.2e5, 2500.0), H)
    assert r["lift_viscous_n_s_m"] == pytest.approx(1.2e5, rel=0.03)
    assert r["lift_coulomb_n"] == pytest.approx(2500.0, rel=0.03)
    assert r["n_samples"] > 400


def test_time_domain_crane_friction_is_its_cylinder_damping():
    """DynamicCrane puts damping.cylinder_damping_n_s_m (5e4 N s/m) between the lift pressure force and the boom
    and no Coulomb friction: a lift sweep of the empty grapple gives both back, within two standard errors."""
    crane = load_crane("tj71f72-calibrated")
    case = bp.Case(0.61, 0.73, 0.0, 225.0, "lift_sweep", -1.0, -1.0, bp.ONSET_S + 3.5)
    sig = bp.simulate_case(crane, case)
    log = bp.add_sensor_errors(sig, seed=1) | {"tip_mass_kg": sig["true_mass_kg"]}
    r = identify_lift_friction(crane, log, H)
    c_true = crane.damping.cylinder_damping_n_s_m
    assert abs(r["lift_viscous_n_s_m"] - c_true) < max(2 * r["lift_viscous_n_s_m_std"], 0.1 * c_true)
    assert abs(r["lift_viscous_n_s_m"] - c_true) < 0.35 * c_true, r
    assert abs(r["lift_coulomb_n"]) < 2 * r["lift_coulomb_n_std"] + 200.0, r


def test_refuses_a_log_without_motion_or_mass():
    crane = load_crane("tj71f72")
    log = _rigid_log(crane, 1e5, 0.0)
    still = {k: (np.full_like(v, v[0]) if k == "lift_stroke_m" else v) for k, v in log.items()}
    with pytest.raises(ValidationError, match="extending and retracting"):
        identify_lift_friction(crane, still, H)
    with pytest.raises(ValidationError, match="tip mass must be known"):
        identify_lift_friction(crane, {k: v for k, v in log.items() if k != "tip_mass_kg"}, H)


def test_default_filters_are_the_motion_estimators():
    """The friction is fitted through the filters the motion estimator uses it with (2 Hz, not round one's 3 Hz)."""
    import inspect

    from freqmap.runtime.payload_motion import DERIVATIVE_CUTOFF_HZ, MotionPayloadEstimator

    fit_default = inspect.signature(identify_lift_friction).parameters["derivative_cutoff_hz"].default
    est_default = inspect.signature(MotionPayloadEstimator).parameters["derivative_cutoff_hz"].default
    assert fit_default == est_default == DERIVATIVE_CUTOFF_HZ["motion"] == 2.0


def test_identify_friction_command_recovers_a_known_friction_from_a_log(tmp_path, capsys):
    """Issue 25: the [friction] figures from a log through the command line (`freqmap identify-friction`): the rigid
    crane above written as a controller-log CSV gives both figures back within 3 %; the printed TOML lines read as
    the variant's [friction] entries; the same log taken as bar is refused in one line."""
    import json
    import tomllib

    from freqmap.cli import invoke as run

    log = _rigid_log(load_crane("tj71f72"), 1.2e5, 2500.0)
    n = len(log["lift_stroke_m"])
    cols = {"time_s": np.arange(n) * H, "joystick_lift_v": np.zeros(n), "joystick_jib_v": np.zeros(n), **log}
    path = tmp_path / "friction_log.csv"
    path.write_text(",".join(cols) + "\n" + "\n".join(",".join(repr(float(cols[c][k])) for c in cols)
                                                       for k in range(n)) + "\n")
    rc, out, err = run("identify-friction", path, "--crane", "tj71f72", "--json")
    assert rc == 0, err
    r = json.loads(out)
    assert r["lift_viscous_n_s_m"] == pytest.approx(1.2e5, rel=0.03)
    assert r["lift_coulomb_n"] == pytest.approx(2500.0, rel=0.03)
    entries = tomllib.loads(r["toml"])
    assert entries["lift_viscous_n_s_m"]["value"] == pytest.approx(r["lift_viscous_n_s_m"], rel=1e-5)
    assert "identified from friction_log.csv" in entries["lift_coulomb_n"]["source"]
    rc, _out, err = run("identify-friction", path, "--crane", "tj71f72", "--pressure-unit", "bar")
    assert rc == 2 and len(err.strip().splitlines()) == 1, err
