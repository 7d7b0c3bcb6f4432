"""Exudyn flexible multibody models: build, re-pose, statics, linearisation, modes (the only Exudyn code)."""

from freqmap.model.build import (
    CraneModel,
    Fidelity,
    OperatingPoint,
)
from freqmap.model.analysis import (
    bench_model,
    linearize,
    linearize_model,
    modal_analysis,
    single_thread_blas,
    solve_static,
)

__all__ = [
    "CraneModel",
    "Fidelity",
    "OperatingPoint",
    "bench_model",
    "linearize",
    "linearize_model",
    "modal_analysis",
    "single_thread_blas",
    "solve_static",
]
