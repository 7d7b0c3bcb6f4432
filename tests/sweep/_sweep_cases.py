"""Spec documents and table helpers shared by the sweep tests (not a test module)."""

from __future__ import annotations

import pandas as pd

VOLATILE = ["elapsed_s"]  # wall-clock columns differ between runs


def small_doc(**over):
    doc = {
        "crane": "tj71f72",
        "grid": {"lift_stroke_m": [0.185, 0.33, 0.49, 0.61], "jib_stroke_m": {"start": 0.134, "stop": 0.73, "count": 5},
                 "extension_m": [0.0], "tip_mass_kg": [0, 400, 800]},
        "model": {"evaluator": "analytic"},
        "sweep": {"chunk_points": 7},
    }
    for k, v in over.items():
        doc[k] = {**doc.get(k, {}), **v} if isinstance(v, dict) else v
    return doc


def slow_doc(delay_s: float):
    return small_doc(model={"fidelity": {"delay_s": delay_s, "fail_point_ids": [9]}}, sweep={"chunk_points": 4})


def table(path) -> pd.DataFrame:
    return pd.read_parquet(path).sort_values("point_id").reset_index(drop=True)


def factory_returning_a_number(crane_ref, fidelity, n_modes):
    """An evaluator factory by signature that returns no evaluator (for the protocol checks)."""
    return 42.0


def factory_of_junk_results(crane_ref, fidelity, n_modes):
    """An evaluator factory whose evaluator returns a number instead of a result mapping."""
    return lambda point, reset=False: 1.5


def factory_without_lateral(crane_ref, fidelity, n_modes):
    """The analytic evaluator with the 3D keys dropped: a planar evaluator put into a 3D sweep."""
    from freqmap.sweep import make_analytic_evaluator

    return make_analytic_evaluator(crane_ref, {k: v for k, v in fidelity.items()
                                               if k not in ("dimension", "slew_angle_deg")}, n_modes)


def factory_logging_calls(crane_ref, fidelity, n_modes):
    """The analytic evaluator, appending "build <pid>" and "<pid> <point_id>" lines to ``fidelity["log_path"]``."""
    import os

    from freqmap.sweep import make_analytic_evaluator

    log = fidelity["log_path"]
    inner = make_analytic_evaluator(crane_ref, {k: v for k, v in fidelity.items() if k != "log_path"}, n_modes)
    with open(log, "a") as f:
        f.write(f"build {os.getpid()}\n")

    def evaluate(point, reset=False):
        with open(log, "a") as f:
            f.write(f"{os.getpid()} {point['point_id']}\n")
        return inner(point, reset)

    return evaluate
