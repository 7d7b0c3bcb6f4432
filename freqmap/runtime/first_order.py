"""First-order low-pass baseline of the command filter (Kovanen 2003, eq. 3.11, corrected; section 4.2).

``H(s) = w / (s + w)`` (the list of printing errors corrects eq. 3.11 to this form), Tustin-discretised,
with a fixed corner frequency or one set per sample from f1 like :class:`freqmap.runtime.lowpass.AdaptiveLowPass2`.
Per-sample code: numpy and the standard library only, ``__slots__`` state, plain float arithmetic.
"""

from __future__ import annotations

import math

import numpy as np

from freqmap._checks import (
    bad_f1,
    bad_input,
    bad_omega,
    check_finite,
    check_max_omega_h,
    check_positive,
    check_sample_time,
    check_tuning,
)
from freqmap.errors import ValidationError
from freqmap.runtime.lowpass import TWO_PI

__all__ = ["FirstOrderLowPass", "first_order_tustin_coefficients"]

_isfinite = math.isfinite


def first_order_tustin_coefficients(omega_rad_s: float, sample_time_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Tustin coefficients of the corrected eq. 3.11, H(s) = w / (s + w).

    Parameters
    ----------
    omega_rad_s : float
        Filter frequency [rad/s], > 0.
    sample_time_s : float
        Sample time [s], > 0.

    Returns
    -------
    b, a : numpy.ndarray
        ``b = g [1, 1]``, ``a = [1, -(1 - q)/(1 + q)]`` with ``q = w h / 2`` and ``g = q / (1 + q)``.
    """
    w = check_positive("omega_rad_s", omega_rad_s, "rad/s")
    h = check_sample_time(sample_time_s)
    q = 0.5 * w * h
    g = q / (1.0 + q)
    return np.array([g, g]), np.array([1.0, -(1.0 - q) / (1.0 + q)])


class FirstOrderLowPass:
    """First-order low-pass, corrected eq. 3.11 H(s) = w / (s + w), Tustin, fixed or per-sample omega.

    Its only state is the output y. A trapezoidal step of ``dy/dt = w (u - y)`` is the bilinear
    transform for a fixed w, and it has no state-scaling transient when w changes.

    Parameters
    ----------
    sample_time_s : float
        Sample time h [s], > 0.
    cutoff_hz : float or None, default None
        Fixed corner frequency [Hz], used by ``step(command)`` without ``f1_hz``. Must satisfy
        2 pi cutoff_hz h <= max_omega_h.
    tuning : float, default 0.25
        Fraction of f1 used as the corner frequency by ``step(command, f1_hz)`` [-], in (0, 0.5).
        No warning here: the 0.2-0.3 recommendation of section 4.5.1 is for the second-order filter.
    max_omega_h : float, default 0.5
        Nyquist guard: omega is clamped to ``max_omega_h / h`` [rad/s]; allowed (0, 1]. Beyond
        omega h = 2 the Tustin pole turns negative and the output rings.
    initial_value : float, default 0.0
        Steady state the filter starts in.
    """

    __slots__ = ("_h", "_half_h", "_omega_fixed", "_omega_scale", "_omega_max", "_tuning", "_y", "_u_prev", "_omega")

    def __init__(
        self,
        sample_time_s: float,
        cutoff_hz: float | None = None,
        tuning: float = 0.25,
        max_omega_h: float = 0.5,
        initial_value: float = 0.0,
    ) -> None:
        self._h = check_sample_time(sample_time_s)
        self._half_h = 0.5 * self._h
        self._tuning = check_tuning(tuning, warn=False)
        self._omega_scale = self._tuning * TWO_PI
        max_wh = check_max_omega_h(max_omega_h)
        self._omega_max = max_wh / self._h
        if cutoff_hz is None:
            self._omega_fixed = 0.0
        else:
            f = check_positive("cutoff_hz", cutoff_hz, "Hz")
            w = TWO_PI * f
            if w > self._omega_max:
                raise ValidationError(
                    f"cutoff_hz must be <= max_omega_h / (2 pi h) = {self._omega_max / TWO_PI:.6g} Hz, got {cutoff_hz!r}"
                )
            self._omega_fixed = w
        self._omega = 0.0
        self.reset(initial_value)

    @property
    def output(self) -> float:
        """Latest output [command unit]."""
        return self._y

    @property
    def omega_rad_s(self) -> float:
        """Omega applied in the latest step, after clamping [rad/s]."""
        return self._omega

    @property
    def max_omega_rad_s(self) -> float:
        """Nyquist-guard clamp of omega [rad/s]."""
        return self._omega_max

    def reset(self, value: float = 0.0) -> None:
        """Set the steady state at ``value`` (y = u_prev = value).

        Parameters
        ----------
        value : float
            Steady-state input and output [command unit].
        """
        v = check_finite("value", value)
        self._y = v
        self._u_prev = v

    def step(self, command: float, f1_hz: float | None = None) -> float:
        """Filter one sample.

        Parameters
        ----------
        command : float
            Input sample [command unit], finite.
        f1_hz : float or None
            Lowest natural frequency [Hz]; omega = tuning * 2 pi f1_hz. If None, the fixed
            ``cutoff_hz`` from the constructor is used (ValueError if there is none).

        Returns
        -------
        float
            Filtered command.
        """
        if f1_hz is None:
            w = self._omega_fixed
            if w == 0.0:
                raise ValidationError("f1_hz is required: this FirstOrderLowPass has no fixed cutoff_hz")
        else:
            if not (f1_hz > 0.0 and f1_hz < math.inf):
                raise bad_f1(f1_hz)
            w = self._omega_scale * f1_hz
        return self.step_omega(command, w)

    def step_omega(self, command: float, omega_rad_s: float) -> float:
        """Filter one sample with omega given [rad/s] (finite, > 0; clamped to `max_omega_rad_s`).

        Parameters
        ----------
        command : float
            Input sample [command unit], finite.
        omega_rad_s : float
            Corner frequency [rad/s].

        Returns
        -------
        float
            Filtered command.
        """
        if not _isfinite(command):
            raise bad_input("command", command)
        w = omega_rad_s
        if not (w > 0.0 and w < math.inf):
            raise bad_omega(omega_rad_s)
        if w > self._omega_max:
            w = self._omega_max
        self._omega = w
        u = float(command)
        q = w * self._half_h  # w / c_a
        # eq. 3.11 (corrected) with s from eq. 3.26: y (1 + q) = y_prev (1 - q) + q (u + u_prev)
        y = (self._y * (1.0 - q) + q * (u + self._u_prev)) / (1.0 + q)
        self._u_prev = u
        self._y = y
        return y
