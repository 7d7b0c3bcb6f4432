"""The shipped example log (data/examples) is reproducible and the README's `freqmap filter` command runs on it."""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from freqmap.paths import DATA_DIR, REFERENCE_DIR

EXAMPLES = DATA_DIR / "examples"
LOG = EXAMPLES / "tj71f72_step_log.csv"
FREQMAP = Path(sys.executable).parent / "freqmap"


def _generator():
    spec = importlib.util.spec_from_file_location("make_log", EXAMPLES / "make_tj71f72_step_log.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.slow  # the time-domain crane, 3000 steps: ~10-20 s
def test_example_log_is_what_its_generator_writes():
    text = LOG.read_text()
    assert text == _generator().log_csv()
    assert len(text.splitlines()) - 1 == 3000


def test_readme_filter_command_runs_on_the_example_log(tmp_path):
    coeffs = tmp_path / "tj71f72.json"
    r = subprocess.run([str(FREQMAP), "fit", str(REFERENCE_DIR / "thesis_appendix_a.csv"), "--crane", "tj71f72",
                        "-o", str(coeffs)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    out, png = tmp_path / "out.csv", tmp_path / "out.png"
    r = subprocess.run([str(FREQMAP), "filter", str(coeffs), str(LOG), "-o", str(out), "--plot", str(png)],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    res = pd.read_csv(out)
    assert len(res) == 3000 and png.stat().st_size > 10_000
    assert not res["bad_sample"].any() and not res["clamped"].any()
    # at rest before the step and after the ringing the estimate reads the drive's 225 kg (the motion estimator of
    # issue 25 against the flexible time-domain crane that made the log)
    assert res["tip_mass_estimate_kg"].iloc[50:250].to_numpy() == pytest.approx(225.0, rel=0.05)
    assert res["tip_mass_estimate_kg"].iloc[-200:].to_numpy() == pytest.approx(225.0, rel=0.05)
    assert res["lift_valve_v"].abs().max() <= 10.0
    # semi-active damping is off unless asked (as in Controller and simulate); --damping turns it on
    assert (res["damping_v"] == 0.0).all()
    r = subprocess.run([str(FREQMAP), "filter", str(coeffs), str(LOG), "-o", str(out), "--damping"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    damped = pd.read_csv(out)
    assert damped["damping_v"].abs().max() > 0.1
    # the damping term is the only difference (eq. 3.61 added to the filtered command, then clipped)
    same = damped["valve_saturated"].to_numpy() == res["valve_saturated"].to_numpy()
    assert (damped["lift_valve_v"] - damped["damping_v"] - res["lift_valve_v"])[same].abs().max() < 1e-9
