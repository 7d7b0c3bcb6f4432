"""f1 of every shipped variant at 20 fixed points agrees with the fixture to 2e-6 relative.

The fixture (``tests/fixtures/f1_fixture.json``, floats stored as ``float.hex``) was written by
``tests/fixtures/make_f1_fixture.py``. The architecture move was checked bit-identical against it. The eigen
solver change of issue 15 (the inverted pencil M v = mu K v with Rayleigh-Ritz instead of the dense solve of
(K, M), ``freqmap.model.analysis.modes.lowest_eigenpairs``) moves f1 at the old solve's round-off floor (~1e-6:
eps x lambda_max with lambda_max ~ 1e14 from the stiff attachment springs), so the comparison allows 2e-6
relative. A change that is meant to move the model's results regenerates the fixture and says why.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

FIXTURES = Path(__file__).parent / "fixtures"
sys.path.insert(0, str(FIXTURES))
from make_f1_fixture import compute  # noqa: E402

#: Relative tolerance on f1 [-]: the old dense solve's round-off floor (module docstring).
F1_RTOL = 2e-6
EXPECTED = json.loads((FIXTURES / "f1_fixture.json").read_text())


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_f1_matches_the_fixture(name):
    got = compute(name)
    want = EXPECTED[name]
    assert len(got) == len(want) == 20
    for g, w in zip(got, want, strict=True):
        for key in ("lift_stroke_m", "jib_stroke_m", "extension_m", "tip_mass_kg"):
            assert g[key] == w[key], (name, key)
        got_hz, want_hz = float.fromhex(g["f1_hz"]), float.fromhex(w["f1_hz"])
        assert abs(got_hz / want_hz - 1.0) <= F1_RTOL, (name, g, got_hz, want_hz)
