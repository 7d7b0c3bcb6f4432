"""The controllers in the loop: names, and per-sample steppers built from the runtime objects (unchanged).

Names (the ``controllers`` list of a scenario, ``freqmap simulate --controllers``):

``raw``
    The joystick straight to the valves.
``ramp<T>``
    The machines' ramp function (:class:`freqmap.runtime.RampLimiter`, section 4.2) with a 0 -> full-scale
    time of T seconds on both channels, e.g. ``ramp0.4`` (normal) and ``ramp0.8`` (slow).
``af<P>``
    The adaptive low-pass at P % of f1 (:class:`freqmap.runtime.Controller`: payload estimate from the
    simulated lift pressures, f1 from the coefficient file, eq. 3.28), e.g. ``af25``.
``af<P>+sa<G>``
    The same with semi-active damping of gain G on the lift valve (section 3.3, eq. 3.61), e.g. ``af25+sa1``.
``zv``, ``mzv``, ``zvd``, ``ei``, ``2hump_ei`` (optionally ``+sa<G>``)
    The input shaper of that kind in place of the low-pass (:class:`freqmap.runtime.Controller` with
    ``shaper=``, :data:`freqmap.runtime.SHAPERS`), scheduled on the map's f1 like ``af<P>`` and designed for
    the runtime's default damping ratio (:data:`freqmap.runtime.shapers.DEFAULT_SHAPER_ZETA`), e.g. ``zvd``
    or ``ei+sa1``.

The map-driven kinds (``adaptive``, ``shaper``) need a coefficient file (:attr:`ControllerSpec.needs_map`).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

from freqmap._checks import NAME_NUMBER, parse_name_number
from freqmap.errors import ValidationError
from freqmap.runtime import SHAPERS, Controller, FrequencyMap, RampLimiter
from freqmap.runtime.shapers import DEFAULT_SHAPER_ZETA, EI_VIBRATION_TOLERANCE, InputShaper, shaper_impulses
from freqmap.variants import CraneVariant

__all__ = ["ControllerSpec", "Stepper", "make_stepper", "parse_controller"]

_SHAPER_ALT = "|".join(sorted((re.escape(k) for k in SHAPERS), key=len, reverse=True))
_N = NAME_NUMBER
_PATTERN = re.compile(rf"^(?:(raw)|ramp({_N})|(?:af({_N})|({_SHAPER_ALT}))(?:\+sa({_N}))?)$")
#: Allowed ramp time [s], adaptive tuning [%] and damping gain [-].
RAMP_RANGE_S = (0.05, 5.0)
TUNING_RANGE_PCT = (5.0, 49.0)
GAIN_RANGE = (0.1, 10.0)


@dataclass(frozen=True)
class ControllerSpec:
    """A parsed controller name: ``kind`` raw / ramp / adaptive / shaper, ``value`` ramp time [s] or tuning [%],
    ``shaper`` the shaper kind (:data:`freqmap.runtime.SHAPERS`, kind ``shaper`` only), damping gain [-]."""

    name: str
    kind: str
    value: float = 0.0
    damping_gain: float = 0.0
    shaper: str | None = None
    #: Vibration tolerance V [-] of an EI shaper (None: the runtime's); set by ``freqmap tune``, not by a name.
    shaper_tolerance: float | None = None

    @property
    def needs_map(self) -> bool:
        """True for the controllers scheduled on the map's f1 (adaptive low-pass, input shaper)."""
        return self.kind in ("adaptive", "shaper")

    def delay_s(self, f1_hz: float, level_v: float, full_scale_v: float, lowpass_zeta: float = 0.95) -> float:
        """Mean delay [s] this controller adds to a command of ``level_v`` [V] at f1 ``f1_hz`` [Hz] (NaN f1:
        the filter's is not known yet, 0 for the map-driven ones): what an operator used to the machine
        anticipates (:mod:`freqmap.simulate.cycle`). Ramp: half its time to ``level_v``; low-pass (eq. 3.12):
        2 zeta / (tuning 2 pi f1); shaper: sum A_i t_i."""
        if self.kind == "ramp":
            return 0.5 * self.value * min(abs(level_v) / full_scale_v, 1.0)
        if self.kind == "raw" or not math.isfinite(f1_hz) or f1_hz <= 0.0:
            return 0.0
        if self.kind == "adaptive":
            return 2.0 * lowpass_zeta / (self.value / 100.0 * 2.0 * math.pi * f1_hz)
        z = DEFAULT_SHAPER_ZETA
        amps, periods = shaper_impulses(self.shaper, z, self.shaper_tolerance or EI_VIBRATION_TOLERANCE)
        return sum(a * t for a, t in zip(amps, periods, strict=True)) / (f1_hz * math.sqrt(1.0 - z * z))

    @property
    def label(self) -> str:
        """A human label (tables, plots)."""
        if self.kind == "raw":
            return "raw command"
        if self.kind == "ramp":
            return f"ramp {self.value:g} s"
        if self.kind == "shaper":
            return f"shaper {self.shaper}" + (f" + damping {self.damping_gain:g}" if self.damping_gain else "")
        return f"adaptive {self.value:g} %" + (f" + damping {self.damping_gain:g}" if self.damping_gain else "")

    @property
    def reading(self) -> str:
        """How the name was read, in words with units (``simulate`` prints it before the run)."""
        damp = (f", semi-active damping gain {self.damping_gain:g} (eq. 3.61)" if self.damping_gain
                else ", no damping")
        if self.kind == "raw":
            return "the joystick straight to the valves"
        if self.kind == "ramp":
            return f"ramp limiter, 0 -> full scale in {self.value:g} s"
        if self.kind == "shaper":
            return f"input shaper {self.shaper} designed at the map's f1{damp}"
        return f"adaptive low-pass at {self.value:g} % of the map's f1 (eq. 3.28){damp}"


def _bounded(v: float, lo: float, hi: float, what: str, at: str, name: str) -> float:
    if not lo <= v <= hi:
        raise ValidationError(f"{at} = {name!r}: {what} {v:g} is outside the allowed range [{lo:g}, {hi:g}]")
    return v


def parse_controller(name: object, at: str = "controller") -> ControllerSpec:
    """Parse a controller name (module docstring); ValidationError naming the field and the allowed forms."""
    m = _PATTERN.match(name.strip()) if isinstance(name, str) else None
    if m is None:
        raise ValidationError(f"{at} = {name!r}: expected raw, ramp<seconds> (ramp0.4), af<percent> (af25) or "
                              "af<percent>+sa<gain> (af25+sa1), or a shaper " + "/".join(SHAPERS) + " (zvd, ei+sa1)")
    raw, ramp, af, shaper, sa = m.groups()
    name = name.strip()
    if raw:
        return ControllerSpec("raw", "raw")
    if ramp:
        t = parse_name_number(ramp, name, at, "ramp time [s]")
        return ControllerSpec(name, "ramp", _bounded(t, *RAMP_RANGE_S, "ramp time [s]", at, name))
    gain = (_bounded(parse_name_number(sa, name, at, "damping gain [-]"), *GAIN_RANGE, "damping gain", at, name)
            if sa else 0.0)
    if shaper:
        return ControllerSpec(name, "shaper", 0.0, gain, shaper)
    tuning = _bounded(parse_name_number(af, name, at, "tuning [%]"), *TUNING_RANGE_PCT, "tuning [%]", at, name)
    return ControllerSpec(name, "adaptive", tuning, gain)


class Stepper:
    """One controller per sample: joystick + sensors -> valve commands [V] and the internal signals.

    :meth:`step` returns ``(lift_valve_v, jib_valve_v, damping_v, tip_mass_estimate_kg, f1_hz, tip_mass_std_kg,
    tip_mass_used_kg)`` (the estimate, its std and the safe-side mass the map was evaluated at, issue 25); the
    non-adaptive controllers give NaN for the masses and f1.
    """

    def __init__(self, spec: ControllerSpec, h: float, full_scale_v: float, controller: Controller | None) -> None:
        self.spec = spec
        self.controller = controller
        self.ramps = ((RampLimiter(h, spec.value, full_scale_v), RampLimiter(h, spec.value, full_scale_v))
                      if spec.kind == "ramp" else None)

    def step(self, lift_v: float, jib_v: float, lift_stroke_m: float, jib_stroke_m: float, extension_m: float,
             p_a_pa: float, p_b_pa: float, tip_mass_kg: float | None) -> tuple[float, ...]:
        if self.controller is not None:
            o = self.controller.step(lift_v, jib_v, lift_stroke_m, jib_stroke_m, extension_m, p_a_pa, p_b_pa,
                                     tip_mass_kg)
            return (o.lift_valve_v, o.jib_valve_v, o.damping_v, o.tip_mass_estimate_kg, o.f1_hz, o.tip_mass_std_kg,
                    o.tip_mass_kg)
        if self.ramps is not None:
            return self.ramps[0].step(lift_v), self.ramps[1].step(jib_v), 0.0, math.nan, math.nan, math.nan, math.nan
        return lift_v, jib_v, 0.0, math.nan, math.nan, math.nan, math.nan


def make_stepper(spec: ControllerSpec, crane: CraneVariant, h: float, fmap: FrequencyMap | None,
                 settings) -> Stepper:
    """A :class:`Stepper` for ``spec`` at sample time ``h`` [s]; the adaptive and shaper ones on ``fmap``.

    ``settings`` is a :class:`freqmap.simulate.scenario.ControllerSettings` (runtime defaults where None).
    """
    full_scale = float(crane.valves.command_range_v[1])
    if not spec.needs_map:
        return Stepper(spec, h, full_scale, None)
    if fmap is None:
        raise ValidationError(f"controller {spec.name}: needs a coefficient file")
    kw = {k: getattr(settings, k) for k in ("damping_full_scale_v", "damping_cutoff_hz", "efficiency")
          if getattr(settings, k) is not None}
    if spec.kind == "shaper":  # the low-pass's tuning/zeta stay at the runtime defaults (unused by a shaper)
        kw["shaper"] = spec.shaper
    else:
        kw.update(tuning=spec.value / 100.0, zeta=settings.zeta)
    ctrl = Controller(fmap, crane, h,
                      damping=spec.damping_gain > 0.0, damping_gain=spec.damping_gain or 1.0,
                      valve_limit_v=full_scale, estimate_mass=settings.estimate_mass, **kw)
    if spec.kind == "shaper" and spec.shaper_tolerance is not None:
        # an EI designed for another V than the runtime's default (freqmap tune): the same InputShaper the
        # Controller builds for both channels, with that V
        for attr in ("lift_filter", "jib_filter"):
            setattr(ctrl, attr, InputShaper(h, spec.shaper, zeta=DEFAULT_SHAPER_ZETA, min_f1_hz=fmap.f_min_hz,
                                            vibration_tolerance=spec.shaper_tolerance))
    return Stepper(spec, h, full_scale, ctrl)
