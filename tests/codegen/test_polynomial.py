"""The polynomial form (coefficient-file schema 3, freqmap.runtime.polynomial_map) through every generator: C in
double (the runtime to 1e-12) and float (within its stated bound, compiled with -Wdouble-promotion -Wconversion),
Structured Text (the runtime to 1e-13, parsed by blark) and the vectors' C harness.

Skipped where the runtime has no polynomial form yet (the map engineer's schema 3, branch wt-map): the
generators are written against its evaluator and run here once both are merged."""

from __future__ import annotations

import re
import shutil
import subprocess

import numpy as np
import pytest
import st_exec
from blark.parse import parse_source_code

from freqmap.codegen import export_c_header
from freqmap.codegen.accuracy import random_box_points
from freqmap.codegen.structured_text import export_structured_text
from freqmap.codegen.vectors import reference_vectors
from freqmap.runtime import FrequencyMap

pytest.importorskip("freqmap.runtime.polynomial_map", reason="the runtime's polynomial form (schema 3) is not merged")

GCC = shutil.which("gcc")
needs_gcc = pytest.mark.skipif(GCC is None, reason="no gcc")
FLAGS = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-Wdouble-promotion", "-Wconversion", "-O2"]
MAIN = r"""
#include <stdio.h>
#include "m.h"
int main(void) {
    double a, b, c, d;
    while (scanf("%lf %lf %lf %lf", &a, &b, &c, &d) == 4) {
        int k = 0;
        T f = m_f1_hz((T)a, (T)b, (T)c, (T)d, &k);
        printf("%.17g %d\n", (double)f, k);
    }
    return 0;
}
"""


def _points(fm: FrequencyMap, n: int = 3000) -> np.ndarray:
    rng = np.random.default_rng(5)
    inside = random_box_points(fm, n, seed=99)
    outside = inside[:200] + rng.normal(0.0, 0.3, (200, 4)) * np.array([0.3, 0.3, 300.0, 1.0])
    return np.vstack([inside, outside])


def _run_c(tmp_path, header: str, ctype: str, pts: np.ndarray) -> np.ndarray:
    (tmp_path / "m.h").write_text(header)
    (tmp_path / "main.c").write_text(f"typedef {ctype} T;\n" + MAIN)
    r = subprocess.run([GCC, *FLAGS, "-o", "main", "main.c", "-lm"], cwd=tmp_path, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    out = subprocess.run(["./main"], cwd=tmp_path, input="\n".join(" ".join(f"{v:.17g}" for v in p) for p in pts),
                         capture_output=True, text=True, check=True).stdout
    return np.array([[float(v) for v in line.split()] for line in out.splitlines()])


@needs_gcc
def test_c_double_is_the_runtime(poly, tmp_path):
    fm = FrequencyMap.from_dict(poly)
    pts = _points(fm)
    got = _run_c(tmp_path, export_c_header(poly, prefix="m"), "double", pts)
    f, mask = fm.lowest_frequency_hz(*pts.T, return_mask=True)
    np.testing.assert_allclose(got[:, 0], f, rtol=1e-12, atol=0)
    np.testing.assert_array_equal(got[:, 1].astype(bool), mask)
    assert mask.sum() > 100


@needs_gcc
def test_c_float32_within_its_stated_bound(poly, tmp_path):
    fm = FrequencyMap.from_dict(poly)
    header = export_c_header(poly, prefix="m", precision_name="float32")
    bound = float(re.search(r"ACCURACY_BOUNDS vertical=(\S+)", header).group(1))
    assert 0 < bound <= 1e-4 and "polynomial basis" in header
    pts = random_box_points(fm, 20000, seed=4321)
    got = _run_c(tmp_path, header, "float", pts)
    err = np.abs(got[:, 0] - fm.lowest_frequency_hz(*pts.T)) / fm.lowest_frequency_hz(*pts.T)
    assert 1e-9 < err.max() <= bound, (err.max(), bound)


def test_structured_text_is_the_runtime(poly):
    fm = FrequencyMap.from_dict(poly)
    fb = st_exec.load(export_structured_text(poly))["FB_patu655_F1"]()
    pts = _points(fm, 300)
    got = [(o.f_hz, o.clamped) for o in (fb(lift_stroke_m=a, jib_stroke_m=b, tip_mass_kg=c, extension_m=e)
                                         for a, b, c, e in pts)]
    f, mask = fm.lowest_frequency_hz(*pts.T, return_mask=True)
    np.testing.assert_allclose([g[0] for g in got], f, rtol=1e-13, atol=0)
    np.testing.assert_array_equal([g[1] for g in got], mask)


@pytest.mark.slow  # blark's Earley parser is superlinear in an array literal's length: an 8-term map (~3 s)
def test_structured_text_parses(patu, make_polynomial):
    text = export_structured_text(make_polynomial(patu, "inverse_square", "inverse_sqrt", n_terms=8),
                                  precision_name="float32")
    text = text[:text.index("(* Adaptive low-pass")]  # the map's block (the filters are parsed in test_structured_text)
    assert "FUNCTION_BLOCK FB_patu655_F1" in text
    r = parse_source_code(text)
    assert r.exception is None, r.exception


@needs_gcc
def test_vectors_harness_replays_a_polynomial_map(poly, tmp_path):
    files = reference_vectors(poly, precision_name="float32")
    for name, text in files.items():
        (tmp_path / name).write_text(text)
    r = subprocess.run([GCC, *FLAGS, "-o", "replay", "replay.c", "-lm"], cwd=tmp_path, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    run = subprocess.run(["./replay"], cwd=tmp_path, capture_output=True, text=True)
    assert run.returncode == 0 and "ALL PASS" in run.stdout, run.stdout
