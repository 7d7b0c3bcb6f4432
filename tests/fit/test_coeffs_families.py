"""Coefficient files of schema 2 (issue 18): two mode families, the v1 -> v2 upgrade, the C header with both maps.

The two-family file is built from synthetic analytic tables fitted with ``fit_surface``: vertical
f = 1.2 + 0.8 X - 0.3 Y + 150 / (m + 250) and lateral f = 1 + 0.3 X - 0.2 Y - 0.0005 m [Hz] (X, Y [m], m [kg]).
"""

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

from freqmap.errors import UnknownNameError, ValidationError
from freqmap.fit import (
    coeffs_from_fit,
    coeffs_from_fits,
    export_c_header,
    families,
    fit_surface,
    load_coeffs,
    map_section,
    save_coeffs,
    upgrade_coeffs,
    validate_coeffs,
)
from freqmap.paths import DATA_DIR
from freqmap.runtime import FrequencyMap
from freqmap.runtime.coeffs_format import MAP_FIELDS

V1_MAP = DATA_DIR / "maps" / "patu655-appendix-a.json"
FREQMAP = Path(sys.executable).parent / "freqmap"
MODEL_3D = {"dimension": "3d", "slew_angle_deg": 0.0}


def synthetic_table(f) -> pd.DataFrame:
    """Grid over the TJ71F72 strokes and tip masses with frequency ``f(X, Y, m)`` [Hz] in ``f1_hz``."""
    x, y, m = np.meshgrid(np.linspace(0.185, 0.61, 6), np.linspace(0.134, 0.73, 6), [0.0, 200.0, 400.0, 600.0, 800.0],
                          indexing="ij")
    x, y, m = x.ravel(), y.ravel(), m.ravel()
    return pd.DataFrame({"crane": "tj71f72", "lift_stroke_m": x, "jib_stroke_m": y, "tip_mass_kg": m,
                         "f1_hz": f(x, y, m), "status": "ok"})


def _fit(f):
    return fit_surface(synthetic_table(f), extension_jib_stroke_range_m=(0.2, 0.6), extension_range_m=(0.0, 1.0))


@pytest.fixture(scope="module")
def fits():
    return {"vertical": _fit(lambda x, y, m: 1.2 + 0.8 * x - 0.3 * y + 150.0 / (m + 250.0)),
            "lateral": _fit(lambda x, y, m: 1.0 + 0.3 * x - 0.2 * y - 0.0005 * m)}


@pytest.fixture(scope="module")
def doc(fits):
    return coeffs_from_fits(fits, source_sha256="0" * 64, source_name="synthetic", model=MODEL_3D)


def _hex(rows):
    return [[float(v).hex() for v in r] for r in rows]


# ------------------------------------------------------------------------------ version 1 still loads
def test_v1_upgrade_is_exact_and_pure():
    raw = json.loads(V1_MAP.read_text())
    assert raw["schema_version"] == "1.0" and "f_max_hz" not in raw  # the shipped fixture stays version 1
    before = copy.deepcopy(raw)
    up = upgrade_coeffs(raw)
    assert raw == before  # pure
    assert up["schema_version"] == "2.0" and list(up["maps"]) == ["vertical"]
    assert up["model"] == {"dimension": "planar", "slew_angle_deg": None}
    assert up["crane"] == raw["crane"] and up["inputs"] == raw["inputs"]
    assert up["provenance"] == {**raw["provenance"], "upgraded_from_schema_version": "1.0"}
    body = up["maps"]["vertical"]
    for k in MAP_FIELDS:
        if k not in ("output", "f_max_hz"):
            assert body[k] == raw[k], k
    assert _hex(body["coefficients"]) == _hex(raw["coefficients"])
    assert body["output"] == {"name": "f_vertical_hz", "unit": "Hz", "family": "vertical"}
    assert body["f_max_hz"] == 10.0  # the 1.0 default the runtime always used
    assert set(up) == {"schema_version", "crane", "inputs", "model", "maps", "provenance"}
    # the one upgrade is what validate / load return, and the upgrade of a 2.0 dict is itself
    assert validate_coeffs(copy.deepcopy(raw)) == up and load_coeffs(V1_MAP) == up
    assert upgrade_coeffs(up) is up
    assert map_section(raw)["coefficients"] == raw["coefficients"] and map_section(raw)["crane"] == "patu655"


def _eq_3_22(raw, x, y, m):
    """eq. 3.22 from the raw version-1 JSON, written out independently of FrequencyMap (s_E = 0, inside the box)."""
    e1 = [t["exponents"] for t in raw["stage1_basis"]["terms"]]
    e2 = [t["exponents"][0] for t in raw["stage2_basis"]["terms"]]
    me = m + raw["m_offset_kg"]
    a = np.array(raw["coefficients"])
    p = np.stack([x ** ex * y ** ey for ex, ey in e1])
    mk = np.stack([me ** e for e in e2])
    return np.einsum("kj,jn,kn->n", a, p, mk)


def test_v1_file_loads_bit_identically(tmp_path):
    """The shipped version-1 map gives the same numbers loaded directly, upgraded, and saved as 2.0 and reloaded."""
    raw = json.loads(V1_MAP.read_text())
    p2 = save_coeffs(raw, tmp_path / "v2.json")
    assert json.loads(p2.read_text())["schema_version"] == "2.0"
    maps = [FrequencyMap.load(V1_MAP), FrequencyMap.from_dict(raw), FrequencyMap.from_dict(load_coeffs(V1_MAP)),
            FrequencyMap.load(p2)]
    rng = np.random.default_rng(7)
    n = 500
    pts = [rng.uniform(0.0, 0.8, n), rng.uniform(-0.1, 0.8, n), rng.uniform(-100.0, 1200.0, n), rng.uniform(-0.2, 1.5, n)]
    ref = maps[0].lowest_frequency_hz(*pts)
    ref_mask = maps[0].last_clamped.copy()
    for fm in maps[1:]:
        f = fm.lowest_frequency_hz(*pts)
        assert f.tobytes() == ref.tobytes() and np.array_equal(fm.last_clamped, ref_mask)
        assert [fm.lowest_frequency_hz_scalar(*q) for q in zip(*pts, strict=True)] == [
            maps[0].lowest_frequency_hz_scalar(*q) for q in zip(*pts, strict=True)]
        assert (fm.family, fm.schema_major in (1, 2), fm.f_max_hz) == ("vertical", True, 10.0)
    # and the numbers are eq. 3.22 of the file's coefficients (inside the box, no extension)
    (xl, xh), (yl, yh), (ml, mh) = (maps[0].box[k] for k in ("lift_stroke_m", "jib_stroke_m", "tip_mass_kg"))
    x, y, m = rng.uniform(xl, xh, n), rng.uniform(yl, yh, n), rng.uniform(ml, mh, n)
    f = maps[0].lowest_frequency_hz(x, y, m)
    ok = ~maps[0].last_floored
    assert ok.sum() > n // 2
    np.testing.assert_allclose(f[ok], _eq_3_22(raw, x, y, m)[ok], rtol=1e-12, atol=0)


def test_v1_error_messages_name_the_field_as_in_the_file():
    raw = json.loads(V1_MAP.read_text())
    raw["f_min_hz"] = 40.0
    with pytest.raises(ValidationError, match=r"^f_min_hz = 40.0 Hz is outside"):
        validate_coeffs(raw)
    with pytest.raises(ValidationError, match=r"^f_min_hz = 40.0 Hz is outside"):
        FrequencyMap.from_dict(raw)


# ------------------------------------------------------------------------------ version 2, two families
def test_v2_round_trip_exact(doc, tmp_path):
    p = save_coeffs(doc, tmp_path / "c.json")
    back = load_coeffs(p)
    assert back == doc and back["schema_version"] == "3.0" and families(back) == ("vertical", "lateral")
    for fam in ("vertical", "lateral"):
        assert _hex(map_section(back, fam)["coefficients"]) == _hex(map_section(doc, fam)["coefficients"])
    assert back["model"] == MODEL_3D
    assert FrequencyMap.families(p) == ("vertical", "lateral") and FrequencyMap.families(doc) == ("vertical", "lateral")


def test_each_family_evaluates_to_its_own_fit(fits, doc):
    rng = np.random.default_rng(3)
    n = 400
    x, y, m = rng.uniform(0.185, 0.61, n), rng.uniform(0.134, 0.73, n), rng.uniform(0.0, 800.0, n)
    s = np.where((y >= 0.2) & (y <= 0.6), rng.uniform(0.0, 1.0, n), 0.0)  # extension only where eq. 3.23 applies
    values = {}
    for fam, fit in fits.items():
        fm = FrequencyMap.from_dict(doc, family=fam)
        assert fm.family == fam and fm.output_name == f"f_{fam}_hz" and fm.slew_angle_deg == 0.0
        assert fm.model_dimension == "3d"
        f = fm.lowest_frequency_hz(x, y, m, s)
        assert not fm.last_clamped.any() and not fm.last_floored.any()
        np.testing.assert_allclose(f, fit.evaluate(x, y, m, s), rtol=0, atol=1e-12)
        scal = np.array([fm.lowest_frequency_hz_scalar(*q) for q in zip(x, y, m, s, strict=True)])
        np.testing.assert_allclose(scal, f, rtol=1e-14, atol=0)
        values[fam] = f
    # the lateral map is the lateral function, not the vertical one (the families are not mixed up)
    lat = 1.0 + 0.3 * x - 0.2 * y - 0.0005 * m - 0.15 * s  # k_E = 0.15 Hz/m, the default (no extension data)
    np.testing.assert_allclose(values["lateral"], lat, atol=0.02)
    assert np.max(np.abs(values["vertical"] - values["lateral"])) > 0.5


def test_map_section_is_the_flat_view(doc):
    v, lat = map_section(doc), map_section(doc, "lateral")
    assert v["family"] == "vertical" and lat["family"] == "lateral"
    assert lat["output"] == {"name": "f_lateral_hz", "unit": "Hz", "family": "lateral"}
    assert v["crane"] == lat["crane"] == "tj71f72" and v["model"] == MODEL_3D and "maps" not in v
    assert v["validity_box"] is doc["maps"]["vertical"]["validity_box"]  # the file's own objects
    assert doc["provenance"]["map_options"].keys() == {"vertical", "lateral"}


def test_unknown_family_is_refused_naming_the_families(fits, doc):
    vertical_only = coeffs_from_fit(fits["vertical"], source_sha256="0" * 64)
    with pytest.raises(UnknownNameError, match=r"family 'lateral': this coefficient file has a map for vertical "):
        FrequencyMap.from_dict(vertical_only, family="lateral")
    with pytest.raises(UnknownNameError, match=r"family 'sideways': .* has a map for vertical, lateral"):
        map_section(doc, "sideways")
    with pytest.raises(UnknownNameError, match="has a map for vertical"):
        FrequencyMap.load(V1_MAP, family="lateral")
    with pytest.raises(UnknownNameError, match="unknown family 'sideways'; valid: vertical, lateral"):
        coeffs_from_fits({"vertical": fits["vertical"], "sideways": fits["lateral"]}, source_sha256="0" * 64)
    with pytest.raises(ValidationError, match="'vertical' fit"):
        coeffs_from_fits({"lateral": fits["lateral"]}, source_sha256="0" * 64, model=MODEL_3D)
    with pytest.raises(ValidationError, match=r"^model = .*a lateral map comes from the 3D model"):
        coeffs_from_fits(fits, source_sha256="0" * 64)  # planar by default: no lateral map
    with pytest.raises(ValidationError, match=r"^model.slew_angle_deg = 200.0: allowed null or a number in \[-180, 180\]"):
        FrequencyMap.from_dict({**doc, "model": {"dimension": "3d", "slew_angle_deg": 200.0}})


@pytest.mark.slow
@pytest.mark.parametrize("ver", ["4.0", "0.9", "10.2"])
def test_unknown_major_version_is_refused(doc, tmp_path, ver):
    d = {**doc, "schema_version": ver}
    msg = rf"^schema_version: unsupported major version '{ver}'; this freqmap reads 1.x, 2.x, 3.x$"
    with pytest.raises(ValidationError, match=msg):
        validate_coeffs(d)
    with pytest.raises(ValidationError, match=msg):
        FrequencyMap.from_dict(d)
    p = tmp_path / "c.json"
    p.write_text(json.dumps(d))
    with pytest.raises(ValidationError, match=msg):
        load_coeffs(p)
    r = subprocess.run([str(FREQMAP), "eval", str(p), "--lift-stroke", "0.3", "--jib-stroke", "0.3", "--mass", "100"],
                       capture_output=True, text=True)
    assert r.returncode == 2 and "1.x, 2.x, 3.x" in r.stderr and ver in r.stderr


def test_lateral_errors_name_the_lateral_field(doc):
    d = copy.deepcopy(doc)
    d["maps"]["lateral"]["f_min_hz"] = 40.0
    with pytest.raises(ValidationError, match=r"^maps.lateral.f_min_hz = 40.0 Hz is outside the allowed range"):
        validate_coeffs(d)
    FrequencyMap.from_dict(d, family="vertical")  # the vertical map alone is sound
    d = copy.deepcopy(doc)
    d["maps"]["lateral"]["coefficients"][0][0] = 30.0
    with pytest.raises(ValidationError, match=r"^maps.lateral.coefficients: the f_lateral surface reaches"):
        FrequencyMap.from_dict(d, family="lateral")


# ------------------------------------------------------------------------------ C header with both maps
C_MAIN = r"""
#include <stdio.h>
#include "coeffs.h"
int main(void) {
    double x, y, m, s;
    int c, d;
    while (scanf("%lf %lf %lf %lf", &x, &y, &m, &s) == 4) {
        double f = tj71f72_f1_hz(x, y, m, s, &c);
        double g = tj71f72_f_lateral_hz(x, y, m, s, &d);
        printf("%.17g %d %.17g %d\n", f, c, g, d);
    }
    printf("%d %d %d %d\n", TJ71F72_COEFFS_SCHEMA_VERSION_MAJOR, TJ71F72_COEFFS_SCHEMA_VERSION_MINOR,
           TJ71F72_N_STAGE1, TJ71F72_LAT_N_STAGE2);
    return 0;
}
"""


def _compile(tmp_path, header, main):
    compiler = shutil.which("cc") or shutil.which("gcc")
    if compiler is None:
        pytest.skip("no C compiler")
    (tmp_path / "coeffs.h").write_text(header)
    (tmp_path / "main.c").write_text(main)
    exe = tmp_path / "main"
    subprocess.run([compiler, "-std=c99", "-Wall", "-Wextra", "-Werror", "-O2", "-o", str(exe),
                    str(tmp_path / "main.c"), "-lm"], check=True, capture_output=True, text=True)
    return exe


def test_c_header_with_both_maps_matches_the_runtime(doc, tmp_path):
    header = export_c_header(doc)
    assert header.count("#ifndef TJ71F72_COEFFS_H") == 1 and "tj71f72_lat_box_min" in header
    for row in map_section(doc, "lateral")["coefficients"]:
        assert all(f"{v:.17g}" in header for v in row)
    exe = _compile(tmp_path, header, C_MAIN)
    rng = np.random.default_rng(11)
    n = 2000
    pts = np.column_stack([rng.uniform(0.0, 0.8, n), rng.uniform(0.0, 0.9, n), rng.uniform(-100, 1200, n),
                           rng.uniform(-0.5, 1.5, n)])
    pts[:3] = [[0.3, 0.4, 500, 0.5], [1e300, -1e300, 1e300, 1e300], [0.3, 0.7, 400, 0.5]]
    stdin = "\n".join(" ".join(f"{v:.17g}" for v in p) for p in pts)
    out = subprocess.run([str(exe)], input=stdin, capture_output=True, text=True, check=True).stdout.split("\n")
    got = np.array([[float(t) for t in line.split()] for line in out[:n]])
    assert out[n].split() == ["3", "0", "6", "3"]
    for fam, col in (("vertical", 0), ("lateral", 2)):
        fm = FrequencyMap.from_dict(doc, family=fam)
        f_py, mask = fm.lowest_frequency_hz(*pts.T, return_mask=True)
        np.testing.assert_allclose(got[:, col], f_py, rtol=1e-12, atol=0)
        np.testing.assert_array_equal(got[:, col + 1].astype(bool), mask)
        assert not mask[0] and mask[1] and mask[2] and 0 < mask.sum() < n
    assert np.max(np.abs(got[:, 0] - got[:, 2])) > 0.5  # two different maps


def test_c_header_of_a_vertical_only_file_has_no_lateral_function(fits):
    header = export_c_header(coeffs_from_fit(fits["vertical"], source_sha256="0" * 64))
    assert "_f1_hz(" in header and "f_lateral_hz" not in header and "_lat_" not in header
    v1 = export_c_header(json.loads(V1_MAP.read_text()))
    assert "#define PATU655_COEFFS_SCHEMA_VERSION_MAJOR 1" in v1 and "f_lateral_hz" not in v1


# ------------------------------------------------------------------------------ CLI: --family
@pytest.mark.slow
def test_cli_eval_and_export_take_the_family(doc, tmp_path):
    p = save_coeffs(doc, tmp_path / "c.json")
    args = ["--lift-stroke", "0.3", "--jib-stroke", "0.4", "--mass", "300", "--json"]
    r = subprocess.run([str(FREQMAP), "eval", str(p), *args, "--family", "lateral"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    lat = FrequencyMap.from_dict(doc, family="lateral").lowest_frequency_hz(0.3, 0.4, 300.0)
    assert out["f_lateral_hz"] == lat and out["family"] == "lateral" and out["families"] == ["vertical", "lateral"]
    r = subprocess.run([str(FREQMAP), "eval", str(p), *args], capture_output=True, text=True)
    assert json.loads(r.stdout)["f1_hz"] == FrequencyMap.from_dict(doc).lowest_frequency_hz(0.3, 0.4, 300.0)
    csv = tmp_path / "t.csv"
    r = subprocess.run([str(FREQMAP), "export", str(p), "--format", "csv", "--points", "3", "--family", "lateral",
                        "-o", str(csv)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    t = pd.read_csv(csv)
    assert list(t.columns)[-1] == "f_lateral_hz" and len(t) == 3 ** 4
    f = FrequencyMap.from_dict(doc, family="lateral").lowest_frequency_hz(
        t["lift_stroke_m"], t["jib_stroke_m"], t["tip_mass_kg"], t["extension_m"])
    np.testing.assert_allclose(t["f_lateral_hz"], f, rtol=1e-15, atol=0)


def test_cli_refuses_a_family_the_file_lacks(tmp_path):
    args = ["--lift-stroke", "0.3", "--jib-stroke", "0.3", "--mass", "100"]
    for cmd in (["eval", str(V1_MAP), *args, "--family", "lateral"],
                ["export", str(V1_MAP), "--format", "csv", "--family", "lateral"],
                ["eval", str(V1_MAP), *args, "--family", "sideways"],
                ["export", str(V1_MAP), "--format", "c-header", "--family", "vertical"]):
        r = subprocess.run([str(FREQMAP), *cmd], capture_output=True, text=True)
        lines = r.stderr.strip().splitlines()  # a value outside --help's choices adds one hint line
        assert r.returncode == 2 and lines[1:] in ([], [f"hint: freqmap {cmd[0]} --help"]), (cmd, r.stderr)
        assert ("it has: vertical" in r.stderr or "'sideways' is not one of 'vertical', 'lateral'" in r.stderr
                or "every map" in r.stderr), r.stderr


LAT_SHAPER_MAIN = r"""
#include <stdio.h>
#include "coeffs.h"
int main(void) {
    printf("%ld %ld %ld %ld\n", tj71f72_shaper_buffer_samples(0.002), tj71f72_lat_shaper_buffer_samples(0.002),
           tj71f72_shaper_buffer_samples(1e-4), tj71f72_lat_shaper_buffer_samples(1e-4));
    return 0;
}
"""


def test_c_header_shaper_sizes_the_slew_buffer_for_the_lateral_map(doc, tmp_path):
    from freqmap.runtime import InputShaper

    header = export_c_header(doc, shaper="2hump_ei", shaper_zeta=0.02)
    exe = _compile(tmp_path, header, LAT_SHAPER_MAIN)
    got = [int(t) for t in subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout.split()]
    want = [InputShaper(h, "2hump_ei", zeta=0.02, min_f1_hz=FrequencyMap.from_dict(doc, fam).f_min_hz).buffer_samples
            for h in (0.002, 1e-4) for fam in ("vertical", "lateral")]
    assert got == want and got[0] != got[1]
    assert "tj71f72_lat_shaper_buffer_samples" not in export_c_header(_vertical_only(doc), shaper="zv")


def _vertical_only(doc):
    """The file with its vertical map only (a planar file)."""
    return {**doc, "maps": {"vertical": doc["maps"]["vertical"]}, "model": {"dimension": "planar", "slew_angle_deg": None}}
