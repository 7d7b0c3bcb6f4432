"""Model updating: calibrate crane-variant figures to reference eigendata (thesis Appendix A).

The user names the figures to fit (dotted paths into the variant file, e.g. ``hydraulics.beta_eff_pa``); their
bounds are the figures' stated ``plausible`` ranges. Modules, in the order a calibration uses them:

- :mod:`~freqmap.calibration.reference`: the reference eigendata table;
- :mod:`~freqmap.calibration.parameters`: fitted figures, bounds, internal (log10 or linear) coordinates;
- :mod:`~freqmap.calibration.evaluate`: model f1 at the reference points on the sweep's process pool;
- :mod:`~freqmap.calibration.glitches`: reference points a fit must not follow;
- :mod:`~freqmap.calibration.least_squares`: the objective, :func:`calibrate`, the covariance;
- :mod:`~freqmap.calibration.validation`: trapped-chamber options, held-out masses, a variant vs. the reference;
- :mod:`~freqmap.calibration.variant_writer`: the calibrated variant file;
- :mod:`~freqmap.calibration.report`: markdown, plots and JSON;
- :mod:`~freqmap.calibration.progress`: progress lines on stderr.
"""

from freqmap.calibration.evaluate import (
    DEFAULT_CHUNK_POINTS,
    EVALUATOR,
    PointPool,
    make_calibration_evaluator,
)
from freqmap.calibration.glitches import (
    MASS_TREND_FLOOR_HZ,
    MASS_TREND_REL,
    RESIDUAL_FLOOR_HZ,
    RESIDUAL_K,
    mass_trend_outliers,
    residual_outliers,
)
from freqmap.calibration.least_squares import (
    CORRELATION_WARN,
    DEFAULT_F_SCALE_HZ,
    DEFAULT_LOSS,
    FAILED_RESIDUAL_HZ,
    CalibrationResult,
    calibrate,
    covariance,
    loss_cost,
    residual_stats,
)
from freqmap.calibration.parameters import (
    FD_STEP_LINEAR,
    FD_STEP_LOG10,
    LOG_SPAN_RATIO,
    TRAPPED_PATH,
    Parameter,
    apply_overrides,
    parameter_bounds,
    resolve_parameters,
)
from freqmap.calibration.progress import DEFAULT_INTERVAL_S, CalibrationProgress
from freqmap.calibration.reference import (
    REFERENCE_CSV,
    REFERENCE_NAME,
    load_reference,
    reference_name_for,
)
from freqmap.calibration.report import (
    plot_residual_maps,
    plot_scatter,
    report_markdown,
    write_report,
)
from freqmap.calibration.validation import (
    check_against_reference,
    compare_trapped_chambers,
    holdout_validation,
)
from freqmap.calibration.variant_writer import (
    calibrated_variant_document,
    calibration_table,
    write_calibrated_variant,
)

__all__ = [
    "CORRELATION_WARN",
    "CalibrationProgress",
    "CalibrationResult",
    "DEFAULT_INTERVAL_S",
    "DEFAULT_CHUNK_POINTS",
    "DEFAULT_F_SCALE_HZ",
    "DEFAULT_LOSS",
    "EVALUATOR",
    "FAILED_RESIDUAL_HZ",
    "FD_STEP_LINEAR",
    "FD_STEP_LOG10",
    "LOG_SPAN_RATIO",
    "MASS_TREND_FLOOR_HZ",
    "MASS_TREND_REL",
    "Parameter",
    "PointPool",
    "REFERENCE_CSV",
    "REFERENCE_NAME",
    "RESIDUAL_FLOOR_HZ",
    "RESIDUAL_K",
    "TRAPPED_PATH",
    "apply_overrides",
    "calibrate",
    "calibrated_variant_document",
    "calibration_table",
    "check_against_reference",
    "compare_trapped_chambers",
    "covariance",
    "holdout_validation",
    "load_reference",
    "loss_cost",
    "make_calibration_evaluator",
    "mass_trend_outliers",
    "parameter_bounds",
    "plot_residual_maps",
    "plot_scatter",
    "reference_name_for",
    "report_markdown",
    "residual_outliers",
    "residual_stats",
    "resolve_parameters",
    "write_calibrated_variant",
    "write_report",
]
