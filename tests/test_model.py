"""Verification of the Exudyn model building blocks (freqmap.model.build) against independent answers."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from freqmap.model import linearize_model, modal_analysis, solve_static
from freqmap.model.build import (
    CantileverModel,
    CraneModel,
    CylinderArmModel,
    Fidelity,
    OperatingPoint,
    chamber_pressures_pa,
    hydraulic_stiffness_n_m,
)
from freqmap.variants import available_cranes, load_crane
from freqmap.variants import kinematics as kin


# --------------------------------------------------------------------------------------------------
# Cantilever with tip mass: Euler-Bernoulli
# --------------------------------------------------------------------------------------------------
def euler_bernoulli_f1(length, ei, mu, m_tip):
    """First bending frequency [Hz] of a clamped-free beam with a tip mass (characteristic equation)."""
    r = m_tip / (mu * length)

    def char(bl):
        return 1 + math.cos(bl) * math.cosh(bl) + r * bl * (math.cos(bl) * math.sinh(bl) - math.sin(bl) * math.cosh(bl))

    bl = brentq(char, 0.1, 1.875104 + 1e-3)
    return (bl / length) ** 2 * math.sqrt(ei / mu) / (2 * math.pi)


CANT = dict(length_m=3.5, ei_n_m2=2.2e7, ea_n=1.7e9, mass_per_length_kg_m=63.0, tip_mass_kg=400.0)


def _cantilever_f1(n):
    m = CantileverModel(**CANT, n_elements=n)
    return modal_analysis(m, n_modes=3, damped=False)["f1_hz"]


def test_cantilever_tip_mass_matches_euler_bernoulli():
    ref = euler_bernoulli_f1(CANT["length_m"], CANT["ei_n_m2"], CANT["mass_per_length_kg_m"], CANT["tip_mass_kg"])
    f = _cantilever_f1(4)
    err = abs(f / ref - 1)
    print(f"cantilever: EB {ref:.6f} Hz, ANCF 4 el {f:.6f} Hz, error {err:.2e}")
    assert err < 1e-3


def test_cantilever_mesh_convergence():
    ref = euler_bernoulli_f1(CANT["length_m"], CANT["ei_n_m2"], CANT["mass_per_length_kg_m"], 0.0)
    m0 = dict(CANT, tip_mass_kg=0.0)
    errs = []
    for n in (1, 2, 4, 8):
        f = modal_analysis(CantileverModel(**m0, n_elements=n), n_modes=3, damped=False)["f1_hz"]
        errs.append(abs(f / ref - 1))
    print("cantilever (no tip mass) relative error for 1, 2, 4, 8 elements:", [f"{e:.2e}" for e in errs])
    assert all(b < a for a, b in zip(errs[:-1], errs[1:], strict=True) if a > 1e-9)
    assert errs[-1] < 1e-5


# --------------------------------------------------------------------------------------------------
# One closed-valve cylinder on a rigid arm: hand calculation
# --------------------------------------------------------------------------------------------------
def test_single_cylinder_arm_frequency_and_pressure(tj71f72):
    cyl, hyd = tj71f72.lift_cylinder, tj71f72.hydraulics
    stroke, a, r, m, mu = 0.3, 3.0, 0.6, 500.0, 10.0
    model = CylinderArmModel(cyl, hyd, stroke, arm_length_m=a, cylinder_pin_m=r, mass_kg=m,
                             arm_mass_per_length_kg_m=mu)
    solve_static(model)
    ma = modal_analysis(model, n_modes=2, damped=False)
    # hand calculation, independent of the model code: eq. 3.4 for both chambers
    a1 = math.pi / 4 * cyl.bore_diameter_m**2
    a2 = math.pi / 4 * (cyl.bore_diameter_m**2 - cyl.rod_diameter_m**2)
    v1 = a1 * stroke + cyl.dead_volume_piston_m3
    v2 = a2 * (cyl.stroke_max_m - stroke) + cyl.dead_volume_rod_m3
    k = hyd.beta_eff_pa * (a1**2 / v1 + a2**2 / v2)
    j = m * a**2 + mu * a**3 / 3  # about the pivot
    f_hand = math.sqrt(k * r**2 / j) / (2 * math.pi)
    print(f"cylinder arm: k = {k:.4e} N/m, hand {f_hand:.5f} Hz, model {ma['f1_hz']:.5f} Hz")
    assert hydraulic_stiffness_n_m(cyl, hyd, stroke) == pytest.approx(k, rel=1e-12)
    assert ma["f1_hz"] == pytest.approx(f_hand, rel=1e-3)
    # static chamber pressure = load moment / (moment arm * area), p2 = return (0)
    moment = 9.81 * (m * a + mu * a**2 / 2)
    push = -model.spring_tension_n("cylinder")
    p1, p2 = chamber_pressures_pa(cyl, push)
    assert p1 == pytest.approx(moment / (r * a1), rel=1e-4)
    assert p2 == 0.0


def test_trapped_chamber_options(tj71f72):
    from freqmap.variants import replace_figure

    cyl = tj71f72.lift_cylinder
    kb = hydraulic_stiffness_n_m(cyl, tj71f72.hydraulics, 0.3)
    kp = hydraulic_stiffness_n_m(cyl, replace_figure(tj71f72, "hydraulics.trapped_chambers", "piston").hydraulics, 0.3)
    kr = hydraulic_stiffness_n_m(cyl, replace_figure(tj71f72, "hydraulics.trapped_chambers", "rod").hydraulics, 0.3)
    assert kb == pytest.approx(kp + kr, rel=1e-12)
    assert kp > kr > 0


def test_pulling_force_pressure_split(tj71f72):
    cyl = tj71f72.jib_cylinder
    p1, p2 = chamber_pressures_pa(cyl, -10_000.0)
    assert p1 == 0.0 and p2 == pytest.approx(10_000.0 / cyl.rod_side_area_m2)


# --------------------------------------------------------------------------------------------------
# Crane model: mass bookkeeping, static balance, re-pose, discretisation
# --------------------------------------------------------------------------------------------------
def test_mass_cm_and_inertia_bookkeeping(tj71f72):
    m = CraneModel(tj71f72, point=OperatingPoint(0.33, 0.323, 0.0, 300.0))
    c = tj71f72
    expected = (c.pillar.mass_kg + c.lift_boom.mass_kg + c.jib_boom.mass_kg + c.extension.mass_kg + 300.0
                + c.four_bar.link_mass_kg + c.four_bar.coupler_mass_kg)
    assert m.total_mass_kg() == pytest.approx(expected, rel=1e-9)
    rep = m.mass_report()
    for b in ("lift_boom", "jib_boom", "extension"):
        assert np.allclose(rep[b]["cm_model_m"], rep[b]["cm_target_m"], atol=1e-9), b
    # Izz matched where the distributed part leaves room (lift boom, jib); the extension's beam alone
    # already exceeds the file's Izz (reported, not hidden)
    assert rep["lift_boom"]["izz_model_kg_m2"] == pytest.approx(c.lift_boom.inertia_kg_m2, rel=1e-6)
    assert rep["jib_boom"]["izz_model_kg_m2"] == pytest.approx(c.jib_boom.inertia_kg_m2, rel=1e-6)
    print("extension Izz model/target:", rep["extension"]["izz_model_kg_m2"], rep["extension"]["izz_target_kg_m2"])


@pytest.mark.parametrize("x,y,mass", [(0.185, 0.134, 0.0), (0.49, 0.59, 600.0), (0.61, 0.73, 800.0)])
def test_static_lift_cylinder_balances_gravity_moment(tj71f72, x, y, mass):
    c = tj71f72
    fid = Fidelity(boom_stiffness_factor=10.0, flexible_pillar=False)
    model = CraneModel(c, fid, OperatingPoint(x, y, 0.0, mass))
    r = linearize_model(model, n_modes=2, damped=False)
    p = kin.pose(c, x, y, 0.0)
    j1x = float(p.j1[0])
    g = 9.81
    m10 = model.mass_report()["lift_boom"]["j10_node_kg"]
    moment = g * ((c.lift_boom.mass_kg - m10) * (p.cm1[0] - j1x) + m10 * (p.j10[0] - j1x)
                  + c.jib_boom.mass_kg * (p.cm2[0] - j1x) + c.extension.mass_kg * (p.cm3[0] - j1x)
                  + mass * (p.j5[0] - j1x))
    arm = float(kin.lift_moment_arm_m(c, x))
    f_model = r.static_cylinder_forces_n["lift_cylinder"]
    print(f"X={x} Y={y} m={mass}: gravity moment/arm {moment / arm:.1f} N, model {f_model:.1f} N")
    assert f_model == pytest.approx(moment / arm, rel=5e-3)
    assert r.diagnostics["max_length_error_m"] < 1e-6
    # pressures follow from the forces by the stated split
    assert r.static_pressures_pa["lift_cylinder_p1_pa"] == pytest.approx(f_model / c.lift_cylinder.piston_area_m2)


def test_repose_equals_fresh_build(tj71f72):
    a = OperatingPoint(0.2, 0.15, 0.0, 0.0)
    b = OperatingPoint(0.55, 0.6, 0.0, 500.0)
    model = CraneModel(tj71f72, point=a)
    linearize_model(model, damped=False)
    model.set_point(b)
    r1 = linearize_model(model, damped=False)
    assert model.n_builds == 1
    r2 = linearize_model(CraneModel(tj71f72, point=b), damped=False)
    f1, f2 = np.array(r1.frequencies_hz), np.array(r2.frequencies_hz)
    print("re-pose vs fresh max relative difference:", np.max(np.abs(f1 / f2 - 1)))
    assert np.allclose(f1, f2, rtol=1e-9, atol=0)
    # extension change rebuilds and still agrees
    c = OperatingPoint(0.33, 0.3, 0.8, 200.0)
    model.set_point(c)
    r3 = linearize_model(model, damped=False)
    r4 = linearize_model(CraneModel(tj71f72, point=c), damped=False)
    assert np.allclose(r3.frequencies_hz, r4.frequencies_hz, rtol=1e-9, atol=0)


def test_crane_mesh_convergence_and_offsets_inside_members(tj71f72):
    """f1 converges with elements per boom; every marker lies inside its element (no extrapolation)."""
    pt = OperatingPoint(0.33, 0.323, 0.8, 400.0)
    fs = {}
    for n in (1, 2, 4, 8):
        fs[n] = linearize_model(CraneModel(tj71f72, Fidelity(elements_per_boom=n), pt), damped=False).f1_hz
    print("TJ71F72 f1 [Hz] vs elements per boom:", {k: round(v, 6) for k, v in fs.items()})
    d = [abs(fs[n] / fs[8] - 1) for n in (1, 2, 4)]
    assert d[1] < 2e-3 and d[2] <= d[1] + 1e-6
    model = CraneModel(tj71f72, Fidelity(elements_per_boom=8), pt)
    import exudyn as exu

    for beam in model.beams.values():
        assert np.all(np.diff(beam.s_nodes) > 0)
    for i in range(model.mbs.systemData.NumberOfMarkers()):
        mk = model.mbs.GetMarker(i)
        if mk["markerType"] == "BodyPosition":
            le = model.mbs.GetObjectParameter(mk["bodyNumber"], "length") \
                if "length" in model.mbs.GetObject(mk["bodyNumber"]) else None
            if le is not None:
                assert -1e-9 <= mk["localPosition"][0] <= le + 1e-9
    assert exu is not None


def test_joint_spring_stiffness_effect_is_small(tj71f72):
    """The stiff springs standing for rigid link/coupler/lump attachments change f1 by < 0.2 %."""
    pt = OperatingPoint(0.33, 0.323, 0.0, 400.0)
    f_a = linearize_model(CraneModel(tj71f72, Fidelity(), pt), damped=False).f1_hz
    f_b = linearize_model(CraneModel(tj71f72, Fidelity(rigid_stiffness_n_m=1e11, contact_stiffness_n_m=1e11), pt),
                          damped=False).f1_hz
    print(f"f1 with 1e10 N/m joints {f_a:.6f} Hz, 1e11 N/m {f_b:.6f} Hz")
    assert abs(f_a / f_b - 1) < 2e-3


def test_rear_pad_outside_jib_rejected(tj71f72):
    from freqmap.errors import ValidationError
    from freqmap.variants import replace_figure

    c = replace_figure(tj71f72, "extension.rear_bearing_from_tip_m", 0.5)
    with pytest.raises(ValidationError, match="rear slide pad"):
        CraneModel(c, point=OperatingPoint(0.33, 0.3, 0.5, 0.0))


def test_every_variant_builds():
    for name in available_cranes():
        c = load_crane(name)
        m = CraneModel(c)
        assert m.n_ode2() > 40


def test_repose_and_reset_are_bit_identical_to_fresh_builds(tj71f72):
    """Every static solve starts from the commanded pose with a rigid-body preload: a re-posed (and a reset)
    model reproduces a fresh build exactly, whatever it computed before (the sweep's resume relies on it)."""
    pts = [OperatingPoint(0.2, 0.15, 0.0, 0.0), OperatingPoint(0.55, 0.6, 0.0, 500.0),
           OperatingPoint(0.33, 0.417, 0.0, 800.0), OperatingPoint(0.61, 0.134, 0.0, 200.0)]
    model = CraneModel(tj71f72, point=pts[-1])
    linearize_model(model, n_modes=8)
    for i, p in enumerate(pts):
        model.set_point(p)
        if i == 2:
            model.reset()
        r1 = linearize_model(model, n_modes=8)
        r2 = linearize_model(CraneModel(tj71f72, point=p), n_modes=8)
        assert r1.frequencies_hz == r2.frequencies_hz and r1.damping_ratios == r2.damping_ratios, p
        assert r1.mode_label == r2.mode_label and np.array_equal(r1.mode_shapes, r2.mode_shapes), p
        assert r1.static_cylinder_forces_n == r2.static_cylinder_forces_n, p
    assert model.n_builds == 1


def test_static_tension_estimate_is_close_to_the_solved_forces():
    """The rigid-body preload estimate (moment balances about J1/J2, J10 node balance) is within 2 % (+200 N)."""
    for name in available_cranes():
        c = load_crane(name)
        (lx, hx), (ly, hy) = c.lift_cylinder.stroke_range_m, c.jib_cylinder.stroke_range_m
        m = CraneModel(c)
        for x, y, mass in ((lx, hy, 0.0), (hx, ly, c.tip.tip_mass_range_kg[1]), (0.5 * (lx + hx), 0.5 * (ly + hy), 300.0)):
            m.set_point(OperatingPoint(x, y, 0.0, mass))
            est = m.static_tension_estimate_n()
            solve_static(m)
            for cyl in ("lift_cylinder", "jib_cylinder"):
                t = m.spring_tension_n(cyl)
                assert abs(est[cyl] - t) <= 0.02 * abs(t) + 200.0, (name, x, y, mass, cyl, est[cyl], t)


@pytest.mark.parametrize("name", available_cranes())
def test_reposed_reference_pose_matches_the_kinematics(name):
    """After every re-pose the model's reference cylinder lengths equal min length + stroke (the check a
    build runs; re-posing skips it for speed, so it is run here over each variant's stroke grid)."""
    c = load_crane(name)
    (lx, hx), (ly, hy) = c.lift_cylinder.stroke_range_m, c.jib_cylinder.stroke_range_m
    model = CraneModel(c, point=OperatingPoint(lx, ly, 0.0, 0.0))
    for x in np.linspace(lx, hx, 4):
        for y in np.linspace(ly, hy, 4):
            model.set_point(OperatingPoint(float(x), float(y), 0.0, 100.0))
            model.check_reference_pose(tol_m=1e-9)
    assert model.n_builds == 1
