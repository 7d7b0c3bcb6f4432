"""Model options (:class:`Fidelity`) and the operating point of a crane (:class:`OperatingPoint`)."""

from __future__ import annotations

from dataclasses import dataclass

from freqmap.errors import ValidationError

__all__ = ["GRAVITY_M_S2", "Fidelity", "OperatingPoint"]

GRAVITY_M_S2 = 9.81


@dataclass(frozen=True)
class Fidelity:
    """Discretisation and modelling options.

    Defaults were chosen from the measured mesh convergence (``tests/model/test_build.py``): with nodes at
    every attachment point, f1 of TJ71F72 changes by less than 0.05 % from 2 to 8 elements per boom.

    Parameters
    ----------
    elements_per_boom : int
        Maximum element length is L_boom / elements_per_boom for lift boom, jib and extension (stations
        at attachment points may add elements).
    elements_pillar : int
        Same for the pillar.
    flexible_pillar : bool or None
        None: as the variant file says; False: pillar rigid (EI, EA x
        :data:`freqmap.model.beams.RIGID_FACTOR`).
    rigid_stiffness_n_m : float
        Stiffness [N/m] of the four-bar link/coupler springs and of the lumped-mass attachments.
    contact_stiffness_n_m : float
        Normal stiffness [N/m] of the extension's rear slide pad.
    boom_stiffness_factor : float
        Multiply EI and EA of all booms (verification of rigid-body statics; 10 is about the stiffest
        Newton still converges at 1e-2 N with).
    gravity_m_s2 : float
        Gravity [m/s^2].
    """

    elements_per_boom: int = 2
    elements_pillar: int = 2
    flexible_pillar: bool | None = None
    rigid_stiffness_n_m: float = 1.0e10
    contact_stiffness_n_m: float = 1.0e10
    boom_stiffness_factor: float = 1.0
    gravity_m_s2: float = GRAVITY_M_S2

    def __post_init__(self) -> None:
        if self.elements_per_boom < 1 or self.elements_pillar < 1:
            raise ValidationError(f"Fidelity: elements_per_boom={self.elements_per_boom} and elements_pillar="
                                  f"{self.elements_pillar} must be >= 1")
        if self.rigid_stiffness_n_m <= 0 or self.contact_stiffness_n_m <= 0:
            raise ValidationError("Fidelity: rigid_stiffness_n_m and contact_stiffness_n_m must be > 0")


@dataclass(frozen=True)
class OperatingPoint:
    """One operating point of a crane.

    Parameters
    ----------
    lift_stroke_m : float
        Lift cylinder stroke X [m].
    jib_stroke_m : float
        Jib cylinder stroke Y [m].
    extension_m : float
        Extension s_E [m].
    tip_mass_kg : float
        Total tip mass (gripper + rotator + payload) [kg].
    """

    lift_stroke_m: float
    jib_stroke_m: float
    extension_m: float = 0.0
    tip_mass_kg: float = 0.0
