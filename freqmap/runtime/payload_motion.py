"""Payload estimate that holds while the crane moves (issue 25): rigid-body regression + Kalman filter.

Why not the thesis's estimator (:class:`freqmap.runtime.payload.PayloadEstimator`, eq. 3.54 -> Figure 4.9 ->
eq. 4.1-4.2) in motion: it divides the Newton-Euler moment by the tip's lever at every sample (the lever
crosses zero when the tip passes over J1), its acceleration lags the force (the stroke differentiator delays,
the pressure does not), and its hold latches whatever value it had at the onset of a vibration. Here:

1. **Consistent filtering.** Strokes X, Y, s_E *and* the hydraulic force A1 p1 - A2 p2 go through the same
   critically damped state-variable filter H(s) = w^2 / (s + w)^2 (:class:`StrokeDifferentiator`), so velocity,
   acceleration and force carry the same delay.
2. **Rigid-body regression** (eq. 3.44-3.54 in planar form, :meth:`ScalarGeometry.moment_terms_about_j1`: each
   body's mass, centre of mass and inertia from the variant, the jib angle through the four-bar) with the
   lift cylinder's friction (Coulomb + viscous, :func:`friction_force_n`)::

       y_k = (F_hyd - F_mu(v)) a(X) - M_booms(q, qd, qdd)  =  m phi_k + v_k,   phi_k = tip lever [m^2/s^2]

   The jib cylinder's force and friction are internal to the bodies beyond J1 and drop out of the moment.
3. **Kalman filter** for the total tip mass m (state: m, a random walk with intensity
   ``drift_kg_per_sqrt_s``^2). Noise model of v_k, stated: zero mean, variance
   ``r_k = n_c max(s_k^2, sigma_sensor^2) phi_k^2`` [kg^2 phi^2], where s_k^2 is the running mean (time
   constant ``noise_time_s``) of the squared innovation in kg (it rises while the booms vibrate, which the
   rigid-body model does not explain), ``sigma_sensor`` the pressure transducer's noise propagated to kg, and
   n_c = 1 / (2 f_low h) the number of samples over which the residual is correlated (half a period of the
   lowest mode ``lowest_mode_hz``: one independent residual per half period). With that r the filter's
   variance P is a usable standard deviation of the estimate (``std_kg``), not the optimistic one white
   noise would give. A sample whose lever is below ``min_lever_m`` g (the tip within that horizontal
   distance of J1, where the moment carries no information about m) is **skipped**: the filter only
   predicts, nothing is divided by it.
4. **Load changes** (grab / release): the short-window least-squares mass over ``detect_window_s`` is
   compared with the filter's estimate; when it stays more than max(``detect_sigma`` s_k,
   ``min_change_kg``) away for ``detect_persist_s``, a load change is declared: P is reset to
   ``(full scale)^2`` and the filter restarts from the short-window mass (a growing-window least-squares fit of
   the data after the change). ``settled`` is True once ``std_kg <= settle_std_kg``.

Per sample: plain float arithmetic on ``__slots__`` state and preallocated ring buffers (lists of floats);
no container is allocated (``tests/runtime/test_payload_motion.py`` checks with tracemalloc).
"""

from __future__ import annotations

import math

from freqmap._checks import bad_input, check_finite, check_positive, check_sample_time
from freqmap.errors import ValidationError
from freqmap.runtime.payload import StrokeDifferentiator
from freqmap.runtime.scalar_kinematics import G_M_S2, ScalarGeometry

__all__ = [
    "ESTIMATORS",
    "DEFAULT_PRESSURE_NOISE_PA",
    "DEFAULT_STROKE_RESOLUTION_M",
    "LiftFriction",
    "MotionPayloadEstimator",
    "friction_force_n",
    "lift_friction_of",
]

#: Estimator names of :class:`freqmap.runtime.Controller` (``estimator=``): the new default and the thesis's.
ESTIMATORS = ("motion", "thesis")
#: Pressure transducer noise [Pa] (1 sigma): 0.25 % of a 40 MPa range, the accuracy class of the mobile
#: hydraulics transducers on forwarder cranes (issue 25).
DEFAULT_PRESSURE_NOISE_PA = 0.0025 * 40e6
#: Stroke transducer resolution [m] (quantisation step, issue 25).
DEFAULT_STROKE_RESOLUTION_M = 1e-4
_isfinite = math.isfinite
_tanh = math.tanh


class LiftFriction:
    """Lift-cylinder friction F_mu(v) = c v + F_C tanh(v / v_s) [N] (Coulomb smoothed over v_s, + viscous).

    Parameters
    ----------
    viscous_n_s_m : float
        Viscous coefficient c [N s/m], >= 0.
    coulomb_n : float
        Coulomb (seal) friction F_C [N], >= 0.
    velocity_scale_m_s : float
        Velocity v_s [m/s] over which the Coulomb term changes sign, > 0 (a hard sign would switch on stroke
        noise at standstill).
    """

    __slots__ = ("viscous_n_s_m", "coulomb_n", "velocity_scale_m_s")

    def __init__(self, viscous_n_s_m: float, coulomb_n: float = 0.0, velocity_scale_m_s: float = 0.002) -> None:
        self.viscous_n_s_m = check_finite("viscous_n_s_m", viscous_n_s_m)
        self.coulomb_n = check_finite("coulomb_n", coulomb_n)
        if self.viscous_n_s_m < 0.0 or self.coulomb_n < 0.0:
            raise ValidationError(f"friction: viscous_n_s_m = {viscous_n_s_m!r} and coulomb_n = {coulomb_n!r} "
                                  "must be >= 0 (friction opposes the motion)")
        self.velocity_scale_m_s = check_positive("velocity_scale_m_s", velocity_scale_m_s, "m/s")

    def force_n(self, velocity_m_s: float) -> float:
        """Friction force [N] at the stroke rate ``velocity_m_s`` [m/s] (positive extending)."""
        return friction_force_n(velocity_m_s, self.viscous_n_s_m, self.coulomb_n, self.velocity_scale_m_s)


def friction_force_n(velocity_m_s: float, viscous_n_s_m: float, coulomb_n: float, velocity_scale_m_s: float) -> float:
    """F_mu = c v + F_C tanh(v / v_s) [N]: the force of the oil that does not reach the boom (scalar maths).

    Replaces the thesis's efficiency model eq. 3.55-3.57, which scales the friction with the load force; the
    time-domain model (:class:`freqmap.model.DynamicCrane`) and a seal have a viscous and a Coulomb part.
    """
    return viscous_n_s_m * velocity_m_s + coulomb_n * _tanh(velocity_m_s / velocity_scale_m_s)


def lift_friction_of(crane) -> LiftFriction:
    """The lift cylinder's friction of a variant: its ``[friction]`` section, else the time-domain model's
    viscous ``damping.cylinder_damping_n_s_m`` and no Coulomb friction (what :class:`DynamicCrane` simulates)."""
    fr = getattr(crane, "friction", None)
    if fr is not None:
        return LiftFriction(fr.lift_viscous_n_s_m, fr.lift_coulomb_n, fr.lift_velocity_scale_m_s)
    return LiftFriction(float(crane.damping.cylinder_damping_n_s_m), 0.0)


class _WindowSums:
    """Sliding sums of phi y and phi^2 over the last n samples (ring buffers; re-summed every n samples so the
    running sums cannot drift)."""

    __slots__ = ("_n", "_py", "_pp", "_pos", "_count", "spy", "spp")

    def __init__(self, n: int) -> None:
        self._n = n
        self._py = [0.0] * n
        self._pp = [0.0] * n
        self.reset()

    def reset(self) -> None:
        for i in range(self._n):
            self._py[i] = 0.0
            self._pp[i] = 0.0
        self._pos = 0
        self._count = 0
        self.spy = self.spp = 0.0

    def push(self, py: float, pp: float) -> None:
        pos = self._pos
        self.spy += py - self._py[pos]
        self.spp += pp - self._pp[pos]
        self._py[pos] = py
        self._pp[pos] = pp
        pos += 1
        if pos == self._n:
            pos = 0
            self.spy = math.fsum(self._py)
            self.spp = math.fsum(self._pp)
        self._pos = pos
        if self._count < self._n:
            self._count += 1

    @property
    def full(self) -> bool:
        return self._count == self._n


class MotionPayloadEstimator:
    """Per-sample total tip mass [kg] from the lift-cylinder pressures and the strokes, in motion (module docstring).

    Parameters
    ----------
    crane : freqmap.variants.schema.CraneVariant
        Geometry, each body's mass, CM and inertia, the lift cylinder's areas, the tip-mass range (full scale)
        and the friction (``[friction]``, else :func:`lift_friction_of`).
    sample_time_s : float
        Sample time h [s].
    derivative_cutoff_hz : float, default 3.0
        Cut-off of the state-variable filter on strokes and force [Hz] (2 pi f h <= 0.5). The acceleration's
        noise grows with its square: 0.1 mm stroke steps give ~0.01 m/s^2 at 3 Hz.
    pressure_noise_pa : float, default 1e5
        Pressure transducer noise, 1 sigma [Pa] (`DEFAULT_PRESSURE_NOISE_PA`).
    drift_kg_per_sqrt_s : float, default 8.0
        Random-walk intensity of the mass [kg/sqrt(s)]: how fast it may change without a detected load change.
    lowest_mode_hz : float, default 1.0
        Lowest structural frequency expected [Hz] (the maps' 1-4.7 Hz): sets the correlation length n_c.
    noise_time_s : float, default 0.5
        Time constant of the running innovation variance [s].
    min_lever_m : float, default 0.3
        A sample is skipped when the tip's lever is below this horizontal distance [m] times g.
    detect_window_s, detect_sigma, min_change_kg, detect_persist_s : float
        Load-change test (module docstring): 0.3 s, 2.5, 4 % of full scale, 0.1 s.
    settle_std_kg : float, optional
        ``settled`` when ``std_kg`` is at most this [kg]; default 3 % of full scale.
    friction : LiftFriction, optional
        Overrides the variant's.
    initial_kg, initial_std_kg : float, optional
        Start value [kg] (default the gripper and rotator) and its std [kg] (default the full scale: unsettled).
    """

    __slots__ = ("geom", "_a1", "_a2", "_h", "_fric", "_dx", "_dy", "_ds", "_df", "_q", "_nc", "_alpha", "_s2_floor",
                 "_phi_min", "_win", "_win_n", "_z", "_dmin", "_persist_n", "_persist", "_settle", "_p0", "_lo", "_hi",
                 "_p", "_s2", "_e_mean", "mass_kg", "std_kg", "settled", "load_change", "skipped", "force_n", "window_kg",
                 "lever_m2_s2", "n_changes")

    def __init__(self, crane, sample_time_s: float, *, derivative_cutoff_hz: float = 3.0,
                 pressure_noise_pa: float = DEFAULT_PRESSURE_NOISE_PA, drift_kg_per_sqrt_s: float = 8.0,
                 lowest_mode_hz: float = 1.0, noise_time_s: float = 0.5, min_lever_m: float = 0.3,
                 detect_window_s: float = 0.3, detect_sigma: float = 2.5, min_change_kg: float | None = None,
                 detect_persist_s: float = 0.1, settle_std_kg: float | None = None,
                 friction: LiftFriction | None = None, initial_kg: float | None = None,
                 initial_std_kg: float | None = None) -> None:
        h = check_sample_time(sample_time_s)
        self._h = h
        self.geom = ScalarGeometry.from_crane(crane)
        cyl = crane.lift_cylinder
        self._a1, self._a2 = cyl.piston_area_m2, cyl.rod_side_area_m2
        self._fric = friction if friction is not None else lift_friction_of(crane)
        self._dx = StrokeDifferentiator(h, derivative_cutoff_hz)
        self._dy = StrokeDifferentiator(h, derivative_cutoff_hz)
        self._ds = StrokeDifferentiator(h, derivative_cutoff_hz)
        self._df = StrokeDifferentiator(h, derivative_cutoff_hz)
        lo, hi = crane.tip.tip_mass_range_kg
        self._lo, self._hi = float(lo), float(hi)
        full = max(self._hi - self._lo, 1.0)
        self._q = check_positive("drift_kg_per_sqrt_s", drift_kg_per_sqrt_s, "kg/sqrt(s)") ** 2 * h
        self._nc = max(1.0, 1.0 / (2.0 * check_positive("lowest_mode_hz", lowest_mode_hz, "Hz") * h))
        self._alpha = 1.0 - math.exp(-h / check_positive("noise_time_s", noise_time_s, "s"))
        # pressure noise -> force (two independent transducers) -> kg at a typical lever (arm 0.3 m, tip 5 m)
        sig_f = check_positive("pressure_noise_pa", pressure_noise_pa, "Pa") * math.hypot(self._a1, self._a2)
        self._s2_floor = (sig_f * 0.3 / (G_M_S2 * 5.0)) ** 2
        self._phi_min = check_positive("min_lever_m", min_lever_m, "m") * G_M_S2
        self._win_n = max(2, round(check_positive("detect_window_s", detect_window_s, "s") / h))
        self._win = _WindowSums(self._win_n)
        self._z = check_positive("detect_sigma", detect_sigma)
        self._dmin = 0.04 * full if min_change_kg is None else check_positive("min_change_kg", min_change_kg, "kg")
        self._persist_n = max(1, round(check_positive("detect_persist_s", detect_persist_s, "s") / h))
        self._settle = 0.03 * full if settle_std_kg is None else check_positive("settle_std_kg", settle_std_kg, "kg")
        self._p0 = full * full
        m0 = float(crane.tip.gripper_rotator_mass_kg) if initial_kg is None else check_finite("initial_kg", initial_kg)
        std0 = full if initial_std_kg is None else check_positive("initial_std_kg", initial_std_kg, "kg")
        self.reset(m0, std0)

    def reset(self, mass_kg: float, std_kg: float) -> None:
        """Restart from ``mass_kg`` [kg] with standard deviation ``std_kg`` [kg] (filters keep their state)."""
        self.mass_kg = check_finite("mass_kg", mass_kg)
        self._p = check_positive("std_kg", std_kg, "kg") ** 2
        self.std_kg = math.sqrt(self._p)
        self._s2 = self._s2_floor
        self._e_mean = 0.0
        self._persist = 0
        self._win.reset()
        self.settled = self.std_kg <= self._settle
        self.load_change = self.skipped = False
        self.force_n = self.window_kg = math.nan
        self.lever_m2_s2 = 0.0
        self.n_changes = 0

    @property
    def settle_std_kg(self) -> float:
        """The ``settled`` threshold on ``std_kg`` [kg]."""
        return self._settle

    def regressor(self, x: float, y: float, s_e: float, p_a: float, p_b: float) -> tuple[float, float]:
        """One sample through the filters and the rigid-body model: ``(y_k [N m], phi_k [m^2/s^2])``."""
        xf, xd, xdd = self._dx.step(x)
        yf, yd, ydd = self._dy.step(y)
        sf, sd, sdd = self._ds.step(s_e)
        f = self._df.step(self._a1 * p_a - self._a2 * p_b)[0]  # eq. 3.58 through the same filter
        self.force_n = f
        booms, lever = self.geom.moment_terms_about_j1(xf, yf, sf, xd, yd, sd, xdd, ydd, sdd)  # eq. 3.44-3.54
        return (f - self._fric.force_n(xd)) * self.geom.lift_moment_arm_m(xf) - booms, lever

    def step(self, lift_stroke_m: float, jib_stroke_m: float, extension_m: float, lift_pressure_a_pa: float,
             lift_pressure_b_pa: float) -> float:
        """Feed one sample; return the total tip mass estimate [kg] (also ``mass_kg``; ``std_kg``, ``settled``,
        ``load_change`` (this sample), ``skipped`` (lever too small) are updated)."""
        for name, v in (("lift_stroke_m", lift_stroke_m), ("jib_stroke_m", jib_stroke_m),
                        ("extension_m", extension_m), ("lift_pressure_a_pa", lift_pressure_a_pa),
                        ("lift_pressure_b_pa", lift_pressure_b_pa)):
            if not _isfinite(v):
                raise bad_input(name, v)
        yk, phi = self.regressor(lift_stroke_m, jib_stroke_m, extension_m, lift_pressure_a_pa, lift_pressure_b_pa)
        self.lever_m2_s2 = phi
        self._p += self._q  # random walk
        self.load_change = False
        if not (_isfinite(yk) and _isfinite(phi)) or abs(phi) < self._phi_min:
            self.skipped = True  # ill-conditioned (or the kinematics did not close): predict only
            self._persist = 0
            self._finish()
            return self.mass_kg
        self.skipped = False
        m = self.mass_kg
        pp = phi * phi
        self._win.push(phi * yk, pp)
        e_kg = yk / phi - m  # innovation in kg (|phi| >= phi_min here)
        if self._detect(m):
            return self.mass_kg
        # Kalman update, measurement y = phi m + v with var(v) = n_c max(s^2, floor) phi^2
        r = self._nc * (self._s2 if self._s2 > self._s2_floor else self._s2_floor) * pp
        p = self._p
        k = p * phi / (pp * p + r)
        self.mass_kg = m + k * (yk - phi * m)
        self._p = p * (1.0 - k * phi)
        # running innovation variance about the innovation's own running mean: the booms' vibration, which
        # the rigid-body model does not explain, is in it; a load change (a persistent offset) is not
        de = e_kg - self._e_mean
        self._e_mean += self._alpha * de
        self._s2 += self._alpha * (de * de - self._s2)
        self._finish()
        return self.mass_kg

    def _detect(self, m: float) -> bool:
        """The load-change test on the short-window mass; on a change restart from it and return True."""
        w = self._win
        if not w.full:
            return False
        mw = w.spy / w.spp
        self.window_kg = mw
        thr = self._threshold()
        d = mw - m
        if d > thr or d < -thr:
            sign = 1 if d > 0.0 else -1
            self._persist = self._persist + sign if self._persist * sign > 0 else sign
        else:
            self._persist = 0
        if abs(self._persist) < self._persist_n:
            return False
        # load change: restart from the short window's least-squares mass; its variance is s^2 for a window
        # shorter than the correlation length n_c, s^2 n_c / N for a longer one
        n = self._win_n
        self.mass_kg = mw
        s2 = self._s2 if self._s2 > self._s2_floor else self._s2_floor
        self._p = s2 * (1.0 if n <= self._nc else self._nc / n)
        self._persist = 0
        self._e_mean = 0.0
        self.load_change = True
        self.n_changes += 1
        w.reset()
        self._finish()
        return True

    def _threshold(self) -> float:
        """Load-change threshold [kg]: max(detect_sigma s, min_change_kg)."""
        thr = self._z * math.sqrt(self._s2)
        return thr if thr > self._dmin else self._dmin

    def _finish(self) -> None:
        self.std_kg = math.sqrt(self._p)
        self.settled = self.std_kg <= self._settle
