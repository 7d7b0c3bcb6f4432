"""Sweep benchmark: the bare-evaluator loop times the same points as the sweep (nothing is timed here)."""

from __future__ import annotations

from freqmap.bench.sweep import bench_evaluator, bench_sweep


def test_bench_evaluator_times_the_same_points_as_the_sweep():
    b = bench_evaluator("tj71f72", n_points=16, evaluator="analytic")
    s = bench_sweep("tj71f72", n_points=16, workers=[1], evaluator="analytic")
    assert b["n_points"] == s["runs"][0]["evaluated_points"] and b["ms_per_point"] > 0
