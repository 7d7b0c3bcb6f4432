"""Sweep benchmark: the bare-evaluator loop times the same points as the sweep; the CPU reference, the grid
with extensions and the resident-memory slice report what they promise (nothing is timed here)."""

from __future__ import annotations

import math

import pytest

from freqmap.bench.sweep import _bench_spec, bench_evaluator, bench_rss, bench_sweep, cpu_reference


def test_bench_evaluator_times_the_same_points_as_the_sweep():
    b = bench_evaluator("tj71f72", n_points=16, evaluator="analytic")
    s = bench_sweep("tj71f72", n_points=16, workers=[1], evaluator="analytic")
    assert b["n_points"] == s["runs"][0]["evaluated_points"] and b["ms_per_point"] > 0


@pytest.mark.slow
def test_cpu_reference_and_parallel_efficiency():
    r = cpu_reference(2000, 2)
    assert r["alone_s"] > 0 and r["side_by_side_s"] > 0
    assert math.isclose(r["speedup"], 2 * r["alone_s"] / r["side_by_side_s"])
    s = bench_sweep("tj71f72", n_points=16, workers=[1, 2], evaluator="analytic", reference_iterations=2000)
    assert len(s["reference"]) == 2
    assert math.isclose(s["parallel_efficiency"], s["scaling"] / s["reference_speedup"])


def test_bench_grid_has_extensions_only_where_the_crane_has_one():
    g = _bench_spec("tj71f100", 10_000, "analytic", None, 16).grid
    assert len(g.extension_m) == 4 and g.extension_m[0] == 0.0 and math.isclose(g.extension_m[-1], 2.2)
    assert 0.9 * 10_000 < g.n_points < 1.1 * 10_000
    assert len(_bench_spec("patu655", 400, "analytic", None, 16).grid.extension_m) == 1
    assert len(_bench_spec("tj71f72", 400, "analytic", None, 16, n_extensions=1).grid.extension_m) == 1


def test_bench_rss_reads_every_mark_and_extrapolates():
    r = bench_rss("tj71f72", "analytic", marks=(5, 20))
    assert [n for n, _ in r["rss_mib"]] == [0, 5, 20]
    assert all(m > 10 for _, m in r["rss_mib"])
    slope = (r["rss_mib"][2][1] - r["rss_mib"][1][1]) / 15
    assert math.isclose(r["growth_kib_per_point"], 1024 * slope)
    assert math.isclose(r["rss_at_target_mib"], r["rss_mib"][2][1] + max(slope, 0.0) * (100_000 - 20))
