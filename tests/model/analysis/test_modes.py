"""The eigen solve (freqmap.model.analysis.modes.lowest_eigenpairs) against the dense scipy.linalg.eigh(K, M) and an
independent refined reference, on every shipped variant.

The dense solve of (K, M) is accurate to eps x lambda_max absolute; the stiff attachment springs make
lambda_max ~ 1e14 against lambda_1 ~ 400, so its f1 carries ~1e-6 relative round-off (and far more where an
element is very short). The reference here is inverse iteration whose residual is formed in long double
(iterative refinement): independent of both LAPACK solves.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sla

from freqmap.model import CraneModel, single_thread_blas, solve_static
from freqmap.model.analysis.linear_system import linear_system, project
from freqmap.model.analysis.modes import lowest_eigenpairs
from freqmap.variants import available_cranes, load_crane


def _refined_lambda(K, M, v, lam, iterations=3):
    """lambda of the eigenvector nearest ``v`` by inverse iteration with a long-double residual correction."""
    L = np.longdouble
    KL, ML = K.astype(L), M.astype(L)
    lu = sla.lu_factor(K - lam * M)
    for _ in range(iterations):
        b = M @ v
        y = sla.lu_solve(lu, b)
        for _ in range(3):
            r = ML @ v.astype(L) - KL @ y.astype(L) + L(lam) * (ML @ y.astype(L))
            y = y + sla.lu_solve(lu, np.asarray(r, dtype=float))
        v = y / np.linalg.norm(y)
        vl = v.astype(L)
        lam = float((vl @ (KL @ vl)) / (vl @ (ML @ vl)))
    return lam


@pytest.mark.parametrize("name", available_cranes())
def test_lowest_eigenpairs_agree_with_the_dense_eigh(name, workspace_points):
    crane = load_crane(name)
    pts = workspace_points(crane, 8, seed=3)
    model = CraneModel(crane, None, pts[0])
    with single_thread_blas():
        for p in pts:
            model.set_point(p)
            solve_static(model)
            M, K, _, N = linear_system(model, damped=False)
            Mr, Kr = project(model, N, M), project(model, N, K)
            lam, V = lowest_eigenpairs(Kr, Mr, 12)
            w, _ = sla.eigh(Kr, Mr)  # the dense solve of today's code
            assert lam.shape == (12,) and V.shape == (Kr.shape[0], 12)
            np.testing.assert_allclose(V.T @ Mr @ V, np.eye(12), atol=1e-9)
            # f1 and f2 (the lowest two are structural on every variant) within the dense solve's round-off
            np.testing.assert_allclose(np.sqrt(lam[:2]), np.sqrt(w[:2]), rtol=2e-5, err_msg=f"{name} {p}")
            np.testing.assert_allclose(np.sqrt(lam), np.sqrt(w[:12]), rtol=1e-4, err_msg=f"{name} {p}")
            ref = _refined_lambda(Kr, Mr, V[:, 0], lam[0])
            assert abs(np.sqrt(lam[0] / ref) - 1) < 1e-7, (name, p, lam[0], ref, w[0])


def test_dense_method_is_todays_solve(tj71f72):
    model = CraneModel(tj71f72)
    solve_static(model)
    M, K, _, N = linear_system(model, damped=False)
    Mr, Kr = project(model, N, M), project(model, N, K)
    lam, V = lowest_eigenpairs(Kr, Mr, 6, method="dense")
    with single_thread_blas():  # as lowest_eigenpairs: multi-threaded OpenBLAS rounds differently
        w, v = sla.eigh(Kr, Mr, driver="gvd", check_finite=False)
    assert np.array_equal(lam, w[:6]) and np.array_equal(V, v[:, :6])
    with pytest.raises(ValueError, match="eigen method"):
        lowest_eigenpairs(Kr, Mr, 6, method="lanczos")


def test_not_positive_definite_stiffness_falls_back_to_the_dense_solve():
    K = np.diag([-1.0, 4.0, 9.0])  # one unstable mode: no Cholesky of K
    lam, V = lowest_eigenpairs(K, np.eye(3), 2)
    np.testing.assert_allclose(lam, [-1.0, 4.0])
