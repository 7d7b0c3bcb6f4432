"""Loading cycles: an operator model that drives the crane through waypoints, payload events, cycle metrics.

A cycle scenario (``[command] profile = "cycle"``) replaces the fixed joystick profile by an operator who looks
at the crane (closed loop, one decision per controller sample):

* **waypoints** in cylinder strokes, in order: e.g. reach out to the log on the ground, *grab* it, lift it clear,
  swing towards the load space, *drop* it on the bunk. The operator drives both joysticks at once towards the
  waypoint, each channel with a proportional law that saturates at ``max_joystick_v`` (full push far from the
  target, easing off inside ``slow_zone_m`` of stroke) and a hand that moves the joystick at most
  ``joystick_rate_v_s`` (a rate limit: the command shapes a person gives, neither steps nor ramps of a card).
  He is used to his machine: he lets go early by what is still to come, judging the stroke where it will
  stop, s + ds/dt (D + ``anticipation_s``), D the controller's mean delay
  (:meth:`freqmap.simulate.ControllerSpec.delay_s`: for a linear filter of unit gain the stroke still to come
  after the joystick stops at a constant rate is exactly rate x D) and ``anticipation_s`` his own lead
  (reaction, spool);
* a *pass-through* waypoint (``settle = false``) is left as soon as the grapple is within ``pass_tolerance_m``;
  a *settle* waypoint waits until the grapple is within ``position_tolerance_m`` of it **and** it has stopped
  swinging: its sway (half the peak-to-peak of the tip position over the last ``sway_window_s``, the larger of
  x and y) is below ``sway_threshold_m``; then the joysticks go to 0 for ``dwell_s`` (the grapple closes or
  opens) while the tip mass changes by ``payload_kg`` (a grab adds the log, a release removes it; spread over
  the dwell, :meth:`freqmap.model.DynamicCrane.set_tip_mass_kg`), which the payload estimate sees in the
  lift pressures;
* **end criterion**: after the last waypoint's dwell, the grapple within ``position_tolerance_m`` and its sway
  below ``sway_threshold_m``; the cycle time runs from the first joystick motion to that instant. The run
  goes on ``tail_s`` after it (the residual sway is measured there too), or ends at ``duration_s`` with the
  cycle not done (cycle time NaN).

The grapple position the operator judges is the rigid-kinematics tip (:func:`freqmap.variants.kinematics.pose`)
of the measured strokes, linearised about each waypoint (a Jacobian computed once: a person aims at the log,
the boom's static sag is the same for every controller); the sway is the measured tip (elastic, in time).

The time-domain crane is planar: the slew is not modelled, so the swing between grab and bunk is a move in
the boom plane (the slew's own time and sway are not in the cycle time; 3D cycles are not supported).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from freqmap._checks import check_known_keys, check_range
from freqmap.errors import ValidationError, where
from freqmap.simulate.metrics import highpass
from freqmap.variants import CraneVariant
from freqmap.variants.kinematics import pose

__all__ = ["CYCLE_KEYS", "DONE", "SWAY_CORNER_FRACTION", "CycleSpec", "Operator", "Waypoint", "cycle_metrics",
           "parse_cycle", "tip_jacobian"]

CYCLE_KEYS = ("profile", "max_joystick_v", "joystick_rate_v_s", "slow_zone_m", "anticipation_s", "position_tolerance_m",
              "pass_tolerance_m", "sway_threshold_m", "sway_window_s", "tail_s", "waypoints")
_WAYPOINT_KEYS = ("name", "lift_stroke_m", "jib_stroke_m", "settle", "dwell_s", "payload_kg")
#: Window [s] over which the operator judges the stroke rates (a person does not follow the 1-5 Hz ringing).
RATE_WINDOW_S = 0.3
#: A channel within this of its target stroke [m] is not moved.
CHANNEL_TOLERANCE_M = 1e-3
#: A correction move pushes at this fraction of ``max_joystick_v``; it starts once the strokes move slower
#: than STOPPED_RATE_M_S [m/s].
CORRECTION_FRACTION = 0.4
STOPPED_RATE_M_S = 0.005
#: Within the tolerance the operator lets go of the joysticks; he corrects again beyond this x the tolerance.
HOLD_HYSTERESIS = 1.5
#: Operator phase recorded after the end criterion held (the waypoint index runs 0 .. n-1 before).
DONE = -2.0


@dataclass(frozen=True)
class Waypoint:
    """One target of the operator (module docstring); strokes [m], dwell [s], tip-mass change [kg]."""

    name: str
    lift_stroke_m: float
    jib_stroke_m: float
    settle: bool = False
    dwell_s: float = 0.0
    payload_kg: float = 0.0


@dataclass(frozen=True)
class CycleSpec:
    """The operator and the end criterion of a loading cycle (module docstring); SI units."""

    waypoints: tuple[Waypoint, ...]
    max_joystick_v: float = 8.0
    joystick_rate_v_s: float = 40.0
    slow_zone_m: float = 0.04
    anticipation_s: float = 0.15
    position_tolerance_m: float = 0.08
    pass_tolerance_m: float = 0.4
    sway_threshold_m: float = 0.03
    sway_window_s: float = 1.0
    tail_s: float = 3.0

    def masses_kg(self, start_kg: float) -> list[float]:
        """Tip mass [kg] while moving to each waypoint (before its payload event), starting at ``start_kg``."""
        out, m = [], start_kg
        for w in self.waypoints:
            out.append(m)
            m += w.payload_kg
        return out

    def final_mass_kg(self, start_kg: float) -> float:
        """Tip mass [kg] after the last event."""
        return start_kg + sum(w.payload_kg for w in self.waypoints)


def _num(sec: Mapping[str, Any], key: str, at, lo: float, hi: float, unit: str, default: float) -> float:
    v = sec.get(key, default)
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(float(v)):
        raise ValidationError(f"{at(key)} = {v!r}: expected a finite number [{unit}]")
    return check_range(at(key), v, lo, hi, unit)


def parse_cycle(sec: Mapping[str, Any], crane: CraneVariant, start_mass_kg: float, origin: str) -> CycleSpec:
    """Validate a ``[command]`` table with ``profile = "cycle"`` (module docstring for the keys)."""
    check_known_keys(sec, CYCLE_KEYS, origin, "command.")
    at = lambda k: where(origin, "command." + k)  # noqa: E731
    d = CycleSpec(())
    kw = {k: _num(sec, k, at, lo, hi, u, getattr(d, k)) for k, lo, hi, u in (
        ("max_joystick_v", 0.5, 10.0, "V"), ("joystick_rate_v_s", 1.0, 1000.0, "V/s"),
        ("slow_zone_m", 0.002, 0.5, "m"), ("anticipation_s", 0.0, 2.0, "s"), ("position_tolerance_m", 0.005, 2.0, "m"),
        ("pass_tolerance_m", 0.01, 5.0, "m"), ("sway_threshold_m", 0.001, 1.0, "m"),
        ("sway_window_s", 0.1, 10.0, "s"), ("tail_s", 0.0, 60.0, "s"))}
    raw = sec.get("waypoints")
    if not isinstance(raw, list) or not raw or not all(isinstance(w, Mapping) for w in raw):
        raise ValidationError(f"{at('waypoints')}: expected one or more [[command.waypoints]] tables")
    lift_r, jib_r = crane.lift_cylinder.stroke_range_m, crane.jib_cylinder.stroke_range_m
    m_lo, m_hi = crane.tip.tip_mass_range_kg
    wps, mass = [], start_mass_kg
    for i, w in enumerate(raw):
        wat = lambda k, i=i: where(origin, f"command.waypoints[{i}].{k}")  # noqa: E731
        check_known_keys(w, _WAYPOINT_KEYS, origin, f"command.waypoints[{i}].")
        for k in ("lift_stroke_m", "jib_stroke_m"):
            if k not in w:
                raise ValidationError(f"{wat(k)}: missing (a waypoint needs lift_stroke_m and jib_stroke_m)")
        settle = w.get("settle", False)
        if not isinstance(settle, bool):
            raise ValidationError(f"{wat('settle')} = {settle!r}: expected true or false")
        name = w.get("name", f"waypoint{i}")
        if not isinstance(name, str) or not name.strip():
            raise ValidationError(f"{wat('name')} = {name!r}: expected a name")
        wp = Waypoint(name, _num(w, "lift_stroke_m", wat, *lift_r, "m", 0.0),
                      _num(w, "jib_stroke_m", wat, *jib_r, "m", 0.0), settle,
                      _num(w, "dwell_s", wat, 0.0, 60.0, "s", 0.0), _num(w, "payload_kg", wat, -1e4, 1e4, "kg", 0.0))
        mass += wp.payload_kg
        if not m_lo <= mass <= m_hi:
            raise ValidationError(f"{wat('payload_kg')} = {wp.payload_kg:g} kg: the tip mass after it, {mass:g} kg, "
                                  f"is outside crane {crane.name}'s range [{m_lo:g}, {m_hi:g}] kg")
        wps.append(wp)
    if not wps[-1].settle:
        raise ValidationError(f"{at('waypoints')}: the last waypoint must have settle = true (the end criterion)")
    return CycleSpec(tuple(wps), **kw)


def tip_jacobian(crane: CraneVariant, lift_stroke_m: float, jib_stroke_m: float,
                 extension_m: float = 0.0) -> np.ndarray:
    """d(tip x, y) / d(lift, jib stroke) [m/m] of the rigid kinematics (central differences, 1 mm)."""
    e = 1e-3
    cols = []
    for dx, dy in ((e, 0.0), (0.0, e)):
        hi = pose(crane, lift_stroke_m + dx, jib_stroke_m + dy, extension_m).j5
        lo = pose(crane, lift_stroke_m - dx, jib_stroke_m - dy, extension_m).j5
        cols.append((np.asarray(hi) - np.asarray(lo)) / (2 * e))
    return np.column_stack(cols)


class Operator:
    """The operator of a :class:`CycleSpec` (module docstring), one :meth:`step` per controller sample.

    Parameters
    ----------
    spec : CycleSpec
    crane : CraneVariant
    sample_time_s : float
        Controller sample time [s].
    start_mass_kg : float
        Tip mass at the start [kg].
    extension_m : float
        Extension of the pose [m] (fixed during the cycle).
    """

    def __init__(self, spec: CycleSpec, crane: CraneVariant, sample_time_s: float, start_mass_kg: float,
                 extension_m: float = 0.0) -> None:
        self.spec, self.h = spec, float(sample_time_s)
        self.jac = [tip_jacobian(crane, w.lift_stroke_m, w.jib_stroke_m, extension_m) for w in spec.waypoints]
        n = max(2, int(round(spec.sway_window_s / self.h)))
        self._tip = np.zeros((n, 2))  # ring buffer of the measured tip (x, y) [m]
        self._n_tip = 0
        self._n_rate = max(1, int(round(RATE_WINDOW_S / self.h)))
        self._strokes = np.zeros((self._n_rate + 1, 2))  # ring buffer of the strokes, for their rate
        self.index = 0
        self.mode = "move"
        self.mass_kg = float(start_mass_kg)
        self._mass_before = float(start_mass_kg)
        self._dwell_left = 0.0
        self._joy = [0.0, 0.0]
        self._holding = False
        self._target: tuple[float, float] | None = None
        self._level, self._dir, self._released = 0.0, [1.0, 1.0], [True, True]
        self._delay_s = 0.0
        self._rate = np.zeros(2)  # stroke rates [m/s] the operator sees
        self.done_s: float | None = None
        self.last_sway_m = math.nan

    def _sway_m(self) -> float:
        """Half peak-to-peak of the tip over the window, the larger of x and y [m] (inf until the window is full)."""
        if self._n_tip < len(self._tip):
            return math.inf
        r = self._tip.max(axis=0) - self._tip.min(axis=0)
        return 0.5 * float(max(r[0], r[1]))

    def _segment(self, target: tuple[float, float], seen: np.ndarray, level_v: float) -> None:
        """Start one decisive move per channel towards ``target`` at ``level_v`` [V]."""
        self._target = target
        self._level = level_v
        self._dir = [math.copysign(1.0, target[i] - seen[i]) for i in (0, 1)]
        self._released = [abs(target[i] - seen[i]) < CHANNEL_TOLERANCE_M for i in (0, 1)]

    def _toward(self, target: tuple[float, float], seen: np.ndarray) -> tuple[float, float]:
        """Joysticks of the current move: pushed at the move's level, eased off inside ``slow_zone_m`` of where
        the stroke will stop, let go for the rest of the move once that reaches the target (no reversal)."""
        s = self.spec
        if target != self._target:
            self._segment(target, seen, s.max_joystick_v)
        zone, dv = s.slow_zone_m, s.joystick_rate_v_s * self.h
        lead = self._delay_s + s.anticipation_s + 0.5 * RATE_WINDOW_S  # the mean stroke is half a window old
        for i in (0, 1):
            want = 0.0
            if not self._released[i]:
                remaining = (target[i] - (seen[i] + self._rate[i] * lead)) * self._dir[i]
                if remaining <= 0.0:
                    self._released[i] = True
                else:
                    want = self._dir[i] * self._level * min(1.0, remaining / zone)
            self._joy[i] += max(-dv, min(dv, want - self._joy[i]))  # the hand's rate
        return self._joy[0], self._joy[1]

    def _release(self) -> tuple[float, float]:
        dv = self.spec.joystick_rate_v_s * self.h
        for i in (0, 1):
            self._joy[i] -= max(-dv, min(dv, self._joy[i]))
        return self._joy[0], self._joy[1]

    def step(self, t_s: float, lift_stroke_m: float, jib_stroke_m: float, tip_x_m: float,
             tip_y_m: float, delay_s: float = 0.0) -> tuple[float, float]:
        """Joystick (lift, jib) [V] for this sample, from the measured strokes [m] and tip [m] and the
        controller's mean delay ``delay_s`` [s]; :attr:`mass_kg` is the tip mass to apply now, :attr:`index`
        the current waypoint (or :data:`DONE`)."""
        s = self.spec
        self._delay_s = float(delay_s)
        self._tip[self._n_tip % len(self._tip)] = (tip_x_m, tip_y_m)
        k = self._n_tip % len(self._strokes)
        self._strokes[k] = (lift_stroke_m, jib_stroke_m)
        if self._n_tip >= self._n_rate:  # mean rate over RATE_WINDOW_S (the ringing at f1 averages out)
            old = self._strokes[(k - self._n_rate) % len(self._strokes)]
            self._rate = (self._strokes[k] - old) / (self._n_rate * self.h)
        self._n_tip += 1
        if self.mode == "done":
            return self._release()
        wp = s.waypoints[self.index]
        # where the grapple is, as a person judges it: the strokes' mean over the rate window (not the ringing)
        seen = self._strokes.mean(axis=0) if self._n_tip > len(self._strokes) else self._strokes[k]
        ds = np.array([seen[0] - wp.lift_stroke_m, seen[1] - wp.jib_stroke_m])
        err = float(np.hypot(*(self.jac[self.index] @ ds)))
        if self.mode == "dwell":
            self._dwell_left -= self.h
            rate = wp.payload_kg * self.h / wp.dwell_s if wp.dwell_s > 0.0 else 0.0
            self.mass_kg += rate
            if self._dwell_left <= 1e-12:
                self._next()
            return self._release()
        target = (wp.lift_stroke_m, wp.jib_stroke_m)
        stopped = all(self._released) and float(np.max(np.abs(self._rate))) < STOPPED_RATE_M_S
        if not wp.settle:
            # passed, or the move ended short of it (let go early): on to the next waypoint either way
            if err <= s.pass_tolerance_m or (stopped and target == self._target):
                self._next()
                wp = s.waypoints[self.index]
                target = (wp.lift_stroke_m, wp.jib_stroke_m)
            return self._toward(target, seen)
        # a settle waypoint (or the end): close enough, the operator lets go and waits for the grapple to
        # be still; he corrects again only beyond HOLD_HYSTERESIS x the tolerance (he does not chase the sway),
        # once the move has stopped, with a smaller push
        if err <= s.position_tolerance_m:
            self._holding = True
        elif err > HOLD_HYSTERESIS * s.position_tolerance_m:
            self._holding = False
        if not self._holding:
            if stopped and target == self._target:
                self._segment(target, seen, CORRECTION_FRACTION * s.max_joystick_v)
            return self._toward(target, seen)
        self.last_sway_m = self._sway_m()
        if err > s.position_tolerance_m and self.last_sway_m <= s.sway_threshold_m:
            self._holding = False  # still, but drifted out of the tolerance (a slow filter's tail): correct
            return self._release()
        if err <= s.position_tolerance_m and self.last_sway_m <= s.sway_threshold_m:
            if self.mode == "final":
                self.mode, self.index, self.done_s = "done", DONE, t_s
            else:
                self.mode, self._dwell_left = "dwell", wp.dwell_s
                if wp.dwell_s <= 0.0:
                    self._next()
        return self._release()

    def _next(self) -> None:
        self._holding = False
        self.mass_kg = self._mass_before + sum(w.payload_kg for w in self.spec.waypoints[: self.index + 1])
        if self.index == len(self.spec.waypoints) - 1:
            self.mode = "final"
            return
        self.index += 1
        self.mode = "move"


#: High-pass corner of the sway as a fraction of the lowest f1 along the cycle (as the pressure vibration's).
SWAY_CORNER_FRACTION = 0.5


def cycle_metrics(s: Mapping[str, np.ndarray], f1_min_hz: float) -> dict[str, float]:
    """Cycle time, sway, pressures and energy of one controller's cycle (module docstring).

    ``sway`` is the grapple's motion above the commanded one: the tip position (x, y) high-passed at
    :data:`SWAY_CORNER_FRACTION` x ``f1_min_hz`` [Hz] (the lowest f1 along the cycle; zero phase, as
    :func:`freqmap.simulate.highpass`), its magnitude hypot(x, y). ``sway_rms_m`` is its RMS from the first
    joystick motion to the end of the cycle (to the end of the run if it is not done), ``residual_sway_pp_m``
    the larger peak-to-peak of the high-passed x, y after the end criterion held (the tail).
    """
    t = s["time_s"]
    on = np.flatnonzero((np.abs(s["joystick_lift_v"]) > 0.0) | (np.abs(s["joystick_jib_v"]) > 0.0))
    start = float(t[on[0]]) if on.size else 0.0
    done = np.flatnonzero(s["cycle_phase"] == DONE)
    end = float(t[done[0]]) if done.size else math.nan
    h = float(t[1] - t[0])
    corner = SWAY_CORNER_FRACTION * f1_min_hz
    hx, hy = highpass(s["tip_x_m"], h, corner), highpass(s["tip_y_m"], h, corner)
    sway = np.hypot(hx, hy)
    in_cycle = (t >= start) & (t <= (end if done.size else t[-1]))
    tail = t >= end if done.size else np.zeros_like(t, dtype=bool)
    p = np.column_stack([s[k] for k in ("lift_pressure_a_pa", "lift_pressure_b_pa", "jib_pressure_a_pa",
                                        "jib_pressure_b_pa")])
    i_end = int(done[0]) if done.size else len(t) - 1
    return {
        "cycle_done": bool(done.size),
        "cycle_start_s": start,
        "cycle_end_s": end,
        "cycle_time_s": end - start,
        "sway_rms_m": float(np.sqrt(np.mean(sway[in_cycle] ** 2))),
        "sway_peak_m": float(np.max(sway[in_cycle])),
        "residual_sway_pp_m": (float(max(np.ptp(hx[tail]), np.ptp(hy[tail]))) if tail.sum() > 1 else math.nan),
        "peak_chamber_pressure_pa": float(p.max()),
        "min_chamber_pressure_pa": float(p.min()),
        "hydraulic_energy_j": float(s["hydraulic_energy_j"][i_end]),
        "sway_corner_hz": corner,
    }
