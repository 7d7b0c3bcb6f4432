"""Modal analysis at the static state: eigen solve, damping ratios, mode classification and labels.

* **Eigen**: the generalised symmetric problem K v = lambda M v of the constraint-projected matrices
  (:mod:`freqmap.model.analysis.linear_system`), dense LAPACK (undamped; frequencies in Hz, mass-normalised modes;
  :func:`lowest_eigenpairs`), for the returned modes only; more where f1 lies behind rigid/spurious modes or
  the damping needs them (each mode solved costs ~15 us: 6 modes take ~0.36 ms, 16 ~0.53 ms).
* **Damping**: when the variant has damping, the complex roots of M s^2 + D s + K (eq. 3.10) of the lightly
  damped modes by a Rayleigh quotient iteration on a small Ritz basis, the heavily damped ones by their modal
  estimate, with the projected solve paired by an assignment on the MAC as the fallback
  (:mod:`freqmap.model.analysis.damping`): zeta = -Re(s)/|s|.
* **Mode identification** by the modal energy shares (:mod:`freqmap.model.analysis.energy`). Modes below
  ``F_MIN_HZ`` (rigid-body/zero) and modes whose strain energy sits mainly in the stiff attachment springs
  (spurious: more than ``SPURIOUS_SHARE`` in 'pins_links') are excluded; the lowest remaining mode is f1,
  labelled '<strain part>/<moving part> <bounce|sway>' (e.g. 'lift-cylinder/tip bounce').
"""

from __future__ import annotations

import math
import time

import exudyn as exu
import numpy as np
import scipy.linalg as sla
from scipy.linalg import blas, lapack

from freqmap.errors import SolverError
from freqmap.model.analysis.damping import RITZ_EXTRA_MODES, damped_modes
from freqmap.model.analysis.energy import energy_shares
from freqmap.model.analysis.linear_system import linear_system, project
from freqmap.model.core.blas import single_thread_blas
from freqmap.model.core.interface import StructuralModel

__all__ = ["EIGEN_BISECTION_TOL", "F_MIN_HZ", "SPURIOUS_SHARE", "lowest_eigenpairs", "modal_analysis"]

#: Modes below this frequency [Hz] count as rigid-body/zero modes.
F_MIN_HZ = 0.01
#: A mode with more than this share of its strain energy in stiff attachment springs is spurious.
SPURIOUS_SHARE = 0.5
#: Bisection tolerance of the inverted pencil's eigenvalues, relative to the largest (1/lambda_1) [-]. LAPACK's
#: default (every eigenvalue to full relative accuracy, ~50 bisection steps each for the smallest mu) cost
#: ~130 us of the ~440 us solve; the Rayleigh-Ritz step that follows restores full accuracy from the
#: inverse-iteration vectors: over 600 points of all six variants the 16 lowest eigenvalues moved by <= 1e-8
#: relative against the full-accuracy driver, f1 agreed with the refined reference as before (4.6e-9) and
#: V^T M V = I to 3e-15.
EIGEN_BISECTION_TOL = 1e-9
#: Modes solved beyond the requested ones where f1 lies behind spurious/rigid ones (added until it is found),
#: and for the projected damping fallback (at least 6 + EXTRA_MODES modes: its pairing of the PATU 655 modes
#: needs them).
EXTRA_MODES = 6


def _label(shares: dict, direction: str) -> str:
    s = {k: v for k, v in shares["strain"].items()}
    k = shares["kinetic"]
    top_s = max(s, key=s.get).replace("_", "-").replace("-boom", "")
    top_k = max(k, key=k.get).replace("_", "-").replace("-boom", "")
    return f"{top_s}/{top_k} {direction}"


def _tip_direction(model: StructuralModel, phi: np.ndarray) -> str:
    """'bounce' if the tip (or the extension's last node) moves more vertically than horizontally, else 'sway'."""
    groups = model.coordinate_groups()
    key = "tip" if "tip" in groups and len(groups["tip"]) else "extension"
    if key not in groups:
        key = next(iter(groups))
    ix = groups[key]
    if key == "tip":
        dx, dy = phi[ix[0]], phi[ix[1]]
    else:
        beam = model.beams[key]
        i0 = model.mbs.GetNodeODE2Index(beam.nodes[-1])
        dx, dy = phi[i0], phi[i0 + 1]
    return "bounce" if abs(dy) >= abs(dx) else "sway"


def _classify(model: StructuralModel, M: np.ndarray, K: np.ndarray, N: np.ndarray, V: np.ndarray,
              lam: np.ndarray, q_static: np.ndarray, rigid: list, n: int, all_shares: bool,
              phis: np.ndarray) -> tuple[list, list, int | None, np.ndarray]:
    """Kinds ('rigid', 'spurious', 'structural', 'unclassified'), energy shares and the f1 index of the modes.

    Shares are computed in batches: up to ``n`` modes at once (``all_shares``) or one mode at a time until
    f1 is found (fast path). Returns the kinds, the shares, the f1 index (None if no structural mode) and
    the full-coordinate shapes (more columns than ``n`` if f1 lies beyond them).
    """
    n_cls = len(rigid)
    kinds: list = [None] * n_cls
    shares: list = [None] * n_cls
    idx = None
    j = 0
    while j < n_cls and not (j >= n and idx is not None):
        # the next batch of modes that need shares: up to n (all_shares) or just the next one
        stop = min(n_cls, max(n, j + 1)) if all_shares else j + 1
        todo = [i for i in range(j, stop) if not rigid[i]]
        if stop > phis.shape[1]:
            phis = N.T @ V[:, :stop]
        sh = dict(zip(todo, energy_shares(model, M, K, phis[:, todo], q_static, lam[todo]), strict=True)) \
            if todo else {}
        for i in range(j, stop):
            if i >= n and idx is not None:
                break
            if rigid[i]:
                kinds[i], shares[i] = "rigid", {"kinetic": {}, "strain": {}}
            elif not all_shares and idx is not None:  # fast path: classify only up to f1
                kinds[i], shares[i] = "unclassified", {"kinetic": {}, "strain": {}}
            else:
                spurious = sh[i]["strain"].get("pins_links", 0.0) > SPURIOUS_SHARE
                kinds[i], shares[i] = ("spurious" if spurious else "structural"), sh[i]
                if idx is None and not spurious:
                    idx = i
            j = i + 1
        if not all_shares and idx is not None:
            break
    for i in range(n):  # modes after f1 on the fast path
        if kinds[i] is None:
            kinds[i], shares[i] = ("rigid", {"kinetic": {}, "strain": {}}) if rigid[i] else \
                ("unclassified", {"kinetic": {}, "strain": {}})
    return kinds, shares, idx, phis


def _solve_classified(model: StructuralModel, M: np.ndarray, K: np.ndarray, N: np.ndarray, Mr: np.ndarray,
                      Kr: np.ndarray, q_static: np.ndarray, n_modes: int, all_shares: bool, n_first: int) -> tuple:
    """Eigen solve and classification: ``n_first`` (>= the ``n_modes`` returned) modes first, then
    EXTRA_MODES more at a time while f1 lies behind rigid/spurious ones (up to all of them).

    Returns (eigenvalues as floats, V, K's Cholesky factor, kinds, shares, f1 index or None, full-coordinate
    shapes, time of the first solve [s]).
    """
    n_dof = Mr.shape[0]
    n_solve = min(n_dof, max(n_first, 1))
    t_eig = None
    while True:
        t0 = time.perf_counter()
        lam, V, L = _solve(model, Kr, Mr, n_solve)
        t_eig = time.perf_counter() - t0 if t_eig is None else t_eig
        lam_l = lam.tolist()  # a dozen values: plain floats are cheaper than numpy calls here
        n = min(n_modes, len(lam_l))
        neg_tol = -1e-6 * max(1.0, max(abs(x) for x in lam_l))
        rigid = [(math.sqrt(x) if x > 0.0 else 0.0) / (2 * math.pi) < F_MIN_HZ or x < neg_tol for x in lam_l]
        # full-coordinate shapes of the returned modes; more columns only if f1 lies beyond them
        kinds, shares, idx, phis = _classify(model, M, K, N, V, lam, q_static, rigid, n, all_shares,
                                             N.T @ V[:, :n])
        if idx is not None or n_solve >= n_dof:
            return lam_l, V, L, kinds, shares, idx, phis, t_eig
        n_solve = min(n_dof, n_solve + EXTRA_MODES)


def _solve(model: StructuralModel, Kr: np.ndarray, Mr: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray,
                                                                                   np.ndarray | None]:
    """The lowest ``n`` eigenpairs (:func:`lowest_eigenpairs`) and K's Cholesky factor; SolverError on failure."""
    try:
        lam, V, L = _lowest_eigenpairs(Kr, Mr, n, "inverse")
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise SolverError(f"eigen solve failed at {model.point}: {exc}") from None
    if not np.all(np.isfinite(lam)):
        raise SolverError(f"non-finite eigenvalues at {model.point}")
    return lam, V, L


def _n_wanted(kinds: list, n: int, n_damped: int | None) -> int | None:
    """Modes [0, k) that need damping ratios: up to the ``n_damped``-th one that may be structural
    ('structural' or, on the fast path, 'unclassified'); None (all) without ``n_damped``."""
    if n_damped is None:
        return None
    seen = 0
    for i, kind in enumerate(kinds[:n]):
        if kind in ("structural", "unclassified"):
            seen += 1
            if seen >= n_damped:
                return i + 1
    return n


def _damping_ratios(model: StructuralModel, N: np.ndarray, D: np.ndarray, Mr: np.ndarray, Kr: np.ndarray,
                    V: np.ndarray, omega: np.ndarray, L: np.ndarray | None, method: str,
                    n_wanted: int | None, more_modes) -> np.ndarray:
    """Damping ratios [-] of the solved modes (:func:`freqmap.model.analysis.damping.damped_modes`; NaN from
    ``n_wanted`` on). The eigen solve's Cholesky factor of K (lower triangle) is reused; M and K enter only through
    products and that factor, so their round-off asymmetry (~1e-16) needs no symmetrised copies, D's does
    (it enters the projected quadratic forms). ``more_modes()`` gives the (V, omega) of the projected
    fallback."""
    Dr = project(model, N, D)
    Dr = 0.5 * (Dr + Dr.T)
    factor = None if L is None else (L, True)
    try:
        return damped_modes(Mr, Kr, Dr, V, omega, method=method, K_factor=factor, n_wanted=n_wanted,
                            fallback_modes=more_modes).zeta
    except np.linalg.LinAlgError:  # K not positive definite (ritz): the full solve needs only M
        V_m, omega_m = more_modes()
        return damped_modes(0.5 * (Mr + Mr.T), 0.5 * (Kr + Kr.T), Dr, V_m, omega_m, method="full",
                            n_wanted=n_wanted).zeta[:len(omega)]


def modal_analysis(model: StructuralModel, n_modes: int = 6, damped: bool = True, all_shares: bool = True,
                   damping_method: str = "ritz", n_damped: int | None = None) -> dict:
    """Eigen analysis at the current (static) state of ``model``.

    Parameters
    ----------
    model : StructuralModel
        At its static state (:func:`freqmap.model.solve_static`).
    n_modes : int
        Number of modes returned.
    damped : bool
        Also compute damping ratios (zeros otherwise).
    all_shares : bool
        False: modes after f1 are left 'unclassified' (no energy shares; the fast path of the sweeps).
    damping_method : {"ritz", "projected", "full"}
        Solver of the damped problem (:func:`freqmap.model.analysis.damping.damped_modes`).
    n_damped : int, optional
        Damping ratios only up to the ``n_damped``-th structural (or unclassified) mode, NaN after it (a
        sweep keeps only its ``n_modes`` structural modes); default: all ``n_modes``.

    Returns
    -------
    dict
        'frequencies_hz' [Hz], 'damping_ratios' [-], 'mode_shapes' (full coordinates, mass-normalised),
        'kinds', 'shares', 'f1_index', 'f1_hz' [Hz], 'label', 'f1_shares', the DOF counts 'n_ode2' and
        'n_dof', 't_eigh_s' (the bare dense eigen solve [s]), 'k_asymmetry' [-] (NaN on the fast path) and
        the reduced matrices 'Mr', 'Kr'.

    Raises
    ------
    SolverError
        If the eigen solve fails, gives non-finite values or no structural mode.
    """
    mbs = model.mbs
    q_static = np.asarray(mbs.systemData.GetODE2Coordinates(configuration=exu.ConfigurationType.Current))
    M, K, D, N = linear_system(model, damped=damped)
    Mr, Kr = project(model, N, M), project(model, N, K)
    # K is symmetric to round-off (k_asymmetry ~1e-16: conservative forces at an equilibrium) and the
    # eigen solve reads only the lower triangles, so no symmetrised copies are formed; the check itself is
    # a diagnostic of the full analysis (NaN on the fast path)
    asym = float("nan")
    if all_shares:
        asym = float(np.max(np.abs(Kr - Kr.T)) / max(np.max(np.abs(Kr)), 1e-300))
    n_dof = Mr.shape[0]
    # with damping, the Ritz basis of the light modes among the first n_damped takes RITZ_EXTRA_MODES more
    has_damping = damped and D is not None and bool(np.any(D))
    n_first = n_modes
    if has_damping:
        n_first = max(n_modes, min(n_modes, n_damped or n_modes) + RITZ_EXTRA_MODES)
    lam_l, V, L, kinds, shares, idx, phis, t_eig = _solve_classified(model, M, K, N, Mr, Kr, q_static, n_modes,
                                                                     all_shares, n_first)
    if idx is None:
        raise SolverError(f"no structural mode among the lowest {len(lam_l)} at {model.point}")
    n = min(n_modes, len(lam_l))
    omega_l = [math.sqrt(x) if x > 0.0 else 0.0 for x in lam_l]
    omega = np.array(omega_l)
    freqs = omega / (2 * np.pi)
    label = _label(shares[idx], _tip_direction(model, phis[:, idx]))
    zeta = np.zeros(n)
    if has_damping:
        def more_modes() -> tuple[np.ndarray, np.ndarray]:
            n_more = min(n_dof, max(n_modes, 6) + EXTRA_MODES)
            if n_more <= len(lam_l):
                return V, omega
            lam_m, V_m, _ = _solve(model, Kr, Mr, n_more)
            return V_m, np.sqrt(np.maximum(lam_m, 0.0))

        zeta = _damping_ratios(model, N, D, Mr, Kr, V, omega, L, damping_method,
                               _n_wanted(kinds, n, n_damped), more_modes)[:n]
    return {"frequencies_hz": freqs[:n], "damping_ratios": zeta, "mode_shapes": phis[:, :n],
            "kinds": kinds[:n], "shares": shares[:n], "f1_index": idx, "f1_hz": float(freqs[idx]),
            "label": label, "n_ode2": M.shape[0], "n_dof": Mr.shape[0], "t_eigh_s": t_eig,
            "k_asymmetry": asym, "f1_shares": shares[idx], "Mr": Mr, "Kr": Kr}


def lowest_eigenpairs(K: np.ndarray, M: np.ndarray, n: int, method: str = "inverse") -> tuple[np.ndarray,
                                                                                             np.ndarray]:
    """Lowest ``n`` eigenpairs of K v = lambda M v (symmetric, M positive definite; reads the lower triangles).

    ``method="inverse"`` (default) solves the inverted pencil M v = mu K v for its ``n`` largest mu = 1/lambda
    (LAPACK potrf, two trsm (sygst), syevx subset by index with the bisection tolerance ``EIGEN_BISECTION_TOL``, trsm:
    the steps of sygvx) and refines them by Rayleigh-Ritz on (K, M). The stiff attachment springs
    (1e9-1e10 N/m against omega^2 ~ 400, lambda_max ~ 1e14) put the largest eigenvalues of (K, M) 12 orders
    above f1: a dense solve of (K, M) is accurate to eps x lambda_max absolute, i.e. at best ~1e-6
    relative in f1 and ~5e-4 at points with a very short element (TJ71F72 at s_E = 0.066 m), and the subset
    driver on (K, M) is worse (2e-5 .. 2e-2). On the inverted pencil the wanted eigenvalues are the largest,
    computed to eps relative; against a refined (long double residual) inverse iteration f1 is within 6e-8
    (``tests/model/analysis/test_modes.py``). Falls back to the dense (K, M) solve when K is not positive definite
    (rigid-body or unstable modes). ``method="dense"``: the full dense solve of (K, M) (LAPACK sygvd),
    the reference.

    Parameters
    ----------
    K, M : ndarray
        Reduced stiffness [N/m, ...] and mass [kg, ...] matrices (symmetric; M positive definite).
    n : int
        Number of eigenpairs.
    method : {"inverse", "dense"}

    Returns
    -------
    lam : ndarray
        Eigenvalues omega^2 [rad^2/s^2], ascending.
    V : ndarray
        M-normalised eigenvectors (columns).
    """
    w, V, _ = _lowest_eigenpairs(K, M, n, method)
    return w, V


def _lowest_eigenpairs(K: np.ndarray, M: np.ndarray, n: int, method: str) -> tuple[np.ndarray, np.ndarray,
                                                                                   np.ndarray | None]:
    """:func:`lowest_eigenpairs` and the Cholesky factor L of K (lower; None if not computed)."""
    if method not in ("inverse", "dense"):
        raise ValueError(f"eigen method {method!r}: allowed 'inverse', 'dense'")
    N = K.shape[0]
    n = min(n, N)
    with single_thread_blas():
        if method == "inverse":
            X, L = _inverse_pencil_vectors(K, M, n)
            if X is not None:
                # Rayleigh-Ritz on the n vectors: accurate eigenvalues, M-orthonormal vectors (LAPACK sygvd, what
                # scipy's eigh calls, without its ~20 us of argument handling at n ~ 10; bit-identical)
                w, Y, info = lapack.dsygvd(X.T @ (K @ X), X.T @ (M @ X))
                if info:
                    raise np.linalg.LinAlgError(f"Rayleigh-Ritz (sygvd) info {info}")
                return w, X @ Y, L
        w, v = sla.eigh(K, M, driver="gvd", check_finite=False)
    return w[:n], v[:, :n], None


def _inverse_pencil_vectors(K: np.ndarray, M: np.ndarray, n: int) -> tuple[np.ndarray | None, np.ndarray | None]:
    """Eigenvectors of the ``n`` largest mu of M v = mu K v (LAPACK potrf, two trsm for sygst, syevx, trsm:
    what sygvx does, with the bisection tolerance ``EIGEN_BISECTION_TOL`` x max diag(L^-1 M L^-T) instead of full
    relative accuracy per eigenvalue), with the Cholesky factor L of K; (None, None) if K is not positive
    definite."""
    N = K.shape[0]
    L, info = lapack.dpotrf(K, lower=1, clean=1)
    if info:
        return None, None
    # A = L^-1 M L^-T by two triangular solves (BLAS 3: ~20 us less than LAPACK sygst at N ~ 97; M symmetric, and
    # syevx reads A's lower triangle; eigenvalues move by <= 7.4e-9 relative against sygst over 600 points)
    A = blas.dtrsm(1.0, L, blas.dtrsm(1.0, L, M, side=0, lower=1).T, side=0, lower=1)
    info = 0
    # max diag(A) <= mu_1 <= N max diag(A) (A positive semi-definite): the tolerance is ~EIGEN_BISECTION_TOL
    # relative to mu_1 (= 1 / lambda_1)
    abstol = EIGEN_BISECTION_TOL * float(np.max(np.diagonal(A)))
    if not info:
        _, Y, m, _, info = lapack.dsyevx(A, compute_v=1, range="I", lower=1, il=N - n + 1, iu=N, abstol=abstol)
    if info or m != n:  # pragma: no cover - LAPACK failures: the full-accuracy driver
        _, Y = sla.eigh(M, K, subset_by_index=[N - n, N - 1], driver="gvx", check_finite=False)
        return Y, L
    return blas.dtrsm(1.0, L, Y, side=0, lower=1, trans_a=1), L  # x = L^-T y
