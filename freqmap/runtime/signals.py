"""Offline, vectorised helpers for the command filters (may allocate; not for the per-sample loop).

``derivatives``: backward finite differences of a sampled signal (acceleration and jerk of a velocity
command, Kovanen 2003, Figures 3.4, 3.5, 4.3). ``simulate``: run a per-sample filter over an array.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from freqmap._checks import check_sample_time
from freqmap.errors import ValidationError

__all__ = ["Derivatives", "derivatives", "simulate"]


class Derivatives(NamedTuple):
    """First, second and third backward differences of a sampled signal.

    For a velocity command these are acceleration [unit/s], jerk [unit/s^2] and snap [unit/s^3]
    (Figures 3.4, 3.5, 4.3).
    """

    first: np.ndarray
    second: np.ndarray
    third: np.ndarray


def derivatives(signal: np.ndarray, sample_time_s: float) -> Derivatives:
    """Backward finite differences of order 1, 2 and 3, divided by h, h^2 and h^3.

    The signal is taken to be at rest before its first sample (the sample before is ``signal[0]``),
    so every output has the length of ``signal`` and starts at zero. With a velocity command as the
    input, ``first`` is the acceleration and ``second`` the jerk that section 3.2.1 relates to the
    excitation of structural vibration.

    Parameters
    ----------
    signal : array_like, shape (n,)
        Sampled signal, e.g. a velocity command [V] or a velocity [m/s].
    sample_time_s : float
        Sample time h [s], > 0.

    Returns
    -------
    Derivatives
        ``(first, second, third)``, each shape (n,).
    """
    h = check_sample_time(sample_time_s)
    x = np.asarray(signal, dtype=float)
    if x.ndim != 1 or x.size == 0:
        raise ValidationError(f"signal must be a non-empty 1-D array, got shape {x.shape}")
    d1 = np.diff(x, prepend=x[0]) / h
    d2 = np.diff(d1, prepend=0.0) / h
    d3 = np.diff(d2, prepend=0.0) / h
    return Derivatives(d1, d2, d3)


def simulate(filter_obj, commands: np.ndarray, f1_hz: float | np.ndarray | None = None, initial: float | None = None) -> np.ndarray:
    """Run a per-sample filter over an array of commands.

    Parameters
    ----------
    filter_obj : object with ``step``
        `AdaptiveLowPass2`, `FirstOrderLowPass`, `RampLimiter` or anything with ``step(command)``
        or ``step(command, f1_hz)``.
    commands : array_like, shape (n,)
        Input samples [command unit].
    f1_hz : float or array_like of shape (n,), optional
        Lowest natural frequency per sample [Hz]. If given, ``filter_obj.step(command, f1)`` is
        called; if None, ``filter_obj.step(command)``.
    initial : float, optional
        If given, ``filter_obj.reset(initial)`` is called first. Otherwise the filter continues from
        its current state.

    Returns
    -------
    numpy.ndarray, shape (n,)
        Filter outputs.
    """
    u = np.asarray(commands, dtype=float)
    if u.ndim != 1:
        raise ValidationError(f"commands must be a 1-D array, got shape {u.shape}")
    if initial is not None:
        filter_obj.reset(initial)
    out = np.empty_like(u)
    step = filter_obj.step
    ul = u.tolist()
    if f1_hz is None:
        for k, c in enumerate(ul):
            out[k] = step(c)
    else:
        f = np.broadcast_to(np.asarray(f1_hz, dtype=float), u.shape).tolist()
        for k, (c, fk) in enumerate(zip(ul, f, strict=True)):
            out[k] = step(c, fk)
    return out
