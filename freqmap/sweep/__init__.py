"""Batch eigen sweeps per crane variant over (X, Y, s_E, m) grids, written as resumable Parquet eigendata.

A sweep evaluates the lowest natural frequencies of one crane variant at every operating point of a grid
(lift stroke X [m], jib stroke Y [m], extension s_E [m], total tip mass m [kg]) and writes a tidy eigendata
table (one row per point) that :func:`freqmap.fit.fit_surface` reads. The modules, in the order a sweep
uses them: :mod:`~freqmap.sweep.spec` (pipeline spec files), :mod:`~freqmap.sweep.grid` (snake-order grid by
index), :mod:`~freqmap.sweep.evaluators` (what computes a point), :mod:`~freqmap.sweep.executors` (chunks on
worker processes or Dask), :mod:`~freqmap.sweep.store` (chunk files, manifest, resume, consolidation),
:mod:`~freqmap.sweep.tracking` (MAC mode tracking) and :mod:`~freqmap.sweep.run` (:func:`run_sweep`).

The pipeline around a sweep (fit, coefficient files, report) is :mod:`freqmap.pipeline`; the sweep
benchmarks are :mod:`freqmap.bench.sweep`.
"""

from freqmap.sweep.evaluators import (
    EVALUATORS,
    EXUDYN_EXTRA_MODES,
    Evaluator,
    EvaluatorFactory,
    make_analytic_evaluator,
    make_exudyn_evaluator,
    resolve_factory,
)
from freqmap.sweep.executors import (
    WORKER_ENV,
    ChunkTask,
    DaskExecutor,
    Executor,
    LocalExecutor,
    run_chunk,
)
from freqmap.sweep.grid import (
    AXES,
    Grid,
    grid_points,
    snake_indices,
)
from freqmap.sweep.outdir import (
    out_dir_lock,
    prepare_out_dir,
    safe_path_name,
)
from freqmap.sweep.run import (
    SweepResult,
    run_sweep,
)
from freqmap.sweep.spec import (
    DEFAULT_CHUNK_POINTS,
    THESIS_GRIDS,
    PipelineSpec,
    load_spec,
    parse_axis,
    parse_spec,
    resolve_crane_ref,
)
from freqmap.sweep.store import (
    FAMILY_PREFIX,
    eigendata_schema,
    family_column,
    grid_hash,
)
from freqmap.sweep.tracking import (
    mac,
    mode_family,
)

__all__ = [
    "AXES",
    "FAMILY_PREFIX",
    "family_column",
    "ChunkTask",
    "DEFAULT_CHUNK_POINTS",
    "DaskExecutor",
    "EVALUATORS",
    "EXUDYN_EXTRA_MODES",
    "Evaluator",
    "EvaluatorFactory",
    "Executor",
    "Grid",
    "LocalExecutor",
    "PipelineSpec",
    "SweepResult",
    "THESIS_GRIDS",
    "WORKER_ENV",
    "eigendata_schema",
    "grid_hash",
    "grid_points",
    "load_spec",
    "mac",
    "make_analytic_evaluator",
    "make_exudyn_evaluator",
    "mode_family",
    "out_dir_lock",
    "prepare_out_dir",
    "parse_axis",
    "parse_spec",
    "resolve_crane_ref",
    "resolve_factory",
    "run_chunk",
    "run_sweep",
    "safe_path_name",
    "snake_indices",
]

#: Names that left this package (freqmap <= 0.1 had them in freqmap/sweep.py) -> where they are now.
MOVED = {
    "run_pipeline": "freqmap.pipeline",
    "fit_eigendata": "freqmap.pipeline",
    "bench_sweep": "freqmap.bench.sweep",
    "bench_evaluator": "freqmap.bench.sweep",
}


def __getattr__(name: str):
    # ImportError rather than AttributeError: `from freqmap.sweep import run_pipeline` then shows this message
    if name in MOVED:
        raise ImportError(f"freqmap.sweep.{name} moved to {MOVED[name]}: use `from {MOVED[name]} import {name}`",
                          name=name)
    raise AttributeError(f"module 'freqmap.sweep' has no attribute {name!r}")
