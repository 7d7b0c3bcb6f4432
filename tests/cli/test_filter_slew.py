"""`freqmap filter` with a ``joystick_slew_v`` log column (issue 18): the slew command filtered on the lateral map.

The coefficient file has the vertical map of the thesis's TJ71F72 (Appendix A) and a synthetic lateral map
(f = 1 + 0.3 X - 0.2 Y - 0.0005 m [Hz], fitted with ``fit_surface``); the reference is a standalone
AdaptiveLowPass2 fed with tuning 2 pi f_lat, f_lat from the SurfaceFit.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from freqmap.fit import coeffs_from_fit, coeffs_from_fits, fit_surface, read_eigendata, save_coeffs
from freqmap.paths import DATA_DIR, REFERENCE_DIR
from freqmap.runtime import AdaptiveLowPass2

FREQMAP = Path(sys.executable).parent / "freqmap"
LOG = DATA_DIR / "examples" / "tj71f72_step_log.csv"


def _lateral_fit():
    x, y, m = np.meshgrid(np.linspace(0.185, 0.61, 6), np.linspace(0.134, 0.73, 6), [0.0, 200.0, 400.0, 600.0, 800.0],
                          indexing="ij")
    x, y, m = x.ravel(), y.ravel(), m.ravel()
    t = pd.DataFrame({"crane": "tj71f72", "lift_stroke_m": x, "jib_stroke_m": y, "tip_mass_kg": m,
                      "f1_hz": 1.0 + 0.3 * x - 0.2 * y - 0.0005 * m, "status": "ok"})
    return fit_surface(t)


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("slew")
    vertical = fit_surface(read_eigendata(REFERENCE_DIR / "thesis_appendix_a.csv"), crane="tj71f72")
    lateral = _lateral_fit()
    two = save_coeffs(coeffs_from_fits({"vertical": vertical, "lateral": lateral}, source_sha256="0" * 64,
                                       model={"dimension": "3d", "slew_angle_deg": 0.0}), d / "two.json")
    one = save_coeffs(coeffs_from_fit(vertical, source_sha256="0" * 64), d / "one.json")
    log = pd.read_csv(LOG)
    k = np.arange(len(log))
    log["joystick_slew_v"] = np.where(k < len(log) // 2, 4.0, -2.0)
    slew_log = d / "slew_log.csv"
    log.to_csv(slew_log, index=False)
    return {"two": two, "one": one, "slew_log": slew_log, "lateral": lateral, "dir": d}


def _run(*args):
    return subprocess.run([str(FREQMAP), "filter", *map(str, args)], capture_output=True, text=True)


@pytest.mark.slow
def test_slew_column_is_filtered_on_the_lateral_map(files):
    out = files["dir"] / "out.csv"
    r = _run(files["two"], files["slew_log"], "-o", out, "--json")
    assert r.returncode == 0, r.stderr
    summary = json.loads(r.stdout)
    res = pd.read_csv(out)
    log = pd.read_csv(files["slew_log"])
    for c in ("slew_valve_v", "f_lateral_hz", "omega_lateral_rad_s", "lateral_clamped"):
        assert c in res.columns
    # f_lat at the controller's pose and mass, from the fit (not the FrequencyMap); the mass is what it used
    inside = ~res["lateral_clamped"].to_numpy()
    s_e = log["extension_m"] if "extension_m" in log.columns else 0.0
    f_fit = _lateral_fit().evaluate(log["lift_stroke_m"].to_numpy(), log["jib_stroke_m"].to_numpy(),
                                    res["tip_mass_used_kg"].to_numpy(), s_e)
    assert inside.sum() > len(res) // 2
    np.testing.assert_allclose(res["f_lateral_hz"][inside], f_fit[inside], rtol=1e-12, atol=0)
    h = float(np.median(np.diff(log["time_s"])))
    lp = AdaptiveLowPass2(h, zeta=0.95, tuning=0.25)
    ref = [lp.step_omega(u, 0.25 * 2 * math.pi * f) for u, f in zip(log["joystick_slew_v"], res["f_lateral_hz"],
                                                                     strict=True)]
    np.testing.assert_allclose(res["slew_valve_v"], ref, rtol=0, atol=1e-12)
    assert summary["lateral_clamped_samples"] == int(res["lateral_clamped"].sum())
    assert summary["f_lateral_hz_range"] == [float(res["f_lateral_hz"].min()), float(res["f_lateral_hz"].max())]
    # lift and jib are as without the slew column (the same vertical map)
    plain = files["dir"] / "plain.csv"
    assert _run(files["two"], LOG, "-o", plain).returncode == 0
    p = pd.read_csv(plain)
    assert "slew_valve_v" not in p.columns
    for c in ("lift_valve_v", "jib_valve_v", "f1_hz"):
        np.testing.assert_array_equal(p[c], res[c])


def test_slew_column_needs_a_lateral_map(files):
    r = _run(files["one"], files["slew_log"], "-o", files["dir"] / "x.csv")
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1
    assert "joystick_slew_v" in r.stderr and "has: vertical" in r.stderr
    assert not (files["dir"] / "x.csv").exists()


def test_bad_slew_sample_names_row_and_column(files):
    log = pd.read_csv(files["slew_log"])
    log.loc[5, "joystick_slew_v"] = 30.0
    bad = files["dir"] / "bad.csv"
    log.to_csv(bad, index=False)
    r = _run(files["two"], bad, "-o", files["dir"] / "y.csv")
    assert r.returncode == 2 and "row 7, column 'joystick_slew_v' = 30.0" in r.stderr
    r = _run(files["two"], bad, "-o", files["dir"] / "y.csv", "--on-bad-sample", "hold")
    res = pd.read_csv(files["dir"] / "y.csv")
    assert r.returncode == 0 and res["bad_sample"].tolist()[5] and res["slew_valve_v"][5] == res["slew_valve_v"][4]
