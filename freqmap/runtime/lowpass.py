"""Second-order adaptive low-pass of the command filter (Kovanen 2003, sections 3.2.1 and 3.2.3).

Runs on a controller at a fixed sample time ``h``, one sample at a time, with numpy and the standard
library only. The per-sample ``step()`` methods use plain Python float arithmetic on ``__slots__``
attributes and allocate nothing beyond float scalars. Frequencies are Hz at every interface (``f1_hz``);
rad/s is used only inside the filter maths, and names say which unit they carry (``omega_rad_s``).

Contents
--------
AdaptiveLowPass2
    The second-order low-pass of eq. 3.12, Tustin-discretised (eq. 3.26-3.28), with its omega set every
    sample from the crane's lowest natural frequency: ``omega = tuning * 2 pi f1`` (section 3.2.3).
tustin_coefficients
    The eq. 3.27 coefficients (A*, B*, D*, E*, c_a = 2/h) as ``(b, a)`` arrays with ``a[0] = 1``.

The first-order baseline is in :mod:`freqmap.runtime.first_order`, the ramp in :mod:`freqmap.runtime.ramp`
and the offline helpers (``derivatives``, ``simulate``) in :mod:`freqmap.runtime.signals`.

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

import numpy as np

from freqmap._checks import (
    TUNING_ALLOWED_OPEN,
    TUNING_RECOMMENDED,
    ZETA_RECOMMENDED,
    bad_f1,
    bad_input,
    bad_omega,
    check_finite,
    check_max_omega_h,
    check_positive,
    check_sample_time,
    check_tuning,
    check_zeta,
)
from freqmap.errors import ValidationError

__all__ = [
    "AdaptiveLowPass2",
    "tustin_coefficients",
    "REALISATIONS",
    "TUNING_RECOMMENDED",
    "TUNING_ALLOWED_OPEN",
    "ZETA_RECOMMENDED",
    "TWO_PI",
]

#: 2 pi [rad per cycle]: omega [rad/s] = 2 pi f [Hz].
TWO_PI = 2.0 * math.pi
#: Realisations of AdaptiveLowPass2 (see the module docstring).
REALISATIONS = ("warped", "physical", "direct")

_isfinite = math.isfinite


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
    w = check_positive("omega_rad_s", omega_rad_s, "rad/s")
    z = check_zeta(zeta, recommended=None)
    h = check_sample_time(sample_time_s)
    ca = 2.0 / h  # eq. 3.27: c_a = 2/h
    a_star = w * w  # A*
    b_star = ca * ca + w * w + 2.0 * z * w * ca  # B*
    d_star = 2.0 * (w * w - ca * ca)  # D*
    e_star = ca * ca + w * w - 2.0 * z * w * ca  # E*
    b = np.array([a_star, 2.0 * a_star, a_star]) / b_star  # eq. 3.27 numerator
    a = np.array([1.0, d_star / b_star, e_star / b_star])  # eq. 3.27 denominator
    return b, a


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
        self._h = check_sample_time(sample_time_s)
        self._half_h = 0.5 * self._h
        self._zeta = check_zeta(zeta)
        self._two_zeta = 2.0 * self._zeta
        self._tuning = check_tuning(tuning)
        self._omega_scale = self._tuning * TWO_PI  # eq. 3.12 omega = tuning * 2 pi f1 (section 3.2.3)
        self._omega_max = check_max_omega_h(max_omega_h) / self._h
        if realisation not in REALISATIONS:
            raise ValidationError(f"realisation must be one of {REALISATIONS}, got {realisation!r}")
        self._realisation = realisation
        self._kind = REALISATIONS.index(realisation)  # an int: step() branches on it without a string compare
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
        v = check_finite("value", value)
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
            raise bad_f1(f1_hz)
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
            raise bad_input("command", command)
        w = omega_rad_s
        if not (w > 0.0 and w < math.inf):
            raise bad_omega(omega_rad_s)
        if w > self._omega_max:  # Nyquist guard (module docstring)
            w = self._omega_max
        self._omega = w
        u = float(command)
        kind = self._kind  # index in REALISATIONS: 0 warped, 1 physical, 2 direct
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

