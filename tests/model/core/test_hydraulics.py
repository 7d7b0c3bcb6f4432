"""Closed-valve cylinder stiffness and chamber-pressure split (freqmap.model.core.hydraulics)."""

from __future__ import annotations

import pytest

from freqmap.model import chamber_pressures_pa, hydraulic_stiffness_n_m


def test_trapped_chamber_options(tj71f72):
    from freqmap.variants import replace_figure

    cyl = tj71f72.lift_cylinder
    kb = hydraulic_stiffness_n_m(cyl, tj71f72.hydraulics, 0.3)
    kp = hydraulic_stiffness_n_m(cyl, replace_figure(tj71f72, "hydraulics.trapped_chambers", "piston").hydraulics, 0.3)
    kr = hydraulic_stiffness_n_m(cyl, replace_figure(tj71f72, "hydraulics.trapped_chambers", "rod").hydraulics, 0.3)
    assert kb == pytest.approx(kp + kr, rel=1e-12)
    assert kp > kr > 0


def test_pulling_force_pressure_split(tj71f72):
    cyl = tj71f72.jib_cylinder
    p1, p2 = chamber_pressures_pa(cyl, -10_000.0)
    assert p1 == 0.0 and p2 == pytest.approx(10_000.0 / cyl.rod_side_area_m2)
