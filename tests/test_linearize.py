"""Statics, eigen analysis and mode identification (freqmap.model.analysis) on the shipped variants."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
import pytest

from freqmap.errors import SolverError, ValidationError
from freqmap.model import CraneModel, OperatingPoint, bench_model, linearize, linearize_model, solve_static
from freqmap.variants import available_cranes, load_crane

REPO = Path(__file__).resolve().parent.parent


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


@pytest.mark.parametrize("path", ["load-stepping", "dynamic-settling"])
def test_fallback_paths_agree_with_static(tj71f72, path):
    pt = OperatingPoint(0.49, 0.417, 0.0, 200.0)
    ref = linearize_model(CraneModel(tj71f72, point=pt), damped=False)
    m = CraneModel(tj71f72, point=pt)
    r = linearize_model(m, damped=False, paths=(path,))
    assert r.diagnostics["static_path"] == path
    assert r.f1_hz == pytest.approx(ref.f1_hz, rel=1e-6)


def test_unconverged_state_raises(tj71f72):
    m = CraneModel(tj71f72, point=OperatingPoint(0.33, 0.3, 0.0, 0.0))
    from freqmap.model import analysis as lin

    old = lin.MAX_PRELOAD_ITERATIONS
    old_tol = lin.LENGTH_TOL_M
    try:
        lin.LENGTH_TOL_M = -1.0  # impossible: preload iteration never "converges"
        with pytest.raises(SolverError, match="static equilibrium failed"):
            solve_static(m, paths=("static",))
    finally:
        lin.MAX_PRELOAD_ITERATIONS = old
        lin.LENGTH_TOL_M = old_tol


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


def test_bench_model_reports(tj71f72):
    rows = bench_model(["tj71f72"], n_points=5)
    r = rows[0]
    print(r)
    assert r["dof"] > 40 and r["ms_per_point"] > 0 and r["ratio"] > 1
    assert set(r) >= {"crane", "ms_per_point", "dof", "eigh_ms", "ratio"}


def test_cli_linearize_json_plot_and_error(tmp_path):
    import json
    import subprocess
    import sys

    png = tmp_path / "mode.png"
    code = "from freqmap.cli.app import app; app()"
    out = subprocess.run([sys.executable, "-c", code, "linearize", "tj71f72", "--lift-stroke", "0.33",
                          "--jib-stroke", "0.323", "--mass", "400", "--modes", "3", "--json", "--plot", str(png)],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    d = json.loads(out.stdout)
    assert {"f1_hz", "frequencies_hz", "damping_ratios", "mode_label", "static_pressures_pa"} <= set(d)
    assert len(d["frequencies_hz"]) == 3 and png.stat().st_size > 1000
    bad = subprocess.run([sys.executable, "-c", code, "linearize", "tj71f72", "--lift-stroke", "0.9",
                          "--jib-stroke", "0.3"], capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1 and "lift_stroke_m" in bad.stderr


def test_cli_linearize_json_stays_valid_when_exudyn_prints_during_a_fallback():
    """A failing first static path makes Exudyn print its 'STATIC SOLVER FAILED' banner (its SolveStatic
    wrapper does); the linearisation layer keeps that off stdout, so --json stays one JSON document."""
    import json
    import subprocess
    import sys

    code = """
import sys
import freqmap.model.analysis as lin
calls = {"n": 0}
orig = lin._newton
def newton(mbs, sim):
    calls["n"] += 1
    if calls["n"] == 1:  # the first (locked) static solve: Exudyn's own wrapper with 1 iteration fails loudly
        old = sim.staticSolver.newton.maxIterations
        sim.staticSolver.newton.maxIterations = 1
        try:
            mbs.SolveStatic(sim)
        except Exception:
            pass
        finally:
            sim.staticSolver.newton.maxIterations = old
        return False, 1, float("nan")
    return orig(mbs, sim)
lin._newton = newton
from freqmap.cli.app import app
app()
"""
    args = ["linearize", "tj71f72", "--lift-stroke", "0.33", "--jib-stroke", "0.323", "--mass", "400", "--json"]
    out = subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert "SOLVER FAILED" not in out.stdout
    d = json.loads(out.stdout)
    assert d["diagnostics"]["static_path"] == "static"  # retried unlocked after the failed locked solve
    assert d["diagnostics"]["newton_iterations"] > 0 and d["f1_hz"] > 0
    # the same run without the suppression does print the banner (the test exercises real Exudyn output)
    loud = code.replace("from freqmap.cli.app import app", "import freqmap.model.build as fm\nimport exudyn as exu\n"
                        "class Loud:\n    def __enter__(self): exu.config.printToConsole = True\n"
                        "    def __exit__(self, *a): return False\n"
                        "fm.quiet_exudyn = lin.quiet_exudyn = Loud\nfrom freqmap.cli.app import app")
    out2 = subprocess.run([sys.executable, "-c", loud, *args], capture_output=True, text=True, timeout=120)
    assert "SOLVER FAILED" in out2.stdout


def test_patu655_statics_converge_at_the_roundoff_floor():
    """PATU 655: a 7 mm jib element (J2 to a lumped mass) puts the residual's round-off floor above 1e-2 N;
    Newton used to bounce there for 10-90 iterations and X 0.45, Y 0.39, m 200 failed. The tolerance now
    never goes below that floor: every point converges on the plain static path in a few iterations.
    (Modified Newton: 4-10 steps, of which at most 5 evaluate and factorise the Jacobian; the rest are
    residual-only.)"""
    from freqmap.model.analysis import STATIC_ABSOLUTE_TOL_N, _solver, static_absolute_tolerance_n

    c = load_crane("patu655")
    m = CraneModel(c, point=OperatingPoint(0.45, 0.39, 0.0, 200.0))
    assert static_absolute_tolerance_n(m) > STATIC_ABSOLUTE_TOL_N
    assert static_absolute_tolerance_n(CraneModel(load_crane("tj71f72"))) == STATIC_ABSOLUTE_TOL_N
    r = linearize_model(m, damped=False)
    assert r.diagnostics["static_path"] == "static" and r.diagnostics["newton_iterations"] <= 12
    assert _solver(m.mbs).it.newtonJacobiCount <= 6
    assert r.diagnostics["max_length_error_m"] < 1e-6 and 0.5 < r.f1_hz < 10
    for x in (0.03, 0.264, 0.5):
        for y in (0.00001, 0.39, 0.65):
            for mass in (0.0, 400.0):
                m.set_point(OperatingPoint(x, y, 0.0, mass))
                st = solve_static(m)
                assert st.path == "static" and st.newton_iterations <= 12, (x, y, mass, st)
                assert _solver(m.mbs).it.newtonJacobiCount <= 6, (x, y, mass, st)


def test_statics_hold_the_commanded_strokes_with_one_locked_solve(tj71f72):
    """The closed-valve preload is transferred from the locked solve without re-solving: the state is an
    equilibrium of the closed-valve model (residual below tolerance) at the commanded lengths."""
    import exudyn as exu

    from freqmap.model.analysis import _newton, _sim

    m = CraneModel(tj71f72, point=OperatingPoint(0.49, 0.59, 0.0, 600.0))
    st = solve_static(m)
    assert st.path == "static" and st.preload_iterations == 0 and st.max_length_error_m < 1e-6
    q = np.asarray(m.mbs.systemData.GetODE2Coordinates(configuration=exu.ConfigurationType.Current))
    ok, it, res = _newton(m.mbs, _sim())  # a further Newton solve of the closed-valve model: nothing to do
    q2 = np.asarray(m.mbs.systemData.GetODE2Coordinates(configuration=exu.ConfigurationType.Current))
    assert ok and it <= 1 and np.max(np.abs(q2 - q)) < 1e-7


def test_failed_modified_newton_is_repeated_with_full_newton(tj71f72, monkeypatch):
    """Statics use modified Newton; a solve it fails is repeated with full Newton from the same initial state:
    the result is bit-identical to a full-Newton solve, and the setting is restored afterwards."""
    import freqmap.model.analysis as lin

    pt = OperatingPoint(0.33, 0.32, 0.0, 400.0)
    newton = lin._sim().staticSolver.newton
    assert newton.useModifiedNewton
    newton.useModifiedNewton = False
    try:
        ref = linearize_model(CraneModel(tj71f72, point=pt), damped=False)
    finally:
        newton.useModifiedNewton = True
    orig = lin._solve_once
    calls = []

    def fail_modified(solver, mbs, sim):
        modified = sim.staticSolver.newton.useModifiedNewton
        calls.append(modified)
        return False if modified else orig(solver, mbs, sim)

    monkeypatch.setattr(lin, "_solve_once", fail_modified)
    r = linearize_model(CraneModel(tj71f72, point=pt), damped=False)
    assert calls[:2] == [True, False] and newton.useModifiedNewton
    assert r.diagnostics["static_path"] == "static"
    assert r.frequencies_hz == ref.frequencies_hz


@pytest.mark.parametrize("name", ["tj71f72", "tj71f100", "patu655"])
def test_cylinder_length_rates_match_a_central_difference(name):
    """The closed-form cylinder length change used by the energy shares (offset lugs on ANCF elements
    included) equals a central difference of Exudyn's own spring length, after a re-pose too
    (the re-pose rewrites the node reference coordinates)."""
    import exudyn as exu

    from freqmap.model import analysis as lin

    c = load_crane(name)
    (lx, hx), (ly, hy) = c.lift_cylinder.stroke_range_m, c.jib_cylinder.stroke_range_m
    model = CraneModel(c, point=OperatingPoint(lx, ly, 0.0, 0.0))
    cur = exu.ConfigurationType.Current
    for p in (OperatingPoint(lx, ly, 0.0, 0.0), OperatingPoint(0.3 * lx + 0.7 * hx, 0.6 * ly + 0.4 * hy, 0.0, 500.0)):
        model.set_point(p)
        solve_static(model)
        sd = model.mbs.systemData
        q = np.array(sd.GetODE2Coordinates(configuration=cur))
        phis = np.random.default_rng(3).standard_normal((q.size, 3))
        rates = lin._cylinder_length_rates(model, phis, q)
        h = 1e-5
        for j in range(phis.shape[1]):
            sd.SetODE2Coordinates(q + h * phis[:, j], configuration=cur)
            lp = {n: model.spring_length_m(n) for n in rates}
            sd.SetODE2Coordinates(q - h * phis[:, j], configuration=cur)
            lm = {n: model.spring_length_m(n) for n in rates}
            sd.SetODE2Coordinates(q, configuration=cur)
            for n in ("lift_cylinder", "jib_cylinder"):
                fd = (lp[n] - lm[n]) / (2 * h)  # truncation ~h^2, round-off ~1e-16/h
                np.testing.assert_allclose(rates[n][j], fd, rtol=1e-8, atol=1e-9, err_msg=f"{name} {p} {n}")


def test_energy_shares_of_verification_models():
    """Energy shares against the answer known without the model: a cantilever (no gravity) keeps all its
    strain energy in the beam; a closed-valve cylinder holding a (nearly rigid, EI 1e12 N m^2) arm keeps
    almost all of it in the cylinder (the arm's bending takes ~1e-5)."""
    from freqmap.model import modal_analysis
    from freqmap.model.build import CantileverModel, CylinderArmModel

    cant = CantileverModel(length_m=3.0, ei_n_m2=2.0e6, ea_n=4.0e8, mass_per_length_kg_m=20.0, tip_mass_kg=50.0,
                           n_elements=4)
    ma = modal_analysis(cant, n_modes=3, damped=False)
    for sh in ma["shares"]:
        assert sh["strain"]["beam"] == pytest.approx(1.0, abs=1e-9)
        assert sum(sh["kinetic"].values()) == pytest.approx(1.0, abs=1e-12)
    c = load_crane("tj71f72")
    arm = CylinderArmModel(c.lift_cylinder, c.hydraulics, 0.3, arm_length_m=3.0, cylinder_pin_m=0.6, mass_kg=500.0)
    solve_static(arm)
    ma = modal_analysis(arm, n_modes=2, damped=False)
    sh = ma["shares"][ma["f1_index"]]["strain"]
    assert sh["cylinder"] == pytest.approx(1.0, abs=1e-4)
    assert 0.0 < sh["arm"] < 1e-4


def test_mass_matrix_update_equals_exudyn_assembly():
    """The per-build mass matrix plus the tip mass equals Exudyn's own assembly bit for bit, across re-poses
    with other tip masses and a rebuild for another extension."""
    from freqmap.model import analysis as lin

    c = load_crane("tj71f100")
    model = CraneModel(c, point=OperatingPoint(0.3, 0.4, 0.0, 500.0))
    for p in (OperatingPoint(0.3, 0.4, 0.0, 500.0), OperatingPoint(0.35, 0.45, 0.0, 0.0),
              OperatingPoint(0.25, 0.3, 1.0, 1200.0), OperatingPoint(0.3, 0.35, 1.0, 80.0)):
        model.set_point(p)
        solve_static(model)
        M, *_ = lin.linear_system(model, damped=False)
        s, sim = lin._solver(model.mbs, "freqmap_linear_solver"), lin._sim_linear()
        s.InitializeSolver(model.mbs, sim)
        ref = lin._exudyn_mass_matrix(model.mbs, s, M.shape[0])
        s.FinalizeSolver(model.mbs, sim)
        assert np.array_equal(M, ref), p
    assert model.n_builds == 2
