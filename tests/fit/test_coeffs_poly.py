"""Schema 3.0 polynomial maps: file, runtime (array, scalar, Horner form), C header, csv export, size.

The map is fitted in memory to a spring-mass surface (no sweep), so every check is against numbers computed
here independently: the polynomial's definition evaluated with numpy power by power.
"""

from __future__ import annotations

import json
import shutil
import subprocess

import numpy as np
import pandas as pd
import pytest
from numpy.testing import assert_allclose

from freqmap.errors import ValidationError
from freqmap.fit import coeffs_from_fits, export_c_header, fit_map, load_coeffs, lookup_table, save_coeffs
from freqmap.fit.c_header import operation_count
from freqmap.model import single_thread_blas
from freqmap.runtime import FrequencyMap
from freqmap.runtime.polynomial_map import horner_expression

BOX = {"lift_stroke_m": (0.185, 0.61), "jib_stroke_m": (0.134, 0.73), "tip_mass_kg": (0.0, 800.0),
       "extension_m": (0.0, 1.25)}


def _truth(x, y, m, s):
    return np.sqrt(4e5 * (1 + x - 0.6 * y**2 + 0.3 * x * y - 0.12 * s * (1 - y))) / (2 * np.pi * np.sqrt(300 + m))


@pytest.fixture(scope="module", params=["f-isqrt-d3322t5", "g-m-d3322t4"])
def poly_doc(request):
    rng = np.random.default_rng(5)
    n = 400
    x, y = rng.uniform(*BOX["lift_stroke_m"], n), rng.uniform(*BOX["jib_stroke_m"], n)
    m, s = rng.uniform(*BOX["tip_mass_kg"], n), rng.uniform(*BOX["extension_m"], n)
    s = np.where(y <= 0.59, s, 0.0)
    x[:4], y[:4], m[:4], s[:4] = [0.185, 0.61, 0.185, 0.61], [0.134, 0.73, 0.73, 0.134], [0, 800, 0, 800], [0, 0, 0, 1.25]
    t = pd.DataFrame({"crane": "tj71f72", "lift_stroke_m": x, "jib_stroke_m": y, "tip_mass_kg": m, "extension_m": s,
                      "f1_hz": _truth(x, y, m, s), "status": "ok"})
    with single_thread_blas():  # threaded BLAS on shared cores makes the small fits 20x slower
        fit, sel = fit_map(t, basis=request.param, extension_jib_stroke_range_m=(0.05, 0.59))
    d = coeffs_from_fits({"vertical": fit}, source_sha256="0" * 64)
    d["maps"]["vertical"]["basis_selection"] = sel.to_dict()
    return d


def _by_definition(p: dict, x, y, m, s):
    t = [x, y, m if p["mass_transform"] == "identity" else (m + p["m_offset_kg"]) ** -0.5, s]
    u = [(ti - c) / h for ti, c, h in zip(t, p["center"], p["half_range"], strict=True)]
    z = sum(c * np.prod([ui ** e for ui, e in zip(u, ex, strict=True)], axis=0)
            for ex, c in zip(p["exponents"], p["coefficients"], strict=True))
    return z if p["target"] == "f" else z ** -0.5


def test_schema_3_file_round_trip_and_size(poly_doc, tmp_path):
    path = save_coeffs(poly_doc, tmp_path / "c.json")
    assert path.stat().st_size <= 16_000
    back = load_coeffs(path)
    assert back == json.loads(path.read_text()) and back["schema_version"] == "3.0"
    assert back["maps"]["vertical"]["form"] == "polynomial"


def test_a_file_with_two_maps_of_the_largest_candidate_stays_under_16_kb(poly_doc, tmp_path):
    from freqmap.fit import MAP_BASES
    biggest = max((b for b in MAP_BASES.values() if b is not None), key=lambda b: len(b.exponents()))
    d = json.loads(json.dumps(poly_doc))
    body = d["maps"]["vertical"]
    p = body["polynomial"]
    p["exponents"] = [list(e) for e in biggest.exponents()]
    p["coefficients"] = [-0.123456789012345678 * (i % 3 == 0) + 1e-3 * 0.987654321 for i in range(len(p["exponents"]))]
    p["coefficients"][0] = 1.2345678901234567
    p["name"] = biggest.name
    body["validation"] = {"kind": "held-out scrambled Sobol set inside the workspace (never fitted)",
                          "convention": "x" * 60, "unsafe_side": "y" * 90, "count": 128, "seed": 24,
                          "errors": {k: -1.2345678901234567 if "min" in k else 1.2345678901234567 for k in (
                              "rms_pct", "p95_abs_pct", "max_abs_pct", "min_pct", "max_pct", "rms_hz", "p95_abs_hz",
                              "max_abs_hz", "min_hz", "max_hz", "unsafe_fraction")},
                          "quantiles_pct": [-1.2345 + 0.1234 * i for i in range(21)]}
    body["validation"]["errors"]["rms_pct"] = 0.5
    d["maps"]["lateral"] = {**json.loads(json.dumps(body)), "output": {"name": "f_lateral_hz", "unit": "Hz",
                                                                          "family": "lateral"}}
    d["model"] = {"dimension": "3d", "slew_angle_deg": 0.0, "slew_stiffness_n_m_rad": 1.2e6}
    from freqmap.fit.coefficient_file import coeffs_text
    assert len(coeffs_text(d).encode()) <= 16_000, len(coeffs_text(d).encode())


def test_runtime_is_the_polynomial_by_definition(poly_doc):
    fm = FrequencyMap.from_dict(poly_doc)
    p = poly_doc["maps"]["vertical"]["polynomial"]
    rng = np.random.default_rng(1)
    pts = [rng.uniform(*BOX[k], 300) for k in ("lift_stroke_m", "jib_stroke_m", "tip_mass_kg", "extension_m")]
    pts[3] = np.where(pts[1] <= 0.59, pts[3], 0.0)
    want = _by_definition(p, *pts)
    got = fm.lowest_frequency_hz(*pts)
    assert_allclose(got, want, rtol=1e-12)
    assert_allclose([fm.lowest_frequency_hz_scalar(*q) for q in zip(*pts, strict=True)], want, rtol=1e-12)
    assert_allclose(got, _truth(*pts), rtol=0.01)  # and the fit follows the surface it was fitted to
    # outside the extension's jib interval the s_E = 0 value, flagged
    f0 = fm.lowest_frequency_hz_scalar(0.3, 0.7, 400.0, 0.0)
    assert fm.lowest_frequency_hz_scalar(0.3, 0.7, 400.0, 1.0) == f0 and fm.last_clamped is True


def test_horner_expression_is_the_sum_of_terms():
    ex = [(0, 0, 0, 0), (1, 0, 0, 0), (2, 1, 0, 0), (0, 0, 2, 1), (1, 1, 1, 1)]
    c = [0.5, -1.25, 3.0, 2.0, -0.75]
    src = horner_expression(ex, c)
    u = (0.3, -0.7, 0.9, 0.2)
    want = sum(ci * np.prod([ui ** e for ui, e in zip(u, exi, strict=True)]) for exi, ci in zip(ex, c, strict=True))
    got = eval(src, {"__builtins__": {}}, dict(zip(("ux", "uy", "um", "us"), u, strict=True)))  # noqa: S307
    assert got == pytest.approx(want, rel=1e-15)
    assert src.count("*") < sum(sum(e) for e in ex)  # fewer multiplications than the monomials one by one


C_MAIN = r"""
#include <stdio.h>
#include "coeffs.h"
int main(void) {
    double x, y, m, s;
    int c;
    while (scanf("%lf %lf %lf %lf", &x, &y, &m, &s) == 4) {
        double f = tj71f72_f1_hz(x, y, m, s, &c);
        printf("%.17g %d\n", f, c);
    }
    return 0;
}
"""


def test_c_header_matches_the_runtime(poly_doc, tmp_path):
    compiler = shutil.which("cc") or shutil.which("gcc")
    if compiler is None:
        pytest.skip("no C compiler")
    header = export_c_header(poly_doc)
    ops = operation_count(poly_doc["maps"]["vertical"])
    assert f"per call {ops['mul']} mul/div, {ops['add']} add" in header
    (tmp_path / "coeffs.h").write_text(header)
    (tmp_path / "main.c").write_text(C_MAIN)
    exe = tmp_path / "main"
    subprocess.run([compiler, "-std=c99", "-Wall", "-Wextra", "-Werror", "-O2", "-o", str(exe),
                    str(tmp_path / "main.c"), "-lm"], check=True, capture_output=True, text=True)
    rng = np.random.default_rng(7)
    n = 1000
    pts = np.column_stack([rng.uniform(0.1, 0.7, n), rng.uniform(0.0, 0.8, n), rng.uniform(-100, 1000, n),
                           rng.uniform(-0.5, 1.6, n)])
    out = subprocess.run([str(exe)], input="\n".join(" ".join(f"{v:.17g}" for v in p) for p in pts),
                         capture_output=True, text=True, check=True).stdout.split()
    got = np.array(out, dtype=float).reshape(n, 2)
    fm = FrequencyMap.from_dict(poly_doc)
    want, mask = fm.lowest_frequency_hz(*pts.T, return_mask=True)
    assert_allclose(got[:, 0], want, rtol=1e-13)
    assert np.array_equal(got[:, 1].astype(bool), mask)


def test_lookup_table_of_a_polynomial_map(poly_doc):
    tab = lookup_table(poly_doc, points_per_axis=4)
    fm = FrequencyMap.from_dict(poly_doc)
    assert np.all(np.isfinite(tab["f1_hz"] if "f1_hz" in tab else next(iter(tab.values()))))
    assert fm.form == "polynomial"


@pytest.mark.parametrize("mutate, field", [
    (lambda p: p.__setitem__("target", "log"), "maps.vertical.polynomial.target"),
    (lambda p: p["exponents"][3].__setitem__(0, 9), "maps.vertical.polynomial.exponents[3]"),
    (lambda p: p["coefficients"].pop(), "maps.vertical.polynomial.coefficients"),
    (lambda p: p["half_range"].__setitem__(0, 0.0), "maps.vertical.polynomial.half_range[0]"),
    (lambda p: p["center"].__setitem__(0, 5.0), "maps.vertical.polynomial.center[0]"),
])
def test_invalid_polynomial_names_the_field(poly_doc, mutate, field):
    d = json.loads(json.dumps(poly_doc))
    mutate(d["maps"]["vertical"]["polynomial"])
    from freqmap.fit import validate_coeffs
    with pytest.raises(ValidationError) as exc:
        validate_coeffs(d)
    assert str(exc.value).startswith(field), str(exc.value)
