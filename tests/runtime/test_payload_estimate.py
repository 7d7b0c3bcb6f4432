"""Static (eq. 3.30) and Newton-Euler (eq. 3.54) tip-mass estimates against independent computations."""

import math

import numpy as np
import pytest

from freqmap.errors import ValidationError
from freqmap.runtime import G_M_S2, ScalarGeometry
from freqmap.runtime.payload import (
    PayloadEstimator,
    StrokeDifferentiator,
    cylinder_force_n,
    dynamic_tip_mass_kg,
    static_tip_mass_kg,
)
from freqmap.variants import kinematics as kin
from freqmap.variants import load_crane

CRANES = ["patu655", "tj71f100", "tj71f72"]


def _static_force(c, x, y, s, m_tip):
    """Lift force from the static moment balance, with the vectorised kinematics (independent path)."""
    p = kin.pose(c, x, y, s)
    x1 = p.j1[0]
    moment = G_M_S2 * (c.lift_boom.mass_kg * (p.cm1[0] - x1) + c.jib_boom.mass_kg * (p.cm2[0] - x1)
                       + c.extension.mass_kg * (p.cm3[0] - x1) + m_tip * (p.j5[0] - x1))
    return moment / kin.lift_moment_arm_m(c, x)


@pytest.mark.parametrize("name", CRANES)
def test_static_estimate_recovers_mass_at_many_poses(name):
    c = load_crane(name)
    g = ScalarGeometry.from_crane(c)
    rng = np.random.default_rng(7)
    for _ in range(25):
        x = rng.uniform(*c.lift_cylinder.stroke_range_m)
        y = rng.uniform(*c.jib_cylinder.stroke_range_m)
        s = rng.uniform(*c.extension.extension_range_m)
        m = rng.uniform(*c.tip.tip_mass_range_kg)
        f = float(_static_force(c, x, y, s, m))
        assert static_tip_mass_kg(g, x, y, s, f) == pytest.approx(m, abs=1e-8)


def _trajectory(c, m_tip, n=4001, t_end=2.0, speed=1.0):
    t = np.linspace(0.0, t_end, n)
    X = 0.40 + 0.12 * np.sin(2.5 * speed * t)
    Y = 0.22 + 0.08 * np.sin(3.5 * speed * t + 0.3)  # jib -25 .. -45 deg: the tip stays far outboard of J1
    S = 0.6 + 0.4 * np.sin(2.0 * speed * t)
    p = kin.pose(c, X, Y, S)
    dt = t[1] - t[0]
    j1x, j1y = p.j1[0]

    def acc(r):
        return np.gradient(np.gradient(r, dt, axis=0), dt, axis=0)

    moment = np.zeros(n)
    for r, m, inertia, th in [(p.cm1, c.lift_boom.mass_kg, c.lift_boom.inertia_kg_m2, p.lift_angle_rad),
                              (p.cm2, c.jib_boom.mass_kg, c.jib_boom.inertia_kg_m2, p.jib_absolute_angle_rad),
                              (p.cm3, c.extension.mass_kg, c.extension.inertia_kg_m2, p.jib_absolute_angle_rad),
                              (p.j5, m_tip, 0.0, p.jib_absolute_angle_rad)]:
        a = acc(r)
        alpha = np.gradient(np.gradient(th, dt), dt)
        moment += inertia * alpha + m * ((r[:, 0] - j1x) * (a[:, 1] + G_M_S2) - (r[:, 1] - j1y) * a[:, 0])
    force = moment / kin.lift_moment_arm_m(c, X)
    return t, X, Y, S, force


def test_newton_euler_recovers_mass_on_a_fast_motion(tj71f72):
    c = tj71f72
    g = ScalarGeometry.from_crane(c)
    m_true = 400.0
    t, X, Y, S, F = _trajectory(c, m_true)
    dt = t[1] - t[0]
    d = lambda z: np.gradient(z, dt)  # noqa: E731
    Xd, Yd, Sd = d(X), d(Y), d(S)
    Xdd, Ydd, Sdd = d(Xd), d(Yd), d(Sd)
    err_dyn, err_static = [], []
    for i in range(200, len(t) - 200, 97):
        m_dyn = dynamic_tip_mass_kg(g, X[i], Y[i], S[i], Xd[i], Yd[i], Sd[i], Xdd[i], Ydd[i], Sdd[i], F[i])
        err_dyn.append(m_dyn - m_true)
        err_static.append(static_tip_mass_kg(g, X[i], Y[i], S[i], F[i]) - m_true)
    print(f"\nmax |error|: Newton-Euler {np.max(np.abs(err_dyn)):.3g} kg, static {np.max(np.abs(err_static)):.3g} kg")
    assert np.max(np.abs(err_dyn)) < 0.5          # finite-difference truth, 4001 samples
    assert np.max(np.abs(err_static)) > 20.0      # the motion is dynamic enough for the test to mean something


def test_stroke_differentiator_equals_the_continuous_filter():
    """Velocity output = d/dt of the stroke through w^2/(s + w)^2 (scipy.signal.lsim, independent)."""
    from scipy import signal

    h = 1e-3
    fc = 10.0
    w = 2 * np.pi * fc
    d = StrokeDifferentiator(h, cutoff_hz=fc)
    t = np.arange(0, 2, h)
    u = 0.3 + 0.05 * np.sin(2 * np.pi * 0.5 * t) + 0.02 * (t > 1.0)
    out = np.array([d.step(v) for v in u])
    _, v_ref, _ = signal.lsim(([w**2, 0.0], [1.0, 2 * w, w**2]), u - u[0], t)
    _, y_ref, _ = signal.lsim(([w**2], [1.0, 2 * w, w**2]), u - u[0], t)
    np.testing.assert_allclose(out[:, 0] - u[0], y_ref, atol=1e-3 * 0.07)
    np.testing.assert_allclose(out[:, 1], v_ref, atol=0.02 * np.max(np.abs(v_ref)))


def test_payload_estimator_recovers_mass_from_pressures(tj71f72):
    """Pressures from the synthetic trajectory (rod side at 1 bar): estimator within 3 % of the tip mass."""
    c = tj71f72
    m_true = 600.0
    # a working motion: slow enough for the 20 kN vibration limit, fast enough that statics errs
    t, X, Y, S, F = _trajectory(c, m_true, n=4001, t_end=4.0, speed=0.5)
    h = t[1] - t[0]
    p_b = 1e5
    a1, a2 = c.lift_cylinder.piston_area_m2, c.lift_cylinder.rod_side_area_m2
    # invert eq. 3.57 with v = 0 friction term small: choose p_a so that the model force equals F
    est = PayloadEstimator(c, h, average_s=0.2, derivative_cutoff_hz=20.0, efficiency=1.0)
    out = []
    for i in range(len(t)):
        p_a = (F[i] + a2 * p_b) / a1
        out.append(est.step(X[i], Y[i], S[i], p_a, p_b))
    assert cylinder_force_n(2e7, p_b, a1, a2, 0.0, 1.0) == pytest.approx(a1 * 2e7 - a2 * p_b, rel=1e-12)
    tail = np.array(out[800:])
    print(f"\nPayloadEstimator: tip mass {tail.min():.1f} .. {tail.max():.1f} kg (true {m_true})")
    assert np.all(np.abs(tail - m_true) < 0.03 * m_true)


def test_stroke_differentiator_rejects_non_finite_strokes():
    """A NaN stroke is an error, not a silently poisoned filter state."""
    d = StrokeDifferentiator(0.001)
    with pytest.raises(ValidationError, match="stroke_m must be finite"):
        d.step(math.nan)
