"""Coefficient files (freqmap.fit.coefficient_file): round trip, validation messages, jsonschema, C export."""

from __future__ import annotations

import copy
import json
import math
import shutil
import subprocess
import sys
from pathlib import Path

import jsonschema
import numpy as np
import pytest
from numpy.testing import assert_allclose

from freqmap.errors import ValidationError
from freqmap.fit import coefficient_file as C
from freqmap.fit import fit_surface, read_eigendata
from freqmap.paths import REFERENCE_DIR
from freqmap.runtime import FrequencyMap

APPENDIX_A = REFERENCE_DIR / "thesis_appendix_a.csv"
FREQMAP = Path(sys.executable).parent / "freqmap"


@pytest.fixture(scope="module")
def doc() -> dict:
    res = fit_surface(read_eigendata(APPENDIX_A), crane="tj71f100", extension_jib_stroke_range_m=(0.134, 0.59),
                      extension_range_m=(0.0, 1.5))
    return C.coeffs_from_fit(res, source_sha256=C.sha256_file(APPENDIX_A), source_name=APPENDIX_A.name)


def test_round_trip_exact(doc, tmp_path):
    p = C.save_coeffs(doc, tmp_path / "c.json")
    back = C.load_coeffs(p)
    assert back == doc
    for row, row2 in zip(C.map_section(doc)["coefficients"], C.map_section(back)["coefficients"], strict=True):
        assert [v.hex() for v in row] == [v.hex() for v in row2]


def test_contents(doc):
    assert doc["schema_version"] == "3.0" and list(doc["maps"]) == ["vertical"]
    assert doc["model"] == {"dimension": "planar", "slew_angle_deg": None}
    assert [i["name"] for i in doc["inputs"]] == ["lift_stroke_m", "jib_stroke_m", "tip_mass_kg", "extension_m"]
    prov = doc["provenance"]
    doc = C.map_section(doc)
    assert doc["f_max_hz"] == 10.0 and doc["family"] == "vertical"
    assert doc["output"] == {"name": "f_vertical_hz", "unit": "Hz", "family": "vertical"}
    assert doc["validity_box"]["tip_mass_kg"] == [300.0, 1000.0]
    assert doc["validity_box"]["extension_m"] == [0.0, 1.5]
    assert np.shape(doc["coefficients"]) == (3, 6)
    assert doc["extension"] == {"k_e_hz_per_m": 0.15, "source": "default", "jib_stroke_range_m": [0.134, 0.59]}
    assert prov["source_sha256"] == C.sha256_file(APPENDIX_A)
    assert prov["exudyn_version"] is None or isinstance(prov["exudyn_version"], str)
    assert prov["created_utc"].endswith("Z") and prov["stage2_basis"] == "thesis"
    assert doc["fit_errors"]["per_mass"][0]["tip_mass_kg"] == 300.0
    assert any(g["tip_mass_kg"] == 300.0 and g["jib_stroke_m"] == 0.73 for g in doc["glitches"])
    assert_allclose(doc["f_min_hz"], 0.5 * 0.7967, atol=1e-12)


def test_schema_is_valid_and_accepts_doc(doc):
    schema = json.loads(C.SCHEMA_PATH.read_text())
    jsonschema.Draft202012Validator.check_schema(schema)
    jsonschema.validate(doc, schema)


def _mutated(doc, fn):
    d = copy.deepcopy(doc)
    fn(d)
    return d


def _v(d: dict) -> dict:
    """The vertical map's BODY of a version-2 dictionary (the object itself, for mutation)."""
    return d["maps"]["vertical"]


@pytest.mark.parametrize(
    "mutate, field",
    [
        (lambda d: d.update(schema_version="4.0"), "schema_version"),
        (lambda d: d.update(schema_version="x"), "schema_version"),
        (lambda d: _v(d).pop("coefficients"), "maps.vertical.coefficients"),
        (lambda d: d["provenance"].pop("source_sha256"), "provenance.source_sha256"),
        (lambda d: _v(d)["coefficients"][1].__setitem__(2, math.nan), "maps.vertical.coefficients[1][2]"),
        (lambda d: _v(d).__setitem__("m_offset_kg", math.inf), "maps.vertical.m_offset_kg"),
        (lambda d: _v(d)["coefficients"][0].pop(), "maps.vertical.coefficients[0]"),
        (lambda d: _v(d)["coefficients"].pop(), "maps.vertical.coefficients"),
        (lambda d: _v(d)["validity_box"].__setitem__("jib_stroke_m", [0.7, 0.1]),
         "maps.vertical.validity_box.jib_stroke_m"),
        (lambda d: d.__setitem__("crane", 7), "crane"),
        (lambda d: _v(d).__setitem__("f_min_hz", 0.0), "maps.vertical.f_min_hz"),
        (lambda d: d.pop("maps"), "maps"),
        (lambda d: d["maps"].__setitem__("sideways", _v(d)), "maps"),
        (lambda d: d["model"].__setitem__("dimension", "2d"), "model.dimension"),
        (lambda d: d["model"].__setitem__("slew_angle_deg", 400.0), "model.slew_angle_deg"),
        (lambda d: _v(d)["output"].__setitem__("name", "f_lateral_hz"), "maps.vertical.output.name"),
        (lambda d: d["maps"].__setitem__("lateral", copy.deepcopy(_v(d))), "maps.lateral.output"),
    ],
)
def test_invalid_files_name_the_field(doc, mutate, field):
    with pytest.raises(ValidationError) as exc:
        C.validate_coeffs(_mutated(doc, mutate))
    assert str(exc.value).startswith(field), str(exc.value)


def test_load_rejects_nan_in_file_text(doc, tmp_path):
    p = tmp_path / "nan.json"
    d = _mutated(doc, lambda d: _v(d).update(f_min_hz=float("nan")))
    p.write_text(json.dumps(d))  # json writes NaN literally
    with pytest.raises(ValidationError, match="^maps.vertical.f_min_hz: non-finite"):
        C.load_coeffs(p)
    with pytest.raises(ValidationError, match="f_min_hz"):
        FrequencyMap.load(p)  # the runtime's own light validation
    p.write_text("{not json")
    with pytest.raises(ValidationError, match="not valid JSON"):
        C.load_coeffs(p)


def test_save_refuses_invalid(doc, tmp_path):
    with pytest.raises(ValidationError):
        C.save_coeffs(_mutated(doc, lambda d: d.pop("crane")), tmp_path / "x.json")
    assert not (tmp_path / "x.json").exists()


# ------------------------------------------------------------------------------ C export
C_MAIN = r"""
#include <stdio.h>
#include "coeffs.h"
int main(void) {
    double x, y, m, s;
    int c;
    while (scanf("%lf %lf %lf %lf", &x, &y, &m, &s) == 4) {
        double f = tj71f100_f1_hz(x, y, m, s, &c);
        printf("%.17g %d\n", f, c);
    }
    printf("%d %d\n", TJ71F100_COEFFS_SCHEMA_VERSION_MAJOR, TJ71F100_COEFFS_SCHEMA_VERSION_MINOR);
    return 0;
}
"""


def test_c_header_matches_python_runtime(doc, tmp_path):
    compiler = shutil.which("cc") or shutil.which("gcc")
    if compiler is None:
        pytest.skip("no C compiler")
    header = C.export_c_header(doc)
    assert "#ifndef TJ71F100_COEFFS_H" in header
    for row in C.map_section(doc)["coefficients"]:
        for v in row:
            assert f"{v:.17g}" in header
    (tmp_path / "coeffs.h").write_text(header)
    (tmp_path / "main.c").write_text(C_MAIN)
    exe = tmp_path / "main"
    subprocess.run([compiler, "-std=c99", "-Wall", "-Wextra", "-Werror", "-O2", "-o", str(exe),
                    str(tmp_path / "main.c"), "-lm"], check=True, capture_output=True, text=True)
    rng = np.random.default_rng(42)
    n = 2000
    pts = np.column_stack([rng.uniform(0.0, 0.8, n), rng.uniform(0.0, 0.9, n), rng.uniform(-100, 1500, n),
                           rng.uniform(-0.5, 2.0, n)])
    pts[:5] = [[0.3, 0.4, 500, 0.5], [1e300, -1e300, 1e300, 1e300], [0.185, 0.134, 300, 0], [0.61, 0.73, 1000, 1.5],
               [0.3, 0.59, 600, 1.0]]
    stdin = "\n".join(" ".join(f"{v:.17g}" for v in p) for p in pts)
    out = subprocess.run([str(exe)], input=stdin, capture_output=True, text=True, check=True).stdout.split("\n")
    got = np.array([[float(t) for t in line.split()] for line in out[:n]])
    assert out[n].split() == ["3", "0"]
    fm = FrequencyMap.from_dict(doc)
    f_py, mask = fm.lowest_frequency_hz(pts[:, 0], pts[:, 1], pts[:, 2], pts[:, 3], return_mask=True)
    assert_allclose(got[:, 0], f_py, rtol=1e-12, atol=0)
    np.testing.assert_array_equal(got[:, 1].astype(bool), mask)
    assert mask[1] and not mask[0] and mask.sum() > n // 2


@pytest.mark.slow
def test_cli_export(doc, tmp_path):
    p = C.save_coeffs(doc, tmp_path / "c.json")
    r = subprocess.run([str(FREQMAP), "export", str(p), "--format", "c-header"], capture_output=True, text=True)
    # the CLI names the coefficient file's sha256 in the header's comment
    assert r.returncode == 0 and r.stdout == C.export_c_header(doc, coeffs_sha256=C.sha256_file(p))
    assert f"coefficient file with sha256 {C.sha256_file(p)}" in r.stdout
    r = subprocess.run([str(FREQMAP), "export", str(p), "-o", str(tmp_path / "c.h")], capture_output=True, text=True)
    assert r.returncode == 0 and (tmp_path / "c.h").read_text() == C.export_c_header(doc, coeffs_sha256=C.sha256_file(p))
    r = subprocess.run([str(FREQMAP), "export", str(p), "--format", "rust"], capture_output=True, text=True)
    assert r.returncode == 2 and r.stderr.startswith("error: ") and "c-header" in r.stderr
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(_mutated(doc, lambda d: d.update(schema_version="4.1"))))
    r = subprocess.run([str(FREQMAP), "export", str(bad)], capture_output=True, text=True)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and "schema_version" in r.stderr
