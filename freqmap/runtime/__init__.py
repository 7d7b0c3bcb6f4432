"""What goes onto a controller: numpy and the standard library only (plus ``freqmap.errors``, ``freqmap._checks``).

Modules: ``frequency_map`` (evaluate one map of a coefficient file, eq. 3.22-3.23), ``coeffs_format`` (the file's
layout: schema versions, one map per mode family, the v1 -> v2 upgrade), ``bounds`` (its plausibility bounds), ``lowpass`` (the adaptive
second-order filter, eq. 3.12, 3.26-3.28), ``first_order`` (eq. 3.11), ``ramp`` (section 4.2),
``signals`` (offline helpers), ``damping`` (section 3.3), ``payload`` (section 3.2.4, 4.3), ``payload_motion`` (the estimate in motion, issue 25),
``scalar_kinematics`` (the per-sample geometry) and ``controller`` (all of it per sample).
``filters`` re-exports the four filter modules for older imports.
"""

from freqmap.runtime.bounds import (
    F_MAX_HZ_DEFAULT,
)
from freqmap.runtime.coeffs_format import (
    FAMILIES,
    map_section,
    upgrade_coeffs,
)
from freqmap.runtime.controller import (
    PRESSURE_RANGE_PA,
    VALVE_LIMIT_V,
    Controller,
    ControllerOutput,
    same_crane,
)
from freqmap.runtime.damping import (
    DEFAULT_CUTOFF_HZ,
    F_HPMAX_N,
    FULL_SCALE_V,
    GAIN_RECOMMENDED,
    HighPass2,
    SemiActiveDamper,
    highpass_tustin_coefficients,
)
from freqmap.runtime.first_order import (
    FirstOrderLowPass,
    first_order_tustin_coefficients,
)
from freqmap.runtime.frequency_map import (
    FrequencyMap,
)
from freqmap.runtime.lowpass import (
    REALISATIONS,
    TUNING_ALLOWED_OPEN,
    TUNING_RECOMMENDED,
    ZETA_RECOMMENDED,
    AdaptiveLowPass2,
    tustin_coefficients,
)
from freqmap.runtime.payload import (
    AVERAGE_FORMS,
    DEFAULT_EFFICIENCY,
    DEFAULT_MAX_VELOCITY_M_S,
    VIBRATION_LIMIT_N,
    PayloadEstimator,
    RunningAverage,
    StrokeDifferentiator,
    VibrationHold,
    cylinder_force_n,
    dynamic_tip_mass_kg,
    static_tip_mass_kg,
)
from freqmap.runtime.payload_motion import (
    ESTIMATORS,
    LiftFriction,
    MotionPayloadEstimator,
)
from freqmap.runtime.polynomial_map import (
    PolynomialSurface,
    horner_expression,
)
from freqmap.runtime.ramp import (
    RAMP_TIME_NORMAL_S,
    RAMP_TIME_SLOW_S,
    RampLimiter,
)
from freqmap.runtime.scalar_kinematics import (
    G_M_S2,
    ScalarGeometry,
)
from freqmap.runtime.shapers import (
    DEFAULT_SHAPER_ZETA,
    SHAPER_ZETA_RANGE,
    SHAPERS,
    InputShaper,
    shaper_impulses,
)
from freqmap.runtime.signals import (
    Derivatives,
    derivatives,
    simulate,
)

__all__ = [
    "PolynomialSurface",
    "horner_expression",
    "AVERAGE_FORMS",
    "AdaptiveLowPass2",
    "Controller",
    "ControllerOutput",
    "DEFAULT_CUTOFF_HZ",
    "DEFAULT_EFFICIENCY",
    "DEFAULT_MAX_VELOCITY_M_S",
    "DEFAULT_SHAPER_ZETA",
    "Derivatives",
    "FAMILIES",
    "FULL_SCALE_V",
    "F_HPMAX_N",
    "F_MAX_HZ_DEFAULT",
    "PRESSURE_RANGE_PA",
    "VALVE_LIMIT_V",
    "same_crane",
    "FirstOrderLowPass",
    "FrequencyMap",
    "GAIN_RECOMMENDED",
    "G_M_S2",
    "HighPass2",
    "InputShaper",
    "PayloadEstimator",
    "MotionPayloadEstimator",
    "LiftFriction",
    "ESTIMATORS",
    "RAMP_TIME_NORMAL_S",
    "RAMP_TIME_SLOW_S",
    "REALISATIONS",
    "RampLimiter",
    "RunningAverage",
    "ScalarGeometry",
    "SHAPERS",
    "SHAPER_ZETA_RANGE",
    "SemiActiveDamper",
    "StrokeDifferentiator",
    "TUNING_ALLOWED_OPEN",
    "TUNING_RECOMMENDED",
    "VIBRATION_LIMIT_N",
    "VibrationHold",
    "ZETA_RECOMMENDED",
    "cylinder_force_n",
    "derivatives",
    "dynamic_tip_mass_kg",
    "first_order_tustin_coefficients",
    "highpass_tustin_coefficients",
    "map_section",
    "shaper_impulses",
    "simulate",
    "static_tip_mass_kg",
    "tustin_coefficients",
    "upgrade_coeffs",
]

#: names that left the runtime (the controller side runs no benchmarks) -> where they are now
_MOVED = {"bench_filter_step": "freqmap.bench.runtime"}


def __getattr__(name: str):
    # ImportError, not AttributeError: `from freqmap.runtime import bench_filter_step` would replace an
    # AttributeError's message with a generic one, and this one names the new path
    if name in _MOVED:
        raise ImportError(f"freqmap.runtime.{name} moved to {_MOVED[name]}.{name}; import it from there")
    raise AttributeError(f"module 'freqmap.runtime' has no attribute {name!r}")
