"""Simulation benchmark behind ``freqmap bench simulate``: real-time factor of the crane in time on one core.

The real-time factor is simulated time over computing time (``> 1``: faster than real time; target >= 5).
Both clocks are shown: wall time (what a user waits) and the process's CPU time (the one-core figure on a
shared machine, where other work stretches the wall time but not the CPU time). Best of ``repeats``.
"""

from __future__ import annotations

import time

from freqmap.model import single_thread_blas
from freqmap.paths import REFERENCE_DIR
from freqmap.simulate import parse_scenario, resolve_map, simulate_controller

__all__ = ["RTF_TARGET", "bench_simulate"]

#: Target real-time factor (issue 16): the planar model at least 5x faster than real time on one core.
RTF_TARGET = 5.0


def _scenario(crane: str, controller: str, duration_s: float, sample_time_s: float, step_s: float):
    hold = max(0.2, 0.3 * duration_s)
    doc = {"crane": crane, "duration_s": duration_s, "sample_time_s": sample_time_s, "controllers": [controller],
           "pose": {"lift_stroke_m": 0.25, "jib_stroke_m": 0.4, "tip_mass_kg": 425.0},
           "command": {"profile": "step", "level_v": 8.0, "start_s": 0.1 * duration_s, "hold_s": hold},
           "integration": {"step_s": step_s}}
    if controller.startswith("af"):
        doc["map"] = {"eigendata": str(REFERENCE_DIR / "thesis_appendix_a.csv")}
    return parse_scenario(doc, origin="<bench>")


def bench_simulate(crane: str = "tj71f72-calibrated", controller: str = "af25+sa1", duration_s: float = 10.0,
                   sample_time_s: float = 0.01, step_s: float = 0.002, repeats: int = 3) -> dict:
    """Time ``repeats`` runs of one controller over the step test; figures of the best run.

    Returns
    -------
    dict
        ``real_time_factor`` (wall), ``real_time_factor_cpu``, ``elapsed_s``, ``cpu_s`` (best run, the model
        build and statics included), ``step_s`` [s], ``sample_time_s`` [s], ``steps``, ``us_per_step``
        (CPU), ``target``.
    """
    scn = _scenario(crane, controller, duration_s, sample_time_s, step_s)
    coeffs, _info = resolve_map(scn, scn.crane())
    best_wall = best_cpu = float("inf")
    with single_thread_blas():
        for _ in range(repeats):
            w0, c0 = time.perf_counter(), time.process_time()
            simulate_controller(scn, scn.controllers[0], coeffs)
            best_wall = min(best_wall, time.perf_counter() - w0)
            best_cpu = min(best_cpu, time.process_time() - c0)
    steps = int(round(duration_s / step_s))
    return {"crane": scn.crane_name, "controller": controller, "simulated_s": duration_s, "step_s": step_s,
            "sample_time_s": sample_time_s, "steps": steps, "elapsed_s": best_wall, "cpu_s": best_cpu,
            "real_time_factor": duration_s / best_wall, "real_time_factor_cpu": duration_s / best_cpu,
            "us_per_step": 1e6 * best_cpu / steps, "target": RTF_TARGET}
