"""Damping ratios (freqmap.model.analysis.damping): the iterative and projected solves against the full complex solve,
and the pairing.

The full solve (``method="full"``: every eigenvector of the 2N x 2N first-order matrix, eq. 3.10) is the
reference; the iterative (``"ritz"``, the default) and projected solves must give the same root to every lightly
damped, well-paired mode and its ratio to 2e-4 absolute (measured at 200 random points per variant, both
methods alike: <= 2.6e-5 on PATU 655, <= 2.3e-5 on TJ71F72 and TJ71F100, 1.03e-4 on TJ71F72 (calibrated), where
the full solve's own mode-1 root is 0.1-0.3 % off the accurate omega_1 at 7 of the 200 points). The pairing test
fails on the code before the assignment: the nearest-|s| matching gave modes 5 and 6 of PATU 655 at this point
the same ratio 0.2711.
"""

from __future__ import annotations

import numpy as np
import pytest

from freqmap.model import CraneModel, OperatingPoint, linearize_model, single_thread_blas, solve_static
from freqmap.model.analysis.damping import damped_modes
from freqmap.model.analysis.linear_system import linear_system, project
from freqmap.model.analysis.modes import lowest_eigenpairs
from freqmap.variants import available_cranes, load_crane


def _reduced(model):
    M, K, D, N = linear_system(model, damped=True)
    sym = [project(model, N, A) for A in (M, K, D)]
    return [0.5 * (A + A.T) for A in sym]


@pytest.mark.parametrize("name", available_cranes())
def test_ritz_damping_matches_the_full_complex_solve(name, workspace_points):
    crane = load_crane(name)
    pts = workspace_points(crane, 10, seed=15)
    model = CraneModel(crane, None, pts[0])
    with single_thread_blas():
        for p in pts:
            model.set_point(p)
            solve_static(model)
            M, K, D = _reduced(model)
            lam, V = lowest_eigenpairs(K, M, 16)
            om = np.sqrt(np.maximum(lam, 0.0))
            f = damped_modes(M, K, D, V, om, method="full")
            light = (f.zeta < 0.3) & (f.mac >= 0.9)
            assert light[:2].all(), (name, p, f.zeta, f.mac)  # the two lowest modes are always well paired
            for method in ("ritz", "projected"):
                r = damped_modes(M, K, D, V, om, method=method)
                np.testing.assert_allclose(r.roots[light], f.roots[light], rtol=1e-3, err_msg=f"{name} {p} {method}")
                assert np.max(np.abs(r.zeta - f.zeta)[light]) <= 2e-4, (name, p, method, r.zeta, f.zeta)
                assert np.array_equal(r.zeta >= 1.0, f.zeta >= 1.0) or not light.all(), (name, p, method)


def test_assignment_pairs_each_root_once_where_nearest_modulus_reused_one(tj71f72):
    crane = load_crane("patu655")
    p = OperatingPoint(0.35558938294362163, 0.5302811223684374, 0.0, 228.6389028134924)
    r = linearize_model(CraneModel(crane, None, p), n_modes=10, damped=True)
    z = np.asarray(r.damping_ratios)
    # 93 and 129 Hz: the old matching gave both 0.2711; the 129 Hz mode is overdamped
    assert 90 < r.frequencies_hz[4] < 96 and 125 < r.frequencies_hz[5] < 133
    assert z[4] < 0.5 and z[5] >= 1.0 and len(set(z.tolist())) == len(z), z
    with single_thread_blas():
        model = CraneModel(crane, None, p)
        solve_static(model)
        M, K, D = _reduced(model)
        lam, V = lowest_eigenpairs(K, M, 16)
        for method in ("ritz", "projected", "full"):
            dm = damped_modes(M, K, D, V, np.sqrt(lam), method=method)
            under = ~dm.overdamped
            roots = dm.roots[under]
            assert len(set(np.round(roots, 6).tolist())) == len(roots), (method, dm.roots)
            assert (dm.zeta[dm.overdamped] >= 1.0).all(), (method, dm.zeta)


def test_overdamped_single_degree_of_freedom():
    # m = 1, k = 100 (omega 10 rad/s), d = 60: zeta = 3, real roots -30 +- sqrt(800); for one degree of freedom
    # the modal estimate of "ritz" is exact
    for method in ("full", "projected", "ritz"):
        for d, zeta in ((60.0, 3.0), (2.0, 0.1)):
            dm = damped_modes(np.eye(1), np.array([[100.0]]), np.array([[d]]), np.eye(1), np.array([10.0]),
                              method=method)
            assert abs(dm.zeta[0] - zeta) < 1e-12 and bool(dm.overdamped[0]) == (zeta >= 1), (method, d)


def test_two_coupled_modes_against_the_closed_form_quadratic():
    # two unit masses, K = diag(100, 400), D with coupling: the exact roots are the four roots of
    # det(s^2 I + s D + K) = 0, from numpy's polynomial roots (independent of both solvers)
    K = np.diag([100.0, 400.0])
    D = np.array([[0.4, 0.3], [0.3, 1.2]])
    # det = (s^2 + d11 s + k1)(s^2 + d22 s + k2) - d12^2 s^2
    det = np.polysub(np.polymul([1, D[0, 0], K[0, 0]], [1, D[1, 1], K[1, 1]]), [D[0, 1] ** 2, 0, 0])
    roots = np.roots(det)
    roots = roots[roots.imag > 0]
    roots = roots[np.argsort(roots.imag)]  # mode 1 (10 rad/s) first
    zeta_exact = -roots.real / np.abs(roots)
    dm = damped_modes(np.eye(2), K, D, np.eye(2), np.array([10.0, 20.0]), method="ritz")
    np.testing.assert_allclose(dm.roots, roots, rtol=1e-12)
    np.testing.assert_allclose(dm.zeta, zeta_exact, rtol=1e-12)
    assert (dm.mac > 0.99).all()


def test_ritz_falls_back_to_the_projected_solve_when_the_iteration_does_not_converge(monkeypatch, tj71f72):
    import freqmap.model.analysis.damping as damping

    model = CraneModel(load_crane("tj71f72"), None, OperatingPoint(0.33, 0.323, 0.0, 400.0))
    with single_thread_blas():
        solve_static(model)
        M, K, D = _reduced(model)
        lam, V = lowest_eigenpairs(K, M, 16)
        om = np.sqrt(lam)
        fast = damped_modes(M, K, D, V, om)
        assert np.isnan(fast.mac[fast.zeta >= damping.LIGHT_MODAL_ZETA]).all()  # heavy modes: modal estimate
        monkeypatch.setattr(damping, "RQI_MAX_ITERATIONS", 1)  # one iteration never meets RQI_TOL
        fell = damped_modes(M, K, D, V, om)
        proj = damped_modes(M, K, D, V, om, method="projected")
    np.testing.assert_array_equal(fell.zeta, proj.zeta)
    light = fast.zeta < 0.3
    assert np.max(np.abs(fast.zeta - proj.zeta)[light]) < 1e-6
