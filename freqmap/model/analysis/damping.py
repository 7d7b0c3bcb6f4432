"""Damping ratios of the undamped modes: complex eigenvalues of M s^2 + D s + K (eq. 3.10), paired by assignment.

Three solvers of the damped problem:

* ``method="ritz"`` (default): the lightly damped modes by Rayleigh quotient iteration on a small Ritz
  basis, the heavily damped ones by their modal (first-order perturbation) estimate. A mode is *light* when
  its modal estimate zeta_i = v_i^T D v_i / (2 omega_i) is below ``LIGHT_MODAL_ZETA`` (1.0; on the shipped
  variants every well-paired mode whose exact zeta is below 0.3 has a modal estimate below 0.43). The basis is
  [V, K^-1 D V_L, (K^-1 D)^2 V_L] (V all undamped modes, V_L the light ones): the exact damped mode x of a
  light mode satisfies K x = -(s^2 M + s D) x, so V spans its K^-1 M x part and the two Krylov blocks of
  K^-1 D its damping correction to second order; of V only the modes up to ``RITZ_EXTRA_MODES`` above the
  highest light one enter (the higher ones act through the K^-1 D blocks). On that basis (M-orthonormal,
  ~8 + 2 x 5 columns) each light root is found by the two-sided (complex-symmetric) nonlinear Rayleigh
  quotient iteration: y = Q(s)^-1 Q'(s) x, then s solves x^T Q(s) x = 0 (cubic convergence: 2-3 iterations
  from the modal estimate on the TJ variants, 3-8 on PATU 655), all light modes at once in one batched
  solve. A root belongs to its mode when the iteration converged, the root is underdamped, and its MAC with
  that mode is at least ``MAC_MIN`` (then no other mode's MAC is larger). A light mode whose iteration ended
  on another mode's root keeps its modal estimate if that is at least ``STRICT_MODAL_ZETA``; below it, or
  when the iteration did not converge or two modes found the same root, the whole point falls back to
  ``"projected"`` (over 200 random points: 23-31 % of the PATU 655 points, whose modes 3-5 couple strongly
  through the cylinder dampers, and 0-0.5 % of the TJ points). Heavily damped modes (modal estimate >= 1)
  keep the modal estimate (``mac`` NaN): their exact ratios differ from it by a median 4-7 % (90th
  percentile ~20 %); no accuracy is claimed for them.
  Against the full solve over 200 random points per variant |delta zeta| <= 2.6e-5 for the modes with
  zeta < 0.3 and MAC >= 0.9 (1.03e-4 on TJ71F72 (calibrated): the full solve's error, below), equal to
  ``"projected"`` (``tests/model/analysis/test_damping_ratios.py``; docs/exudyn-notes.md, "Damping ratios"). Against
  the exact roots (Rayleigh quotient iteration on the whole 2N problem from each result) the TJ ratios are
  within 6e-7: the full solve's own error is the larger one. ``n_wanted`` limits the light modes to the
  first ones (a sweep keeps six); ``fallback_modes`` supplies more undamped modes where the basis or the
  projected fallback needs them, so the caller can solve only the modes it returns.
* ``method="projected"``: Rayleigh-Ritz of the quadratic problem on the basis [V, K^-1 D V] (V the
  returned undamped modes): every root of the projected first-order matrix (4n x 4n instead of 2N x 2N,
  N ~ 93 DOF), paired by the assignment below. The ``"ritz"`` method before issue 15's second round.
* ``method="full"``: the reference, the complex eigenvectors of the whole 2N x 2N first-order matrix
  [[0, I], [-M^-1 K, -M^-1 D]] (M by Cholesky). Its roots carry the stiff springs' round-off: at ~4 % of
  the TJ71F72 (calibrated) points its mode-1 root lies 0.1-0.3 % off the accurate undamped omega_1 (zeta
  off by up to 1e-4), where the projected solves agree with omega_1.

Pairing (``"projected"``, ``"full"``): damped roots s (Im s >= 0; a complex pair counts once, real roots one
by one) are assigned to the undamped modes by :func:`scipy.optimize.linear_sum_assignment` on the cost
1 - MAC between the damped mode shape and the undamped one (MAC = |v_i^T M x|^2 / (x^H M x), v_i
M-normalised), not by the nearest |s|
(which gave two modes the same root). zeta = -Re(s)/|s| for a complex root. An overdamped mode has two real
roots s1, s2 of one shape; it is reported as zeta = -(s1 + s2) / (2 sqrt(s1 s2)) >= 1 (the single degree of
freedom identity s1 s2 = omega^2, s1 + s2 = -2 zeta omega), its second root taken from the unassigned real
roots of the best MAC; without a partner, zeta = -(s^2 + omega_i^2) / (2 omega_i s) >= 1 from the undamped
omega_i.
"""

from __future__ import annotations

import cmath
import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
from scipy.linalg import lapack
from scipy.optimize import linear_sum_assignment

__all__ = ["DAMPING_METHODS", "LIGHT_MODAL_ZETA", "MAC_MIN", "RITZ_EXTRA_MODES", "RQI_MAX_ITERATIONS", "RQI_TOL",
           "STRICT_MODAL_ZETA", "DampedModes", "damped_modes"]

#: Solvers of the damped problem (see the module docstring).
DAMPING_METHODS = ("ritz", "projected", "full")
#: Modes with a modal estimate v^T D v / (2 omega) [-] below this are solved by the iteration (``"ritz"``).
LIGHT_MODAL_ZETA = 1.0
#: A light mode below this modal estimate [-] whose iteration ends on another mode's root sends the point to
#: ``"projected"`` (above it, the mode keeps its modal estimate).
STRICT_MODAL_ZETA = 0.6
#: Undamped modes above the highest light one that enter the iteration's Ritz basis (the higher ones act
#: through the K^-1 D blocks, which hold their quasi-static response).
RITZ_EXTRA_MODES = 3
#: Iterations of the Rayleigh quotient iteration before the point falls back to ``"projected"``.
RQI_MAX_ITERATIONS = 8
#: Converged when every light root moved by less than this share of |s| [-] in the last iteration. The step of
#: an iteration bounds the error of the root before it, and the convergence is cubic, so the root after it is
#: exact to ~(1e-4)^3: over 1200 random points of the six variants zeta moved by <= 8e-11 against a 1e-12
#: tolerance, which took one iteration more (1e-3 let a PATU 655 mode accept another mode's root).
RQI_TOL = 1e-4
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


def _cho_solve(c: tuple, B: np.ndarray) -> np.ndarray:
    """K^-1 B from the Cholesky factor ``c`` = (factor, lower) (LAPACK potrs: the scipy wrapper's checks cost
    ~10 us per call at this size)."""
    X, info = lapack.dpotrs(c[0], B, lower=int(c[1]))
    if info:  # pragma: no cover - a malformed factor
        raise np.linalg.LinAlgError(f"potrs info {info}")
    return X


def _light_basis(M: np.ndarray, D: np.ndarray, V: np.ndarray, omega: np.ndarray, MV: np.ndarray,
                 DV: np.ndarray, Dv: np.ndarray, light: np.ndarray, c: tuple) -> tuple[np.ndarray, np.ndarray]:
    """Projected stiffness Kb and damping Db on the M-orthonormal basis [V, W], W spanning K^-1 D V_L and
    (K^-1 D)^2 V_L (M-orthogonal to V; the projected mass is the identity).

    The K-products follow from K Z1 = D V_L, K Z2 = D Z1 and K V = M V diag(omega^2), so the stiff K
    (1e9-1e10 N/m springs) is never multiplied out. ``Dv`` = V^T D V (symmetric).
    """
    n = M.shape[0]
    Z1 = _cho_solve(c, DV[:, light])
    DZ1 = D @ Z1
    k2 = 2 * light.size
    # [Z; K Z] stacked, so that each M-orthogonalisation pass against V is one product: K V C = M V Omega^2 C
    ZK = np.empty((2 * n, k2))
    ZK[:n, :light.size], ZK[:n, light.size:] = Z1, _cho_solve(c, DZ1)
    ZK[n:, :light.size], ZK[n:, light.size:] = DV[:, light], DZ1
    P = np.empty((2 * n, V.shape[1]))
    P[:n] = V
    np.multiply(MV, omega * omega, out=P[n:])
    for _ in range(2):  # M-orthogonal to V (twice: Z1 is mostly beta v_L, the stiffness-proportional part)
        ZK -= P @ (MV.T @ ZK[:n])
    Z = ZK[:n]
    e, U = np.linalg.eigh(Z.T @ (M @ Z))
    ok = e > 1e-12 * max(float(e[-1]), 1e-300)
    WK = ZK @ (U[:, ok] / np.sqrt(e[ok]))
    W, KW = WK[:n], WK[n:]
    nv, k = V.shape[1], W.shape[1]
    Kb = np.zeros((nv + k, nv + k))
    Kb.flat[:nv * (nv + k + 1):nv + k + 1] = omega * omega
    Kw = W.T @ KW
    Kb[nv:, nv:] = 0.5 * (Kw + Kw.T)
    Db = np.empty((nv + k, nv + k))
    Db[:nv, :nv] = Dv
    Db[nv:, :nv] = W.T @ DV
    Db[:nv, nv:] = Db[nv:, :nv].T
    Dw = W.T @ (D @ W)
    Db[nv:, nv:] = 0.5 * (Dw + Dw.T)
    return Kb, Db


def _rqi(Kb: np.ndarray, Db: np.ndarray, light: np.ndarray, s: np.ndarray) -> tuple[np.ndarray, np.ndarray,
                                                                                      bool]:
    """Two-sided nonlinear Rayleigh quotient iteration for the roots of (s^2 I + s Db + Kb) x = 0 (all light
    modes at once), started from the unit vectors of the ``light`` modes and the roots ``s``.

    Returns the roots (a list), the vectors (rows, scaled to a unit own component) and whether every root
    converged (``RQI_TOL``; False also when Q(s) came out exactly singular).
    """
    m, r = len(light), Kb.shape[0]
    X = np.zeros((m, r), complex)
    own = (np.arange(m), light)
    X[own] = 1.0
    # [I, Db, Kb] as one operand: Q(s) = [s^2, s, 1] . [I; Db; Kb] for every mode in one product, and
    # x [I, Db, Kb] gives x, Db x and Kb x (the quadratic's coefficients) in another; a handful of modes
    # per point make numpy's per-call cost, not the arithmetic, the price, so the loop has ~10 calls
    IDK = np.empty((3, r, r), complex)
    IDK[0], IDK[1], IDK[2] = np.eye(r), Db, Kb
    IDK2 = IDK.reshape(3, r * r)
    IDKh = np.concatenate(IDK, axis=1)  # (r, 3r)
    XD = Db[light].astype(complex)
    sl = s.tolist()
    done = False
    S = np.empty((m, 3), complex)
    S[:, 2] = 1.0
    for _ in range(RQI_MAX_ITERATIONS):
        sv = np.array(sl)
        S[:, 0], S[:, 1] = sv * sv, sv
        Q = (S @ IDK2).reshape(m, r, r)
        XD += (2.0 * sv)[:, None] * X  # Q'(s) x = (2 s I + Db) x
        try:
            Y = np.linalg.solve(Q, XD[:, :, None])[:, :, 0]  # y = Q(s)^-1 Q'(s) x
        except np.linalg.LinAlgError:  # Q(s) exactly singular: s is a root, but x is unknown (fall back)
            break
        # scaled to a unit own component (the Rayleigh functional is scale-free; _ritz normalises the MACs)
        X = Y / Y[own][:, None]
        XIDK = X @ IDKh
        XD = XIDK[:, r:2 * r]
        abc = np.einsum("mkr,mr->mk", XIDK.reshape(m, 3, r), X).tolist()
        # x^T Q(s) x = a s^2 + b s + c = 0: the root nearest the previous s (scalar maths: m values)
        converged = True
        for i, (a, b, c) in enumerate(abc):
            disc = cmath.sqrt(b * b - 4.0 * a * c)
            r1, r2 = (-b + disc) / (2.0 * a), (-b - disc) / (2.0 * a)
            si = sl[i]
            sn = r1 if abs(r1 - si) <= abs(r2 - si) else r2
            converged = converged and abs(sn - si) <= RQI_TOL * abs(sn)
            sl[i] = sn
        if converged:
            done = True
            break
    return sl, X, done


def _modal_estimates(omega: np.ndarray, d: np.ndarray) -> tuple[list, list]:
    """Modal (first-order) estimates zeta_i = d_i / (2 omega_i) [-] and their roots [rad/s] (plain floats: a
    dozen modes); rigid/zero modes (omega <= 0): zeta 0, root NaN."""
    zeta, roots = [], []
    for w, di in zip(omega.tolist(), d.tolist(), strict=True):
        if w <= 0.0:
            zeta.append(0.0)
            roots.append(complex(math.nan, math.nan))
            continue
        z = di / (2.0 * w)
        zeta.append(z)
        roots.append(complex(-z * w, w * math.sqrt(1.0 - z * z)) if z < 1.0
                     else complex(w * (-z + math.sqrt(z * z - 1.0)), 0.0))
    return zeta, roots


def _ritz(M: np.ndarray, D: np.ndarray, V: np.ndarray, omega: np.ndarray, c: tuple, n_wanted: int,
          more_modes=None) -> DampedModes | None:
    """The ``"ritz"`` method (module docstring) for the first ``n_wanted`` modes, ``c`` the Cholesky factor of
    K; None where a light root is not accepted (fall back). ``more_modes()`` supplies more undamped modes where
    the basis needs more than ``V`` has (RITZ_EXTRA_MODES above the highest light one).

    The bookkeeping of the handful of light modes is scalar Python: numpy's per-call cost on arrays of ~5
    values is larger than the arithmetic.
    """
    n = V.shape[1]
    DV = D @ V
    zeta, roots = _modal_estimates(omega, np.einsum("ij,ij->j", V, DV))
    mac = [math.nan if w > 0.0 else 0.0 for w in omega.tolist()]
    light = [i for i in range(min(n_wanted, n)) if omega[i] > 0 and zeta[i] < LIGHT_MODAL_ZETA]
    if light:
        nv = min(M.shape[0], light[-1] + 1 + RITZ_EXTRA_MODES)
        if nv > V.shape[1] and more_modes is not None:
            V, omega = more_modes()
            DV = D @ V
        nv = min(V.shape[1], nv)
        Vn, DVn = V[:, :nv], DV[:, :nv]
        Dv = Vn.T @ DVn
        li = np.array(light)
        Kb, Db = _light_basis(M, D, Vn, omega[:nv], M @ Vn, DVn, 0.5 * (Dv + Dv.T), li, c)
        s, X, done = _rqi(Kb, Db, li, np.array([roots[i] for i in light]))
        if not done:
            return None
        A = X.real ** 2 + X.imag ** 2
        # MAC with the undamped modes: |x_j|^2 / |x|^2 (the basis is M-orthonormal, its first nv are the modes)
        mx = A[:, :nv] / A.sum(axis=1)[:, None]
        best, own = np.argmax(mx, axis=1).tolist(), mx[np.arange(len(light)), li].tolist()
        scale = max(abs(v) for v in s)
        taken = set()
        for i, si, bi, oi in zip(light, s, best, own, strict=True):
            si = si.conjugate() if si.imag < 0 else si
            # a root is this mode's when its MAC with this mode is at least MAC_MIN (0.5: then no other mode's
            # is larger, the MACs with M-orthonormal modes sum to <= 1); a mode whose iteration ended on another
            # mode's root keeps its modal estimate (as the assignment does below MAC_MIN) unless it is lighter
            # than STRICT_MODAL_ZETA (then the point falls back)
            if bi == i and oi >= MAC_MIN and si.imag > _REAL_TOL * abs(si):
                key = (round(si.real / scale, 9), round(si.imag / scale, 9))
                if key in taken:  # two modes found the same root
                    return None
                taken.add(key)
                zeta[i], roots[i], mac[i] = -si.real / abs(si), si, oi
            elif zeta[i] < STRICT_MODAL_ZETA:
                return None
    z = np.array(zeta[:n])
    return DampedModes(z, np.array(roots[:n]), np.array(mac[:n]), z >= 1.0)


def _projected(M: np.ndarray, D: np.ndarray, V: np.ndarray, omega: np.ndarray, c: tuple) -> DampedModes:
    """The ``"projected"`` method: every root of the projection onto [V, K^-1 D V], paired (module docstring);
    ``c`` the Cholesky factor of K."""
    MV = M @ V
    DV = D @ V
    modal_d = np.einsum("ij,ij->j", V, DV)
    # the correction directions K^-1 D V, M-orthogonal to V; their K-products follow from K Z = D V and
    # K V = M V diag(omega^2), so the stiff K (1e9-1e10 N/m springs) is never multiplied out
    Z = _cho_solve(c, DV)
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
    return _pair(s, _mac(Q, B.T @ MV, np.einsum("ij,ij->j", Q.conj(), MbQ).real), omega, modal_d)


def _first(out: DampedModes, n_wanted: int | None) -> DampedModes:
    """``out`` with the modes from ``n_wanted`` on marked not computed (NaN ratio, root and MAC)."""
    if n_wanted is not None and n_wanted < out.zeta.size:
        out.zeta[n_wanted:], out.roots[n_wanted:], out.mac[n_wanted:] = np.nan, np.nan, np.nan
        out.overdamped[n_wanted:] = False
    return out


def damped_modes(M: np.ndarray, K: np.ndarray, D: np.ndarray, V: np.ndarray, omega: np.ndarray,
                 method: str = "ritz", K_factor: tuple | None = None, n_wanted: int | None = None,
                 fallback_modes=None) -> DampedModes:
    """Damping ratios of the undamped modes ``V`` (M-normalised columns, angular frequencies ``omega``).

    Parameters
    ----------
    M, K, D : ndarray
        Reduced mass [kg, ...], stiffness [N/m, ...] and damping [N s/m, ...] matrices (symmetric).
    V : ndarray
        (N, n) M-normalised undamped mode shapes.
    omega : ndarray
        Their angular frequencies [rad/s] (<= 0 for rigid/zero modes: not paired, zeta 0).
    method : {"ritz", "projected", "full"}
        Iterative solve of the light modes (default), projected solve, or the full 2N x 2N reference
        (module docstring).
    K_factor : tuple, optional
        ``scipy.linalg.cho_factor(K)`` (or LAPACK potrf's lower factor as ``(L, True)``) if already computed
        (``"ritz"``, ``"projected"``).
    n_wanted : int, optional
        Ratios of the first ``n_wanted`` modes only; the others are NaN (not computed). The remaining modes
        of ``V`` still enter the bases. Default: all.
    fallback_modes : callable, optional
        ``fallback_modes()`` -> (V, omega) with more modes (the first ones those of ``V``), called where
        ``"ritz"`` needs them: a Ritz basis with more modes than ``V`` has, or the projected fallback, whose
        pairing of strongly coupled modes needs the higher ones; default: ``V`` and ``omega`` only.

    Returns
    -------
    DampedModes
        For ``"ritz"``, ``mac`` is NaN for the heavily damped modes (modal estimate, not paired).

    Raises
    ------
    ValueError
        For an unknown ``method``.
    numpy.linalg.LinAlgError
        If K (ritz, projected) or M (full) is not positive definite.
    """
    if method == "full":
        MV = M @ V
        s, X = _first_order_modes(M, K, D)
        return _first(_pair(s, _mac(X, MV, np.einsum("ij,ij->j", X.conj(), M @ X).real), omega,
                            np.einsum("ij,ij->j", V, D @ V)), n_wanted)
    if method not in DAMPING_METHODS:
        raise ValueError(f"damping method {method!r}: allowed {DAMPING_METHODS}")
    c = K_factor if K_factor is not None else sla.cho_factor(K, check_finite=False)
    if method == "ritz":
        out = _ritz(M, D, V, omega, c, V.shape[1] if n_wanted is None else min(n_wanted, V.shape[1]),
                    fallback_modes)
        if out is not None:
            return _first(out, n_wanted)
        if fallback_modes is not None:
            n = V.shape[1]
            V, omega = fallback_modes()
            out = _projected(M, D, V, omega, c)
            return _first(DampedModes(out.zeta[:n], out.roots[:n], out.mac[:n], out.overdamped[:n]), n_wanted)
    return _first(_projected(M, D, V, omega, c), n_wanted)
