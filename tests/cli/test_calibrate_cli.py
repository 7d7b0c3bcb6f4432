"""`freqmap calibrate` (issue 14): progress lines on stderr, the calibrated variant into the report folder by
default, a variant in the crane folder only with --write-variant and overwritten only with --overwrite (refused
before any work)."""

from __future__ import annotations

import io
import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from freqmap import calibration as cal
from freqmap.cli.calibrate import calibrated_target
from freqmap.errors import ValidationError
from freqmap.variants import crane_path, load_crane

FREQMAP = Path(sys.executable).parent / "freqmap"


class _Clock:
    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


def _step(n: int, stage: str = "robust fit") -> dict:
    return {"stage": stage, "nfev": n, "rms_hz": 0.1 / n, "best_rms_hz": 0.1 / n, "cost": 0.5 / n}


def test_progress_prints_a_line_about_every_10_s_when_not_a_terminal():
    clock, out = _Clock(), io.StringIO()  # StringIO.isatty() is False
    pr = cal.CalibrationProgress("calibrate x", stream=out, clock=clock)
    assert not pr.every_step
    pr.stage("[trapped chambers both]")
    for n in range(1, 61):  # one residual evaluation per second for a minute
        clock.t = float(n)
        pr.on_points(12)
        pr.on_step(_step(n))
    lines = out.getvalue().splitlines()
    # the stage line, the stage's first iteration, then one line per 10 s
    assert len(lines) == 2 + 5, lines
    assert lines[1] == ("calibrate x [trapped chambers both]: robust fit: iteration 1, cost 0.5 Hz^2, "
                        "RMS 0.1000 Hz (best 0.1000 Hz), 12 model points, elapsed 1 s")
    assert lines[-1].endswith("iteration 51, cost 0.0098039 Hz^2, RMS 0.0020 Hz (best 0.0020 Hz), 612 model points, "
                              "elapsed 51 s")


def test_progress_prints_every_iteration_on_a_terminal():
    out = io.StringIO()
    out.isatty = lambda: True  # type: ignore[method-assign]
    pr = cal.CalibrationProgress("calibrate x", stream=out, clock=_Clock())
    for n in range(1, 6):
        pr.on_step(_step(n))
    assert len(out.getvalue().splitlines()) == 5
    quiet = io.StringIO()
    pr = cal.CalibrationProgress("calibrate x", enabled=False, stream=quiet)
    pr.stage("[prior]")
    pr.on_step(_step(1))
    assert quiet.getvalue() == ""


def test_loss_cost_is_the_optimiser_cost():
    r = np.array([0.01, -0.05, 0.2])
    assert cal.loss_cost(r, "linear", 0.03) == pytest.approx(0.5 * np.sum(r**2), rel=1e-12)
    z = (r / 0.03) ** 2
    assert cal.loss_cost(r, "soft_l1", 0.03) == pytest.approx(0.5 * 0.03**2 * np.sum(2 * (np.sqrt(1 + z) - 1)))


def test_target_defaults_to_the_report_folder_and_protects_variants(tmp_path):
    cranes = tmp_path / "cranes"
    cranes.mkdir()
    src = cranes / "tj71f72.toml"
    out = tmp_path / "out" / "calibrate" / "tj71f72"
    assert calibrated_target("tj71f72", src, out, None, False, False) == out / "tj71f72-calibrated.toml"
    assert calibrated_target("tj71f72", src, out, None, True, False) == cranes / "tj71f72-calibrated.toml"
    (cranes / "tj71f72-calibrated.toml").write_text("x")
    with pytest.raises(ValidationError, match="exists .*--overwrite"):
        calibrated_target("tj71f72", src, out, None, True, False)
    assert calibrated_target("tj71f72", src, out, None, True, True) == cranes / "tj71f72-calibrated.toml"
    with pytest.raises(ValidationError, match="--overwrite"):
        calibrated_target("tj71f72", src, out, cranes / "tj71f72-calibrated.toml", False, False)
    with pytest.raises(ValidationError, match="two targets"):
        calibrated_target("tj71f72", src, out, tmp_path / "a.toml", True, False)
    out.mkdir(parents=True)
    (out / "tj71f72-calibrated.toml").write_text("x")  # the report folder's own copy is rewritten by every run
    assert calibrated_target("tj71f72", src, out, None, False, False) == out / "tj71f72-calibrated.toml"


def _crane_dir(tmp_path: Path) -> Path:
    d = tmp_path / "cranes"
    d.mkdir()
    for name in ("tj71f72", "tj71f72-calibrated"):
        shutil.copy(crane_path(name), d / f"{name}.toml")
    return d


def _env(crane_dir: Path) -> dict:
    return {**os.environ, "FREQMAP_CRANE_PATH": str(crane_dir)}


def test_write_variant_over_an_existing_one_is_refused_before_any_work(tmp_path):
    d = _crane_dir(tmp_path)
    before = (d / "tj71f72-calibrated.toml").read_bytes()
    t0 = time.perf_counter()
    r = subprocess.run([str(FREQMAP), "calibrate", "--crane", str(d / "tj71f72.toml"), "-p", "hydraulics.beta_eff_pa",
                        "--write-variant", "--out", str(tmp_path / "rep")], capture_output=True, text=True,
                       timeout=120, env=_env(d), cwd=tmp_path)
    assert r.returncode == 2, r.stderr
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: ") and "--overwrite" in lines[0], r.stderr
    assert (d / "tj71f72-calibrated.toml").read_bytes() == before
    assert not (tmp_path / "rep").exists() and time.perf_counter() - t0 < 60


@pytest.mark.slow
def test_calibrate_writes_into_the_report_folder_and_shows_progress(tmp_path):
    """A 12-point synthetic problem: the variant goes to <out>/tj71f72-calibrated.toml, the crane folder is
    untouched, stderr (not a terminal here) has stage and iteration lines with cost, RMS and elapsed time."""
    d = _crane_dir(tmp_path)
    before = {p.name: p.read_bytes() for p in d.iterdir()}
    pts = pd.DataFrame([(x, y, 0.0, m) for m in (0.0, 400.0, 800.0) for x in (0.185, 0.49) for y in (0.134, 0.59)],
                       columns=["lift_stroke_m", "jib_stroke_m", "extension_m", "tip_mass_kg"])
    with cal.PointPool(str(d / "tj71f72.toml"), pts, workers=1) as pool:
        f_true = pool.evaluate([{"hydraulics.beta_eff_pa": 1.1e9}])[0]["f1_hz"]
    csv = tmp_path / "ref.csv"
    pts.assign(f1_hz=f_true, crane="tj71f72", status="ok").to_csv(csv, index=False)
    rep = tmp_path / "rep"
    r = subprocess.run([str(FREQMAP), "calibrate", "--crane", str(d / "tj71f72.toml"), "-p", "hydraulics.beta_eff_pa",
                        "--reference", str(csv), "--trapped", "file", "--holdout-mass", "800", "--workers", "1",
                        "--max-nfev", "6", "--out", str(rep), "--json"], capture_output=True, text=True,
                       timeout=300, env=_env(d), cwd=tmp_path)
    assert r.returncode == 0, r.stderr[-2000:]
    doc = json.loads(r.stdout)  # progress goes to stderr: stdout stays one JSON document
    assert Path(doc["variant"]) == rep / "tj71f72-calibrated.toml"
    assert load_crane(doc["variant"]).name == "tj71f72-calibrated"
    assert {p.name: p.read_bytes() for p in d.iterdir()} == before
    lines = r.stderr.splitlines()
    steps = [ln for ln in lines if ": iteration " in ln]
    assert any("[trapped chambers piston]: started" in ln or "[trapped chambers" in ln for ln in lines), r.stderr
    assert steps and all(" cost " in ln and " RMS " in ln and ln.endswith(" s") and "elapsed" in ln
                         for ln in steps), r.stderr
    assert any("robust fit: iteration 1," in ln for ln in steps) and any("refine" in ln for ln in steps)
