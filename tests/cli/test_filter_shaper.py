"""`freqmap filter --shaper KIND [--shaper-zeta Z]` (issue 17): the shaped command is written, the output CSV's
``filter`` column and the summary name the filter that ran, and impossible combinations are refused before the run."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from freqmap.paths import DATA_DIR
from freqmap.runtime import DEFAULT_SHAPER_ZETA, FrequencyMap, InputShaper

FREQMAP = Path(sys.executable).parent / "freqmap"
LOG = DATA_DIR / "examples" / "tj71f72_step_log.csv"


def _run(*args):
    return subprocess.run([str(FREQMAP), "filter", *map(str, args)], capture_output=True, text=True)


@pytest.mark.slow
@pytest.mark.parametrize("kind, zeta", [("zvd", 0.02), ("2hump_ei", None)])
def test_shaped_command_is_written_and_named(coeffs, tmp_path, kind, zeta):
    out = tmp_path / "shaped.csv"
    extra = [] if zeta is None else ["--shaper-zeta", zeta]
    r = _run(coeffs, LOG, "-o", out, "--shaper", kind, *extra, "--json")
    assert r.returncode == 0, r.stderr
    summary = json.loads(r.stdout)
    assert summary["filter"] == f"shaper {kind}"
    res = pd.read_csv(out)
    assert res.columns[-1] == "filter" and set(res["filter"]) == {f"shaper {kind}"}
    # the lift command is InputShaper's over the joystick, on the f1 the controller scheduled, plus damping
    log = pd.read_csv(LOG)
    shaper = InputShaper(float(np.median(np.diff(log["time_s"]))), kind,
                         zeta=DEFAULT_SHAPER_ZETA if zeta is None else zeta,
                         min_f1_hz=FrequencyMap.load(coeffs).f_min_hz)
    ref = np.array([shaper.step(u, f) for u, f in zip(log["joystick_lift_v"], res["f1_hz"], strict=True)])
    np.testing.assert_allclose(res["lift_valve_v"] - res["damping_v"], ref, rtol=0, atol=1e-12)
    np.testing.assert_allclose(res["omega_rad_s"], 2 * np.pi * res["f1_hz"], rtol=1e-15)
    # and it is not the low-pass: the default run differs, and says so
    lp = tmp_path / "lowpass.csv"
    r = _run(coeffs, LOG, "-o", lp, "--json")
    assert r.returncode == 0 and json.loads(r.stdout)["filter"] == "low-pass 25 %"
    low = pd.read_csv(lp)
    assert set(low["filter"]) == {"low-pass 25 %"}
    assert np.max(np.abs(low["lift_valve_v"] - res["lift_valve_v"])) > 0.1
    np.testing.assert_allclose(low["f1_hz"], res["f1_hz"], rtol=0, atol=0)  # same schedule, other filter


def test_plot_with_a_shaper(coeffs, tmp_path):
    r = _run(coeffs, LOG, "-o", tmp_path / "o.csv", "--shaper", "ei", "--plot", tmp_path / "o.png")
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "o.png").stat().st_size > 10_000


@pytest.mark.parametrize("args, part", [
    (["--shaper", "ei2"], "Invalid value for '--shaper': 'ei2' is not one of 'zv', 'mzv', 'zvd', 'ei', '2hump_ei'"),
    (["--shaper", "zvd", "--tuning", "0.3"], "--tuning and --zeta set the low-pass"),
    (["--shaper", "zvd", "--zeta", "0.8"], "--tuning and --zeta set the low-pass"),
    (["--shaper-zeta", "0.02"], "--shaper-zeta is the design damping of a shaper: give --shaper too"),
    (["--shaper", "zv", "--shaper-zeta", "0.5"], "--shaper-zeta = 0.5 is outside the allowed range [0, 0.3]"),
])
def test_filter_choices_refused_before_the_run(coeffs, tmp_path, args, part):
    out = tmp_path / "o.csv"
    r = _run(coeffs, LOG, "-o", out, *args)
    assert r.returncode == 2, (r.stdout, r.stderr)
    lines = r.stderr.strip().splitlines()
    # one error line; a usage error (a value not among the choices --help lists) adds one hint line
    assert lines[0].startswith("error: ") and lines[1:] in ([], ["hint: freqmap filter --help"]), r.stderr
    assert part in lines[0], r.stderr
    assert not out.exists()


def test_help_documents_the_filter_column():
    r = subprocess.run([str(FREQMAP), "filter", "--help"], capture_output=True, text=True,
                       env={"COLUMNS": "200", "TERM": "dumb", "PATH": ""})
    assert r.returncode == 0
    text = " ".join(r.stdout.split())
    assert "--shaper" in text and "'filter' column" in text and "--shaper-zeta" in text
