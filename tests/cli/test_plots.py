"""The plots engineers open: ``freqmap filter --plot`` shades flagged samples, ``freqmap linearize --plot``
draws the cylinders and states the mode-shape scale (issue 14, "Outputs an engineer opens")."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd

from freqmap.cli.control import SHADED_FLAGS, flag_spans
from freqmap.paths import DATA_DIR, REFERENCE_DIR

FREQMAP = Path(sys.executable).parent / "freqmap"
LOG = DATA_DIR / "examples" / "tj71f72_step_log.csv"


def _close(spans, expected, tol):
    """Same number of spans, each end within ``tol`` [s]."""
    return len(spans) == len(expected) and np.allclose(np.reshape(spans, (-1, 2)), np.reshape(expected, (-1, 2)),
                                                          rtol=0, atol=tol)


def _run(*args):
    return subprocess.run([str(FREQMAP), *map(str, args)], capture_output=True, text=True)


def test_flag_spans_on_a_synthetic_frame():
    """Runs of flagged samples become spans t_i - h/2 .. t_j + h/2 (h = 0.1 s), a lone sample one h wide."""
    t = np.arange(10) * 0.1
    out = pd.DataFrame({"time_s": t,
                        "clamped": [0, 1, 1, 0, 0, 0, 0, 0, 1, 1],
                        "holding": [0, 0, 0, 0, 1, 0, 0, 0, 0, 0],
                        "bad_sample": [0] * 10}).astype({c: bool for c in SHADED_FLAGS})
    s = flag_spans(out)
    assert _close(s["clamped"], [(0.05, 0.25), (0.75, 0.95)], 1e-12)
    assert _close(s["holding"], [(0.35, 0.45)], 1e-12)
    assert s["bad_sample"] == []
    assert flag_spans(out.drop(columns="holding"))["holding"] == []  # a missing column shades nothing


def test_filter_plot_with_clamped_held_and_bad_samples(tmp_path):
    coeffs = tmp_path / "c.json"
    r = _run("fit", REFERENCE_DIR / "thesis_appendix_a.csv", "--crane", "tj71f72", "-o", coeffs)
    assert r.returncode == 0, r.stderr
    df = pd.read_csv(LOG)
    df["extension_m"] = df["extension_m"].astype(float)
    df.loc[1200, "lift_stroke_m"] = 5.0  # a glitch: bad sample, held
    df.loc[2000:2100, "extension_m"] = 0.05  # just outside the box [0, 0] m: clamped
    log, csv, png = tmp_path / "g.csv", tmp_path / "o.csv", tmp_path / "o.png"
    df.to_csv(log, index=False)
    r = _run("filter", coeffs, log, "-o", csv, "--plot", png, "--on-bad-sample", "hold")
    assert r.returncode == 0, r.stderr
    assert png.stat().st_size > 10_000
    spans = flag_spans(pd.read_csv(csv))
    h = float(np.median(np.diff(df.time_s)))  # the log's sample time [s]
    assert _close(spans["bad_sample"], [(df.time_s[1200] - h / 2, df.time_s[1200] + h / 2)], 1e-9)
    assert _close(spans["clamped"], [(df.time_s[2000] - h / 2, df.time_s[2100] + h / 2)], 1e-9)
    assert spans["holding"]  # the example step test makes the estimator hold during the swing
