"""The per-sample command filters in one namespace (Kovanen 2003, sections 3.2.1, 3.2.3 and 4.2).

The code lives in :mod:`freqmap.runtime.lowpass` (the adaptive second-order low-pass, eq. 3.12 and
3.26-3.28, with the note on its time-varying realisation), :mod:`freqmap.runtime.first_order` (eq. 3.11),
:mod:`freqmap.runtime.ramp` (section 4.2) and :mod:`freqmap.runtime.signals` (offline helpers). This module
re-exports their names for code that imports ``freqmap.runtime.filters``; new code imports from
``freqmap.runtime``. The micro-benchmark ``bench_filter_step`` moved to :mod:`freqmap.bench.runtime`.
"""

from freqmap.runtime.first_order import FirstOrderLowPass, first_order_tustin_coefficients
from freqmap.runtime.lowpass import (
    REALISATIONS,
    TUNING_ALLOWED_OPEN,
    TUNING_RECOMMENDED,
    TWO_PI,
    ZETA_RECOMMENDED,
    AdaptiveLowPass2,
    tustin_coefficients,
)
from freqmap.runtime.ramp import RAMP_TIME_NORMAL_S, RAMP_TIME_SLOW_S, RampLimiter
from freqmap.runtime.signals import Derivatives, derivatives, simulate

__all__ = [
    "AdaptiveLowPass2",
    "FirstOrderLowPass",
    "RampLimiter",
    "tustin_coefficients",
    "first_order_tustin_coefficients",
    "Derivatives",
    "derivatives",
    "simulate",
    "TUNING_RECOMMENDED",
    "TUNING_ALLOWED_OPEN",
    "ZETA_RECOMMENDED",
    "RAMP_TIME_NORMAL_S",
    "RAMP_TIME_SLOW_S",
    "REALISATIONS",
    "TWO_PI",
]
