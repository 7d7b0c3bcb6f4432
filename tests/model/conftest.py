"""Fixtures shared by the model tests."""

from __future__ import annotations

import numpy as np
import pytest

from freqmap.model import OperatingPoint
from freqmap.variants import workspace_check


def _workspace_points(crane, n, seed):
    """``n`` random operating points inside the workspace (half of them extended)."""
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        x, y = rng.uniform(*crane.lift_cylinder.stroke_range_m), rng.uniform(*crane.jib_cylinder.stroke_range_m)
        s = rng.uniform(*crane.extension.extension_range_m) if rng.random() < 0.5 else 0.0
        m = rng.uniform(*crane.tip.tip_mass_range_kg)
        if bool(workspace_check(crane, x, y, s, m)[0]):
            out.append(OperatingPoint(float(x), float(y), float(s), float(m)))
    return out


@pytest.fixture
def workspace_points():
    """``workspace_points(crane, n, seed)``: ``n`` random operating points inside the workspace of ``crane``."""
    return _workspace_points
