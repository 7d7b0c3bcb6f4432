"""Damping ratios of the undamped modes: complex eigenvalues of M s^2 + D s + K (eq. 3.10), paired by assignment.

Two solvers of the damped problem, one pairing:

* ``method="ritz"`` (default): Rayleigh-Ritz of the quadratic problem on the basis [V, K^-1 D V] (V the
  returned undamped modes). The exact damped mode x satisfies K x = -(s^2 M + s D) x; with V spanning the
  K^-1 M x part, K^-1 D V is the quasi-static response of every other mode to the damping forces of the
  returned ones (the first correction of a projection onto V alone). The projected first-order matrix is
  4n x 4n instead of 2N x 2N (N ~ 93 DOF). Its error is second order in the damping coupling to the
  modes outside the basis: against the full solve |delta zeta| < 1e-6 on the shipped variants
  (``freqmap/bench/damping.py``, ``tests/model/test_damping.py``).
* ``method="full"``: the reference, the complex eigenvectors of the whole 2N x 2N first-order matrix
  [[0, I], [-M^-1 K, -M^-1 D]] (M by Cholesky).

Pairing: damped roots s (Im s >= 0; a complex pair counts once, real roots one by one) are assigned to the
undamped modes by :func:`scipy.optimize.linear_sum_assignment` on the cost 1 - MAC between the damped mode
shape and the undamped one (MAC = |v_i^T M x|^2 / (x^H M x), v_i M-normalised), not by the nearest |s|
(which gave two modes the same root). zeta = -Re(s)/|s| for a complex root. An overdamped mode has two real
roots s1, s2 of one shape; it is reported as zeta = -(s1 + s2) / (2 sqrt(s1 s2)) >= 1 (the single degree of
freedom identity s1 s2 = omega^2, s1 + s2 = -2 zeta omega), its second root taken from the unassigned real
roots of the best MAC; without a partner, zeta = -(s^2 + omega_i^2) / (2 omega_i s) >= 1 from the undamped
omega_i.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
from scipy.optimize import linear_sum_assignment

__all__ = ["DAMPING_METHODS", "MAC_MIN", "DampedModes", "damped_modes"]

#: Solvers of the damped problem (see the module docstring).
DAMPING_METHODS = ("ritz", "full")
#: A pairing with a lower MAC [-] is not trusted: the mode gets the modal estimate (:func:`_pair`).
MAC_MIN = 0.5
#: Roots with |Im s| below this share of |s| count as real (overdamped).
_REAL_TOL = 1e-9


@dataclass
class DampedModes:
    """Damped roots paired with the undamped modes.

    Attributes
    ----------
    zeta : ndarray
        Damping ratio [-] per undamped mode (>= 1 for an overdamped one; 0 for a rigid/zero mode).
    roots : ndarray
        The paired root s [rad/s] (complex; Im >= 0) per mode (NaN for a rigid/zero mode).
    mac : ndarray
        MAC [-] of the pairing per mode.
    overdamped : ndarray of bool
        Modes paired with real roots.
    """

    zeta: np.ndarray
    roots: np.ndarray
    mac: np.ndarray
    overdamped: np.ndarray


def _first_order_modes(Mq: np.ndarray | None, Kq: np.ndarray, Dq: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Roots s [rad/s] and displacement parts x of the eigenvectors of M s^2 + D s + K (eq. 3.10).

    ``Mq=None`` means M = I (a mass-normalised basis). Standard form [[0, I], [-M^-1 K, -M^-1 D]].
    """
    n = Kq.shape[0]
    A = np.zeros((2 * n, 2 * n))
    A[:n, n:] = np.eye(n)
    if Mq is None:
        A[n:, :n], A[n:, n:] = -Kq, -Dq
    else:
        c = sla.cho_factor(Mq, check_finite=False)
        A[n:, :n] = -sla.cho_solve(c, Kq, check_finite=False)
        A[n:, n:] = -sla.cho_solve(c, Dq, check_finite=False)
    s, X = sla.eig(A, check_finite=False, overwrite_a=True)
    return s, X[:n]


def _pair(s: np.ndarray, mac: np.ndarray, omega: np.ndarray, modal_d: np.ndarray) -> DampedModes:
    """Assignment of roots ``s`` (columns of ``mac``, modes x roots) to the modes of ``omega`` [rad/s].

    ``modal_d`` is v_i^T D v_i [1/s]: the modal estimate zeta = v_i^T D v_i / (2 omega_i) of a mode that no
    root matches (best MAC below ``MAC_MIN``: its roots lie in a cluster of mixed shapes, e.g. the slow
    roots near -1/beta of the stiffness-proportionally overdamped high modes).
    """
    n = len(omega)
    real = np.abs(s.imag) <= _REAL_TOL * np.maximum(np.abs(s), 1e-300)
    keep = np.flatnonzero(np.isfinite(s) & ((s.imag > 0) | real))
    s, mac = s[keep], mac[:, keep]
    zeta, roots = np.zeros(n), np.full(n, np.nan + 0j)
    best, over = np.zeros(n), np.zeros(n, dtype=bool)
    live = np.flatnonzero(omega > 0)
    rows, cols = linear_sum_assignment(1.0 - mac[live])
    taken = set(cols.tolist())
    for r, j in zip(live[rows], cols, strict=True):
        sj, w = s[j], omega[r]
        roots[r], best[r] = sj, mac[r, j]
        if mac[r, j] < MAC_MIN:
            zeta[r] = modal_d[r] / (2.0 * w)
            over[r] = zeta[r] >= 1.0
            continue
        if not real[keep[j]]:
            zeta[r] = -sj.real / abs(sj)
            continue
        over[r] = True
        partners = [k for k in np.argsort(-mac[r]) if real[keep[k]] and k not in taken and k != j]
        if partners and mac[r, partners[0]] > 0.5 * mac[r, j]:
            taken.add(int(partners[0]))
            s1, s2 = sj.real, s[partners[0]].real
            zeta[r] = -(s1 + s2) / (2.0 * np.sqrt(s1 * s2)) if s1 * s2 > 0 else np.inf
        else:
            zeta[r] = -(sj.real ** 2 + w * w) / (2.0 * w * sj.real) if sj.real < 0 else np.inf
    return DampedModes(zeta, roots, best, over)


def _mac(Xr: np.ndarray, MV: np.ndarray, Mx_diag: np.ndarray) -> np.ndarray:
    """MAC (modes x roots) from the products V^T M X and the norms x^H M x."""
    return np.abs(MV.T @ Xr) ** 2 / np.maximum(Mx_diag, 1e-300)


def damped_modes(M: np.ndarray, K: np.ndarray, D: np.ndarray, V: np.ndarray, omega: np.ndarray,
                 method: str = "ritz", K_factor: tuple | None = None) -> DampedModes:
    """Damping ratios of the undamped modes ``V`` (M-normalised columns, angular frequencies ``omega``).

    Parameters
    ----------
    M, K, D : ndarray
        Reduced mass [kg, ...], stiffness [N/m, ...] and damping [N s/m, ...] matrices (symmetric).
    V : ndarray
        (N, n) M-normalised undamped mode shapes.
    omega : ndarray
        Their angular frequencies [rad/s] (<= 0 for rigid/zero modes: not paired, zeta 0).
    method : {"ritz", "full"}
        Projected solve (default) or the full 2N x 2N reference (module docstring).
    K_factor : tuple, optional
        ``scipy.linalg.cho_factor(K)`` if already computed (``method="ritz"``).

    Returns
    -------
    DampedModes

    Raises
    ------
    ValueError
        For an unknown ``method``.
    numpy.linalg.LinAlgError
        If K (ritz) or M (full) is not positive definite.
    """
    MV = M @ V
    DV = D @ V
    modal_d = np.einsum("ij,ij->j", V, DV)
    if method == "full":
        s, X = _first_order_modes(M, K, D)
        return _pair(s, _mac(X, MV, np.einsum("ij,ij->j", X.conj(), M @ X).real), omega, modal_d)
    if method != "ritz":
        raise ValueError(f"damping method {method!r}: allowed {DAMPING_METHODS}")
    c = K_factor if K_factor is not None else sla.cho_factor(K, check_finite=False)
    # the correction directions K^-1 D V, M-orthogonal to V; their K-products follow from K Z = D V and
    # K V = M V diag(omega^2), so the stiff K (1e9-1e10 N/m springs) is never multiplied out
    Z = sla.cho_solve(c, DV, check_finite=False)
    C = MV.T @ Z
    Z -= V @ C
    KZ = DV - MV @ (omega[:, None] ** 2 * C)
    e, U = np.linalg.eigh(Z.T @ (M @ Z))
    ok = e > 1e-12 * max(float(e[-1]), 1e-300)
    T = U[:, ok] / np.sqrt(e[ok])
    B = np.hstack([V, Z @ T])
    KB = np.hstack([MV * omega ** 2, KZ @ T])
    Mb, Kb, Db = B.T @ (M @ B), B.T @ KB, B.T @ (D @ B)
    Mb, Kb, Db = 0.5 * (Mb + Mb.T), 0.5 * (Kb + Kb.T), 0.5 * (Db + Db.T)
    s, Q = _first_order_modes(Mb, Kb, Db)
    MbQ = Mb @ Q
    return _pair(s, _mac(Q, B.T @ MV, np.einsum("ij,ij->j", Q.conj(), MbQ).real), omega,
                 modal_d)
