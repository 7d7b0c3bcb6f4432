"""Two-stage fit of the lowest natural frequency surface f1(X, Y, m) (Kovanen 2003, section 3.2.2).

Stage 1 (eq. 3.14-3.17): for every tip mass ``m_i`` a least-squares surface over the cylinder strokes,
``f1 ~ p(X, Y) . c_i`` with ``p = [1, X, Y, X^2, XY, Y^2]`` (``X`` lift stroke, ``Y`` jib stroke [m]).
Stage 2 (eq. 3.18-3.21): every stage-1 coefficient is fitted across the masses with
``M_f(m) = a1 + a2 / m_e + a3 m_e^2``, giving the crane-specific matrix ``a`` (n_stage2 x n_stage1; the
printed thesis calls it ``M`` on p. 33, corrected to ``a`` in its list of printing errors).
Evaluation (eq. 3.22): ``F(X, Y, m) = p(X, Y) . (M(m_e) a)``; extension (eq. 3.23): ``F - k_E s_E``.

Mass variable
-------------
``m`` is everywhere the **total tip mass** ``tip_mass_kg`` = gripper + rotator + payload [kg], the quantity
the payload estimator returns. Appendix A's "Mass 200 kg" etc. are read as total tip masses and "without
gripper and rotator" as tip mass 0 kg. Evidence: for TJ71F72 ``1/f1^2`` grows linearly in ``m`` with the
same slope from 0 to 200 kg as from 200 to 400 kg and so on (a spring-mass system, eq. 3.13 corrected);
a first step of 425 kg (200 kg plus a gripper and rotator) would break that linearity.

Mass offset
-----------
The thesis basis has a ``1/m`` term, singular at ``m = 0`` (which Appendix A contains). The stage-2 basis is
therefore evaluated at ``m_e = m + m_offset_kg`` with an explicit offset stored in the coefficient file.
``m_offset_kg = 0`` is allowed only if every data mass (hence the validity box) is > 0.
Default ``DEFAULT_MASS_OFFSET_KG = 250``: physically, ``f1 ~ sqrt(k / (m0 + m))`` where ``m0`` is the
crane's effective modal mass at the tip; a straight-line fit of ``1/f1^2`` over ``m`` at each TJ71F72
pose gives ``m0`` = 215 kg (median; 10-90 % range 150-305 kg), so ``1/m_e`` with ``m_e = m + m0`` mimics
the physics. Measured: leave-one-mass-out cross validation on TJ71F72 Appendix A (masses 0-800 kg,
pooled RMS prediction error over all held-out points) gives 0.259 / 0.148 / 0.107 / 0.096 / 0.096 /
0.097 / 0.103 / 0.109 Hz for offsets 100 / 150 / 200 / 250 / 275 / 300 / 350 / 400 kg; the 0 kg surface
(an extrapolation) alone gives 85 Hz RMS at 1 kg offset. 250 kg sits in the flat CV minimum and near m0.
With exactly three masses (PATU 655) stage 2 interpolates exactly, so that fit error is offset-independent.

Extension
---------
``k_E`` [Hz/m] is fitted by least squares from rows with ``extension_m > 0`` (residuals of the
zero-extension surface) when present, else ``extension_slope_hz_per_m`` (default 0.15 Hz/m, the thesis
value for TJ71F100). The term is applied only where the jib stroke lies in
``extension_jib_stroke_range_m`` (jib angles 0..-90 deg, supplied by the kinematics); outside it the
frequency is returned without the extension term. Without that interval the full jib-stroke range of the
box is used (the conservative choice: the term only lowers the frequency).

Error convention: residual = fitted - simulated [Hz].
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

from freqmap._stats import ErrorStats
from freqmap.errors import ValidationError
from freqmap.fit.basis import STAGE1_BASES, STAGE2_BASES, Basis, get_basis
from freqmap.fit.diagnostics import Diagnostics, Glitch, MassDiagnostics, detect_glitches, diagnose
from freqmap.fit.eigendata import (
    NUMERIC_COLUMNS,
    REQUIRED_COLUMNS,
    eigendata_columns,
    read_eigendata,
    select_crane,
)
from freqmap.fit.stages import evaluate_surface, fit_extension_slope, fit_stage1, fit_stage2, loo_residuals
from freqmap.variants import CraneVariant, extension_jib_stroke_range_m

__all__ = [
    "DEFAULT_MASS_OFFSET_KG",
    "DEFAULT_EXTENSION_SLOPE_HZ_PER_M",
    "DEFAULT_GLITCH_THRESHOLD",
    "SurfaceFit",
    "ValidityRule",
    "fit_surface",
    "validity_rule",
    "fit_extension",
    # the pieces fit_surface is built from, importable here as before the package split
    "Basis",
    "STAGE1_BASES",
    "STAGE2_BASES",
    "get_basis",
    "fit_stage1",
    "fit_stage2",
    "evaluate_surface",
    "fit_extension_slope",
    "loo_residuals",
    "Diagnostics",
    "MassDiagnostics",
    "Glitch",
    "REQUIRED_COLUMNS",
    "NUMERIC_COLUMNS",
    "read_eigendata",
    "select_crane",
]

#: Stage-2 mass offset [kg]: m_e = m + 250 kg (see "Mass offset" above).
DEFAULT_MASS_OFFSET_KG = 250.0
#: k_E of eq. 3.23 [Hz/m] when no row has an extension (the thesis value for TJ71F100).
DEFAULT_EXTENSION_SLOPE_HZ_PER_M = 0.15
#: Glitch threshold k of |t - median| > k * 1.4826 MAD [-].
DEFAULT_GLITCH_THRESHOLD = 3.5


@dataclass(frozen=True)
class SurfaceFit:
    """Result of :func:`fit_surface`: everything the coefficient file stores.

    ``a`` is the matrix of eq. 3.20, shape (n_stage2, n_stage1); ``stage1_coeffs`` the per-mass ``c_i``
    (eq. 3.17), shape (n_masses, n_stage1). ``box`` maps each input name to ``(min, max)``.
    """

    crane: str
    stage1: Basis
    stage2: Basis
    a: np.ndarray
    m_offset_kg: float
    k_e_hz_per_m: float
    k_e_source: str
    extension_jib_stroke_range_m: tuple[float, float]
    box: dict[str, tuple[float, float]]
    f_min_hz: float
    masses_kg: tuple[float, ...]
    stage1_coeffs: np.ndarray
    diagnostics: Diagnostics
    glitches: tuple[Glitch, ...]
    n_excluded_status: int
    n_excluded_glitches: int
    diagnostics_before_exclusion: Diagnostics | None = None
    options: dict[str, Any] = field(default_factory=dict)

    def evaluate(self, x: np.ndarray, y: np.ndarray, m: np.ndarray, s_e: np.ndarray | float = 0.0):
        """Fitted f1 [Hz] at strokes x, y [m], tip mass m [kg] and extension s_e [m] (no clamping)."""
        f = evaluate_surface(self.a, self.stage1, self.stage2, self.m_offset_kg, x, y, m)
        lo, hi = self.extension_jib_stroke_range_m
        y = np.asarray(y, dtype=float)
        return f - np.where((y >= lo) & (y <= hi), self.k_e_hz_per_m * np.asarray(s_e, float), 0.0)



@dataclass(frozen=True)
class ValidityRule:
    """Where a map fitted to some eigendata is valid in extension (the one rule of ``freqmap run`` and ``fit``).

    Attributes
    ----------
    extension_range_m : (float, float)
        The extension box [m]: the range of ``extension_m`` over the rows fitted, never wider (a map claims
        no extension it was not fitted to; the runtime clamps s_E into it and says so).
    extension_jib_stroke_range_m : (float, float) or None
        Jib-stroke interval [m] where k_E (eq. 3.23) applies: the variant's jib-angle range of extension
        (:func:`freqmap.variants.extension_jib_stroke_range_m`, the workspace rule of the sweep); None
        without a variant (the fit then uses the data's jib-stroke range).
    source : str
        Where the interval comes from, for the report.
    """

    extension_range_m: tuple[float, float]
    extension_jib_stroke_range_m: tuple[float, float] | None
    source: str


def validity_rule(table, crane: CraneVariant | None = None) -> ValidityRule:
    """The extension box and the k_E jib-stroke interval of a fit to ``table`` (see :class:`ValidityRule`).

    Parameters
    ----------
    table : pandas.DataFrame
        The rows to be fitted (rows with a status other than ``ok`` are ignored; no ``extension_m`` column
        means extension 0).
    crane : CraneVariant, optional
        The variant the eigendata belong to.
    """
    rows = table[table["status"].astype(str) == "ok"] if "status" in table.columns else table
    s = (np.asarray(rows["extension_m"], dtype=float) if "extension_m" in rows.columns
         else np.zeros(len(rows)))
    s = s[np.isfinite(s)]
    box = (float(s.min()), float(s.max())) if s.size else (0.0, 0.0)
    if crane is None:
        return ValidityRule(box, None, "the data's jib-stroke range (no crane variant given)")
    lo, hi = extension_jib_stroke_range_m(crane)
    a_lo, a_hi = crane.workspace.extension_jib_angle_range_deg
    return ValidityRule(box, (float(lo), float(hi)),
                        f"from variant {crane.name}: jib angles {a_lo:g}..{a_hi:g} deg, section 3.2.2")


class _Stages(NamedTuple):
    """One pass of the fit over a set of rows."""

    c: np.ndarray  # stage-1 coefficients per mass, eq. 3.17
    a: np.ndarray  # stage-2 matrix, eq. 3.20
    k_e_hz_per_m: float  # eq. 3.23
    k_e_source: str
    diagnostics: Diagnostics


def fit_surface(
    table,
    *,
    crane: str | None = None,
    stage1_basis: str = "thesis-quadratic",
    stage2_basis: str = "thesis",
    m_offset_kg: float = DEFAULT_MASS_OFFSET_KG,
    extension_slope_hz_per_m: float = DEFAULT_EXTENSION_SLOPE_HZ_PER_M,
    extension_jib_stroke_range_m: tuple[float, float] | None = None,
    extension_range_m: tuple[float, float] | None = None,
    exclude_glitches: bool = False,
    glitch_threshold: float = DEFAULT_GLITCH_THRESHOLD,
) -> SurfaceFit:
    """Fit the two-stage frequency surface (eq. 3.14-3.23) to a tidy eigendata table.

    Parameters
    ----------
    table : pandas.DataFrame
        Columns ``lift_stroke_m, jib_stroke_m, tip_mass_kg, f1_hz, status`` (``crane``, ``extension_m``
        optional). Rows with status != "ok" are excluded and counted.
    crane : str, optional
        Crane to select when the table holds several.
    stage1_basis, stage2_basis : str
        Registry names (:data:`STAGE1_BASES`, :data:`STAGE2_BASES`).
    m_offset_kg : float
        Stage-2 mass offset [kg], ``m_e = m + m_offset_kg``.
    extension_slope_hz_per_m : float
        ``k_E`` [Hz/m] used when no row has ``extension_m > 0``.
    extension_jib_stroke_range_m : (float, float), optional
        Jib-stroke interval [m] (jib angles 0..-90 deg) where eq. 3.23 applies; default: whole box.
    extension_range_m : (float, float), optional
        Validity range of the extension stroke [m]; default: range of the data's ``extension_m``.
    exclude_glitches : bool
        Refit without the flagged glitches (both diagnostics are reported).
    glitch_threshold : float
        ``k`` in ``|r - median| > k * 1.4826 * MAD``.

    Returns
    -------
    SurfaceFit
    """
    b1, b2 = get_basis(1, stage1_basis), get_basis(2, stage2_basis)
    if not (math.isfinite(m_offset_kg) and m_offset_kg >= 0):
        raise ValidationError(f"m_offset_kg must be finite and >= 0, got {m_offset_kg}")
    crane, cols, masses = _eigendata(table, crane, b1, b2, m_offset_kg)
    x, y, m, s, f = (cols[k] for k in NUMERIC_COLUMNS)
    base = s == 0
    keep = base.copy()
    glitches = detect_glitches(x, y, m, f, keep, masses, b1, glitch_threshold)
    ext_lo_hi = tuple(map(float, extension_jib_stroke_range_m or (y.min(), y.max())))
    if not ext_lo_hi[0] <= ext_lo_hi[1]:
        raise ValidationError(f"extension_jib_stroke_range_m must have lo <= hi, got {ext_lo_hi}")
    fit_args = (x, y, m, s, f, masses, b1, b2, m_offset_kg, ext_lo_hi, extension_slope_hz_per_m)
    res = _fit_rows(keep, *fit_args)
    before = None
    if exclude_glitches and glitches:
        before = res.diagnostics
        keep = _without_glitches(keep, glitches, x, y, m, f, masses, b1)
        res = _fit_rows(keep, *fit_args)
    _check_finite(res)
    options = {  # as given (None: the default), for the coefficient file's provenance
        "stage1_basis": b1.name,
        "stage2_basis": b2.name,
        "m_offset_kg": float(m_offset_kg),
        "extension_slope_hz_per_m": float(extension_slope_hz_per_m),
        "extension_jib_stroke_range_m": None if extension_jib_stroke_range_m is None else list(ext_lo_hi),
        "extension_range_m": None if extension_range_m is None else [float(v) for v in extension_range_m],
        "exclude_glitches": bool(exclude_glitches),
        "glitch_threshold": float(glitch_threshold),
    }
    return SurfaceFit(
        crane=crane, stage1=b1, stage2=b2, a=res.a, m_offset_kg=float(m_offset_kg),
        k_e_hz_per_m=res.k_e_hz_per_m, k_e_source=res.k_e_source, extension_jib_stroke_range_m=ext_lo_hi,
        box=_validity_box(x, y, s, masses, extension_range_m), f_min_hz=0.5 * float(f.min()),
        masses_kg=tuple(float(v) for v in masses), stage1_coeffs=res.c, diagnostics=res.diagnostics,
        glitches=glitches, n_excluded_status=int(cols["n_excluded_status"]),
        n_excluded_glitches=int(base.sum() - keep.sum()), diagnostics_before_exclusion=before, options=options,
    )


def _eigendata(table, crane: str | None, b1: Basis, b2: Basis, m_offset_kg: float):
    """The crane's ok rows as arrays, checked against the bases: ``(crane, columns, masses at extension 0)``."""
    sub, crane = select_crane(table, crane)
    cols = eigendata_columns(sub)
    m, s, f = cols["tip_mass_kg"], cols["extension_m"], cols["f1_hz"]
    if f.size and np.any(f <= 0):
        raise ValidationError("column f1_hz must be > 0 [Hz]")
    if np.any(s < 0):
        raise ValidationError("column extension_m must be >= 0 [m]")
    base = s == 0
    masses = np.unique(m[base])
    if masses.size and masses.min() + m_offset_kg <= 0:
        raise ValidationError(
            f"m_offset_kg = {m_offset_kg:g} is not allowed: the data contain tip mass {masses.min():g} kg and "
            f"the stage-2 basis is evaluated at m_e = m + m_offset_kg, which must be > 0 (1/m_e term of eq. 3.18); "
            f"use m_offset_kg > 0 (default {DEFAULT_MASS_OFFSET_KG:g})"
        )
    if masses.size < b2.size:
        raise ValidationError(
            f"{masses.size} tip mass(es) with extension 0 but stage-2 basis {b2.name!r} has {b2.size} terms; "
            f"need at least {b2.size} masses"
        )
    for mi in masses:
        n = int(np.sum(base & (m == mi)))
        if n < b1.size:
            raise ValidationError(
                f"tip mass {mi:g} kg has {n} point(s) but stage-1 basis {b1.name!r} has {b1.size} terms"
            )
    return crane, cols, masses


def _fit_rows(use, x, y, m, s, f, masses, b1, b2, m_offset_kg, ext_lo_hi, default_k) -> _Stages:
    """Stage 1 per mass (eq. 3.17) and stage 2 (eq. 3.20) on the rows in ``use``, then k_E and the errors."""
    c = np.array([fit_stage1(x[use & (m == mi)], y[use & (m == mi)], f[use & (m == mi)], b1) for mi in masses])
    a = fit_stage2(masses, c, b2, m_offset_kg)
    k_e, k_src, ext_stats = fit_extension(a, b1, b2, m_offset_kg, x, y, m, s, f, ext_lo_hi, default_k)
    diag = diagnose(x, y, m, f, use, masses, c, a, b1, b2, m_offset_kg, ext_stats)
    return _Stages(c, a, k_e, k_src, diag)


def _check_finite(res: _Stages) -> None:
    """Refuse a fit whose coefficients, k_E or statistics are not all finite (never written as null)."""
    d = res.diagnostics
    stats = {"overall RMS": d.overall.rms_hz, "overall min": d.overall.min_hz, "overall max": d.overall.max_hz,
             **{f"RMS at {p.tip_mass_kg:g} kg": p.stats.rms_hz for p in d.per_mass}}
    if d.extension.count:
        stats["extension RMS"] = d.extension.rms_hz
    bad = [k for k, v in stats.items() if not math.isfinite(v)]
    if not np.all(np.isfinite(res.a)) or not np.all(np.isfinite(res.c)) or not math.isfinite(res.k_e_hz_per_m):
        bad.insert(0, "coefficients")
    if bad:
        raise ValidationError(f"the fit is not finite ({', '.join(bad[:4])}): the eigendata are too far apart in "
                              "scale for a least-squares surface; check the rows for implausible values")


def _without_glitches(keep, glitches, x, y, m, f, masses, b1: Basis) -> np.ndarray:
    """``keep`` without the glitch points; every mass must keep as many points as stage 1 has terms."""
    keep = keep.copy()
    for g in glitches:
        keep &= ~((m == g.tip_mass_kg) & (x == g.lift_stroke_m) & (y == g.jib_stroke_m) & (f == g.f1_hz))
    for mi in masses:
        if np.sum(keep & (m == mi)) < b1.size:
            raise ValidationError(f"excluding glitches leaves too few points at tip mass {mi:g} kg")
    return keep


def _validity_box(x, y, s, masses, extension_range_m) -> dict[str, tuple[float, float]]:
    """Box of the data [m, kg]: every input's (min, max); only the extension may be a single value."""
    e_range = extension_range_m or (float(s.min()), float(s.max()))
    box = {
        "lift_stroke_m": (float(x.min()), float(x.max())),
        "jib_stroke_m": (float(y.min()), float(y.max())),
        "tip_mass_kg": (float(masses.min()), float(masses.max())),
        "extension_m": (float(e_range[0]), float(e_range[1])),
    }
    for k, (lo, hi) in box.items():
        ok = lo <= hi if k == "extension_m" else lo < hi
        if not ok:
            raise ValidationError(f"validity box of {k} is empty or degenerate: [{lo}, {hi}]")
    return box


def fit_extension(a, b1: Basis, b2: Basis, off: float, x, y, m, s, f, ylohi, default_k: float):
    """``k_E`` of eq. 3.23 [Hz/m] by least squares from the rows with ``s_E > 0`` inside ``ylohi``.

    Parameters
    ----------
    a, b1, b2, off
        The fitted zero-extension surface (eq. 3.20, 3.22) and its mass offset [kg].
    x, y, m, s, f : ndarray
        Strokes [m], tip masses [kg], extension strokes [m] and simulated f1 [Hz] of every row.
    ylohi : (float, float)
        Jib-stroke interval [m] where eq. 3.23 applies.
    default_k : float
        ``k_E`` [Hz/m] used when no row qualifies.

    Returns
    -------
    k_e_hz_per_m : float
    source : {"fitted", "default"}
    stats : ErrorStats
        Residuals of the extension rows after the fit [Hz] (empty for the default).
    """
    ext = (s > 0) & (y >= ylohi[0]) & (y <= ylohi[1])
    if not ext.any():
        return float(default_k), "default", ErrorStats.of(np.empty(0))
    df = evaluate_surface(a, b1, b2, off, x[ext], y[ext], m[ext]) - f[ext]
    k = fit_extension_slope(df, s[ext])  # eq. 3.23
    return k, "fitted", ErrorStats.of(df - k * s[ext])
