"""Scalar kinematics against the vectorised reference, and Newton-Euler against finite differences."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from freqmap.runtime import G_M_S2, ScalarGeometry
from freqmap.variants import kinematics as kin
from freqmap.variants import load_crane

CRANES = ["patu655", "tj71f100", "tj71f72"]


@pytest.mark.parametrize("name", CRANES)
def test_scalar_matches_vectorised_kinematics(name):
    c = load_crane(name)
    g = ScalarGeometry.from_crane(c)
    rng = np.random.default_rng(1)
    for _ in range(25):
        x = rng.uniform(*c.lift_cylinder.stroke_range_m)
        y = rng.uniform(*c.jib_cylinder.stroke_range_m)
        s = rng.uniform(*c.extension.extension_range_m)
        p = kin.pose(c, x, y, s)
        assert g.lift_angle(x)[0] == pytest.approx(float(p.lift_angle_rad), abs=1e-12)
        assert g.lift_angle_rad(x) == g.lift_angle(x)[0]
        assert g.jib_angle_rad(y) == pytest.approx(float(p.jib_angle_rad), abs=1e-12)
        j10, j3 = g.fourbar_lift_frame(y)
        j10_ref, j3_ref = kin.fourbar_lift_frame(c, y)
        assert_allclose(j10, j10_ref, atol=1e-12)
        assert_allclose(j3, j3_ref, atol=1e-12)
        assert g.jib_angle(y)[0] == pytest.approx(float(p.jib_angle_rad), abs=1e-12)
        pts = g.positions(x, y, s)
        for k in ("cm1", "cm2", "cm3", "j5"):
            assert_allclose(pts[k], getattr(p, k), atol=1e-12)
        assert g.lift_moment_arm_m(x) == pytest.approx(float(kin.lift_moment_arm_m(c, x)), abs=1e-12)


def test_angle_derivatives_against_finite_differences(tj71f72):
    g = ScalarGeometry.from_crane(tj71f72)
    for x in (0.2, 0.4, 0.6):
        th, d, dd = g.lift_angle(x)
        h = 1e-4
        assert d == pytest.approx((g.lift_angle(x + h)[0] - g.lift_angle(x - h)[0]) / (2 * h), rel=1e-7)
        assert dd == pytest.approx((g.lift_angle(x + h)[1] - g.lift_angle(x - h)[1]) / (2 * h), rel=1e-6)
    for y in (0.15, 0.2, 0.4, 0.6, 0.72):
        th, d, dd = g.jib_angle(y)
        h = 1e-4
        ref = kin.jib_angle_rad(tj71f72, [y - h, y, y + h])  # the vectorised reference, independently
        assert d == pytest.approx((ref[2] - ref[0]) / (2 * h), rel=1e-6)
        assert dd == pytest.approx((ref[2] - 2 * ref[1] + ref[0]) / h**2, rel=1e-4, abs=1e-4)


def test_static_moment_balance_is_eq_3_29(tj71f72):
    """With no motion the moment is sum m g (x_cm - x_J1) (eq. 3.29)."""
    g = ScalarGeometry.from_crane(tj71f72)
    x, y, s = 0.4, 0.5, 0.3
    booms, lever = g.moment_terms_about_j1(x, y, s)
    p = kin.pose(tj71f72, x, y, s)
    x1 = p.j1[0]
    ref = G_M_S2 * (tj71f72.lift_boom.mass_kg * (p.cm1[0] - x1) + tj71f72.jib_boom.mass_kg * (p.cm2[0] - x1)
                    + tj71f72.extension.mass_kg * (p.cm3[0] - x1))
    assert booms == pytest.approx(ref, rel=1e-12)
    assert lever == pytest.approx(G_M_S2 * (p.j5[0] - x1), rel=1e-12)


def test_newton_euler_against_numerically_differentiated_trajectory(tj71f72):
    """Independent check: angular-momentum rate about J1 from finite differences of kinematics.pose."""
    c = tj71f72
    g = ScalarGeometry.from_crane(c)
    t = np.linspace(0.0, 1.0, 2001)
    dt = t[1] - t[0]
    X = 0.35 + 0.1 * np.sin(2.0 * t)
    Y = 0.40 + 0.15 * np.sin(3.0 * t + 0.3)
    S = 0.5 + 0.3 * np.sin(1.5 * t)
    p = kin.pose(c, X, Y, S)
    j1 = p.j1[0]
    bodies = [(p.cm1, c.lift_boom.mass_kg, c.lift_boom.inertia_kg_m2, p.lift_angle_rad),
              (p.cm2, c.jib_boom.mass_kg, c.jib_boom.inertia_kg_m2, p.jib_absolute_angle_rad),
              (p.cm3, c.extension.mass_kg, c.extension.inertia_kg_m2, p.jib_absolute_angle_rad)]
    i = 1000
    ref = 0.0
    for r, m, inertia, th in bodies:
        a = (r[i + 1] - 2 * r[i] + r[i - 1]) / dt**2
        alpha = (th[i + 1] - 2 * th[i] + th[i - 1]) / dt**2
        rr = r[i] - j1
        ref += inertia * alpha + m * (rr[0] * (a[1] + G_M_S2) - rr[1] * a[0])
    d = lambda z: (z[i + 1] - z[i - 1]) / (2 * dt)  # noqa: E731
    dd = lambda z: (z[i + 1] - 2 * z[i] + z[i - 1]) / dt**2  # noqa: E731
    booms, lever = g.moment_terms_about_j1(X[i], Y[i], S[i], d(X), d(Y), d(S), dd(X), dd(Y), dd(S))
    a5 = (p.j5[i + 1] - 2 * p.j5[i] + p.j5[i - 1]) / dt**2
    r5 = p.j5[i] - j1
    assert booms == pytest.approx(ref, rel=1e-5)
    assert lever == pytest.approx(r5[0] * (a5[1] + G_M_S2) - r5[1] * a5[0], rel=1e-5)
    # the dynamic part is not negligible on this trajectory (else the test could not fail)
    static_booms, _ = g.moment_terms_about_j1(X[i], Y[i], S[i])
    assert abs(booms - static_booms) > 1e-3 * abs(static_booms)
