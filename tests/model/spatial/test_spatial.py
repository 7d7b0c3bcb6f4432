"""The 3D model (freqmap.model.spatial.model*): beams against Euler-Bernoulli and torsion theory, the slew drive's
stiffness, the rigid-boom slew mode, and the vertical family against the planar model on every variant."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from freqmap.errors import ValidationError
from freqmap.model import CraneModel, OperatingPoint, linearize_model, lowest_eigenpairs
from freqmap.model.spatial.model import SpatialCraneModel, _section
from freqmap.model.spatial.modes import linearize_spatial, spatial_energy_shares, spatial_matrices
from freqmap.model.spatial.reference import (
    SpatialCantileverModel,
    cantilever_tip_mass_hz,
    torsion_clamped_free_hz,
)
from freqmap.model.spatial.slew import slew_chamber_volumes_m3, slew_stiffness_n_m_rad
from freqmap.variants import available_cranes, load_crane
from freqmap.variants import kinematics as kin


def _modes(model, n=8):
    M, K, N = spatial_matrices(model)
    lam, V = lowest_eigenpairs(N @ K @ N.T, N @ M @ N.T, n)
    return M, N, lam, V


@pytest.mark.parametrize("n_el", [8, 16])
def test_cantilever_bending_both_planes_and_torsion_match_theory(n_el):
    # torsion inertia chosen so that the torsion mode lies among the lowest ones
    ei_in, ei_lat, gj, mu, rho_j, m_tip, length = 2.0e6, 1.0e6, 8.0e5, 30.0, 5.0, 50.0, 2.0
    model = SpatialCantileverModel(length, ei_in, ei_lat, gj, 1.0e9, mu, rho_j, m_tip, n_el)
    M, N, lam, V = _modes(model)
    q0 = np.zeros(M.shape[0])
    found = {}
    for j in range(len(lam)):
        phi = N.T @ V[:, j]
        sh = spatial_energy_shares(model, M, phi, lam[j], q0)
        # a cantilever keeps all its strain energy in the beam, and the parts add up to lambda / 2
        assert sh["strain"]["beam"] == pytest.approx(1.0, abs=1e-9)
        assert abs(sh["geometric"]) < 1e-6
        i0 = model.mbs.GetNodeODE2Index(model.beams["beam"].nodes[-1])
        tip = np.abs(phi[i0:i0 + 6])
        kind = ["x", "in", "lat", "tor", "rot_y", "rot_z"][int(np.argmax(tip))]
        found.setdefault(kind, math.sqrt(lam[j]) / (2 * math.pi))
    analytic = {"in": cantilever_tip_mass_hz(ei_in, mu, length, m_tip),
                "lat": cantilever_tip_mass_hz(ei_lat, mu, length, m_tip),
                "tor": torsion_clamped_free_hz(gj, rho_j, length)}
    for k, f_ref in analytic.items():
        print(f"{n_el} elements {k}: {found[k]:.5f} Hz vs analytic {f_ref:.5f} Hz ({found[k] / f_ref - 1:+.3%})")
        assert found[k] == pytest.approx(f_ref, rel=5e-3)


def test_slew_stiffness_formula_and_mid_stroke_is_softest():
    c = load_crane("tj71f72")
    s, beta = c.slew, c.hydraulics.beta_eff_pa
    a1 = math.pi / 4 * s.bore_diameter_m ** 2
    v = a1 * s.stroke_max_m / 2 + s.dead_volume_piston_m3
    hand = beta * a1 ** 2 * s.lever_radius_m ** 2 * (2 / v)  # k = beta A1^2 r^2 (1/V1 + 1/V2), piston chambers
    k0 = slew_stiffness_n_m_rad(s, c.hydraulics, 0.0)
    assert k0 == pytest.approx(hand, rel=1e-12)
    assert k0 == pytest.approx(9.5e5, rel=0.01)  # the feasibility study's figure
    ks = [slew_stiffness_n_m_rad(s, c.hydraulics, math.radians(d)) for d in (-60, -30, 0, 30, 60)]
    assert min(ks) == ks[2] and ks[0] == pytest.approx(ks[4], rel=1e-12)
    (v1a, _), (v1b, _) = slew_chamber_volumes_m3(s, math.radians(30))
    assert v1a - v1b == pytest.approx(2 * a1 * s.lever_radius_m * math.radians(30), rel=1e-12)
    both = dataclasses.replace(s, trapped_chambers="both")
    assert slew_stiffness_n_m_rad(both, c.hydraulics, 0.0) > k0
    with pytest.raises(ValidationError, match="slew_angle_range_deg"):
        slew_stiffness_n_m_rad(s, c.hydraulics, math.radians(85))
    with pytest.raises(ValidationError, match="drive_type"):
        slew_stiffness_n_m_rad(dataclasses.replace(s, drive_type="chain"), c.hydraulics, 0.0)


def _yaw_inertia_kg_m2(model: SpatialCraneModel) -> float:
    """J about the pillar's vertical axis from the layout (beams, section inertias, point masses): an
    independent sum, not the model's mass matrix."""
    x0 = float(model.mbs.GetNodeOutput(model.beams["pillar"].nodes[0],
                                       __import__("exudyn").OutputVariableType.Position)[0])
    j = 0.0
    for name, beam in model.beams.items():
        _stiff, (rho_j, rho_y, _rz) = _section(model.crane, model.fidelity, name, beam,
                                              model.layout.lumps.get(name, []))
        for n0, n1 in zip(beam.nodes[:-1], beam.nodes[1:], strict=True):
            p0 = np.asarray(model.mbs.GetNodeParameter(n0, "referenceCoordinates"))
            p1 = np.asarray(model.mbs.GetNodeParameter(n1, "referenceCoordinates"))
            le = float(np.linalg.norm(p1[:3] - p0[:3]))
            a, b = p0[0] - x0, p1[0] - x0
            j += beam.mu * le * (a * a + a * b + b * b) / 3  # integral of mu x^2 along a straight element
            u = (p1[:3] - p0[:3]) / le
            j += le * (rho_j * u[1] ** 2 + rho_y * u[0] ** 2)  # section inertias about the vertical
    for obj in model.builder.mass_points.values():
        node = model.mbs.GetObjectParameter(obj, "nodeNumber")
        x = float(model.mbs.GetNodeParameter(node, "referenceCoordinates")[0]) - x0
        j += float(model.mbs.GetObjectParameter(obj, "mass")) * x * x
    return j


def test_rigid_boom_limit_of_the_slew_mode():
    c = load_crane("tj71f72")
    la = c.lateral
    stiff = {f.name: getattr(la, f.name) * 1e4 for f in dataclasses.fields(la)
             if f.name.endswith(("_lateral_ei_n_m2", "_torsion_gj_n_m2"))}
    rigid = dataclasses.replace(c, lateral=dataclasses.replace(la, base_roll_stiffness_n_m_rad=1e13, **stiff))
    pt = OperatingPoint(0.4, 0.45, 0.5, 300.0)
    model = SpatialCraneModel(rigid, None, pt, slew_angle_deg=20.0)
    r = linearize_spatial(model, n_modes=4)
    f_rigid = math.sqrt(model.k_slew_n_m_rad / _yaw_inertia_kg_m2(model)) / (2 * math.pi)
    print(f"rigid-boom slew mode {r.f_lateral_hz:.5f} Hz vs sqrt(k_slew/J_yaw)/2pi {f_rigid:.5f} Hz "
          f"({r.f_lateral_hz / f_rigid - 1:+.3%}), slew share {r.lateral_slew_share:.4f}")
    assert r.f_lateral_hz == pytest.approx(f_rigid, rel=0.01)
    assert r.lateral_slew_share > 0.98 and r.lateral_label == "lateral slew drive"


def _poses(c):
    (lx, hx), (ly, hy) = c.lift_cylinder.stroke_range_m, c.jib_cylinder.stroke_range_m
    mlo, mhi = c.tip.tip_mass_range_kg
    e_hi = c.extension.extension_range_m[1]
    for fx, fy, fe, fm in ((0.1, 0.1, 0.0, 0.0), (0.5, 0.5, 0.5, 0.5), (0.9, 0.9, 1.0, 1.0), (0.1, 0.9, 0.0, 1.0)):
        pt = OperatingPoint(lx + fx * (hx - lx), ly + fy * (hy - ly), fe * e_hi, mlo + fm * (mhi - mlo))
        try:
            kin.require_in_workspace(c, pt.lift_stroke_m, pt.jib_stroke_m, pt.extension_m, pt.tip_mass_kg)
        except ValidationError:
            pt = dataclasses.replace(pt, extension_m=0.0)
        yield pt


@pytest.mark.parametrize("name", available_cranes())
def test_vertical_family_matches_the_planar_model(name):
    c = load_crane(name)
    worst = 0.0
    for pt in _poses(c):
        f_planar = linearize_model(CraneModel(c, None, pt), n_modes=4, damped=False).f1_hz
        r = linearize_spatial(SpatialCraneModel(c, None, pt), n_modes=2)
        dev = r.f_vertical_hz / f_planar - 1
        worst = max(worst, abs(dev))
        # no zero-frequency modes: every mode up to the requested ones is a structural or spurious one
        assert all(m["kind"] != "rigid" for m in r.modes)
        assert r.diagnostics["family_coupling"] <= 1e-9
        print(f"{name} {pt}: planar {f_planar:.4f} Hz, 3D vertical {r.f_vertical_hz:.4f} Hz ({dev:+.3%}), "
              f"lateral {r.f_lateral_hz:.4f} Hz ({r.lateral_label}, slew share {r.lateral_slew_share:.2f})")
    assert worst < 5e-3


def test_families_and_labels():
    c = load_crane("tj71f72")
    r = linearize_spatial(SpatialCraneModel(c, None, OperatingPoint(0.33, 0.323, 0.0, 400.0)), n_modes=6)
    fams = {m["family"] for m in r.modes}
    assert fams == {"vertical", "lateral"}
    for m in r.modes:
        share = m["inplane_mass_share"]
        assert (share > 1 - 1e-9) if m["family"] == "vertical" else (share < 1e-9)
    assert r.f1_hz == min(r.f_vertical_hz, r.f_lateral_hz)
    assert r.f1_family == ("lateral" if r.f_lateral_hz < r.f_vertical_hz else "vertical")
    assert r.vertical_label.startswith("vertical ") and r.lateral_label.startswith("lateral ")
    d = r.to_dict()
    assert "mode_shapes" not in d and d["f_lateral_hz"] == r.f_lateral_hz


def test_slew_angle_enters_only_through_k_slew():
    c = load_crane("tj71f72")
    pt = OperatingPoint(0.33, 0.323, 0.0, 400.0)
    r0 = linearize_spatial(SpatialCraneModel(c, None, pt, slew_angle_deg=0.0), n_modes=2)
    r6 = linearize_spatial(SpatialCraneModel(c, None, pt, slew_angle_deg=60.0), n_modes=2)
    assert r6.k_slew_n_m_rad > r0.k_slew_n_m_rad
    assert r6.f_lateral_hz > r0.f_lateral_hz
    assert r6.f_vertical_hz == pytest.approx(r0.f_vertical_hz, rel=1e-9)


def test_variant_without_slew_section_is_refused():
    c = dataclasses.replace(load_crane("tj71f72"), slew=None)
    with pytest.raises(ValidationError, match=r"\[slew\]"):
        SpatialCraneModel(c)
