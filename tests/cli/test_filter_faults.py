"""`freqmap filter` refusals and bad-sample modes (issue 13: items 3, 4, sample time, slow logs, crane check)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from freqmap.paths import DATA_DIR

FREQMAP = Path(sys.executable).parent / "freqmap"
LOG = DATA_DIR / "examples" / "tj71f72_step_log.csv"


def _run(*args):
    return subprocess.run([str(FREQMAP), "filter", *map(str, args)], capture_output=True, text=True)


def _one_line_error(r, *parts):
    assert r.returncode == 2, (r.stdout, r.stderr)
    assert r.stderr.startswith("error: ") and len(r.stderr.strip().splitlines()) == 1, r.stderr
    for p in parts:
        assert p in r.stderr, r.stderr


@pytest.mark.slow
def test_a_stroke_glitch_in_a_pressure_log_names_row_and_column(coeffs, tmp_path):
    df = pd.read_csv(LOG)
    df.loc[1200, "lift_stroke_m"] = 5.0  # finite, but no TJ71F72 lift cylinder can be there
    log = tmp_path / "glitch.csv"
    df.to_csv(log, index=False)
    _one_line_error(_run(coeffs, log, "-o", tmp_path / "o.csv"), "row 1202, column 'lift_stroke_m' = 5.0",
                    "--on-bad-sample hold")
    assert not (tmp_path / "o.csv").exists()
    df.loc[1700, "lift_pressure_a_pa"] = np.nan
    df.to_csv(log, index=False)
    _one_line_error(_run(coeffs, log, "-o", tmp_path / "o.csv"), "column 'lift_pressure_a_pa' row 1702 = nan")
    r = _run(coeffs, log, "-o", tmp_path / "o.csv", "--on-bad-sample", "hold", "--json")
    assert r.returncode == 0, r.stderr
    out = pd.read_csv(tmp_path / "o.csv")
    assert list(np.flatnonzero(out["bad_sample"])) == [1200, 1700] and json.loads(r.stdout)["bad_sample_samples"] == 2
    for i in (1200, 1700):  # held: the previous sample's output
        assert out.loc[i, "lift_valve_v"] == out.loc[i - 1, "lift_valve_v"]
    assert np.all(np.isfinite(out[["lift_valve_v", "f1_hz", "tip_mass_estimate_kg"]].to_numpy()))
    clean = _run(coeffs, LOG, "-o", tmp_path / "c.csv")
    assert clean.returncode == 0
    ref = pd.read_csv(tmp_path / "c.csv")
    assert out["f1_hz"].iloc[-1] == pytest.approx(ref["f1_hz"].iloc[-1], rel=1e-3)  # recovered


@pytest.mark.parametrize("mass, mistake", [(-300.0, "the wrong sign"), (5000.0, "[0, 2400] kg"),
                                           (1000.0, None)])
def test_tip_mass_outside_the_box_flags_every_sample(coeffs, tmp_path, mass, mistake):
    """Outside the box but plausible (1000 kg, box 0 .. 800 kg): clamped and flagged. Implausible (a wrong sign,
    above 3 x the crane's tip-mass range): refused, unless --clamp asks for the map's clamping (issue 28)."""
    t = np.arange(500) * 0.01
    log = tmp_path / "m.csv"
    pd.DataFrame({"time_s": t, "joystick_lift_v": 1.0, "lift_stroke_m": 0.33, "jib_stroke_m": 0.323,
                  "tip_mass_kg": mass}).to_csv(log, index=False)
    r = _run(coeffs, log, "-o", tmp_path / "o.csv", "--json")
    if mistake is not None:
        _one_line_error(r, "column 'tip_mass_kg'", f"= {mass:g} kg", mistake, "--clamp")
        r = _run(coeffs, log, "-o", tmp_path / "o.csv", "--json", "--clamp")
        assert "warning:" in r.stderr and "500 value(s) of 'tip_mass_kg'" in r.stderr
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["clamped_samples"] == 500


@pytest.mark.parametrize("h, with_mass, estimator, ok", [(1e-9, True, "motion", False), (0.025, True, "thesis", True),
                                                        (0.025, False, "thesis", False), (0.025, False, "motion", True),
                                                        (0.045, False, "motion", False), (0.1, True, "motion", False)])
def test_sample_time_rules(coeffs, tmp_path, h, with_mass, estimator, ok):
    """The estimator's own limit: the thesis's 5 Hz differentiators need h <= 15.9 ms (62.8 Hz), the motion
    estimator's 2 Hz ones h <= 39.8 ms (25.1 Hz); a tip_mass_kg column bypasses either."""
    n = 200
    cols = {"time_s": np.arange(n) * h, "joystick_lift_v": 1.0, "lift_stroke_m": 0.33, "jib_stroke_m": 0.323}
    cols |= {"tip_mass_kg": 300.0} if with_mass else {"lift_pressure_a_pa": 7e6, "lift_pressure_b_pa": 1e6}
    log = tmp_path / "h.csv"
    pd.DataFrame(cols).to_csv(log, index=False, float_format="%.17g")
    r = _run(coeffs, log, "-o", tmp_path / "o.csv", "--estimator", estimator)
    if ok:
        assert r.returncode == 0, r.stderr
    elif h in (0.025, 0.045):
        _one_line_error(r, f"too slow for the {estimator} payload estimate",
                        "62.8 Hz" if estimator == "thesis" else "25.1 Hz", "tip_mass_kg column")
    else:
        _one_line_error(r, "outside the allowed range [0.0001, 0.05] s")


@pytest.mark.slow
def test_map_of_another_crane_is_refused(coeffs, tmp_path):
    _one_line_error(_run(coeffs, LOG, "-o", tmp_path / "o.csv", "--crane", "patu655"),
                    "is for crane 'tj71f72', not 'patu655'", "--allow-crane-mismatch")
    r = _run(coeffs, LOG, "-o", tmp_path / "o.csv", "--crane", "tj71f72-calibrated")
    assert r.returncode == 0, r.stderr


def test_outputs_checked_before_the_run(coeffs, tmp_path):
    _one_line_error(_run(coeffs, LOG, "-o", tmp_path / "o.csv", "--plot", tmp_path / "x.xyz"), "file type '.xyz'")
    _one_line_error(_run(coeffs, LOG, "-o", tmp_path / "missing" / "o.csv"), "does not exist")
    r = _run(coeffs, LOG, "-o", tmp_path / "o.csv", "--on-bad-sample", "skip")  # a usage error: error + hint
    assert r.returncode == 2 and r.stderr.splitlines() == [
        "error: Invalid value for '--on-bad-sample': 'skip' is not one of 'refuse', 'hold'.",
        "hint: freqmap filter --help"], r.stderr
