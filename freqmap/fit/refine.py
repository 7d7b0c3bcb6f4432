"""Where to add model points next: the candidates where the cross-validated map is least certain.

The ``k`` maps of the chosen basis fitted in the cross validation (each without one fold) disagree most where
the data constrain the map least; their spread at a candidate point (standard deviation over the ``k`` fits,
relative to their mean) estimates the CV error there (query by committee). :func:`propose_points` takes the
candidates with the largest spread, greedily, keeping a minimum distance between the points of one batch (in
the box normalised to [0, 1] per input) so that a batch does not pile up in one corner. Pure numpy; the sweep
side (candidate pool, batches through the sweep) is :mod:`freqmap.sweep.refine`, the loop
:func:`freqmap.pipeline.run_pipeline`.
"""

from __future__ import annotations

import numpy as np

from freqmap.fit.poly import INPUT_ORDER, fit_poly
from freqmap.fit.selection import MAP_BASES, Selection, _folds

__all__ = ["MIN_SPACING", "committee_spread", "propose_points"]

#: Least distance between two points of one batch in the normalised box [-].
MIN_SPACING = 0.15


def committee_spread(sel: Selection, box, cols, candidates: np.ndarray, m_offset_kg: float) -> np.ndarray:
    """Relative spread [-] of the chosen basis's k CV fits at ``candidates`` (n x 4: X, Y, m, s_E [m, m, kg, m]).

    The thesis basis, or a fold that cannot be fitted, gives a spread of 0 where unknown (no preference).
    """
    basis = MAP_BASES.get(sel.chosen)
    if basis is None:
        basis = MAP_BASES[next(r.name for r in sel.ranking if MAP_BASES.get(r.name) is not None)]
    fold = _folds(cols[4].size, sel.folds, sel.seed)
    preds = []
    for j in range(sel.folds):
        tr = fold != j
        p = fit_poly(basis, box, *(c[tr] for c in cols), m_offset_kg=m_offset_kg)
        preds.append(p.evaluate(*candidates.T))
    a = np.array(preds)
    with np.errstate(invalid="ignore", divide="ignore"):
        spread = np.std(a, axis=0) / np.abs(np.mean(a, axis=0))
    return np.where(np.isfinite(spread), spread, np.inf)  # a fold without a frequency there: most uncertain


def propose_points(sel: Selection, box, cols, candidates: np.ndarray, n: int, m_offset_kg: float,
                   spacing: float = MIN_SPACING) -> np.ndarray:
    """Indices of ``n`` candidates to evaluate next (largest committee spread first, at least ``spacing`` apart).

    Parameters
    ----------
    sel : Selection
        The current basis choice (:func:`freqmap.fit.selection.select_basis`).
    box : dict
        Validity box [m, kg].
    cols : tuple of ndarray
        The current rows ``(x, y, m, s, f)``.
    candidates : ndarray, shape (N, 4)
        Candidate points (X, Y, m, s_E) not yet evaluated.
    n : int
        Batch size.
    m_offset_kg : float
        Mass offset of the inverse-sqrt candidates [kg].
    spacing : float
        Least distance between two chosen points in the normalised box.
    """
    score = committee_spread(sel, box, cols, candidates, m_offset_kg)
    lo = np.array([box[k][0] for k in INPUT_ORDER])
    span = np.array([box[k][1] - box[k][0] for k in INPUT_ORDER])
    u = (candidates - lo) / np.where(span > 0, span, 1.0)
    chosen: list[int] = []
    s = score.copy()
    for _ in range(min(n, len(s))):
        i = int(np.argmax(s))
        if s[i] < 0:
            break
        chosen.append(i)
        s[np.linalg.norm(u - u[i], axis=1) < spacing] = -1.0
        s[i] = -1.0
    return np.array(chosen, dtype=np.int64)
