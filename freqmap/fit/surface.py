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
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from freqmap.errors import UnknownNameError, ValidationError

DEFAULT_MASS_OFFSET_KG = 250.0
DEFAULT_EXTENSION_SLOPE_HZ_PER_M = 0.15  # eq. 3.23, TJ71F100
DEFAULT_GLITCH_THRESHOLD = 3.5
MAD_TO_SIGMA = 1.4826
REQUIRED_COLUMNS = ("lift_stroke_m", "jib_stroke_m", "tip_mass_kg", "f1_hz", "status")
NUMERIC_COLUMNS = ("lift_stroke_m", "jib_stroke_m", "tip_mass_kg", "extension_m", "f1_hz")


# --------------------------------------------------------------------------------------------- bases
@dataclass(frozen=True)
class Basis:
    """A basis described as data: each term is a product of ``variable ** exponent``.

    Parameters
    ----------
    name : str
        Registry name.
    variables : tuple of str
        Variable names, e.g. ``("lift_stroke_m", "jib_stroke_m")`` or ``("effective_mass_kg",)``.
    terms : tuple of (str, tuple of float)
        Term name and one exponent per variable.
    """

    name: str
    variables: tuple[str, ...]
    terms: tuple[tuple[str, tuple[float, ...]], ...]

    @property
    def size(self) -> int:
        """Number of terms."""
        return len(self.terms)

    @property
    def exponents(self) -> np.ndarray:
        """Exponent matrix, shape (n_terms, n_variables)."""
        return np.array([e for _, e in self.terms], dtype=float).reshape(self.size, len(self.variables))

    def design(self, *values: np.ndarray) -> np.ndarray:
        """Design matrix, shape (n_points, n_terms), for 1-D arrays of the variables."""
        cols = [np.asarray(v, dtype=float) for v in values]
        out = np.ones((cols[0].size, self.size))
        for j, (_, exps) in enumerate(self.terms):
            for col, e in zip(cols, exps, strict=True):
                if e != 0:
                    out[:, j] *= col**e
        return out

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready description ``{name, variables, terms: [{name, exponents}]}``."""
        return {
            "name": self.name,
            "variables": list(self.variables),
            "terms": [{"name": n, "exponents": [float(x) for x in e]} for n, e in self.terms],
        }

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> Basis:
        """Inverse of :meth:`to_dict`."""
        return cls(
            name=str(d["name"]),
            variables=tuple(d["variables"]),
            terms=tuple((str(t["name"]), tuple(float(x) for x in t["exponents"])) for t in d["terms"]),
        )


_XY = ("lift_stroke_m", "jib_stroke_m")
_ME = ("effective_mass_kg",)


def _poly2d(name: str, degree: int) -> Basis:
    terms = []
    for total in range(degree + 1):  # graded order: 1, X, Y, X^2, XY, Y^2, ... as eq. 3.16
        for ey in range(total + 1):
            ex = total - ey
            label = "*".join(s for s in (_mono("X", ex), _mono("Y", ey)) if s) or "1"
            terms.append((label, (float(ex), float(ey))))
    return Basis(name, _XY, tuple(terms))


def _mono(sym: str, e: float) -> str:
    return "" if e == 0 else sym if e == 1 else f"{sym}^{e:g}"


def _mass_basis(name: str, exps: Sequence[float]) -> Basis:
    return Basis(name, _ME, tuple((_mono("m_e", e) or "1", (float(e),)) for e in exps))


STAGE1_BASES: dict[str, Basis] = {
    "thesis-quadratic": _poly2d("thesis-quadratic", 2),  # eq. 3.14/3.16
    "linear": _poly2d("linear", 1),
    "cubic": _poly2d("cubic", 3),
}
STAGE2_BASES: dict[str, Basis] = {
    "thesis": _mass_basis("thesis", (0, -1, 2)),  # eq. 3.18
    "inverse-sqrt": _mass_basis("inverse-sqrt", (0, -0.5, -1)),  # f ~ (m0 + m)^-1/2 physics
    "inverse": _mass_basis("inverse", (0, -1)),
    "quadratic": _mass_basis("quadratic", (0, 1, 2)),
}


def get_basis(stage: int, name: str) -> Basis:
    """Look up a named basis for stage 1 or 2; unknown names raise UnknownNameError listing valid ones."""
    reg = STAGE1_BASES if stage == 1 else STAGE2_BASES
    if name not in reg:
        raise UnknownNameError(f"unknown stage-{stage} basis {name!r}; valid: {', '.join(sorted(reg))}")
    return reg[name]


# ------------------------------------------------------------------------------------------- results
@dataclass(frozen=True)
class ErrorStats:
    """Residual statistics (residual = fitted - simulated) [Hz]."""

    count: int
    min_hz: float
    max_hz: float
    rms_hz: float

    @classmethod
    def of(cls, r: np.ndarray) -> ErrorStats:
        """Statistics of a residual vector [Hz] (NaN for an empty vector)."""
        r = np.asarray(r, dtype=float)
        if r.size == 0:
            return cls(0, math.nan, math.nan, math.nan)
        return cls(int(r.size), float(r.min()), float(r.max()), float(np.sqrt(np.mean(r * r))))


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


# ------------------------------------------------------------------------------------- pure maths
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


def robust_outliers(r: np.ndarray, threshold: float) -> tuple[np.ndarray, np.ndarray]:
    """Flag ``|r - median| > threshold * 1.4826 * MAD``; returns (mask, robust z-scores)."""
    med = np.median(r)
    sigma = MAD_TO_SIGMA * np.median(np.abs(r - med))
    # Floor the spread: exact (noise-free) data has sigma ~ 1e-16 and must not flag rounding noise.
    sigma = max(sigma, 1e-9 * max(1.0, float(np.max(np.abs(r)))), 1e-12)
    z = (r - med) / sigma
    return np.abs(z) > threshold, z


# ------------------------------------------------------------------------------------- table input
def read_eigendata(path: str | Path):
    """Read a tidy eigendata table (CSV or Parquet) into a pandas DataFrame."""
    import pandas as pd

    path = Path(path)
    if not path.is_file():
        raise ValidationError(f"eigendata file not found: {path}")
    try:
        if path.suffix.lower() in (".parquet", ".pq"):
            return pd.read_parquet(path)
        return pd.read_csv(path)
    except Exception as exc:  # noqa: BLE001 - any parser failure is bad input
        raise ValidationError(f"cannot read eigendata table {path}: {exc}") from exc


def select_crane(table, crane: str | None):
    """Rows of one crane; ``crane=None`` is allowed only for a single-crane table."""
    if "crane" not in table.columns:
        return table, crane or "unnamed"
    names = sorted(str(c) for c in table["crane"].unique())
    if crane is None:
        if len(names) != 1:
            raise ValidationError(f"the table holds several cranes; select one with --crane (crane=): {', '.join(names)}")
        crane = names[0]
    if crane not in names:
        raise UnknownNameError(f"crane {crane!r} not in the table; valid: {', '.join(names)}")
    return table[table["crane"].astype(str) == crane], crane


def _columns(table) -> dict[str, np.ndarray]:
    missing = [c for c in REQUIRED_COLUMNS if c not in table.columns]
    if missing:
        raise ValidationError(
            f"eigendata table lacks column(s) {', '.join(missing)}; required: {', '.join(REQUIRED_COLUMNS)}"
        )
    ok = np.asarray(table["status"].astype(str) == "ok")
    cols: dict[str, np.ndarray] = {}
    for name in NUMERIC_COLUMNS:
        if name not in table.columns:
            cols[name] = np.zeros(int(ok.sum()))
            continue
        try:
            v = np.asarray(table[name], dtype=float)[ok]
        except (TypeError, ValueError) as exc:
            raise ValidationError(f"column {name} is not numeric: {exc}") from exc
        bad = ~np.isfinite(v)
        if bad.any():
            raise ValidationError(f"column {name} has {int(bad.sum())} non-finite value(s) in rows with status ok")
        cols[name] = v
    cols["n_excluded_status"] = np.array(int((~ok).sum()))
    return cols


# ------------------------------------------------------------------------------------------ driver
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
    sub, crane = select_crane(table, crane)
    cols = _columns(sub)
    x, y, m, s, f = (cols[k] for k in NUMERIC_COLUMNS)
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
    keep = base.copy()
    glitches = _detect_glitches(x, y, m, f, keep, masses, b1, glitch_threshold)
    ext_lo_hi = tuple(map(float, extension_jib_stroke_range_m or (y.min(), y.max())))
    if not ext_lo_hi[0] <= ext_lo_hi[1]:
        raise ValidationError(f"extension_jib_stroke_range_m must have lo <= hi, got {ext_lo_hi}")

    def run(use: np.ndarray):
        c = np.array([fit_stage1(x[use & (m == mi)], y[use & (m == mi)], f[use & (m == mi)], b1) for mi in masses])
        a = fit_stage2(masses, c, b2, m_offset_kg)
        return c, a

    c_all, a_all = run(keep)
    k_e, k_src, ext_stats = _extension(a_all, b1, b2, m_offset_kg, x, y, m, s, f, ext_lo_hi, extension_slope_hz_per_m)
    diag = _diagnostics(x, y, m, f, keep, masses, c_all, a_all, b1, b2, m_offset_kg, ext_stats)
    before = None
    n_glitch_excl = 0
    if exclude_glitches and glitches:
        before = diag
        for g in glitches:
            keep &= ~((m == g.tip_mass_kg) & (x == g.lift_stroke_m) & (y == g.jib_stroke_m) & (f == g.f1_hz))
        n_glitch_excl = int(base.sum() - keep.sum())
        for mi in masses:
            if np.sum(keep & (m == mi)) < b1.size:
                raise ValidationError(f"excluding glitches leaves too few points at tip mass {mi:g} kg")
        c_all, a_all = run(keep)
        k_e, k_src, ext_stats = _extension(
            a_all, b1, b2, m_offset_kg, x, y, m, s, f, ext_lo_hi, extension_slope_hz_per_m
        )
        diag = _diagnostics(x, y, m, f, keep, masses, c_all, a_all, b1, b2, m_offset_kg, ext_stats)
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
    options = {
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
        crane=crane,
        stage1=b1,
        stage2=b2,
        a=a_all,
        m_offset_kg=float(m_offset_kg),
        k_e_hz_per_m=k_e,
        k_e_source=k_src,
        extension_jib_stroke_range_m=ext_lo_hi,
        box=box,
        f_min_hz=0.5 * float(f.min()),
        masses_kg=tuple(float(v) for v in masses),
        stage1_coeffs=c_all,
        diagnostics=diag,
        glitches=glitches,
        n_excluded_status=int(cols["n_excluded_status"]),
        n_excluded_glitches=n_glitch_excl,
        diagnostics_before_exclusion=before,
        options=options,
    )


def _detect_glitches(x, y, m, f, use, masses, b1, threshold) -> tuple[Glitch, ...]:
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


def _extension(a, b1, b2, off, x, y, m, s, f, ylohi, default_k):
    ext = (s > 0) & (y >= ylohi[0]) & (y <= ylohi[1])
    if not ext.any():
        return float(default_k), "default", ErrorStats.of(np.empty(0))
    df = evaluate_surface(a, b1, b2, off, x[ext], y[ext], m[ext]) - f[ext]
    k = fit_extension_slope(df, s[ext])  # eq. 3.23
    return k, "fitted", ErrorStats.of(df - k * s[ext])


def _diagnostics(x, y, m, f, use, masses, c, a, b1, b2, off, ext_stats) -> Diagnostics:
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
            cv_rms, cv_max = float(np.sqrt(np.mean(rc * rc))), float(np.max(np.abs(rc)))
            cv_all.append(rc)
        per.append(MassDiagnostics(float(mi), ErrorStats.of(r[mu == mi]), cv_rms, cv_max))
    if can_cv:
        cv = np.concatenate(cv_all)
        cv_rms_all = float(np.sqrt(np.mean(cv * cv)))
        note = "leave-one-mass-out: stage 2 refitted without each mass, which is then predicted"
    else:
        cv_rms_all = math.nan
        note = f"n/a: {masses.size} masses, leave-one-mass-out needs >= {b2.size + 1} (stage-2 terms + 1)"
    return Diagnostics(ErrorStats.of(r), tuple(per), cv_rms_all, note, ext_stats)
