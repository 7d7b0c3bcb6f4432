"""Metrics after the stop (thesis Table 4.2 and section 4.2): pure functions of sampled signals.

Definitions (t_stop: the end of the last stretch in which a joystick is not 0; the window runs from t_stop
to the end of the run):

* *vibration* of a signal: its deviation from the settled value, the mean over the window's last
  :data:`SETTLED_FRACTION` (the crane is at rest there when the run is long enough);
* *RMS*: root mean square of the vibration over the window (section 4.2's tip acceleration RMS, whose
  settled value is 0; ``lift_pressure_rms_pa`` of the piston-side pressure);
* *pressure vibration RMS* (Table 4.2's "pressure vibration"): the RMS over the window of the piston-side
  pressure high-passed at :data:`VIBRATION_CORNER_FRACTION` x f1 (second-order Butterworth, zero phase:
  ``scipy.signal.sosfiltfilt`` over the whole run), f1 the linearised model's at the pose of the stop. It
  keeps the ringing at f1 and leaves out the slow, quasi-static pressure change of the deceleration
  itself, which a slow filter spreads over seconds after the stop and which no damping can or should remove;
* *residual peak-to-peak*: max - min over the part of the window after the controller's own command
  (without the damping term) has come back to within :data:`COMMAND_DONE_FRACTION` of full scale of 0:
  what rings after the motion;
* *settling time to 5 %*: time after t_stop from which the (pressure: high-passed) vibration stays within
  5 % of its largest magnitude in the window (NaN: not within the run);
* *time to 95 % of the commanded stroke* (responsiveness): time from the first non-zero joystick until
  the lift stroke has first covered 95 % of its settled change;
* *peak valve command*: the largest |lift valve command| of the run;
* *residual ringing* (``residual_ringing_pa``): the amplitude of the lift-pressure ringing at f1, referred
  to the stop: the pressure (high-passed as the pressure vibration) is fitted after the controller's own
  command is done by a damped sinusoid ``e^{-s (t - t_stop)} (a cos w t + b sin w t) + c`` (w from the
  zero crossings, refined with the decay s on a small grid around it; a, b, c by least squares), and
  ``hypot(a, b)`` is its amplitude at t_stop; ``ringing_hz`` the frequency it rings at (the nonlinear crane
  in time may ring off the linearised f1). Two controllers' ratio is the residual vibration of the analytic score (|G(p)|, ringing
  amplitude as a fraction of an unfiltered step's), wherever each one's own command ends.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
from scipy.signal import butter, sosfiltfilt

__all__ = ["COMMAND_DONE_FRACTION", "RINGING_ZETAS", "SETTLED_FRACTION", "VIBRATION_CORNER_FRACTION", "command_stop_s",
           "highpass", "peak_to_peak", "ringing_amplitude", "rms", "run_metrics", "settled_value", "settling_time_s",
           "time_to_fraction_s"]

#: Last fraction of a window whose mean is the settled value.
SETTLED_FRACTION = 0.25
#: The command counts as done below this fraction of the valve's full scale.
COMMAND_DONE_FRACTION = 0.01
#: High-pass corner of the pressure vibration as a fraction of f1: passes f1 (gain 0.97), removes what is
#: slower than a quarter of f1 (the adaptive filter's own motion at 20-30 % of f1 by a factor 4+).
VIBRATION_CORNER_FRACTION = 0.5


def highpass(x: np.ndarray, sample_time_s: float, corner_hz: float) -> np.ndarray:
    """Zero-phase second-order Butterworth high-pass of ``x`` (``sosfiltfilt``; gain^2 of one pass)."""
    sos = butter(2, corner_hz, btype="highpass", fs=1.0 / sample_time_s, output="sos")
    return sosfiltfilt(sos, np.asarray(x, dtype=float))


def command_stop_s(t: np.ndarray, lift_v: np.ndarray, jib_v: np.ndarray) -> tuple[float, float]:
    """(start, stop) [s]: the first sample with a joystick non-zero, the sample after the last such one."""
    on = np.flatnonzero((np.abs(lift_v) > 0.0) | (np.abs(jib_v) > 0.0))
    if not on.size:
        raise ValueError("the command is zero throughout")
    return float(t[on[0]]), float(t[min(on[-1] + 1, len(t) - 1)])


def settled_value(x: np.ndarray, fraction: float = SETTLED_FRACTION) -> float:
    """Mean of the last ``fraction`` of ``x``."""
    n = max(1, int(round(fraction * len(x))))
    return float(np.mean(x[-n:]))


def rms(x: np.ndarray) -> float:
    """Root mean square."""
    x = np.asarray(x, dtype=float)
    return float(np.sqrt(np.mean(x * x))) if x.size else math.nan


def peak_to_peak(x: np.ndarray) -> float:
    """max - min (NaN for an empty array)."""
    return float(np.max(x) - np.min(x)) if len(x) else math.nan


def settling_time_s(t: np.ndarray, dev: np.ndarray, fraction: float = 0.05) -> float:
    """Time after ``t[0]`` from which ``|dev|`` stays within ``fraction`` of ``max |dev|`` [s]."""
    a = np.abs(np.asarray(dev, dtype=float))
    peak = float(a.max()) if a.size else 0.0
    if peak == 0.0:
        return 0.0
    out = np.flatnonzero(a > fraction * peak)
    i = int(out[-1]) + 1
    return float(t[i] - t[0]) if i < len(t) else math.nan


def time_to_fraction_s(t: np.ndarray, x: np.ndarray, t_start: float, fraction: float = 0.95) -> float:
    """Time from ``t_start`` until ``x`` first covers ``fraction`` of its settled change from ``x(t_start)`` [s]."""
    i0 = int(np.searchsorted(t, t_start))
    x0 = float(x[i0])
    change = settled_value(x[i0:]) - x0
    if change == 0.0:
        return math.nan
    done = np.flatnonzero((x[i0:] - x0) / change >= fraction)
    return float(t[i0 + done[0]] - t[i0]) if done.size else math.nan


#: Decay rates searched by :func:`ringing_amplitude`, as damping ratios of the mode [-], and the frequency
#: grid around the zero-crossing estimate [-].
RINGING_ZETAS = np.linspace(0.0, 0.12, 25)
RINGING_FREQUENCY_FACTORS = np.linspace(0.97, 1.03, 7)


def _crossing_hz(t: np.ndarray, x: np.ndarray) -> float:
    xx = x - np.mean(x)
    s = np.signbit(xx)
    i = np.flatnonzero(s[1:] != s[:-1])
    if i.size < 5:
        return math.nan
    tz = t[i] - xx[i] * (t[i + 1] - t[i]) / (xx[i + 1] - xx[i])
    return 1.0 / (2.0 * float(np.mean(np.diff(tz))))


def ringing_amplitude(t: np.ndarray, x: np.ndarray, t_fit_s: float, t_ref_s: float,
                      f_hz: float) -> tuple[float, float]:
    """(amplitude at ``t_ref_s``, frequency [Hz]) of the damped sinusoid fitted to ``x`` from ``t_fit_s`` on
    (module docstring, *residual ringing*; ``f_hz`` the expected frequency); NaN with under two periods."""
    sel = t >= t_fit_s - 1e-12
    tt, xx = t[sel] - t_ref_s, np.asarray(x, dtype=float)[sel]
    if f_hz <= 0.0 or tt.size < 4 or (tt[-1] - tt[0]) * f_hz < 2.0:
        return math.nan, math.nan
    f0 = _crossing_hz(tt, xx)
    f0 = f0 if math.isfinite(f0) and 0.5 * f_hz < f0 < 2.0 * f_hz else f_hz
    best = (math.inf, math.nan, math.nan)
    ones = np.ones_like(tt)
    for fac in RINGING_FREQUENCY_FACTORS:
        w = 2.0 * math.pi * f0 * fac
        cos, sin = np.cos(w * tt), np.sin(w * tt)
        for z in RINGING_ZETAS:
            env = np.exp(-z * w * tt)
            basis = np.column_stack([env * cos, env * sin, ones])
            coef, *_ = np.linalg.lstsq(basis, xx, rcond=None)
            r = float(np.sum((basis @ coef - xx) ** 2))
            if r < best[0]:
                best = (r, float(math.hypot(coef[0], coef[1])), f0 * fac)
    return best[1], best[2]


def run_metrics(s: Mapping[str, np.ndarray], full_scale_v: float, f1_hz: float) -> dict[str, float]:
    """The metrics of one controller's time series (module docstring; ``f1_hz`` the mode at the stop [Hz])."""
    t = s["time_s"]
    start, stop = command_stop_s(t, s["joystick_lift_v"], s["joystick_jib_v"])
    w = t >= stop - 1e-12
    tw = t[w]
    pa = s["lift_pressure_a_pa"][w]
    pa_dev = pa - settled_value(pa)
    pv = highpass(s["lift_pressure_a_pa"], float(t[1] - t[0]), VIBRATION_CORNER_FRACTION * f1_hz)[w]
    y = s["tip_y_m"][w]
    y_dev = y - settled_value(y)
    acc = s["tip_acceleration_y_m_s2"][w]
    own = (s["lift_valve_v"] - s["damping_v"])[w]
    busy = np.flatnonzero(np.abs(own) > COMMAND_DONE_FRACTION * full_scale_v)
    j = int(busy[-1]) + 1 if busy.size else 0
    stroke = s["lift_stroke_m"]
    ring = ringing_amplitude(tw, pv, float(tw[min(j, len(tw) - 1)]), stop, f1_hz)
    return {
        "start_s": start,
        "stop_s": stop,
        "command_done_s": float(tw[min(j, len(tw) - 1)]),
        "lift_pressure_rms_pa": rms(pa_dev),
        "lift_pressure_vibration_rms_pa": rms(pv),
        "tip_acceleration_rms_m_s2": rms(acc),
        "residual_lift_pressure_pp_pa": peak_to_peak(pa[j:]),
        "residual_tip_pp_m": peak_to_peak(y[j:]),
        "residual_ringing_pa": ring[0],
        "ringing_hz": ring[1],
        "pressure_settling_s": settling_time_s(tw, pv),
        "tip_settling_s": settling_time_s(tw, y_dev),
        "time_to_95pct_stroke_s": time_to_fraction_s(t, stroke, start),
        "lift_stroke_change_m": settled_value(stroke[w]) - float(stroke[0]),
        "peak_lift_valve_v": float(np.max(np.abs(s["lift_valve_v"]))),
        "peak_jib_valve_v": float(np.max(np.abs(s["jib_valve_v"]))),
        "tip_mass_estimate_at_stop_kg": float(s["tip_mass_estimate_kg"][w][0]),
        "f1_map_at_stop_hz": float(s["f1_map_hz"][w][0]),
    }
