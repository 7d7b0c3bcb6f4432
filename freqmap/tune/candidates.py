"""Command-filter candidates and their residual vibration, delay and smoothing, analytic (offline).

Every candidate is scored the same way, after Singer & Seering (1990): the lowest mode of the crane is a
damped second-order system with natural frequency f and damping ratio zeta (pole ``p = -zeta w + j w_d``,
``w = 2 pi f``, ``w_d = w sqrt(1 - zeta^2)``), the operator gives a step command, and the filter turns it
into ``G(s) / s``. Once the filter has settled, the mode rings with the amplitude of an unfiltered step times

    V = |G(p)|                                                        (residual vibration, fraction)

(the residue of ``G(s) U(s) P(s)`` at the mode's pole). It does not depend on how the command drives the
mode (valve flow, cylinder velocity), only on the filter. For an impulse train ``G(s) = sum A_i e^{-s t_i}``
this is Singer & Seering's ``sqrt(C^2 + S^2)`` with ``C = sum A_i e^{zeta w t_i} cos(w_d t_i)`` and
``S = sum A_i e^{zeta w t_i} sin(w_d t_i)``. Singer & Seering (and Klipper) also multiply by
``e^{-zeta w t_N}``, i.e. compare with an unfiltered step given at the last impulse; V here compares with
an unfiltered step given at the same instant as the command, which is what a crane operator sees and is
larger by ``e^{zeta w t_N}`` (at most 1.19 for zeta = 0.02 and the 1.5-period 2-hump EI). Undamped both agree.

Candidates
----------
- input shapers (:mod:`freqmap.runtime.shapers`) designed at the map's f1 and the design damping ratio:
  ``G(s) = sum A_i exp(-s t_i)``, ``t_i = c_i / (f_map sqrt(1 - zeta_d^2))``;
- the thesis's adaptive low-pass (eq. 3.12) at ``w_f = tuning 2 pi f_map``:
  ``G(s) = w_f^2 / (s^2 + 2 zeta_f w_f s + w_f^2)``, zeta_f = 0.95 (section 3.2.1);
- the amplifier card's ramp (section 4.2) of ramp time T_r for a full-scale step: a linear ramp of
  duration T_r, ``G(s) = (1 - e^{-s T_r}) / (s T_r)``. A step to a fraction a of full scale ramps in
  ``a T_r`` and rings more; full scale is the ramp's best case.

Delay is the mean delay of the step response, ``integral(1 - y(t)) dt`` [s] (``sum A_i t_i`` for a
shaper, ``2 zeta_f / w_f`` for the low-pass, ``T_r / 2`` for a ramp). Smoothing is the 5-95 % transition
time of the step response [s] (how long a command change is spread over; the low-pass's is
about 3.8 / w_f at zeta_f = 0.95).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from freqmap._checks import parse_name_number
from freqmap.errors import ValidationError
from freqmap.runtime import RampLimiter
from freqmap.runtime.lowpass import AdaptiveLowPass2
from freqmap.runtime.shapers import EI_VIBRATION_TOLERANCE, SHAPERS, InputShaper, shaper_impulses

__all__ = ["Candidate", "DEFAULT_CANDIDATES", "EI_SHAPERS", "LOWPASS_ZETA", "candidate", "delay_s", "make_filter",
           "residual", "step_response", "transition_time_s"]

#: Damping factor of the thesis's low-pass (section 3.2.1, "critical", 0.9-1.0) [-].
LOWPASS_ZETA = 0.95
#: The shapers designed for a vibration tolerance V (Singhose's EI family).
EI_SHAPERS = ("ei", "2hump_ei")
#: Candidates scored by default: the five shapers, the low-pass at 20/25/30 % (section 4.5.1) and the two
#: ramps of section 4.2.
DEFAULT_CANDIDATES = ("zv", "mzv", "zvd", "ei", "2hump_ei", "lp20", "lp25", "lp30", "ramp0.4", "ramp0.8")


@dataclass(frozen=True)
class Candidate:
    """One command filter.

    Attributes
    ----------
    name : str
        ``zv``, ``mzv``, ``zvd``, ``ei``, ``2hump_ei``, ``lp<percent>`` or ``ramp<seconds>``.
    family : str
        ``"shaper"``, ``"lowpass"`` or ``"ramp"``.
    value : float
        Low-pass tuning [-] (fraction of f1) or ramp time [s]; 0 for a shaper.
    """

    name: str
    family: str
    value: float = 0.0
    #: Vibration tolerance V [-] an EI shaper is designed for (None: the runtime's EI_VIBRATION_TOLERANCE).
    vibration_tolerance: float | None = None

    @property
    def design_tolerance(self) -> float:
        """V [-] of the EI designs (the runtime default unless set); unused by the other shapers."""
        return EI_VIBRATION_TOLERANCE if self.vibration_tolerance is None else self.vibration_tolerance

    @property
    def label(self) -> str:
        """Human-readable name, e.g. ``EI``, ``low-pass 25 %``, ``ramp 0.4 s``."""
        if self.family == "shaper":
            base = {"2hump_ei": "2-hump EI"}.get(self.name, self.name.upper())
            return base + (f" (V {100 * self.vibration_tolerance:g} %)" if self.vibration_tolerance is not None
                           and self.name in EI_SHAPERS else "")
        if self.family == "lowpass":
            return f"low-pass {100 * self.value:g} %"
        return f"ramp {self.value:g} s"

    @property
    def reading(self) -> str:
        """How the name was read, in words with units (``tune`` prints it before the scoring)."""
        if self.family == "shaper":
            return f"input shaper {self.name} designed at the map's f1"
        if self.family == "lowpass":
            return f"adaptive low-pass at {100 * self.value:g} % of the map's f1 (eq. 3.28), zeta {LOWPASS_ZETA:g}"
        return f"ramp limiter, 0 -> full scale in {self.value:g} s"


def candidate(name: str) -> Candidate:
    """Parse a candidate name (``ei``, ``lp25``, ``ramp0.4``); ValidationError names the allowed forms."""
    n = name.strip().lower()
    if n in SHAPERS:
        return Candidate(n, "shaper")
    try:
        if n.startswith("lp") and n[2:]:
            t = parse_name_number(n[2:], n, "candidate", "tuning [%]") / 100.0
            if 0.0 < t < 0.5:
                return Candidate(n, "lowpass", t)
        elif n.startswith("ramp") and n[4:]:
            t = parse_name_number(n[4:], n, "candidate", "ramp time [s]")
            if 0.0 < t <= 10.0:
                return Candidate(n, "ramp", t)
    except ValidationError as exc:
        if "leading zero" in str(exc):  # the hint says which names were likely meant
            raise
    raise ValidationError(f"candidate {name!r}: expected one of {', '.join(SHAPERS)}, lp<percent> with "
                          "0 < percent < 50 (e.g. lp25) or ramp<seconds> with 0 < seconds <= 10 (e.g. ramp0.4)")


def _pole(f_hz, zeta):
    w = 2.0 * np.pi * np.asarray(f_hz, dtype=float)
    z = np.asarray(zeta, dtype=float)
    return -z * w + 1j * w * np.sqrt(1.0 - z * z)


def residual(c: Candidate, f_design_hz, f_true_hz, zeta_true=0.0, zeta_design=0.0):
    """Residual vibration V = |G(p)| [fraction] of candidate ``c`` after a step command (module docstring).

    Parameters
    ----------
    c : Candidate
        The filter.
    f_design_hz : float or array_like
        f1 the filter is scheduled on (the map's) [Hz], > 0.
    f_true_hz : float or array_like
        Natural frequency of the mode that rings [Hz], > 0.
    zeta_true : float or array_like, default 0.0
        Damping ratio of that mode [-], in [0, 1).
    zeta_design : float, default 0.0
        Damping ratio the shaper is designed for [-] (shapers only).

    Returns
    -------
    numpy.ndarray or float
        V [-] (1 = as much vibration as an unfiltered step), broadcast over the inputs.
    """
    fd = np.asarray(f_design_hz, dtype=float)
    p = _pole(f_true_hz, zeta_true)
    if c.family == "shaper":
        amps, cycles = shaper_impulses(c.name, zeta_design, c.design_tolerance)
        scale = 1.0 / (fd * math.sqrt(1.0 - zeta_design ** 2))
        g = sum(a * np.exp(-p * (t * scale)) for a, t in zip(amps, cycles, strict=True))
    elif c.family == "lowpass":
        wf = c.value * 2.0 * np.pi * fd  # eq. 3.12, omega = tuning 2 pi f1 (section 3.2.3)
        g = wf * wf / (p * p + 2.0 * LOWPASS_ZETA * wf * p + wf * wf)
        g = g + 0.0 * fd
    else:
        tr = c.value
        g = (1.0 - np.exp(-p * tr)) / (p * tr) + 0.0 * fd
    v = np.abs(g)
    return float(v) if v.ndim == 0 else v


def delay_s(c: Candidate, f_design_hz, zeta_design: float = 0.0):
    """Mean delay of the step response [s] (module docstring) at the map's f1 [Hz]."""
    fd = np.asarray(f_design_hz, dtype=float)
    if c.family == "shaper":
        amps, cycles = shaper_impulses(c.name, zeta_design, c.design_tolerance)
        d = sum(a * t for a, t in zip(amps, cycles, strict=True)) / (fd * math.sqrt(1.0 - zeta_design ** 2))
    elif c.family == "lowpass":
        d = 2.0 * LOWPASS_ZETA / (c.value * 2.0 * np.pi * fd)
    else:
        d = 0.5 * c.value + 0.0 * fd
    return float(d) if np.ndim(d) == 0 else d


def make_filter(c: Candidate, sample_time_s: float, zeta_design: float = 0.0, min_f1_hz: float = 0.2):
    """The runtime object of a candidate and a per-sample function ``step(u, f1_hz) -> float``.

    Shapers and the low-pass are scheduled on f1; the ramp ignores it (10 V full scale).
    """
    if c.family == "shaper":
        filt = InputShaper(sample_time_s, c.name, zeta=zeta_design, min_f1_hz=min_f1_hz,
                           vibration_tolerance=c.design_tolerance)
        return filt, filt.step
    if c.family == "lowpass":
        filt = AdaptiveLowPass2(sample_time_s, zeta=LOWPASS_ZETA, tuning=c.value)
        return filt, filt.step
    filt = RampLimiter(sample_time_s, c.value, full_scale_v=10.0)
    return filt, lambda u, _f1: 0.1 * filt.step(10.0 * u)  # u = 1 is full scale (10 V); output as a fraction


def step_response(c: Candidate, f1_hz: float, sample_time_s: float = 1e-3, duration_s: float | None = None,
                  zeta_design: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Unit-step response of the runtime filter at a constant f1 (time [s], output [-], ends at 1)."""
    if duration_s is None:
        duration_s = max(6.0 / f1_hz, 12.0 / (2 * np.pi * f1_hz * max(c.value, 0.05)), 2.0 * c.value)
    n = int(round(duration_s / sample_time_s))
    _filt, step = make_filter(c, sample_time_s, zeta_design, min_f1_hz=min(0.2, 0.5 * f1_hz))
    y = np.empty(n)
    for k in range(n):
        y[k] = step(1.0, f1_hz)
    return np.arange(n) * sample_time_s, y


def transition_time_s(c: Candidate, f1_hz: float, sample_time_s: float = 1e-3, zeta_design: float = 0.0) -> float:
    """Smoothing: the 5-95 % transition time of the runtime filter's step response at f1 [s]."""
    t, y = step_response(c, f1_hz, sample_time_s, zeta_design=zeta_design)
    above5 = np.flatnonzero(y >= 0.05)
    above95 = np.flatnonzero(y >= 0.95)
    # an input sample enters at the start of its sample: time of sample k is k h, the first is 0
    return float(t[above95[0]] - t[above5[0]]) if above95.size and above5.size else math.nan
