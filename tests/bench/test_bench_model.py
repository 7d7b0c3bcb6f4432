"""The model benchmark behind `freqmap bench model` (freqmap.bench.model): the report's shape, no timings."""

from __future__ import annotations

from freqmap.bench.model import bench_model


def test_bench_model_reports(tj71f72):
    rows = bench_model(["tj71f72"], n_points=5)
    r = rows[0]
    print(r)
    assert r["dof"] > 40 and r["ms_per_point"] > 0 and r["ratio"] > 1
    assert set(r) >= {"crane", "ms_per_point", "dof", "eigh_ms", "ratio"}
