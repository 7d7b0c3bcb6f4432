"""Coefficient dictionaries for the code-generator tests: the shipped PATU 655 map (version 1) and a version-2
file with a lateral map made from it (its coefficients scaled, so the two maps differ)."""

from __future__ import annotations

import copy
import json
import sys
from pathlib import Path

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
