"""The pure maths of the two-stage surface fit (Kovanen 2003, section 3.2.2, eq. 3.14-3.23).

Stage 1 (eq. 3.14-3.17): per tip mass, least squares over the strokes. Stage 2 (eq. 3.18-3.21): every
stage-1 coefficient across the masses. Evaluation (eq. 3.22), the extension slope (eq. 3.23) and the
leave-one-out residuals the glitch detector uses. Frequencies [Hz], strokes [m], masses [kg].
"""

from __future__ import annotations

import numpy as np

from freqmap.errors import ValidationError
from freqmap.fit.basis import Basis

__all__ = ["fit_stage1", "fit_stage2", "evaluate_surface", "fit_extension_slope", "loo_residuals"]


def fit_stage1(x: np.ndarray, y: np.ndarray, f: np.ndarray, basis: Basis) -> np.ndarray:
    """Least-squares stage-1 coefficients ``c_i = p_i \\ R_i`` (eq. 3.17) for one mass.

    Parameters
    ----------
    x, y : ndarray
        Lift and jib cylinder strokes [m].
    f : ndarray
        Simulated lowest natural frequencies [Hz].
    basis : Basis
        Stage-1 basis (eq. 3.16 for ``thesis-quadratic``).

    Returns
    -------
    ndarray
        Coefficients, shape (n_stage1,).
    """
    p = basis.design(x, y)  # eq. 3.16
    c, _, rank, _ = np.linalg.lstsq(p, f, rcond=None)  # eq. 3.17
    if rank < basis.size:
        raise ValidationError(
            f"stage-1 design matrix is rank deficient ({rank} < {basis.size} terms of {basis.name!r}); "
            "the strokes do not span the basis"
        )
    return c


def fit_stage2(masses_kg: np.ndarray, c: np.ndarray, basis: Basis, m_offset_kg: float) -> np.ndarray:
    """Stage-2 matrix ``a = M \\ C`` (eq. 3.20) from per-mass coefficients C (eq. 3.21).

    Parameters
    ----------
    masses_kg : ndarray
        Tip masses [kg], shape (n_masses,).
    c : ndarray
        Stage-1 coefficients, shape (n_masses, n_stage1).
    basis : Basis
        Stage-2 basis evaluated at ``m_e = m + m_offset_kg`` (eq. 3.18/3.19).
    m_offset_kg : float
        Mass offset [kg].

    Returns
    -------
    ndarray
        Matrix ``a``, shape (n_stage2, n_stage1).
    """
    mm = basis.design(np.asarray(masses_kg, float) + m_offset_kg)  # eq. 3.19
    scale = np.max(np.abs(mm), axis=0)  # equilibrate: 1/m_e and m_e^2 differ by ~1e8 in size
    scale[scale == 0] = 1.0
    a, _, rank, _ = np.linalg.lstsq(mm / scale, c, rcond=None)  # eq. 3.20
    a = a / scale[:, None]
    if rank < basis.size:
        raise ValidationError(f"stage-2 design matrix is rank deficient ({rank} < {basis.size} terms)")
    return a


def evaluate_surface(a, stage1: Basis, stage2: Basis, m_offset_kg: float, x, y, m) -> np.ndarray:
    """``F(X, Y, m) = p(X, Y) . (M(m_e) a)`` [Hz] (eq. 3.22), no extension term, no clamping."""
    x, y, m = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (x, y, m)))
    shape = x.shape
    p = stage1.design(x.ravel(), y.ravel())
    mm = stage2.design(m.ravel() + m_offset_kg)
    return np.einsum("ij,ij->i", p, mm @ a).reshape(shape)


def fit_extension_slope(df_hz: np.ndarray, s_e_m: np.ndarray) -> float:
    """Least-squares ``k_E`` [Hz/m] of eq. 3.23 from ``df = F(X, Y, m) - f1`` at extensions ``s_e``."""
    s = np.asarray(s_e_m, float)
    return float(np.dot(s, df_hz) / np.dot(s, s))


def loo_residuals(x: np.ndarray, y: np.ndarray, f: np.ndarray, basis: Basis) -> tuple[np.ndarray, np.ndarray]:
    """Deleted and standardized residuals of one stage-1 surface [Hz].

    Returns ``(d, t)`` with the deleted (leave-one-out) residual ``d_i = r_i / (1 - h_ii)`` -- the
    prediction error of point i from the surface fitted without it -- and the standardized residual
    ``t_i = r_i / sqrt(1 - h_ii)``, which has the same variance at every point (``r = fitted - simulated``,
    ``h`` the leverages). A corner point has high leverage and pulls the surface towards itself; ``t``
    undoes that without inflating the noise at corners.
    """
    p = basis.design(x, y)
    c, *_ = np.linalg.lstsq(p, f, rcond=None)
    q, _ = np.linalg.qr(p)
    h = np.clip(np.einsum("ij,ij->i", q, q), 0.0, 1.0)
    r = p @ c - f
    ok = h < 1.0 - 1e-9
    one_minus = np.where(ok, 1.0 - h, 1.0)
    return np.where(ok, r / one_minus, 0.0), np.where(ok, r / np.sqrt(one_minus), 0.0)
