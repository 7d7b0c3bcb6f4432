"""f1 of every shipped variant at 20 fixed points is bit-identical to the fixture written before a refactoring.

The fixture (``tests/fixtures/f1_fixture.json``, floats stored as ``float.hex``) was written by
``tests/fixtures/make_f1_fixture.py`` with the code as it stood before the architecture move. A refactoring
must reproduce it exactly; a change that is meant to move the model's results regenerates it and says why.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

FIXTURES = Path(__file__).parent / "fixtures"
sys.path.insert(0, str(FIXTURES))
from make_f1_fixture import compute  # noqa: E402

EXPECTED = json.loads((FIXTURES / "f1_fixture.json").read_text())


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_f1_bit_identical_to_fixture(name):
    got = compute(name)
    want = EXPECTED[name]
    assert len(got) == len(want) == 20
    for g, w in zip(got, want, strict=True):
        for key in ("lift_stroke_m", "jib_stroke_m", "extension_m", "tip_mass_kg"):
            assert g[key] == w[key], (name, key)
        assert g["f1_hz"] == w["f1_hz"], (name, g, float.fromhex(g["f1_hz"]), float.fromhex(w["f1_hz"]))
