"""Payload estimate that holds while the crane moves (issue 25): rigid-body regression, instrumental-variable
recursive least squares with forgetting, load-change restarts.

Why not the thesis's estimator (:class:`freqmap.runtime.payload.PayloadEstimator`, eq. 3.54 -> Figure 4.9 ->
eq. 4.1-4.2) in motion: it divides the Newton-Euler moment by the tip's lever at every sample (the dynamic lever
crosses zero when the tip accelerates downwards near g, or the tip passes over J1), its acceleration lags the
force (the stroke differentiator delays, the pressure does not), and its hold latches whatever value it had at
the onset of a vibration. Here:

1. **Consistent filtering.** Strokes X, Y, s_E *and* the hydraulic force A1 p1 - A2 p2 (eq. 3.58) go through the
   same critically damped state-variable filter H(s) = w^2 / (s + w)^2 (:class:`StrokeDifferentiator`, 2 Hz), so
   velocity, acceleration and force carry the same delay. The filters start from the first sample as it is
   (its noise unfiltered): their first 2 / (2 pi f_c) (0.16 s) are not fitted.
2. **Rigid-body regression** (eq. 3.44-3.54 in planar form, :meth:`ScalarGeometry.moment_terms_about_j1`: each
   body's mass, centre of mass and inertia from the variant, the jib angle through the four-bar) with the
   lift cylinder's friction (Coulomb + viscous, :func:`friction_force_n`, the variant's ``[friction]``)::

       y_k = (F_hyd - F_mu(v)) a(X) - M_booms(q, qd, qdd)  =  m phi_k + e_k      [N m]

   phi_k is the tip's dynamic lever (r_tip - J1) x (a_tip - g) [m^2/s^2]. The jib cylinder's force and
   friction are internal to the bodies beyond J1 and drop out of the moment.
3. **Instrumental-variable least squares with exponential forgetting** (time constant ``forget_s``)::

       m = sum(lambda^i z y) / sum(lambda^i z phi),    z_k = the static lever g (x_tip - x_J1)

   Noise model (stated): e_k is (a) the pressure transducers' white noise (1 sigma ``pressure_noise_pa`` per
   chamber) through the filter (variance w h / 4 of the input's; the mean of N samples is worth N / n_w(N)
   independent ones, n_w(N) = n_w N / (N + 0.75 n_w), n_w = 4 / (w h): checked by simulation) and through the
   arm, and (b) the rest of the residual: the structure's ringing at f1, which the rigid-body model does not
   explain (booms bending), taken as narrow-band: autocorrelation cos(w1 tau) exp(-0.2 w1 tau), w1 = 2 pi f1
   (``mode_hz``: the Controller sets it from its map every sample; ``lowest_mode_hz`` until then). Its mean
   over the fit's length L has the variance share k(L) = (2 / L^2) int_0^L (L - tau) R(tau) dtau
   (:func:`_ring_factor`: 1 for L -> 0, falling below a period), at least half a period's correlation
   (0.5 / (f1 L)) beyond (the motion's own, slower model errors). The fit absorbs the share k of that power,
   so its residual mean square s^2 underestimates it by (1 - k) (corrected, at most 10x). e_k is *not*
   independent of phi (the tip's vibration is in both): plain least squares (weights phi) biases the mass
   (measured: +8 % FS in a lift sweep at 800 kg); the instrument z moves only with the pose, so the estimate
   stays consistent. ``std_kg`` is the estimate's standard deviation under this model, sum(z^2) / sum(z phi)^2
   times the residuals' summed covariance, plus the restart prior's share.
   A sample whose static lever is below ``min_lever_m`` g (the tip that close horizontally to J1, where the
   moment carries no information about m) is **skipped**: the estimate holds, nothing is divided by it.
4. **Load changes** (grab / release). Test: the innovation (y_k - m phi_k) / z_k [kg] through 30 ms against
   max(``detect_sigma`` x the short window's residual scale, ``min_change_kg``), one-signed for
   ``detect_persist_s``; it waits while the dynamic lever phi is below half the static z (the tip accelerating
   down hard or its lever through zero: the innovation is not on the window's scale). The scale is the larger of
   the two halves' scatter of a 1 s window (``window_s``), its peak held over ``noise_hold_s``, and frozen while
   the innovation is above half the threshold (a change under way inflates the scatter). On a detection the
   estimate holds (unsettled) and a fast mass (z y over z phi, each through 50 ms) follows the change; it is over
   when the fast mass has moved less than ``min_change_kg`` over ``change_settle_s`` (at most 1 s). Then, if both
   the fast mass and the window's newer half (0.5 s of IV fit, robust in motion; well conditioned, sum z phi >=
   sum z^2 / 2) have moved by ``min_change_kg`` the same way, the fit restarts from the fast mass (a prior worth
   five samples) and ``load_change`` is set for that sample; else it was a false alarm (the motion's own
   transient) and the fit continues as before it. For 0.5 s after a restart, once the fit's mass is nearer the
   mass before the change than the fast mass it restarted from, the restart is undone (a glitch of the fast mass
   where the tip accelerated).
5. **Settled and certain.** ``certain`` is True while ``std_kg <= settle_std_kg`` (default 3 % of full scale).
   ``settled`` is ``certain``, except after a restart until the first certain sample: then it is True once the
   fit has stopped moving, by at most ``settle_still_kg`` (default ``settle_std_kg``) over ``settle_window_s``
   (0.1 s, every sample of it fitted after the restart), and still stands at least ``min_change_kg`` away from
   the mass before the change (the change confirmed). It says the estimate has settled onto the new load, not
   that it is certain: ``std_kg`` stays the noise model's, and the Controller evaluates the map on the safe side
   of estimate +/- 2 std while the estimate is not settled *or* not certain. Why: the 2 Hz filters carry a
   grab's 0.6 s ramp into the data until ~0.8 s after its start; 0.2 s later the ringing at f1 (35 kg rms
   at the worst pose) still leaves an honest std of 25-30 kg (measured errors 0-22 kg there), so a std threshold
   is reached 1.24 s after the start of a grab, the fit's stillness 0.95 s (bench, worst case).

Per sample: plain float arithmetic on ``__slots__`` state and preallocated ring buffers (lists of floats);
no container is allocated (``tests/runtime/test_payload_motion.py`` checks with tracemalloc). Measured 15 us per
sample against the thesis estimator's 9 us (same loop, this host, a loading cycle); the settle rule adds nothing
measurable (round three: 21.2 us against round two's 21.2 us and the thesis's 12.4 us in one run on the loaded
host): two evaluations of the moment balance, four filters, one exp and one cos/sin pair for the noise model.
"""

from __future__ import annotations

import math

from freqmap._checks import bad_input, check_finite, check_positive, check_sample_time
from freqmap.errors import ValidationError
from freqmap.runtime.payload import StrokeDifferentiator
from freqmap.runtime.scalar_kinematics import G_M_S2, ScalarGeometry

__all__ = [
    "DERIVATIVE_CUTOFF_HZ",
    "ESTIMATORS",
    "DEFAULT_PRESSURE_NOISE_PA",
    "DEFAULT_STROKE_RESOLUTION_M",
    "LiftFriction",
    "MotionPayloadEstimator",
    "estimator_max_sample_time_s",
    "friction_force_n",
    "lift_friction_of",
]

#: Estimator names of :class:`freqmap.runtime.Controller` (``estimator=``): the new default and the thesis's.
ESTIMATORS = ("motion", "thesis")
#: Default cut-off [Hz] of each estimator's stroke differentiators (:class:`StrokeDifferentiator`).
DERIVATIVE_CUTOFF_HZ = {"motion": 2.0, "thesis": 5.0}


def estimator_max_sample_time_s(name: str) -> float:
    """Longest sample time [s] the estimator ``name`` runs at with its defaults: its stroke differentiators need
    2 pi f_c h <= 0.5 (motion, 2 Hz: 39.8 ms; thesis, 5 Hz: 15.9 ms)."""
    if name not in DERIVATIVE_CUTOFF_HZ:
        raise ValidationError(f"estimator: {name!r} is not one of {', '.join(ESTIMATORS)}")
    return 0.5 / (2.0 * math.pi * DERIVATIVE_CUTOFF_HZ[name])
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
    derivative_cutoff_hz : float, default 2.0
        Cut-off of the state-variable filter on strokes and force [Hz] (2 pi f h <= 0.5). The acceleration's
        noise grows with its square: 0.1 mm stroke steps give ~0.01 m/s^2 at 3 Hz. 2 Hz (measured on the bench:
        3 Hz settled 2.14 s after a grab, 2 Hz 1.18 s; the ringing of the loaded strokes across the 0.1 mm steps
        dominates the residual after a grab).
    pressure_noise_pa : float, default 1e5
        Pressure transducer noise, 1 sigma [Pa] (`DEFAULT_PRESSURE_NOISE_PA`).
    forget_s : float, default 6.0
        Time constant of the least squares' exponential forgetting [s]: a change too small for the load-change
        test is followed within a few of these.
    lowest_mode_hz : float, default 1.0
        The structure's lowest natural frequency f1 [Hz] until ``mode_hz`` is set (the Controller sets it every
        sample from its map; 1.0 Hz, the low end of the maps' 1-4.7 Hz, where no map is at hand): the ringing
        the rigid-body model leaves in the residual is taken as narrow-band at f1 (noise model).
    window_s : float, default 1.0
        Length of the short window [s] (the residual scale of the load-change test).
    noise_hold_s : float, default 1.0
        The window scatter's peak is held and decays with this time constant [s].
    min_lever_m : float, default 0.3
        A sample is skipped when the tip's lever is below this horizontal distance [m] times g.
    detect_sigma, min_change_kg, detect_persist_s : float
        Load-change test (module docstring): 3.0, 4 % of full scale, 0.03 s.
    change_settle_s : float, default 0.07
        A load change is over when the fast mass has moved less than ``min_change_kg`` over this time [s] (and at
        least this long after its detection): the least squares restart from there.
    settle_std_kg : float, optional
        ``certain`` when ``std_kg`` is at most this [kg]; default 3 % of full scale.
    settle_window_s : float, default 0.1
        After a load change, ``settled`` once the fit has moved by at most ``settle_still_kg`` over this [s].
    settle_still_kg : float, optional
        That bound [kg]; default ``settle_std_kg``.
    friction : LiftFriction, optional
        Overrides the variant's.
    initial_kg, initial_std_kg : float, optional
        Start value [kg] (default the gripper and rotator) and its std [kg] (default the full scale: unsettled).
    """

    __slots__ = ("geom", "_a1", "_a2", "_h", "_fric", "_dx", "_dy", "_ds", "_df", "_sig_f", "_white", "_n_white",
                 "_phi_min", "_decay", "_win", "_z", "_dmin", "_persist_n", "_n_tr", "_persist", "_settle", "_p0",
                 "_s2", "_lam", "_szy", "_szp", "_szz", "_syy", "_syp", "_spp", "_sn", "_prior_kg", "_prior_w",
                 "_prior_std", "_freeze", "_probation", "_n_probation", "_saved", "_n_tr_max", "_qf", "_qzy", "_qzp", "_aq", "_ef", "_ae", "_qbuf", "_qpos", "_moving", "_since", "_tr_std",
                 "mode_hz", "mass_kg", "std_kg", "settled", "load_change", "skipped", "force_n", "window_kg",
                 "lever_m2_s2", "n_changes", "stroke_rate_m_s", "arm_m", "ring_bandwidth", "certain", "_mbuf",
                 "_mpos", "_post", "_still_kg", "_warm")

    def __init__(self, crane, sample_time_s: float, *, derivative_cutoff_hz: float = DERIVATIVE_CUTOFF_HZ["motion"],
                 pressure_noise_pa: float = DEFAULT_PRESSURE_NOISE_PA, forget_s: float = 6.0,
                 lowest_mode_hz: float = 1.0, window_s: float = 1.0, noise_hold_s: float = 1.0,
                 min_lever_m: float = 0.3, detect_sigma: float = 3.0, min_change_kg: float | None = None,
                 detect_persist_s: float = 0.03, change_settle_s: float = 0.07,
                 settle_std_kg: float | None = None, settle_window_s: float = 0.1,
                 settle_still_kg: float | None = None, friction: LiftFriction | None = None,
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
        self.mode_hz = check_positive("lowest_mode_hz", lowest_mode_hz, "Hz")
        # white pressure noise (two independent transducers) -> force [N]; through the filter H(s) = w^2/(s+w)^2
        # its variance is w h / 4 of the input's and it stays correlated: the mean of N samples has the variance
        # of N / n_w(N) independent ones, n_w(N) = n_w N / (N + 0.75 n_w), n_w = 4 / (w h) (checked by simulation)
        self._sig_f = check_positive("pressure_noise_pa", pressure_noise_pa, "Pa") * math.hypot(self._a1, self._a2)
        wh = 2.0 * math.pi * derivative_cutoff_hz * h
        self._white = 0.25 * wh
        self._n_white = 4.0 / wh
        self.ring_bandwidth = 0.2  # the ringing's spectral width as a fraction of 2 pi f1 (noise model)
        self._phi_min = check_positive("min_lever_m", min_lever_m, "m") * G_M_S2
        self._decay = math.exp(-h / check_positive("noise_hold_s", noise_hold_s, "s"))
        self._win = _WindowSums(max(2, round(check_positive("window_s", window_s, "s") / h)))
        self._z = check_positive("detect_sigma", detect_sigma)
        self._dmin = 0.04 * full if min_change_kg is None else check_positive("min_change_kg", min_change_kg, "kg")
        self._persist_n = max(1, round(check_positive("detect_persist_s", detect_persist_s, "s") / h))
        self._n_tr = max(2, round(check_positive("change_settle_s", change_settle_s, "s") / h))
        self._qbuf = [0.0] * self._n_tr
        self._n_tr_max = round(1.0 / h)  # a change still under way after 1 s is taken as it stands
        self._saved = [0.0] * 11  # the fit before a detection (restored after a false alarm)
        self._n_probation = round(0.5 / h)  # a restart can be undone for this long (see step())
        self._aq = 1.0 - math.exp(-h / 0.05)  # the fast mass: 50 ms
        self._ae = 1.0 - math.exp(-h / 0.03)  # the innovation of the load-change test: 30 ms
        self._settle = 0.03 * full if settle_std_kg is None else check_positive("settle_std_kg", settle_std_kg, "kg")
        self._mbuf = [0.0] * max(2, round(check_positive("settle_window_s", settle_window_s, "s") / h))
        self._still_kg = (self._settle if settle_still_kg is None
                          else check_positive("settle_still_kg", settle_still_kg, "kg"))
        self._p0 = full * full
        m0 = float(crane.tip.gripper_rotator_mass_kg) if initial_kg is None else check_finite("initial_kg", initial_kg)
        std0 = full if initial_std_kg is None else check_positive("initial_std_kg", initial_std_kg, "kg")
        self.reset(m0, std0)
        # the filters start from the first sample as it is (its pressure noise whole, not filtered): their first
        # 2 / (2 pi f_c) are not fitted (0.16 s at 2 Hz; the start's weight (1 + w t) exp(-w t) down to 0.4).
        # Measured over four noise seeds of the bench: standstill max 0.92-1.36 -> 0.70-0.87 % FS; longer
        # (5 / w) takes data from the fit for little more
        self._warm = round(2.0 / (2.0 * math.pi * derivative_cutoff_hz * h))

    def reset(self, mass_kg: float, std_kg: float) -> None:
        """Restart from ``mass_kg`` [kg] with standard deviation ``std_kg`` [kg] (the filters keep their state)."""
        self.mass_kg = check_finite("mass_kg", mass_kg)
        std = check_positive("std_kg", std_kg, "kg")
        self._s2 = 0.0
        self._restart(self.mass_kg, std, 1e-9)
        self._qf = self.mass_kg
        self._qzy = self._qzp = 0.0
        self._ef = 0.0
        for i in range(self._n_tr):
            self._qbuf[i] = self.mass_kg
        self._qpos = 0
        self._moving = self._freeze = False
        self._probation = 0
        self._since = 0
        self._post = False
        self._mpos = 0
        for i in range(len(self._mbuf)):
            self._mbuf[i] = self.mass_kg
        self._tr_std = std
        self._persist = 0
        self._win.reset()
        self.load_change = self.skipped = False
        self.force_n = self.window_kg = math.nan
        self.lever_m2_s2 = self.stroke_rate_m_s = self.arm_m = 0.0
        self.n_changes = 0
        self._finish(1.0)

    def _restart(self, mass_kg: float, std_kg: float, weight: float) -> None:
        """The least squares from nothing but the prior ``mass_kg`` +/- ``std_kg`` [kg] worth ``weight`` [m^2/s^2]^2
        of sum(z phi) (a few samples' information at most: the data decide)."""
        self._szy = self._szp = self._szz = self._syy = self._syp = self._spp = self._sn = 0.0
        self._prior_kg, self._prior_std, self._prior_w = mass_kg, std_kg, weight

    @property
    def settle_std_kg(self) -> float:
        """The ``settled`` threshold on ``std_kg`` [kg]."""
        return self._settle

    @property
    def residual_std_n_m(self) -> float:
        """Rms residual of the moment balance over the short window [N m] (sensor noise and the vibration the
        rigid-body model does not explain; peak held)."""
        return math.sqrt(self._s2)

    @property
    def in_change(self) -> bool:
        """True from a detected load change until its end (the estimate is the fast mass meanwhile)."""
        return self._moving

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
        ``certain``, ``load_change`` (this sample), ``skipped`` (lever too small) are updated)."""
        if not (_isfinite(lift_stroke_m) and _isfinite(jib_stroke_m) and _isfinite(extension_m)
                and _isfinite(lift_pressure_a_pa) and _isfinite(lift_pressure_b_pa)):
            raise bad_input(*_first_bad(lift_stroke_m, jib_stroke_m, extension_m, lift_pressure_a_pa,
                                        lift_pressure_b_pa))
        yk, phi, z = self.regressor(lift_stroke_m, jib_stroke_m, extension_m, lift_pressure_a_pa, lift_pressure_b_pa)
        self.lever_m2_s2 = phi
        self.load_change = False
        if self._warm > 0:  # the filters' start (see __init__): the estimate holds at its prior
            self._warm -= 1
            self.skipped = False
            self._finish(z if _isfinite(z) and z != 0.0 else self._phi_min)
            return self.mass_kg
        lam = self._lam
        if not (_isfinite(yk) and _isfinite(phi)) or abs(z) < self._phi_min:
            self.skipped = True  # ill-conditioned (or the kinematics did not close): keep the estimate
            self._persist = 0
            self._szp *= lam  # its information still fades (the std grows)
            self._szz *= lam * lam
            self._sn *= lam
            self._finish(z if _isfinite(z) and z != 0.0 else self._phi_min)
            return self.mass_kg
        self.skipped = False
        w = self._win
        w.push(z, yk, phi)
        if w.ready:
            # residual scale of the load-change test: the smaller of the two halves' (a load change inflates at
            # most one of them), its peak held and decaying over noise_hold_s (a half shorter than a vibration
            # period swings with the phase)
            m_new, s_new = w.mass_and_scatter(w.new)
            s_old = w.mass_and_scatter(w.old)[1]
            scatter = s_new if s_new > s_old else s_old
            s2 = self._s2 * self._decay
            if not (self._freeze or self._moving):  # held while a change may be under way: it inflates the scatter
                self._s2 = scatter if scatter > s2 else s2
            self.window_kg = m_new
        # the fast mass: the instrumental-variable ratio of z y and z phi each through 50 ms (robust where phi
        # passes near zero), and its value n_tr samples ago
        self._qzy += self._aq * (z * yk - self._qzy)
        self._qzp += self._aq * (z * phi - self._qzp)
        if self._qzp > 0.25 * z * z:  # (a lever through zero in 50 ms: the fast mass holds)
            self._qf = self._qzy / self._qzp
        pos = self._qpos
        lag = self._qbuf[pos]
        self._qbuf[pos] = self._qf
        self._qpos = pos + 1 if pos + 1 < self._n_tr else 0
        if self._moving and not self._change_over(lag, z):
            self._finish(z)
            return self.mass_kg
        if not self._moving and phi * z < 0.5 * z * z:
            # the dynamic lever below half the static (the tip accelerating down hard, or its lever through
            # zero): the innovation's scale is not the window's, the test waits (measured: a false alarm at
            # phi/z ~ 0.03 restarted 135 kg off in a sweep)
            self._persist = 0
        elif not self._moving and self._detect((yk - self.mass_kg * phi) / z, z):
            self._finish(z)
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
        self._after_fit()
        self._finish(z)
        return self.mass_kg

    def _after_fit(self) -> None:
        """After a fitted sample: a restart undone while on probation, the fit's mass into its history."""
        if self._probation > 0:
            # after a restart: once the data since it are closer to the mass before the change than to the fast
            # mass it restarted from, the restart was a glitch of the fast mass (the motion's): undone
            self._probation -= 1
            m = self.mass_kg
            if self._sn >= self._n_tr and abs(m - self._saved[10]) < abs(m - self._prior_kg):
                self._probation = 0
                self.n_changes -= 1
                self._restore()
        pos = self._mpos
        self._mbuf[pos] = self.mass_kg  # the fit's mass history over settle_window_s (the settle rule)
        self._mpos = pos + 1 if pos + 1 < len(self._mbuf) else 0

    def _detect(self, innovation_kg: float, z: float) -> bool:
        """The load-change test: the innovation (y - m phi) / z [kg] through 30 ms against max(detect_sigma x
        the window's residual scale [kg], min_change_kg), one-signed for detect_persist_s. On a change: the
        estimate follows the fast mass until the change is over (:meth:`_change_over`); returns True."""
        self._ef += self._ae * (innovation_kg - self._ef)
        d = self._ef
        thr = self._z * math.sqrt(self._s2) / abs(z)
        if thr < self._dmin:
            thr = self._dmin
        self._freeze = d > 0.5 * thr or d < -0.5 * thr
        if d > thr or d < -thr:
            sign = 1 if d > 0.0 else -1
            self._persist = self._persist + sign if self._persist * sign > 0 else sign
        else:
            self._persist = 0
        if abs(self._persist) < self._persist_n:
            return False
        self._persist = 0
        self._moving = True
        self._since = 0
        self._ef = 0.0
        sv = self._saved
        sv[0], sv[1], sv[2], sv[3], sv[4], sv[5] = self._szy, self._szp, self._szz, self._syy, self._syp, self._spp
        sv[6], sv[7], sv[8], sv[9], sv[10] = self._sn, self._prior_w, self._prior_kg, self._prior_std, self.mass_kg
        self._tr_std = abs(d)
        return True

    def _change_over(self, lag_kg: float, z: float) -> bool:
        """During a load change: the estimate is the fast mass; the change is over when it has moved less than
        min_change_kg over change_settle_s (and that long after the detection): the least squares then restart
        from the fast mass, a prior worth one sample. Returns True when over."""
        self._since += 1
        drift = self._qf - lag_kg
        jump = self._qf - self._saved[10]
        self._tr_std = abs(jump) + math.sqrt(self._s2) / abs(z)
        if self._since < self._n_tr_max and (self._since < self._n_tr or abs(drift) >= self._dmin):
            return False
        self._moving = self._freeze = False
        wj = self.window_kg - self._saved[10]
        # a false alarm (the motion's own transient): the fast mass or the window's newer half (0.5 s of
        # instrumental-variable fit, robust in motion) back within min_change_kg: the fit as before it
        nw = self._win.new  # the window's newer half must be well conditioned to confirm (sum z phi vs z^2)
        if (abs(jump) < self._dmin or not (wj * jump > 0.0 and abs(wj) >= self._dmin)
                or nw[1] < 0.5 * nw[2]):
            self._restore()
            return True
        self._probation = self._n_probation
        self._post = True
        self.mass_kg = self._qf
        # the fast mass as a prior worth n_prior samples (no division by a few samples' sum(z phi)), as
        # uncertain as its drift, its scatter and min_change_kg allow
        sd = abs(drift) + math.sqrt(self._s2) / abs(z)
        self._restart(self._qf, sd if sd > self._dmin else self._dmin, 5.0 * z * z)
        self.load_change = True
        self.n_changes += 1
        return True

    def _restore(self) -> None:
        """The fit as it was before the last detection (a false alarm)."""
        sv = self._saved
        self._szy, self._szp, self._szz, self._syy, self._syp, self._spp = sv[0], sv[1], sv[2], sv[3], sv[4], sv[5]
        self._sn, self._prior_w, self._prior_kg, self._prior_std = sv[6], sv[7], sv[8], sv[9]
        self.mass_kg = sv[10]

    def _finish(self, z: float) -> None:
        """``std_kg`` and ``settled`` (module docstring, noise model): during a load change the fast mass's drift
        and scatter; else the fit's variance from its residuals split into the sensors' white part (known) and
        the ringing at f1 (the rest), each with its correlation over the fit's length."""
        if self._moving:
            std = self._tr_std if self._tr_std > self._dmin else self._dmin
            self.std_kg = std
            self.settled = self.certain = False
            return
        d = self._szp + self._prior_w
        n = self._sn
        if d <= 0.0 or n < 3.0:
            v = self._prior_std * self._prior_std
        else:
            m = self.mass_kg
            s2 = (self._syy - 2.0 * m * self._syp + m * m * self._spp) / n  # [(N m)^2]
            sw = self._sig_f * self.arm_m
            sw2 = self._white * sw * sw  # the sensors' white noise after the filter [(N m)^2]
            nw = self._n_white * n / (n + 0.75 * self._n_white)  # its correlation (<= n)
            kr = _ring_factor(n * self._h, self.mode_hz, self.ring_bandwidth)
            # beyond a period the residual is not only the ringing (the motion's own model errors, slower):
            # correlated over half a period of f1 at least, as the estimate's variance cannot fall faster
            nc = 0.5 / (self.mode_hz * self._h * n)
            kr_f = kr if kr > nc else (nc if nc < 1.0 else 1.0)
            # the fit absorbs the ringing's mean over its length (a share kr of its power): s2 underestimates it
            sr2 = s2 - sw2 * (1.0 - nw / n)
            sr2 = (sr2 if sr2 > 0.0 else 0.0) / (1.0 - kr if kr < 0.9 else 0.1)
            eff = sw2 * nw + sr2 * n * kr_f  # sum of the residuals' covariances per sum(z^2) [(N m)^2]
            pw = self._prior_w * self._prior_std / d
            v = eff * self._szz / (d * d) + pw * pw
        self.std_kg = math.sqrt(v if v < self._p0 else self._p0)
        self.certain = self.std_kg <= self._settle
        if self.certain or not self._post:
            self._post = False
            self.settled = self.certain
            return
        # after a restart, until certain: settled once the fit has stopped moving (within settle_still_kg over
        # settle_window_s, all of it fitted after the restart) and it still stands away from the mass before
        # the change (the change is confirmed, not a glitch being undone)
        nb = len(self._mbuf)
        m = self.mass_kg
        old = self._mbuf[self._mpos]  # settle_window_s ago (the oldest of the ring)
        self.settled = (self._sn >= nb + 1 and abs(m - old) <= self._still_kg
                        and abs(m - self._saved[10]) >= self._dmin)


def _ring_factor(length_s: float, f1_hz: float, bandwidth: float) -> float:
    """Variance of the mean over ``length_s`` [s] of a narrow-band process at ``f1_hz`` [Hz], per its variance:
    (2 / L^2) Re int_0^L (L - tau) R(tau) dtau with R(tau) = cos(w tau) exp(-a tau), w = 2 pi f1 [rad/s],
    a = ``bandwidth`` w (the ringing's decay and the map's f1 error). 1 for L -> 0, sinc-like below a period,
    ~2 a / ((a^2 + w^2) L) beyond."""
    if length_s <= 0.0:
        return 1.0
    w = 2.0 * math.pi * f1_hz
    a = bandwidth * w
    dd = a * a + w * w
    e = math.exp(-a * length_s)
    u = 1.0 - e * math.cos(w * length_s)
    v = -e * math.sin(w * length_s)
    k = 2.0 / (length_s * length_s) * (length_s * a / dd - (u * (a * a - w * w) - v * 2.0 * a * w) / (dd * dd))
    return 1.0 if k > 1.0 else (k if k > 0.0 else 0.0)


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
