"""Static equilibrium at the commanded strokes (freqmap.model.analysis.statics, tension_estimate)."""

from __future__ import annotations

import numpy as np
import pytest

from freqmap.errors import SolverError
from freqmap.model import CraneModel, Fidelity, OperatingPoint, linearize_model, solve_static
from freqmap.variants import available_cranes, load_crane
from freqmap.variants import kinematics as kin


@pytest.mark.parametrize("x,y,mass", [(0.185, 0.134, 0.0), (0.49, 0.59, 600.0), (0.61, 0.73, 800.0)])
def test_static_lift_cylinder_balances_gravity_moment(tj71f72, x, y, mass):
    c = tj71f72
    fid = Fidelity(boom_stiffness_factor=10.0, flexible_pillar=False)
    model = CraneModel(c, fid, OperatingPoint(x, y, 0.0, mass))
    r = linearize_model(model, n_modes=2, damped=False)
    p = kin.pose(c, x, y, 0.0)
    j1x = float(p.j1[0])
    g = 9.81
    m10 = model.mass_report()["lift_boom"]["j10_node_kg"]
    moment = g * ((c.lift_boom.mass_kg - m10) * (p.cm1[0] - j1x) + m10 * (p.j10[0] - j1x)
                  + c.jib_boom.mass_kg * (p.cm2[0] - j1x) + c.extension.mass_kg * (p.cm3[0] - j1x)
                  + mass * (p.j5[0] - j1x))
    arm = float(kin.lift_moment_arm_m(c, x))
    f_model = r.static_cylinder_forces_n["lift_cylinder"]
    print(f"X={x} Y={y} m={mass}: gravity moment/arm {moment / arm:.1f} N, model {f_model:.1f} N")
    assert f_model == pytest.approx(moment / arm, rel=5e-3)
    assert r.diagnostics["max_length_error_m"] < 1e-6
    # pressures follow from the forces by the stated split
    assert r.static_pressures_pa["lift_cylinder_p1_pa"] == pytest.approx(f_model / c.lift_cylinder.piston_area_m2)


def test_static_tension_estimate_is_close_to_the_solved_forces():
    """The rigid-body preload estimate (moment balances about J1/J2, J10 node balance) is within 2 % (+200 N)."""
    for name in available_cranes():
        c = load_crane(name)
        (lx, hx), (ly, hy) = c.lift_cylinder.stroke_range_m, c.jib_cylinder.stroke_range_m
        m = CraneModel(c)
        for x, y, mass in ((lx, hy, 0.0), (hx, ly, c.tip.tip_mass_range_kg[1]), (0.5 * (lx + hx), 0.5 * (ly + hy), 300.0)):
            m.set_point(OperatingPoint(x, y, 0.0, mass))
            est = m.static_tension_estimate_n()
            solve_static(m)
            for cyl in ("lift_cylinder", "jib_cylinder"):
                t = m.spring_tension_n(cyl)
                assert abs(est[cyl] - t) <= 0.02 * abs(t) + 200.0, (name, x, y, mass, cyl, est[cyl], t)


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
    from freqmap.model.analysis import statics as lin

    old = lin.MAX_PRELOAD_ITERATIONS
    old_tol = lin.LENGTH_TOL_M
    try:
        lin.LENGTH_TOL_M = -1.0  # impossible: preload iteration never "converges"
        with pytest.raises(SolverError, match="static equilibrium failed"):
            solve_static(m, paths=("static",))
    finally:
        lin.MAX_PRELOAD_ITERATIONS = old
        lin.LENGTH_TOL_M = old_tol


def test_patu655_statics_converge_at_the_roundoff_floor():
    """PATU 655: a 7 mm jib element (J2 to a lumped mass) puts the residual's round-off floor above 1e-2 N;
    Newton used to bounce there for 10-90 iterations and X 0.45, Y 0.39, m 200 failed. The tolerance now
    never goes below that floor: every point converges on the plain static path in a few iterations.
    (Modified Newton: 4-10 steps, of which at most 5 evaluate and factorise the Jacobian; the rest are
    residual-only.)"""
    from freqmap.model.analysis.statics import STATIC_ABSOLUTE_TOL_N, static_absolute_tolerance_n

    c = load_crane("patu655")
    m = CraneModel(c, point=OperatingPoint(0.45, 0.39, 0.0, 200.0))
    # >= and <= 15 iterations below: the 7 mm element is gone since optional stations keep a minimum gap
    # (beams.MIN_GAP_FRACTION), so the tolerance is 1e-2 N instead of the 0.15 N floor it forced; modified
    # Newton needs 1-2 more (residual-only) steps for that at two points, the Jacobian count stays <= 5
    assert static_absolute_tolerance_n(m) >= STATIC_ABSOLUTE_TOL_N
    assert static_absolute_tolerance_n(CraneModel(load_crane("tj71f72"))) == STATIC_ABSOLUTE_TOL_N
    r = linearize_model(m, damped=False)
    assert r.diagnostics["static_path"] == "static" and r.diagnostics["newton_iterations"] <= 15
    assert m.cache.static_solver.it.newtonJacobiCount <= 6
    assert r.diagnostics["max_length_error_m"] < 1e-6 and 0.5 < r.f1_hz < 10
    for x in (0.03, 0.264, 0.5):
        for y in (0.00001, 0.39, 0.65):
            for mass in (0.0, 400.0):
                m.set_point(OperatingPoint(x, y, 0.0, mass))
                st = solve_static(m)
                assert st.path == "static" and st.newton_iterations <= 15, (x, y, mass, st)
                assert m.cache.static_solver.it.newtonJacobiCount <= 6, (x, y, mass, st)


def test_statics_hold_the_commanded_strokes_with_one_locked_solve(tj71f72):
    """The closed-valve preload is transferred from the locked solve without re-solving: the state is an
    equilibrium of the closed-valve model (residual below tolerance) at the commanded lengths."""
    import exudyn as exu

    from freqmap.model.analysis.statics import _newton, _sim

    m = CraneModel(tj71f72, point=OperatingPoint(0.49, 0.59, 0.0, 600.0))
    st = solve_static(m)
    assert st.path == "static" and st.preload_iterations == 0 and st.max_length_error_m < 1e-6
    q = np.asarray(m.mbs.systemData.GetODE2Coordinates(configuration=exu.ConfigurationType.Current))
    ok, it, res = _newton(m, _sim())  # a further Newton solve of the closed-valve model: nothing to do
    q2 = np.asarray(m.mbs.systemData.GetODE2Coordinates(configuration=exu.ConfigurationType.Current))
    assert ok and it <= 1 and np.max(np.abs(q2 - q)) < 1e-7


def test_failed_modified_newton_is_repeated_with_full_newton(tj71f72, monkeypatch):
    """Statics use modified Newton; a solve it fails is repeated with full Newton from the same initial state:
    the result is bit-identical to a full-Newton solve, and the setting is restored afterwards."""
    import freqmap.model.analysis.statics as lin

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
