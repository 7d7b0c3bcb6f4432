"""The map's basis chosen by its error on unseen points: k-fold cross validation over a small family.

The family (:data:`MAP_BASES`) holds the thesis's two-stage form (``"thesis"``, eq. 3.14-3.23, extension as the
one slope k_E) and polynomial maps over all four inputs (:mod:`freqmap.fit.poly`) in three shapes:

- ``f-isqrt-*``: f polynomial in X, Y, s_E and ``(m + m0)^-1/2`` (physically shaped: ``f ~ sqrt(k / (m0 + m))``);
- ``g-m-*``: ``1/f^2`` polynomial in X, Y, s_E and m (a spring-mass system has ``1/f^2`` linear in m);
- ``f-m-*``: f polynomial in X, Y, s_E and m (plain).

Each shape in stroke degrees 2-4, mass degree 1-2, extension degree 2 and total degree 4-5 (the name says
``d<X><Y><m><s_E>t<total>``). Cross validation: the rows are split into ``k`` folds by a seeded permutation
(:data:`CV_SEED`: the choice is reproducible); every candidate is fitted ``k`` times without one fold and predicts
it. The score is the worst ratio of the CV error to the targets, ``max(RMS / 1 %, p95 / 2 %, max / 4 %)`` of
the relative error (issue 24's targets), ties to fewer terms; candidates with more terms than a third of the
rows are not tried (they interpolate instead of fit). The thesis candidate is cross-validated on the same folds,
fitted to the grid rows of the other folds (its stage 1 needs whole mass surfaces).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from freqmap.errors import FreqmapError, UnknownNameError
from freqmap.fit.poly import PolyBasis, PolyFit, fit_poly

__all__ = ["CV_FOLDS", "CV_SEED", "MAP_BASES", "TARGETS_PCT", "CvResult", "Selection", "check_map_basis",
           "cv_score", "select_basis"]

#: Folds and seed of the cross validation.
CV_FOLDS = 5
CV_SEED = 0
#: The issue's targets on the relative error [%]: RMS, p95 of |e|, max |e|.
TARGETS_PCT = {"rms": 1.0, "p95": 2.0, "max": 4.0}
#: Most terms a candidate may have per row of data.
MAX_TERMS_PER_ROW = 1.0 / 3.0


def _family() -> dict[str, PolyBasis | None]:
    out: dict[str, PolyBasis | None] = {"thesis": None}
    shapes = (("f-isqrt", "f", "inverse_sqrt"), ("g-m", "inverse_square", "identity"), ("f-m", "f", "identity"))
    for prefix, target, mass in shapes:
        for dxy in (2, 3, 4):
            for dm in (1, 2):
                for total in (4, 5):
                    name = f"{prefix}-d{dxy}{dxy}{dm}2t{total}"
                    out[name] = PolyBasis(name, target, mass, (dxy, dxy, dm, 2), total)
    return out


#: The candidates by name (``"thesis"``: the two-stage form of :func:`freqmap.fit.fit_surface`, value None).
MAP_BASES: dict[str, PolyBasis | None] = _family()


def check_map_basis(name: str) -> str:
    """``name`` if it is ``"auto"`` or a member of :data:`MAP_BASES`; UnknownNameError listing them otherwise."""
    if name == "auto" or name in MAP_BASES:
        return name
    shown = ", ".join(list(MAP_BASES)[:4])
    raise UnknownNameError(f"unknown map basis {name!r}; valid: 'auto', {shown}, ... ({len(MAP_BASES)} in "
                           "freqmap.fit.MAP_BASES)")


@dataclass(frozen=True)
class CvResult:
    """Cross-validated relative errors of one candidate [%] (signed: map - model) and its size."""

    name: str
    n_terms: int
    errors_pct: np.ndarray

    @property
    def rms_pct(self) -> float:
        return float(np.sqrt(np.mean(self.errors_pct**2))) if self.errors_pct.size else math.inf

    @property
    def p95_pct(self) -> float:
        return float(np.percentile(np.abs(self.errors_pct), 95)) if self.errors_pct.size else math.inf

    @property
    def max_pct(self) -> float:
        return float(np.max(np.abs(self.errors_pct))) if self.errors_pct.size else math.inf

    @property
    def score(self) -> float:
        """Worst ratio to the targets (:data:`TARGETS_PCT`); <= 1 meets all three; inf when not fittable."""
        if not self.errors_pct.size or not np.all(np.isfinite(self.errors_pct)):
            return math.inf
        return max(self.rms_pct / TARGETS_PCT["rms"], self.p95_pct / TARGETS_PCT["p95"],
                   self.max_pct / TARGETS_PCT["max"])

    def to_dict(self) -> dict:
        """JSON-ready summary (None for a candidate that could not be fitted)."""
        ok = math.isfinite(self.score)
        return {"name": self.name, "n_terms": self.n_terms, "cv_rms_pct": self.rms_pct if ok else None,
                "cv_p95_pct": self.p95_pct if ok else None, "cv_max_pct": self.max_pct if ok else None,
                "score": self.score if ok else None}


@dataclass(frozen=True)
class Selection:
    """Outcome of :func:`select_basis`: the ranking (best first), the chosen name and its fit on all rows."""

    ranking: tuple[CvResult, ...]
    chosen: str
    fit: PolyFit | None
    folds: int
    seed: int
    n_rows: int

    def to_dict(self, n_runners_up: int = 3) -> dict:
        """The coefficient file's ``basis_selection`` block."""
        best = next(r for r in self.ranking if r.name == self.chosen)
        return {"method": f"{self.folds}-fold cross validation (seeded permutation); score max(RMS/"
                          f"{TARGETS_PCT['rms']:g} %, p95/{TARGETS_PCT['p95']:g} %, max/{TARGETS_PCT['max']:g} %) of "
                          "100 (map - model) / model",
                "folds": self.folds, "seed": self.seed, "n_rows": self.n_rows, "n_candidates": len(self.ranking),
                "chosen": best.to_dict(),
                "runners_up": [r.to_dict() for r in self.ranking if r.name != self.chosen][:n_runners_up]
                + [r.to_dict() for r in self.ranking[n_runners_up + 1:] if r.name == "thesis"]}


def _folds(n: int, k: int, seed: int) -> np.ndarray:
    return np.random.default_rng(seed).permutation(n) % k


def cv_score(basis: PolyBasis, box, cols, folds: np.ndarray, m_offset_kg: float) -> CvResult:
    """k-fold CV of one polynomial candidate on ``cols = (x, y, m, s, f)``; inf score if a fold cannot be fitted."""
    x, y, m, s, f = cols
    e = np.full(f.size, np.nan)
    n_terms = len(basis.exponents(extension=box["extension_m"][1] > box["extension_m"][0]))
    for j in np.unique(folds):
        tr = folds != j
        try:
            p = fit_poly(basis, box, x[tr], y[tr], m[tr], s[tr], f[tr], m_offset_kg=m_offset_kg)
        except FreqmapError:
            return CvResult(basis.name, n_terms, np.empty(0))
        e[~tr] = 100.0 * (p.evaluate(x[~tr], y[~tr], m[~tr], s[~tr]) - f[~tr]) / f[~tr]
    return CvResult(basis.name, n_terms, e)


def select_basis(box, cols, *, m_offset_kg: float, thesis_cv: Callable[[np.ndarray], np.ndarray] | None = None,
                 only: str = "auto", folds: int = CV_FOLDS, seed: int = CV_SEED) -> Selection:
    """Rank the family by k-fold CV and fit the best on all rows.

    Parameters
    ----------
    box : dict
        Validity box ``{input: (min, max)}`` [m, kg].
    cols : tuple of ndarray
        ``(x, y, m, s, f)``: strokes [m], tip masses [kg], extensions [m], model f1 [Hz] of every row.
    m_offset_kg : float
        Mass offset of the inverse-sqrt candidates [kg].
    thesis_cv : callable, optional
        ``thesis_cv(folds) -> errors_pct`` of the thesis candidate on these folds (None: not ranked).
    only : str
        ``"auto"`` (rank all) or one name of :data:`MAP_BASES` (ranked alone, then chosen).
    folds, seed : int
        Number of folds and seed of the permutation.

    Returns
    -------
    Selection
        ``fit`` is None when the thesis candidate is chosen (the caller fits it with :func:`fit_surface`).
    """
    check_map_basis(only)
    f = cols[4]
    fold = _folds(f.size, folds, seed)
    ext = box["extension_m"][1] > box["extension_m"][0]
    results = []
    for name, basis in MAP_BASES.items():
        if only not in ("auto", name):
            continue
        if basis is None:
            if thesis_cv is not None:
                results.append(CvResult("thesis", 18, np.asarray(thesis_cv(fold), float)))
            continue
        if len(basis.exponents(ext)) > MAX_TERMS_PER_ROW * f.size and only == "auto":
            continue
        results.append(cv_score(basis, box, cols, fold, m_offset_kg))
    if not results:
        raise FreqmapError(f"no candidate basis can be fitted to {f.size} rows")
    ranking = tuple(sorted(results, key=lambda r: (r.score, r.n_terms)))
    chosen = ranking[0].name if only == "auto" else only
    basis = MAP_BASES[chosen]
    fit = None if basis is None else fit_poly(basis, box, *cols, m_offset_kg=m_offset_kg)
    return Selection(ranking, chosen, fit, folds, seed, int(f.size))
