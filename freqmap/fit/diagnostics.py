"""How good a two-stage fit is: per-mass errors, leave-one-mass-out cross validation, glitch points.

Error convention everywhere: residual = fitted - simulated [Hz]. Statistics are
:class:`freqmap._stats.ErrorStats`; the glitch rule is :func:`freqmap._stats.robust_outliers` (median and
1.4826 MAD) applied to the standardized leave-one-out residuals of each mass surface.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from freqmap._stats import ErrorStats, robust_outliers
from freqmap.fit.basis import Basis
from freqmap.fit.stages import evaluate_surface, fit_stage2, loo_residuals

__all__ = ["MassDiagnostics", "Glitch", "Diagnostics", "detect_glitches", "diagnose"]


@dataclass(frozen=True)
class MassDiagnostics:
    """Fit and leave-one-mass-out errors for one tip mass [kg, Hz]."""

    tip_mass_kg: float
    stats: ErrorStats
    cv_rms_hz: float
    cv_max_abs_hz: float


@dataclass(frozen=True)
class Glitch:
    """A suspicious eigendata point of one mass surface.

    ``robust_z`` is its standardized stage-1 residual ``(t - median(t)) / (1.4826 MAD(t))``;
    ``residual_hz`` its deleted residual (fitted without the point - simulated) [Hz].
    """

    tip_mass_kg: float
    lift_stroke_m: float
    jib_stroke_m: float
    f1_hz: float
    residual_hz: float
    robust_z: float


@dataclass(frozen=True)
class Diagnostics:
    """Overall and per-mass fit errors, cross validation and extension-fit errors [Hz]."""

    overall: ErrorStats
    per_mass: tuple[MassDiagnostics, ...]
    cv_rms_hz: float
    cv_note: str
    extension: ErrorStats


def detect_glitches(x, y, m, f, use, masses, b1: Basis, threshold: float) -> tuple[Glitch, ...]:
    """Points whose standardized leave-one-out residual is a robust outlier of their mass surface.

    Parameters
    ----------
    x, y, m, f : ndarray
        Lift and jib strokes [m], tip masses [kg] and simulated f1 [Hz] of every row.
    use : ndarray of bool
        Rows taking part (extension 0, status ok).
    masses : ndarray
        Distinct tip masses [kg].
    b1 : Basis
        Stage-1 basis.
    threshold : float
        ``k`` in ``|t - median(t)| > k * 1.4826 * MAD(t)``.

    Returns
    -------
    tuple of Glitch
        Masses with no redundancy (points <= terms) are skipped: their residuals are undefined.
    """
    out = []
    for mi in masses:
        sel = use & (m == mi)
        if sel.sum() <= b1.size:  # no redundancy: leave-one-out residuals are undefined
            continue
        r, t = loo_residuals(x[sel], y[sel], f[sel], b1)
        flag, z = robust_outliers(t, threshold)
        for i in np.flatnonzero(flag):
            out.append(
                Glitch(float(mi), float(x[sel][i]), float(y[sel][i]), float(f[sel][i]), float(r[i]), float(z[i]))
            )
    return tuple(out)


def diagnose(x, y, m, f, use, masses, c, a, b1: Basis, b2: Basis, off: float, ext_stats: ErrorStats) -> Diagnostics:
    """Errors of a fit: overall, per mass and leave-one-mass-out (stage 2 refitted without each mass).

    Parameters
    ----------
    x, y, m, f, use, masses
        As in :func:`detect_glitches`.
    c : ndarray, shape (n_masses, n_stage1)
        Stage-1 coefficients (eq. 3.17).
    a : ndarray, shape (n_stage2, n_stage1)
        Stage-2 matrix (eq. 3.20).
    b1, b2 : Basis
        Stage-1 and stage-2 bases.
    off : float
        Mass offset [kg], ``m_e = m + off``.
    ext_stats : ErrorStats
        Errors of the extension fit (eq. 3.23) [Hz].

    Returns
    -------
    Diagnostics
        Cross validation needs one mass more than stage 2 has terms; else its figures are NaN and
        ``cv_note`` says why.
    """
    fitted = evaluate_surface(a, b1, b2, off, x[use], y[use], m[use])
    r = fitted - f[use]
    mu = m[use]
    can_cv = masses.size >= b2.size + 1
    per, cv_all = [], []
    for i, mi in enumerate(masses):
        cv_rms = cv_max = math.nan
        if can_cv:
            others = np.arange(masses.size) != i
            a_i = fit_stage2(masses[others], c[others], b2, off)
            rc = evaluate_surface(a_i, b1, b2, off, x[use & (m == mi)], y[use & (m == mi)], mi) - f[use & (m == mi)]
            cv = ErrorStats.of(rc)
            cv_rms, cv_max = cv.rms_hz, cv.max_abs_hz
            cv_all.append(rc)
        per.append(MassDiagnostics(float(mi), ErrorStats.of(r[mu == mi]), cv_rms, cv_max))
    if can_cv:
        cv_rms_all = ErrorStats.of(np.concatenate(cv_all)).rms_hz
        note = "leave-one-mass-out: stage 2 refitted without each mass, which is then predicted"
    else:
        cv_rms_all = math.nan
        note = f"n/a: {masses.size} masses, leave-one-mass-out needs >= {b2.size + 1} (stage-2 terms + 1)"
    return Diagnostics(ErrorStats.of(r), tuple(per), cv_rms_all, note, ext_stats)
