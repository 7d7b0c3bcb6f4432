"""The 3D model's hybrid tangent stiffness (Exudyn's analytic Jacobian, central differences only in the lug
nodes' angle columns) against the tangent by differences of every column (freqmap.model.spatial.modes)."""

from __future__ import annotations

import numpy as np
import pytest

from freqmap.errors import ValidationError
from freqmap.model import OperatingPoint, SpatialCraneModel
from freqmap.model.analysis.statics import solve_static
from freqmap.model.spatial.modes import linearize_spatial, spatial_matrices
from freqmap.variants import available_cranes, load_crane
from freqmap.variants import kinematics as kin

#: Largest relative difference of f_vertical and f_lateral between the hybrid and the full-FD tangent.
FREQ_REL_TOL = 1e-6


def _random_points(crane, n: int, seed: int) -> list[tuple[OperatingPoint, float]]:
    """``n`` uniform random points of the workspace (extension included) with random slew angles [deg]."""
    rng = np.random.default_rng(seed)
    (lx, hx), (ly, hy) = crane.lift_cylinder.stroke_range_m, crane.jib_cylinder.stroke_range_m
    (le, he), (lm, hm) = crane.extension.extension_range_m, crane.tip.tip_mass_range_kg
    lo_psi, hi_psi = crane.slew.slew_angle_range_deg
    out = []
    while len(out) < n:
        pt = OperatingPoint(float(rng.uniform(lx, hx)), float(rng.uniform(ly, hy)), float(rng.uniform(le, he)),
                            float(rng.uniform(lm, hm)))
        psi = float(rng.uniform(max(lo_psi, -60.0), min(hi_psi, 60.0)))
        try:
            kin.require_in_workspace(crane, pt.lift_stroke_m, pt.jib_stroke_m, pt.extension_m, pt.tip_mass_kg)
        except ValidationError:
            continue
        out.append((pt, psi))
    return out


@pytest.mark.parametrize("name", available_cranes())
def test_hybrid_tangent_gives_the_frequencies_of_the_full_difference_tangent(name):
    crane = load_crane(name)
    points = _random_points(crane, 30, seed=18)
    model = SpatialCraneModel(crane, None, points[0][0], points[0][1])
    worst = {"vertical": 0.0, "lateral": 0.0}
    for pt, psi in points:
        model.set_point(pt, psi)
        fd = linearize_spatial(model, n_modes=2, tangent="fd")
        hy = linearize_spatial(model, n_modes=2)
        for fam, a, b in (("vertical", fd.f_vertical_hz, hy.f_vertical_hz),
                          ("lateral", fd.f_lateral_hz, hy.f_lateral_hz)):
            worst[fam] = max(worst[fam], abs(b / a - 1))
        assert hy.vertical_label == fd.vertical_label and hy.lateral_label == fd.lateral_label
    print(f"{name}: largest |hybrid / fd - 1| over 30 points: f_vertical {worst['vertical']:.2e}, "
          f"f_lateral {worst['lateral']:.2e}")
    assert max(worst.values()) < FREQ_REL_TOL


def test_hybrid_tangent_takes_the_lug_columns_from_differences():
    # the hybrid equals the symmetrised matrix of differences of every column, entry by entry
    crane = load_crane("tj71f100-calibrated")
    model = SpatialCraneModel(crane, None, OperatingPoint(0.4, 0.5, 0.0, 500.0))
    solve_static(model)
    _m, k_fd, _n = spatial_matrices(model, "fd")
    _m, k_hy, _n = spatial_matrices(model, "hybrid")
    scale = float(np.max(np.abs(k_fd)))
    cols = model.hybrid_columns
    assert len(cols) > 0 and np.allclose(k_hy, k_hy.T, rtol=0.0, atol=1e-12 * scale)
    assert float(np.max(np.abs(k_hy - k_fd))) < 1e-7 * scale
    with pytest.raises(ValueError, match="tangent"):
        spatial_matrices(model, "analytic")
