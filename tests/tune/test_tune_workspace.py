"""`freqmap tune` over a workspace: the map-error model, the recommendation rule, report files, the CLI."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from freqmap.paths import REFERENCE_DIR
from freqmap.tune import DEFAULT_CANDIDATES, candidate, residual
from freqmap.tune.workspace import (
    SHIPPED_DEFAULTS,
    ErrorModel,
    defaults_check,
    design_frequencies,
    recommend,
    score_workspace,
)

FREQMAP = Path(sys.executable).parent / "freqmap"
THESIS = REFERENCE_DIR / "thesis_appendix_a.csv"


def _points(n=6):
    return pd.DataFrame({"lift_stroke_m": np.linspace(0.2, 0.6, n), "jib_stroke_m": 0.3, "tip_mass_kg": 200.0,
                         "extension_m": 0.0, "f1_hz": np.linspace(1.0, 2.0, n), "zeta": 0.02,
                         "f_map_hz": np.linspace(1.0, 2.0, n) * 1.02, "df1_dm_hz_per_kg": -1e-3})


def test_error_model_without_the_map_is_bias_plus_normal_quantiles():
    p = _points()
    em = ErrorModel(calibration_rms_hz=0.03, payload_sigma_kg=40.0, n_quantiles=5)
    f = design_frequencies(p, em)
    sigma = np.hypot(0.03, 40e-3)
    z = np.array([-1.2815515655446004, -0.5244005127080407, 0.0, 0.5244005127080407, 1.2815515655446004])
    assert np.allclose(f, p["f_map_hz"].to_numpy()[:, None] + sigma * z[None, :], rtol=0, atol=1e-12)


def test_log_error_model_scales_the_true_f1():
    p = _points()
    f = design_frequencies(p, ErrorModel(log_relative_errors=(0.1, -0.05)))
    assert np.allclose(f, p["f1_hz"].to_numpy()[:, None] * np.array([1.1, 0.95]))


def test_no_map_error_scores_the_nominal_residual():
    p = _points()
    cands = [candidate(n) for n in DEFAULT_CANDIDATES]
    r = score_workspace(p, cands, ErrorModel(calibration_rms_hz=0.0, payload_sigma_kg=0.0, n_quantiles=3), 0.02)
    for i, c in enumerate(cands):
        ref = np.asarray(residual(c, p["f_map_hz"].to_numpy(), p["f1_hz"].to_numpy(), 0.02, 0.02))
        assert np.allclose(r.residual[i], ref[:, None])
        assert r.table.loc[i, "worst_pct"] == pytest.approx(100 * ref.max())


def test_recommendation_rule():
    t = pd.DataFrame({"candidate": ["a", "b", "c"], "label": ["A", "B", "C"], "p95_pct": [8.0, 4.0, 3.0],
                      "worst_pct": [9.0, 6.0, 3.5], "failing_points": [5, 1, 0], "points": [10] * 3,
                      "delay_at_f1_min_s": [0.1, 0.5, 0.9], "smoothing_at_f1_min_s": [0.2, 1.0, 2.0]})
    rec = recommend(t, 5.0, 1.0)
    assert rec["candidate"] == "b" and rec["within_limit"] and "A (8.0 %)" in rec["reason"]
    rec = recommend(t, 2.0, 1.0)
    assert rec["candidate"] == "c" and not rec["within_limit"]


@pytest.fixture(scope="module")
def tj71f72_map(tmp_path_factory):
    d = tmp_path_factory.mktemp("map")
    coeffs = d / "tj71f72.json"
    r = subprocess.run([str(FREQMAP), "fit", str(THESIS), "--crane", "tj71f72", "-o", str(coeffs)],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return coeffs


@pytest.mark.slow
def test_cli_tune_on_the_thesis_appendix(tj71f72_map, tmp_path):
    out = tmp_path / "tune"
    r = subprocess.run([str(FREQMAP), "tune", str(tj71f72_map), "--eigendata", str(THESIS), "--out", str(out),
                        "--json"], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)
    assert doc["points"] == 100  # the TJ71F72 rows of Appendix A
    assert {row["candidate"] for row in doc["table"]} == set(DEFAULT_CANDIDATES)
    assert doc["recommendation"]["candidate"] in DEFAULT_CANDIDATES and doc["recommendation"]["reason"]
    for f in ("report.md", "tune.json", "residual_curves.png", "heatmaps.png"):
        assert (out / f).stat().st_size > 0
    assert json.loads((out / "tune.json").read_text())["recommendation"] == doc["recommendation"]
    r = subprocess.run([str(FREQMAP), "tune", str(tj71f72_map), "--eigendata", str(THESIS), "--out", str(out), "--overwrite"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and "recommendation:" in r.stdout and "reason:" in r.stdout


@pytest.mark.parametrize("args, msg", [(["--limit", "0"], "--limit"), (["--candidates", "lp60"], "candidate"),
                                       (["--payload-error", "-1"], "--payload-error")])
def test_cli_tune_bad_input_is_one_error_line(tj71f72_map, tmp_path, args, msg):
    r = subprocess.run([str(FREQMAP), "tune", str(tj71f72_map), "--eigendata", str(THESIS), "--out",
                        str(tmp_path / "t"), *args], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and r.stderr.startswith("error:") and msg in r.stderr


def test_cli_tune_needs_eigendata_for_a_coefficient_file(tj71f72_map):
    r = subprocess.run([str(FREQMAP), "tune", str(tj71f72_map)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and "--eigendata" in r.stderr


def test_shipped_defaults_say_which_limit_fails_and_by_how_much():
    """Issue 28 item 7. With an exact map at zero mode damping the 25 % low-pass leaves |G| = 1/|1 - 1/r^2 +
    2j zeta/r| = 6.00 % (r = 0.25, zeta = 0.95) at every point: it fails a 5 % limit by 1.00 point, by design,
    and passes a 7 % limit."""
    p = _points()
    p["zeta"] = 0.0
    p["f_map_hz"] = p["f1_hz"]
    em = ErrorModel(calibration_rms_hz=0.0, payload_sigma_kg=0.0, n_quantiles=1)
    g = 1.0 / abs(1.0 - 1.0 / 0.25**2 + 2j * 0.95 / 0.25)
    rows = {r["candidate"]: r for r in defaults_check(p, em, 5.0)}
    assert list(rows) == list(SHIPPED_DEFAULTS)
    lp = rows["lp25"]
    assert not lp["passes"] and lp["p95_pct"] == pytest.approx(100 * g, abs=0.05)
    assert lp["miss_points"] == pytest.approx(100 * g - 5.0, abs=0.05)
    assert "by design" in lp["verdict"] and f"by {100 * g - 5.0:.2f} points" in lp["verdict"]
    assert rows["zvd"]["passes"]  # exact map: ZVD cancels the undamped mode
    assert {r["candidate"]: r["passes"] for r in defaults_check(p, em, 7.0)}["lp25"]
