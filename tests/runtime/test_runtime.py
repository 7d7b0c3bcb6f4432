"""Controller runtime (freqmap.runtime.frequency_map): import purity, scalar/vector agreement, clamping, guards."""

from __future__ import annotations

import copy
import doctest
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

import freqmap.runtime.frequency_map as frequency_map_module
from freqmap.fit import coeffs_from_fit, fit_surface, read_eigendata, save_coeffs, sha256_file
from freqmap.paths import REFERENCE_DIR
from freqmap.runtime import FrequencyMap

APPENDIX_A = REFERENCE_DIR / "thesis_appendix_a.csv"
FREQMAP = Path(sys.executable).parent / "freqmap"
FORBIDDEN = ["scipy", "pandas", "jsonschema", "exudyn", "matplotlib", "typer", "rich", "pyarrow"]


@pytest.fixture(scope="module")
def fits():
    t = read_eigendata(APPENDIX_A)
    out = {}
    for crane in ("patu655", "tj71f72", "tj71f100"):
        res = fit_surface(t, crane=crane, extension_jib_stroke_range_m=(0.2, 0.59), extension_range_m=(0.0, 1.5))
        out[crane] = (res, coeffs_from_fit(res, source_sha256=sha256_file(APPENDIX_A)))
    return out


@pytest.fixture(scope="module")
def fm(fits) -> FrequencyMap:
    return FrequencyMap.from_dict(fits["tj71f100"][1])


def test_import_purity(fits, tmp_path):
    p = save_coeffs(fits["patu655"][1], tmp_path / "c.json")
    code = (
        "import sys, freqmap.runtime.frequency_map as r\n"
        f"fm = r.FrequencyMap.load({str(p)!r}); fm.lowest_frequency_hz([0.1, 0.2], 0.3, 100.0)\n"
        f"bad = [m for m in {FORBIDDEN!r} if any(k == m or k.startswith(m + '.') for k in sys.modules)]\n"
        "print(','.join(bad))\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert r.stdout.strip() == "", f"runtime imported {r.stdout.strip()}"


def random_points(fm, n, seed=0, spread=0.3):
    rng = np.random.default_rng(seed)
    cols = []
    for k in ("lift_stroke_m", "jib_stroke_m", "tip_mass_kg", "extension_m"):
        lo, hi = fm.box[k]
        w = max(hi - lo, 1.0)
        cols.append(rng.uniform(lo - spread * w, hi + spread * w, n))
    return cols


@pytest.mark.parametrize("crane", ["patu655", "tj71f72", "tj71f100"])
def test_scalar_equals_vector(fits, crane):
    fm = FrequencyMap.from_dict(fits[crane][1])
    x, y, m, s = random_points(fm, 3000)
    fv, mask = fm.lowest_frequency_hz(x, y, m, s, return_mask=True)
    fs, cs = [], []
    for a, b, c, d in zip(x.tolist(), y.tolist(), m.tolist(), s.tolist(), strict=True):
        fs.append(fm.lowest_frequency_hz_scalar(a, b, c, d))
        cs.append(fm.last_clamped)
    assert_allclose(fs, fv, rtol=1e-12, atol=0)
    np.testing.assert_array_equal(cs, mask)
    assert 0 < mask.sum() < mask.size


def test_runtime_matches_fit_evaluation(fits):
    res, d = fits["tj71f72"]
    fm = FrequencyMap.from_dict(d)
    x, y, m, s = random_points(fm, 500, spread=0.0)
    assert_allclose(fm.lowest_frequency_hz(x, y, m, s), res.evaluate(x, y, m, s), rtol=1e-12)
    h = read_eigendata(APPENDIX_A).query("crane == 'tj71f72'")
    f = fm.lowest_frequency_hz(h.lift_stroke_m, h.jib_stroke_m, h.tip_mass_kg)
    r = f - h.f1_hz.to_numpy()
    assert_allclose([r.min(), r.max()], [res.diagnostics.overall.min_hz, res.diagnostics.overall.max_hz], atol=1e-12)


def test_clamping_mask_and_raise_mode(fm):
    f, mask = fm.lowest_frequency_hz([0.3, 0.3, 5.0], [0.4, 0.4, 0.4], [500.0, 5000.0, 500.0], return_mask=True)
    np.testing.assert_array_equal(mask, [False, True, True])
    np.testing.assert_array_equal(fm.last_clamped, mask)
    assert_allclose(f[1], fm.lowest_frequency_hz(0.3, 0.4, 1000.0), rtol=1e-15)
    assert_allclose(f[2], fm.lowest_frequency_hz(0.61, 0.4, 500.0), rtol=1e-15)
    assert isinstance(fm.lowest_frequency_hz(0.3, 0.4, 500.0), float) and fm.last_clamped is False
    with pytest.raises(ValueError, match=r"tip_mass_kg = 5000.0 outside the validity box \[300.0, 1000.0\]"):
        fm.lowest_frequency_hz([0.3, 0.3], 0.4, [500.0, 5000.0], out_of_box="raise")
    assert fm.lowest_frequency_hz(0.3, 0.4, 500.0, out_of_box="raise") > 0
    with pytest.raises(ValueError, match="out_of_box"):
        fm.lowest_frequency_hz(0.3, 0.4, 500.0, out_of_box="ignore")


def test_broadcasting_shapes(fm):
    f = fm.lowest_frequency_hz(np.linspace(0.2, 0.6, 4)[:, None], np.linspace(0.2, 0.7, 3)[None, :], 600.0)
    assert f.shape == (4, 3) and np.all(np.isfinite(f))


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_input_raises(fm, bad):
    with pytest.raises(ValueError, match="non-finite"):
        fm.lowest_frequency_hz([0.3, bad], 0.4, 500.0)
    with pytest.raises(ValueError, match="non-finite"):
        fm.lowest_frequency_hz_scalar(0.3, 0.4, 500.0, bad)
    with pytest.raises(ValueError, match="non-finite"):
        fm.lowest_frequency_hz_scalar(bad, 0.4, 500.0)


def test_extension_only_inside_jib_interval(fm):
    assert fm.k_e_hz_per_m == 0.15 and fm.ext_y == (0.2, 0.59)
    f0, f1 = fm.lowest_frequency_hz(0.3, 0.4, 600.0), fm.lowest_frequency_hz(0.3, 0.4, 600.0, 1.0)
    assert_allclose(f0 - f1, 0.15, atol=1e-12)  # eq. 3.23
    g0, g1 = fm.lowest_frequency_hz(0.3, 0.7, 600.0), fm.lowest_frequency_hz(0.3, 0.7, 600.0, 1.0)
    assert g0 == g1
    assert fm.lowest_frequency_hz_scalar(0.3, 0.7, 600.0, 1.0) == pytest.approx(g0, rel=1e-12)


def test_floor_at_f_min(fits):
    d = copy.deepcopy(fits["patu655"][1])
    body = d["maps"]["vertical"]
    body["coefficients"][0] = [v - 10.0 if j == 0 else v for j, v in enumerate(body["coefficients"][0])]
    fm = FrequencyMap.from_dict(d)
    f = fm.lowest_frequency_hz([0.1, 0.2], 0.3, 100.0)
    assert_allclose(f, fm.f_min_hz, rtol=0)
    assert fm.last_floored.all()
    assert fm.lowest_frequency_hz_scalar(0.1, 0.3, 100.0) == fm.f_min_hz and fm.last_floored is True


def test_filter_frequency(fm):
    f = fm.lowest_frequency_hz(0.3, 0.4, 600.0)
    assert_allclose(fm.filter_frequency_rad_s(0.3, 0.4, 600.0), 0.25 * 2 * np.pi * f, rtol=1e-15)
    assert_allclose(fm.filter_frequency_rad_s([0.3], 0.4, 600.0, tuning=0.3), [0.3 * 2 * np.pi * f], rtol=1e-15)
    with pytest.raises(ValueError, match="tuning"):
        fm.filter_frequency_rad_s(0.3, 0.4, 600.0, tuning=1.5)


def test_load_validation(fits, tmp_path):
    d = copy.deepcopy(fits["patu655"][1])
    d["schema_version"] = "4.0"
    p = tmp_path / "v4.json"
    p.write_text(json.dumps(d))
    with pytest.raises(ValueError, match=r"^schema_version: unsupported major version '4.0'; this freqmap reads 1.x, 2.x, 3.x$"):
        FrequencyMap.load(p)
    d = copy.deepcopy(fits["patu655"][1])
    del d["maps"]["vertical"]["f_min_hz"]
    with pytest.raises(ValueError, match="lacks field.*maps.vertical.f_min_hz"):
        FrequencyMap.from_dict(d)
    d = copy.deepcopy(fits["patu655"][1])
    d["maps"]["vertical"]["stage1_basis"]["terms"].pop()
    with pytest.raises(ValueError, match=r"^maps.vertical.coefficients\[0\]"):
        FrequencyMap.from_dict(d)


finite = st.floats(allow_nan=False, allow_infinity=False)


@settings(max_examples=300, deadline=None)
@given(finite, finite, finite, finite)
def test_property_finite_positive(fits_cache, x, y, m, s):
    for fm in fits_cache:
        f = fm.lowest_frequency_hz(x, y, m, s)
        assert math.isfinite(f) and f > 0
        fs = fm.lowest_frequency_hz_scalar(x, y, m, s)
        assert math.isfinite(fs) and fs > 0
        assert fs == pytest.approx(f, rel=1e-12)


@pytest.fixture(scope="module")
def fits_cache(fits):
    return [FrequencyMap.from_dict(d) for _, d in fits.values()]


def test_cli_eval_and_bench(fits, tmp_path):
    p = save_coeffs(fits["tj71f100"][1], tmp_path / "c.json")
    r = subprocess.run([str(FREQMAP), "eval", str(p), "--lift-stroke", "0.3", "--jib-stroke", "0.4", "--mass", "2000",
                        "--json"], capture_output=True, text=True, check=False)
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    fm = FrequencyMap.from_dict(fits["tj71f100"][1])
    assert out["clamped"] is True and out["f1_hz"] == fm.lowest_frequency_hz(0.3, 0.4, 1000.0)
    r = subprocess.run([str(FREQMAP), "eval", str(p), "--lift-stroke", "nan", "--jib-stroke", "0.4", "--mass", "1"],
                       capture_output=True, text=True, check=False)
    assert r.returncode == 2 and r.stderr.startswith("error: ") and "non-finite" in r.stderr
    r = subprocess.run([str(FREQMAP), "bench", "runtime", "--coeffs", str(p), "--n-scalar", "2000", "--n-vector",
                        "10000", "--repeats", "1", "--json"], capture_output=True, text=True, check=False)
    assert r.returncode == 0, r.stderr
    b = json.loads(r.stdout)
    print("\nbench (tiny, not a measurement):", b)
    assert b["scalar_us_per_call"] > 0 and b["vector_evals_per_s"] > 0  # figures only, no timing asserts


def test_lowest_frequency_hz_docstring_examples_run():
    """The eq. 3.22/3.23 examples in FrequencyMap.lowest_frequency_hz are executed (doctest)."""
    res = doctest.testmod(frequency_map_module, optionflags=doctest.NORMALIZE_WHITESPACE)
    assert res.attempted >= 5 and res.failed == 0


def test_moved_benchmark_names_the_new_path():
    with pytest.raises(ImportError, match=r"moved to freqmap\.bench\.runtime\.bench_filter_step"):
        from freqmap.runtime import bench_filter_step  # noqa: F401
