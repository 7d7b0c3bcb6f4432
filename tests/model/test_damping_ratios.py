"""Damping ratios (freqmap.model.damping): the projected solve against the full complex solve, and the pairing.

The full solve (``method="full"``: every eigenvector of the 2N x 2N first-order matrix, eq. 3.10) is the
reference; the Ritz solve must give the same root to every lightly damped, well-paired mode and its ratio to
2e-4 absolute (measured at 200 random points per variant: <= 1.3e-4 on PATU 655, <= 5.5e-5 on the TJ cranes,
``freqmap bench damping``). The pairing test fails on the code before the assignment: the nearest-|s|
matching gave modes 5 and 6 of PATU 655 at this point the same ratio 0.2711.
"""

from __future__ import annotations

import numpy as np
import pytest

from freqmap.model import CraneModel, OperatingPoint, linearize_model, single_thread_blas, solve_static
from freqmap.model.damping import damped_modes
from freqmap.model.linear_system import linear_system, project
from freqmap.model.modes import lowest_eigenpairs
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
            r = damped_modes(M, K, D, V, om, method="ritz")
            f = damped_modes(M, K, D, V, om, method="full")
            light = (f.zeta < 0.3) & (f.mac >= 0.9)
            assert light[:2].all(), (name, p, f.zeta, f.mac)  # the two lowest modes are always well paired
            np.testing.assert_allclose(r.roots[light], f.roots[light], rtol=1e-3, err_msg=f"{name} {p}")
            assert np.max(np.abs(r.zeta - f.zeta)[light]) <= 2e-4, (name, p, r.zeta, f.zeta)
            assert np.array_equal(r.zeta >= 1.0, f.zeta >= 1.0) or not light.all(), (name, p)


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
        for method in ("ritz", "full"):
            dm = damped_modes(M, K, D, V, np.sqrt(lam), method=method)
            under = ~dm.overdamped
            roots = dm.roots[under]
            assert len(set(np.round(roots, 6).tolist())) == len(roots), (method, dm.roots)
            assert (dm.zeta[dm.overdamped] >= 1.0).all(), (method, dm.zeta)


def test_overdamped_single_degree_of_freedom():
    # m = 1, k = 100 (omega 10 rad/s), d = 60: zeta = 3, real roots -30 +- sqrt(800)
    for d, zeta in ((60.0, 3.0), (2.0, 0.1)):
        dm = damped_modes(np.eye(1), np.array([[100.0]]), np.array([[d]]), np.eye(1), np.array([10.0]),
                          method="full")
        assert abs(dm.zeta[0] - zeta) < 1e-12 and bool(dm.overdamped[0]) == (zeta >= 1)
