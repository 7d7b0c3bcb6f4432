"""Validity at extension: s_E > 0 at a jib stroke outside the k_E interval (where the workspace rule allows no
extension) returns the s_E = 0 value, as before, and now sets ``clamped`` (FrequencyMap.last_clamped, the
mask, the Controller's flag). Before the fix all of these flags were False at such points."""

from __future__ import annotations

import numpy as np
import pytest

from freqmap.fit import coeffs_from_fit, fit_surface, read_eigendata
from freqmap.paths import REFERENCE_DIR
from freqmap.runtime import Controller, FrequencyMap
from freqmap.variants import load_crane

Y_EXT = (0.134, 0.59)  # k_E interval [m]; the jib-stroke box is [0.134, 0.73] m


@pytest.fixture(scope="module")
def fmap() -> FrequencyMap:
    res = fit_surface(read_eigendata(REFERENCE_DIR / "thesis_appendix_a.csv"), crane="tj71f72",
                      extension_jib_stroke_range_m=Y_EXT, extension_range_m=(0.0, 1.25))
    fm = FrequencyMap.from_dict(coeffs_from_fit(res, source_sha256="0" * 64))
    assert fm.ext_y == Y_EXT and fm.box["jib_stroke_m"] == (0.134, 0.73) and fm.k_e_hz_per_m == 0.15
    return fm


def test_extension_outside_the_k_e_interval_is_flagged_scalar(fmap):
    f0 = fmap.lowest_frequency_hz_scalar(0.4, 0.65, 400.0, 0.0)
    assert fmap.last_clamped is False
    f = fmap.lowest_frequency_hz_scalar(0.4, 0.65, 400.0, 0.8)
    assert fmap.last_clamped is True
    assert f == f0  # the s_E = 0 value, bit for bit: eq. 3.23 does not apply there
    # inside the interval: eq. 3.23 applies and the point is valid
    assert fmap.lowest_frequency_hz_scalar(0.4, 0.5, 400.0, 0.8) == pytest.approx(
        fmap.lowest_frequency_hz_scalar(0.4, 0.5, 400.0, 0.0) - 0.15 * 0.8, rel=1e-12)
    assert fmap.last_clamped is False
    # on the interval's edge the extension is allowed
    fmap.lowest_frequency_hz_scalar(0.4, Y_EXT[1], 400.0, 0.8)
    assert fmap.last_clamped is False


def test_extension_outside_the_k_e_interval_is_flagged_vector_and_raise(fmap):
    y = np.array([0.3, 0.59, 0.6, 0.7, 0.7, 0.9])
    s = np.array([0.8, 0.8, 0.8, 0.0, 1.0, 1.0])
    f, mask = fmap.lowest_frequency_hz(0.4, y, 400.0, s, return_mask=True)
    np.testing.assert_array_equal(mask, [False, False, True, False, True, True])
    np.testing.assert_array_equal(fmap.last_clamped, mask)
    assert f[2] == fmap.lowest_frequency_hz(0.4, 0.6, 400.0, 0.0)
    assert f[5] == fmap.lowest_frequency_hz(0.4, 0.73, 400.0, 0.0)  # jib clamped to the box, no extension term
    scalar = [fmap.lowest_frequency_hz_scalar(0.4, a, 400.0, b) for a, b in zip(y, s, strict=True)]
    np.testing.assert_allclose(scalar, f, rtol=1e-12, atol=0)
    assert fmap.lowest_frequency_hz(0.4, 0.6, 400.0, 0.8) == f[2] and fmap.last_clamped is True
    with pytest.raises(ValueError, match=r"extension_m = 0.8 at jib_stroke_m = 0.6: outside the validity box "
                                         r"\(extension allowed only for jib_stroke_m in \[0.134, 0.59\]\)"):
        fmap.lowest_frequency_hz(0.4, 0.6, 400.0, 0.8, out_of_box="raise")
    assert fmap.lowest_frequency_hz(0.4, 0.5, 400.0, 0.8, out_of_box="raise") > 0


def test_in_box_points_are_unflagged_and_unchanged(fmap):
    """Every point inside the box with the extension only where it is allowed: no flag; the same points with
    an extension at a jib stroke above the interval: flagged exactly there."""
    rng = np.random.default_rng(3)
    n = 4000
    x, m = rng.uniform(0.185, 0.61, n), rng.uniform(0.0, 800.0, n)
    y = rng.uniform(0.134, 0.73, n)
    s = np.where(y <= Y_EXT[1], rng.uniform(0.0, 1.25, n), 0.0)
    _, mask = fmap.lowest_frequency_hz(x, y, m, s, return_mask=True)
    assert not mask.any()
    s_bad = np.where(y > Y_EXT[1], 0.5, 0.0)
    _, mask = fmap.lowest_frequency_hz(x, y, m, s_bad, return_mask=True)
    np.testing.assert_array_equal(mask, y > Y_EXT[1])


def test_controller_flags_extension_outside_the_interval(fmap):
    for shaper in (None, "zvd"):
        ctl = Controller(fmap, load_crane("tj71f72"), 0.002, damping=False, shaper=shaper)
        assert not ctl.step(1.0, 0.0, 0.4, 0.5, 0.8, tip_mass_kg=400.0).clamped
        o = ctl.step(1.0, 0.0, 0.4, 0.65, 0.8, tip_mass_kg=400.0)
        assert o.clamped and not o.bad_sample
        assert o.f1_hz == fmap.lowest_frequency_hz_scalar(0.4, 0.65, 400.0, 0.0)
        assert not ctl.step(1.0, 0.0, 0.4, 0.65, 0.0, tip_mass_kg=400.0).clamped
