"""Coefficient dictionaries for the code-generator tests: the shipped PATU 655 map (version 1) and a version-2
file with a lateral map made from it (its coefficients scaled, so the two maps differ)."""

from __future__ import annotations

import copy
import json
import sys
from pathlib import Path

import numpy as np
import pytest

from freqmap.paths import DATA_DIR
from freqmap.runtime import upgrade_coeffs

sys.path.insert(0, str(Path(__file__).parent))  # st_exec, the tests' Structured Text interpreter

PATU = DATA_DIR / "maps" / "patu655-appendix-a.json"


@pytest.fixture(scope="session")
def patu() -> dict:
    return json.loads(PATU.read_text())


@pytest.fixture(scope="session")
def two_maps(patu) -> dict:
    d = copy.deepcopy(upgrade_coeffs(patu))
    lat = copy.deepcopy(d["maps"]["vertical"])
    lat["output"] = {"name": "f_lateral_hz", "unit": "Hz", "family": "lateral"}
    lat["coefficients"] = [[0.8 * v for v in row] for row in lat["coefficients"]]
    lat["f_min_hz"] = 0.3
    d["maps"]["lateral"] = lat
    d["model"] = {"dimension": "3d", "slew_angle_deg": 0.0}
    return d


def _polynomial(patu: dict, target: str, mass_transform: str, n_terms: int = 24) -> dict:
    """A schema-3 file with one polynomial map over the PATU 655 box: 23 terms of degree <= 3 in (X, Y, m) and
    <= 1 in s_E, coefficients drawn so that f stays near 2.5 Hz (z = f or f^-2)."""
    d = copy.deepcopy(upgrade_coeffs(patu))
    body = d["maps"]["vertical"]
    box = body["validity_box"]
    off = 100.0
    lo_m, hi_m = box["tip_mass_kg"]
    if mass_transform == "identity":
        t_m = (lo_m, hi_m)
    else:
        t_m = ((hi_m + off) ** -0.5, (lo_m + off) ** -0.5)
    ranges = [box["lift_stroke_m"], box["jib_stroke_m"], t_m, (-1.0, 1.0)]  # extension box [0, 0]: any span
    exps = [[a, b, c, s] for a in range(4) for b in range(4) for c in range(3) for s in range(2)
            if a + b + c <= 3 and (s == 0 or a + b + c <= 1)][:n_terms]
    rng = np.random.default_rng(7)
    z0 = 2.5 if target == "f" else 2.5 ** -2
    coefs = [z0] + [float(v) for v in z0 * 0.04 * rng.uniform(-1, 1, len(exps) - 1)]
    poly = {"name": f"test-{target}-{mass_transform}", "target": target, "mass_transform": mass_transform,
            "variables": ["lift_stroke_m", "jib_stroke_m", "tip_mass_kg", "extension_m"], "m_offset_kg": off,
            "center": [0.5 * (a + b) for a, b in ranges], "half_range": [0.5 * (b - a) for a, b in ranges],
            "exponents": exps, "coefficients": coefs}
    for k in ("stage1_basis", "stage2_basis", "coefficients", "m_offset_kg"):
        body.pop(k)
    body["form"] = "polynomial"
    body["polynomial"] = poly
    body["extension"] = {"jib_stroke_range_m": body["extension"]["jib_stroke_range_m"]}
    d["schema_version"] = "3.0"
    return d


@pytest.fixture(scope="session", params=[("f", "identity"), ("inverse_square", "inverse_sqrt")],
                ids=["poly-f", "poly-inverse-square"])
def poly(patu, request) -> dict:
    return _polynomial(patu, *request.param)


@pytest.fixture(scope="session")
def make_polynomial():
    """The polynomial-map builder behind ``poly``, for a test that needs other sizes."""
    return _polynomial


@pytest.fixture
def cli(capsys):
    """Run ``freqmap ARGS`` in this process (the command tree is imported once): ``(exit code, stdout, stderr)``."""
    from freqmap.cli import invoke

    return lambda *args: tuple(invoke(*args))
