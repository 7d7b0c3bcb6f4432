"""`freqmap export`: prefixed C identifiers (two headers in one program), sanitised comments, csv/mat tables."""

from __future__ import annotations

import copy
import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import scipy.io

from freqmap.errors import ValidationError
from freqmap.fit import coefficient_file as C
from freqmap.fit import fit_surface, read_eigendata
from freqmap.fit.c_header import default_prefix
from freqmap.paths import DATA_DIR, REFERENCE_DIR
from freqmap.runtime import FrequencyMap

FREQMAP = Path(sys.executable).parent / "freqmap"
PATU = DATA_DIR / "maps" / "patu655-appendix-a.json"


@pytest.fixture(scope="module")
def tj(tmp_path_factory) -> Path:
    res = fit_surface(read_eigendata(REFERENCE_DIR / "thesis_appendix_a.csv"), crane="tj71f100",
                      extension_jib_stroke_range_m=(0.134, 0.59), extension_range_m=(0.0, 1.5))
    p = tmp_path_factory.mktemp("m") / "tj71f100.json"
    C.save_coeffs(C.coeffs_from_fit(res, source_sha256="0" * 64), p)
    return p


MAIN = r"""
#include <stdio.h>
#include "patu.h"
#include "tj.h"
int main(void) {
    double x, y, m, s;
    int c1, c2;
    while (scanf("%lf %lf %lf %lf", &x, &y, &m, &s) == 4)
        printf("%.17g %.17g\n", patu655_f1_hz(x, y, m, s, &c1), tj71f100_f1_hz(x, y, m, s, &c2));
    return PATU655_N_STAGE1 + TJ71F100_N_STAGE1 == 12 ? 0 : 1;
}
"""


def test_two_headers_compile_together_and_match_python(tj, tmp_path):
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.skip("no C compiler")
    for name, src in (("patu.h", PATU), ("tj.h", tj)):
        r = subprocess.run([str(FREQMAP), "export", str(src), "-o", str(tmp_path / name)], capture_output=True, text=True)
        assert r.returncode == 0, r.stderr
    (tmp_path / "main.c").write_text(MAIN)
    exe = tmp_path / "main"
    subprocess.run([cc, "-std=c99", "-Wall", "-Wextra", "-Werror", "-O2", "-o", str(exe), str(tmp_path / "main.c"),
                    "-lm"], check=True, capture_output=True, text=True, cwd=tmp_path)
    pts = np.array([[0.2, 0.39, 200.0, 0.0], [0.3, 0.4, 600.0, 1.0], [0.03, 0.0, 0.0, 0.0], [9.0, -9.0, 1e4, 3.0]])
    stdin = "\n".join(" ".join(f"{v:.17g}" for v in p) for p in pts)
    r = subprocess.run([str(exe)], input=stdin, capture_output=True, text=True)
    assert r.returncode == 0
    got = np.array([[float(t) for t in line.split()] for line in r.stdout.strip().splitlines()])
    for col, src in ((0, PATU), (1, tj)):
        np.testing.assert_allclose(got[:, col], FrequencyMap.load(src).lowest_frequency_hz(*pts.T), rtol=1e-12, atol=0)


def test_prefix_option_and_defaults(tj):
    assert default_prefix("tj71f72-calibrated") == "tj71f72_calibrated" and default_prefix("7x") == "c_7x"
    r = subprocess.run([str(FREQMAP), "export", str(tj), "--prefix", "boom_a"], capture_output=True, text=True)
    assert r.returncode == 0 and "boom_a_f1_hz(" in r.stdout and "#ifndef BOOM_A_COEFFS_H" in r.stdout
    assert "freqmap_" not in r.stdout.replace("freqmap coefficient header", "").replace("freqmap export", "")
    r = subprocess.run([str(FREQMAP), "export", str(tj), "--prefix", "a*/b"], capture_output=True, text=True)
    assert r.returncode == 2 and r.stderr.startswith("error: prefix = 'a*/b'")


def test_comment_text_cannot_close_the_comment(tj):
    """Before: a crane '*/ ...' was pasted into the comment and compiled as code (0.436 Hz instead of 1.468 Hz)."""
    d = json.loads(tj.read_text())
    bad = copy.deepcopy(d)
    bad["crane"] = "x */ static double inject(void){return 0;} /*"
    with pytest.raises(ValidationError, match="^crane"):
        C.export_c_header(bad)
    C.map_section(d)["stage1_basis"]["name"] = "q */ #define pow(a, b) 0.0 /*"
    d["provenance"]["created_utc"] = "now\n#define x */"
    text = C.export_c_header(d)
    comment = text[: text.index("*/\n") + 2]
    assert comment.count("*/") == 1 and comment.count("/*") == 1 and "#define pow" not in text.split("*/\n", 1)[1]


@pytest.mark.parametrize("fmt", ["csv", "mat"])
def test_lookup_table_reads_back_equal_to_the_map(tj, tmp_path, fmt):
    out = tmp_path / f"t.{fmt}"
    r = subprocess.run([str(FREQMAP), "export", str(tj), "--format", fmt, "--points", "7", "-o", str(out)],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    fm = FrequencyMap.load(tj)
    if fmt == "csv":
        t = pd.read_csv(out)
        assert list(t.columns) == ["lift_stroke_m", "jib_stroke_m", "tip_mass_kg", "extension_m", "f1_hz"]
        assert len(t) == 7**4
        f = fm.lowest_frequency_hz(t["lift_stroke_m"], t["jib_stroke_m"], t["tip_mass_kg"], t["extension_m"])
        np.testing.assert_allclose(t["f1_hz"], f, rtol=1e-12, atol=0)
        assert t["lift_stroke_m"].min() == fm.box["lift_stroke_m"][0] and t["extension_m"].max() == 1.5
    else:
        m = scipy.io.loadmat(out, squeeze_me=True)
        axes = [m[k] for k in ("lift_stroke_m", "jib_stroke_m", "tip_mass_kg", "extension_m")]
        assert [len(a) for a in axes] == [7, 7, 7, 7] and m["f1_hz"].shape == (7, 7, 7, 7)
        g = np.meshgrid(*axes, indexing="ij")  # MATLAB ndgrid order
        np.testing.assert_allclose(m["f1_hz"], fm.lowest_frequency_hz(*g), rtol=1e-12, atol=0)
        assert str(m["crane"]) == "tj71f100" and m["f_max_hz"] == 10.0
        assert str(m["units"]["f1_hz"]) == "Hz" and str(m["units"]["tip_mass_kg"]) == "kg"


@pytest.mark.slow
def test_lookup_table_degenerate_axis_and_size_limit(tmp_path):
    r = subprocess.run([str(FREQMAP), "export", str(PATU), "--format", "csv", "--points", "3"], capture_output=True,
                       text=True)
    assert r.returncode == 0 and len(r.stdout.strip().splitlines()) == 1 + 3 * 3 * 3  # extension box [0, 0]
    r = subprocess.run([str(FREQMAP), "export", str(PATU), "--format", "mat", "--points", "500", "-o",
                        str(tmp_path / "x.mat")], capture_output=True, text=True)
    assert r.returncode == 2 and "125,000,000 points" in r.stderr and not (tmp_path / "x.mat").exists()
    r = subprocess.run([str(FREQMAP), "export", str(PATU), "--format", "mat"], capture_output=True, text=True)
    assert r.returncode == 2 and "-o/--out" in r.stderr
