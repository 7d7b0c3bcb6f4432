"""Pick a command filter for a crane (offline): candidates, residual vibration over the workspace, report.

Modules: ``candidates`` (shapers, low-pass, ramps: analytic residual vibration, delay, smoothing),
``simulation`` (the same scored by a short time simulation of the mode), ``errors`` (map-error
distributions per operating point), ``workspace`` (every candidate over every point and error),
``identify`` (ringing frequency and damping from controller logs), ``report`` (report.md, tune.json,
plots) and ``run`` (:func:`run_tune`, :func:`run_identify`).
"""

from freqmap.tune.candidates import (
    DEFAULT_CANDIDATES,
    LOWPASS_ZETA,
    Candidate,
    candidate,
    delay_s,
    make_filter,
    residual,
    step_response,
    transition_time_s,
)

__all__ = [
    "Candidate",
    "DEFAULT_CANDIDATES",
    "LOWPASS_ZETA",
    "candidate",
    "delay_s",
    "make_filter",
    "residual",
    "step_response",
    "transition_time_s",
]
