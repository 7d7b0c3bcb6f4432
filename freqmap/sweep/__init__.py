"""Batch sweeps over (X, Y, s_E, m) grids: spec, grid, evaluators, chunk store, tracking, executors."""

from freqmap.sweep.run import (
    AXES,
    EVALUATORS,
    ChunkTask,
    Grid,
    LocalExecutor,
    bench_evaluator,
    bench_sweep,
    grid_points,
    load_spec,
    run_chunk,
    run_pipeline,
    run_sweep,
)

__all__ = [
    "AXES",
    "ChunkTask",
    "EVALUATORS",
    "Grid",
    "LocalExecutor",
    "bench_evaluator",
    "bench_sweep",
    "grid_points",
    "load_spec",
    "run_chunk",
    "run_pipeline",
    "run_sweep",
]
