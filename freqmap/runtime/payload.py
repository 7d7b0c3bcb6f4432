"""Payload estimation (Kovanen 2003, section 3.2.4) and vibration recognition (section 4.3).

Layout
------
1. Kinematics-independent signal processing (this section):

   * `cylinder_force_n`: lift-cylinder force with the linear viscous friction model, eq. 3.55-3.57.
   * `RunningAverage`: the running-sum load average of eq. 4.1-4.2.
   * `VibrationHold`: the Figure 4.9 logic. While the cylinder force vibrates more than a limit
     (20 kN, section 4.3), the last good mass value is held.

2. Static and Newton-Euler payload estimates (sections 3.2.4.1-3.2.4.3, eq. 3.29-3.54). They need
   the crane kinematics and are added in their own section below.

The per-sample classes import numpy and the standard library only. They use ``__slots__`` state and
plain float arithmetic, with buffers preallocated at construction.
"""

from __future__ import annotations

import math

import numpy as np

from freqmap._checks import bad_input, check_finite, check_positive, check_sample_time
from freqmap.errors import ValidationError
from freqmap.runtime.scalar_kinematics import ScalarGeometry

__all__ = [
    "cylinder_force_n",
    "RunningAverage",
    "VibrationHold",
    "DEFAULT_EFFICIENCY",
    "DEFAULT_MAX_VELOCITY_M_S",
    "VIBRATION_LIMIT_N",
    "AVERAGE_FORMS",
    "static_tip_mass_kg",
    "dynamic_tip_mass_kg",
    "StrokeDifferentiator",
    "PayloadEstimator",
]

_isfinite = math.isfinite

# ==================================================================================================
# 1. Kinematics-independent signal processing (eq. 3.55-3.57, eq. 4.1-4.2, Figure 4.9)
# ==================================================================================================

#: Cylinder efficiency eta of eq. 3.55-3.57 used by default: 1.0 (no losses). The thesis names eta ("the
#: friction force comprises of a part of the losses of the cylinder", section 3.2.4.4) but gives no value.
#: The frequency map is fitted to a model whose cylinders are lossless, and eta < 1 can only lower the
#: estimate (F_c = eta F_hyd at rest), i.e. raise f1: the unsafe direction (section 4.3). Measured against
#: the Exudyn static equilibrium (lift-cylinder chamber pressures -> eq. 3.57 at rest -> eq. 3.30;
#: ``tests/model/planar/test_payload_vs_exudyn.py``, strokes over the lift range and jib 0.134-0.5 m):
#:
#: ==========  ==========================  ==========================  ==========================
#: eta         TJ71F72, 0-600 kg (36)      TJ71F100, 300-900 kg (8)    PATU 655, 0-400 kg (12)
#: ==========  ==========================  ==========================  ==========================
#: 0.95        -57 .. -14 kg (-17 .. -7 %) -83 .. -31 kg (-16 .. -6 %) -27 .. -4 kg (-8 .. -5 %)
#: 0.98        -23 .. -5 kg (-7 .. -3 %)   -37 .. -11 kg (-7 .. -2 %)  -8 .. +5 kg (-2 .. +0.1 %)
#: 1.0         -1.3 .. +2.3 kg (+/-0.4 %)  -5.8 .. +8.3 kg (+/-0.9 %)  +0.8 .. +11 kg (+0.7 .. +5 %)
#: ==========  ==========================  ==========================  ==========================
#:
#: (percentages over the loaded poses; the remaining error is the booms' deflection, which the rigid
#: kinematics of the estimate does not see). On a real crane, whose cylinders do lose force, calibrate
#: eta against a known load (section 4.3 calibrated a static error of +75 kg away); the option is
#: ``efficiency`` here, ``Controller(efficiency=...)`` and ``freqmap filter --efficiency``.
DEFAULT_EFFICIENCY = 1.0
#: Maximum lift-cylinder velocity v_max of eq. 3.56 [m/s]. The thesis gives no value; placeholder.
DEFAULT_MAX_VELOCITY_M_S = 0.3
#: Force-vibration limit of section 4.3 [N] ("20 kN was observed to give the best result").
VIBRATION_LIMIT_N = 20e3
#: Forms of `RunningAverage`.
AVERAGE_FORMS = ("window", "thesis")

_SCALAR_TYPES = (float, int)


def cylinder_force_n(
    pressure_a_pa,
    pressure_b_pa,
    piston_area_m2: float,
    rod_side_area_m2: float,
    velocity_m_s=0.0,
    efficiency: float = DEFAULT_EFFICIENCY,
    max_velocity_m_s: float = DEFAULT_MAX_VELOCITY_M_S,
):
    """Cylinder force with efficiency and linear viscous friction, eq. 3.55-3.57.

    ::

        F_hyd = A1 p1 - A2 p2                                    (eq. 3.58)
        F_mu  = F_hyd (1 - eta) v / v_max                        (eq. 3.56)
        F_c   = F_hyd eta - F_mu                                 (eq. 3.55)
              = F_hyd (1 - v / v_max (1 / eta - 1)) eta          (eq. 3.57)

    ``v / v_max`` is clipped to [-1, 1], so that ``|F_mu| <= (1 - eta) |F_hyd|``. That is, the friction
    never exceeds the total losses, which the thesis argues holds because v rarely reaches v_max.
    The velocity is signed: extending (v > 0) reduces the force, retracting increases it. At rest,
    ``F_c = eta F_hyd``.

    Parameters
    ----------
    pressure_a_pa, pressure_b_pa : float or array_like
        Piston-side p1 and rod-side p2 pressure [Pa].
    piston_area_m2 : float
        Piston-side area A1 [m^2], > 0.
    rod_side_area_m2 : float
        Rod-side (annulus) area A2 [m^2], in (0, A1].
    velocity_m_s : float or array_like, default 0.0
        Cylinder velocity v [m/s], positive when extending.
    efficiency : float, default 1.0
        Cylinder efficiency eta [-], in (0, 1]. The thesis gives no value; see `DEFAULT_EFFICIENCY`.
    max_velocity_m_s : float, default 0.3
        v_max [m/s], > 0. The thesis gives no value (placeholder).

    Returns
    -------
    float or numpy.ndarray
        Cylinder force F_c [N]: a float for scalar inputs, otherwise an array of the broadcast shape.
    """
    a1 = check_positive("piston_area_m2", piston_area_m2, "m^2")
    a2 = check_positive("rod_side_area_m2", rod_side_area_m2, "m^2")
    if a2 > a1:
        raise ValidationError(f"rod_side_area_m2 must be in (0, piston_area_m2={a1}], got {rod_side_area_m2!r}")
    eta = check_finite("efficiency", efficiency)
    if not 0.0 < eta <= 1.0:
        raise ValidationError(f"efficiency must be in (0, 1], got {efficiency!r}")
    vmax = check_positive("max_velocity_m_s", max_velocity_m_s, "m/s")
    if (
        isinstance(pressure_a_pa, _SCALAR_TYPES)
        and isinstance(pressure_b_pa, _SCALAR_TYPES)
        and isinstance(velocity_m_s, _SCALAR_TYPES)
    ):
        f_hyd = a1 * pressure_a_pa - a2 * pressure_b_pa  # eq. 3.58
        r = velocity_m_s / vmax
        r = 1.0 if r > 1.0 else (-1.0 if r < -1.0 else r)
        return f_hyd * (1.0 - r * (1.0 / eta - 1.0)) * eta  # eq. 3.57
    p1 = np.asarray(pressure_a_pa, dtype=float)
    p2 = np.asarray(pressure_b_pa, dtype=float)
    v = np.asarray(velocity_m_s, dtype=float)
    f_hyd = a1 * p1 - a2 * p2  # eq. 3.58
    r = np.clip(v / vmax, -1.0, 1.0)
    return f_hyd * (1.0 - r * (1.0 / eta - 1.0)) * eta  # eq. 3.57


class RunningAverage:
    """Running-sum load average, eq. 4.1-4.2, O(1) per sample.

    ``form="window"`` (default) is the true mean of the last ``n_samples`` values::

        R_sum <- R_sum - m_oldest + m_new,   m_avg = R_sum / N

    The last N values are kept in a preallocated ring buffer. The sum is compensated (Neumaier), so it
    does not drift over long runs. It equals the mean of the window to a few ulp.

    ``form="thesis"`` is eq. 4.1 as printed::

        R_sum <- R_sum - m_avg + m_new,      m_avg = R_sum / N     (eq. 4.1, 4.2)

    This subtracts the *average* rather than the oldest sample. That makes it a first-order
    exponential average, ``m_avg <- m_avg + (m_new - m_avg) / N``, with a time constant of about N
    samples. It is not an N-sample mean. After a step in the input it reaches
    ``1 - (1 - 1/N)^N`` (about 63 %) of the step after N samples and never exactly arrives, while
    the window mean arrives exactly after N samples.

    Parameters
    ----------
    n_samples : int
        Window length N [samples], >= 1. The thesis uses 1 s and 0.05 s (Figure 4.10); see
        `from_duration`.
    initial_kg : float
        Value that fills the window at start [kg].
    form : {"window", "thesis"}, default "window"
        See above.
    """

    __slots__ = ("_n", "_inv_n", "_form_thesis", "_form", "_buf", "_pos", "_sum", "_comp", "_avg")

    def __init__(self, n_samples: int, initial_kg: float, form: str = "window") -> None:
        if isinstance(n_samples, bool) or not isinstance(n_samples, int | np.integer) or n_samples < 1:
            raise ValidationError(f"n_samples must be an integer >= 1, got {n_samples!r}")
        if form not in AVERAGE_FORMS:
            raise ValidationError(f"form must be one of {AVERAGE_FORMS}, got {form!r}")
        self._n = int(n_samples)
        self._inv_n = 1.0 / self._n
        self._form = form
        self._form_thesis = form == "thesis"
        self._buf = [0.0] * (self._n if not self._form_thesis else 1)
        self.reset(initial_kg)

    @classmethod
    def from_duration(cls, window_s: float, sample_time_s: float, initial_kg: float, form: str = "window") -> RunningAverage:
        """Build with N = round(window_s / sample_time_s) samples (at least 1).

        Parameters
        ----------
        window_s : float
            Averaging time [s], > 0.
        sample_time_s : float
            Sample time [s], > 0.
        initial_kg : float
            Initial value [kg].
        form : {"window", "thesis"}
            See the class docstring.
        """
        w = check_positive("window_s", window_s, "s")
        h = check_sample_time(sample_time_s)
        return cls(max(1, round(w / h)), initial_kg, form)

    @property
    def n_samples(self) -> int:
        """Window length N [samples]."""
        return self._n

    @property
    def form(self) -> str:
        """``"window"`` or ``"thesis"``."""
        return self._form

    @property
    def value_kg(self) -> float:
        """Latest average m_avg [kg]."""
        return self._avg

    def reset(self, value_kg: float) -> None:
        """Fill the window (or the thesis sum) with ``value_kg`` [kg]."""
        v = check_finite("value_kg", value_kg)
        buf = self._buf
        for i in range(len(buf)):
            buf[i] = v
        self._pos = 0
        self._sum = self._n * v  # R_sum
        self._comp = 0.0
        self._avg = v

    def step(self, mass_kg: float) -> float:
        """Add one load value m_4 [kg] and return the average m_avg [kg] (eq. 4.2)."""
        if not _isfinite(mass_kg):
            raise bad_input("mass_kg", mass_kg)
        m = float(mass_kg)
        if self._form_thesis:
            self._sum = self._sum - self._avg + m  # eq. 4.1 as printed
            self._avg = self._sum * self._inv_n  # eq. 4.2
            return self._avg
        buf = self._buf
        pos = self._pos
        old = buf[pos]
        buf[pos] = m
        pos += 1
        self._pos = 0 if pos == self._n else pos
        # R_sum <- R_sum - m_oldest + m_new, two Neumaier-compensated additions
        s = self._sum
        c = self._comp
        t = s + m
        c += ((s - t) + m) if abs(s) >= abs(m) else ((m - t) + s)
        s = t
        t = s - old
        c += ((s - t) - old) if abs(s) >= abs(old) else ((-old - t) + s)
        self._sum = t
        self._comp = c
        self._avg = (t + c) * self._inv_n  # eq. 4.2
        return self._avg


def _slide_max(vi, vv, head: int, n: int, cap: int, k: int, f: float, expire: int) -> tuple[int, int, float]:
    """Push sample ``k`` with value ``f`` into a monotonic max-queue held in ring buffers; O(1) amortised.

    Values are strictly decreasing from head to tail; entries with index <= ``expire`` have left the
    window. Returns the new (head, length, window maximum).
    """
    while n and vv[(head + n - 1) % cap] <= f:
        n -= 1
    j = (head + n) % cap
    vi[j] = k
    vv[j] = f
    n += 1
    if vi[head] <= expire:
        head = (head + 1) % cap
        n -= 1
    return head, n, vv[head]


class VibrationHold:
    """Vibration recognition and hold of the load value, Figure 4.9 (section 4.3).

    Vibration measure (the thesis does not define it exactly): the *amplitude* of the cylinder force
    over a sliding window, i.e. ``(max F - min F) / 2`` over the last ``window_s`` seconds, the
    current sample included. While it exceeds ``limit_n`` (20 kN in section 4.3), the last good mass
    value is held. Otherwise the new estimate is passed and becomes the good value.

    The window default is 1 s, one period of the lowest f1 of the cranes (1-4.7 Hz, Figure 4.16).
    A force oscillation at f1 >= 1 Hz therefore reads its full amplitude at every sample. A measure
    that compares ``|F - mean F|`` sample by sample would drop below the limit at each zero crossing
    and let vibrating estimates through. The price is a release delay of at most ``window_s`` after
    the vibration has decayed. A load step dF larger than 2 ``limit_n`` (pick-up or release) also
    holds for one window, which covers the pick-up vibration the thesis reports (Figure 4.14).

    The sliding max/min use monotonic queues in preallocated ring buffers: O(1) amortised per sample.

    Parameters
    ----------
    sample_time_s : float
        Sample time h [s], > 0.
    limit_n : float, default 20e3
        Vibration (force amplitude) limit [N], > 0.
    window_s : float, default 1.0
        Length of the sliding window [s], >= h (rounded to whole samples).
    initial_kg : float or None, default None
        Good value to hold if the very first samples already vibrate. If None, the first sample is
        passed (a one-sample window has amplitude 0).
    raise_while_holding : bool, default True
        Safe-side hold: while holding, raise the held value to the window mean of the incoming
        estimates when that mean is heavier. A too-light mass gives a too-high filter frequency, the
        unsafe direction the thesis warns of (section 4.3: an excessively small load value leads to an
        overly fast valve input and more vibration); holding the pre-pick-up mass through the pick-up
        vibration would do exactly that. A too-heavy value only makes the crane slower, so releases
        still hold the last good (heavier) value.
    """

    __slots__ = (
        "_limit",
        "_raise",
        "_mean",
        "_w",
        "_cap",
        "_k",
        "_max_i",
        "_max_v",
        "_max_head",
        "_max_len",
        "_min_i",
        "_min_v",
        "_min_head",
        "_min_len",
        "_good",
        "_initial",
        "vibration_n",
        "holding",
    )

    def __init__(
        self,
        sample_time_s: float,
        limit_n: float = VIBRATION_LIMIT_N,
        window_s: float = 1.0,
        initial_kg: float | None = None,
        raise_while_holding: bool = True,
    ) -> None:
        h = check_sample_time(sample_time_s)
        self._limit = check_positive("limit_n", limit_n, "N")
        self._raise = bool(raise_while_holding)
        w = check_positive("window_s", window_s, "s")
        if w < h * (1.0 - 1e-9):
            raise ValidationError(f"window_s must be >= sample_time_s={h} s, got {window_s!r}")
        self._w = max(1, round(w / h))
        self._cap = self._w + 1
        self._max_i = [0] * self._cap
        self._max_v = [0.0] * self._cap
        self._min_i = [0] * self._cap
        self._min_v = [0.0] * self._cap
        self._initial = None if initial_kg is None else check_finite("initial_kg", initial_kg)
        self._mean = RunningAverage(self._w, 0.0 if self._initial is None else self._initial)
        self.reset()

    @property
    def window_samples(self) -> int:
        """Window length [samples]."""
        return self._w

    @property
    def mass_kg(self) -> float | None:
        """Last good (passed) mass value [kg], or None before the first."""
        return self._good

    def reset(self) -> None:
        """Empty the force window and return to the initial good value."""
        self._k = 0
        self._max_head = 0
        self._max_len = 0
        self._min_head = 0
        self._min_len = 0
        self._good = self._initial
        self._mean.reset(0.0 if self._initial is None else self._initial)
        self.vibration_n = 0.0
        self.holding = False

    def step(self, mass_estimate_kg: float, force_n: float) -> tuple[float, bool]:
        """One sample of the Figure 4.9 logic.

        Parameters
        ----------
        mass_estimate_kg : float
            New payload estimate for this sample [kg].
        force_n : float
            Cylinder force of this sample [N] (e.g. `cylinder_force_n`).

        Returns
        -------
        mass_kg : float
            The estimate if the force amplitude is within the limit, else the last good value [kg].
        holding : bool
            True while the last good value is held.
        """
        if not _isfinite(mass_estimate_kg):
            raise bad_input("mass_estimate_kg", mass_estimate_kg)
        if not _isfinite(force_n):
            raise bad_input("force_n", force_n)
        f = float(force_n)
        k = self._k
        cap = self._cap
        expire = k - self._w  # indices <= expire have left the window
        # sliding max of F and sliding max of -F (= -min F): one monotonic queue each
        self._max_head, self._max_len, f_max = _slide_max(self._max_i, self._max_v, self._max_head,
                                                          self._max_len, cap, k, f, expire)
        self._min_head, self._min_len, neg_min = _slide_max(self._min_i, self._min_v, self._min_head,
                                                            self._min_len, cap, k, -f, expire)
        f_min = -neg_min
        self._k = k + 1

        vib = 0.5 * (f_max - f_min)  # force amplitude over the window [N]
        self.vibration_n = vib
        holding = vib > self._limit and self._good is not None
        mean = self._mean.step(mass_estimate_kg)
        if not holding:
            self._good = float(mass_estimate_kg)
        elif self._raise and mean > self._good:
            self._good = mean  # safe side: heavier -> lower filter frequency
        self.holding = holding
        return self._good, holding


# ==================================================================================================
# 2. Static and Newton-Euler payload estimates (sections 3.2.4.1-3.2.4.3) -- kinematics-dependent,
#    maintained separately.
# ==================================================================================================
# The estimates use freqmap.runtime.scalar_kinematics (plain floats) so that one sample costs microseconds.
# The mass they return is the TOTAL tip mass (gripper + rotator + load), the variable of the frequency
# map (see freqmap.fit.surface).


def static_tip_mass_kg(geom, lift_stroke_m: float, jib_stroke_m: float, extension_m: float,
                       lift_force_n: float) -> float:
    """Static tip-mass estimate from the lift-cylinder force, eq. 3.29-3.30.

    m_4 = (F_c x_a - g sum_i m_i x_i) / (g x_4), with moment arms measured from J1 and the exact
    lift-cylinder moment arm x_a = |J1 J7| sin(beta) (Figure 3.10).

    Parameters
    ----------
    geom : freqmap.runtime.scalar_kinematics.ScalarGeometry
        The crane's constants.
    lift_stroke_m, jib_stroke_m, extension_m : float
        Strokes X, Y and extension s_E [m].
    lift_force_n : float
        Lift-cylinder force F_c [N], positive pushing (eq. 3.55-3.57).

    Returns
    -------
    float
        Total tip mass [kg] (may be negative when the force is below the bare crane's).
    """
    booms, lever = geom.moment_terms_about_j1(lift_stroke_m, jib_stroke_m, extension_m)
    return (lift_force_n * geom.lift_moment_arm_m(lift_stroke_m) - booms) / lever  # eq. 3.30


def dynamic_tip_mass_kg(geom, lift_stroke_m: float, jib_stroke_m: float, extension_m: float,
                        lift_velocity_m_s: float, jib_velocity_m_s: float, extension_velocity_m_s: float,
                        lift_accel_m_s2: float, jib_accel_m_s2: float, extension_accel_m_s2: float,
                        lift_force_n: float, thesis_denominator: bool = False) -> float:
    """Newton-Euler tip-mass estimate, eq. 3.44-3.54 (Appendix D) for the planar crane.

    The joint-1 moment from the outward/inward iteration equals the lift-cylinder moment
    (eq. 3.52-3.53); solving for the tip mass gives eq. 3.54. ``thesis_denominator=True`` uses the
    thesis's G_1 = -(9.81 (J_p5,x - J_p1,x))^-1 (with the printing-error correction J_p4 -> J_p5),
    which neglects the tip's own acceleration; the default keeps it.

    Parameters
    ----------
    geom : freqmap.runtime.scalar_kinematics.ScalarGeometry
        The crane's constants.
    lift_stroke_m, jib_stroke_m, extension_m : float
        Strokes X, Y and extension s_E [m].
    lift_velocity_m_s, jib_velocity_m_s, extension_velocity_m_s : float
        Their rates [m/s].
    lift_accel_m_s2, jib_accel_m_s2, extension_accel_m_s2 : float
        Their second derivatives [m/s^2].
    lift_force_n : float
        Lift-cylinder force F_c [N], positive pushing (eq. 3.55-3.57).
    thesis_denominator : bool, default False
        Use the thesis's G_1 (tip acceleration neglected in the denominator).

    Returns
    -------
    float
        Total tip mass [kg].
    """
    booms, lever = geom.moment_terms_about_j1(
        lift_stroke_m, jib_stroke_m, extension_m, lift_velocity_m_s, jib_velocity_m_s, extension_velocity_m_s,
        lift_accel_m_s2, jib_accel_m_s2, extension_accel_m_s2)
    if thesis_denominator:
        lever = geom.moment_terms_about_j1(lift_stroke_m, jib_stroke_m, extension_m)[1]
    return (lift_force_n * geom.lift_moment_arm_m(lift_stroke_m) - booms) / lever  # eq. 3.54


class StrokeDifferentiator:
    """Velocity and acceleration of a measured stroke by a critically damped state-variable filter.

    The stroke is passed through y'' = w^2 (u - y) - 2 w y' (a second-order low-pass, cut-off
    ``cutoff_hz``), integrated with the trapezoidal rule; its states give the filtered stroke, velocity and
    acceleration. Plain stroke differences (eq. 3.59) would amplify sensor noise twice for the
    acceleration.

    Parameters
    ----------
    sample_time_s : float
        Sample time h [s], > 0.
    cutoff_hz : float, default 5.0
        Filter frequency [Hz]; must satisfy 2 pi cutoff h <= 0.5.
    """

    __slots__ = ("_h", "_w", "_y", "_v", "_a", "_u", "_init")

    def __init__(self, sample_time_s: float, cutoff_hz: float = 5.0) -> None:
        check_sample_time(sample_time_s)
        check_positive("cutoff_hz", cutoff_hz)
        w = 2.0 * math.pi * cutoff_hz
        if w * sample_time_s > 0.5:
            raise ValidationError(f"cutoff_hz = {cutoff_hz!r} Hz is too high for sample_time_s = "
                                  f"{sample_time_s!r} s: need 2 pi cutoff h <= 0.5, i.e. cutoff <= "
                                  f"{0.5 / (2 * math.pi * sample_time_s):.4g} Hz")
        self._h, self._w = float(sample_time_s), w
        self._y = self._v = self._a = self._u = 0.0
        self._init = False

    def step(self, stroke_m: float) -> tuple[float, float, float]:
        """Feed one stroke sample [m]; return (stroke [m], velocity [m/s], acceleration [m/s^2])."""
        if not _isfinite(stroke_m):
            raise bad_input("stroke_m", stroke_m)
        if not self._init:
            self._y, self._v, self._a, self._u, self._init = float(stroke_m), 0.0, 0.0, float(stroke_m), True
            return self._y, 0.0, 0.0
        h, w = self._h, self._w
        # trapezoidal step of x' = A x + B u with x = (y, v), solved in closed form (2x2)
        y, v = self._y, self._v
        a11, a12, a21, a22 = 0.0, 1.0, -w * w, -2.0 * w
        hh = 0.5 * h
        # (I - hh A) x+ = (I + hh A) x + hh B (u_k + u_k+1); the averaged input keeps a ramp's lag exact
        m11, m12, m21, m22 = 1.0 - hh * a11, -hh * a12, -hh * a21, 1.0 - hh * a22
        r1 = y + hh * (a11 * y + a12 * v)
        r2 = v + hh * (a21 * y + a22 * v) + hh * w * w * (self._u + stroke_m)
        self._u = float(stroke_m)
        det = m11 * m22 - m12 * m21
        y1 = (r1 * m22 - m12 * r2) / det
        v1 = (m11 * r2 - m21 * r1) / det
        self._y, self._v = y1, v1
        self._a = w * w * (stroke_m - y1) - 2.0 * w * v1
        return y1, v1, self._a


class PayloadEstimator:
    """Per-sample tip-mass estimate: force (eq. 3.57) -> Newton-Euler mass (eq. 3.54) -> hold (Figure 4.9)
    -> running average (eq. 4.1-4.2).

    Parameters
    ----------
    crane : freqmap.variants.schema.CraneVariant
        Geometry, masses and the lift cylinder's areas.
    sample_time_s : float
        Sample time h [s].
    average_s : float, default 0.5
        Running-average window [s] (the thesis tried 1 s and 0.05 s, Figure 4.10).
    vibration_limit_n : float, default 20e3
        Force-vibration limit for holding the last good value [N] (section 4.3).
    dynamic : bool, default True
        Newton-Euler estimate (eq. 3.54); False uses the static balance (eq. 3.30).
    derivative_cutoff_hz : float, default 5.0
        Cut-off of the stroke differentiators [Hz].
    efficiency, max_velocity_m_s : float
        Cylinder friction model of eq. 3.55-3.57.
    """

    __slots__ = ("geom", "_a1", "_a2", "_eta", "_vmax", "_dx", "_dy", "_ds", "_hold", "_avg", "_dynamic",
                 "force_n", "raw_kg", "mass_kg", "holding")

    def __init__(self, crane, sample_time_s: float, average_s: float = 0.5, vibration_limit_n: float = 20e3,
                 dynamic: bool = True, derivative_cutoff_hz: float = 5.0,
                 efficiency: float = DEFAULT_EFFICIENCY, max_velocity_m_s: float = DEFAULT_MAX_VELOCITY_M_S,
                 initial_kg: float | None = None) -> None:
        self.geom = ScalarGeometry.from_crane(crane)
        self._a1 = crane.lift_cylinder.piston_area_m2
        self._a2 = crane.lift_cylinder.rod_side_area_m2
        self._eta = check_finite("efficiency", efficiency)
        if not 0.0 < self._eta <= 1.0:
            raise ValidationError(f"efficiency must be in (0, 1], got {efficiency!r}")
        self._vmax = check_positive("max_velocity_m_s", max_velocity_m_s, "m/s")
        self._dx = StrokeDifferentiator(sample_time_s, derivative_cutoff_hz)
        self._dy = StrokeDifferentiator(sample_time_s, derivative_cutoff_hz)
        self._ds = StrokeDifferentiator(sample_time_s, derivative_cutoff_hz)
        m0 = crane.tip.gripper_rotator_mass_kg if initial_kg is None else float(initial_kg)
        self._hold = VibrationHold(sample_time_s, limit_n=vibration_limit_n, initial_kg=m0)
        self._avg = RunningAverage.from_duration(average_s, sample_time_s, m0)
        self._dynamic = bool(dynamic)
        self.force_n = 0.0
        self.raw_kg = self.mass_kg = m0
        self.holding = False

    def step(self, lift_stroke_m: float, jib_stroke_m: float, extension_m: float,
             lift_pressure_a_pa: float, lift_pressure_b_pa: float) -> float:
        """Feed one sample; return the averaged total tip mass [kg] (also in ``mass_kg``).

        Parameters
        ----------
        lift_stroke_m, jib_stroke_m, extension_m : float
            Measured strokes X, Y and extension s_E [m].
        lift_pressure_a_pa, lift_pressure_b_pa : float
            Lift-cylinder piston- and rod-side pressures p1, p2 [Pa].

        Returns
        -------
        float
            Tip mass after the vibration hold and the running average [kg]. The cylinder force [N], the raw
            estimate [kg] and the hold flag of this sample are left in ``force_n``, ``raw_kg``, ``holding``.
        """
        x, xd, xdd = self._dx.step(lift_stroke_m)
        y, yd, ydd = self._dy.step(jib_stroke_m)
        s, sd, sdd = self._ds.step(extension_m)
        f = cylinder_force_n(lift_pressure_a_pa, lift_pressure_b_pa, self._a1, self._a2, xd, self._eta,
                             self._vmax)
        if self._dynamic:
            raw = dynamic_tip_mass_kg(self.geom, lift_stroke_m, jib_stroke_m, extension_m, xd, yd, sd,
                                      xdd, ydd, sdd, f)
        else:
            raw = static_tip_mass_kg(self.geom, lift_stroke_m, jib_stroke_m, extension_m, f)
        held, self.holding = self._hold.step(raw, f)
        self.force_n, self.raw_kg = f, raw
        self.mass_kg = self._avg.step(held)
        return self.mass_kg
