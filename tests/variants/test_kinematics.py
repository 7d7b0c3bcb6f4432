"""Kinematics: Appendix A angle table, round trips, link-length invariants, moment arm by virtual work."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from freqmap.errors import ValidationError
from freqmap.variants import kinematics as kin
from freqmap.variants import load_crane

# thesis Appendix A, TJ71F72 (and TJ71F100): strokes and the angles they are labelled with
APPX_A_LIFT = ([0.185, 0.33, 0.49, 0.61], [-25.0, 0.0, 25.0, 45.0])
APPX_A_JIB = ([0.134, 0.323, 0.417, 0.59, 0.73], [-15.0, -45.0, -60.0, -90.0, -120.0])
CRANES = ["patu655", "tj71f100", "tj71f72"]


@pytest.mark.parametrize("name", ["tj71f72", "tj71f100"])
def test_appendix_a_lift_angles_within_5_deg(name):
    c = load_crane(name)
    x, ref = APPX_A_LIFT
    dev = np.degrees(kin.lift_angle_rad(c, x)) - ref
    print(f"\n{name} lift-angle deviation from Appendix A [deg]:", np.round(dev, 2))
    assert np.all(np.abs(dev) < 5.0)


@pytest.mark.parametrize("name", ["tj71f72", "tj71f100"])
def test_appendix_a_jib_angles_within_10_deg(name):
    c = load_crane(name)
    y, ref = APPX_A_JIB
    dev = np.degrees(kin.jib_angle_rad(c, y)) - ref
    print(f"\n{name} jib-angle deviation from Appendix A [deg]:", np.round(dev, 2))
    print(f"{name} jib angle at Y = 0.54 m (section 4.3 says -90 deg):",
          round(float(np.degrees(kin.jib_angle_rad(c, 0.54))), 1))
    assert np.all(np.abs(dev) < 10.0)


def test_printed_geometry_is_what_the_corrections_fix(tj71f72):
    """The corrections are needed: with the printed figures the Appendix A angles are far off."""
    from freqmap.variants import replace_figure

    printed = replace_figure(tj71f72, "pillar.lift_cylinder_pin_m", (0.192, 0.6))
    printed = replace_figure(printed, "jib_cylinder.min_length_m", 1.134)
    dev_lift = np.degrees(kin.lift_angle_rad(printed, APPX_A_LIFT[0])) - APPX_A_LIFT[1]
    dev_jib = np.degrees(kin.jib_angle_rad(printed, APPX_A_JIB[0])) - APPX_A_JIB[1]
    assert np.min(dev_lift) > 20.0
    assert np.max(np.abs(dev_jib)) > 15.0
    # ... and section 4.3's "90 deg at Y = 0.54 m" holds for the printed jib cylinder
    assert abs(np.degrees(kin.jib_angle_rad(printed, 0.54)) + 90.0) < 2.0


@pytest.mark.parametrize("name", CRANES)
def test_round_trip_angle_stroke_1e9(name):
    c = load_crane(name)
    x = np.linspace(*c.lift_cylinder.stroke_range_m, 41)
    y = np.linspace(*c.jib_cylinder.stroke_range_m, 41)
    assert_allclose(kin.lift_stroke_from_angle_m(c, kin.lift_angle_rad(c, x)), x, atol=1e-9)
    assert_allclose(kin.jib_stroke_from_angle_m(c, kin.jib_angle_rad(c, y)), y, atol=1e-9)
    th1 = kin.lift_angle_rad(c, x)
    assert_allclose(kin.lift_angle_rad(c, kin.lift_stroke_from_angle_m(c, th1)), th1, atol=1e-9)
    th2 = kin.jib_angle_rad(c, y)
    assert_allclose(kin.jib_angle_rad(c, kin.jib_stroke_from_angle_m(c, th2)), th2, atol=1e-9)


@settings(max_examples=60, deadline=None)
@given(fx=st.floats(0, 1), fy=st.floats(0, 1), fe=st.floats(0, 1), name=st.sampled_from(CRANES))
def test_link_lengths_preserved_by_every_pose(fx, fy, fe, name):
    c = _CACHE.setdefault(name, load_crane(name))
    lx, hx = c.lift_cylinder.stroke_range_m
    ly, hy = c.jib_cylinder.stroke_range_m
    le, he = c.extension.extension_range_m
    x, y, s = lx + fx * (hx - lx), ly + fy * (hy - ly), le + fe * (he - le)
    p = kin.pose(c, x, y, s)
    d = lambda a, b: float(np.hypot(*(a - b)))  # noqa: E731
    lb, jb = c.lift_boom, c.jib_boom
    assert d(p.j6, p.j7) == pytest.approx(c.lift_cylinder.min_length_m + x, abs=1e-9)
    assert d(p.j9, p.j10) == pytest.approx(c.jib_cylinder.min_length_m + y, abs=1e-9)
    assert d(p.j8, p.j10) == pytest.approx(c.four_bar.link_length_m, abs=1e-9)
    assert d(p.j10, p.j3) == pytest.approx(c.four_bar.coupler_length_m, abs=1e-9)
    assert d(p.j1, p.j2) == pytest.approx(np.hypot(*lb.jib_pin_m), abs=1e-12)
    assert d(p.j1, p.j9) == pytest.approx(np.hypot(*lb.jib_cylinder_pin_m), abs=1e-12)
    assert d(p.j2, p.j3) == pytest.approx(np.hypot(*jb.link_pin_m), abs=1e-12)
    assert d(p.j2, p.j4) == pytest.approx(np.hypot(*jb.extension_base_m), abs=1e-12)
    # the tip moves along the jib axis by exactly the extension
    p0 = kin.pose(c, x, y, le)
    assert d(p.j5, p0.j5) == pytest.approx(s - le, abs=1e-12)


_CACHE: dict = {}


@pytest.mark.parametrize("name", CRANES)
def test_moment_arm_equals_stroke_rate_virtual_work(name):
    """Independent check: arm = d(cylinder length)/d(theta_1), by central differences."""
    c = load_crane(name)
    x = np.linspace(*c.lift_cylinder.stroke_range_m, 9)
    th = kin.lift_angle_rad(c, x)
    h = 1e-6
    rate = (kin.lift_stroke_from_angle_m(c, th + h) - kin.lift_stroke_from_angle_m(c, th - h)) / (2 * h)
    assert_allclose(kin.lift_moment_arm_m(c, x), rate, rtol=1e-6)
    beta = kin.lift_transmission_angle_rad(c, x)
    l17 = np.hypot(*c.lift_boom.lift_cylinder_pin_m)
    assert_allclose(kin.lift_moment_arm_m(c, x), l17 * np.sin(beta), rtol=1e-12)
    print(f"\n{name}: beta over the lift range [deg]:", np.round(np.degrees(beta), 1))


def test_lift_angle_increases_with_stroke_and_jib_angle_decreases(tj71f72):
    x = np.linspace(*tj71f72.lift_cylinder.stroke_range_m, 50)
    y = np.linspace(*tj71f72.jib_cylinder.stroke_range_m, 50)
    assert np.all(np.diff(kin.lift_angle_rad(tj71f72, x)) > 0)
    assert np.all(np.diff(kin.jib_angle_rad(tj71f72, y)) < 0)


def test_vectorised_shapes_broadcast(tj71f72):
    x = np.array([[0.2], [0.4]])
    y = np.array([0.2, 0.4, 0.6])
    p = kin.pose(tj71f72, x, y, 0.0)
    assert p.j5.shape == (2, 3, 2)
    single = kin.pose(tj71f72, 0.4, 0.6, 0.0)
    assert_allclose(p.j5[1, 2], single.j5, rtol=0, atol=1e-14)


def test_workspace_check_rules(tj71f72):
    ok, reason = kin.workspace_check(tj71f72, [0.3, 0.9, 0.3, 0.3, 0.3], [0.3, 0.3, 0.3, 0.73, 0.3],
                                     [0.0, 0.0, 0.5, 0.5, 2.0], [100, 100, 100, 100, 100])
    assert ok.tolist() == [True, False, True, False, False]
    assert "lift_stroke_m=0.9 outside [0.185, 0.61] m" in reason[1]
    assert "needs a jib angle in [-90, 0] deg" in reason[3]
    assert "extension_m=2 outside [0, 1.25] m" in reason[4]
    lo, hi = kin.extension_jib_stroke_range_m(tj71f72)
    tol = kin.EXTENSION_ANGLE_TOL_DEG
    assert np.degrees(kin.jib_angle_rad(tj71f72, hi)) == pytest.approx(-90.0 - tol, abs=1e-9)
    assert np.degrees(kin.jib_angle_rad(tj71f72, lo)) == pytest.approx(0.0 + tol, abs=1e-9)
    # Appendix A's "-90 deg" stroke allows extension; a stroke just past the tolerance does not
    assert kin.workspace_check(tj71f72, 0.33, 0.59, 0.5)[0]
    assert not kin.workspace_check(tj71f72, 0.33, hi + 1e-3, 0.5)[0]
    with pytest.raises(ValidationError, match="outside the workspace"):
        kin.require_in_workspace(tj71f72, 0.3, 0.3, 0.0, tip_mass_kg=5000.0)


def test_nonassemblable_four_bar_gives_nan(tj71f72):
    assert np.isnan(kin.jib_angle_rad(tj71f72, 5.0))
    ok, reason = kin.workspace_check(tj71f72, 0.3, 5.0)
    assert not ok and "outside" in reason.item()


def test_thesis_eq_3_53_arm_is_close_to_exact(tj71f72):
    """eq. 3.53 uses F sin(beta) (J7_x + 0.148); it is an approximation of the exact arm."""
    x = np.array(APPX_A_LIFT[0])
    p = kin.pose(tj71f72, x, 0.3)
    beta = kin.lift_transmission_angle_rad(tj71f72, x)
    approx = np.sin(beta) * (p.j7[..., 0] - p.j1[..., 0])
    exact = kin.lift_moment_arm_m(tj71f72, x)
    print("\neq. 3.53 arm / exact arm:", np.round(approx / exact, 3))
    assert np.all(np.abs(approx / exact - 1) < 0.5)
