"""The crane model (freqmap.model.planar.build, beams, repose): mass bookkeeping, re-pose, discretisation."""

from __future__ import annotations

import numpy as np
import pytest

from freqmap.model import CraneModel, Fidelity, OperatingPoint, linearize_model
from freqmap.variants import available_cranes, load_crane


def test_mass_cm_and_inertia_bookkeeping(tj71f72):
    m = CraneModel(tj71f72, point=OperatingPoint(0.33, 0.323, 0.0, 300.0))
    c = tj71f72
    expected = (c.pillar.mass_kg + c.lift_boom.mass_kg + c.jib_boom.mass_kg + c.extension.mass_kg + 300.0
                + c.four_bar.link_mass_kg + c.four_bar.coupler_mass_kg)
    assert m.total_mass_kg() == pytest.approx(expected, rel=1e-9)
    rep = m.mass_report()
    for b in ("lift_boom", "jib_boom", "extension"):
        assert np.allclose(rep[b]["cm_model_m"], rep[b]["cm_target_m"], atol=1e-9), b
    # Izz matched on every boom: the extension's uniform beam alone would exceed the file's Izz, so its mass
    # per length is lowered (recorded); every variant: tests/model/planar/test_mass_bookkeeping.py
    assert rep["lift_boom"]["izz_model_kg_m2"] == pytest.approx(c.lift_boom.inertia_kg_m2, rel=1e-9)
    assert rep["jib_boom"]["izz_model_kg_m2"] == pytest.approx(c.jib_boom.inertia_kg_m2, rel=1e-9)
    assert rep["extension"]["izz_model_kg_m2"] == pytest.approx(c.extension.inertia_kg_m2, rel=1e-9)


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


@pytest.mark.parametrize("name", ["patu655", "tj71f100", "tj71f72"])
def test_no_sliver_elements(name):
    """No element shorter than MIN_GAP_FRACTION x L / n_min at any extension: a 0.8 mm element next to a
    lumped mass made the TJ71F100 static residual 970 N and lost its lowest mode (f1 1.34 -> 3.02 Hz)."""
    from freqmap.model.core.beams import MIN_GAP_FRACTION, crane_layout

    c = load_crane(name)
    fid = Fidelity()
    lo, hi = c.extension.extension_range_m
    for s_e in np.linspace(lo, hi, 41):
        for beam in crane_layout(c, fid, float(s_e)).beams.values():
            h = beam.length / beam.n_min
            assert np.min(np.diff(beam.s_nodes)) >= MIN_GAP_FRACTION * h * (1 - 1e-9), (beam.name, s_e)
    r = [linearize_model(CraneModel(c, point=OperatingPoint(0.185, 0.432, 0.0, m)), damped=False)
         for m in (850.0, 900.0)] if name == "tj71f100" else []
    if r:
        assert r[1].f1_hz < r[0].f1_hz and r[0].diagnostics["residual_n"] < 1.0


def test_planar_model_refuses_a_3d_fidelity(tj71f72):
    """A 3D fidelity must never silently build the planar model (build_model picks the class)."""
    from freqmap.errors import ValidationError
    from freqmap.model import CraneModel, Fidelity

    with pytest.raises(ValidationError, match="build_model"):
        CraneModel(tj71f72, Fidelity(dimension="3d"))
