"""Per-sample command filters of the adaptive filter (Kovanen 2003, sections 3.2.1, 3.2.3 and 4.2).

Everything here runs on a controller at a fixed sample time ``h`` one sample at a time. It imports
numpy and the standard library only. The per-sample ``step()`` methods use plain Python float
arithmetic on ``__slots__`` attributes and allocate nothing beyond float scalars. Frequencies are Hz at
every interface (``f1_hz``, ``cutoff_hz``). Rad/s is used only inside the filter maths, and names say
which unit they carry (``omega_rad_s``).

Contents
--------
AdaptiveLowPass2
    The second-order low-pass of eq. 3.12, Tustin-discretised (eq. 3.26-3.28), with its omega set every
    sample from the crane's lowest natural frequency: ``omega = tuning * 2 pi f1`` (section 3.2.3).
tustin_coefficients
    The eq. 3.27 coefficients (A*, B*, D*, E*, c_a = 2/h) as ``(b, a)`` arrays with ``a[0] = 1``.
FirstOrderLowPass
    The first-order filter of eq. 3.11 in its corrected form H(s) = w / (s + w) (list of printing
    errors), Tustin-discretised, with a fixed or per-sample omega.
RampLimiter
    The ramp function used on real machines (section 4.2: 0.4 s normal, 0.8 s slow).
derivatives, simulate
    Offline, vectorised helpers: finite differences (acceleration and jerk of a velocity command,
    Figures 3.4, 3.5, 4.3) and running a filter over an array.
bench_filter_step
    Micro-benchmark of the per-sample step() methods, in microseconds per step.

Realisation of the time-varying second-order filter
---------------------------------------------------
Eq. 3.28 is a direct form: its states are past inputs and outputs, and its coefficients are recomputed
from the current omega every sample. When omega jumps (payload picked up or released, a new boom
pose), the old outputs are weighted by the new coefficients. For a time-invariant filter that is
harmless. For a time-varying one it injects a transient that the continuous filter (3.12) does not
have. ``AdaptiveLowPass2`` therefore uses, by default, a *time-warped state-space* realisation
(``realisation="warped"``). Write the filter in the phase variable ``tau = integral(omega dt)``::

    d2y/dtau2 + 2 zeta dy/dtau + y = u                       (eq. 3.12 with s = omega d/dtau)

In ``tau`` the filter is time-invariant, whatever omega(t) does. Its states are the output ``y`` and
``y' = dy/dtau = (dy/dt) / omega``. Both are physical and both have the unit of the command. One
sample is a trapezoidal (Tustin) step of length ``dtau = omega * h``. For a fixed omega this is
exactly the bilinear transform of eq. 3.26-3.27: the same output sequence as eq. 3.28, which the tests
check against ``scipy.signal.lfilter`` to 1e-10. The continuous time-warped system is an LTI
system driven by u(tau). For zeta >= 1 its output therefore stays in the interval spanned by the
initial state and past inputs. For zeta < 1 it overshoots only by the continuous filter's own
L1-excess 2 r / (1 - r), with r = exp(-pi zeta / sqrt(1 - zeta^2)) (1.4e-4 at zeta = 0.95). The tests
check both bounds with hypothesis over random omega sequences, including jumps by a factor of 10.

Measured at zeta = 0.95, with the largest excursion outside [min, max] of the inputs and the initial
state. The values are for ``h`` = 0.01 s, with ``h`` = 0.001 s in brackets. The test
``test_realisation_comparison_numbers`` checks them:

=================================================  ===================  ===================  ===================
case                                               direct (eq. 3.28)    physical (y, dy/dt)  warped (default)
=================================================  ===================  ===================  ===================
constant 1, omega toggles 2 <-> 20 rad/s, 0.5 s    0 (0)                0 (0)                0 (0)
step 0 -> 1, omega 20 -> 2 rad/s at t = 0.08 s     0.96 (0.93)          0.95 (0.93)          7.1e-5 (7.1e-5)
step 0 -> 1, omega 2 -> 20 rad/s at t = 0.3 s      6.7e-5 (6.2e-5)      6.6e-5 (6.2e-5)      7.5e-5 (7.1e-5)
step 0 -> 1, omega toggles every 7 samples         4.8e-2 (3.3e-2)      4.8e-2 (3.3e-2)      7.5e-5 (7.1e-5)
=================================================  ===================  ===================  ===================

For comparison, the continuous filter's own step overshoot at zeta = 0.95 is
exp(-pi zeta / sqrt(1 - zeta^2)) = 7.0e-5.

The direct form also loses accuracy when omega * h is small, because its poles crowd z = 1 and
``1 + a1 + a2 = 4 w^2 / B*`` is a small difference of O(1) coefficients. The measured relative
steady-state error of a constant input after settling is 3e-11 at omega h = 1.6e-3 (f1 = 1 Hz,
25 %, h = 1 ms), 1.6e-9 at 2.5e-4 and 3e-8 at 1e-4. The warped form stays below 4e-13 in all three.

The direct form I of eq. 3.28 is exact at a steady state, because each coefficient set has unit DC
gain. During a transient, though, its past outputs carry the old velocity ``dy/dt``. So does the
physical state (y, dy/dt). When omega drops tenfold, that velocity coasts against a tenfold weaker
restoring and damping action, and the output overshoots by 95 % of the step. A direct form II
(internal states scaled by 1/(1 + a1 + a2)) is far worse. With a constant input and omega toggling
between 2 and 20 rad/s, its output leaves the input level by 83 times the input (97 at h = 1 ms).
The transposed DF-II does so by 5.4 times (6.4). Neither is offered. The
warped state keeps the *phase* velocity dy/dtau. A drop of omega then slows the motion down with it,
which is what keeps the output inside the input range.

Nyquist guard: omega is clamped per sample to ``max_omega_h / h`` (default ``max_omega_h`` = 0.5,
i.e. omega * h <= 0.5, well below pi). Up to there, Tustin's frequency warping
(2/h) * arctan(omega h / 2) / omega - 1 is below 2.1 %, so no prewarping is applied (eq. 3.27 is kept
literally). For 1 <= zeta <= 2 each real continuous pole p maps to the Tustin pole
(1 - p h/2) / (1 + p h/2). At the clamp even the fast pole p = (zeta + sqrt(zeta^2 - 1)) omega has
p h / 2 <= 0.93 < 1, so all discrete poles stay positive and the discrete step response stays
monotone. A negative pole would make it ring from sample to sample.
"""

from __future__ import annotations

import math
import time
import warnings
from typing import NamedTuple

import numpy as np

from freqmap.errors import ValidationError

__all__ = [
    "AdaptiveLowPass2",
    "FirstOrderLowPass",
    "RampLimiter",
    "tustin_coefficients",
    "first_order_tustin_coefficients",
    "Derivatives",
    "derivatives",
    "simulate",
    "bench_filter_step",
    "TUNING_RECOMMENDED",
    "TUNING_ALLOWED_OPEN",
    "ZETA_RECOMMENDED",
    "RAMP_TIME_NORMAL_S",
    "RAMP_TIME_SLOW_S",
    "REALISATIONS",
]

TWO_PI = 2.0 * math.pi

#: Recommended filter tuning (fraction of f1), section 4.5.1: 20 % too slow, 30 % vibrates at stops.
TUNING_RECOMMENDED = (0.2, 0.3)
#: Open interval of accepted tunings. Near 50 % is the half-critical sub-harmonic (section 3.2.3).
TUNING_ALLOWED_OPEN = (0.0, 0.5)
#: Recommended damping factor of the second-order filter, section 3.2.1 ("critical", 0.9 ... 1.0).
ZETA_RECOMMENDED = (0.9, 1.0)
#: Ramp times compared in section 4.2 [s].
RAMP_TIME_NORMAL_S = 0.4
RAMP_TIME_SLOW_S = 0.8
#: Realisations of AdaptiveLowPass2 (see the module docstring).
REALISATIONS = ("warped", "physical", "direct")

_isfinite = math.isfinite


# --------------------------------------------------------------------------------------------------
# argument checks (shared with freqmap.runtime.damping and freqmap.runtime.payload)
# --------------------------------------------------------------------------------------------------


def _check_finite(name: str, value: float) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValidationError(f"{name} must be a finite number, got {value!r}") from None
    if not _isfinite(v):
        raise ValidationError(f"{name} must be a finite number, got {value!r}")
    return v


def _check_positive(name: str, value: float, unit: str = "") -> float:
    v = _check_finite(name, value)
    if v <= 0.0:
        raise ValidationError(f"{name} must be > 0{(' ' + unit) if unit else ''}, got {value!r}")
    return v


def _check_sample_time(sample_time_s: float) -> float:
    return _check_positive("sample_time_s", sample_time_s, "s")


def _check_zeta(zeta: float, *, recommended: tuple[float, float] | None = ZETA_RECOMMENDED) -> float:
    z = _check_finite("zeta", zeta)
    if not 0.0 < z <= 2.0:
        raise ValidationError(f"zeta must be in (0, 2], got {zeta!r}")
    if recommended is not None and not recommended[0] <= z <= recommended[1]:
        warnings.warn(
            f"zeta={z} is outside the recommended {recommended[0]}-{recommended[1]} (section 3.2.1)",
            stacklevel=3,
        )
    return z


def _check_tuning(tuning: float, *, warn: bool = True) -> float:
    t = _check_finite("tuning", tuning)
    lo, hi = TUNING_ALLOWED_OPEN
    if not lo < t < hi:
        raise ValidationError(
            f"tuning must be in ({lo}, {hi}) (fraction of f1; tunings near 50 % excite the half-critical "
            f"sub-harmonic, section 3.2.3), got {tuning!r}"
        )
    if warn and not TUNING_RECOMMENDED[0] <= t <= TUNING_RECOMMENDED[1]:
        warnings.warn(
            f"tuning={t} is outside the recommended {TUNING_RECOMMENDED[0]}-{TUNING_RECOMMENDED[1]} "
            "(section 4.5.1: 20 % reacts too slowly, 30 % vibrates at stops)",
            stacklevel=3,
        )
    return t


def _check_max_omega_h(max_omega_h: float) -> float:
    v = _check_finite("max_omega_h", max_omega_h)
    if not 0.0 < v <= 1.0:
        raise ValidationError(f"max_omega_h must be in (0, 1] (omega*h; Nyquist is pi), got {max_omega_h!r}")
    return v


def _bad_input(name: str, value: float) -> ValidationError:
    return ValidationError(f"{name} must be finite, got {value!r}")


def _bad_omega(value: float) -> ValidationError:
    return ValidationError(f"omega_rad_s must be finite and > 0, got {value!r}")


def _bad_f1(value: float) -> ValidationError:
    return ValidationError(f"f1_hz must be finite and > 0, got {value!r}")


# --------------------------------------------------------------------------------------------------
# coefficients (offline / tests)
# --------------------------------------------------------------------------------------------------


def tustin_coefficients(omega_rad_s: float, zeta: float, sample_time_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Tustin coefficients of the second-order low-pass eq. 3.12, in the form of eq. 3.27.

    Parameters
    ----------
    omega_rad_s : float
        Filter frequency omega [rad/s], > 0.
    zeta : float
        Damping factor [-], in (0, 2].
    sample_time_s : float
        Sample time h [s], > 0.

    Returns
    -------
    b, a : numpy.ndarray
        Numerator ``A*/B* * [1, 2, 1]`` and denominator ``[1, D*/B*, E*/B*]`` (``a[0] = 1``), in the
        ``scipy.signal.lfilter`` convention. Note that eq. 3.24/3.25 name them the other way round:
        there ``a_m`` is the numerator and ``b_n`` the denominator.
    """
    w = _check_positive("omega_rad_s", omega_rad_s, "rad/s")
    z = _check_zeta(zeta, recommended=None)
    h = _check_sample_time(sample_time_s)
    ca = 2.0 / h  # eq. 3.27: c_a = 2/h
    a_star = w * w  # A*
    b_star = ca * ca + w * w + 2.0 * z * w * ca  # B*
    d_star = 2.0 * (w * w - ca * ca)  # D*
    e_star = ca * ca + w * w - 2.0 * z * w * ca  # E*
    b = np.array([a_star, 2.0 * a_star, a_star]) / b_star  # eq. 3.27 numerator
    a = np.array([1.0, d_star / b_star, e_star / b_star])  # eq. 3.27 denominator
    return b, a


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
    w = _check_positive("omega_rad_s", omega_rad_s, "rad/s")
    h = _check_sample_time(sample_time_s)
    q = 0.5 * w * h
    g = q / (1.0 + q)
    return np.array([g, g]), np.array([1.0, -(1.0 - q) / (1.0 + q)])


# --------------------------------------------------------------------------------------------------
# second-order adaptive low-pass
# --------------------------------------------------------------------------------------------------

_KIND_WARPED, _KIND_PHYSICAL, _KIND_DIRECT = 0, 1, 2


class AdaptiveLowPass2:
    """Second-order adaptive low-pass, eq. 3.12, Tustin-discretised (eq. 3.26-3.28), omega set per sample.

    ``H(s) = w^2 / (s^2 + 2 zeta w s + w^2)`` with ``w = tuning * 2 pi f1`` (section 3.2.3), where ``f1``
    is the crane's lowest natural frequency for the current pose and payload.

    Parameters
    ----------
    sample_time_s : float
        Controller sample time h [s], > 0.
    zeta : float, default 0.95
        Damping factor [-]. Allowed (0, 2]; outside 0.9-1.0 (section 3.2.1) a warning is issued.
    tuning : float, default 0.25
        Filter frequency as a fraction of f1 [-]. Allowed (0, 0.5); outside 0.2-0.3 (section 4.5.1)
        a warning is issued. 25 % was found best for normal operation (section 4.5.1).
    realisation : {"warped", "physical", "direct"}, default "warped"
        ``"warped"``: states (y, dy/dtau), tau = integral(omega dt), trapezoidal step dtau = omega h.
        It has no transient when omega jumps (see the module docstring for the measurements).
        ``"physical"``: states (y, dy/dt), trapezoidal in t. Kept for comparison: it overshoots by
        about 95 % when omega drops tenfold in mid-transient.
        ``"direct"``: eq. 3.28 literally (direct form I, coefficients recomputed each sample). Kept for
        comparison, same failure as "physical".
        All three give identical outputs for a fixed omega (the bilinear transform of eq. 3.12).
    max_omega_h : float, default 0.5
        Nyquist guard: per sample, omega is clamped to ``max_omega_h / h`` [rad/s]. Allowed (0, 1].
    initial_value : float, default 0.0
        Steady state the filter starts in (see `reset`).

    Notes
    -----
    `step` and `step_omega` raise ValueError (`freqmap.errors.ValidationError`) for a non-finite
    command or a non-finite or non-positive frequency. The clamped omega of the latest step is
    available as `omega_rad_s`.
    """

    __slots__ = (
        "_h",
        "_half_h",
        "_zeta",
        "_two_zeta",
        "_tuning",
        "_omega_scale",
        "_omega_max",
        "_kind",
        "_realisation",
        "_y",
        "_d",
        "_u_prev",
        "_u_prev2",
        "_y_prev2",
        "_omega",
    )

    def __init__(
        self,
        sample_time_s: float,
        zeta: float = 0.95,
        tuning: float = 0.25,
        realisation: str = "warped",
        max_omega_h: float = 0.5,
        initial_value: float = 0.0,
    ) -> None:
        self._h = _check_sample_time(sample_time_s)
        self._half_h = 0.5 * self._h
        self._zeta = _check_zeta(zeta)
        self._two_zeta = 2.0 * self._zeta
        self._tuning = _check_tuning(tuning)
        self._omega_scale = self._tuning * TWO_PI  # eq. 3.12 omega = tuning * 2 pi f1 (section 3.2.3)
        self._omega_max = _check_max_omega_h(max_omega_h) / self._h
        if realisation not in REALISATIONS:
            raise ValidationError(f"realisation must be one of {REALISATIONS}, got {realisation!r}")
        self._realisation = realisation
        self._kind = REALISATIONS.index(realisation)
        self._omega = 0.0
        self.reset(initial_value)

    # ---- read-only properties -----------------------------------------------------------------
    @property
    def sample_time_s(self) -> float:
        """Sample time h [s]."""
        return self._h

    @property
    def zeta(self) -> float:
        """Damping factor [-]."""
        return self._zeta

    @property
    def tuning(self) -> float:
        """Filter frequency as a fraction of f1 [-]."""
        return self._tuning

    @property
    def realisation(self) -> str:
        """Name of the realisation in use."""
        return self._realisation

    @property
    def max_omega_rad_s(self) -> float:
        """Nyquist-guard clamp of omega [rad/s]."""
        return self._omega_max

    @property
    def omega_rad_s(self) -> float:
        """Omega applied in the latest step, after clamping [rad/s]; 0.0 before the first step."""
        return self._omega

    @property
    def output(self) -> float:
        """Latest output y [command unit]."""
        return self._y

    # ---- state ------------------------------------------------------------------------------
    def reset(self, value: float = 0.0) -> None:
        """Put the filter in the steady state at ``value``.

        Afterwards a constant input equal to ``value`` gives a constant output ``value`` with no
        transient: y = value, dy/dt = 0, past inputs and outputs = value.

        Parameters
        ----------
        value : float
            Steady-state input and output [command unit], finite.
        """
        v = _check_finite("value", value)
        self._y = v
        self._d = 0.0  # dy/dtau (warped) or dy/dt (physical); unused by "direct"
        self._u_prev = v  # e_{i-1}
        self._u_prev2 = v  # e_{i-2} ("direct")
        self._y_prev2 = v  # u_{i-2} ("direct"; u_{i-1} is _y)

    # ---- per sample -------------------------------------------------------------------------
    def step(self, command: float, f1_hz: float) -> float:
        """Filter one sample with omega = tuning * 2 pi f1_hz (section 3.2.3).

        Parameters
        ----------
        command : float
            Input sample, e.g. a joystick velocity command [V].
        f1_hz : float
            Lowest natural frequency of the crane at this sample [Hz], finite and > 0.

        Returns
        -------
        float
            Filtered command [same unit as ``command``].
        """
        if not (f1_hz > 0.0 and f1_hz < math.inf):  # also rejects NaN
            raise _bad_f1(f1_hz)
        return self.step_omega(command, self._omega_scale * f1_hz)

    def step_omega(self, command: float, omega_rad_s: float) -> float:
        """Filter one sample with the filter frequency given directly.

        Parameters
        ----------
        command : float
            Input sample [command unit], finite.
        omega_rad_s : float
            Filter frequency omega [rad/s], finite and > 0; clamped to `max_omega_rad_s`.

        Returns
        -------
        float
            Filtered command [same unit as ``command``].
        """
        if not _isfinite(command):
            raise _bad_input("command", command)
        w = omega_rad_s
        if not (w > 0.0 and w < math.inf):
            raise _bad_omega(omega_rad_s)
        if w > self._omega_max:  # Nyquist guard (module docstring)
            w = self._omega_max
        self._omega = w
        u = float(command)
        kind = self._kind
        y = self._y
        if kind == 0:
            # Time-warped state space: y'' + 2 zeta y' + y = u in tau, trapezoid with dtau = w h.
            # For a fixed w this is the bilinear transform eq. 3.26-3.27 (identical outputs to eq. 3.28).
            a = w * self._half_h  # = w / c_a, c_a = 2/h (eq. 3.27)
            a2 = a * a
            tz = self._two_zeta * a
            d = self._d
            d_new = (d * (1.0 - tz - a2) + a * (self._u_prev + u - 2.0 * y)) / (1.0 + tz + a2)  # B*/c_a^2
            y = y + a * (d + d_new)
            self._d = d_new
        elif kind == 1:
            # Physical state space (y, dy/dt), trapezoid in t with the current w.
            hh = self._half_h
            a = w * hh
            a2 = a * a
            tz = self._two_zeta * a
            v = self._d
            v_new = (v * (1.0 - tz - a2) + hh * w * w * (self._u_prev + u - 2.0 * y)) / (1.0 + tz + a2)
            y = y + hh * (v + v_new)
            self._d = v_new
        else:
            # eq. 3.28 (direct form I), coefficients of eq. 3.27 recomputed from the current w.
            ca = 2.0 / self._h  # c_a
            ca2 = ca * ca
            a_star = w * w  # A*
            tzc = self._two_zeta * w * ca
            b_star = ca2 + a_star + tzc  # B*
            d_star = 2.0 * (a_star - ca2)  # D*
            e_star = ca2 + a_star - tzc  # E*
            y_new = (a_star * (u + 2.0 * self._u_prev + self._u_prev2) - d_star * y - e_star * self._y_prev2) / b_star
            self._y_prev2 = y
            self._u_prev2 = self._u_prev
            y = y_new
        self._u_prev = u
        self._y = y
        return y


# --------------------------------------------------------------------------------------------------
# first-order low-pass and ramp baselines
# --------------------------------------------------------------------------------------------------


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
        self._h = _check_sample_time(sample_time_s)
        self._half_h = 0.5 * self._h
        self._tuning = _check_tuning(tuning, warn=False)
        self._omega_scale = self._tuning * TWO_PI
        max_wh = _check_max_omega_h(max_omega_h)
        self._omega_max = max_wh / self._h
        if cutoff_hz is None:
            self._omega_fixed = 0.0
        else:
            f = _check_positive("cutoff_hz", cutoff_hz, "Hz")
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
        v = _check_finite("value", value)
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
                raise _bad_f1(f1_hz)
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
            raise _bad_input("command", command)
        w = omega_rad_s
        if not (w > 0.0 and w < math.inf):
            raise _bad_omega(omega_rad_s)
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
        self._h = _check_sample_time(sample_time_s)
        ramp = _check_positive("ramp_time_s", ramp_time_s, "s")
        fs = _check_positive("full_scale_v", full_scale_v, "V")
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
        self._y = _check_finite("value", value)

    def step(self, command_v: float) -> float:
        """Move one sample towards ``command_v`` [V] at the rate limit; returns the output [V]."""
        if not _isfinite(command_v):
            raise _bad_input("command_v", command_v)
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


# --------------------------------------------------------------------------------------------------
# offline helpers (vectorised, may allocate)
# --------------------------------------------------------------------------------------------------


class Derivatives(NamedTuple):
    """First, second and third backward differences of a sampled signal.

    For a velocity command these are acceleration [unit/s], jerk [unit/s^2] and snap [unit/s^3]
    (Figures 3.4, 3.5, 4.3).
    """

    first: np.ndarray
    second: np.ndarray
    third: np.ndarray


def derivatives(signal: np.ndarray, sample_time_s: float) -> Derivatives:
    """Backward finite differences of order 1, 2 and 3, divided by h, h^2 and h^3.

    The signal is taken to be at rest before its first sample (the sample before is ``signal[0]``),
    so every output has the length of ``signal`` and starts at zero. With a velocity command as the
    input, ``first`` is the acceleration and ``second`` the jerk that section 3.2.1 relates to the
    excitation of structural vibration.

    Parameters
    ----------
    signal : array_like, shape (n,)
        Sampled signal, e.g. a velocity command [V] or a velocity [m/s].
    sample_time_s : float
        Sample time h [s], > 0.

    Returns
    -------
    Derivatives
        ``(first, second, third)``, each shape (n,).
    """
    h = _check_sample_time(sample_time_s)
    x = np.asarray(signal, dtype=float)
    if x.ndim != 1 or x.size == 0:
        raise ValidationError(f"signal must be a non-empty 1-D array, got shape {x.shape}")
    d1 = np.diff(x, prepend=x[0]) / h
    d2 = np.diff(d1, prepend=0.0) / h
    d3 = np.diff(d2, prepend=0.0) / h
    return Derivatives(d1, d2, d3)


def simulate(filter_obj, commands: np.ndarray, f1_hz: float | np.ndarray | None = None, initial: float | None = None) -> np.ndarray:
    """Run a per-sample filter over an array of commands.

    Parameters
    ----------
    filter_obj : object with ``step``
        `AdaptiveLowPass2`, `FirstOrderLowPass`, `RampLimiter` or anything with ``step(command)``
        or ``step(command, f1_hz)``.
    commands : array_like, shape (n,)
        Input samples [command unit].
    f1_hz : float or array_like of shape (n,), optional
        Lowest natural frequency per sample [Hz]. If given, ``filter_obj.step(command, f1)`` is
        called; if None, ``filter_obj.step(command)``.
    initial : float, optional
        If given, ``filter_obj.reset(initial)`` is called first. Otherwise the filter continues from
        its current state.

    Returns
    -------
    numpy.ndarray, shape (n,)
        Filter outputs.
    """
    u = np.asarray(commands, dtype=float)
    if u.ndim != 1:
        raise ValidationError(f"commands must be a 1-D array, got shape {u.shape}")
    if initial is not None:
        filter_obj.reset(initial)
    out = np.empty_like(u)
    step = filter_obj.step
    ul = u.tolist()
    if f1_hz is None:
        for k, c in enumerate(ul):
            out[k] = step(c)
    else:
        f = np.broadcast_to(np.asarray(f1_hz, dtype=float), u.shape).tolist()
        for k, (c, fk) in enumerate(zip(ul, f, strict=True)):
            out[k] = step(c, fk)
    return out


# --------------------------------------------------------------------------------------------------
# micro-benchmark
# --------------------------------------------------------------------------------------------------


def _time_us(fn, args_list, repeats: int) -> float:
    best = math.inf
    n = len(args_list)
    for _ in range(repeats):
        t0 = time.perf_counter()
        for args in args_list:
            fn(*args)
        best = min(best, time.perf_counter() - t0)
    return best / n * 1e6


def bench_filter_step(n: int = 20000, repeats: int = 3, sample_time_s: float = 0.001) -> dict:
    """Micro-benchmark of the per-sample ``step()`` methods.

    Parameters
    ----------
    n : int, default 20000
        Steps per timing run.
    repeats : int, default 3
        Timing runs per object; the best is reported.
    sample_time_s : float, default 0.001
        Sample time used to build the objects [s].

    Returns
    -------
    dict
        ``{"n": n, "repeats": repeats, "<object>_us": microseconds per step, ...}``. The times include
        the Python call and loop overhead (about 0.05-0.1 us). The argument tuples are built
        beforehand. The loop overhead is not subtracted.
    """
    from freqmap.runtime.damping import HighPass2, SemiActiveDamper  # local: damping imports this module
    from freqmap.runtime.payload import RunningAverage, VibrationHold

    if int(n) < 1:
        raise ValidationError(f"n must be >= 1, got {n!r}")
    n = int(n)
    h = _check_sample_time(sample_time_s)
    rng = np.random.default_rng(0)
    cmd = rng.uniform(-10.0, 10.0, n).tolist()
    f1 = np.repeat(rng.choice([1.0, 4.7], size=n // 50 + 1), 50)[:n].tolist()
    pairs = list(zip(cmd, f1, strict=True))
    singles = [(c,) for c in cmd]
    res: dict = {"n": n, "repeats": repeats, "sample_time_s": h}
    for name in REALISATIONS:
        flt = AdaptiveLowPass2(h, realisation=name)
        res[f"adaptive_lowpass2_{name}_us"] = _time_us(flt.step, pairs, repeats)
    res["first_order_lowpass_us"] = _time_us(FirstOrderLowPass(h).step, pairs, repeats)
    res["ramp_limiter_us"] = _time_us(RampLimiter(h, RAMP_TIME_NORMAL_S).step, singles, repeats)
    res["highpass2_us"] = _time_us(HighPass2(h, 0.5).step, singles, repeats)
    damper = SemiActiveDamper(h, piston_area_m2=7.854e-3, rod_side_area_m2=5.391e-3)
    stroke = (0.2 + 0.01 * np.sin(np.arange(n) * h * 2 * np.pi)).tolist()
    pa = (8e6 + 1e6 * rng.standard_normal(n)).tolist()
    pb = (1e6 + 1e5 * rng.standard_normal(n)).tolist()
    dargs = [(c * 0.3, s, a, b) for c, s, a, b in zip(cmd, stroke, pa, pb, strict=True)]
    res["semi_active_damper_us"] = _time_us(damper.step, dargs, repeats)
    mass = (200.0 + 50.0 * rng.standard_normal(n)).tolist()
    res["running_average_us"] = _time_us(RunningAverage(1000, 200.0).step, [(m,) for m in mass], repeats)
    force = (5e4 + 3e4 * rng.standard_normal(n)).tolist()
    res["vibration_hold_us"] = _time_us(
        VibrationHold(h).step, list(zip(mass, force, strict=True)), repeats
    )
    return res
