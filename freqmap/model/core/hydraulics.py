"""Closed-valve hydraulics of a cylinder: axial oil stiffness and the static chamber pressures.

The model has no hydraulic states: a cylinder is an axial spring with the stiffness of its trapped oil
(docs/exudyn-notes.md, "Hydraulic actuators"), and its static force is split into chamber pressures only
for reporting.
"""

from __future__ import annotations

from freqmap.errors import ValidationError
from freqmap.variants import Cylinder, Hydraulics

__all__ = ["RETURN_PRESSURE_PA", "chamber_pressures_pa", "hydraulic_stiffness_n_m"]

#: Return-line pressure [Pa, gauge] assumed in the non-loaded chamber when splitting a cylinder force.
RETURN_PRESSURE_PA = 0.0


def hydraulic_stiffness_n_m(cyl: Cylinder, hyd: Hydraulics, stroke_m: float) -> float:
    """Closed-valve axial stiffness [N/m] of a cylinder at stroke ``stroke_m`` [m].

    k = beta_eff (A1^2/V1 + A2^2/V2) with V1 = A1 s + V_dead1, V2 = A2 (s_max - s) + V_dead2: eq. 3.3-3.4
    with Q_i = Q_o = 0 give dp = -beta/V dV, and dF = A1 dp1 - A2 dp2. ``trapped_chambers`` = 'piston'
    keeps only the A1 term (rod side open to a soft line), 'rod' only the A2 term.

    Parameters
    ----------
    cyl : Cylinder
        Areas [m^2], maximum stroke [m] and dead volumes [m^3].
    hyd : Hydraulics
        Effective bulk modulus [Pa] and which chambers are trapped.
    stroke_m : float
        Stroke [m].

    Returns
    -------
    float
        Axial stiffness [N/m].

    Raises
    ------
    ValidationError
        If a chamber volume is not positive at this stroke.
    """
    a1, a2 = cyl.piston_area_m2, cyl.rod_side_area_m2
    v1 = a1 * stroke_m + cyl.dead_volume_piston_m3
    v2 = a2 * (cyl.stroke_max_m - stroke_m) + cyl.dead_volume_rod_m3
    if v1 <= 0 or v2 <= 0:
        raise ValidationError(f"stroke {stroke_m:.4g} m gives a non-positive chamber volume (V1={v1:.3g}, "
                              f"V2={v2:.3g} m^3); check stroke_max_m and the dead volumes")
    k1 = hyd.beta_eff_pa * a1**2 / v1  # eq. 3.4, piston side
    k2 = hyd.beta_eff_pa * a2**2 / v2  # eq. 3.4, rod side
    return {"both": k1 + k2, "piston": k1, "rod": k2}[hyd.trapped_chambers]


def chamber_pressures_pa(cyl: Cylinder, push_force_n: float,
                         return_pressure_pa: float = RETURN_PRESSURE_PA) -> tuple[float, float]:
    """Static chamber pressures (p1 piston side, p2 rod side) [Pa, gauge] for a cylinder force [N].

    A force balance p1 A1 - p2 A2 = F has one equation for two pressures. Assumption (documented): the
    chamber that does not carry the load is at the return pressure, i.e. for a pushing force (F >= 0)
    p2 = p_return and p1 = (F + p_return A2)/A1; for a pulling force p1 = p_return and
    p2 = (p_return A1 - F)/A2. This is the valve-centred state after a move in the load direction.

    Parameters
    ----------
    cyl : Cylinder
        Piston and rod-side areas [m^2].
    push_force_n : float
        Cylinder force [N], positive pushing (compression).
    return_pressure_pa : float
        Pressure [Pa, gauge] of the chamber that does not carry the load.

    Returns
    -------
    tuple of float
        (p1, p2) [Pa, gauge].
    """
    a1, a2 = cyl.piston_area_m2, cyl.rod_side_area_m2
    if push_force_n >= 0.0:
        return (push_force_n + return_pressure_pa * a2) / a1, return_pressure_pa
    return return_pressure_pa, (return_pressure_pa * a1 - push_force_n) / a2
