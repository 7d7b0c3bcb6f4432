"""Fitted parameters: dotted figure paths of a variant, their bounds and the optimiser's coordinates.

A parameter's bounds are the figure's stated ``plausible`` range (see :mod:`freqmap.variants.schema`) unless the
caller gives others. The optimiser works in an internal coordinate x: log10(value) where the range spans a
decade or more (hi/lo >= :data:`LOG_SPAN_RATIO`, so that a step means the same relative change across the
range), else the value itself.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from freqmap.errors import ValidationError
from freqmap.variants import CraneVariant, figure_value, replace_figure

__all__ = [
    "FD_STEP_LINEAR",
    "FD_STEP_LOG10",
    "LOG_SPAN_RATIO",
    "TRAPPED_PATH",
    "Parameter",
    "apply_overrides",
    "parameter_bounds",
    "resolve_parameters",
]

#: A plausible range spanning at least this ratio hi/lo is fitted in log10.
LOG_SPAN_RATIO = 10.0
#: Forward-difference steps of the Jacobian: decades for log10 coordinates, fraction of the range otherwise.
FD_STEP_LOG10 = 1.0e-3
FD_STEP_LINEAR = 1.0e-3
#: The hydraulic representation at the linearisation point: a choice, compared rather than fitted.
TRAPPED_PATH = "hydraulics.trapped_chambers"


@dataclass(frozen=True)
class Parameter:
    """One fitted figure.

    Attributes
    ----------
    path : str
        Dotted figure path.
    prior : float
        Value in the variant file [unit].
    lo, hi : float
        Bounds [unit] (the figure's plausible range unless given).
    log : bool
        Fit log10(value) (range spans a decade or more).
    unit : str
        The figure's unit (for messages and reports).
    """

    path: str
    prior: float
    lo: float
    hi: float
    log: bool
    unit: str = ""

    def to_x(self, value: float) -> float:
        """Internal coordinate of a value [unit]."""
        return math.log10(value) if self.log else float(value)

    def from_x(self, x: float) -> float:
        """Value [unit] of an internal coordinate."""
        return float(10.0 ** x) if self.log else float(x)

    def value_of(self, x: float) -> float:
        """Value [unit] of an internal coordinate, clipped to the bounds (10**x can leave them by an ulp)."""
        return min(max(self.from_x(float(x)), self.lo), self.hi)

    @property
    def x_bounds(self) -> tuple[float, float]:
        """Bounds in the internal coordinate."""
        return self.to_x(self.lo), self.to_x(self.hi)

    @property
    def fd_step(self) -> float:
        """Forward-difference step in the internal coordinate."""
        return FD_STEP_LOG10 if self.log else FD_STEP_LINEAR * (self.hi - self.lo)


def parameter_bounds(params: Sequence[Parameter]) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper bounds of the internal coordinates, as the optimiser takes them."""
    return np.array([p.x_bounds[0] for p in params]), np.array([p.x_bounds[1] for p in params])


def _unit(crane: CraneVariant, path: str) -> str:
    for p, _v, unit, _f in crane.iter_figures():
        if p == path:
            return unit
    return ""


def _bounds_of(crane: CraneVariant, path: str, value: float,
               bounds: Mapping[str, tuple[float, float]]) -> tuple[float, float]:
    fig = crane.figures.get(path)
    if path in bounds:
        lo, hi = (float(v) for v in bounds[path])
    elif fig is not None and fig.plausible is not None:
        lo, hi = fig.plausible
    else:
        raise ValidationError(f"calibrate: field '{path}' of {crane.path or crane.name} has no plausible range; "
                              "add plausible = [lo, hi] (with a note giving the reason) to the figure or pass "
                              "explicit bounds")
    if not lo < hi:
        raise ValidationError(f"calibrate: bounds of '{path}' = [{lo:g}, {hi:g}]: lo must be below hi")
    if not lo <= value <= hi:
        raise ValidationError(f"calibrate: prior of '{path}' = {value:g} lies outside its bounds "
                              f"[{lo:g}, {hi:g}]")
    return lo, hi


def resolve_parameters(crane: CraneVariant, paths: Sequence[str],
                       bounds: Mapping[str, tuple[float, float]] | None = None,
                       log: Mapping[str, bool] | None = None) -> list[Parameter]:
    """Build the fitted parameters from dotted figure paths.

    Parameters
    ----------
    crane : CraneVariant
    paths : sequence of str
        Dotted paths of scalar figures, e.g. ``['hydraulics.beta_eff_pa', 'lift_cylinder.bore_diameter_m']``.
    bounds : mapping, optional
        ``path -> (lo, hi)`` overriding the plausible range (same unit as the figure).
    log : mapping, optional
        ``path -> bool`` forcing the log10 coordinate on or off.

    Returns
    -------
    list of Parameter
        In the order of ``paths``.

    Raises
    ------
    ValidationError
        Unknown or non-scalar field, a figure without plausible range and without explicit bounds, a prior
        outside the bounds, a duplicate, or log scale for a range that includes 0.
    """
    if not paths:
        raise ValidationError("calibrate: name at least one parameter (dotted figure path, e.g. "
                              "'hydraulics.beta_eff_pa')")
    if len(set(paths)) != len(paths):
        raise ValidationError(f"calibrate: duplicate parameter(s) in {list(paths)}")
    bounds = dict(bounds or {})
    log = dict(log or {})
    out = []
    for path in paths:
        if path == TRAPPED_PATH:
            raise ValidationError(f"calibrate: '{TRAPPED_PATH}' is a choice, not a number; compare the options "
                                  "with --trapped (compare_trapped_chambers)")
        value = figure_value(crane, path)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ValidationError(f"calibrate: field '{path}' = {value!r} is not a scalar number")
        lo, hi = _bounds_of(crane, path, value, bounds)
        use_log = log.get(path, lo > 0 and hi / lo >= LOG_SPAN_RATIO)
        if use_log and lo <= 0:
            raise ValidationError(f"calibrate: '{path}' cannot be fitted in log scale over [{lo:g}, {hi:g}] "
                                  "(the range must be positive)")
        out.append(Parameter(path, float(value), float(lo), float(hi), bool(use_log), _unit(crane, path)))
    return out


def apply_overrides(crane: CraneVariant, overrides: Mapping[str, Any]) -> CraneVariant:
    """Copy of ``crane`` with figures replaced (``path -> value``; validated by
    :func:`freqmap.variants.replace_figure`)."""
    for path, value in overrides.items():
        crane = replace_figure(crane, path, value)
    return crane
