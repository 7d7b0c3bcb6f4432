"""Sweep benchmarks behind ``freqmap bench sweep``: points per second of the engine and of the bare evaluator."""

from __future__ import annotations

import contextlib
import math
import tempfile
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa

from freqmap.sweep import (
    DEFAULT_CHUNK_POINTS,
    PipelineSpec,
    grid_points,
    parse_spec,
    resolve_factory,
    run_sweep,
)
from freqmap.variants import load_crane, workspace_check

__all__ = ["bench_evaluator", "bench_sweep"]

#: Tip masses of the benchmark grid.
BENCH_TIP_MASSES = 4


def _bench_spec(crane: str, n_points: int, evaluator: str, fidelity: Mapping[str, Any] | None,
                chunk_points: int) -> PipelineSpec:
    """The benchmark grid: a square-ish X x Y grid [m] at 4 tip masses [kg], about ``n_points`` points."""
    c = load_crane(crane)
    n_side = max(2, int(round(math.sqrt(max(n_points, 8) / BENCH_TIP_MASSES))))
    (xl, xh), (yl, yh), (ml, mh) = c.lift_cylinder.stroke_range_m, c.jib_cylinder.stroke_range_m, c.tip.tip_mass_range_kg
    doc = {"crane": crane, "grid": {"lift_stroke_m": {"start": xl, "stop": xh, "count": n_side},
                                    "jib_stroke_m": {"start": yl, "stop": yh, "count": n_side},
                                    "extension_m": [0.0],
                                    "tip_mass_kg": {"start": ml, "stop": mh, "count": BENCH_TIP_MASSES}},
           "model": {"evaluator": evaluator, "fidelity": dict(fidelity or {})},
           "sweep": {"chunk_points": chunk_points}}
    return parse_spec(doc, origin="<bench>")


def bench_evaluator(crane: str = "tj71f72", n_points: int = 400, evaluator: str = "exudyn",
                    fidelity: Mapping[str, Any] | None = None, max_points: int | None = None) -> dict:
    """Bare evaluator time per point: the evaluator of :func:`bench_sweep`'s grid called in a plain loop.

    Same factory, same points in the same (snake) order, one model re-posed throughout; no chunks, resets,
    workspace checks, processes or files. This is what :func:`freqmap.sweep.run_sweep` adds its engine
    overhead to.

    Parameters
    ----------
    crane : str
        Crane variant.
    n_points : int
        Approximate grid size.
    evaluator : str
        ``"exudyn"``, ``"analytic"`` or ``module:factory``.
    fidelity : mapping, optional
        Evaluator options.
    max_points : int, optional
        Time at most this many (workspace) points.

    Returns
    -------
    dict
        ``ms_per_point`` [ms], ``n_points`` timed, ``build_s`` [s] (factory, not included).
    """
    spec = _bench_spec(crane, n_points, evaluator, fidelity, DEFAULT_CHUNK_POINTS)
    pts = grid_points(spec.grid, 0, spec.grid.n_points)
    ok, _ = workspace_check(load_crane(spec.crane_ref), pts["lift_stroke_m"], pts["jib_stroke_m"],
                            pts["extension_m"], pts["tip_mass_kg"])
    ids = np.flatnonzero(ok)[:max_points]
    t0 = time.perf_counter()
    evaluate = resolve_factory(spec.evaluator)(spec.crane_ref, dict(spec.fidelity), spec.n_modes)
    t1 = time.perf_counter()
    n = 0
    for j, i in enumerate(ids):
        point = {k: (int(v[i]) if k == "point_id" else float(v[i])) for k, v in pts.items()}
        with contextlib.suppress(Exception):  # failed points cost time in a sweep as well
            evaluate(point, j == 0)
        n += 1
    dt = time.perf_counter() - t1
    return {"crane": crane, "evaluator": evaluator, "n_points": n, "ms_per_point": 1e3 * dt / max(n, 1),
            "build_s": t1 - t0}


def bench_sweep(crane: str = "tj71f72", n_points: int = 2000, workers: Sequence[int] = (1, 2),
                evaluator: str = "analytic", fidelity: Mapping[str, Any] | None = None,
                chunk_points: int = DEFAULT_CHUNK_POINTS, out_dir: str | Path | None = None) -> dict:
    """Time sweeps of about ``n_points`` points (a square-ish X x Y grid at 4 masses) for each worker count.

    Parameters
    ----------
    crane : str
        Crane variant.
    n_points : int
        Approximate grid size.
    workers : sequence of int
        Worker counts to time (1 = in-process).
    evaluator : str
        ``"analytic"`` or ``"exudyn"`` (or ``module:factory``).
    fidelity : mapping, optional
        Evaluator options.
    chunk_points : int
        Points per chunk.
    out_dir : path, optional
        Scratch directory (default: a temporary directory, removed afterwards).

    Returns
    -------
    dict
        ``{"crane", "evaluator", "n_points", "runs": [{"workers", "elapsed_s", "points_per_s", ...}]}``;
        ``elapsed_s`` [s]; ``points_per_s`` counts evaluated (not skipped) points over the evaluation wall time,
        including worker start-up and model build (not the parent's one-off set-up of the chunk writer).
    """
    spec = _bench_spec(crane, n_points, evaluator, fidelity, chunk_points)
    # process-wide one-offs of the parent are not charged to the runs: pyarrow's first table (~0.25 s)
    pa.Table.from_pydict({"x": [0.0]})
    runs = []
    with tempfile.TemporaryDirectory() if out_dir is None else contextlib.nullcontext(out_dir) as tmp:
        for w in workers:
            r = run_sweep(spec, out_dir=Path(tmp) / f"w{w}", workers=w, restart=True)
            s = r.summary
            runs.append({"workers": w, "elapsed_s": s["elapsed_s"], "points_per_s": s["points_per_s"],
                         "evaluated_points": s["evaluated_points"], "ok": s["ok"], "failed": s["failed"],
                         "skipped": s["skipped"]})
    return {"crane": crane, "evaluator": evaluator, "n_points": spec.grid.n_points, "chunk_points": chunk_points,
            "runs": runs}
