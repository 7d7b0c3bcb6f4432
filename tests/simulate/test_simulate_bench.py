"""freqmap bench simulate: the report's shape and consistency (never its times: speed is a bench figure)."""

from __future__ import annotations

import pytest

from freqmap.bench.simulate import RTF_TARGET, bench_simulate


def test_bench_simulate_report():
    r = bench_simulate(duration_s=0.5, repeats=1, controller="af25")
    assert r["step_s"] == 0.002 and r["sample_time_s"] == 0.01 and r["steps"] == 250
    assert r["real_time_factor"] == pytest.approx(r["simulated_s"] / r["elapsed_s"])
    assert r["real_time_factor_cpu"] == pytest.approx(r["simulated_s"] / r["cpu_s"])
    assert r["target"] == RTF_TARGET == 5.0
