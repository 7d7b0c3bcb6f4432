"""`freqmap identify` on the shipped example log (issue 28, item 3): it finds the ringing, says which segment it
used, never assumes a mass silently, and agrees with `linearize` at the stop pose.

The example (data/examples/make_tj71f72_step_log.py) is the time-domain crane `tj71f72-calibrated` with sensor
noise, so the truth is the linearised model there. Tolerance 2 % (the issue's); measured: identify 1.7496 Hz,
linearize 1.7538 Hz at the window's mean pose (-0.2 %).
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from freqmap.cli import invoke
from freqmap.paths import DATA_DIR, REFERENCE_DIR

LOG = DATA_DIR / "examples" / "tj71f72_step_log.csv"
MASS_KG = 225.0  # the drive's tip mass (make_tj71f72_step_log.POSE)


@pytest.fixture
def _run():
    """The freqmap CLI in-process (the console script's code path without a 2 s interpreter start)."""
    def run(*args, cwd=None):
        old = Path.cwd()
        if cwd is not None:
            os.chdir(cwd)
        try:
            return invoke(*args)
        finally:
            os.chdir(old)
    return run


@pytest.fixture(scope="module")
def coeffs(tmp_path_factory) -> Path:
    from freqmap.fit import coeffs_from_fit, fit_surface, read_eigendata, save_coeffs

    fit = fit_surface(read_eigendata(REFERENCE_DIR / "thesis_appendix_a.csv"), crane="tj71f72",
                      extension_jib_stroke_range_m=(0.2, 0.59), extension_range_m=(0.0, 1.25))
    return save_coeffs(coeffs_from_fit(fit, source_sha256="0" * 64), tmp_path_factory.mktemp("c") / "tj71f72.json")


def _one_line_error(r, *parts):
    assert r.returncode == 2, (r.stdout, r.stderr)
    assert r.stderr.startswith("error: ") and len(r.stderr.strip().splitlines()) == 1, r.stderr
    for p in parts:
        assert p in r.stderr, r.stderr


def test_identify_finds_the_example_ringing_at_the_linearised_f1(coeffs, tmp_path, _run):
    from freqmap.model import linearize

    r = _run("identify", coeffs, LOG, "--mass", MASS_KG, "--out", tmp_path / "id")
    assert r.returncode == 0, r.stderr
    assert "segment used 2.600 .. 5.998 s (rows 1302 .. 3001)" in r.stdout
    doc = json.loads((tmp_path / "id" / "identify.json").read_text())
    assert doc["summary"]["used"] == 1 and doc["summary"]["tip_mass_source"] == "--mass"
    s = doc["stops"][0]
    f1 = linearize("tj71f72-calibrated", s["lift_stroke_m"], s["jib_stroke_m"], 0.0, MASS_KG, n_modes=1,
                   damped=False).f1_hz
    print(f"\nexample: identify {s['f_hz']:.4f} Hz, linearize {f1:.4f} Hz ({100 * (s['f_hz'] / f1 - 1):+.2f} %), "
          f"map {s['f_map_hz']:.4f} Hz ({100 * s['relative_error']:+.2f} %)")
    assert abs(s["f_hz"] / f1 - 1) < 0.02
    assert doc["provenance"]["inputs"]["log"]["sha256"]


def test_identify_says_the_estimated_mass_and_how_sure_it_is(coeffs, tmp_path, _run):
    r = _run("identify", coeffs, LOG, "--out", tmp_path / "id", "--json")
    assert r.returncode == 0, r.stderr
    assert r.stderr.startswith("warning: no tip_mass_kg column and no --mass") and "+/-" in r.stderr
    doc = json.loads(r.stdout)
    s = doc["stops"][0]
    assert s["tip_mass_std_kg"] > 0 and s["relative_error_range"][0] < s["relative_error"] < s["relative_error_range"][1]
    # the Controller's default (motion) estimator: the drive's 225 kg within 10 kg (the thesis's reads ~348 kg here)
    assert doc["summary"]["tip_mass_source"].endswith("(freqmap.runtime.MotionPayloadEstimator)")
    assert abs(s["tip_mass_kg"] - MASS_KG) < 10.0, s["tip_mass_kg"]
    df = pd.read_csv(LOG).drop(columns=["lift_pressure_b_pa"])
    log = tmp_path / "no_b.csv"
    df.to_csv(log, index=False)
    _one_line_error(_run("identify", coeffs, log, "--out", tmp_path / "x"), "--mass", "does not guess a mass")


def test_identify_refuses_bar_and_tonnes_and_reads_them_when_told(coeffs, tmp_path, _run):
    df = pd.read_csv(LOG)
    for c in ("lift_pressure_a_pa", "lift_pressure_b_pa"):
        df[c] = df[c] / 1e5
    df["tip_mass_kg"] = MASS_KG / 1000.0
    log = tmp_path / "bar_t.csv"
    df.to_csv(log, index=False, float_format="%.17g")
    _one_line_error(_run("identify", coeffs, log, "--out", tmp_path / "x", "--mass-unit", "t"), "lift_pressure_a_pa",
                    "looks like bar", "--pressure-unit bar")
    _one_line_error(_run("identify", coeffs, log, "--out", tmp_path / "x", "--pressure-unit", "bar"),
                    "tip_mass_kg", "looks like t", "--mass-unit t")
    r = _run("identify", coeffs, log, "--out", tmp_path / "ok", "--pressure-unit", "bar", "--mass-unit", "t", "--json")
    assert r.returncode == 0, r.stderr
    ref = _run("identify", coeffs, LOG, "--out", tmp_path / "ref", "--mass", MASS_KG, "--json")
    a, b = json.loads(r.stdout)["stops"][0], json.loads(ref.stdout)["stops"][0]
    assert a["f_hz"] == pytest.approx(b["f_hz"], rel=1e-9) and a["relative_error"] == pytest.approx(b["relative_error"])


def test_identify_refuses_a_map_of_another_crane_and_a_path_like_crane_name(coeffs, tmp_path, _run):
    _one_line_error(_run("identify", coeffs, LOG, "--crane", "patu655", "--out", tmp_path / "x"),
                    "is for crane 'tj71f72', not 'patu655'")
    d = json.loads(coeffs.read_text())
    d["crane"] = ".."
    bad = tmp_path / "dots.json"
    bad.write_text(json.dumps(d))
    work = tmp_path / "work"
    work.mkdir()
    _one_line_error(_run("identify", bad, LOG, cwd=work), "crane")
    assert not (tmp_path / "identify").exists() and not any(work.iterdir())


def test_fit_ringing_finds_a_ringing_behind_a_larger_transient():
    """The old shipped example's failure ("no oscillation"): after the stop a decaying transient larger than the
    ringing, which starts 50 ms into the window. The ringing is found at its frequency (1 %)."""
    from freqmap.tune.identify import fit_ringing

    h = 0.002
    t = np.arange(0, 3.4, h)
    tau = np.clip(t - 0.05, 0.0, None)
    w = 2 * np.pi * 2.0
    y = 6e6 + 3e6 * np.exp(-t / 0.15) + np.where(t >= 0.05, 6e5 * np.exp(-0.05 * w * tau) * np.sin(w * tau), 0.0)
    y += np.random.default_rng(1).normal(0, 2e4, len(t))
    fit = fit_ringing(t, y)
    assert fit is not None and fit.f_hz == pytest.approx(2.0, rel=0.01)
