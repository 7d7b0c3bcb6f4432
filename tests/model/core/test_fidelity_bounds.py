"""Fidelity refuses out-of-range fields before anything is built (issue 13: ``--elements 200`` ran 620 s and
then failed, 3000 crashed)."""

from __future__ import annotations

import math
import subprocess
import sys
import time
from pathlib import Path

import pytest

from freqmap.errors import ValidationError
from freqmap.model import CraneModel, Fidelity
from freqmap.model.core.parameters import ELEMENTS_RANGE, FIDELITY_RANGES

FREQMAP = Path(sys.executable).parent / "freqmap"


@pytest.mark.parametrize("kw", [
    {"elements_per_boom": 0}, {"elements_per_boom": 33}, {"elements_per_boom": 200}, {"elements_per_boom": 3000},
    {"elements_per_boom": 2.0}, {"elements_per_boom": True}, {"elements_pillar": 100},
    {"rigid_stiffness_n_m": 1e5}, {"rigid_stiffness_n_m": math.inf}, {"contact_stiffness_n_m": 0.0},
    {"boom_stiffness_factor": 1e3}, {"boom_stiffness_factor": math.nan}, {"gravity_m_s2": -9.81},
    {"flexible_pillar": "yes"},
])
def test_out_of_range_fidelity_is_refused(kw):
    name = next(iter(kw))
    with pytest.raises(ValidationError, match=f"Fidelity.{name}"):
        Fidelity(**kw)


def test_the_bounds_themselves_are_accepted(tj71f72):
    lo, hi = ELEMENTS_RANGE
    Fidelity(elements_per_boom=lo, elements_pillar=hi)
    for name, (a, b, _unit, why) in FIDELITY_RANGES.items():
        assert why
        Fidelity(**{name: a})
        Fidelity(**{name: b})
    assert CraneModel(tj71f72, Fidelity(elements_per_boom=hi)).n_ode2() > 400


def test_cli_refuses_many_elements_at_once():
    t0 = time.perf_counter()
    r = subprocess.run([str(FREQMAP), "linearize", "--crane", "tj71f72", "--lift-stroke", "0.33", "--jib-stroke", "0.323",
                        "--elements", "3000"], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2, r.stderr
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: Fidelity.elements_per_boom = 3000"), r.stderr
    assert "[1, 32]" in lines[0] and time.perf_counter() - t0 < 60
