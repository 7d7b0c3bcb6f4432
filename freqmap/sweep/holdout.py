"""The off-grid validation set of a pipeline: seeded, scrambled Sobol points inside the workspace.

Every ``freqmap run`` evaluates the model at these points (``[holdout]`` of the spec: ``points``, ``seed``)
through the same chunked, parallel, resumable sweep as the grid (a :class:`freqmap.sweep.grid.PointList`
swept into ``<out>/holdout/eigendata.parquet``), and the fit never sees them: the map's error there is the
figure ``report.md``, the summary line and the coefficient file lead with (:mod:`freqmap.fit.heldout`).

Sampling: a scrambled Sobol sequence (:class:`scipy.stats.qmc.Sobol`, ``seed``) in the box of the spec's
grid (each axis from its smallest to its largest value [m, kg]: the map's validity box), uniform in the lift
and jib strokes, the extension and the total tip mass. Where the workspace rule allows no extension at the
point's jib stroke (jib angles outside the variant's extension range, section 3.2.2), the point's extension
is set to 0 (the crane is operated there retracted): the strokes and the mass stay uniform, the extension is
uniform where it is allowed. The refinement batches (:mod:`freqmap.sweep.refine`) are drawn from another
seed, so no refinement point is a validation point.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
from scipy.stats import qmc

from freqmap.sweep.grid import AXES, PointList
from freqmap.sweep.spec import PipelineSpec
from freqmap.variants import load_crane, workspace_check

__all__ = ["HOLDOUT_DIR", "holdout_points", "holdout_spec", "point_list_spec", "sobol_workspace_points"]

#: Sub-folder of a run's output folder holding the held-out sweep.
HOLDOUT_DIR = "holdout"
#: Mode tracking along a point list compares points that are no neighbours: off (MAC >= 0 always, no jump
#: ratio reached); the mode-family check still flags a change of the mode family.
_NO_TRACKING = {"mac_min": 0.0, "f1_jump_max_ratio": 1e300}


def sobol_workspace_points(spec: PipelineSpec, n: int, seed: int) -> PointList:
    """``n`` scrambled Sobol points (``seed``) in the box of ``spec``'s grid, inside the variant's workspace.

    Parameters
    ----------
    spec : PipelineSpec
        Its grid gives the box (each axis's min and max [m, kg]); its variant the workspace rule.
    n : int
        Number of points (any n >= 1; a power of two keeps the Sobol set balanced).
    seed : int
        Seed of the scrambling: the same seed gives the same points, bit for bit.

    Returns
    -------
    PointList
        Points in Sobol order; where extension is not allowed at the point's jib stroke, extension 0.
    """
    g = spec.grid
    lo = np.array([min(getattr(g, a)) for a in AXES])
    hi = np.array([max(getattr(g, a)) for a in AXES])
    with warnings.catch_warnings():  # a non-power-of-two n is fine for a validation set
        warnings.simplefilter("ignore", UserWarning)
        u = qmc.Sobol(d=len(AXES), scramble=True, seed=int(seed)).random(int(n))
    v = lo + (hi - lo) * u
    pts = {a: v[:, i] for i, a in enumerate(AXES)}
    crane = load_crane(spec.crane_ref)
    ok, _ = workspace_check(crane, pts["lift_stroke_m"], pts["jib_stroke_m"], pts["extension_m"], pts["tip_mass_kg"])
    pts["extension_m"] = np.where(ok, pts["extension_m"], 0.0)
    return PointList(**{a: tuple(float(x) for x in pts[a]) for a in AXES})


def point_list_spec(spec: PipelineSpec, points: PointList) -> PipelineSpec:
    """``spec`` sweeping ``points`` instead of its grid (same variant, model and chunking; no neighbour tracking)."""
    return spec.replace(grid=points, **_NO_TRACKING)


def holdout_points(spec: PipelineSpec) -> PointList | None:
    """The validation set of ``spec`` (``[holdout]``: ``points``, ``seed``), or None for ``points = 0``."""
    n = int(spec.holdout.get("points", 0))
    return sobol_workspace_points(spec, n, int(spec.holdout["seed"])) if n > 0 else None


def holdout_spec(spec: PipelineSpec, out_dir: str | Path) -> PipelineSpec | None:
    """The spec of the held-out sweep into ``<out_dir>/holdout`` (None without a validation set)."""
    pts = holdout_points(spec)
    if pts is None:
        return None
    return point_list_spec(spec, pts).replace(out_dir=str(Path(out_dir) / HOLDOUT_DIR))
