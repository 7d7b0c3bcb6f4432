"""Linearised equations of motion at the static state: M, K, D and the constraint nullspace (eq. 3.5-3.10).

The same computation as Exudyn's ``ComputeLinearizedSystem`` (static-solver Jacobians at the *initial*
state, SVD nullspace of the constraint Jacobian; docs/exudyn-notes.md, "Linearised system"), with a solver
object kept per system and the parts that do not change within a build computed once
(:class:`freqmap.model.core.interface.SystemCache`). The model's constraints are all linear (coincident-node
pins, fixed coordinates), so the projection into their nullspace is exact; every offset joint is a spring
whose Jacobian includes its geometric stiffness.
"""

from __future__ import annotations

import exudyn as exu
import numpy as np
import scipy.linalg as sla
import scipy.sparse as sparse

from freqmap.model.analysis.statics import static_solver_settings
from freqmap.model.core.interface import StructuralModel
from freqmap.model.core.quiet import quiet_exudyn

__all__ = ["SINGULAR_VALUE_TOL", "linear_system", "project"]

#: Singular values of the constraint Jacobian below this count as zero (Exudyn's singularValuesTolerance).
SINGULAR_VALUE_TOL = 1e-12

_SIM_LINEAR = None
_SIM_DAMPING = None


def _sim_linear() -> exu.SimulationSettings:
    """Settings of the linearisation: the exact tangent stiffness, all terms (one object per process)."""
    global _SIM_LINEAR
    if _SIM_LINEAR is None:
        _SIM_LINEAR = static_solver_settings()
    return _SIM_LINEAR


def _sim_damping() -> exu.SimulationSettings:
    """Settings of the velocity Jacobian D: without the derivative of the marker Jacobians, a term of the
    position Jacobian only (D bit-identical, ~15 us less per point; one object per process)."""
    global _SIM_DAMPING
    if _SIM_DAMPING is None:
        _SIM_DAMPING = static_solver_settings()
        _SIM_DAMPING.staticSolver.newton.numericalDifferentiation.jacobianConnectorDerivative = False
    return _SIM_DAMPING


def linear_system(model: StructuralModel, damped: bool = True) -> tuple[np.ndarray, np.ndarray,
                                                                          np.ndarray | None, np.ndarray]:
    """Full M [kg, kg m, ...], K [N/m, ...], D [N s/m, ...] at the current state and the constraint
    nullspace basis N (rows).

    The reduced matrices are N M N^T etc. (:func:`project`); full coordinates are N^T times reduced ones.
    The nullspace is kept while the constraint Jacobian is bit-for-bit unchanged (the model's constraints
    are linear: it changes only when the model is rebuilt). ``damped=False`` skips D (None).
    """
    mbs = model.mbs
    sim = _sim_linear()
    solver = model.cache.linear_solver
    with quiet_exudyn():
        solver.InitializeSolver(mbs, sim)
        n = solver.GetODE2size()
        n_ae = solver.GetAEsize()
        M = _mass_matrix(model, solver, n)
        solver.ComputeJacobianODE2RHS(mbs, scalarFactor_ODE2=-1, scalarFactor_ODE2_t=0, scalarFactor_ODE1=0)
        if n_ae:
            solver.ComputeJacobianAE(mbs, scalarFactor_ODE2=1., scalarFactor_ODE2_t=0., scalarFactor_ODE1=0.,
                                     velocityLevel=False)
        jac = np.asarray(solver.GetSystemJacobian())
        K = np.array(jac[0:n, 0:n])
        C = np.array(jac[0:n, n + solver.GetODE1size():]) if n_ae else None
        D = None
        if damped:  # the solver reads its settings when initialised: re-initialised with those of D
            solver.FinalizeSolver(mbs, sim)
            sim = _sim_damping()
            solver.InitializeSolver(mbs, sim)
            solver.ComputeJacobianODE2RHS(mbs, scalarFactor_ODE2=0, scalarFactor_ODE2_t=-1, scalarFactor_ODE1=0)
            D = np.array(np.asarray(solver.GetSystemJacobian())[0:n, 0:n])
        solver.FinalizeSolver(mbs, sim)
    if C is None or not C.size:
        return M, K, D, np.eye(n)
    cache = model.cache.nullspace
    if cache is None or cache[0].shape != C.shape or not np.array_equal(cache[0], C):
        U, sv, _ = sla.svd(C)
        nnz = int((np.abs(sv) > SINGULAR_VALUE_TOL).sum())
        N = np.ascontiguousarray(U[:, nnz:].T)
        cache = model.cache.nullspace = (C, N, sparse.csr_matrix(N))
    return M, K, D, cache[1]


def _exudyn_mass_matrix(mbs: exu.MainSystem, solver: exu.MainSolverStatic, n: int) -> np.ndarray:
    solver.ComputeMassMatrix(mbs)
    M = solver.GetSystemMassMatrix()  # a fresh array (n x n): no further copy needed
    if M.shape != (n, n):  # pragma: no cover - other Exudyn versions
        M = np.array(M[0:n, 0:n])
    return M


def _mass_matrix(model: StructuralModel, solver: exu.MainSolverStatic, n: int) -> np.ndarray:
    """Mass matrix [kg, kg m, ...] at the current operating point.

    A :class:`~freqmap.model.CraneModel`'s M changes between operating points only by the tip mass (the
    ANCF elements' and the other point masses' matrices are constant for a build): M = M_0 + m_tip on the
    tip node's x, y diagonal, M_0 assembled once per build by Exudyn with the tip mass set to zero. Same
    entries as Exudyn's assembly (``tests/model/analysis/test_linear_system.py``), without re-assembling ~1e4 of
    them. Models without ``tip_mass()``: Exudyn's assembly.
    """
    mbs = model.mbs
    tip = model.tip_mass()
    if tip is None:
        return _exudyn_mass_matrix(mbs, solver, n)
    obj, (ix, iy), m_tip = tip
    base = model.cache.mass_base
    if base is None or base.shape != (n, n):
        try:
            mbs.SetObjectParameter(obj, "mass", 0.0)
            base = model.cache.mass_base = _exudyn_mass_matrix(mbs, solver, n)
        finally:
            mbs.SetObjectParameter(obj, "mass", m_tip)
    M = base.copy()
    M[ix, ix] += m_tip
    M[iy, iy] += m_tip
    return M


def project(model: StructuralModel, N: np.ndarray, A: np.ndarray) -> np.ndarray:
    """N A N^T (a full-coordinate matrix into the constraint nullspace).

    With the cached nullspace as a sparse matrix (the pins and fixed coordinates touch few coordinates:
    ~120 of 97 x 106 entries are non-zero), ~4x faster than the dense product.
    """
    cache = model.cache.nullspace
    if cache is not None and cache[1] is N:
        Ns = cache[2]
        return np.asarray((Ns @ np.asarray(Ns @ A).T).T)
    return N @ A @ N.T
