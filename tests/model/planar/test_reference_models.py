"""Analytic reference models (freqmap.model.planar.reference_models) against answers known without the crane model."""

from __future__ import annotations

import math

import pytest
from scipy.optimize import brentq

from freqmap.model import (
    CantileverModel,
    CylinderArmModel,
    chamber_pressures_pa,
    hydraulic_stiffness_n_m,
    modal_analysis,
    solve_static,
)
from freqmap.variants import load_crane


def euler_bernoulli_f1(length, ei, mu, m_tip):
    """First bending frequency [Hz] of a clamped-free beam with a tip mass (characteristic equation)."""
    r = m_tip / (mu * length)

    def char(bl):
        return 1 + math.cos(bl) * math.cosh(bl) + r * bl * (math.cos(bl) * math.sinh(bl) - math.sin(bl) * math.cosh(bl))

    bl = brentq(char, 0.1, 1.875104 + 1e-3)
    return (bl / length) ** 2 * math.sqrt(ei / mu) / (2 * math.pi)


CANT = dict(length_m=3.5, ei_n_m2=2.2e7, ea_n=1.7e9, mass_per_length_kg_m=63.0, tip_mass_kg=400.0)


def _cantilever_f1(n):
    m = CantileverModel(**CANT, n_elements=n)
    return modal_analysis(m, n_modes=3, damped=False)["f1_hz"]


def test_cantilever_tip_mass_matches_euler_bernoulli():
    ref = euler_bernoulli_f1(CANT["length_m"], CANT["ei_n_m2"], CANT["mass_per_length_kg_m"], CANT["tip_mass_kg"])
    f = _cantilever_f1(4)
    err = abs(f / ref - 1)
    print(f"cantilever: EB {ref:.6f} Hz, ANCF 4 el {f:.6f} Hz, error {err:.2e}")
    assert err < 1e-3


def test_cantilever_mesh_convergence():
    ref = euler_bernoulli_f1(CANT["length_m"], CANT["ei_n_m2"], CANT["mass_per_length_kg_m"], 0.0)
    m0 = dict(CANT, tip_mass_kg=0.0)
    errs = []
    for n in (1, 2, 4, 8):
        f = modal_analysis(CantileverModel(**m0, n_elements=n), n_modes=3, damped=False)["f1_hz"]
        errs.append(abs(f / ref - 1))
    print("cantilever (no tip mass) relative error for 1, 2, 4, 8 elements:", [f"{e:.2e}" for e in errs])
    assert all(b < a for a, b in zip(errs[:-1], errs[1:], strict=True) if a > 1e-9)
    assert errs[-1] < 1e-5


def test_single_cylinder_arm_frequency_and_pressure(tj71f72):
    cyl, hyd = tj71f72.lift_cylinder, tj71f72.hydraulics
    stroke, a, r, m, mu = 0.3, 3.0, 0.6, 500.0, 10.0
    model = CylinderArmModel(cyl, hyd, stroke, arm_length_m=a, cylinder_pin_m=r, mass_kg=m,
                             arm_mass_per_length_kg_m=mu)
    solve_static(model)
    ma = modal_analysis(model, n_modes=2, damped=False)
    # hand calculation, independent of the model code: eq. 3.4 for both chambers
    a1 = math.pi / 4 * cyl.bore_diameter_m**2
    a2 = math.pi / 4 * (cyl.bore_diameter_m**2 - cyl.rod_diameter_m**2)
    v1 = a1 * stroke + cyl.dead_volume_piston_m3
    v2 = a2 * (cyl.stroke_max_m - stroke) + cyl.dead_volume_rod_m3
    k = hyd.beta_eff_pa * (a1**2 / v1 + a2**2 / v2)
    j = m * a**2 + mu * a**3 / 3  # about the pivot
    f_hand = math.sqrt(k * r**2 / j) / (2 * math.pi)
    print(f"cylinder arm: k = {k:.4e} N/m, hand {f_hand:.5f} Hz, model {ma['f1_hz']:.5f} Hz")
    assert hydraulic_stiffness_n_m(cyl, hyd, stroke) == pytest.approx(k, rel=1e-12)
    assert ma["f1_hz"] == pytest.approx(f_hand, rel=1e-3)
    # static chamber pressure = load moment / (moment arm * area), p2 = return (0)
    moment = 9.81 * (m * a + mu * a**2 / 2)
    push = -model.spring_tension_n("cylinder")
    p1, p2 = chamber_pressures_pa(cyl, push)
    assert p1 == pytest.approx(moment / (r * a1), rel=1e-4)
    assert p2 == 0.0


def test_energy_shares_of_verification_models():
    """Energy shares against the answer known without the model: a cantilever (no gravity) keeps all its
    strain energy in the beam; a closed-valve cylinder holding a (nearly rigid, EI 1e12 N m^2) arm keeps
    almost all of it in the cylinder (the arm's bending takes ~1e-5)."""
    cant = CantileverModel(length_m=3.0, ei_n_m2=2.0e6, ea_n=4.0e8, mass_per_length_kg_m=20.0, tip_mass_kg=50.0,
                           n_elements=4)
    ma = modal_analysis(cant, n_modes=3, damped=False)
    for sh in ma["shares"]:
        assert sh["strain"]["beam"] == pytest.approx(1.0, abs=1e-9)
        assert sum(sh["kinetic"].values()) == pytest.approx(1.0, abs=1e-12)
    c = load_crane("tj71f72")
    arm = CylinderArmModel(c.lift_cylinder, c.hydraulics, 0.3, arm_length_m=3.0, cylinder_pin_m=0.6, mass_kg=500.0)
    solve_static(arm)
    ma = modal_analysis(arm, n_modes=2, damped=False)
    sh = ma["shares"][ma["f1_index"]]["strain"]
    assert sh["cylinder"] == pytest.approx(1.0, abs=1e-4)
    assert 0.0 < sh["arm"] < 1e-4
