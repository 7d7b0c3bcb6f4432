"""Per-sample crane controller: payload estimate -> frequency map -> command filter (+ semi-active damping).

One :class:`Controller` per crane, configured from a coefficient file and a crane variant. Each
:meth:`Controller.step` takes the joystick commands and sensor readings of one sample and returns the
valve commands; the internal signals are kept on a preallocated :class:`ControllerOutput` (mutated in
place, so a step allocates nothing beyond float scalars). numpy and the standard library only.

Signal flow per sample (thesis sections 3.2.3, 3.2.4, 3.3):

1. the sample is checked (see *Bad samples*); a bad one is rejected;
2. tip mass m: from the lift-cylinder pressures and the strokes, or given directly (``tip_mass_kg``) to bypass
   the estimator (*Payload estimate*);
3. F = F(X, Y, m, s_E) [Hz] from the coefficient file (eq. 3.22-3.23), clamped to its validity box,
   inside the map's band [f_min_hz, f_max_hz];
4. each joystick channel through its own command filter scheduled on F: by default the adaptive low-pass
   with omega = tuning 2 pi F [rad/s] (eq. 3.12, 3.28), or with ``shaper=`` an input shaper
   (:class:`freqmap.runtime.InputShaper`) designed *at* F (omega = 2 pi F, see *Command filter*);
5. the lift valve command plus the semi-active damping term (eq. 3.61), active in the +/-2 V band;
6. every valve command clipped to the valve's range +/- ``valve_limit_v`` (flag ``valve_saturated``).

Slew channel
------------
With ``lateral_map`` (a :class:`freqmap.runtime.FrequencyMap` of family "lateral", from a schema-2 coefficient
file of the 3D crane model; :meth:`Controller.from_file` loads both maps of one file) the slew joystick
``joystick_slew_v`` of :meth:`Controller.step` goes through its own command filter of the same kind
(``shaper`` choice), scheduled on the lateral (slew sway) frequency f_lat(X, Y, m, s_E) [Hz] at the same pose
and tip mass: omega = tuning 2 pi f_lat for the low-pass (eq. 3.24-3.28), 2 pi f_lat for a shaper. The
lateral map's inputs are the vertical map's (X, Y, m, s_E); the slew angle is not an input: the map is made at
one slew angle (the file's ``model.slew_angle_deg``; 0 deg = slew rack at mid stroke, the softest, so the
filter is on the slow, safe side elsewhere). Outputs ``slew_valve_v``, ``f_lateral_hz``,
``omega_lateral_rad_s`` and ``lateral_clamped`` (the *Validity* rule on the lateral map's box). Without a
lateral map there is no slew channel: ``joystick_slew_v`` must stay 0.0 (the default), and a non-zero value
raises ValidationError at that step (it would otherwise leave the controller unfiltered, or vanish), after the
bad-sample check (a non-finite or too large ``joystick_slew_v`` is a bad sample either way).

Command filter
--------------
``shaper=None`` (default): the thesis's adaptive low-pass on the lift and jib channels, at the fraction
``tuning`` of f1 (section 4.5.1: 25 %) with damping ratio ``zeta`` (section 3.2.1). ``shaper="zv" | "mzv" |
"zvd" | "ei" | "2hump_ei"`` (:data:`freqmap.runtime.SHAPERS`) replaces both low-passes by input shapers
designed at f1 itself for the mode's damping ratio ``shaper_zeta`` (default
:data:`freqmap.runtime.DEFAULT_SHAPER_ZETA`, 0.015: the coefficient file carries no damping ratios; the
reasoning is there). ``tuning`` and ``zeta`` keep meaning the low-pass's fraction of f1 and damping ratio; a
shaper does not use them (they are still checked). Both kinds take f1 from the same map at the current pose
and estimated payload, every sample; ``ControllerOutput.omega_rad_s`` is the frequency the filter ran at:
tuning 2 pi f1 for the low-pass, 2 pi f1 for a shaper. The shaper's ring buffer is sized for the map's
``f_min_hz`` (2-hump EI at 0.436 Hz and h = 0.1 ms: 34,400 floats per channel, allocated once), and like the
low-pass it follows f1 up to 0.5 / (2 pi h) Hz (40 Hz at h = 2 ms; 3.2 Hz at h = 25 ms, only allowed
without the estimator): above that it is designed at that ceiling.

Payload estimate
----------------
``estimator="motion"`` (default): :class:`freqmap.runtime.payload_motion.MotionPayloadEstimator`, the rigid-body
estimate that holds while the crane moves (issue 25), with a standard deviation and a settled flag.
``estimator="thesis"``: the thesis's :class:`freqmap.runtime.payload.PayloadEstimator` (eq. 3.54, Figure 4.9,
eq. 4.1-4.2), kept for reproduction; ``efficiency`` is its eq. 3.55-3.57 (the motion estimator takes the lift
cylinder's friction from the variant's ``[friction]`` section and refuses an efficiency other than 1).

The motion estimator's noise model takes the structure's ringing at f1: before each sample the Controller
sets its ``mode_hz`` to the f1 of the sample before (the map at the mass it used; ``f_min_hz`` before the first
sample, the slow end: the conservative side of the noise model).

Safe side: while the motion estimate is not settled or uncertain (its std above its ``settle_std_kg``: after
a load change the estimate is settled, its fit has stopped moving, before its std is that small), the map is
evaluated at the mass in the band estimate +/- ``safe_side_sigma`` std (inside the crane's tip-mass range) that gives the
lowest f1 (:data:`SAFE_SIDE_POINTS` masses across the band; a lower f1 filters slower, the safe direction of
section 4.3). ``ControllerOutput.tip_mass_kg`` is the mass the map was evaluated at, beside it
``tip_mass_estimate_kg``, ``tip_mass_std_kg`` (NaN for the thesis estimator) and ``tip_mass_settled``; a given
``tip_mass_kg`` is its own estimate (std 0, settled).

Flags
-----
``clamped``: any input was outside the map's validity box (strokes, extension and the tip mass *before*
it is limited to the crane's range, estimated or given), including an extension at a jib stroke where the
map's workspace rule allows none (:meth:`freqmap.runtime.FrequencyMap.lowest_frequency_hz`, *Validity*). ``holding``: the estimator holds its last good
mass (the thesis estimator: Figure 4.9; the motion estimator: the sample was skipped, the tip's lever too small). ``valve_saturated``: a valve command was clipped. ``bad_sample``: the sample was
rejected (``bad_field`` names the first offending input).

Bad samples
-----------
A sample is rejected when a joystick (lift, jib or slew), stroke, extension or given tip mass is not finite, when a stroke
or the extension lies more than `STROKE_MARGIN_FRACTION` of its travel (at least 0.05 m) outside the
crane's stroke range (no cylinder can be there: a sensor glitch, and the kinematics of the payload
estimate may not even close), when a joystick exceeds twice the valve range, or when a pressure the
sample needs lies outside `PRESSURE_RANGE_PA` or is not finite. The pressures are needed by the estimator
(no ``tip_mass_kg``); with a given tip mass they only feed the damping, and NaN pressures then mean "not
measured" (no damping term) rather than a bad sample. A rejected sample touches no state: the estimator,
the filters and the damper do not see it, the outputs of the last valid sample are held and
``bad_sample`` is set; the next valid sample continues from the held state (the filters then advance one
sample as if the rejected one had not existed). Before the first valid sample the held outputs are the
valves at 0 V, the gripper-and-rotator mass and f1 = ``f_min_hz`` (the slow end of the band).
"""

from __future__ import annotations

import math

from freqmap._checks import check_controller_sample_time, check_positive, check_tuning
from freqmap.errors import ValidationError
from freqmap.runtime.damping import DEFAULT_CUTOFF_HZ, FULL_SCALE_V, SemiActiveDamper
from freqmap.runtime.frequency_map import FrequencyMap
from freqmap.runtime.lowpass import AdaptiveLowPass2
from freqmap.runtime.payload import DEFAULT_EFFICIENCY, PayloadEstimator
from freqmap.runtime.payload_motion import ESTIMATORS, MotionPayloadEstimator
from freqmap.runtime.shapers import DEFAULT_SHAPER_ZETA, SHAPERS, InputShaper

__all__ = ["Controller", "ControllerOutput", "VALVE_LIMIT_V", "PRESSURE_RANGE_PA", "STROKE_MARGIN_FRACTION",
           "SAFE_SIDE_POINTS", "SAFE_SIDE_SIGMA", "filter_label", "same_crane"]

#: Valve command range +/- [V]: the proportional valves take +/-10 V ("50 % of valve's maximum input
#: scale so that the signal always remained within the range of +/-5 volts", section 3.3).
VALVE_LIMIT_V = 10.0
#: Plausible chamber pressure [Pa]: below -1 bar (gauge) is vacuum; 100 MPa is about three times the
#: 35 MPa rating of mobile hydraulics. A reading outside is a sensor fault, not a load.
PRESSURE_RANGE_PA = (-1e5, 1e8)
#: A stroke more than this fraction of its travel (and at least 0.05 m) outside the crane's stroke range is
#: a sensor glitch (bad sample); inside that margin but outside the map's box it is clamped.
STROKE_MARGIN_FRACTION = 0.25
_STROKE_MARGIN_MIN_M = 0.05
#: Width of the safe-side band in standard deviations of the estimate, and the masses the map is evaluated at
#: across it (the band's ends, its middle and the quarter points: the map's mass polynomial is at most cubic,
#: eq. 3.22, so its lowest f1 over the band lies at an end or near one of these).
SAFE_SIDE_SIGMA = 2.0
SAFE_SIDE_POINTS = 5
_SUFFIX = "-calibrated"  # freqmap.variants.writing names calibrated variants <prior>-calibrated
_isfinite = math.isfinite


def same_crane(map_crane: str, variant_name: str) -> bool:
    """True when a map of ``map_crane`` belongs to the variant ``variant_name``.

    A calibrated variant (``<name>-calibrated``) has its prior's geometry and masses, so the two are the
    same crane for the payload estimate; any other difference in name is another crane.
    """
    return map_crane.removesuffix(_SUFFIX) == variant_name.removesuffix(_SUFFIX)


def filter_label(shaper: str | None, tuning: float = 0.25) -> str:
    """How a command filter is named in logs and summaries: ``"shaper zvd"`` or ``"low-pass 25 %"``."""
    return f"shaper {shaper}" if shaper is not None else f"low-pass {100.0 * tuning:g} %"


def _check_map(fmap: FrequencyMap, family: str, crane, allow_crane_mismatch: bool) -> None:
    """A controller's map: of ``family`` and of the variant's crane (:func:`same_crane`) unless allowed."""
    if fmap.family != family:
        raise ValidationError(f"{'frequency_map' if family == 'vertical' else 'lateral_map'}: a map of family "
                              f"'{fmap.family}', expected '{family}' (FrequencyMap.load(path, family='{family}'))")
    if not allow_crane_mismatch and not same_crane(fmap.crane, crane.name):
        raise ValidationError(f"crane: the coefficient file is for crane '{fmap.crane}', the variant is "
                              f"'{crane.name}'; use the map of this crane (or allow the mismatch explicitly)")


def _command_filter(sample_time_s: float, shaper: str | None, zeta: float, tuning: float, shaper_zeta: float,
                    min_f_hz: float):
    """One channel's command filter: the adaptive low-pass (eq. 3.24-3.28) or an input shaper whose ring
    buffer covers frequencies down to ``min_f_hz`` [Hz] (the map's ``f_min_hz``)."""
    if shaper is None:
        return AdaptiveLowPass2(sample_time_s, zeta=zeta, tuning=tuning)
    return InputShaper(sample_time_s, shaper, zeta=shaper_zeta, min_f1_hz=min_f_hz)


def _plausible(lo: float, hi: float) -> tuple[float, float]:
    m = max(STROKE_MARGIN_FRACTION * (hi - lo), _STROKE_MARGIN_MIN_M)
    return lo - m, hi + m


class ControllerOutput:
    """Valve commands [V] and internal signals of the latest sample (mutated in place).

    ``omega_rad_s`` is the frequency the command filter ran at [rad/s]: tuning 2 pi f1 for the low-pass,
    2 pi f1 for an input shaper. The slew channel (module docstring, *Slew channel*): ``slew_valve_v`` [V],
    ``f_lateral_hz`` [Hz] (NaN without a lateral map), ``omega_lateral_rad_s`` [rad/s] and ``lateral_clamped``.
    """

    __slots__ = ("lift_valve_v", "jib_valve_v", "slew_valve_v", "tip_mass_kg", "tip_mass_estimate_kg",
                 "tip_mass_std_kg", "tip_mass_settled", "f1_hz", "omega_rad_s",
                 "f_lateral_hz", "omega_lateral_rad_s", "damping_v", "clamped", "lateral_clamped", "holding",
                 "valve_saturated", "bad_sample", "bad_field")

    def __init__(self) -> None:
        self.lift_valve_v = self.jib_valve_v = self.slew_valve_v = 0.0
        self.tip_mass_kg = self.tip_mass_estimate_kg = self.f1_hz = self.omega_rad_s = self.damping_v = 0.0
        self.tip_mass_std_kg = math.nan
        self.tip_mass_settled = False
        self.f_lateral_hz = self.omega_lateral_rad_s = math.nan
        self.clamped = self.lateral_clamped = self.holding = self.valve_saturated = self.bad_sample = False
        self.bad_field = ""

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
        The variant (kinematics, masses, lift-cylinder areas) for the payload estimate and damping. Its
        name must match the map's ``crane`` (:func:`same_crane`) unless ``allow_crane_mismatch``.
    sample_time_s : float
        Controller sample time h [s], in :data:`freqmap._checks.SAMPLE_TIME_RANGE_S` (1e-4 .. 0.05 s).
    tuning : float, default 0.25
        Low-pass frequency as a fraction of f1 (section 4.5.1); not used by a shaper (module docstring).
    zeta : float, default 0.95
        Low-pass damping ratio (section 3.2.1); not used by a shaper.
    damping : bool, default False
        Add semi-active damping to the lift valve command (section 3.3). Off unless asked, as in
        ``freqmap filter`` (``--damping``) and ``freqmap simulate`` (``af25+sa1``).
    damping_gain : float, default 1.0
        Gain of the damping term (1-2, section 4.5).
    damping_full_scale_v : float, default 10.0
        Volts per unit of eq. 3.61's dimensionless U_damp [V] (the valve's full scale; 1.0 reads U_damp as
        volts). See :mod:`freqmap.runtime.damping` for both readings.
    damping_cutoff_hz : float, default 0.3
        High-pass corner of the damping [Hz] (the thesis gives none; reasoning in :mod:`freqmap.runtime.damping`).
    efficiency : float, default 1.0
        Cylinder efficiency eta of the payload estimate (eq. 3.55-3.57); see
        :data:`freqmap.runtime.payload.DEFAULT_EFFICIENCY` for the default and its figures.
    valve_limit_v : float, default 10.0
        Valve command range +/- [V] (`VALVE_LIMIT_V`).
    estimate_mass : bool, default True
        Build the payload estimator. False bypasses it for good: every `step` must then give
        ``tip_mass_kg``, and sample times the estimator's filters cannot run at (2 pi f h <= 0.5: above
        39.8 ms for the motion estimator's 2 Hz, 15.9 ms for the thesis estimator's 5 Hz), are allowed.
    allow_crane_mismatch : bool, default False
        Accept a map whose ``crane`` is not the variant's.
    estimator_kwargs : dict, optional
        Passed to the estimator's class (for the thesis estimator an ``efficiency`` there wins).
    estimator : {"motion", "thesis"}, default "motion"
        Payload estimator (module docstring, *Payload estimate*).
    safe_side_sigma : float, default 2.0
        Half-width of the safe-side band in standard deviations of the motion estimate (`SAFE_SIDE_SIGMA`).
    shaper : {None, "zv", "mzv", "zvd", "ei", "2hump_ei"}, default None
        Command filter of the lift and jib channels: None for the adaptive low-pass, else an input
        shaper designed at f1 (*Command filter* in the module docstring).
    shaper_zeta : float, default 0.015
        Damping ratio of the lowest mode the shaper is designed for [-], in
        :data:`freqmap.runtime.SHAPER_ZETA_RANGE` (:data:`freqmap.runtime.DEFAULT_SHAPER_ZETA`).
    lateral_map : FrequencyMap or str, optional
        The lateral (slew sway) map (family "lateral", of the same crane), or a coefficient file to load it
        from; enables the slew channel (module docstring, *Slew channel*). None: no slew channel.
    """

    def __init__(self, frequency_map, crane, sample_time_s: float, tuning: float = 0.25, zeta: float = 0.95,
                 damping: bool = False, damping_gain: float = 1.0, estimator_kwargs: dict | None = None, *,
                 damping_full_scale_v: float = FULL_SCALE_V, damping_cutoff_hz: float = DEFAULT_CUTOFF_HZ,
                 efficiency: float = DEFAULT_EFFICIENCY, valve_limit_v: float = VALVE_LIMIT_V,
                 estimate_mass: bool = True, allow_crane_mismatch: bool = False, shaper: str | None = None,
                 shaper_zeta: float = DEFAULT_SHAPER_ZETA, lateral_map: FrequencyMap | str | None = None,
                 estimator: str = "motion", safe_side_sigma: float = SAFE_SIDE_SIGMA) -> None:
        self.map = frequency_map if isinstance(frequency_map, FrequencyMap) else FrequencyMap.load(frequency_map)
        _check_map(self.map, "vertical", crane, allow_crane_mismatch)
        self.lateral_map = (lateral_map if lateral_map is None or isinstance(lateral_map, FrequencyMap)
                            else FrequencyMap.load(lateral_map, family="lateral"))
        if self.lateral_map is not None:
            _check_map(self.lateral_map, "lateral", crane, allow_crane_mismatch)
        self.crane = crane
        self.sample_time_s = check_controller_sample_time(sample_time_s)
        self.tuning = check_tuning(tuning, warn=False)  # the low-pass's fraction of f1, with or without a shaper
        if shaper is not None and shaper not in SHAPERS:
            raise ValidationError(f"shaper: {shaper!r} is not one of {', '.join(SHAPERS)} (or None for the "
                                  "adaptive low-pass)")
        # a shaper's ring buffer covers every frequency its map returns (never below f_min_hz)
        self.lift_filter = _command_filter(sample_time_s, shaper, zeta, tuning, shaper_zeta, self.map.f_min_hz)
        self.jib_filter = _command_filter(sample_time_s, shaper, zeta, tuning, shaper_zeta, self.map.f_min_hz)
        self.slew_filter = (None if self.lateral_map is None else
                            _command_filter(sample_time_s, shaper, zeta, tuning, shaper_zeta, self.lateral_map.f_min_hz))
        self.shaper = shaper
        self.shaper_zeta = None if shaper is None else self.lift_filter.zeta
        self.filter_label = filter_label(shaper, self.tuning)
        # omega per Hz of f1: tuning 2 pi for the low-pass, 2 pi for a shaper (designed at f1, tuning 1.0)
        self._omega_per_hz = self.lift_filter.tuning * 2.0 * math.pi
        self.estimator = (_make_estimator(estimator, crane, sample_time_s, efficiency, estimator_kwargs)
                          if estimate_mass else None)
        self.estimator_name = estimator
        self._motion = isinstance(self.estimator, MotionPayloadEstimator)
        self.safe_side_sigma = check_positive("safe_side_sigma", safe_side_sigma)
        cyl = crane.lift_cylinder
        self.damper = (SemiActiveDamper(sample_time_s, piston_area_m2=cyl.piston_area_m2,
                                        rod_side_area_m2=cyl.rod_side_area_m2, gain=damping_gain,
                                        full_scale_v=damping_full_scale_v, cutoff_hz=damping_cutoff_hz)
                       if damping else None)
        self.valve_limit_v = check_positive("valve_limit_v", valve_limit_v, "V")
        lo, hi = crane.tip.tip_mass_range_kg
        self._m_lo, self._m_hi = float(lo), float(hi)
        self._m0, self._m1 = self.map.box["tip_mass_kg"]
        self._plausible = (*_plausible(*cyl.stroke_range_m), *_plausible(*crane.jib_cylinder.stroke_range_m),
                           *_plausible(*crane.extension.extension_range_m))
        self._p_lo, self._p_hi = PRESSURE_RANGE_PA
        self.out = ControllerOutput()
        # held before the first valid sample: valves at rest, the slow end of the band
        out = self.out
        out.tip_mass_kg = min(max(float(crane.tip.gripper_rotator_mass_kg), self._m_lo), self._m_hi)
        out.tip_mass_estimate_kg = out.tip_mass_kg
        out.f1_hz = self.map.f_min_hz
        out.omega_rad_s = self._omega_per_hz * self.map.f_min_hz
        if self.lateral_map is not None:
            lat = self.lateral_map
            self._lm0, self._lm1 = lat.box["tip_mass_kg"]
            out.f_lateral_hz = lat.f_min_hz
            out.omega_lateral_rad_s = self._omega_per_hz * lat.f_min_hz

    @classmethod
    def from_file(cls, coeffs, crane, sample_time_s: float, **kwargs) -> Controller:
        """A controller on both maps of one coefficient file [path]: the vertical map, and the lateral map
        (slew channel) if the file has one (:meth:`FrequencyMap.families`).

        ``kwargs`` are the constructor's (not ``lateral_map``).
        """
        families = FrequencyMap.families(coeffs)
        lateral = FrequencyMap.load(coeffs, family="lateral") if "lateral" in families else None
        return cls(FrequencyMap.load(coeffs), crane, sample_time_s, lateral_map=lateral, **kwargs)

    def allowed_range(self, field: str) -> tuple[float, float]:
        """The range a sample's ``field`` must lie in (see the module docstring) [the field's unit]."""
        x0, x1, y0, y1, s0, s1 = self._plausible
        j = 2.0 * self.valve_limit_v
        ranges = {"joystick_lift_v": (-j, j), "joystick_jib_v": (-j, j), "joystick_slew_v": (-j, j),
                  "lift_stroke_m": (x0, x1),
                  "jib_stroke_m": (y0, y1), "extension_m": (s0, s1), "lift_pressure_a_pa": PRESSURE_RANGE_PA,
                  "lift_pressure_b_pa": PRESSURE_RANGE_PA, "tip_mass_kg": (-math.inf, math.inf)}
        if field not in ranges:
            raise ValidationError(f"field must be one of {sorted(ranges)}, got {field!r}")
        return ranges[field]

    def bad_field(self, joystick_lift_v, joystick_jib_v, lift_stroke_m, jib_stroke_m, extension_m,
                  lift_pressure_a_pa, lift_pressure_b_pa, tip_mass_kg, joystick_slew_v=0.0) -> str:
        """Name of the first input that makes this sample bad (module docstring), ``""`` if none.

        Comparisons only (NaN fails every one), no allocation: the names are constants.
        """
        j = 2.0 * self.valve_limit_v
        if not -j <= joystick_lift_v <= j:
            return "joystick_lift_v"
        if not -j <= joystick_jib_v <= j:
            return "joystick_jib_v"
        if not -j <= joystick_slew_v <= j:
            return "joystick_slew_v"
        x0, x1, y0, y1, s0, s1 = self._plausible
        if not x0 <= lift_stroke_m <= x1:
            return "lift_stroke_m"
        if not y0 <= jib_stroke_m <= y1:
            return "jib_stroke_m"
        if not s0 <= extension_m <= s1:
            return "extension_m"
        p0, p1 = self._p_lo, self._p_hi
        if tip_mass_kg is None:
            if not p0 <= lift_pressure_a_pa <= p1:
                return "lift_pressure_a_pa"
            if not p0 <= lift_pressure_b_pa <= p1:
                return "lift_pressure_b_pa"
            return ""
        if not _isfinite(tip_mass_kg):
            return "tip_mass_kg"
        # a given tip mass: NaN pressures are "not measured"; anything else must be plausible
        if lift_pressure_a_pa == lift_pressure_a_pa and not p0 <= lift_pressure_a_pa <= p1:
            return "lift_pressure_a_pa"
        if lift_pressure_b_pa == lift_pressure_b_pa and not p0 <= lift_pressure_b_pa <= p1:
            return "lift_pressure_b_pa"
        return ""

    def step(self, joystick_lift_v: float, joystick_jib_v: float, lift_stroke_m: float, jib_stroke_m: float,
             extension_m: float = 0.0, lift_pressure_a_pa: float = math.nan, lift_pressure_b_pa: float = math.nan,
             tip_mass_kg: float | None = None, *, joystick_slew_v: float = 0.0) -> ControllerOutput:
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
            Known total tip mass [kg]; bypasses the estimator. Required without an estimator.
        joystick_slew_v : float, default 0.0
            Slew command [V], filtered on the lateral map (module docstring, *Slew channel*); must be 0.0
            without a lateral map (ValidationError otherwise).

        Returns
        -------
        ControllerOutput
            The same object every call: valve commands [V], tip mass [kg], f1 and f_lat [Hz], omega [rad/s],
            damping term [V] and the clamped / lateral_clamped / holding / valve_saturated / bad_sample flags
            of this sample. A bad sample leaves the previous values in place (module docstring).
        """
        out = self.out
        bad = self.bad_field(joystick_lift_v, joystick_jib_v, lift_stroke_m, jib_stroke_m, extension_m,
                             lift_pressure_a_pa, lift_pressure_b_pa, tip_mass_kg, joystick_slew_v)
        if bad:
            out.bad_sample, out.bad_field = True, bad
            return out
        if self.slew_filter is None and joystick_slew_v != 0.0:
            raise ValidationError(f"joystick_slew_v = {joystick_slew_v!r} V: this Controller has no slew channel "
                                  "(no lateral map); give lateral_map= (a coefficient file with a lateral map) or "
                                  "keep joystick_slew_v = 0.0")
        if tip_mass_kg is None:
            if self.estimator is None:
                raise ValidationError("tip_mass_kg: required by a Controller built with estimate_mass=False")
            m_in = self._estimate(lift_stroke_m, jib_stroke_m, extension_m, lift_pressure_a_pa, lift_pressure_b_pa)
            if m_in is None:  # the kinematics did not close at this pose: held, as a bad sample
                return out
        else:
            m_in = float(tip_mass_kg)
            out.holding = False
            out.tip_mass_std_kg, out.tip_mass_settled = 0.0, True
        out.tip_mass_estimate_kg = m_in
        m = self._m_lo if m_in < self._m_lo else (self._m_hi if m_in > self._m_hi else m_in)
        if self._motion and tip_mass_kg is None and (not out.tip_mass_settled or not self.estimator.certain):
            m = self._safe_side_kg(lift_stroke_m, jib_stroke_m, extension_m, m_in, out.tip_mass_std_kg)
        f1 = self.map.lowest_frequency_hz_scalar(lift_stroke_m, jib_stroke_m, m, extension_m)
        omega = self._omega_per_hz * f1  # rad/s only inside the filter maths
        lift = self.lift_filter.step_omega(joystick_lift_v, omega)
        jib = self.jib_filter.step_omega(joystick_jib_v, omega)
        damp = 0.0
        if self.damper is not None and lift_pressure_a_pa == lift_pressure_a_pa \
                and lift_pressure_b_pa == lift_pressure_b_pa:  # not NaN ("not measured")
            damp = self.damper.step(joystick_lift_v, lift_stroke_m, lift_pressure_a_pa, lift_pressure_b_pa)
        lift += damp
        slew = 0.0 if self.slew_filter is None else self._slew(joystick_slew_v, lift_stroke_m, jib_stroke_m, m,
                                                                 extension_m, m_in)
        lim = self.valve_limit_v
        sat = not (-lim <= lift <= lim and -lim <= jib <= lim and -lim <= slew <= lim)
        if sat:
            lift = lim if lift > lim else (-lim if lift < -lim else lift)
            jib = lim if jib > lim else (-lim if jib < -lim else jib)
            slew = lim if slew > lim else (-lim if slew < -lim else slew)
        out.lift_valve_v, out.jib_valve_v, out.slew_valve_v, out.valve_saturated = lift, jib, slew, sat
        out.tip_mass_kg, out.f1_hz, out.omega_rad_s, out.damping_v = m, f1, omega, damp
        # the map has seen the strokes and the extension as given (its rule includes extension outside the
        # k_E interval); the mass it saw is limited to the crane's range, so the given/estimated one is checked
        out.clamped = self.map.last_clamped or not self._m0 <= m_in <= self._m1 or not self._m0 <= m <= self._m1
        out.bad_sample, out.bad_field = False, ""
        return out

    def _estimate(self, x: float, y: float, s_e: float, p_a: float, p_b: float) -> float | None:
        """One estimator sample: the estimate [kg] with ``holding``, ``tip_mass_std_kg`` and ``tip_mass_settled``
        set, or None (a bad sample: ``bad_sample`` set) where the kinematics do not close at this pose."""
        out, est = self.out, self.estimator
        if self._motion:
            # the structure's ringing the rigid-body model leaves in the residual is at f1: the map's at the last
            # sample's (safe-side) mass (the noise model's correlation, :mod:`freqmap.runtime.payload_motion`)
            est.mode_hz = out.f1_hz
        m_in = est.step(x, y, s_e, p_a, p_b)
        closed = _isfinite(est.lever_m2_s2) if self._motion else _isfinite(m_in)
        if not closed:  # the estimator's filters have seen this sample; nothing else has
            lift_ok = est.geom.lift_angle_rad(x) == est.geom.lift_angle_rad(x)
            out.bad_sample, out.bad_field = True, "jib_stroke_m" if lift_ok else "lift_stroke_m"
            return None
        if self._motion:
            out.holding, out.tip_mass_std_kg, out.tip_mass_settled = est.skipped, est.std_kg, est.settled
        else:
            out.holding, out.tip_mass_std_kg, out.tip_mass_settled = est.holding, math.nan, not est.holding
        return m_in

    def _safe_side_kg(self, x: float, y: float, s_e: float, m_kg: float, std_kg: float) -> float:
        """The mass [kg] in the band m +/- safe_side_sigma std (inside the crane's range) with the lowest f1 of
        the map (module docstring, *Safe side*); evaluates the map at `SAFE_SIDE_POINTS` masses."""
        half = self.safe_side_sigma * std_kg
        lo = m_kg - half if m_kg - half > self._m_lo else self._m_lo
        hi = m_kg + half if m_kg + half < self._m_hi else self._m_hi
        if not lo < hi:
            return lo if m_kg < self._m_lo else hi
        best_m, best_f = hi, math.inf
        step = (hi - lo) / (SAFE_SIDE_POINTS - 1)
        for i in range(SAFE_SIDE_POINTS):
            mi = lo + i * step
            f = self.map.lowest_frequency_hz_scalar(x, y, mi, s_e)
            if f < best_f:
                best_m, best_f = mi, f
        return best_m

    def _slew(self, joystick_slew_v: float, x: float, y: float, m: float, s_e: float, m_in: float) -> float:
        """The slew channel of one (valid) sample: f_lat from the lateral map at the pose and the mass ``m``
        limited to the crane's range, the slew filter at omega = tuning 2 pi f_lat (eq. 3.24-3.28; 2 pi f_lat
        for a shaper); sets ``f_lateral_hz``, ``omega_lateral_rad_s``, ``lateral_clamped``; returns the
        filtered command [V] (before clipping)."""
        out, lat = self.out, self.lateral_map
        f_lat = lat.lowest_frequency_hz_scalar(x, y, m, s_e)  # eq. 3.22-3.23 on the lateral map's coefficients
        omega = self._omega_per_hz * f_lat  # rad/s only inside the filter maths
        out.f_lateral_hz, out.omega_lateral_rad_s = f_lat, omega
        out.lateral_clamped = lat.last_clamped or not self._lm0 <= m_in <= self._lm1
        return self.slew_filter.step_omega(joystick_slew_v, omega)


def _make_estimator(name: str, crane, sample_time_s: float, efficiency: float, kwargs: dict | None):
    """The payload estimator called ``name`` (:data:`freqmap.runtime.payload_motion.ESTIMATORS`)."""
    if name == "thesis":
        return PayloadEstimator(crane, sample_time_s, **({"efficiency": efficiency} | (kwargs or {})))
    if name != "motion":
        raise ValidationError(f"estimator: {name!r} is not one of {', '.join(ESTIMATORS)}")
    if efficiency != DEFAULT_EFFICIENCY:
        raise ValidationError(f"efficiency = {efficiency!r}: the cylinder efficiency of eq. 3.55-3.57 belongs to "
                              "the thesis's estimator (estimator='thesis'); the motion estimator takes the lift "
                              "cylinder's friction from the variant's [friction] section")
    return MotionPayloadEstimator(crane, sample_time_s, **(kwargs or {}))
