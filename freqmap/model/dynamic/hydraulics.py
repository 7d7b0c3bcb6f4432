"""Limits of the time-domain hydraulics: cavitation floor, port relief valves, end stops and cushions.

Pure functions on one chamber or one cylinder; :class:`freqmap.model.dynamic.crane.DynamicCrane` calls them at
the start of every integration step.

Cavitation (oil mass conserved). A chamber holds its oil volume; eq. 3.4 (dp = beta / V (Q dt - dV)) moves
the pressure while the chamber is full. Where the pressure would fall below the vapour pressure p_v
(``hydraulics.vapour_pressure_pa``, gauge), it stays at p_v and the oil that is missing is kept as a void
volume V_void = (p_v - p) V / beta; further expansion grows the void, inflow and compression fill it, and only
a full chamber (V_void = 0) is stiff again. A cavitated chamber has no oil stiffness (its pressure is constant).

Relief. A port relief valve on each chamber opens above ``relief_pressure_pa`` with a linear characteristic,
Q = Q_N (p - p_r) / dp_o (``relief_override_pa``: the rise above the setting at the valve's nominal flow Q_N),
to tank; integrated implicitly (p' = (p + a p_r) / (1 + a), a = beta h Q_N / (V dp_o)), stable for any step.

End stops. At both stroke ends (stroke 0 and ``stroke_max_m``) the piston meets the cylinder head: a one-sided
spring-damper (``end_stop_stiffness_n_m``, ``end_stop_damping_n_s_m``) on the cylinder's axial spring element,
pushing the stroke back inside and never pulling (the damping is dropped where it would make the contact
adhesive). A cushion (``cushion_length_m`` > 0) adds ``cushion_damping_n_s_m`` inside its length at either end
while the piston moves towards that end (the throttled outflow of the cushion spear).

Defaults for a variant that gives none of these (stated assumptions, :data:`DEFAULTS`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from freqmap.variants import Cylinder, Hydraulics

__all__ = ["DEFAULTS", "CylinderLimits", "EndStopState", "cylinder_limits", "end_stop", "relief_step",
           "volume_step"]

#: Defaults where a variant gives no figure (each a stated assumption):
#: vapour pressure -0.095 MPa gauge (about 6 kPa absolute: mineral oil's vapour pressure is below 0.1 kPa, the
#: release of dissolved air starts at a few kPa absolute); relief 1.2 x the supply pressure (port relief valves
#: of mobile valves are set 10-20 % over the pump's setting) with a 2 MPa override at the valve's nominal flow;
#: end-stop contact 1e9 N/m (axial stiffness EA/L of a 80 mm steel rod of about 1 m: 1.0e9 N/m), damping
#: 1e6 N s/m (damping ratio about 0.15 against 10 t of boom mass reduced to the cylinder); no cushion.
DEFAULTS = {"vapour_pressure_pa": -0.095e6, "relief_factor": 1.2, "relief_override_pa": 2.0e6,
            "end_stop_stiffness_n_m": 1.0e9, "end_stop_damping_n_s_m": 1.0e6, "cushion_length_m": 0.0,
            "cushion_damping_n_s_m": 0.0}


@dataclass(frozen=True)
class CylinderLimits:
    """The limits of one cylinder in SI units (:func:`cylinder_limits`)."""

    vapour_pressure_pa: float
    relief_pressure_pa: float
    relief_override_pa: float
    end_stop_stiffness_n_m: float
    end_stop_damping_n_s_m: float
    cushion_length_m: float
    cushion_damping_n_s_m: float


def _or(value: float | None, default: float) -> float:
    return float(default if value is None else value)


def cylinder_limits(cyl: Cylinder, hyd: Hydraulics) -> CylinderLimits:
    """The variant's figures for ``cyl``, :data:`DEFAULTS` where it gives none."""
    d = DEFAULTS
    return CylinderLimits(
        _or(hyd.vapour_pressure_pa, d["vapour_pressure_pa"]),
        _or(hyd.relief_pressure_pa, d["relief_factor"] * hyd.supply_pressure_pa),
        _or(hyd.relief_override_pa, d["relief_override_pa"]),
        _or(cyl.end_stop_stiffness_n_m, d["end_stop_stiffness_n_m"]),
        _or(cyl.end_stop_damping_n_s_m, d["end_stop_damping_n_s_m"]),
        _or(cyl.cushion_length_m, d["cushion_length_m"]),
        _or(cyl.cushion_damping_n_s_m, d["cushion_damping_n_s_m"]))


def volume_step(p_pa: float, void_m3: float, dv_m3: float, v_m3: float, beta_pa: float,
                vapour_pa: float) -> tuple[float, float]:
    """Pressure [Pa] and void volume [m^3] of a chamber after its oil has ``dv_m3`` more room [m^3].

    ``dv_m3`` = chamber volume growth - inflow volume (eq. 3.4: dp = -beta / V dv while the chamber is
    full). The oil mass is conserved: the pressure stops at ``vapour_pa`` and the rest becomes void.
    """
    if void_m3 > 0.0:
        void_m3 += dv_m3
        if void_m3 >= 0.0:
            return vapour_pa, void_m3
        p_pa, void_m3 = vapour_pa - beta_pa / v_m3 * void_m3, 0.0  # the void is filled: compress the rest
        return p_pa, void_m3
    p_pa -= beta_pa / v_m3 * dv_m3
    if p_pa < vapour_pa:
        return vapour_pa, (vapour_pa - p_pa) * v_m3 / beta_pa
    return p_pa, 0.0


def relief_step(p_pa: float, v_m3: float, beta_pa: float, h_s: float, relief_pa: float, override_pa: float,
                nominal_flow_m3_s: float) -> tuple[float, float]:
    """Chamber pressure [Pa] after one implicit step of the port relief valve, and the relieved volume [m^3]."""
    if p_pa <= relief_pa:
        return p_pa, 0.0
    a = beta_pa * h_s * nominal_flow_m3_s / (v_m3 * override_pa)
    p_new = (p_pa + a * relief_pa) / (1.0 + a)
    return p_new, (p_pa - p_new) * v_m3 / beta_pa


@dataclass(frozen=True)
class EndStopState:
    """What the end stops and cushions add to a cylinder's spring element for one step.

    ``tension_n`` force [N] (tension positive), ``stiffness_n_m`` and ``damping_n_s_m`` added to the
    element, ``contact`` -1 (at zero stroke), +1 (at full stroke) or 0.
    """

    tension_n: float
    stiffness_n_m: float
    damping_n_s_m: float
    contact: int


def end_stop(stroke_m: float, rate_m_s: float, stroke_max_m: float, lim: CylinderLimits) -> EndStopState:
    """End-stop contact and cushion of a cylinder at ``stroke_m`` [m] moving at ``rate_m_s`` [m/s]."""
    k, c = lim.end_stop_stiffness_n_m, lim.end_stop_damping_n_s_m
    over, under = stroke_m - stroke_max_m, -stroke_m
    if over > 0.0 or under > 0.0:
        sign = 1 if over > 0.0 else -1
        pen = over if sign > 0 else under
        f = k * pen  # pushes the stroke back inside: tension at full stroke, compression at zero stroke
        # no adhesion: keep the damping only while the contact force stays pressing
        damp = c if f + c * sign * rate_m_s >= 0.0 else 0.0
        return EndStopState(sign * f, k, damp, sign)
    cl = lim.cushion_length_m
    if cl > 0.0 and ((over > -cl and rate_m_s > 0.0) or (under > -cl and rate_m_s < 0.0)):
        return EndStopState(0.0, 0.0, lim.cushion_damping_n_s_m, 0)
    return EndStopState(0.0, 0.0, 0.0, 0)


def cavitated(void_m3: float) -> bool:
    """True while a chamber holds a void (no oil stiffness)."""
    return void_m3 > 0.0 and math.isfinite(void_m3)
