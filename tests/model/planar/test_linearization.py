"""Statics, eigen analysis and mode identification at one operating point (freqmap.model.planar.linearization)."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
import pytest

from freqmap.errors import ValidationError
from freqmap.model import CraneModel, linearize
from freqmap.variants import available_cranes, load_crane

REPO = Path(__file__).resolve().parents[3]


def test_linearize_result_fields(tj71f72):
    r = linearize(tj71f72, 0.33, 0.323, 0.0, 400.0, n_modes=4)
    assert len(r.frequencies_hz) == 4 and len(r.damping_ratios) == 4
    assert r.f1_hz == r.frequencies_hz[r.mode_index]
    assert all(np.diff(r.frequencies_hz) >= 0)
    assert 0.0 < r.damping_ratios[r.mode_index] < 0.2  # Rayleigh + cylinder damping of the variant
    assert "lift-cylinder" in r.mode_label
    sh = r.energy_shares[r.mode_index]
    assert sum(sh["kinetic"].values()) == pytest.approx(1.0, abs=1e-9)
    assert sh["strain"]["lift_cylinder"] > 0.1
    assert set(r.static_pressures_pa) == {"lift_cylinder_p1_pa", "lift_cylinder_p2_pa", "jib_cylinder_p1_pa",
                                          "jib_cylinder_p2_pa"}
    assert 1e6 < r.static_pressures_pa["lift_cylinder_p1_pa"] < 4e7
    d = r.diagnostics
    assert d["static_path"] == "static" and d["residual_n"] < 1e-2 and d["n_dof"] < d["n_ode2"]
    assert r.mode_shapes.shape == (d["n_ode2"], 4)


def test_undamped_option(tj71f72):
    r = linearize(tj71f72, 0.33, 0.323, 0.0, 400.0, damped=False)
    assert all(z == 0.0 for z in r.damping_ratios)


def test_out_of_workspace_is_rejected(tj71f72):
    with pytest.raises(ValidationError, match="lift_stroke_m"):
        linearize(tj71f72, 0.9, 0.3, 0.0, 0.0)
    with pytest.raises(ValidationError, match="extension"):
        linearize(tj71f72, 0.33, 0.73, 1.0, 0.0)  # extension beyond -90 deg of jib


@pytest.mark.parametrize("name", available_cranes())
def test_trends_on_each_variant(name):
    """f1 falls with tip mass; all frequencies finite and positive; no point of a small grid fails."""
    c = load_crane(name)
    lx, hx = c.lift_cylinder.stroke_range_m
    ly, hy = c.jib_cylinder.stroke_range_m
    lm, hm = c.tip.tip_mass_range_kg
    le, he = c.extension.extension_range_m
    model = CraneModel(c)
    for x in (lx, hx):
        for y in (ly, 0.5 * (ly + hy), hy):
            f_prev = math.inf
            for m in (lm, 0.5 * (lm + hm), hm):
                r = linearize(c, x, y, 0.0, m, model=model, damped=False)
                f = np.array(r.frequencies_hz)
                assert np.all(np.isfinite(f)) and np.all(f > 0), (x, y, m)
                assert r.f1_hz < f_prev, (x, y, m)
                f_prev = r.f1_hz
    if he > le:  # extension lowers f1 (Appendix A, Figures A.1-A.3): longer reach, same mass
        y = 0.5 * (ly + hy)
        from freqmap.variants import kinematics as kin

        ys = kin.extension_jib_stroke_range_m(c)
        y = min(max(y, ys[0]), ys[1])
        f0 = linearize(c, 0.5 * (lx + hx), y, le, hm, damped=False).f1_hz
        f1 = linearize(c, 0.5 * (lx + hx), y, he, hm, damped=False).f1_hz
        assert f1 < f0


def _appendix_a_rows():
    p = REPO / "data" / "reference" / "thesis_appendix_a.csv"
    with open(p) as fh:
        rows = list(csv.DictReader(fh))
    return [(float(r["lift_stroke_m"]), float(r["jib_stroke_m"]), float(r["extension_m"]),
             float(r["tip_mass_kg"]), float(r["f1_hz"])) for r in rows if r["crane"] == "tj71f72"]


def test_tj71f72_against_appendix_a(tj71f72):
    """Print model f1 next to the thesis's 100 Appendix A values (calibration is a later issue).

    Asserted: sanity only (finite, 0.3..10 Hz, falls with mass at every pose).
    """
    rows = _appendix_a_rows()
    assert len(rows) == 100
    model = CraneModel(tj71f72)
    out = []
    for x, y, s, m, f_ref in rows:
        r = linearize(tj71f72, x, y, s, m, model=model, damped=False, check_workspace=False)
        out.append((x, y, m, f_ref, r.f1_hz, r.mode_label))
    print("\n  X [m]   Y [m]  m [kg]  thesis f1 [Hz]  model f1 [Hz]  diff [Hz]  mode")
    for x, y, m, fr, fm, lab in out:
        print(f"  {x:5.3f}  {y:5.3f}  {m:6.0f}  {fr:14.4f}  {fm:13.4f}  {fm - fr:+9.4f}  {lab}")
    d = np.array([o[4] - o[3] for o in out])
    rel = np.array([(o[4] - o[3]) / o[3] for o in out])
    print(f"  RMS difference {np.sqrt(np.mean(d**2)):.4f} Hz, max |difference| {np.max(np.abs(d)):.4f} Hz, "
          f"mean relative {np.mean(rel):+.3f}, max |relative| {np.max(np.abs(rel)):.3f}")
    fm = np.array([o[4] for o in out])
    assert np.all(np.isfinite(fm)) and np.all((fm > 0.3) & (fm < 10.0))
    by_pose = {}
    for x, y, m, _fr, f, _lab in out:
        by_pose.setdefault((x, y), []).append((m, f))
    for pose, lst in by_pose.items():
        lst.sort()
        assert all(b[1] < a[1] for a, b in zip(lst[:-1], lst[1:], strict=True)), pose


@pytest.mark.slow
def test_cli_linearize_json_plot_and_error(tmp_path):
    import json
    import subprocess
    import sys

    png = tmp_path / "mode.png"
    code = "from freqmap.cli.main import app; app()"
    out = subprocess.run([sys.executable, "-c", code, "linearize", "--crane", "tj71f72", "--lift-stroke", "0.33",
                          "--jib-stroke", "0.323", "--mass", "400", "--modes", "3", "--json", "--plot", str(png)],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    d = json.loads(out.stdout)
    assert {"f1_hz", "frequencies_hz", "damping_ratios", "mode_label", "static_pressures_pa"} <= set(d)
    assert len(d["frequencies_hz"]) == 3 and png.stat().st_size > 1000
    bad = subprocess.run([sys.executable, "-c", code, "linearize", "--crane", "tj71f72", "--lift-stroke", "0.9",
                          "--jib-stroke", "0.3"], capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1 and "lift_stroke_m" in bad.stderr


@pytest.mark.slow
def test_cli_linearize_json_stays_valid_when_exudyn_prints_during_a_fallback():
    """A failing first static path makes Exudyn print its 'STATIC SOLVER FAILED' banner (its SolveStatic
    wrapper does); the linearisation layer keeps that off stdout, so --json stays one JSON document."""
    import json
    import subprocess
    import sys

    code = """
import sys
import freqmap.model.analysis.statics as lin
calls = {"n": 0}
orig = lin._newton
def newton(model, sim):
    calls["n"] += 1
    if calls["n"] == 1:  # the first (locked) static solve: Exudyn's own wrapper with 1 iteration fails loudly
        old = sim.staticSolver.newton.maxIterations
        sim.staticSolver.newton.maxIterations = 1
        try:
            model.mbs.SolveStatic(sim)
        except Exception:
            pass
        finally:
            sim.staticSolver.newton.maxIterations = old
        return False, 1, float("nan")
    return orig(model, sim)
lin._newton = newton
from freqmap.cli.main import app
app()
"""
    args = ["linearize", "--crane", "tj71f72", "--lift-stroke", "0.33", "--jib-stroke", "0.323", "--mass", "400", "--json"]
    out = subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert "SOLVER FAILED" not in out.stdout
    d = json.loads(out.stdout)
    assert d["diagnostics"]["static_path"] == "static"  # retried unlocked after the failed locked solve
    assert d["diagnostics"]["newton_iterations"] > 0 and d["f1_hz"] > 0
    # the same run without the suppression does print the banner (the test exercises real Exudyn output)
    loud = code.replace("from freqmap.cli.main import app", "import freqmap.model.planar.build as fm\nimport freqmap.model.planar.linearization as li\nimport exudyn as exu\n"
                        "class Loud:\n    def __enter__(self): exu.config.printToConsole = True\n"
                        "    def __exit__(self, *a): return False\n"
                        "fm.quiet_exudyn = li.quiet_exudyn = lin.quiet_exudyn = Loud\nfrom freqmap.cli.main import app")
    out2 = subprocess.run([sys.executable, "-c", loud, *args], capture_output=True, text=True, timeout=120)
    assert "SOLVER FAILED" in out2.stdout
