"""Residual vibration by a short time simulation of the mode, driven by the runtime filter (offline check).

The analytic score of :func:`freqmap.tune.residual` assumes continuous filters. This module runs the
*runtime* objects (:class:`freqmap.runtime.InputShaper`, :class:`~freqmap.runtime.AdaptiveLowPass2`,
:class:`~freqmap.runtime.RampLimiter`) at the controller's sample time on a unit step, feeds their output
(zero-order hold) to the damped second-order mode ``x'' + 2 zeta w x' + w^2 x = w^2 v`` (exact
discretisation: the state-transition matrix of one sample), and fits the free ringing after the filter
has settled, ``x - 1 = e^{-zeta w t} (a cos w_d t + b sin w_d t)`` (linear least squares, zeta and w
known). The ratio of ``sqrt(a^2 + b^2)`` to the same fit for an unfiltered step is the residual V.
The f1 the filter is scheduled on may change during the command (``f_design_hz`` as a function of time).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from scipy.linalg import expm
from scipy.signal import lfilter, ss2tf

from freqmap.tune.candidates import Candidate, make_filter

__all__ = ["mode_response", "simulated_residual"]


def mode_response(v: np.ndarray, f_hz: float, zeta: float, sample_time_s: float) -> np.ndarray:
    """Response x of the unit-gain mode (f [Hz], zeta [-]) to the sampled input v (zero-order hold)."""
    w = 2.0 * math.pi * f_hz
    a = np.array([[0.0, 1.0], [-w * w, -2.0 * zeta * w]])
    m = expm(np.block([[a, np.array([[0.0], [w * w]])], [np.zeros((1, 3))]]) * sample_time_s)
    phi, gam = m[:2, :2], m[:2, 2:]
    num, den = ss2tf(phi, gam, np.array([[1.0, 0.0]]), np.zeros((1, 1)))  # x_{k+1} = phi x_k + gam v_k, out x_k[0]
    return lfilter(num[0], den, np.asarray(v, dtype=float))


def _ring_amplitude(t: np.ndarray, e: np.ndarray, f_hz: float, zeta: float) -> float:
    w = 2.0 * math.pi * f_hz
    wd = w * math.sqrt(1.0 - zeta * zeta)
    env = np.exp(-zeta * w * t)
    basis = np.column_stack([env * np.cos(wd * t), env * np.sin(wd * t)])
    (a, b), *_ = np.linalg.lstsq(basis, e, rcond=None)
    return float(math.hypot(a, b))


def simulated_residual(c: Candidate, f_design_hz: float | Callable[[float], float], f_true_hz: float,
                       zeta_true: float = 0.0, zeta_design: float = 0.0, sample_time_s: float = 1e-3,
                       settle_s: float | None = None, window_periods: float = 4.0) -> float:
    """Residual vibration V [-] of candidate ``c`` after a unit step, by simulation (module docstring).

    Parameters
    ----------
    c : Candidate
        The filter.
    f_design_hz : float or callable
        f1 the filter is scheduled on [Hz], or a function of time [s] -> f1 [Hz].
    f_true_hz, zeta_true : float
        The mode that rings [Hz], [-].
    zeta_design : float
        Shaper design damping ratio [-].
    sample_time_s : float
        Controller sample time [s].
    settle_s : float, optional
        Start of the fit window [s]; default: when the filter's output is within 1e-6 of 1.
    window_periods : float
        Length of the fit window in periods of the mode [-].
    """
    fd = f_design_hz if callable(f_design_hz) else (lambda _t, f=float(f_design_hz): f)
    h = sample_time_s
    f_lo = min(fd(0.0), f_true_hz)
    n_max = int(round((60.0 / f_lo + (c.value if c.family == "ramp" else 0.0)) / h))
    _filt, step = make_filter(c, h, zeta_design, min_f1_hz=0.5 * f_lo)
    v = np.empty(n_max)
    for k in range(n_max):
        v[k] = step(1.0, fd(k * h))
    t = np.arange(n_max) * h
    if settle_s is None:
        off = np.flatnonzero(np.abs(v - 1.0) > 1e-6)
        settle_s = (off[-1] + 1) * h if off.size else 0.0
    n_win = int(round(window_periods / f_true_hz / h))
    i0 = int(math.ceil(settle_s / h)) + 1
    if i0 + n_win > n_max:
        raise ValueError(f"the filter did not settle within {n_max * h:.3g} s")
    sl = slice(i0, i0 + n_win)
    x = mode_response(v, f_true_hz, zeta_true, h)
    raw = mode_response(np.ones(n_max), f_true_hz, zeta_true, h)
    # the unfiltered step's input enters one sample earlier than the filtered (ZOH of the same sample)
    amp = _ring_amplitude(t[sl], x[sl] - 1.0, f_true_hz, zeta_true)
    amp_raw = _ring_amplitude(t[sl], raw[sl] - 1.0, f_true_hz, zeta_true)
    return amp / amp_raw
