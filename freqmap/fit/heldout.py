"""The map's error on held-out model points: signed, in % and Hz, the too-high side labelled unsafe.

Convention: ``error = map - model``; relative ``100 (map - model) / model`` [%]. A map above the model is the
**unsafe** side: the command filter's cutoff (25 % of the map's f1, eq. 3.24-3.28) is then too high and passes
more of the sway. The map is evaluated as shipped: :class:`freqmap.runtime.FrequencyMap` of the coefficient
dictionary (clamping, band), so the figure is what the controller gets. :func:`heldout_distribution` gives the
stored distribution back (``freqmap tune`` and the report's safety margins use it).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from freqmap.errors import ValidationError
from freqmap.fit.coefficient_file import load_coeffs
from freqmap.runtime import FrequencyMap
from freqmap.runtime.coeffs_format import map_section

__all__ = ["QUANTILE_LEVELS", "CONVENTION", "UNSAFE_SIDE", "HeldoutDistribution", "error_summary", "heldout_distribution",
           "heldout_validation"]

#: Levels of the stored quantiles of the signed error (min, 5 %, ..., 95 %, max).
QUANTILE_LEVELS = np.linspace(0.0, 1.0, 21)
CONVENTION = "error = map - model; relative 100 (map - model) / model [%]"
UNSAFE_SIDE = "map above model (positive error): the filter's cutoff is too high and passes more sway"
_AXES = ("lift_stroke_m", "jib_stroke_m", "tip_mass_kg", "extension_m")


def _r(v: float) -> float | None:
    return float(v) if math.isfinite(v) else None


def error_summary(f_map_hz: np.ndarray, f_model_hz: np.ndarray) -> dict[str, Any]:
    """RMS, p95 of |e|, max |e|, signed min and max in % and Hz, and the share of points on the unsafe side.

    Parameters
    ----------
    f_map_hz, f_model_hz : ndarray
        The map's and the model's frequency at the same points [Hz].
    """
    fm, f = np.asarray(f_map_hz, float), np.asarray(f_model_hz, float)
    e_hz = fm - f
    e = 100.0 * e_hz / f
    if not e.size:
        return {"count": 0, **dict.fromkeys(("rms_pct", "p95_abs_pct", "max_abs_pct", "min_pct", "max_pct", "rms_hz",
                                              "p95_abs_hz", "max_abs_hz", "min_hz", "max_hz", "unsafe_fraction"))}
    return {"count": int(e.size), "rms_pct": _r(np.sqrt(np.mean(e**2))), "p95_abs_pct": _r(np.percentile(np.abs(e), 95)),
            "max_abs_pct": _r(np.max(np.abs(e))), "min_pct": _r(e.min()), "max_pct": _r(e.max()),
            "rms_hz": _r(np.sqrt(np.mean(e_hz**2))), "p95_abs_hz": _r(np.percentile(np.abs(e_hz), 95)),
            "max_abs_hz": _r(np.max(np.abs(e_hz))), "min_hz": _r(e_hz.min()), "max_hz": _r(e_hz.max()),
            "unsafe_fraction": _r(float(np.mean(e > 0)))}


def heldout_validation(coeffs: Mapping[str, Any], table, family: str = "vertical", *, column: str = "f1_hz",
                       seed: int | None = None) -> dict[str, Any]:
    """The ``validation`` block of one map: its error at the held-out rows of ``table`` (status ok).

    Parameters
    ----------
    coeffs : Mapping
        The coefficient dictionary (the map is evaluated as the runtime loads it).
    table : pandas.DataFrame
        Held-out eigendata: the four inputs [m, m, kg, m], ``column`` [Hz] and ``status``.
    family : str
        The map.
    column : str
        The model's frequency of that family (``f1_hz``, ``f_lateral_1_hz``).
    seed : int, optional
        The Sobol seed of the set (recorded).

    Returns
    -------
    dict
        ``kind``, ``convention``, ``unsafe_side``, ``count``, ``seed``, ``errors`` (:func:`error_summary`) and
        ``quantiles_pct`` (the signed relative error's quantiles [%] at :data:`QUANTILE_LEVELS`, 0 to 1 in steps
        of 0.05: the distribution ``freqmap tune`` samples, 21 numbers whatever the size of the set).
    """
    ok = table[table["status"].astype(str) == "ok"]
    fm = FrequencyMap.from_dict(coeffs, family)
    f_map = np.asarray(fm.lowest_frequency_hz(*(ok[a].to_numpy(float) for a in _AXES[:3]),
                                              ok["extension_m"].to_numpy(float)), float)
    f = ok[column].to_numpy(float)
    errs = error_summary(f_map, f)
    return {"kind": "held-out scrambled Sobol set inside the workspace (never fitted)", "convention": CONVENTION,
            "unsafe_side": UNSAFE_SIDE, "count": errs["count"], "seed": seed, "errors": errs,
            "quantiles_pct": [round(float(v), 4) for v in np.quantile(100.0 * (f_map - f) / f, QUANTILE_LEVELS)]}


class HeldoutDistribution:
    """The held-out relative errors of one map [%] (signed, map - model) and their summary.

    Attributes
    ----------
    errors_pct : ndarray
        Samples of the signed relative error [%]: the stored quantiles at :data:`QUANTILE_LEVELS` (equally
        spaced in probability, so they stand for the distribution as equally weighted samples).
    summary : dict
        :func:`error_summary` of them.
    """

    def __init__(self, errors_pct, summary: Mapping[str, Any]):
        self.errors_pct = np.asarray(errors_pct, float)
        self.summary = dict(summary)

    def quantile_pct(self, q: float) -> float:
        """The q-quantile of the signed error [%] (q = 0.95: 95 % of the points have the map at most this far
        above the model)."""
        return float(np.quantile(self.errors_pct, q)) if self.errors_pct.size else math.nan

    @property
    def unsafe_p95_pct(self) -> float:
        """95th percentile of the signed error, floored at 0 [%]: how far above the model the map may be."""
        return max(0.0, self.quantile_pct(0.95)) if self.errors_pct.size else math.nan


def heldout_distribution(coeffs_or_path: Mapping[str, Any] | str | Path,
                         family: str = "vertical") -> HeldoutDistribution | None:
    """The held-out error distribution stored in a coefficient file (dict or path), None if it has none.

    Raises
    ------
    ValidationError
        If the file cannot be read or is not a valid coefficient file.
    """
    d = coeffs_or_path if isinstance(coeffs_or_path, Mapping) else load_coeffs(coeffs_or_path)
    sec = map_section(d, family)
    v = sec.get("validation")
    if not isinstance(v, Mapping) or not v.get("count"):
        return None
    e = v.get("quantiles_pct")
    if not isinstance(e, list) or len(e) != QUANTILE_LEVELS.size:
        raise ValidationError(f"maps.{family}.validation.quantiles_pct: expected {QUANTILE_LEVELS.size} values")
    return HeldoutDistribution(e, v["errors"])
