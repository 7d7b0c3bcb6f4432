"""``fit_map``: the map of one mode family, its basis chosen by k-fold cross validation (or named).

``basis = "thesis"`` is :func:`freqmap.fit.fit_surface` (eq. 3.14-3.23, Appendix A reproduced); ``"auto"`` ranks
the family :data:`freqmap.fit.selection.MAP_BASES` (the thesis form included) by CV error and fits the best;
any other name fits that candidate. The polynomial maps use every ok row (grid and refinement points alike);
the thesis form uses the grid rows (its stage 1 needs whole mass surfaces at extension 0, its k_E the rest).
Frequencies [Hz], strokes [m], masses [kg]; errors map - model.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from freqmap._stats import ErrorStats
from freqmap.errors import FreqmapError, ValidationError
from freqmap.fit.eigendata import NUMERIC_COLUMNS, eigendata_columns, select_crane
from freqmap.fit.poly import PolyFit
from freqmap.fit.selection import Selection, check_map_basis, select_basis
from freqmap.fit.surface import DEFAULT_MASS_OFFSET_KG, SurfaceFit, fit_surface

__all__ = ["PolyMapFit", "fit_map"]


@dataclass(frozen=True)
class PolyMapFit:
    """A fitted polynomial map (:mod:`freqmap.fit.poly`) with what the coefficient file stores about it."""

    crane: str
    poly: PolyFit
    box: dict[str, tuple[float, float]]
    extension_jib_stroke_range_m: tuple[float, float]
    f_min_hz: float
    overall: ErrorStats
    extension: ErrorStats
    cv_rms_hz: float
    n_rows: int
    options: dict[str, Any] = field(default_factory=dict)

    def evaluate(self, x, y, m, s_e=0.0):
        """Fitted f [Hz] (no clamping; ``s_E`` taken as 0 outside the extension's jib-stroke interval)."""
        x, y, m, s = np.broadcast_arrays(*(np.asarray(v, float) for v in (x, y, m, s_e)))
        lo, hi = self.extension_jib_stroke_range_m
        return self.poly.evaluate(x, y, m, np.where((y >= lo) & (y <= hi), s, 0.0))


def _thesis_cv(table, crane, surface_kw, grid_mask: np.ndarray, cols):
    """``folds -> errors_pct`` of the thesis form: fitted to the grid rows of the other folds, predicting a fold's
    rows (inf where a fold leaves a mass surface too small to fit)."""
    x, y, m, s, f = cols

    def cv(folds: np.ndarray) -> np.ndarray:
        e = np.empty(f.size)
        for j in np.unique(folds):
            tr = (folds != j) & grid_mask
            try:
                res = fit_surface(table.iloc[np.flatnonzero(tr)], crane=crane, **surface_kw)
            except FreqmapError:
                return np.full(f.size, np.inf)
            te = folds == j
            e[te] = 100.0 * (res.evaluate(x[te], y[te], m[te], s[te]) - f[te]) / f[te]
        return e

    return cv


def fit_map(table, *, crane: str | None = None, basis: str = "auto",
            m_offset_kg: float = DEFAULT_MASS_OFFSET_KG, extension_jib_stroke_range_m=None,
            extension_range_m=None, **surface_kw) -> tuple[SurfaceFit | PolyMapFit, Selection | None]:
    """Fit one family's map to a tidy eigendata table (the ok rows), the basis named or chosen by CV.

    Parameters
    ----------
    table : pandas.DataFrame
        Columns ``lift_stroke_m, jib_stroke_m, tip_mass_kg, extension_m, f1_hz, status`` (``crane`` optional;
        ``grid``, bool: the rows of the regular grid, which the thesis form is fitted to; default all).
    crane : str, optional
        Crane to select.
    basis : str
        ``"auto"``, ``"thesis"`` or a name of :data:`freqmap.fit.selection.MAP_BASES`.
    m_offset_kg : float
        Mass offset [kg] of the thesis's stage 2 and of the inverse-sqrt mass transform.
    extension_jib_stroke_range_m, extension_range_m : (float, float), optional
        As :func:`freqmap.fit.fit_surface`.
    **surface_kw
        The thesis form's further options (:func:`freqmap.fit.fit_surface`).

    Returns
    -------
    (fit, selection)
        The fit (a :class:`SurfaceFit` for the thesis form) and the CV ranking (None for ``basis = "thesis"``).
    """
    check_map_basis(basis)
    sub, crane_name = select_crane(table, crane)
    sub = sub[sub["status"].astype(str) == "ok"] if "status" in sub.columns else sub
    mask = sub["grid"].to_numpy(bool) if "grid" in sub.columns else np.ones(len(sub), bool)
    kw = {"m_offset_kg": m_offset_kg, "extension_jib_stroke_range_m": extension_jib_stroke_range_m,
          "extension_range_m": extension_range_m, **surface_kw}
    thesis_table = sub.iloc[np.flatnonzero(mask)]
    if basis == "thesis":
        return fit_surface(thesis_table, crane=crane_name, **kw), None
    c = eigendata_columns(sub)
    x, y, m, s, f = (c[k] for k in NUMERIC_COLUMNS)
    if not f.size:
        raise ValidationError("no ok rows to fit")
    # the box and the extension's jib interval as the thesis form states them (fit_surface), from the data alone
    e_lo, e_hi = extension_range_m or (float(s.min()), float(s.max()))
    box = {"lift_stroke_m": (float(x.min()), float(x.max())), "jib_stroke_m": (float(y.min()), float(y.max())),
           "tip_mass_kg": (float(m.min()), float(m.max())), "extension_m": (float(e_lo), float(e_hi))}
    ext_lo, ext_hi = (float(v) for v in (extension_jib_stroke_range_m or box["jib_stroke_m"]))
    s_eff = np.where((y >= ext_lo) & (y <= ext_hi), s, 0.0)
    cols = (x, y, m, s_eff, f)
    sel = select_basis(box, cols, m_offset_kg=m_offset_kg, only=basis,
                       thesis_cv=_thesis_cv(sub, crane_name, kw, mask, cols))
    if sel.fit is None:
        return fit_surface(thesis_table, crane=crane_name, **kw), sel
    r = sel.fit.evaluate(x, y, m, s_eff) - f
    if not np.all(np.isfinite(r)):
        raise ValidationError(f"basis {sel.chosen!r}: the fitted map is not finite at every row")
    best = next(rr for rr in sel.ranking if rr.name == sel.chosen)
    cv_hz = float(np.sqrt(np.mean((best.errors_pct / 100.0 * f) ** 2))) if best.errors_pct.size else float("nan")
    ext = s_eff > 0
    return PolyMapFit(crane=crane_name, poly=sel.fit, box=box, extension_jib_stroke_range_m=(ext_lo, ext_hi),
                      f_min_hz=0.5 * float(f.min()), overall=ErrorStats.of(r), extension=ErrorStats.of(r[ext]),
                      cv_rms_hz=cv_hz, n_rows=int(f.size),
                      options={"basis": basis, "chosen": sel.chosen, "m_offset_kg": float(m_offset_kg),
                               "cv_folds": sel.folds, "cv_seed": sel.seed}), sel
