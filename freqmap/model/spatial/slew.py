"""Closed-valve slew drive: a torsional oil spring about the pillar axis (:func:`slew_stiffness_n_m_rad`).

Derivation (thesis eq. 3.3-3.4 at fixed oil mass, as for the luffing cylinders in
:func:`freqmap.model.core.hydraulics.hydraulic_stiffness_n_m`): with the valve closed, a chamber of volume V
compressed by dV gains dp = -beta_eff dV / V. A slew rotation dpsi strokes each cylinder by r dpsi (r the
lever arm or pinion radius); the piston chamber of a cylinder that extends by dx loses A1 dx, its rod
chamber gains A2 dx, so its force grows by dF = beta_eff (A1^2/V1 + A2^2/V2) dx and the moment about the
slew axis by r dF = beta_eff r^2 (A1^2/V1 + A2^2/V2) dpsi. Two cylinders act in opposite directions (one
extends by r psi while the other retracts), each adding its own trapped-oil stiffness, so

    k_slew(psi) = beta_eff r^2 sum_c (A1^2 / V1c(psi) + A2^2 / V2c(psi)),
    V1c = A1 s_c + V_dead1, V2c = A2 (S - s_c) + V_dead2, s_a = S/2 + r psi, s_b = S/2 - r psi,

and with only the piston chambers trapped k = beta A1^2 r^2 (1/V1a + 1/V1b), the issue's formula. The
sum of 1/V over two opposed chambers is smallest when they are equal: the drive is softest at mid stroke
(psi = 0). The slew angle enters the model only through k_slew(psi): the model itself is never rotated
(its Rxyz nodes would be singular at 90 deg; docs/exudyn-notes.md, "Rxyz rotation parameters").
"""

from __future__ import annotations

import math

from freqmap.errors import ValidationError
from freqmap.variants import Hydraulics, Slew

__all__ = ["DRIVE_TYPES", "slew_chamber_volumes_m3", "slew_stiffness_n_m_rad"]

#: Slew drive types the model knows (both reduce to cylinders acting on a radius r).
DRIVE_TYPES = ("lever", "rack-and-pinion")
_TRAPPED = ("both", "piston", "rod")


def _check(slew: Slew, psi_rad: float) -> int:
    """Validate the drive figures that the schema cannot (choices, counts, stroke reach); returns the count."""
    if slew.drive_type not in DRIVE_TYPES:
        raise ValidationError(f"slew.drive_type = {slew.drive_type!r}: allowed values are {list(DRIVE_TYPES)}")
    if slew.trapped_chambers not in _TRAPPED:
        raise ValidationError(f"slew.trapped_chambers = {slew.trapped_chambers!r}: allowed values are "
                              f"{list(_TRAPPED)}")
    n = slew.cylinder_count
    if n not in (1.0, 2.0):
        raise ValidationError(f"slew.cylinder_count = {n!r}: expected 1 or 2")
    if slew.rod_diameter_m >= slew.bore_diameter_m:
        raise ValidationError(f"slew.rod_diameter_m = {slew.rod_diameter_m!r} m must be smaller than "
                              f"bore_diameter_m = {slew.bore_diameter_m!r} m")
    if not math.isfinite(psi_rad):
        raise ValidationError(f"slew angle psi = {psi_rad!r} rad: expected a finite number")
    lo, hi = slew.slew_angle_range_deg
    psi_deg = math.degrees(psi_rad)
    if psi_deg < lo - 1e-9 or psi_deg > hi + 1e-9:
        raise ValidationError(f"slew angle {psi_deg:.6g} deg is outside slew.slew_angle_range_deg "
                              f"[{lo:g}, {hi:g}] deg")
    half = 0.5 * slew.stroke_max_m
    if abs(slew.lever_radius_m * psi_rad) > half:
        raise ValidationError(f"slew angle {psi_deg:.6g} deg needs a stroke of +-{abs(slew.lever_radius_m * psi_rad):.4g} m "
                              f"from mid stroke; slew.stroke_max_m / 2 = {half:.4g} m")
    return int(n)


def slew_chamber_volumes_m3(slew: Slew, psi_rad: float) -> list[tuple[float, float]]:
    """Chamber volumes (V1 piston, V2 rod) [m^3] of each slew cylinder at slew angle ``psi_rad`` [rad].

    Cylinder a strokes to S/2 + r psi, cylinder b (if present) to S/2 - r psi.

    Raises
    ------
    ValidationError
        For an unknown drive type or trapped-chamber choice, a cylinder count other than 1 or 2, or an angle
        outside the range or beyond the stroke.
    """
    n = _check(slew, psi_rad)
    a1 = math.pi / 4.0 * slew.bore_diameter_m**2
    a2 = math.pi / 4.0 * (slew.bore_diameter_m**2 - slew.rod_diameter_m**2)
    half, dx = 0.5 * slew.stroke_max_m, slew.lever_radius_m * psi_rad
    out = []
    for s in (half + dx, half - dx)[:n]:
        out.append((a1 * s + slew.dead_volume_piston_m3, a2 * (slew.stroke_max_m - s) + slew.dead_volume_rod_m3))
    return out


def slew_stiffness_n_m_rad(slew: Slew, hydraulics: Hydraulics, psi_rad: float = 0.0) -> float:
    """Closed-valve torsional stiffness [N m/rad] of the slew drive at slew angle ``psi_rad`` [rad].

    k_slew = beta_eff r^2 sum_c (A1^2/V1c + A2^2/V2c) over the trapped chambers (module docstring;
    eq. 3.3-3.4 at fixed oil mass). ``hydraulics.beta_eff_pa`` is the crane's effective bulk modulus; which
    chambers are trapped is the slew's own ``trapped_chambers``.

    Parameters
    ----------
    slew : Slew
        Drive figures (``[slew]`` of the variant).
    hydraulics : Hydraulics
        Effective bulk modulus [Pa].
    psi_rad : float
        Slew angle [rad], 0 at mid stroke.

    Returns
    -------
    float
        Stiffness [N m/rad].

    Raises
    ------
    ValidationError
        See :func:`slew_chamber_volumes_m3`; also for a non-positive chamber volume.
    """
    a1 = math.pi / 4.0 * slew.bore_diameter_m**2
    a2 = math.pi / 4.0 * (slew.bore_diameter_m**2 - slew.rod_diameter_m**2)
    k = 0.0
    for v1, v2 in slew_chamber_volumes_m3(slew, psi_rad):
        if v1 <= 0 or v2 <= 0:
            raise ValidationError(f"slew: chamber volume V1={v1:.3g}, V2={v2:.3g} m^3 is not positive at "
                                  f"{math.degrees(psi_rad):.4g} deg; check stroke_max_m and the dead volumes")
        k1, k2 = a1 * a1 / v1, a2 * a2 / v2  # eq. 3.4 per chamber
        k += {"both": k1 + k2, "piston": k1, "rod": k2}[slew.trapped_chambers]
    return hydraulics.beta_eff_pa * slew.lever_radius_m**2 * k
