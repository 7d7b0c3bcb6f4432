"""Scenario files of freqmap simulate: the shipped one parses; every bad input is one ValidationError naming
the field, the value and what is allowed; controller names; command profiles."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest

from freqmap.errors import ValidationError
from freqmap.paths import MAPS_DIR, REFERENCE_DIR
from freqmap.simulate import load_scenario, parse_controller, parse_scenario
from freqmap.simulate.scenario import ESTIMATOR_MAX_SAMPLE_TIME_S

SHIPPED = "pipelines/scenarios/step_stop.toml"

BASE = {
    "crane": "tj71f72-calibrated", "duration_s": 3.0, "sample_time_s": 0.01,
    "controllers": ["raw", "ramp0.4", "af25+sa1"],
    "pose": {"lift_stroke_m": 0.25, "jib_stroke_m": 0.4, "tip_mass_kg": 425.0},
    "command": {"profile": "step", "level_v": 8.0, "start_s": 0.2, "hold_s": 1.0},
    "map": {"eigendata": str(REFERENCE_DIR / "thesis_appendix_a.csv")},
}


def _doc(**changes):
    d = copy.deepcopy(BASE)
    for path, v in changes.items():
        keys = path.split("__")
        node = d
        for k in keys[:-1]:
            node = node.setdefault(k, {})
        if v is None:
            node.pop(keys[-1], None)
        else:
            node[keys[-1]] = v
    return d


def test_the_shipped_scenario_parses(repo_dir):
    scn = load_scenario(repo_dir / SHIPPED)
    assert scn.name == "step_stop" and scn.crane_name == "tj71f72-calibrated"
    assert scn.sample_time_s == 0.01 and scn.map_source.kind == "eigendata"
    assert [c.name for c in scn.controllers][:3] == ["raw", "ramp0.4", "ramp0.8"] and len(scn.controllers) == 12


@pytest.mark.parametrize("changes, match", [
    ({"colour": 1}, r"field 'colour': unknown key"),
    ({"pose__payload_kg": 1.0}, r"field 'pose.payload_kg': unknown key"),
    ({"pose__lift_stroke_m": 0.9}, r"pose.lift_stroke_m' = 0.9 m is outside the allowed range \[0.185, 0.61\] m"),
    ({"pose__tip_mass_kg": -5.0}, r"pose.tip_mass_kg' = -5.0 kg is outside the allowed range \[0, 800\] kg"),
    ({"pose__jib_stroke_m": None}, r"pose.jib_stroke_m': missing"),
    ({"duration_s": 1e4}, r"duration_s' = 10000.0 s is outside the allowed range \[0.1, 600\] s"),
    ({"duration_s": 1.0}, r"still on at the end of the run"),
    ({"sample_time_s": 0.005}, r"whole number of integration steps"),
    ({"sample_time_s": 0.05}, r"payload estimator .* at most"),
    ({"sample_time_s": 0.5}, r"sample_time_s' = 0.5 s is outside the allowed range \[0.001, 0.05\] s"),
    ({"command__level_v": 12.0}, r"command.level_v' = 12.0 V is outside the allowed range \[-10, 10\] V"),
    ({"command__profile": "sine"}, r"command.profile' = 'sine': expected one of"),
    ({"command__time_s": [0.0]}, r"command.time_s': unknown key for profile 'step'"),
    ({"command__level_v": 0.0}, r"the command is zero for the whole run"),
    ({"controllers": ["raw", "pid"]}, r"field 'controllers\[1\]' = 'pid': expected raw, ramp<seconds>"),
    ({"controllers": ["af60"]}, r"tuning \[%\] 60 is outside the allowed range \[5, 49\]"),
    ({"controllers": ["raw", "raw"]}, r"listed twice"),
    ({"map": {}}, r"need a coefficient file; add a \[map\] table"),
    ({"map__coefficient_file": "nope.json"}, r"give one of"),
    ({"map": {"coefficient_file": "nope.json"}}, r"map.coefficient_file' = 'nope.json': file .* does not exist"),
    ({"crane": "no-such-crane"}, r"unknown crane"),
    ({"pipeline": "x.toml"}, r"exactly one of crane"),
    ({"integration__step_s": 0.5}, r"integration.step_s' = 0.5 s is outside the allowed range"),
    ({"controller__zeta": 5.0}, r"controller.zeta' = 5.0 is outside the allowed range \[0.3, 2\]"),
    ({"controller__estimate_mass": "yes"}, r"estimate_mass' = 'yes': expected true or false"),
    ({"name": "../x"}, r"field 'name' = '../x'"),
    ({"duration_s": 600.0, "controllers": ["raw", "ramp0.4", "ramp0.8", "af20", "af25", "af30"]},
     r"6 controllers x 600 s = 3600 s of simulated time is over the limit of 3000 s"),
])
def test_bad_scenarios_name_field_value_and_range(changes, match):
    with pytest.raises(ValidationError, match=match):
        parse_scenario(_doc(**changes), origin="s.toml")


def test_a_map_of_another_crane_is_refused():
    from freqmap.simulate import resolve_map

    scn = parse_scenario(_doc(map={"coefficient_file": str(MAPS_DIR / "patu655-appendix-a.json")}), origin="s.toml")
    with pytest.raises(ValidationError, match="coefficient file is for crane 'patu655'.*tj71f72-calibrated"):
        resolve_map(scn, scn.crane())


def test_estimator_sample_time_limit_is_the_differentiators():
    """The limit is the Controller's default estimator's (motion, 2 Hz: 2 pi 2 Hz h <= 0.5, 39.8 ms), not the
    thesis's 15.9 ms: 20 ms (a whole number of 2 ms steps) runs with the estimate, 50 ms is refused."""
    assert ESTIMATOR_MAX_SAMPLE_TIME_S == pytest.approx(0.5 / (2 * math.pi * 2.0), rel=1e-12)
    assert parse_scenario(_doc(sample_time_s=0.02), origin="s.toml").sample_time_s == 0.02
    with pytest.raises(ValidationError, match=r"runs at most at 0\.03979 s"):
        parse_scenario(_doc(sample_time_s=0.05), origin="s.toml")
    # without the estimator (the true tip mass given), 50 ms is allowed
    scn = parse_scenario(_doc(sample_time_s=0.05, controller={"estimate_mass": False}), origin="s.toml")
    assert scn.sample_time_s == 0.05


def test_step_and_piecewise_profiles_sample_as_written():
    step = parse_scenario(_doc(), origin="s.toml").command
    lift, jib = step.sample(np.array([0.0, 0.19, 0.2, 1.19, 1.2, 2.0]))
    assert lift.tolist() == [0.0, 0.0, 8.0, 8.0, 0.0, 0.0] and not jib.any()
    pw = parse_scenario(_doc(command={"profile": "piecewise", "time_s": [0.0, 0.5, 1.0, 1.5],
                                      "jib_v": [0.0, 4.0, 4.0, 0.0]}), origin="s.toml").command
    lift, jib = pw.sample(np.array([0.25, 0.75, 1.25, 2.0]))
    assert jib.tolist() == [2.0, 4.0, 2.0, 0.0] and not lift.any()
    with pytest.raises(ValidationError, match="non-decreasing"):
        parse_scenario(_doc(command={"profile": "piecewise", "time_s": [0.0, 1.0, 0.5], "lift_v": [0, 1, 0]}),
                       origin="s.toml")


def test_log_profile_reads_the_filter_format(repo_dir, tmp_path):
    log = repo_dir / "data" / "examples" / "tj71f72_step_log.csv"
    scn = parse_scenario(_doc(command={"profile": "log", "path": str(log)}, duration_s=None), origin="s.toml")
    assert scn.command.kind == "log" and scn.duration_s == pytest.approx(scn.command.time_s[-1] + 4.0)
    bad = tmp_path / "bad.csv"
    bad.write_text("time_s,joystick_lift_v\n0.0,0.0\n0.01,55.0\n0.02,0.0\n")
    with pytest.raises(ValidationError, match=r"joystick_lift_v = 55.0 V in row 3 is outside"):
        parse_scenario(_doc(command={"profile": "log", "path": str(bad)}), origin="s.toml")


def test_controller_names():
    assert parse_controller("af25+sa1").label == "adaptive 25 % + damping 1"
    assert (parse_controller("ramp0.8").kind, parse_controller("ramp0.8").value) == ("ramp", 0.8)
    assert parse_controller("raw").kind == "raw"
    with pytest.raises(ValidationError, match="ramp time"):
        parse_controller("ramp9")
