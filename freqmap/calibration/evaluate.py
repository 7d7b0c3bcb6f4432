"""Model f1 [Hz] at the reference points, for many parameter vectors, on the sweep's worker machinery.

The reference points form a grid (X, Y, s_E, m); it is evaluated chunk by chunk with the sweep engine's
:class:`freqmap.sweep.ChunkTask` / :func:`freqmap.sweep.run_chunk` in the sweep's process pool
(:class:`freqmap.sweep.LocalExecutor`, one BLAS thread per worker). The evaluator
(:func:`make_calibration_evaluator`) builds the Exudyn model *inside the worker* (a ``MainSystem`` is not
picklable) from the crane reference plus the parameter overrides, one model per worker, re-posed point by
point in snake order. The chunking is the same at every evaluation, so the residual is a deterministic
function of the parameters, whatever the worker count or the pool's start method.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np
import pandas as pd

from freqmap.calibration.parameters import apply_overrides
from freqmap.errors import FreqmapError, ValidationError
from freqmap.model import (
    CraneModel,
    Fidelity,
    OperatingPoint,
    modal_analysis,
    single_thread_blas,
    solve_static,
)
from freqmap.sweep import AXES, ChunkTask, Grid, LocalExecutor, grid_points
from freqmap.variants import load_crane

__all__ = ["DEFAULT_CHUNK_POINTS", "EVALUATOR", "PointPool", "make_calibration_evaluator"]

#: Points per worker chunk (model rebuilt at each chunk start).
DEFAULT_CHUNK_POINTS = 13
#: The sweep-protocol evaluator of the calibration (``'module:factory'``).
EVALUATOR = "freqmap.calibration.evaluate:make_calibration_evaluator"


def make_calibration_evaluator(crane_ref: str, fidelity: Mapping[str, Any], n_modes: int) -> Callable:
    """Sweep-engine evaluator factory (see :mod:`freqmap.sweep`) for f1 of a variant with overrides.

    Parameters
    ----------
    crane_ref : str
        Registered name or absolute path of the variant.
    fidelity : mapping
        ``{"overrides": {path: value}, "fidelity": {Fidelity fields}}``.
    n_modes : int
        Ignored (only f1 is computed).

    Returns
    -------
    callable
        ``evaluate(point, reset) -> {"frequencies_hz": [f1 in Hz], "mode_label", "solver_path"}``; the model is
        built here, in the worker, and rebuilt at ``reset`` (first point of a chunk).

    Raises
    ------
    ValidationError
        Unknown keys in ``fidelity`` or overrides the variant does not allow.
    """
    unknown = set(fidelity) - {"overrides", "fidelity"}
    if unknown:
        raise ValidationError(f"calibration evaluator: unknown key(s) {sorted(unknown)}; allowed: overrides, fidelity")
    crane = apply_overrides(load_crane(crane_ref), dict(fidelity.get("overrides") or {}))
    fid = Fidelity(**dict(fidelity.get("fidelity") or {}))
    state: dict[str, Any] = {"model": None}

    def evaluate(point: Mapping[str, Any], reset: bool = False) -> dict:
        if reset or state["model"] is None:
            state["model"] = CraneModel(crane, fid)
        model = state["model"]
        try:
            model.set_point(OperatingPoint(float(point["lift_stroke_m"]), float(point["jib_stroke_m"]),
                                           float(point["extension_m"]), float(point["tip_mass_kg"])))
            with single_thread_blas():
                st = solve_static(model)
                ma = modal_analysis(model, n_modes=6, damped=False, all_shares=False)
        except Exception:
            state["model"] = None  # a failed solve leaves an unknown state: rebuild for the next point
            raise
        return {"frequencies_hz": [float(ma["f1_hz"])], "mode_label": ma["label"], "solver_path": st.path}

    return evaluate


class PointPool:
    """Evaluate f1 [Hz] at fixed operating points for many override sets, in parallel.

    Parameters
    ----------
    crane_ref : str
        Registered name or path of the variant (workers load it themselves).
    points : DataFrame
        Columns ``lift_stroke_m, jib_stroke_m, extension_m, tip_mass_kg`` [m, m, m, kg].
    workers : int
        Worker processes (1: in this process).
    fidelity : mapping, optional
        :class:`freqmap.model.Fidelity` fields.
    chunk_points : int
        Points per chunk (the model is rebuilt at every chunk start).
    evaluator : str
        Evaluator factory (``'module:function'``, sweep protocol); default :func:`make_calibration_evaluator`.
    on_points : callable, optional
        Called with the number of points just evaluated (progress).

    Notes
    -----
    The points are placed on the grid spanned by their unique axis values (the reference data of Appendix A
    are full grids); chunks that hold no requested point are not evaluated. Use as a context manager (or call
    :meth:`close`) to stop the worker processes.
    """

    def __init__(self, crane_ref: str, points: pd.DataFrame, workers: int = 2,
                 fidelity: Mapping[str, Any] | None = None, chunk_points: int = DEFAULT_CHUNK_POINTS,
                 evaluator: str = EVALUATOR, on_points: Callable[[int], None] | None = None) -> None:
        self.crane_ref = str(crane_ref)
        self.fidelity = dict(fidelity or {})
        self.evaluator = evaluator
        self.on_points = on_points
        self.workers = max(1, int(workers))
        axes = {a: tuple(sorted(set(float(v) for v in points[a]))) for a in AXES}
        self.grid = Grid(**axes)
        gp = grid_points(self.grid, 0, self.grid.n_points)
        index = {tuple(float(gp[a][i]) for a in AXES): int(gp["point_id"][i]) for i in range(self.grid.n_points)}
        self.point_ids = np.array([index[tuple(float(points[a].iloc[j]) for a in AXES)] for j in range(len(points))])
        cp = max(1, int(chunk_points))
        needed = sorted(set(int(i) // cp for i in self.point_ids))
        self.chunks = [(k, k * cp, min((k + 1) * cp, self.grid.n_points)) for k in needed]
        self.n_evaluated_points = sum(b - a for _k, a, b in self.chunks)
        self.n_vectors = 0
        self._executor: LocalExecutor | None = LocalExecutor(self.workers)

    def __enter__(self) -> PointPool:
        return self

    def __exit__(self, *exc) -> bool:
        self.close()
        return False

    def close(self) -> None:
        """Shut the worker processes down (idempotent)."""
        if self._executor is not None:
            self._executor.close()
            self._executor = None

    def evaluate(self, override_sets: Sequence[Mapping[str, Any]]) -> list[dict]:
        """f1 at every point for each override set.

        Parameters
        ----------
        override_sets : sequence of mapping
            ``{dotted figure path: value}`` per parameter vector (``{}``: the variant as it is).

        Returns
        -------
        list of dict
            Per override set: ``f1_hz`` (ndarray [Hz], NaN where failed or skipped), ``status``, ``error``,
            ``mode_label`` (lists, in the order of ``points``).

        Raises
        ------
        FreqmapError
            If the pool was closed.
        """
        if self._executor is None:
            raise FreqmapError("PointPool.evaluate: the pool is closed")
        tasks: list[tuple[int, ChunkTask]] = []
        for j, ov in enumerate(override_sets):
            fid = {"overrides": {k: (v if isinstance(v, str) else float(v)) for k, v in ov.items()},
                   "fidelity": self.fidelity}
            for k, a, b in self.chunks:
                tasks.append((j, ChunkTask(k, a, b, self.crane_ref, self.grid, self.evaluator, fid, 1)))
        # the executor hands back the task objects it was given: their identity tells the override set
        owner = {id(t): j for j, t in tasks}
        rows: list[dict[int, tuple]] = [{} for _ in override_sets]
        for task, cols in self._executor.map_unordered(t for _j, t in tasks):
            j = owner[id(task)]
            for i, pid in enumerate(cols["point_id"]):
                rows[j][int(pid)] = (cols["status"][i], cols["f1_hz"][i], cols["error"][i], cols["mode_label"][i])
            if self.on_points is not None:
                self.on_points(len(cols["point_id"]))
        self.n_vectors += len(override_sets)
        out = []
        for j in range(len(override_sets)):
            r = [rows[j].get(int(pid), ("failed", math.nan, "not evaluated", "")) for pid in self.point_ids]
            f = np.array([x[1] if x[0] == "ok" else math.nan for x in r], dtype=float)
            out.append({"f1_hz": f, "status": [x[0] for x in r], "error": [x[2] for x in r],
                        "mode_label": [x[3] for x in r]})
        return out
