"""Glitches of the reference data: points a calibration must not fit (the thesis, section 3.2.1, reports
failed ADAMS static analyses behind some Appendix A values).

Two independent tests:

* *mass trend* (:func:`mass_trend_outliers`, reference data only): at each pose 1/f1^2 is close to linear in
  the tip mass (spring-mass). Each interior-mass point is predicted from a line through the other masses at its
  pose; the worst point of a pose is flagged when its deviation exceeds ``max(MASS_TREND_FLOOR_HZ,
  MASS_TREND_REL x f1)``. Needs >= 4 masses per pose (with 3 the line through the other two cannot tell which
  point is wrong).
* *model residual* (:func:`residual_outliers`): after a first fit with a robust loss, points whose residual
  exceeds ``max(RESIDUAL_FLOOR_HZ, RESIDUAL_K x 1.4826 x MAD)`` are flagged (the robust sigma of
  :func:`freqmap._stats.robust_sigma`).
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from freqmap._stats import robust_sigma

__all__ = [
    "MASS_TREND_FLOOR_HZ",
    "MASS_TREND_REL",
    "RESIDUAL_FLOOR_HZ",
    "RESIDUAL_K",
    "mass_trend_outliers",
    "residual_outliers",
]

#: Model-residual glitch threshold: max(RESIDUAL_FLOOR_HZ, RESIDUAL_K x robust sigma).
RESIDUAL_K = 4.0
RESIDUAL_FLOOR_HZ = 0.06
#: Mass-trend glitch threshold: max(MASS_TREND_FLOOR_HZ, MASS_TREND_REL x f_ref).
MASS_TREND_REL = 0.12
MASS_TREND_FLOOR_HZ = 0.1


def _pose_deviations(m: np.ndarray, f: np.ndarray, rows: list[int], rel: float,
                     floor_hz: float) -> tuple[dict[int, float], dict[int, float]]:
    """Leave-one-out deviation f - f_line [Hz] and threshold [Hz] of each interior mass of one pose."""
    u = 1.0 / f**2
    dev, thr = {}, {}
    for j, i in enumerate(rows):
        if m[j] in (m.min(), m.max()):
            continue
        o = np.arange(len(rows)) != j
        a, b = np.polyfit(m[o], u[o], 1)
        pred = a * m[j] + b
        dev[i] = float(f[j] - (1.0 / math.sqrt(pred) if pred > 0 else math.inf))
        thr[i] = max(floor_hz, rel * float(f[j]))
    return dev, thr


def mass_trend_outliers(ref: pd.DataFrame, rel: float = MASS_TREND_REL,
                        floor_hz: float = MASS_TREND_FLOOR_HZ) -> dict[int, dict]:
    """Reference points off the smooth mass trend (reference data only, no model).

    At each pose (X, Y, s_E) with >= 4 masses, 1/f1^2 is fitted as a line in the tip mass through all the other
    masses (spring-mass: 1/f1^2 = 4 pi^2 (m_eff + m)/k); the deviation of the left-out point is expressed in Hz
    (f_ref - f_line). Only *interior* masses are tested: at the lightest and heaviest mass the line would be
    extrapolated, and at 0 kg ("without gripper and rotator") another mode can be the lowest, which bends the
    trend physically. The worst point of a pose is flagged when ``|deviation| > max(floor_hz, rel x f_ref)``;
    the pose is then checked again without it (while >= 4 masses remain). With 3 masses per pose the line
    through the other two cannot tell which point is wrong: nothing is flagged (the model-residual test remains).

    Parameters
    ----------
    ref : DataFrame
        Reference points (``lift_stroke_m, jib_stroke_m, extension_m, tip_mass_kg, f1_hz`` [m, m, m, kg, Hz]).
    rel : float
        Relative threshold [-] on f_ref.
    floor_hz : float
        Smallest threshold [Hz].

    Returns
    -------
    dict
        ``row index -> {"reason": "mass-trend", "deviation_hz": float, "threshold_hz": float}``.
    """
    poses: dict[tuple, list[int]] = {}
    for i, row in ref.iterrows():
        poses.setdefault((row.lift_stroke_m, row.jib_stroke_m, row.extension_m), []).append(int(i))
    flagged: dict[int, dict] = {}
    for idx in poses.values():
        cur = list(idx)
        while len(cur) >= 4:
            dev, thr = _pose_deviations(ref.loc[cur, "tip_mass_kg"].to_numpy(), ref.loc[cur, "f1_hz"].to_numpy(),
                                        cur, rel, floor_hz)
            if not dev:
                break
            worst = max(dev, key=lambda i: abs(dev[i]) / thr[i])
            if abs(dev[worst]) <= thr[worst]:
                break
            flagged[worst] = {"reason": "mass-trend", "deviation_hz": dev[worst], "threshold_hz": thr[worst]}
            cur.remove(worst)
    return flagged


def residual_outliers(residual_hz: np.ndarray, use: np.ndarray, k: float = RESIDUAL_K,
                      floor_hz: float = RESIDUAL_FLOOR_HZ) -> tuple[np.ndarray, float]:
    """Points whose (robust-fit) residual exceeds ``max(floor_hz, k x 1.4826 x MAD)`` from the median.

    Parameters
    ----------
    residual_hz : ndarray
        Model - reference [Hz].
    use : ndarray of bool
        Points that take part (the others are never flagged).
    k : float
        Threshold in robust standard deviations [-].
    floor_hz : float
        Smallest threshold [Hz] (exact synthetic data have a robust sigma of ~0).

    Returns
    -------
    flags : ndarray of bool
    threshold_hz : float
    """
    r = residual_hz[use]
    med = float(np.median(r))
    thr = max(floor_hz, k * robust_sigma(r))
    flags = np.zeros(len(residual_hz), dtype=bool)
    flags[use] = np.abs(r - med) > thr
    return flags, thr
