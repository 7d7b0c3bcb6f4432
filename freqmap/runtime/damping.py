"""Semi-active damping by pressure feedback (Kovanen 2003, section 3.3, eq. 3.58-3.61; section 4.4).

The cylinder force ``F_c = A1 p1 - A2 p2`` (eq. 3.58) and the cylinder velocity from stroke differences
(eq. 3.59) pass each through a second-order high-pass. Their sum divided by ``F_hpmax`` is the
dimensionless damp signal of eq. 3.61; times ``gain`` and the valve's full scale ``full_scale_v`` it is the
damping command [V] added to the lift-cylinder valve. It is saturated to +/- 5 V (50 % of the 10 V valve
scale) and active only while the joystick is inside +/- 2 V (Figure 3.13).

Scale of eq. 3.61: which unit U_damp has
----------------------------------------
Eq. 3.61, ``U_damp = -(v_h + F_h) / F_hpmax``, is a force divided by a force: it has no unit. Two readings:

A. *U_damp in volts* (``full_scale_v = 1``). The damping term is then at most ``gain x 1 V`` when the
   high-passed force reaches F_hpmax = 2.2e5 N (220 kN, 14 MPa on the TJ71F72's 140 mm lift piston), so
   the +/-5 V saturation the thesis describes could act only at five times the largest vibration the
   preset was taken from: it would never act.
B. *U_damp as a fraction of the valve's input scale* (``full_scale_v = 10``, the default). +/-1 is the
   valve's full scale of +/-10 V, the scale in which the thesis states the saturation ("limited to 50 % of
   valve's maximum input scale so that the signal always remained within the range of +/-5 volts",
   section 3.3). The controller was a MATLAB/Simulink model on dSPACE hardware (section 4.1.2), whose
   converter blocks map the Simulink signal +/-1 to +/-10 V: a dimensionless U_damp of eq. 3.61 leaves the
   model on that scale. F_hpmax "has to be large enough for the damping signal not to grow too large in
   comparison with the original range of the input signals" (section 3.3): at |F_h| = F_hpmax the signal
   equals the full input range, which is that comparison. The "gain 1 and 2" of Table 4.2 multiply U_damp
   (section 3.3: "multiply the damping signal, U_damp, by some gain"); with reading B, gain 2 saturates
   at |F_h| = F_hpmax / 4 = 55 kN (a +/-3.6 MPa pressure oscillation on the TJ71F72's piston), a
   quarter of the largest high-passed force of the vigorous drives the preset was taken from.

Reading B is the default; ``full_scale_v=1.0`` gives reading A. In SI terms the force gain is
``gain * full_scale_v / F_hpmax`` = 4.5e-5 V/N (0.045 V/kN) at gain 1 with reading B
(:attr:`SemiActiveDamper.force_gain_v_per_n`).

Per-sample code: numpy and the standard library only, ``__slots__`` state, plain float arithmetic.

Default high-pass cutoff
------------------------
The thesis does not give the cutoff of the high-pass. The default is ``cutoff_hz = 0.3`` Hz with
``zeta = 0.707`` (Butterworth). The reasoning: the lowest natural frequency f1 of the cranes is
1-4.7 Hz (Figure 4.16, Appendix A). The damper works by being 180 deg out of phase with that
oscillation (section 4.4), so the high-pass must pass it with little gain and phase error. It must
also remove the static load force and slow drifts. Its phase lead at f1 is what matters:

==========  ===================  ===================  ==============
cutoff      at 1 Hz              at 4.7 Hz            at 0.1 Hz
==========  ===================  ===================  ==============
0.25 Hz     gain 0.998, +21 deg  gain 1.000, +4 deg   gain 0.16
0.3 Hz      gain 0.996, +25 deg  gain 1.000, +5 deg   gain 0.11
0.5 Hz      gain 0.970, +43 deg  gain 1.000, +9 deg   gain 0.04
==========  ===================  ===================  ==============

0.3 Hz, a factor of 3.3 below the lowest f1, keeps the lead at or below 25 deg over the whole f1
range. It still decays a static force step with a time constant 1 / (zeta w) = 0.75 s, and DC is
removed exactly. 0.5 Hz would give 43 deg of lead on a heavily loaded, fully extended crane
(f1 near 1 Hz).
"""

from __future__ import annotations

import math
import warnings

import numpy as np

from freqmap._checks import (
    bad_input,
    check_finite,
    check_max_omega_h,
    check_positive,
    check_sample_time,
    check_zeta,
)
from freqmap.errors import ValidationError
from freqmap.runtime.lowpass import TWO_PI

__all__ = ["HighPass2", "SemiActiveDamper", "highpass_tustin_coefficients", "DEFAULT_CUTOFF_HZ", "GAIN_RECOMMENDED",
           "FULL_SCALE_V", "F_HPMAX_N"]

#: Default high-pass cutoff [Hz]; see the module docstring for the reasoning.
DEFAULT_CUTOFF_HZ = 0.3
#: Gains used in the test drives, sections 3.3 and 4.5 ("switched between one and two").
GAIN_RECOMMENDED = (1.0, 2.0)
#: Volts per unit of the dimensionless U_damp of eq. 3.61: the valve's full input scale, 10 V (reading B
#: of the module docstring; section 3.3: +/-5 V is "50 % of valve's maximum input scale").
FULL_SCALE_V = 10.0
#: F_hpmax of eq. 3.61 [N]: "most tests were driven using the preset value, 2.2e5" (section 3.3).
F_HPMAX_N = 2.2e5

_isfinite = math.isfinite


def highpass_tustin_coefficients(omega_rad_s: float, zeta: float, sample_time_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Tustin coefficients of H(s) = s^2 / (s^2 + 2 zeta w s + w^2), with s from eq. 3.26.

    The denominator is that of eq. 3.27 (B*, D*, E*, c_a = 2/h). The numerator is
    ``c_a^2 (1 - 2 z^-1 + z^-2) / B*``.

    Parameters
    ----------
    omega_rad_s : float
        Corner frequency [rad/s], > 0.
    zeta : float
        Damping factor [-], in (0, 2].
    sample_time_s : float
        Sample time h [s], > 0.

    Returns
    -------
    b, a : numpy.ndarray
        ``scipy.signal.lfilter`` convention, ``a[0] = 1``.
    """
    w = check_positive("omega_rad_s", omega_rad_s, "rad/s")
    z = check_zeta(zeta, recommended=None)
    h = check_sample_time(sample_time_s)
    ca = 2.0 / h
    ca2 = ca * ca
    b_star = ca2 + w * w + 2.0 * z * w * ca
    d_star = 2.0 * (w * w - ca2)
    e_star = ca2 + w * w - 2.0 * z * w * ca
    return np.array([ca2, -2.0 * ca2, ca2]) / b_star, np.array([1.0, d_star / b_star, e_star / b_star])


class HighPass2:
    """Second-order high-pass s^2 / (s^2 + 2 zeta w s + w^2), Tustin (eq. 3.26), fixed cutoff.

    It is realised as direct form I: past inputs and outputs, coefficients fixed at construction.
    The cutoff does not vary, so the time-varying problems of eq. 3.28 do not arise here.

    Parameters
    ----------
    sample_time_s : float
        Sample time h [s], > 0.
    cutoff_hz : float
        Corner frequency [Hz], > 0, with 2 pi cutoff_hz h <= max_omega_h.
    zeta : float, default 0.707
        Damping factor [-], in (0, 2] (0.707 is Butterworth).
    max_omega_h : float, default 0.5
        Upper limit on omega h; allowed (0, 1]. A fixed filter above it is rejected, not clamped.
    initial_input : float, default 0.0
        Input level of the initial steady state (output 0), see `reset`.
    """

    __slots__ = ("_b0", "_b1", "_a1", "_a2", "_e1", "_e2", "_y1", "_y2", "_omega", "_h")

    def __init__(
        self,
        sample_time_s: float,
        cutoff_hz: float,
        zeta: float = 0.707,
        max_omega_h: float = 0.5,
        initial_input: float = 0.0,
    ) -> None:
        self._h = check_sample_time(sample_time_s)
        f = check_positive("cutoff_hz", cutoff_hz, "Hz")
        z = check_zeta(zeta, recommended=None)
        wh_max = check_max_omega_h(max_omega_h)
        w = TWO_PI * f
        if w * self._h > wh_max:
            raise ValidationError(
                f"cutoff_hz must be <= max_omega_h / (2 pi sample_time_s) = {wh_max / (TWO_PI * self._h):.6g} Hz, "
                f"got {cutoff_hz!r}"
            )
        self._omega = w
        b, a = highpass_tustin_coefficients(w, z, self._h)
        self._b0 = float(b[0])  # b2 = b0, b1 = -2 b0
        self._b1 = float(b[1])
        self._a1 = float(a[1])
        self._a2 = float(a[2])
        self.reset(initial_input)

    @property
    def omega_rad_s(self) -> float:
        """Corner frequency [rad/s]."""
        return self._omega

    @property
    def output(self) -> float:
        """Latest output [input unit]."""
        return self._y1

    def reset(self, value: float = 0.0) -> None:
        """Set the steady state for a constant input ``value``: past inputs = value, output 0.

        Parameters
        ----------
        value : float
            Constant input level [input unit].
        """
        v = check_finite("value", value)
        self._e1 = v
        self._e2 = v
        self._y1 = 0.0
        self._y2 = 0.0

    def step(self, value: float) -> float:
        """Filter one sample; ``value`` finite [any unit]. Returns the high-passed sample [same unit]."""
        if not _isfinite(value):
            raise bad_input("value", value)
        e = float(value)
        b0 = self._b0
        # eq. 3.24 form with the high-pass coefficients: b = b0 [1, -2, 1]
        y = b0 * (e + self._e2) + self._b1 * self._e1 - self._a1 * self._y1 - self._a2 * self._y2
        self._e2 = self._e1
        self._e1 = e
        self._y2 = self._y1
        self._y1 = y
        return y


class SemiActiveDamper:
    """Semi-active damping signal of section 3.3 (Figures 3.12, 3.13).

    Per sample::

        F_c   = A1 p1 - A2 p2                               (eq. 3.58)
        v     = (X_n - X_{n-1}) / h                         (eq. 3.59)
        U     = -gain * full_scale_v * (v_h + F_h) / F_hpmax (eq. 3.61 [-] on the valve's scale [V], gain 4.5)
        U     = clip(U, -saturation_v, +saturation_v)       (Figure 3.13 saturation, 5 V = 50 % of 10 V)
        out   = U if |joystick_v| <= active_band_v else 0   (Figure 3.13 "Damp ON/OFF", +/- 2 V)

    ``v_h`` [m/s] and ``F_h`` [N] are the high-passed velocity and force. As in eq. 3.61, with the
    thesis's gains K_v = K_f = 1 (eq. 3.60), they are added *as numbers*. The velocity term is then
    negligible next to a force of 1e4-1e5 N. The thesis says so ("v_h has very little influence on
    damping") and keeps it; so does this class.

    Parameters
    ----------
    sample_time_s : float
        Sample time h [s], > 0.
    piston_area_m2 : float
        Piston-side area A1 [m^2], > 0 (keyword-only).
    rod_side_area_m2 : float
        Rod-side (annulus) area A2 = A1 - rod cross-section [m^2], in (0, A1] (keyword-only).
    cutoff_hz : float, default 0.3
        High-pass corner for both force and velocity [Hz]. The thesis gives none; see the module
        docstring for why 0.3 Hz.
    gain : float, default 1.0
        Damping gain [-]. The test drives used 1 and 2 (sections 3.3, 4.5): outside 1-2 a warning is
        issued, a negative gain is an error.
    f_hpmax_n : float, default 2.2e5
        Maximum high-passed force F_hpmax [N] (section 3.3 preset), > 0.
    full_scale_v : float, default 10.0
        Volts per unit of eq. 3.61's dimensionless U_damp [V], > 0: the valve's full input scale (reading B
        of the module docstring). 1.0 reads U_damp as volts (reading A).
    saturation_v : float, default 5.0
        Saturation of the damping command [V], > 0.
    active_band_v : float, default 2.0
        Damping is active only while ``|joystick_v| <= active_band_v`` [V], >= 0.
    zeta : float, default 0.707
        Damping factor of the high-passes [-].

    Notes
    -----
    Outside the active band the output is 0, but both high-passes keep running. The damping
    therefore starts with settled states when the joystick returns to the band. The first `step`
    after construction or `reset` sets the stroke history and the high-pass states to the first
    sample's steady state. Without that, the static load force would give a full-scale high-pass
    transient at start-up. The thesis also applied the damping "only when the operator decelerated
    the boom". That condition is not implemented here: only the band is.
    """

    __slots__ = (
        "_h",
        "_inv_h",
        "_a1",
        "_a2",
        "_gain",
        "_full_scale",
        "_scale",
        "_sat",
        "_band",
        "_hp_force",
        "_hp_velocity",
        "_x_prev",
        "_primed",
        "force_n",
        "velocity_m_s",
        "force_hp_n",
        "velocity_hp_m_s",
        "damping_raw_v",
        "active",
    )

    def __init__(
        self,
        sample_time_s: float,
        *,
        piston_area_m2: float,
        rod_side_area_m2: float,
        cutoff_hz: float = DEFAULT_CUTOFF_HZ,
        gain: float = 1.0,
        f_hpmax_n: float = F_HPMAX_N,
        saturation_v: float = 5.0,
        active_band_v: float = 2.0,
        zeta: float = 0.707,
        full_scale_v: float = FULL_SCALE_V,
    ) -> None:
        self._h = check_sample_time(sample_time_s)
        self._inv_h = 1.0 / self._h
        self._a1 = check_positive("piston_area_m2", piston_area_m2, "m^2")
        a2 = check_positive("rod_side_area_m2", rod_side_area_m2, "m^2")
        if a2 > self._a1:
            raise ValidationError(
                f"rod_side_area_m2 must be in (0, piston_area_m2={self._a1}] (annulus area), got {rod_side_area_m2!r}"
            )
        self._a2 = a2
        g = check_finite("gain", gain)
        if g < 0.0:
            raise ValidationError(f"gain must be >= 0 (recommended 1-2, sections 3.3/4.5), got {gain!r}")
        if not GAIN_RECOMMENDED[0] <= g <= GAIN_RECOMMENDED[1]:
            warnings.warn(f"gain={g} is outside the 1-2 used in the test drives (sections 3.3, 4.5)", stacklevel=2)
        self._gain = g
        f_hpmax = check_positive("f_hpmax_n", f_hpmax_n, "N")
        self._full_scale = check_positive("full_scale_v", full_scale_v, "V")
        self._scale = -g * self._full_scale / f_hpmax  # eq. 3.61 [-] times the gain, on the valve's scale [V]
        self._sat = check_positive("saturation_v", saturation_v, "V")
        band = check_finite("active_band_v", active_band_v)
        if band < 0.0:
            raise ValidationError(f"active_band_v must be >= 0 V, got {active_band_v!r}")
        self._band = band
        self._hp_force = HighPass2(self._h, cutoff_hz, zeta)
        self._hp_velocity = HighPass2(self._h, cutoff_hz, zeta)
        self.reset()

    @property
    def gain(self) -> float:
        """Damping gain [-]."""
        return self._gain

    @property
    def full_scale_v(self) -> float:
        """Volts per unit of eq. 3.61's U_damp [V]."""
        return self._full_scale

    @property
    def force_gain_v_per_n(self) -> float:
        """Damping command per newton of high-passed force, ``gain * full_scale_v / F_hpmax`` [V/N]."""
        return -self._scale

    def reset(self) -> None:
        """Forget the history; the next `step` re-initialises from its own sample."""
        self._primed = False
        self._x_prev = 0.0
        self.force_n = 0.0
        self.velocity_m_s = 0.0
        self.force_hp_n = 0.0
        self.velocity_hp_m_s = 0.0
        self.damping_raw_v = 0.0
        self.active = False
        self._hp_force.reset(0.0)
        self._hp_velocity.reset(0.0)

    def step(self, joystick_v: float, stroke_m: float, pressure_a_pa: float, pressure_b_pa: float) -> float:
        """One sample of the damping command.

        Parameters
        ----------
        joystick_v : float
            Operator's command to the lift valve [V].
        stroke_m : float
            Measured lift-cylinder stroke X_n [m].
        pressure_a_pa, pressure_b_pa : float
            Piston-side p1 and rod-side p2 pressure [Pa].

        Returns
        -------
        float
            Damping command [V], to be added to the valve command. It is 0 outside the active band.
            The intermediate signals are left in the attributes ``force_n``, ``velocity_m_s``,
            ``force_hp_n``, ``velocity_hp_m_s``, ``damping_raw_v`` (before the band switch) and
            ``active``.
        """
        if not (_isfinite(joystick_v) and _isfinite(stroke_m) and _isfinite(pressure_a_pa) and _isfinite(pressure_b_pa)):
            for name, val in (
                ("joystick_v", joystick_v),
                ("stroke_m", stroke_m),
                ("pressure_a_pa", pressure_a_pa),
                ("pressure_b_pa", pressure_b_pa),
            ):
                if not _isfinite(val):
                    raise bad_input(name, val)
        x = float(stroke_m)
        force = self._a1 * pressure_a_pa - self._a2 * pressure_b_pa  # eq. 3.58
        if not self._primed:
            self._x_prev = x
            self._hp_force.reset(force)
            self._hp_velocity.reset(0.0)
            self._primed = True
        velocity = (x - self._x_prev) * self._inv_h  # eq. 3.59
        self._x_prev = x
        f_h = self._hp_force.step(force)
        v_h = self._hp_velocity.step(velocity)
        u = self._scale * (v_h + f_h)  # eq. 3.61 (K_v = K_f = 1: m/s added to N as numbers) x gain x full scale
        sat = self._sat
        if u > sat:
            u = sat
        elif u < -sat:
            u = -sat
        self.force_n = float(force)
        self.velocity_m_s = velocity
        self.force_hp_n = f_h
        self.velocity_hp_m_s = v_h
        self.damping_raw_v = u
        active = -self._band <= joystick_v <= self._band  # Figure 3.13 "Damp ON/OFF"
        self.active = active
        return u if active else 0.0
