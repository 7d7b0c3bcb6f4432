"""Plausibility bounds of coefficient files (issue 13, item 2): absurd finite numbers are refused at load.

Every case here passed validation before the bounds (a 1e200 term gave 1e200 Hz from ``eval``, ``filter`` and
``export``; an inf result printed ``"f1_hz": null`` with exit 0; JSON nested 100,000 deep raised RecursionError).
"""

from __future__ import annotations

import copy
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from freqmap.errors import ValidationError
from freqmap.fit import coefficient_file as C
from freqmap.paths import DATA_DIR
from freqmap.runtime import FrequencyMap
from freqmap.runtime import bounds as B

MAP = DATA_DIR / "maps" / "patu655-appendix-a.json"
FREQMAP = Path(sys.executable).parent / "freqmap"


@pytest.fixture(scope="module")
def doc() -> dict:
    return json.loads(MAP.read_text())


def _mut(doc, fn):
    d = copy.deepcopy(doc)
    fn(d)
    return d


def _set(path, value):
    def fn(d):
        o = d
        for k in path[:-1]:
            o = o[k]
        o[path[-1]] = value
    return fn


BAD = [
    (_set(["coefficients", 1, 2], 1e200), r"^coefficients\[1\]\[2\] = 1e\+200: allowed \|a\| <= "),
    (_set(["coefficients", 0, 0], -3e4), r"^coefficients\[0\]\[0\] = -30000.0: allowed \|a\| <= 10000 "),
    (_set(["stage1_basis", "terms", 1, "exponents"], [1e8, 0.0]),
     r"^stage1_basis.terms\[1\].exponents\[0\] = 100000000.0: stage-1 exponents must be integers in \[0, 6\]"),
    (_set(["stage2_basis", "terms", 2, "exponents"], [12.0]),
     r"^stage2_basis.terms\[2\].exponents\[0\] = 12.0: stage-2 exponents must be in \[-3, 3\]"),
    (_set(["f_min_hz"], 40.0), r"^f_min_hz = 40.0 Hz is outside the allowed range \[0.05, 5\] Hz"),
    (_set(["f_min_hz"], 1e-6), r"^f_min_hz = 1e-06 Hz is outside"),
    (_set(["f_max_hz"], 1e3), r"^f_max_hz = 1000.0 Hz is outside the allowed range \(f_min_hz = 0.73, 50\] Hz"),
    (_set(["f_max_hz"], 0.5), r"^f_max_hz = 0.5 Hz is outside"),
    (_set(["validity_box", "lift_stroke_m"], [0.03, 1e6]),
     r"^validity_box.lift_stroke_m = \[0.03, 1000000.0\] is outside the physical range \[0, 5\]"),
    (_set(["validity_box", "tip_mass_kg"], [-500.0, 400.0]), r"^validity_box.tip_mass_kg = \[-500.0, 400.0\]"),
    (_set(["validity_box", "tip_mass_kg"], [0.0, 2e4]), r"^validity_box.tip_mass_kg = \[0.0, 20000.0\]"),
    (_set(["m_offset_kg"], 1e9), r"^m_offset_kg = 1000000000.0 kg is outside the allowed range \[0, 10000\] kg"),
    (_set(["extension", "k_e_hz_per_m"], 1e5), r"^extension.k_e_hz_per_m = 100000.0 Hz/m is outside"),
    (_set(["crane"], "x*/int main(){return 0;}/*"), r"^crane"),
    (_set(["crane"], "a" * 65), r"^crane"),
    (_set(["fit_errors", "overall", "rms_hz"], None), r"^fit_errors.overall.rms_hz = None: a fit statistic over 135"),
    (_set(["fit_errors", "overall", "max_hz"], 1e300), r"^fit_errors.overall.max_hz = 1e\+300"),
    (_set(["fit_errors", "per_mass", 0, "rms_hz"], -1.0), r"^fit_errors.per_mass\[0\]: inconsistent statistics"),
    (_set(["fit_errors", "cv_rms_hz"], 1e200), r"^fit_errors.cv_rms_hz = 1e\+200: allowed null or \[0, 50\] Hz"),
    # every term within its bound, but the surface reaches 20 Hz: refused, not capped sample after sample
    (_set(["coefficients"], [[20.0, 0, 0, 0, 0, 0], [0.0] * 6, [0.0] * 6]),
     r"^coefficients: the f1 surface reaches 20 Hz at .* above f_max_hz = 10 Hz"),
]


@pytest.mark.parametrize("mutate, message", BAD)
def test_validation_refuses_implausible_numbers(doc, mutate, message):
    d = _mut(doc, mutate)
    with pytest.raises(ValidationError, match=message):
        C.validate_coeffs(d)


@pytest.mark.parametrize("mutate, message", [b for b in BAD if not b[1].startswith("^fit_errors")])
def test_runtime_load_refuses_implausible_numbers(doc, mutate, message, tmp_path):
    """The controller side (no jsonschema) applies the same bounds when it loads the file."""
    p = tmp_path / "c.json"
    p.write_text(json.dumps(_mut(doc, mutate)))
    with pytest.raises(ValidationError):
        FrequencyMap.load(p)


def test_shipped_version_1_0_map_loads_with_the_default_band(doc):
    assert doc["schema_version"] == "1.0" and "f_max_hz" not in doc
    fm = FrequencyMap.load(MAP)
    assert fm.f_max_hz == B.F_MAX_HZ_DEFAULT == 10.0 and fm.f_min_hz == 0.73
    C.validate_coeffs(doc)


def test_result_is_always_inside_the_band(doc):
    """Floored at f_min_hz, capped at f_max_hz, finite for any finite input (scalar and array paths)."""
    fm = FrequencyMap.from_dict(doc)
    rng = np.random.default_rng(3)
    pts = rng.uniform(-1e6, 1e6, (4, 2000))
    pts[:, :3] = [[1e300, -1e300, 0.2], [-1e300, 1e300, 0.39], [1e300, 1e300, 200.0], [1e300, 0.0, 0.0]]
    f = fm.lowest_frequency_hz(*pts)
    assert np.all(np.isfinite(f)) and np.all((f >= fm.f_min_hz) & (f <= fm.f_max_hz))
    fm.f_max_hz = 2.0  # a band the surface leaves: the cap acts and is reported
    assert fm.lowest_frequency_hz_scalar(0.03, 0.00001, 0.0) == 2.0 and fm.last_capped
    assert fm.lowest_frequency_hz(0.03, 0.00001, 0.0) == 2.0 and fm.last_capped


def test_deep_json_gives_one_validation_error(tmp_path):
    p = tmp_path / "deep.json"
    p.write_text("[" * 100_000 + "]" * 100_000)
    with pytest.raises(ValidationError, match="nested deeper than 32 levels"):
        C.load_coeffs(p)
    with pytest.raises(ValidationError, match="nested deeper than 32 levels"):
        FrequencyMap.load(p)
    deep: dict = {}
    o = deep
    for _ in range(5000):
        o["x"] = {}
        o = o["x"]
    with pytest.raises(ValidationError, match="nested deeper than 32"):
        C.validate_coeffs({"schema_version": "1.0", "fit_errors": deep})
    r = subprocess.run([str(FREQMAP), "eval", str(p), "--lift-stroke", "0.2", "--jib-stroke", "0.3", "--mass", "100"],
                       capture_output=True, text=True)
    assert r.returncode == 2 and r.stderr.startswith("error: ") and len(r.stderr.strip().splitlines()) == 1


@pytest.mark.parametrize("command", [
    ["eval", "{p}", "--lift-stroke", "0.2", "--jib-stroke", "0.39", "--mass", "200", "--json"],
    ["export", "{p}"],
    ["export", "{p}", "--format", "csv", "-o", "{tmp}/t.csv"],
    ["filter", "{p}", "{log}", "-o", "{tmp}/o.csv"],
])
def test_cli_refuses_a_1e200_term_at_load(doc, tmp_path, command):
    p = tmp_path / "c.json"
    p.write_text(json.dumps(_mut(doc, _set(["coefficients", 1, 2], 1e200))))
    log = tmp_path / "log.csv"
    log.write_text("time_s,joystick_lift_v,lift_stroke_m,jib_stroke_m,tip_mass_kg\n"
                   + "".join(f"{0.01 * i},0,0.2,0.39,200\n" for i in range(20)))
    args = [a.format(p=p, tmp=tmp_path, log=log) for a in command]
    r = subprocess.run([str(FREQMAP), *args], capture_output=True, text=True)
    assert r.returncode == 2, (r.stdout, r.stderr)
    assert r.stdout == "" and r.stderr.startswith("error: ") and len(r.stderr.strip().splitlines()) == 1
    assert "coefficients[1][2] = 1e+200" in r.stderr and "allowed |a| <=" in r.stderr


def test_eval_json_never_prints_a_null_frequency(doc, tmp_path):
    """Extreme inputs on a valid map: refused as implausible (one error line), and with --clamp a finite f1
    inside the band, exit 0."""
    for x, y, m, s in ((1e300, -1e300, 1e300, 1e300), (0.03, 0.0, 0.0, 0.0), (-5, 7, -300, 2)):
        args = [str(FREQMAP), "eval", str(MAP), "--lift-stroke", str(x), "--jib-stroke", str(y),
                "--mass", str(m), "--extension", str(s), "--json"]
        if x == 1e300:  # one refusal is enough here (tests/test_quantities.py has the rest)
            r = subprocess.run(args, capture_output=True, text=True)
            assert r.returncode == 2 and r.stderr.startswith("error: --lift-stroke: ") and "plausible" in r.stderr
        r = subprocess.run([*args, "--clamp"], capture_output=True, text=True)
        assert r.returncode == 0, r.stderr
        out = json.loads(r.stdout)
        assert isinstance(out["f1_hz"], float) and math.isfinite(out["f1_hz"]) and 0.73 <= out["f1_hz"] <= 10.0
