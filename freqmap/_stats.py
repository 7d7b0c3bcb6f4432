"""Residual statistics and robust outlier flags shared by the fit and the calibration.

One statistics type (:class:`ErrorStats`) and one robust outlier rule (:func:`robust_outliers`, median and
scaled median absolute deviation) so that "RMS", "max" and "flagged" mean the same everywhere.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["MAD_TO_SIGMA", "ErrorStats", "robust_outliers", "robust_sigma"]

#: Scale of the median absolute deviation to the standard deviation of a normal distribution.
MAD_TO_SIGMA = 1.4826


@dataclass(frozen=True)
class ErrorStats:
    """Statistics of a residual vector [Hz] (residual = fitted or model - reference).

    Attributes
    ----------
    count : int
        Number of finite residuals used.
    min_hz, max_hz : float
        Smallest and largest residual [Hz] (NaN when ``count`` is 0).
    rms_hz : float
        Root mean square [Hz].
    mean_hz : float
        Mean [Hz].
    """

    count: int
    min_hz: float
    max_hz: float
    rms_hz: float
    mean_hz: float = math.nan

    @property
    def max_abs_hz(self) -> float:
        """Largest absolute residual [Hz]."""
        return max(abs(self.min_hz), abs(self.max_hz)) if self.count else math.nan

    @classmethod
    def of(cls, r, finite_only: bool = False) -> ErrorStats:
        """Statistics of ``r`` [Hz]; NaN entries are dropped first when ``finite_only``.

        >>> ErrorStats.of([3.0, -4.0]).rms_hz == (12.5) ** 0.5
        True
        """
        r = np.asarray(r, dtype=float).ravel()
        if finite_only:
            r = r[np.isfinite(r)]
        if r.size == 0:
            return cls(0, math.nan, math.nan, math.nan, math.nan)
        return cls(int(r.size), float(r.min()), float(r.max()), float(np.sqrt(np.mean(r * r))), float(np.mean(r)))


def robust_sigma(r) -> float:
    """``1.4826 * MAD(r)``: a standard deviation that a few outliers do not inflate."""
    r = np.asarray(r, dtype=float)
    return MAD_TO_SIGMA * float(np.median(np.abs(r - np.median(r))))


def robust_outliers(r, threshold: float) -> tuple[np.ndarray, np.ndarray]:
    """Flag ``|r - median(r)| > threshold * 1.4826 * MAD(r)``.

    Returns
    -------
    mask : ndarray of bool
        True where ``r`` is an outlier.
    z : ndarray
        Robust z-scores ``(r - median) / sigma``.
    """
    r = np.asarray(r, dtype=float)
    med = np.median(r)
    # Floor the spread: exact (noise-free) data has sigma ~ 1e-16 and must not flag rounding noise.
    sigma = max(robust_sigma(r), 1e-9 * max(1.0, float(np.max(np.abs(r)))), 1e-12)
    z = (r - med) / sigma
    return np.abs(z) > threshold, z
