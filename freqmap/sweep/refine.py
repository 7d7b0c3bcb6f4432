"""Adaptive sampling, the sweep side: the candidate pool and the refinement batches through the same sweep.

``freqmap run --refine`` (or ``[refine] enabled = true``) adds model points where the cross-validated map is
least certain (:mod:`freqmap.fit.refine` chooses them), batch after batch, until the CV error meets the targets
with the margin :data:`CV_MARGIN` or the budget ``max_model_runs`` is spent. Each batch is a
:class:`freqmap.sweep.grid.PointList` swept like the grid (parallel, resumable, chunk files written atomically)
into ``<out>/refine/batch-NNN/eigendata.parquet``. The candidates are a scrambled Sobol pool of
:data:`POOL_POINTS` workspace points drawn with ``[refine] seed`` (never the held-out seed); the batches are
deterministic given the data, so a rerun with ``--resume`` finds the batches already swept and reuses them.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from freqmap.sweep.grid import AXES, PointList
from freqmap.sweep.holdout import point_list_spec, sobol_workspace_points
from freqmap.sweep.spec import PipelineSpec

__all__ = ["CV_MARGIN", "POOL_POINTS", "REFINE_DIR", "batch_dir", "batch_spec", "candidate_pool", "refine_budget"]

#: Sub-folder of a run's output folder holding the refinement batches.
REFINE_DIR = "refine"
#: Candidate points of the pool (no model runs: only the workspace check).
POOL_POINTS = 2048
#: The refinement stops when the CV error is within this fraction of every target: measured, k-fold CV on the
#: Appendix A grid is optimistic off the grid by up to 2x (TJ71F100: grid CV RMS 0.41 %, held-out 1.31 %).
CV_MARGIN = 0.5


def candidate_pool(spec: PipelineSpec) -> np.ndarray:
    """The pool, shape (POOL_POINTS, 4) in the order X, Y, m, s_E [m, m, kg, m] (the fit's input order)."""
    pts = sobol_workspace_points(spec, POOL_POINTS, int(spec.refine["seed"]))
    return np.column_stack([pts.lift_stroke_m, pts.jib_stroke_m, pts.tip_mass_kg, pts.extension_m])


def refine_budget(spec: PipelineSpec, grid_model_runs: int) -> int:
    """Model runs the refinement may spend: ``[refine] max_model_runs``, default the grid's model runs less the
    held-out set (then every model run of the pipeline together is at most twice the grid's)."""
    given = spec.refine.get("max_model_runs")
    if given is not None:
        return int(given)
    return max(0, int(grid_model_runs) - int(spec.holdout.get("points", 0)))


def batch_dir(out_dir: str | Path, k: int) -> Path:
    """Folder of refinement batch ``k`` (0-based)."""
    return Path(out_dir) / REFINE_DIR / f"batch-{k:03d}"


def batch_spec(spec: PipelineSpec, out_dir: str | Path, k: int, points: np.ndarray) -> PipelineSpec:
    """The sweep of batch ``k``: ``points`` (n x 4, order X, Y, m, s_E) as a point list into :func:`batch_dir`."""
    order = {"lift_stroke_m": 0, "jib_stroke_m": 1, "tip_mass_kg": 2, "extension_m": 3}
    pl = PointList(**{a: tuple(float(v) for v in points[:, order[a]]) for a in AXES})
    return point_list_spec(spec, pl).replace(out_dir=str(batch_dir(out_dir, k)))
