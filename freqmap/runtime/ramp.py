"""Ramp function (rate limiter) of the machines' amplifier cards (Kovanen 2003, section 4.2).

The baseline the adaptive filter is compared with. Per-sample code: standard library only, ``__slots__``
state, plain float arithmetic.
"""

from __future__ import annotations

import math

from freqmap._checks import bad_input, check_finite, check_positive, check_sample_time

__all__ = ["RampLimiter", "RAMP_TIME_NORMAL_S", "RAMP_TIME_SLOW_S"]

#: Ramp times compared in section 4.2 [s].
RAMP_TIME_NORMAL_S = 0.4
RAMP_TIME_SLOW_S = 0.8

_isfinite = math.isfinite


class RampLimiter:
    """Rate limiter ("ramp function") of the machines' amplifier cards, section 4.2.

    The output moves towards the command at no more than ``full_scale_v / ramp_time_s`` [V/s]. A
    full-scale step therefore takes ``ramp_time_s``. Section 4.2 compares 0.4 s (normal,
    `RAMP_TIME_NORMAL_S`) and 0.8 s (slow, `RAMP_TIME_SLOW_S`).

    Parameters
    ----------
    sample_time_s : float
        Sample time h [s], > 0.
    ramp_time_s : float
        Time for a 0 -> full-scale change [s], > 0.
    full_scale_v : float, default 10.0
        Valve command full scale [V], > 0.
    initial_value : float, default 0.0
        Initial output [V].
    """

    __slots__ = ("_h", "_rate_v_s", "_max_delta_v", "_y")

    def __init__(
        self, sample_time_s: float, ramp_time_s: float, full_scale_v: float = 10.0, initial_value: float = 0.0
    ) -> None:
        self._h = check_sample_time(sample_time_s)
        ramp = check_positive("ramp_time_s", ramp_time_s, "s")
        fs = check_positive("full_scale_v", full_scale_v, "V")
        self._rate_v_s = fs / ramp
        self._max_delta_v = self._rate_v_s * self._h
        self.reset(initial_value)

    @property
    def rate_v_s(self) -> float:
        """Rate limit [V/s]."""
        return self._rate_v_s

    @property
    def output(self) -> float:
        """Latest output [V]."""
        return self._y

    def reset(self, value: float = 0.0) -> None:
        """Set the output to ``value`` [V]."""
        self._y = check_finite("value", value)

    def step(self, command_v: float) -> float:
        """Move one sample towards ``command_v`` [V] at the rate limit; returns the output [V]."""
        if not _isfinite(command_v):
            raise bad_input("command_v", command_v)
        y = self._y
        d = float(command_v) - y
        m = self._max_delta_v
        if d > m:
            y += m
        elif d < -m:
            y -= m
        else:
            y = float(command_v)
        self._y = y
        return y
