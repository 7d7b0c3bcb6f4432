"""Input shapers ZV, MZV, ZVD, EI and 2-hump EI, scheduled on the map's f1 (per sample, allocation-free).

An input shaper convolves the command with a few impulses ``A_i`` at times ``t_i`` chosen so that the
vibration each impulse excites in a second-order mode (natural frequency f, damping ratio zeta) cancels
that of the others. Runs on a controller at a fixed sample time ``h``, one sample at a time, with the
standard library only: plain float arithmetic on ``__slots__`` attributes and a ring buffer of past inputs
that is allocated once in the constructor. Frequencies are Hz at every interface; rad/s only inside the
filter maths, and named so.

Designs (amplitudes; times in periods ``T_d = 1 / f_d`` of the damped mode, ``f_d = f sqrt(1 - zeta^2)``,
``K = exp(-zeta pi / sqrt(1 - zeta^2))``)
---------------------------------------------------------------------------------------------------
=========  =====================================================  ==========================  ==========
shaper     amplitudes (before normalising to sum 1)               times [T_d]                 source
=========  =====================================================  ==========================  ==========
zv         1, K                                                    0, 1/2                      [1]_
zvd        1, 2K, K^2                                              0, 1/2, 1                   [1]_
mzv        1 - 1/sqrt2, (sqrt2 - 1) K', (1 - 1/sqrt2) K'^2         0, 3/8, 3/4                 [3]_, [4]_
           with K' = exp(-0.75 zeta pi / sqrt(1 - zeta^2))
ei         (1 + V)/4, (1 - V)/2 K, (1 + V)/4 K^2                   0, 1/2, 1                   [2]_, [4]_
2hump_ei   a1, (1/2 - a1) K, (1/2 - a1) K^2, a1 K^3                0, 1/2, 1, 3/2              [2]_, [4]_
           a1 = (3 X^2 + 2 X + 3 V^2) / (16 X), X = (V^2 (sqrt(1 - V^2) + 1))^(1/3)
=========  =====================================================  ==========================  ==========

V is the vibration tolerance of the EI designs, ``EI_VIBRATION_TOLERANCE`` = 5 %. ZV and ZVD are exact
for any zeta (Singer & Seering 1990); the damped MZV, EI and 2-hump EI are the small-damping forms
(exact at zeta = 0; Klipper uses the same), adequate for the crane's lowest mode (zeta about 0.02).
Undamped robustness (residual vibration <= 5 % for a frequency error within; ``tests/runtime/
test_shapers.py`` checks every edge): zv +/-3.2 %, mzv -4.9 .. +5.5 %, zvd +/-14.4 %, ei +/-20.0 %,
2hump_ei +/-36.2 %. Durations 0.5, 0.75, 1, 1 and 1.5 periods.

Following an f1 that changes during a command
---------------------------------------------
The map's f1 changes while the crane moves (pose, payload estimate). ``InputShaper`` places its impulses
in the *phase* of the damped mode, ``tau(t) = integral(omega_d dt)`` [rad], with ``omega_d = 2 pi f1(t)
sqrt(1 - zeta^2)`` taken every sample, the same time warp the adaptive low-pass uses (see
:mod:`freqmap.runtime.lowpass`). Impulse i reads the input at the past instant ``t_i^*(t)`` where the phase
was ``theta_i = 2 pi t_i / T_d`` lower: ``tau(t_i^*) = tau(t) - theta_i``, linearly interpolated between the
stored samples. For a constant f1 this is exactly the shaper of the table (delays ``theta_i / omega_d``). For
a varying f1:

- ``tau`` is continuous and strictly increasing, so every read instant ``t_i^*(t)`` moves *continuously and
  forward only*: a change of f1 never replays an older input nor skips a newer one. The output is a
  convex combination of inputs that really were commanded in the last ``theta_max / omega_d`` seconds
  (all amplitudes are positive and sum to 1), so it stays within their range, a monotone command stays
  monotone, and a frequency step mid-command gives no step or spike (tested with f1 halving and doubling
  in the middle of a ramp and of a step command).
- The alternative of redesigning the delays from the current f1 each sample (``realisation="scaled"``,
  kept for comparison) makes the read instants jump when f1 jumps: a drop of f1 by half moves them back
  by half the shaper's length and replays a command that was already given (a spike back towards the old
  level), a rise skips part of it (a step).

Sizing: the ring buffer holds ``theta_max / (omega_d,min h)`` samples, ``omega_d,min`` from ``min_f1_hz``;
below it f1 is clamped (so the stored history always covers the whole shaper). Above, omega is clamped to
``max_omega_h / h`` as in the low-pass (at least 12.6 samples per period).

References
----------
.. [1] Singer, N. C., Seering, W. P., 1990, "Preshaping command inputs to reduce system vibration",
   J. Dyn. Sys., Meas., Control 112(1), 76-82.
.. [2] Singhose, W., Seering, W., Singer, N., 1994, "Residual vibration reduction using vector diagrams to
   generate shaped inputs", J. Mech. Design 116(2), 654-659; Singhose, W. E., Porter, L. J., Tuttle, T. D.,
   Singer, N. C., 1997, "Vibration reduction using multi-hump input shapers", J. Dyn. Sys., Meas., Control
   119(2), 320-326.
.. [3] Singhose, W., 1997, "Command generation for flexible systems", PhD thesis, MIT (modified ZV).
.. [4] Klipper 3D-printer firmware, ``klippy/extras/shaper_defs.py`` (MZV, damped EI forms as used there).
"""

from __future__ import annotations

import math

from freqmap._checks import (
    bad_f1,
    bad_input,
    bad_omega,
    check_finite,
    check_max_omega_h,
    check_positive,
    check_range,
    check_sample_time,
)
from freqmap.errors import ValidationError

__all__ = [
    "DEFAULT_SHAPER_ZETA",
    "EI_VIBRATION_TOLERANCE",
    "InputShaper",
    "MAX_BUFFER_SAMPLES",
    "REALISATIONS",
    "SHAPERS",
    "SHAPER_ZETA_RANGE",
    "shaper_impulses",
]

#: Shaper names, in order of length (robustness grows with it).
SHAPERS = ("zv", "mzv", "zvd", "ei", "2hump_ei")
#: Vibration tolerance V of the EI designs [-] (Singhose et al.: 5 %).
EI_VIBRATION_TOLERANCE = 0.05
#: Design damping ratios accepted [-]: a crane's lowest mode has a few percent; 0.3 keeps K > 0.37.
SHAPER_ZETA_RANGE = (0.0, 0.3)
#: Design damping ratio used when none is given [-] (Controller, ``freqmap filter``, ``freqmap export
#: --shaper``): the lowest mode's damping of the crane. The coefficient file carries no damping ratios, so it
#: is this constant: the TJ71F72 sweep (out/tj71f72/eigendata.parquet, 260 points) has damping_ratio_1 median
#: 0.0140, 5-95 % 0.0087-0.026 (0.024 at 0 kg down to 0.010 at 800 kg); ``freqmap tune`` designs at 0.016.
#: Designed at 0.015, a mode damped anywhere in 0.007-0.026 keeps at most 1.7 % residual vibration from the
#: damping mismatch alone (ZV; MZV 1.0 %, ZVD 0.03 %, 2-hump EI 0.4 %), against 3.9 % for the undamped ZV.
DEFAULT_SHAPER_ZETA = 0.015
#: Realisations of InputShaper (module docstring): impulse times in the phase, or redesigned per sample.
REALISATIONS = ("phase", "scaled")
#: Largest ring buffer accepted [samples] (2 x 8 MB of floats); refused before allocating.
MAX_BUFFER_SAMPLES = 1_000_000

_TWO_PI = 2.0 * math.pi
_isfinite = math.isfinite


def shaper_impulses(kind: str, zeta: float = 0.0,
                    vibration_tolerance: float = EI_VIBRATION_TOLERANCE) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """Amplitudes and times of a shaper (module docstring table), amplitudes normalised to sum 1.

    Parameters
    ----------
    kind : {"zv", "mzv", "zvd", "ei", "2hump_ei"}
        Shaper.
    zeta : float, default 0.0
        Design damping ratio of the mode [-], in `SHAPER_ZETA_RANGE`.
    vibration_tolerance : float, default 0.05
        V of the EI designs [-], in (0, 0.2].

    Returns
    -------
    amplitudes : tuple of float
        A_i [-], positive, sum 1.
    times_periods : tuple of float
        t_i in periods of the damped mode [-] (multiply by ``1 / f_d`` for seconds), t_0 = 0.
    """
    z = check_range("zeta", zeta, *SHAPER_ZETA_RANGE, why="design damping ratio of the shaped mode")
    v = check_range("vibration_tolerance", vibration_tolerance, 1e-6, 0.2)
    s = math.sqrt(1.0 - z * z)
    k = math.exp(-z * math.pi / s)
    if kind == "zv":  # Singer & Seering 1990
        a, t = (1.0, k), (0.0, 0.5)
    elif kind == "zvd":  # Singer & Seering 1990
        a, t = (1.0, 2.0 * k, k * k), (0.0, 0.5, 1.0)
    elif kind == "mzv":  # Singhose 1997; Klipper's damped form
        k3 = math.exp(-0.75 * z * math.pi / s)
        a1 = 1.0 - 1.0 / math.sqrt(2.0)
        a, t = (a1, (math.sqrt(2.0) - 1.0) * k3, a1 * k3 * k3), (0.0, 0.375, 0.75)
    elif kind == "ei":  # Singhose, Seering & Singer 1994
        a1 = 0.25 * (1.0 + v)
        a, t = (a1, 0.5 * (1.0 - v) * k, a1 * k * k), (0.0, 0.5, 1.0)
    elif kind == "2hump_ei":  # Singhose, Porter, Tuttle & Singer 1997
        v2 = v * v
        x = (v2 * (math.sqrt(1.0 - v2) + 1.0)) ** (1.0 / 3.0)
        a1 = (3.0 * x * x + 2.0 * x + 3.0 * v2) / (16.0 * x)
        a2 = (0.5 - a1) * k
        a, t = (a1, a2, a2 * k, a1 * k ** 3), (0.0, 0.5, 1.0, 1.5)
    else:
        raise ValidationError(f"shaper kind {kind!r} is not one of {SHAPERS}")
    total = sum(a)
    return tuple(x / total for x in a), t


class InputShaper:
    """Input shaper scheduled on f1, impulses placed in the phase of the damped mode (module docstring).

    A drop-in for :class:`freqmap.runtime.AdaptiveLowPass2`: ``step(command, f1_hz)`` and
    ``step_omega(command, omega_rad_s)``, where omega is the mode's undamped natural frequency
    ``2 pi f1`` (the shaper is designed *at* f1: `tuning` is 1.0, so a caller computing
    ``filt.tuning * 2 pi f1`` serves both).

    Parameters
    ----------
    sample_time_s : float
        Controller sample time h [s], > 0.
    kind : {"zv", "mzv", "zvd", "ei", "2hump_ei"}, default "ei"
        Shaper (`SHAPERS`).
    zeta : float, default 0.0
        Design damping ratio of the mode [-] (damped forms), in `SHAPER_ZETA_RANGE`.
    min_f1_hz : float, default 0.2
        Lowest f1 followed [Hz]; sizes the ring buffer (``duration(min_f1_hz) / h`` samples); a lower f1 is
        clamped to it.
    max_omega_h : float, default 0.5
        Per-sample clamp ``omega <= max_omega_h / h`` [rad/s], as in the low-pass.
    realisation : {"phase", "scaled"}, default "phase"
        ``"phase"``: impulse times in the phase integral(omega_d dt) (no step or spike when f1 changes).
        ``"scaled"``: delays recomputed from the current f1 each sample (for comparison only).
    initial_value : float, default 0.0
        Steady state the shaper starts in (see `reset`).
    vibration_tolerance : float, default 0.05
        V of the EI designs [-].
    """

    __slots__ = ("_h", "_kind", "_zeta", "_amps", "_thetas", "_cycles", "_n", "_damped", "_w_min", "_w_max",
                 "_size", "_u", "_tau", "_ptr", "_k", "_tau_now", "_scaled", "_omega", "_y")

    def __init__(self, sample_time_s: float, kind: str = "ei", zeta: float = 0.0, min_f1_hz: float = 0.2,
                 max_omega_h: float = 0.5, realisation: str = "phase", initial_value: float = 0.0,
                 vibration_tolerance: float = EI_VIBRATION_TOLERANCE) -> None:
        self._h = check_sample_time(sample_time_s)
        amps, cycles = shaper_impulses(kind, zeta, vibration_tolerance)
        self._kind = kind
        self._zeta = float(zeta)
        self._amps = amps
        self._cycles = cycles
        self._thetas = tuple(_TWO_PI * c for c in cycles)  # phase offsets theta_i [rad]
        self._n = len(amps)
        self._damped = math.sqrt(1.0 - self._zeta ** 2)  # omega_d / omega_n
        f_min = check_positive("min_f1_hz", min_f1_hz, "Hz")
        self._w_min = _TWO_PI * f_min
        self._w_max = check_max_omega_h(max_omega_h) / self._h
        if self._w_min >= self._w_max:
            raise ValidationError(f"min_f1_hz = {f_min!r} Hz is above the Nyquist guard "
                                  f"{self._w_max / _TWO_PI:.4g} Hz (max_omega_h / (2 pi h))")
        if realisation not in REALISATIONS:
            raise ValidationError(f"realisation must be one of {REALISATIONS}, got {realisation!r}")
        self._scaled = realisation == "scaled"
        span = self._thetas[-1] / (self._w_min * self._damped * self._h)  # samples the longest delay needs
        size = int(math.ceil(span)) + 3
        if size > MAX_BUFFER_SAMPLES:
            raise ValidationError(
                f"{kind} at min_f1_hz = {f_min:g} Hz and h = {self._h:g} s needs a ring buffer of {size:,} samples "
                f"(at most {MAX_BUFFER_SAMPLES:,}); raise min_f1_hz or the sample time")
        self._size = size
        self._u = [0.0] * size  # past inputs (ring buffer, allocated once)
        self._tau = [0.0] * size  # phase at each stored sample [rad] ("phase")
        self._ptr = [0] * self._n  # per impulse: absolute index of the last sample with tau <= target
        self._omega = 0.0
        self.reset(initial_value)

    # ---- read-only properties -----------------------------------------------------------------
    @property
    def kind(self) -> str:
        """Shaper name."""
        return self._kind

    @property
    def zeta(self) -> float:
        """Design damping ratio [-]."""
        return self._zeta

    @property
    def tuning(self) -> float:
        """Frequency the shaper is set to as a fraction of f1 [-]: always 1.0 (see the class docstring)."""
        return 1.0

    @property
    def amplitudes(self) -> tuple[float, ...]:
        """Impulse amplitudes A_i [-] (sum 1)."""
        return self._amps

    @property
    def times_periods(self) -> tuple[float, ...]:
        """Impulse times in periods of the damped mode [-]."""
        return self._cycles

    @property
    def buffer_samples(self) -> int:
        """Ring-buffer length [samples]."""
        return self._size

    @property
    def omega_rad_s(self) -> float:
        """Undamped omega applied in the latest step, after clamping [rad/s]; 0.0 before the first step."""
        return self._omega

    @property
    def output(self) -> float:
        """Latest output [command unit]."""
        return self._y

    def duration_s(self, f1_hz: float) -> float:
        """Length of the shaper (last impulse time) at a constant f1 [s]."""
        return self._cycles[-1] / (check_positive("f1_hz", f1_hz, "Hz") * self._damped)

    # ---- state ------------------------------------------------------------------------------
    def reset(self, value: float = 0.0) -> None:
        """Put the shaper in the steady state at ``value``: the stored history is ``value`` everywhere."""
        v = check_finite("value", value)
        n = self._size
        step = self._thetas[-1] + 1.0  # history spaced wider than the shaper: any read lands inside it
        for j in range(n):
            self._u[j] = v
            self._tau[j] = (j - (n - 1)) * step
        self._k = n - 1  # absolute index of the latest sample (its slot is k % n)
        self._tau_now = 0.0
        for i in range(self._n):
            self._ptr[i] = n - 2
        self._y = v

    def _rebase(self) -> None:
        # keeps tau small so that tau - theta_i keeps its digits on a machine that runs for months
        off = self._tau_now
        for j in range(self._size):
            self._tau[j] -= off
        self._tau_now = 0.0

    # ---- per sample -------------------------------------------------------------------------
    def step(self, command: float, f1_hz: float) -> float:
        """Shape one sample designed at f1_hz [Hz] (finite, > 0); returns the shaped command."""
        if not (f1_hz > 0.0 and f1_hz < math.inf):
            raise bad_f1(f1_hz)
        return self.step_omega(command, _TWO_PI * f1_hz)

    def step_omega(self, command: float, omega_rad_s: float) -> float:
        """Shape one sample.

        Parameters
        ----------
        command : float
            Input sample [command unit], finite.
        omega_rad_s : float
            Undamped natural frequency of the shaped mode, 2 pi f1 [rad/s], finite and > 0; clamped to
            [2 pi min_f1_hz, max_omega_h / h].

        Returns
        -------
        float
            Shaped command [same unit as ``command``].
        """
        if not _isfinite(command):
            raise bad_input("command", command)
        w = omega_rad_s
        if not (w > 0.0 and w < math.inf):
            raise bad_omega(omega_rad_s)
        if w < self._w_min:
            w = self._w_min
        elif w > self._w_max:
            w = self._w_max
        self._omega = w
        wd_h = w * self._damped * self._h  # phase advance of this sample [rad]
        n = self._size
        k = self._k + 1
        slot = k % n
        u = float(command)
        ubuf = self._u
        tbuf = self._tau
        tau = self._tau_now + wd_h
        ubuf[slot] = u
        tbuf[slot] = tau
        self._k = k
        self._tau_now = tau
        amps = self._amps
        thetas = self._thetas
        y = amps[0] * u
        if self._scaled:
            for i in range(1, self._n):
                d = thetas[i] / wd_h  # delay [samples] from the current f1 only
                j = int(d)
                frac = d - j
                a = ubuf[(k - j) % n]
                b = ubuf[(k - j - 1) % n]
                y += amps[i] * (a + frac * (b - a))
        else:
            ptr = self._ptr
            for i in range(1, self._n):
                target = tau - thetas[i]
                p = ptr[i]
                tq = tbuf[(p + 1) % n]
                while tq <= target:  # read instants only move forward (tau increases)
                    p += 1
                    tq = tbuf[(p + 1) % n]
                ptr[i] = p
                tp = tbuf[p % n]
                up = ubuf[p % n]
                y += amps[i] * (up + (target - tp) / (tq - tp) * (ubuf[(p + 1) % n] - up))
            if tau > 1.0e6:
                self._rebase()
        self._y = y
        return y
