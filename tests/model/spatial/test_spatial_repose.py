"""Re-posing the 3D model (SpatialCraneModel.set_point on a built system) against fresh builds."""

from __future__ import annotations

import numpy as np
import pytest
from test_spatial_tangent import _random_points

from freqmap.model import OperatingPoint, SpatialCraneModel
from freqmap.model.spatial.modes import linearize_spatial
from freqmap.variants import available_cranes, load_crane

#: Largest relative difference of a re-posed model's frequencies and mode shapes from a fresh build's
#: (measured: none, the results are bit-identical).
REPOSE_REL_TOL = 1e-9


def _walk(crane, n_base: int) -> list[tuple[OperatingPoint, float]]:
    """Random base points (strokes, extension, slew angle), each with three tip masses, then the base points
    again with other masses and slew angles: as a sweep's inner loop over the tip mass, plus revisits."""
    base = _random_points(crane, n_base, seed=7)
    lo, hi = crane.tip.tip_mass_range_kg
    rng = np.random.default_rng(8)
    walk = []
    for rep in (0, 1):
        for p, psi in base:
            for _k in range(3 if rep == 0 else 1):
                walk.append((OperatingPoint(p.lift_stroke_m, p.jib_stroke_m, p.extension_m,
                                            float(rng.uniform(lo, hi))), psi if rep == 0 else -0.5 * psi))
    return walk


@pytest.mark.parametrize("name", available_cranes())
def test_reposed_model_equals_a_fresh_build_at_every_point(name):
    crane = load_crane(name)
    walk = _walk(crane, 5)
    model = SpatialCraneModel(crane, None, *walk[-1])
    builds0, identical = model.n_builds, 0
    for pt, psi in walk:
        model.set_point(pt, psi)
        a = linearize_spatial(model, n_modes=4)
        b = linearize_spatial(SpatialCraneModel(crane, None, pt, psi), n_modes=4)
        fa, fb = np.array([m["f_hz"] for m in a.modes]), np.array([m["f_hz"] for m in b.modes])
        assert fa.shape == fb.shape and np.allclose(fa, fb, rtol=REPOSE_REL_TOL, atol=0.0)
        scale = float(np.max(np.abs(b.mode_shapes)))
        assert np.allclose(a.mode_shapes, b.mode_shapes, rtol=0.0, atol=REPOSE_REL_TOL * scale)
        assert (a.vertical_label, a.lateral_label, a.k_slew_n_m_rad) == \
            (b.vertical_label, b.lateral_label, b.k_slew_n_m_rad)
        identical += int(np.array_equal(fa, fb) and np.array_equal(a.mode_shapes, b.mode_shapes))
    rebuilt = model.n_builds - builds0
    print(f"{name}: {len(walk)} points, {rebuilt} rebuilds, {identical} bit-identical to fresh builds")
    assert rebuilt <= 5  # at most one build per base point: the rest were re-posed (else this tests nothing)


def test_repose_off_rebuilds_every_point_and_changes_nothing():
    crane = load_crane("tj71f72-calibrated")
    walk = _walk(crane, 2)
    on, off = SpatialCraneModel(crane, None, *walk[0]), SpatialCraneModel(crane, None, *walk[0])
    off.repose = False
    n0 = off.n_builds
    for pt, psi in walk:
        on.set_point(pt, psi)
        off.set_point(pt, psi)
        a, b = linearize_spatial(on, n_modes=2), linearize_spatial(off, n_modes=2)
        assert (a.f_vertical_hz, a.f_lateral_hz) == (b.f_vertical_hz, b.f_lateral_hz)
    assert off.n_builds - n0 == len(walk)
