"""What goes onto a controller: numpy and the standard library only."""

from freqmap.runtime.controller import (
    Controller,
)
from freqmap.runtime.filters import (
    RAMP_TIME_NORMAL_S,
    RAMP_TIME_SLOW_S,
    AdaptiveLowPass2,
    FirstOrderLowPass,
    RampLimiter,
    bench_filter_step,
    derivatives,
    simulate,
    tustin_coefficients,
)
from freqmap.runtime.frequency_map import (
    FrequencyMap,
)
from freqmap.runtime.scalar_kinematics import (
    G_M_S2,
    ScalarGeometry,
)

__all__ = [
    "AdaptiveLowPass2",
    "Controller",
    "FirstOrderLowPass",
    "FrequencyMap",
    "G_M_S2",
    "RAMP_TIME_NORMAL_S",
    "RAMP_TIME_SLOW_S",
    "RampLimiter",
    "ScalarGeometry",
    "bench_filter_step",
    "derivatives",
    "simulate",
    "tustin_coefficients",
]
