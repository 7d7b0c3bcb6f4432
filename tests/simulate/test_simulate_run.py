"""freqmap simulate end to end on a short TJ71F72 step test: every output written, the summary bit-reproducible
(one process and two workers, two folders), a resumed run reuses the finished controllers, the CLI's errors
(one `error:` line, exit 2) and Ctrl-C (exit 130, no traceback)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from freqmap.paths import REFERENCE_DIR
from freqmap.simulate import PLOTS, parse_scenario, run_scenario
from freqmap.simulate.loop import RECORD_FIELDS

FREQMAP = Path(sys.executable).parent / "freqmap"

SHORT = f"""
scenario_version = "1.0"
name = "short"
crane = "tj71f72-calibrated"
duration_s = 2.0
sample_time_s = 0.01
controllers = ["raw", "ramp0.4", "af25+sa1"]
[pose]
lift_stroke_m = 0.25
jib_stroke_m = 0.4
tip_mass_kg = 425.0
[command]
profile = "step"
level_v = 8.0
start_s = 0.2
hold_s = 0.6
[map]
eigendata = "{REFERENCE_DIR / 'thesis_appendix_a.csv'}"
"""


def _scenario(tmp_path: Path, text: str = SHORT) -> Path:
    p = tmp_path / "short.toml"
    p.write_text(text)
    return p


@pytest.fixture(scope="module")
def two_runs(tmp_path_factory):
    d = tmp_path_factory.mktemp("sim")
    from freqmap.simulate import load_scenario

    scn = load_scenario(_scenario(d))
    one = run_scenario(scn, d / "one", workers=1)
    two = run_scenario(scn, d / "two", workers=2)
    return scn, d, one, two


def test_all_outputs_are_written(two_runs):
    scn, d, doc, _ = two_runs
    out = d / "one"
    for f in ("timeseries.parquet", "summary.json", "summary.md", *PLOTS):
        assert (out / f).is_file() and (out / f).stat().st_size > 0, f
    ts = pd.read_parquet(out / "timeseries.parquet")
    assert list(ts.columns) == ["controller", *RECORD_FIELDS]
    assert ts.groupby("controller").size().to_dict() == {"raw": 201, "ramp0.4": 201, "af25+sa1": 201}
    assert [r["controller"] for r in doc["controllers"]] == ["raw", "ramp0.4", "af25+sa1"]
    base = doc["controllers"][1]
    assert base["lift_pressure_vibration_rms_pa_pct"] == pytest.approx(100.0)
    # the lift moved: about Q/A x 0.6 s at 80 % opening (tens of mm), the same stroke for every controller
    strokes = [r["lift_stroke_change_m"] for r in doc["controllers"]]
    assert 0.02 < min(strokes) and max(strokes) - min(strokes) < 0.15 * max(strokes)
    md = (out / "summary.md").read_text()
    assert "Table 4.2" in md and "af25+sa1" in md


def test_summary_is_bit_reproducible_across_workers_and_folders(two_runs):
    _scn, d, _one, _two = two_runs
    assert (d / "one" / "summary.json").read_bytes() == (d / "two" / "summary.json").read_bytes()
    a, b = pd.read_parquet(d / "one" / "timeseries.parquet"), pd.read_parquet(d / "two" / "timeseries.parquet")
    assert a.equals(b)


def test_a_second_run_reuses_the_finished_controllers(two_runs):
    scn, d, _one, _ = two_runs
    seen = []
    run_scenario(scn, d / "one", workers=1, progress=lambda n, i, k: seen.append(n))
    assert len(seen) == 1 and seen[0].startswith("reused 3 finished controllers")
    # a torn cache file is simulated again
    cache = sorted((d / "one" / ".runs").glob("raw-*.npz"))[0]
    cache.write_bytes(b"torn")
    seen.clear()
    run_scenario(scn, d / "one", workers=1, progress=lambda n, i, k: seen.append(n))
    assert seen[-1] == "raw"
    assert (d / "one" / "summary.json").read_bytes() == (d / "two" / "summary.json").read_bytes()


def test_static_start_no_command_no_motion(tmp_path):
    """The run starts from the static equilibrium: before the step the tip does not move (< 0.1 mm)."""
    scn = parse_scenario({"crane": "tj71f72-calibrated", "duration_s": 1.5, "controllers": ["raw"],
                          "pose": {"lift_stroke_m": 0.3, "jib_stroke_m": 0.4, "tip_mass_kg": 225.0},
                          "command": {"profile": "step", "start_s": 1.0, "hold_s": 0.1}}, origin="s.toml")
    from freqmap.simulate import simulate_controller

    s = simulate_controller(scn, scn.controllers[0], None)
    before = s["time_s"] < 1.0
    assert np.ptp(s["tip_y_m"][before]) < 1e-4
    assert s["lift_valve_v"][s["time_s"] >= 1.0][0] == 8.0


def _cli(*args, cwd=None, timeout=240):
    return subprocess.run([str(FREQMAP), *args], capture_output=True, text=True, timeout=timeout, cwd=cwd)


@pytest.mark.slow
def test_cli_json_run(tmp_path):
    sc = _scenario(tmp_path, SHORT.replace("duration_s = 2.0", "duration_s = 1.2"))
    r = _cli("simulate", str(sc), "--controllers", "raw,ramp0.4", "--json", "--no-plots", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)
    out = tmp_path / "out" / "tj71f72-calibrated" / "simulate" / "short"
    assert Path(doc["out_dir"]).resolve() == out.resolve()
    assert (out / "summary.json").is_file() and (out / "timeseries.parquet").is_file()
    assert [c["controller"] for c in doc["controllers"]] == ["raw", "ramp0.4"]


@pytest.mark.parametrize("args, msg", [
    (["nope.toml"], "scenario file nope.toml does not exist"),
    (["{bad}"], "field 'pose.tip_mass_kg' = 900.0 kg is outside the allowed range [0, 800] kg"),
    (["{good}", "--controllers", "raw,ramp99"], "--controllers[1] = 'ramp99': ramp time [s] 99 is outside the allowed range [0.05, 5]"),
    (["{good}", "--duration", "0.5"], "still on at the end of the run"),
])
@pytest.mark.slow
def test_cli_errors_are_one_line(tmp_path, args, msg):
    good = _scenario(tmp_path)
    bad = tmp_path / "bad.toml"
    bad.write_text(SHORT.replace("tip_mass_kg = 425.0", "tip_mass_kg = 900.0"))
    r = _cli("simulate", *[a.format(good=good, bad=bad) for a in args], cwd=tmp_path)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and msg in lines[0], r.stderr


def test_cli_ctrl_c_exits_130_without_traceback(tmp_path):
    sc = _scenario(tmp_path, SHORT.replace("duration_s = 2.0", "duration_s = 120.0"))
    p = subprocess.Popen([str(FREQMAP), "simulate", str(sc), "--controllers", "raw,ramp0.4", "--workers", "2"],
                         cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         env={**os.environ, "PYTHONUNBUFFERED": "1"})
    time.sleep(6.0)
    p.send_signal(signal.SIGINT)
    try:
        _out, err = p.communicate(timeout=30)
    finally:
        p.kill()
    assert p.returncode == 130, err
    assert "Traceback" not in err
