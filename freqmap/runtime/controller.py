"""Per-sample crane controller: payload estimate -> frequency map -> adaptive filter (+ semi-active damping).

One :class:`Controller` per crane, configured from a coefficient file and a crane variant. Each
:meth:`Controller.step` takes the joystick commands and sensor readings of one sample and returns the
valve commands; the internal signals are kept on a preallocated :class:`ControllerOutput` (mutated in
place, so a step allocates nothing beyond float scalars). numpy and the standard library only.

Signal flow per sample (thesis sections 3.2.3, 3.2.4, 3.3):

1. tip mass m: from the lift-cylinder pressures and the strokes (eq. 3.54, Figure 4.9, eq. 4.1-4.2),
   or given directly (``tip_mass_kg``) to bypass the estimator;
2. F = F(X, Y, m, s_E) [Hz] from the coefficient file (eq. 3.22-3.23), clamped to its validity box;
3. each joystick channel through its own adaptive low-pass with omega = tuning 2 pi F [rad/s] (eq. 3.28);
4. the lift valve command plus the semi-active damping term U_damp (eq. 3.61), active in the +/-2 V band.
"""

from __future__ import annotations

import math

from freqmap.runtime.damping import SemiActiveDamper
from freqmap.runtime.frequency_map import FrequencyMap
from freqmap.runtime.lowpass import AdaptiveLowPass2
from freqmap.runtime.payload import PayloadEstimator

__all__ = ["Controller", "ControllerOutput"]


class ControllerOutput:
    """Valve commands [V] and internal signals of the latest sample (mutated in place)."""

    __slots__ = ("lift_valve_v", "jib_valve_v", "tip_mass_kg", "f1_hz", "omega_rad_s", "damping_v",
                 "clamped", "holding")

    def __init__(self) -> None:
        self.lift_valve_v = self.jib_valve_v = 0.0
        self.tip_mass_kg = self.f1_hz = self.omega_rad_s = self.damping_v = 0.0
        self.clamped = self.holding = False

    def as_dict(self) -> dict:
        """The signals as a plain dict (allocates; for logging, not for the per-sample loop)."""
        return {k: getattr(self, k) for k in self.__slots__}


class Controller:
    """Adaptive command filter with payload estimate and optional semi-active damping.

    Parameters
    ----------
    frequency_map : FrequencyMap or str
        The crane's coefficient file (or a loaded map).
    crane : freqmap.variants.schema.CraneVariant
        The variant (kinematics, masses, lift-cylinder areas) for the payload estimate and damping.
    sample_time_s : float
        Controller sample time h [s].
    tuning : float, default 0.25
        Filter frequency as a fraction of f1 (section 4.5.1).
    zeta : float, default 0.95
        Filter damping ratio (section 3.2.1).
    damping : bool, default True
        Add semi-active damping to the lift valve command (section 3.3).
    damping_gain : float, default 1.0
        Gain of the damping term (1-2, section 4.5).
    estimator_kwargs : dict, optional
        Passed to :class:`freqmap.runtime.payload.PayloadEstimator`.
    """

    def __init__(self, frequency_map, crane, sample_time_s: float, tuning: float = 0.25, zeta: float = 0.95,
                 damping: bool = True, damping_gain: float = 1.0, estimator_kwargs: dict | None = None) -> None:
        self.map = frequency_map if isinstance(frequency_map, FrequencyMap) else FrequencyMap.load(frequency_map)
        self.crane = crane
        self.sample_time_s = float(sample_time_s)
        self.tuning = float(tuning)
        self.lift_filter = AdaptiveLowPass2(sample_time_s, zeta=zeta, tuning=tuning)
        self.jib_filter = AdaptiveLowPass2(sample_time_s, zeta=zeta, tuning=tuning)
        self.estimator = PayloadEstimator(crane, sample_time_s, **(estimator_kwargs or {}))
        cyl = crane.lift_cylinder
        self.damper = (SemiActiveDamper(sample_time_s, piston_area_m2=cyl.piston_area_m2,
                                        rod_side_area_m2=cyl.rod_side_area_m2, gain=damping_gain)
                       if damping else None)
        lo, hi = crane.tip.tip_mass_range_kg
        self._m_lo, self._m_hi = float(lo), float(hi)
        b = self.map.box
        self._box = (*b["lift_stroke_m"], *b["jib_stroke_m"], *b["tip_mass_kg"], *b["extension_m"])
        self.out = ControllerOutput()

    def step(self, joystick_lift_v: float, joystick_jib_v: float, lift_stroke_m: float, jib_stroke_m: float,
             extension_m: float = 0.0, lift_pressure_a_pa: float = math.nan, lift_pressure_b_pa: float = math.nan,
             tip_mass_kg: float | None = None) -> ControllerOutput:
        """Process one sample; returns the (reused) :class:`ControllerOutput`.

        Parameters
        ----------
        joystick_lift_v, joystick_jib_v : float
            Operator commands [V].
        lift_stroke_m, jib_stroke_m, extension_m : float
            Measured strokes X, Y and extension s_E [m].
        lift_pressure_a_pa, lift_pressure_b_pa : float
            Lift-cylinder piston- and rod-side pressures [Pa] (needed unless ``tip_mass_kg`` is given).
        tip_mass_kg : float, optional
            Known total tip mass [kg]; bypasses the estimator.

        Returns
        -------
        ControllerOutput
            The same object every call: valve commands [V], tip mass [kg], f1 [Hz], omega [rad/s],
            damping term [V] and the clamped / holding flags of this sample.
        """
        out = self.out
        if tip_mass_kg is None:
            m = self.estimator.step(lift_stroke_m, jib_stroke_m, extension_m, lift_pressure_a_pa,
                                    lift_pressure_b_pa)
            out.holding = self.estimator.holding
        else:
            m = float(tip_mass_kg)
            out.holding = False
        m = self._m_lo if m < self._m_lo else (self._m_hi if m > self._m_hi else m)
        f1 = self.map.lowest_frequency_hz_scalar(lift_stroke_m, jib_stroke_m, m, extension_m)
        omega = self.tuning * 2.0 * math.pi * f1  # rad/s only inside the filter maths
        lift = self.lift_filter.step_omega(joystick_lift_v, omega)
        jib = self.jib_filter.step_omega(joystick_jib_v, omega)
        damp = 0.0
        if self.damper is not None and lift_pressure_a_pa == lift_pressure_a_pa:  # not NaN
            damp = self.damper.step(joystick_lift_v, lift_stroke_m, lift_pressure_a_pa, lift_pressure_b_pa)
        out.lift_valve_v = lift + damp
        out.jib_valve_v = jib
        out.tip_mass_kg, out.f1_hz, out.omega_rad_s, out.damping_v = m, f1, omega, damp
        x0, x1, y0, y1, m0, m1, e0, e1 = self._box
        out.clamped = not (x0 <= lift_stroke_m <= x1 and y0 <= jib_stroke_m <= y1 and m0 <= m <= m1
                           and e0 <= extension_m <= e1)
        return out

