"""MotionPayloadEstimator (issue 25) against independent computations: a rigid-body trajectory through the vectorised
kinematics (finite-difference accelerations), friction, load changes, ill-conditioned samples, the noise model,
allocation, and the Controller's safe-side mass. The time-domain crane's true mass: tests/bench/test_bench_payload.py.
"""

from __future__ import annotations

import dataclasses
import math
import tracemalloc

import numpy as np
import pytest

from freqmap.errors import ValidationError
from freqmap.runtime import G_M_S2, Controller
from freqmap.runtime.payload_motion import LiftFriction, MotionPayloadEstimator, friction_force_n
from freqmap.variants import kinematics as kin

H = 0.01
FRICTION = LiftFriction(8e4, 1500.0, 0.002)


def _trajectory(c, mass_kg, t_end=6.0, friction=FRICTION, still_s=0.5):
    """Strokes and lift pressures of a rigid crane moving X, Y, s_E (at rest for ``still_s`` first), the moment
    balance about J1 written with the vectorised kinematics and central differences (independent of the runtime's
    analytic derivatives); ``mass_kg`` may be an array (a load change: the force follows it at once)."""
    t = np.arange(0.0, t_end, 1e-3)
    tau = np.clip(t - still_s, 0.0, None)
    u = np.clip(tau / 1.0, 0.0, 1.0)
    ramp = u**3 * (10.0 - 15.0 * u + 6.0 * u**2)  # C2 start: no acceleration step
    X = 0.40 + ramp * 0.10 * np.sin(1.3 * tau)
    Y = 0.30 + ramp * 0.08 * np.sin(0.9 * tau + 0.3)
    S = 0.5 + ramp * 0.3 * np.sin(0.7 * tau)
    m_tip = np.broadcast_to(np.asarray(mass_kg, float), t.shape)
    p = kin.pose(c, X, Y, S)
    j1x, j1y = p.j1[0]
    dt = t[1] - t[0]

    def acc(r):
        return np.gradient(np.gradient(r, dt, axis=0), dt, axis=0)

    moment = np.zeros_like(t)
    for r, m, inertia, th in [(p.cm1, c.lift_boom.mass_kg, c.lift_boom.inertia_kg_m2, p.lift_angle_rad),
                              (p.cm2, c.jib_boom.mass_kg, c.jib_boom.inertia_kg_m2, p.jib_absolute_angle_rad),
                              (p.cm3, c.extension.mass_kg, c.extension.inertia_kg_m2, p.jib_absolute_angle_rad),
                              (p.j5, m_tip, 0.0, p.jib_absolute_angle_rad)]:
        a = acc(r)
        alpha = np.gradient(np.gradient(th, dt), dt)
        moment += inertia * alpha + m * ((r[:, 0] - j1x) * (a[:, 1] + G_M_S2) - (r[:, 1] - j1y) * a[:, 0])
    v = np.gradient(X, dt)
    force = (moment / kin.lift_moment_arm_m(c, X) + friction.viscous_n_s_m * v
             + friction.coulomb_n * np.tanh(v / friction.velocity_scale_m_s))
    cyl = c.lift_cylinder
    p_b = np.full_like(t, 1.5e6)
    p_a = (force + cyl.rod_side_area_m2 * p_b) / cyl.piston_area_m2
    k = slice(None, None, int(round(H / dt)))  # the controller's samples
    return t[k], X[k], Y[k], S[k], p_a[k], p_b[k], m_tip[k]


def _run(est, traj):
    t, X, Y, S, pa, pb, _ = traj
    out = np.empty((len(t), 3))
    for i in range(len(t)):
        out[i] = est.step(X[i], Y[i], S[i], pa[i], pb[i]), est.std_kg, est.settled
    return out


@pytest.fixture(scope="module")
def traj(crane):
    return _trajectory(crane, 600.0)


def test_recovers_the_tip_mass_of_a_moving_rigid_crane_with_friction(crane, traj):
    """In motion (X, Y, s_E all moving, friction 80 kN s/m + 1.5 kN): within 1.5 kg of 600 kg (measured 1.14 kg
    just after the motion's ramp-up, 0.53 kg from 2.5 s on: the 2 Hz filter's lag through the nonlinear
    kinematics); the thesis's efficiency model or a static balance would be tens of kg off here."""
    est = MotionPayloadEstimator(crane, H, friction=FRICTION)
    out = _run(est, traj)
    err = out[traj[0] > 1.5, 0] - 600.0
    assert np.max(np.abs(err)) < 1.5, np.max(np.abs(err))
    assert np.max(np.abs(out[traj[0] > 2.5, 0] - 600.0)) < 0.6
    # without the friction model the same data read heavier on the way up and lighter on the way down
    no_fric = _run(MotionPayloadEstimator(crane, H, friction=LiftFriction(0.0, 0.0)), traj)
    assert np.max(np.abs(no_fric[traj[0] > 1.5, 0] - 600.0)) > 5.0


def test_friction_force_is_viscous_plus_smoothed_coulomb():
    assert friction_force_n(0.0, 8e4, 1500.0, 0.002) == 0.0
    assert friction_force_n(0.1, 8e4, 1500.0, 0.002) == pytest.approx(8e3 + 1500.0, rel=1e-9)
    assert friction_force_n(-0.001, 8e4, 1500.0, 0.002) == pytest.approx(-80.0 - 1500.0 * math.tanh(0.5))


def test_friction_from_the_variant(crane):
    """No ``friction=``: the variant's [friction] section (the shipped files: the time-domain model's damping)."""
    f = MotionPayloadEstimator(crane, H)._fric
    assert (f.viscous_n_s_m, f.coulomb_n) == (crane.friction.lift_viscous_n_s_m, crane.friction.lift_coulomb_n)
    bare = dataclasses.replace(crane, friction=None)
    assert MotionPayloadEstimator(bare, H)._fric.viscous_n_s_m == crane.damping.cylinder_damping_n_s_m


def test_a_body_mass_10_percent_off_shows(crane, traj):
    """The estimate depends on each body's mass: 10 % more lift-boom, jib or extension mass in the estimator reads
    the tip mass lighter by about that mass's moment over the tip's lever (several kg), well outside the 1 kg of
    the correct masses."""
    for section in ("lift_boom", "jib_boom", "extension"):
        body = getattr(crane, section)
        wrong = dataclasses.replace(crane, **{section: dataclasses.replace(body, mass_kg=1.1 * body.mass_kg)})
        out = _run(MotionPayloadEstimator(wrong, H, friction=FRICTION), traj)
        err = np.mean(out[traj[0] > 1.5, 0]) - 600.0
        assert err < -3.0, (section, err)


def test_load_change_is_detected_and_settles_within_a_second(crane):
    """A grab (600 -> 800 kg) in motion: one load change, the estimate within 1 % FS and settled 1 s later; the
    release back to 600 kg likewise."""
    t = np.arange(0.0, 8.0, 1e-3)
    m = np.where((t >= 3.0) & (t < 6.0), 800.0, 600.0)
    tr = _trajectory(crane, m, t_end=8.0)
    est = MotionPayloadEstimator(crane, H, friction=FRICTION)
    changes = []
    out = np.empty((len(tr[0]), 3))
    for i in range(len(tr[0])):
        out[i] = est.step(*(a[i] for a in tr[1:6])), est.std_kg, est.settled
        if est.load_change:
            changes.append(tr[0][i])
    assert len(changes) == 2 and 3.0 < changes[0] < 3.6 and 6.0 < changes[1] < 6.6, changes
    for c in (3.0, 6.0):
        k = np.searchsorted(tr[0], c + 1.0)
        assert abs(out[k, 0] - tr[6][k]) < 8.0 and out[k, 2], (c, out[k])


def test_ill_conditioned_samples_are_skipped_not_divided_by(crane):
    """At a pose whose tip lies over J1 (lever below min_lever_m g) the estimate holds and ``skipped`` is set."""
    g = MotionPayloadEstimator(crane, H).geom
    ys = np.linspace(0.134, 0.73, 400)
    levers = np.array([g.moment_terms_about_j1(0.185, y, 0.0)[1] for y in ys])
    est = MotionPayloadEstimator(crane, H, min_lever_m=float(abs(levers).min() / G_M_S2) + 0.5)
    y0 = float(ys[np.argmin(abs(levers))])
    for _ in range(50):
        m = est.step(0.185, y0, 0.0, 5e6, 1e5)
    assert est.skipped and m == est.mass_kg == crane.tip.gripper_rotator_mass_kg


def test_std_covers_the_spread_of_the_estimate(crane):
    """White pressure noise at standstill: the reported std is at least the spread over 40 seeds (the noise
    model assumes correlation over half a period of the lowest mode, so it is conservative), and not 20x it."""
    cyl = crane.lift_cylinder
    booms, lever = MotionPayloadEstimator(crane, H).geom.moment_terms_about_j1(0.40, 0.30, 0.5)
    arm = MotionPayloadEstimator(crane, H).geom.lift_moment_arm_m(0.40)
    f = (booms + 500.0 * lever) / arm + crane.friction.lift_coulomb_n * 0.0
    pa0 = (f + cyl.rod_side_area_m2 * 1e6) / cyl.piston_area_m2
    finals, stds = [], []
    for seed in range(40):
        rng = np.random.default_rng(seed)
        est = MotionPayloadEstimator(crane, H)
        for _ in range(300):
            est.step(0.40, 0.30, 0.5, pa0 + rng.normal(0, 1e5), 1e6 + rng.normal(0, 1e5))
        finals.append(est.mass_kg)
        stds.append(est.std_kg)
    spread = float(np.std(finals))
    assert abs(np.mean(finals) - 500.0) < 3 * spread / math.sqrt(40) + 0.5
    assert spread <= np.median(stds) <= 20 * spread, (spread, np.median(stds))


def test_bad_inputs_are_refused(crane):
    est = MotionPayloadEstimator(crane, H)
    with pytest.raises(ValidationError, match="lift_pressure_a_pa must be finite"):
        est.step(0.4, 0.3, 0.0, math.nan, 1e5)
    with pytest.raises(ValidationError, match="cutoff_hz"):
        MotionPayloadEstimator(crane, 0.05)
    with pytest.raises(ValidationError, match="friction"):
        LiftFriction(-1.0)


def test_no_allocation_per_sample(crane, traj):
    """tracemalloc: 3000 samples leave no memory behind (preallocated ring buffers, float state only)."""
    est = MotionPayloadEstimator(crane, H, friction=FRICTION)
    _, X, Y, S, pa, pb, _ = traj
    rows = list(zip(X.tolist(), Y.tolist(), S.tolist(), pa.tolist(), pb.tolist(), strict=True))
    for r in rows[:300]:
        est.step(*r)
    tracemalloc.start()
    before = tracemalloc.take_snapshot()
    for _ in range(5):
        for r in rows[300:900]:
            est.step(*r)
    after = tracemalloc.take_snapshot()
    tracemalloc.stop()
    grown = sum(s.size_diff for s in after.compare_to(before, "filename")
                if "payload_motion" in str(s.traceback) or "scalar_kinematics" in str(s.traceback))
    assert grown < 1024, grown


# ------------------------------------------------------------------------------------------ Controller
def test_controller_uses_the_safe_side_mass_while_unsettled(fmap, crane):
    """Unsettled: the map is evaluated at the mass of the band estimate +/- 2 std with the lowest f1 (checked
    against a dense scan of the map over the band); the estimate and its std are logged beside it."""
    ctl = Controller(fmap, crane, H, damping=False)
    out = ctl.step(0.0, 0.0, 0.40, 0.30, 0.0, 8e6, 1e5)
    assert not out.tip_mass_settled and out.tip_mass_std_kg > 0
    lo = max(out.tip_mass_estimate_kg - 2 * out.tip_mass_std_kg, crane.tip.tip_mass_range_kg[0])
    hi = min(out.tip_mass_estimate_kg + 2 * out.tip_mass_std_kg, crane.tip.tip_mass_range_kg[1])
    scan = np.linspace(lo, hi, 401)
    f_scan = [fmap.lowest_frequency_hz_scalar(0.40, 0.30, float(m), 0.0) for m in scan]
    assert lo <= out.tip_mass_kg <= hi
    assert out.f1_hz <= min(f_scan) * (1 + 2e-3)
    assert out.f1_hz <= fmap.lowest_frequency_hz_scalar(0.40, 0.30, out.tip_mass_estimate_kg, 0.0)


def test_controller_uses_the_estimate_once_settled(fmap, crane):
    ctl = Controller(fmap, crane, H, damping=False)
    for _ in range(300):
        out = ctl.step(0.0, 0.0, 0.40, 0.30, 0.0, 8e6, 1e5)
    assert out.tip_mass_settled and out.tip_mass_kg == out.tip_mass_estimate_kg
    thesis = Controller(fmap, crane, H, damping=False, estimator="thesis")
    o = thesis.step(0.0, 0.0, 0.40, 0.30, 0.0, 8e6, 1e5)
    assert math.isnan(o.tip_mass_std_kg)
    with pytest.raises(ValidationError, match="estimator: 'kalman' is not one of motion, thesis"):
        Controller(fmap, crane, H, estimator="kalman")
    with pytest.raises(ValidationError, match="efficiency = 0.9: the cylinder efficiency"):
        Controller(fmap, crane, H, efficiency=0.9)


@pytest.mark.parametrize("length_s, f1_hz", [(0.05, 1.2), (0.3, 1.2), (0.8, 0.9), (2.0, 1.5), (6.0, 4.0)])
def test_ring_factor_is_the_variance_of_a_narrow_band_mean(length_s, f1_hz):
    """_ring_factor against the defining integral (2 / L^2) int_0^L (L - tau) cos(w tau) exp(-0.2 w tau) dtau,
    evaluated numerically, and against sampled means of a random-phase sinusoid below a period (a -> 0 there)."""
    from freqmap.runtime.payload_motion import _ring_factor

    w = 2 * math.pi * f1_hz
    tau = np.linspace(0.0, length_s, 200_001)
    num = 2.0 / length_s**2 * np.trapezoid((length_s - tau) * np.cos(w * tau) * np.exp(-0.2 * w * tau), tau)
    assert _ring_factor(length_s, f1_hz, 0.2) == pytest.approx(num, rel=1e-6, abs=1e-9)
    if length_s * f1_hz < 1.0:  # a pure sinusoid (no bandwidth): var of its window mean / its variance
        t = np.linspace(0.0, length_s, 2001)
        means = [np.mean(np.sqrt(2) * np.sin(w * t + p)) for p in np.linspace(0, 2 * np.pi, 400, endpoint=False)]
        assert _ring_factor(length_s, f1_hz, 1e-9) == pytest.approx(np.var(means), rel=2e-2)


def test_controller_gives_the_estimator_the_maps_f1(fmap, crane):
    """Before each sample the motion estimator's mode_hz is the f1 the Controller used on the sample before."""
    ctl = Controller(fmap, crane, H, damping=False)
    assert ctl.estimator.mode_hz == 1.0  # the default until the first sample
    f_prev = ctl.out.f1_hz
    for p_a in (8e6, 8.1e6, 7.9e6):
        out = ctl.step(0.0, 0.0, 0.40, 0.30, 0.0, p_a, 1e5)
        assert ctl.estimator.mode_hz == f_prev
        f_prev = out.f1_hz
    assert f_prev == pytest.approx(fmap.lowest_frequency_hz_scalar(0.40, 0.30, out.tip_mass_kg, 0.0))


def test_a_motion_transient_is_not_taken_for_a_load_change(crane, traj):
    """A pressure spike of 0.1 s (a transient the rigid-body model does not explain, ~80 kg at the fast mass's
    peak, no mass change): the test fires, but the window's newer half moves by less than min_change_kg, so the
    fit continues as before it (no load_change; within 3 kg of 600 kg after it: the spike's filtered tail)."""
    t, X, Y, S, pa, pb, _ = traj
    pa = pa.copy()
    spike = (t >= 3.0) & (t < 3.1)
    pa[spike] += 3e6 * np.sin(np.pi * (t[spike] - 3.0) / 0.1)
    est = MotionPayloadEstimator(crane, H, friction=FRICTION)
    seen = False
    for i in range(len(t)):
        est.step(X[i], Y[i], S[i], pa[i], pb[i])
        seen |= est.in_change
    assert seen and est.n_changes == 0
    assert abs(est.mass_kg - 600.0) < 3.0


def _grab_and_release(crane):
    t = np.arange(0.0, 8.0, 1e-3)
    return _trajectory(crane, np.where((t >= 3.0) & (t < 6.0), 800.0, 600.0), t_end=8.0)


def test_settled_means_the_fit_has_stopped_moving_and_certain_that_its_std_is_small(crane):
    """After a load change ``settled`` (the fit moved by at most settle_still_kg over settle_window_s, all of it
    after the restart, away from the old mass) can come before ``certain`` (std <= settle_std_kg); at every
    settled sample after the release the fit has indeed moved by at most 24 kg over the 0.1 s before it; before
    any change settled is certain."""
    tr = _grab_and_release(crane)
    est = MotionPayloadEstimator(crane, H, friction=FRICTION)
    rows = []
    for i in range(len(tr[0])):
        est.step(*(a[i] for a in tr[1:6]))
        rows.append((tr[0][i], est.mass_kg, est.std_kg, est.settled, est.certain))
    t, m, sd, ok, sure = (np.array(c) for c in zip(*rows, strict=True))
    assert np.array_equal(ok[t < 3.0], sure[t < 3.0]) and np.all(sure == (sd <= est.settle_std_kg))
    early = ok & ~sure
    assert early.any() and np.all((t[early] > 6.0) & (t[early] < 7.0)), t[early]
    after = np.nonzero(ok & (t > 6.0))[0]
    assert np.all(np.abs(m[after] - m[after - 10]) <= 24.0 + 1e-9)
    # not a settled estimate while it still moves: with a 1 kg stillness bound the flag waits for certain
    strict = MotionPayloadEstimator(crane, H, friction=FRICTION, settle_still_kg=1.0)
    ok2 = []
    for i in range(len(tr[0])):
        strict.step(*(a[i] for a in tr[1:6]))
        ok2.append(strict.settled and not strict.certain)
    assert not any(ok2)


def test_controller_stays_on_the_safe_side_while_settled_but_uncertain(fmap, crane):
    """Settled but its std above settle_std_kg (after the release): the map is still evaluated at the safe-side
    mass of the band (a mass other than the estimate, f1 at most the estimate's); settled and certain: the
    estimate itself."""
    tr = _grab_and_release(crane)
    ctl = Controller(fmap, crane, H, damping=False, estimator_kwargs={"friction": FRICTION})
    seen = 0
    for i in range(len(tr[0])):
        out = ctl.step(0.0, 0.0, *(a[i] for a in tr[1:6]))
        est = ctl.estimator
        if out.tip_mass_settled and not est.certain:
            seen += 1
            f_est = fmap.lowest_frequency_hz_scalar(tr[1][i], tr[2][i], out.tip_mass_estimate_kg, tr[3][i])
            assert out.tip_mass_kg != out.tip_mass_estimate_kg and out.f1_hz <= f_est
        elif out.tip_mass_settled:
            assert out.tip_mass_kg == min(max(out.tip_mass_estimate_kg, 0.0), 800.0) or out.clamped
    assert seen > 0
