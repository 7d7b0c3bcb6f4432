"""Analytic reference models built from the crane's building blocks (verification of the model code).

:class:`CantileverModel` (an ANCF cantilever with a tip mass: Euler-Bernoulli) and
:class:`CylinderArmModel` (a rigid arm held by one closed-valve cylinder: a hand calculation) have answers
known without the model; ``tests/model/planar/test_reference_models.py`` compares them. Both satisfy
:class:`freqmap.model.core.interface.StructuralModel`, so the statics and modal analysis run on them unchanged.
"""

from __future__ import annotations

import numpy as np
from exudyn.itemInterface import MarkerNodePosition, NodePointGround

from freqmap.model.core.assembly import (
    SpringAccess,
    SystemBuilder,
)
from freqmap.model.core.beams import Beam
from freqmap.model.core.hydraulics import hydraulic_stiffness_n_m
from freqmap.model.core.interface import SystemCache
from freqmap.model.core.parameters import GRAVITY_M_S2, OperatingPoint
from freqmap.variants import Cylinder, Hydraulics

__all__ = ["CantileverModel", "CylinderArmModel"]


class _ReferenceModel(SpringAccess):
    """The :class:`~freqmap.model.core.interface.StructuralModel` part shared by the reference models: an
    assembled system without an operating point, tip-mass shortcut, base spring or preload estimate."""

    def __init__(self, builder: SystemBuilder, beams: dict[str, Beam]) -> None:
        builder.mbs.Assemble()
        self.builder = builder
        self.mbs = builder.mbs
        self.beams = beams
        self.cache = SystemCache()
        self.point: OperatingPoint | None = None
        self.beam_slopes: dict[str, tuple[float, float]] | None = None  # read from the nodes
        self.tip_node: tuple[int, float] | None = None
        self.base_spring: tuple[int, int, float] | None = None

    def coordinate_groups(self) -> dict[str, np.ndarray]:
        """ODE2 coordinate indices [-] per component."""
        if self.cache.coordinate_groups is None:
            self.cache.coordinate_groups = self.builder.coordinate_groups()
        return self.cache.coordinate_groups

    def static_tension_estimate_n(self) -> dict[str, float]:
        """No estimate: the statics start from zero preload."""
        return {}

    def tip_mass(self) -> None:
        """No tip-mass shortcut: Exudyn assembles the mass matrix."""
        return None


class CantileverModel(_ReferenceModel):
    """Horizontal ANCF cantilever, clamped at x = 0, with a tip point mass.

    Parameters
    ----------
    length_m : float
        Length [m].
    ei_n_m2, ea_n : float
        Bending stiffness [N m^2] and axial stiffness [N].
    mass_per_length_kg_m : float
        Distributed mass [kg/m].
    tip_mass_kg : float
        Tip point mass [kg].
    n_elements : int
        Number of ANCF elements.
    gravity_m_s2 : float
        Gravity [m/s^2]; 0 for the pure Euler-Bernoulli comparison.
    """

    def __init__(self, length_m: float, ei_n_m2: float, ea_n: float, mass_per_length_kg_m: float,
                 tip_mass_kg: float, n_elements: int, gravity_m_s2: float = 0.0) -> None:
        beam = Beam("cantilever", np.zeros(2), np.array([1.0, 0.0]), length_m, ei_n_m2, ea_n,
                    mass_per_length_kg_m, n_elements)
        beam.mesh()
        B = SystemBuilder(gravity_m_s2)
        B.add_beam(beam, np.zeros(2), 0.0, "beam")
        for k in range(4):  # clamp all four coordinates (docs/exudyn-notes.md, "Clamping an ANCF node")
            B.fix_coordinate(beam.nodes[0], k)
        B.add_mass("tip", beam, length_m, 0.0, tip_mass_kg, np.array([length_m, 0.0]), "tip", 1.0)
        super().__init__(B, {"beam": beam})


class CylinderArmModel(_ReferenceModel):
    """Rigid arm on a pivot, held by one closed-valve cylinder, with a point mass.

    The arm (a very stiff ANCF beam of length ``arm_length_m``) pivots at the origin, horizontal; the
    cylinder pushes at ``cylinder_pin_m`` along the arm from a base pin straight below it at distance
    ``cylinder.min_length_m + stroke_m`` (so the cylinder stands perpendicular to the arm), and the mass
    sits at the arm's end.

    Parameters
    ----------
    cylinder : Cylinder
    hydraulics : Hydraulics
    stroke_m : float
        Cylinder stroke [m].
    arm_length_m, cylinder_pin_m : float
        Arm length and distance of the cylinder pin from the pivot [m].
    mass_kg : float
        Point mass at the arm's end [kg].
    arm_mass_per_length_kg_m : float
        Arm mass per length [kg/m].
    gravity_m_s2 : float
        Gravity [m/s^2].
    n_elements : int
        Number of ANCF elements of the arm.

    Attributes
    ----------
    stiffness_n_m : float
        Closed-valve cylinder stiffness [N/m].
    cylinder : Cylinder
    """

    def __init__(self, cylinder: Cylinder, hydraulics: Hydraulics, stroke_m: float, arm_length_m: float,
                 cylinder_pin_m: float, mass_kg: float, arm_mass_per_length_kg_m: float = 1.0,
                 gravity_m_s2: float = GRAVITY_M_S2, n_elements: int = 2) -> None:
        ei = 1e12
        beam = Beam("arm", np.zeros(2), np.array([1.0, 0.0]), arm_length_m, ei, 1e13, arm_mass_per_length_kg_m,
                    n_elements)
        beam.add_station(cylinder_pin_m)
        beam.mesh()
        B = SystemBuilder(gravity_m_s2)
        B.add_beam(beam, np.zeros(2), 0.0, "arm")
        B.fix_coordinate(beam.nodes[0], 0)
        B.fix_coordinate(beam.nodes[0], 1)
        B.add_mass("tip", beam, arm_length_m, 0.0, mass_kg, np.array([arm_length_m, 0.0]), "tip", 1.0)
        length = cylinder.min_length_m + stroke_m
        nb = B.mbs.AddNode(NodePointGround(referenceCoordinates=[cylinder_pin_m, -length, 0.0]))
        mb = B.mbs.AddMarker(MarkerNodePosition(nodeNumber=nb))
        k = hydraulic_stiffness_n_m(cylinder, hydraulics, stroke_m)
        B.add_spring("cylinder", "cylinder", mb, B.marker(beam, cylinder_pin_m, 0.0), length, k)
        super().__init__(B, {"arm": beam})
        self.stiffness_n_m = k
        self.cylinder = cylinder
