"""Payload estimate that holds while the crane moves (issue 25): rigid-body regression, instrumental-variable
recursive least squares with forgetting, load-change restarts.

Why not the thesis's estimator (:class:`freqmap.runtime.payload.PayloadEstimator`, eq. 3.54 -> Figure 4.9 ->
eq. 4.1-4.2) in motion: it divides the Newton-Euler moment by the tip's lever at every sample (the dynamic lever
crosses zero when the tip accelerates downwards near g, or the tip passes over J1), its acceleration lags the
force (the stroke differentiator delays, the pressure does not), and its hold latches whatever value it had at
the onset of a vibration. Here:

1. **Consistent filtering.** Strokes X, Y, s_E *and* the hydraulic force A1 p1 - A2 p2 (eq. 3.58) go through the
   same critically damped state-variable filter H(s) = w^2 / (s + w)^2 (:class:`StrokeDifferentiator`, 3 Hz), so
   velocity, acceleration and force carry the same delay.
2. **Rigid-body regression** (eq. 3.44-3.54 in planar form, :meth:`ScalarGeometry.moment_terms_about_j1`: each
   body's mass, centre of mass and inertia from the variant, the jib angle through the four-bar) with the
   lift cylinder's friction (Coulomb + viscous, :func:`friction_force_n`, the variant's ``[friction]``)::

       y_k = (F_hyd - F_mu(v)) a(X) - M_booms(q, qd, qdd)  =  m phi_k + e_k      [N m]

   phi_k is the tip's dynamic lever (r_tip - J1) x (a_tip - g) [m^2/s^2]. The jib cylinder's force and
   friction are internal to the bodies beyond J1 and drop out of the moment.
3. **Instrumental-variable least squares with exponential forgetting** (time constant ``forget_s``)::

       m = sum(lambda^i z y) / sum(lambda^i z phi),    z_k = the static lever g (x_tip - x_J1)

   Noise model (stated): e_k is the pressure transducers' noise through the arm (white, 1 sigma
   ``pressure_noise_pa`` per chamber) plus the structure's vibration, which the rigid-body model does not explain
   (booms bending at f1); e_k has zero mean and is correlated over n_c = 1 / (2 f_low h) samples (half a period of
   the lowest mode ``lowest_mode_hz``), and it is *not* independent of phi (the tip's vibration is in both).
   Plain least squares (weights phi) therefore biases the mass (measured: +8 % FS in a lift sweep at 800 kg);
   the instrument z moves only with the pose, so the estimate stays consistent. Its variance is
   s^2 n_c sum(z^2) / sum(z phi)^2, s^2 the fit's own mean square residual (at least the sensor floor): ``std_kg``.
   A sample whose static lever is below ``min_lever_m`` g (the tip that close horizontally to J1, where the
   moment carries no information about m) is **skipped**: the estimate holds, nothing is divided by it.
4. **Load changes** (grab / release): a 1 s window (``window_s``) is kept in two halves. The residual scale of
   the test is the quieter half's (a change inflates at most one of them; peak held, decaying over
   ``noise_hold_s``); the newer half's IV mass is compared with the estimate, and when it stays more than
   max(``detect_sigma`` x its std, ``min_change_kg``) away for ``detect_persist_s``, a load change is declared
   (``load_change`` for that sample): the fit restarts from the newer half's mass, and ``change_settle_s`` later
   once more without the samples since the detection (the change may still have been under way).
   ``settled`` is True while ``std_kg <= settle_std_kg`` (default 3 % of full scale); the Controller evaluates
   the map on the safe side of estimate +/- 2 std until then.

Per sample: plain float arithmetic on ``__slots__`` state and preallocated ring buffers (lists of floats);
no container is allocated (``tests/runtime/test_payload_motion.py`` checks with tracemalloc). Measured 35 us per
sample against the thesis estimator's 28 us (same loop, this host; two evaluations of the moment balance, four
filters).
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
    """Sliding sums over the last n samples (``full``) and over the newest n/2 (``new``) of z y, z phi, z^2, y^2,
    y phi and phi^2 (z: the instrument, see :class:`MotionPayloadEstimator`). One preallocated ring buffer per
    product; the sums are re-summed exactly every n samples so that they cannot drift."""

    __slots__ = ("_n", "_half", "_buf", "_pos", "_count", "full", "new", "old")

    def __init__(self, n: int) -> None:
        self._n = n + (n % 2)
        self._half = self._n // 2
        self._buf = [[0.0] * self._n for _ in range(6)]
        self.full = [0.0] * 6
        self.new = [0.0] * 6
        self.old = [0.0] * 6
        self.reset()

    @property
    def n_half(self) -> int:
        return self._half

    def reset(self) -> None:
        for b in self._buf:
            for i in range(self._n):
                b[i] = 0.0
        for j in range(6):
            self.full[j] = self.new[j] = self.old[j] = 0.0
        self._pos = 0
        self._count = 0

    def push(self, z: float, y: float, phi: float) -> None:
        pos, n = self._pos, self._n
        mid = pos - self._half
        if mid < 0:
            mid += n
        full, new, old, buf = self.full, self.new, self.old, self._buf
        for j in range(6):
            v = (z * y if j == 0 else z * phi if j == 1 else z * z if j == 2 else y * y if j == 3
                 else y * phi if j == 4 else phi * phi)
            b = buf[j]
            full[j] += v - b[pos]
            new[j] += v - b[mid]
            b[pos] = v
        pos += 1
        if pos == n:
            pos = 0
            for j in range(6):  # re-sum (the running sums' round-off starts again): the newer half is buf[n/2:]
                b = buf[j]
                a = c = 0.0
                for k in range(self._half):
                    a += b[k]
                for k in range(self._half, n):
                    c += b[k]
                full[j] = a + c
                new[j] = c
        for j in range(6):
            old[j] = full[j] - new[j]
        self._pos = pos
        if self._count < n:
            self._count += 1

    @property
    def ready(self) -> bool:
        return self._count == self._n

    def mass_and_scatter(self, sums: list) -> tuple[float, float]:
        """Instrumental-variable mass sum(z y) / sum(z phi) [kg] of ``sums`` (``full``, ``new`` or ``old``) and
        the mean square of its residuals, sum((y - phi m)^2) / count [(N m)^2]."""
        m = sums[0] / sums[1]
        v = (sums[3] - 2.0 * m * sums[4] + m * m * sums[5]) / (self._n if sums is self.full else self._half)
        return m, (v if v > 0.0 else 0.0)

    @staticmethod
    def mass_variance(sums: list, s2: float, corr: float) -> float:
        """Variance of the mass of ``sums`` [kg^2] for residuals of mean square ``s2`` [(N m)^2] correlated over
        ``corr`` samples: s2 corr sum(z^2) / sum(z phi)^2."""
        return s2 * corr * sums[2] / (sums[1] * sums[1])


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
    forget_s : float, default 6.0
        Time constant of the least squares' exponential forgetting [s]: a change too small for the load-change
        test is followed within a few of these.
    lowest_mode_hz : float, default 1.0
        Lowest structural frequency expected [Hz] (the maps' 1-4.7 Hz): sets the correlation length n_c.
    window_s : float, default 1.0
        Length of the short window [s] (load-change test, restart value, innovation scatter).
    noise_hold_s : float, default 1.0
        The window scatter's peak is held and decays with this time constant [s].
    min_lever_m : float, default 0.3
        A sample is skipped when the tip's lever is below this horizontal distance [m] times g.
    detect_sigma, min_change_kg, detect_persist_s : float
        Load-change test (module docstring): 2.5, 4 % of full scale, 0.05 s.
    change_settle_s : float, default 0.2
        The samples this long after a detected load change are dropped from the restarted fit [s] (the grab or
        release may still be under way).
    settle_std_kg : float, optional
        ``settled`` when ``std_kg`` is at most this [kg]; default 3 % of full scale.
    friction : LiftFriction, optional
        Overrides the variant's.
    initial_kg, initial_std_kg : float, optional
        Start value [kg] (default the gripper and rotator) and its std [kg] (default the full scale: unsettled).
    """

    __slots__ = ("geom", "_a1", "_a2", "_h", "_fric", "_dx", "_dy", "_ds", "_df", "_q", "_nc", "_s2_floor",
                 "_phi_min", "_decay", "_win", "_win_n", "_shrink", "_z", "_dmin", "_persist_n", "_n_settle", "_restart_at", "_persist", "_settle", "_p0",
                 "_s2", "_holdoff", "_lam", "_szy", "_szp", "_szz", "_syy", "_syp", "_spp", "_sn", "_prior_kg", "_prior_w", "_prior_info", "mass_kg", "std_kg", "settled", "load_change", "skipped", "force_n", "window_kg",
                 "lever_m2_s2", "n_changes", "stroke_rate_m_s", "arm_m")

    def __init__(self, crane, sample_time_s: float, *, derivative_cutoff_hz: float = 3.0,
                 pressure_noise_pa: float = DEFAULT_PRESSURE_NOISE_PA, forget_s: float = 6.0,
                 lowest_mode_hz: float = 1.0, window_s: float = 1.0, noise_hold_s: float = 1.0, min_lever_m: float = 0.3,
                 detect_sigma: float = 2.5, min_change_kg: float | None = None, detect_persist_s: float = 0.05,
                 change_settle_s: float = 0.2,
                 settle_std_kg: float | None = None, friction: LiftFriction | None = None,
                 initial_kg: float | None = None, initial_std_kg: float | None = None) -> None:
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
        full = max(float(hi) - float(lo), 1.0)
        self._lam = math.exp(-h / check_positive("forget_s", forget_s, "s"))
        self._nc = max(1.0, 1.0 / (2.0 * check_positive("lowest_mode_hz", lowest_mode_hz, "Hz") * h))
        # pressure noise -> force (two independent transducers) -> moment at the smallest lift-cylinder arm
        sig_f = check_positive("pressure_noise_pa", pressure_noise_pa, "Pa") * math.hypot(self._a1, self._a2)
        self._s2_floor = (sig_f * _arm_min_m(self.geom, cyl.stroke_range_m)) ** 2
        self._phi_min = check_positive("min_lever_m", min_lever_m, "m") * G_M_S2
        self._decay = math.exp(-h / check_positive("noise_hold_s", noise_hold_s, "s"))
        self._win_n = max(2, round(check_positive("window_s", window_s, "s") / h))
        self._win = _WindowSums(self._win_n)
        # a window's residuals are correlated over n_c samples: its mass has variance s^2 min(N, n_c) / sum(phi^2)
        self._shrink = min(float(self._win.n_half), self._nc)
        self._z = check_positive("detect_sigma", detect_sigma)
        self._dmin = 0.04 * full if min_change_kg is None else check_positive("min_change_kg", min_change_kg, "kg")
        self._persist_n = max(1, round(check_positive("detect_persist_s", detect_persist_s, "s") / h))
        # after a detection the holdoff counts down from n_settle + n_half; the restart comes at n_half
        self._n_settle = max(1, round(check_positive("change_settle_s", change_settle_s, "s") / h))
        self._restart_at = self._win.n_half
        self._settle = 0.03 * full if settle_std_kg is None else check_positive("settle_std_kg", settle_std_kg, "kg")
        self._p0 = full * full
        m0 = float(crane.tip.gripper_rotator_mass_kg) if initial_kg is None else check_finite("initial_kg", initial_kg)
        std0 = full if initial_std_kg is None else check_positive("initial_std_kg", initial_std_kg, "kg")
        self.reset(m0, std0)

    def reset(self, mass_kg: float, std_kg: float) -> None:
        """Restart from ``mass_kg`` [kg] with standard deviation ``std_kg`` [kg] (the filters keep their state)."""
        self.mass_kg = check_finite("mass_kg", mass_kg)
        std = check_positive("std_kg", std_kg, "kg")
        self._s2 = self._s2_floor
        self._holdoff = 0
        self._szy = self._szp = self._szz = self._syy = self._syp = self._spp = self._sn = 0.0
        # the start value as a prior worth the information that gives it std_kg at the sensor floor
        self._prior_kg = self.mass_kg
        self._prior_info = self._prior_w = self._s2_floor * self._nc / (std * std)
        self._persist = 0
        self._win.reset()
        self.load_change = self.skipped = False
        self.force_n = self.window_kg = math.nan
        self.lever_m2_s2 = self.stroke_rate_m_s = self.arm_m = 0.0
        self.n_changes = 0
        self._finish()

    @property
    def settle_std_kg(self) -> float:
        """The ``settled`` threshold on ``std_kg`` [kg]."""
        return self._settle

    @property
    def residual_std_n_m(self) -> float:
        """Rms residual of the moment balance over the short window [N m] (sensor noise and the vibration the
        rigid-body model does not explain; peak held), at least the pressure sensors' floor."""
        return math.sqrt(self._s2)

    def regressor(self, x: float, y: float, s_e: float, p_a: float, p_b: float) -> tuple[float, float, float]:
        """One sample through the filters and the rigid-body model: ``(y_k [N m], phi_k [m^2/s^2], z_k
        [m^2/s^2])``, z_k the static lever (the instrument); the filtered lift stroke rate [m/s] and the lift
        cylinder's moment arm [m] are left in ``stroke_rate_m_s`` and ``arm_m``."""
        xf, xd, xdd = self._dx.step(x)
        yf, yd, ydd = self._dy.step(y)
        sf, sd, sdd = self._ds.step(s_e)
        f = self._df.step(self._a1 * p_a - self._a2 * p_b)[0]  # eq. 3.58 through the same filter
        self.force_n = f
        booms, lever = self.geom.moment_terms_about_j1(xf, yf, sf, xd, yd, sd, xdd, ydd, sdd)  # eq. 3.44-3.54
        z = self.geom.moment_terms_about_j1(xf, yf, sf)[1]  # g times the tip's horizontal distance from J1
        arm = self.geom.lift_moment_arm_m(xf)
        self.stroke_rate_m_s, self.arm_m = xd, arm
        return (f - self._fric.force_n(xd)) * arm - booms, lever, z

    def step(self, lift_stroke_m: float, jib_stroke_m: float, extension_m: float, lift_pressure_a_pa: float,
             lift_pressure_b_pa: float) -> float:
        """Feed one sample; return the total tip mass estimate [kg] (also ``mass_kg``; ``std_kg``, ``settled``,
        ``load_change`` (this sample), ``skipped`` (lever too small) are updated)."""
        if not (_isfinite(lift_stroke_m) and _isfinite(jib_stroke_m) and _isfinite(extension_m)
                and _isfinite(lift_pressure_a_pa) and _isfinite(lift_pressure_b_pa)):
            raise bad_input(*_first_bad(lift_stroke_m, jib_stroke_m, extension_m, lift_pressure_a_pa,
                                        lift_pressure_b_pa))
        yk, phi, z = self.regressor(lift_stroke_m, jib_stroke_m, extension_m, lift_pressure_a_pa, lift_pressure_b_pa)
        self.lever_m2_s2 = phi
        self.load_change = False
        lam = self._lam
        if not (_isfinite(yk) and _isfinite(phi)) or abs(z) < self._phi_min:
            self.skipped = True  # ill-conditioned (or the kinematics did not close): keep the estimate
            self._persist = 0
            self._szp *= lam  # its information still fades (the std grows)
            self._szz *= lam * lam
            self._finish()
            return self.mass_kg
        self.skipped = False
        w = self._win
        w.push(z, yk, phi)
        if w.ready:
            m_new, s_new = w.mass_and_scatter(w.new)
            s_old = w.mass_and_scatter(w.old)[1]
            # residual scale: the smaller of the two halves' (a load change inflates at most one of them); its
            # peak is held and decays over noise_hold_s, as a half shorter than a vibration period swings with
            # the phase; half a window after a load change the newer half (all after it) replaces the hold
            scatter = s_new if s_new < s_old else s_old
            s2 = self._s2 * self._decay
            restart = self._holdoff == self._restart_at
            if scatter > s2:
                s2 = scatter
            self._s2 = s2 if s2 > self._s2_floor else self._s2_floor
            if restart:
                # change_settle_s after a detected load change: the least squares restart without the samples
                # since the detection (the change may still have been under way), from the estimate so far as
                # a prior worth one sample's information
                self._szy = self._szp = self._szz = self._syy = self._syp = self._spp = self._sn = 0.0
                self._prior_kg = self.mass_kg
                self._prior_info = self._prior_w = abs(z * phi)
            self.window_kg = m_new
            if self._holdoff > 0:
                self._holdoff -= 1
            elif self._detect(m_new):
                self._finish()
                return self.mass_kg
        # recursive instrumental-variable least squares with exponential forgetting (time constant forget_s):
        # m = sum(z y) / sum(z phi). The instrument z (the static lever) does not move with the vibration the
        # rigid-body model leaves in y, while phi does (the tip's acceleration): weighting by phi itself, as
        # plain least squares does, correlates the weights with that error and biases the mass (measured: +8 %
        # FS in a lift sweep at 800 kg)
        self._szy = lam * self._szy + z * yk
        self._szp = lam * self._szp + z * phi
        self._szz = lam * lam * self._szz + z * z
        self._syy = lam * self._syy + yk * yk
        self._syp = lam * self._syp + yk * phi
        self._spp = lam * self._spp + phi * phi
        self._sn = lam * self._sn + 1.0
        self.mass_kg = (self._szy + self._prior_w * self._prior_kg) / (self._szp + self._prior_w)
        self._prior_w *= lam
        self._finish()
        return self.mass_kg

    def _detect(self, mw: float) -> bool:
        """The load-change test of the newer half window's mass against the estimate; on a change restart the
        least squares (the half window's mass as a prior as uncertain as the jump) and return True."""
        v_w = self._win.mass_variance(self._win.new, self._s2, self._shrink)
        d = mw - self.mass_kg
        # the short window's held scale, not the fit's own residuals: a change under way inflates those
        thr = self._z * math.sqrt(v_w + self._variance(self._s2))
        if thr < self._dmin:
            thr = self._dmin
        if d > thr or d < -thr:
            sign = 1 if d > 0.0 else -1
            self._persist = self._persist + sign if self._persist * sign > 0 else sign
        else:
            self._persist = 0
        if abs(self._persist) < self._persist_n:
            return False
        self.mass_kg = mw
        self._szy = self._szp = self._szz = self._syy = self._syp = self._spp = self._sn = 0.0
        # the half window still holds samples from before the change: its mass is a prior worth a std of the jump
        self._prior_kg = mw
        self._prior_info = self._prior_w = self._s2 * self._nc / (d * d + v_w)
        self._persist = 0
        # no new test until half a window after the restart of step() (change_settle_s from now)
        self._holdoff = self._n_settle + self._win.n_half
        self.load_change = True
        self.n_changes += 1
        return True

    def _variance(self, s2: float) -> float:
        """Variance of the estimate [kg^2] for residuals of mean square ``s2`` [(N m)^2]: s^2 n_c sum(z^2) /
        sum(z phi)^2 (forgetting-weighted sums), and the start value's share."""
        d = self._szp + self._prior_w
        if d <= 0.0:
            return self._p0
        return s2 * self._nc * (self._szz + self._prior_w * self._prior_w / self._prior_info) / (d * d)

    def _fit_s2(self) -> float:
        """Mean square residual of the fit's own samples [(N m)^2] (forgetting-weighted, since the last restart),
        at least the sensor floor; the short window's held scale until the fit has half a window of samples."""
        if self._sn < self._win.n_half:
            return self._s2
        m = self.mass_kg
        v = (self._syy - 2.0 * m * self._syp + m * m * self._spp) / self._sn
        return v if v > self._s2_floor else self._s2_floor

    def _finish(self) -> None:
        v = self._variance(self._fit_s2())
        self.std_kg = math.sqrt(v if v < self._p0 else self._p0)
        self.settled = self.std_kg <= self._settle


def _arm_min_m(geom: ScalarGeometry, stroke_range_m: tuple) -> float:
    """Smallest lift-cylinder moment arm over the stroke range [m] (the sensor floor's worst case)."""
    lo, hi = stroke_range_m
    return min(abs(geom.lift_moment_arm_m(lo + (hi - lo) * i / 8.0)) for i in range(9))


def _first_bad(*values: float) -> tuple[str, float]:
    names = ("lift_stroke_m", "jib_stroke_m", "extension_m", "lift_pressure_a_pa", "lift_pressure_b_pa")
    for n, v in zip(names, values, strict=True):
        if not _isfinite(v):
            return n, v
    return names[0], values[0]  # pragma: no cover
