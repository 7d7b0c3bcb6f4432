"""Assembly of one Exudyn system from beams, point masses, springs and joints (:class:`SystemBuilder`).

Shared by the crane (:mod:`freqmap.model.planar.build`) and the analytic reference models
(:mod:`freqmap.model.planar.reference_models`). The choices that make the linearisation exact are made here:

* pins between *coincident node positions* are ``ObjectJointRevolute2D`` (linear constraints, so the
  missing geometric stiffness of Exudyn's constraints does not matter: docs/exudyn-notes.md, "Geometric
  stiffness of constraints");
* every connection that involves an offset is a spring element (``ObjectConnectorSpringDamper``,
  ``ObjectConnectorCartesianSpringDamper``), whose analytic Jacobian carries the geometric stiffness of its
  force;
* a point mass off a beam axis is a mass node tied to an offset marker by a stiff Cartesian spring.

The spring accessors (:func:`set_spring_preload`, :func:`spring_length_m`, :func:`spring_tension_n`)
follow Exudyn's sign conventions (docs/exudyn-notes.md, "Spring-damper signs").
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import exudyn as exu
import numpy as np
from exudyn.itemInterface import (
    CoordinateConstraint,
    CoordinateSpringDamper,
    LoadMassProportional,
    MarkerBodyMass,
    MarkerBodyPosition,
    MarkerNodeCoordinate,
    MarkerNodePosition,
    NodePoint2D,
    NodePointGround,
    ObjectANCFCable2D,
    ObjectConnectorCartesianSpringDamper,
    ObjectConnectorSpringDamper,
    ObjectGround,
    ObjectJointRevolute2D,
    ObjectMassPoint2D,
    Point2DS1,
)

from freqmap.model.core.beams import ON_AXIS_TOL_M, STATION_MERGE_M, Beam

__all__ = ["ON_AXIS_TOL_M", "SpringAccess", "SpringInfo", "SystemBuilder", "set_spring_preload", "spring_length_m", "spring_tension_n"]


@dataclass
class SpringInfo:
    """An axial spring of the model (cylinder, link, coupler, contact).

    Attributes
    ----------
    name : str
    kind : str
        'cylinder', 'rigid' (link, coupler) or 'contact' (rear slide pad).
    obj : int
        Exudyn object number.
    markers : tuple of int
        The two marker numbers (pin positions).
    reference_length_m : float
        Unstretched length [m].
    stiffness_n_m : float
        Axial stiffness [N/m].
    preload_n : float
        Preload [N], tension positive (Exudyn's ``force`` parameter).
    """

    name: str
    kind: str
    obj: int
    markers: tuple
    reference_length_m: float = 0.0
    stiffness_n_m: float = 0.0
    preload_n: float = 0.0


def set_spring_preload(mbs: exu.MainSystem, spring: SpringInfo, tension_n: float) -> None:
    """Set a spring's preload [N] (tension positive, Exudyn convention) without re-assembling."""
    spring.preload_n = float(tension_n)
    mbs.SetObjectParameter(spring.obj, "force", spring.preload_n)


def spring_length_m(mbs: exu.MainSystem, spring: SpringInfo, configuration=None) -> float:
    """Pin-to-pin length [m] of ``spring`` in ``configuration`` (default: current)."""
    cfg = configuration or exu.ConfigurationType.Current
    if cfg == exu.ConfigurationType.Current:  # one call instead of two marker positions (within 1 ulp)
        return float(mbs.GetObjectOutput(spring.obj, exu.OutputVariableType.Distance))
    m0, m1 = spring.markers
    p0 = mbs.GetMarkerOutput(m0, exu.OutputVariableType.Position, cfg)
    p1 = mbs.GetMarkerOutput(m1, exu.OutputVariableType.Position, cfg)
    return math.hypot(p1[0] - p0[0], p1[1] - p0[1])


def spring_tension_n(mbs: exu.MainSystem, spring: SpringInfo) -> float:
    """Current spring force [N], tension positive (Exudyn ``ForceLocal``)."""
    return float(mbs.GetObjectOutput(spring.obj, exu.OutputVariableType.ForceLocal))


class SpringAccess:
    """The spring part of :class:`~freqmap.model.core.interface.StructuralModel` for a model holding its Exudyn
    system as ``mbs`` and its :class:`SystemBuilder` as ``builder`` (the planar and the reference models)."""

    @property
    def springs(self) -> dict[str, SpringInfo]:
        """Axial springs of the current build by name."""
        return self.builder.springs

    def set_preload(self, name: str, tension_n: float) -> None:
        """Set the preload [N] (tension positive, Exudyn convention) of spring ``name`` without re-assembling."""
        set_spring_preload(self.mbs, self.builder.springs[name], tension_n)

    def spring_length_m(self, name: str, configuration=None) -> float:
        """Pin-to-pin length [m] of spring ``name`` (default: current configuration)."""
        return spring_length_m(self.mbs, self.builder.springs[name], configuration)

    def spring_tension_n(self, name: str) -> float:
        """Current force [N] of spring ``name``, tension positive (Exudyn ``ForceLocal``)."""
        return spring_tension_n(self.mbs, self.builder.springs[name])


class SystemBuilder:
    """One Exudyn system under construction: beams, masses, springs, gravity loads and their bookkeeping.

    Parameters
    ----------
    gravity_m_s2 : float
        Gravity [m/s^2] (downwards, -y).
    stiffness_damping_s : float
        Stiffness-proportional structural damping [s] of the beams (bending and axial damping = this x EI, EA).

    Attributes
    ----------
    groups : dict
        Component -> node numbers (for :meth:`coordinate_groups`).
    gravity_loads : list of int
        Load numbers of the mass-proportional gravity loads.
    mass_points : dict
        Name -> Exudyn object number of each point mass.
    free_mass_nodes : dict
        Name -> (node, beam marker, (s, t) [m]) of each point mass off a beam axis.
    springs : dict
        Name -> :class:`SpringInfo`.
    """

    def __init__(self, gravity_m_s2: float, stiffness_damping_s: float = 0.0) -> None:
        self.system_container = exu.SystemContainer()
        self.mbs = self.system_container.AddSystem()
        self.gravity_m_s2 = gravity_m_s2
        self.stiffness_damping_s = stiffness_damping_s
        self.ground = self.mbs.AddObject(ObjectGround())
        self.ground_node = self.mbs.AddNode(NodePointGround())
        self.ground_coord = self.mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=self.ground_node, coordinate=0))
        self.groups: dict[str, list[int]] = {}
        self.gravity_loads: list[int] = []
        self.mass_points: dict[str, int] = {}
        self.free_mass_nodes: dict[str, tuple[int, int, np.ndarray]] = {}
        self.springs: dict[str, SpringInfo] = {}

    def add_beam(self, beam: Beam, origin: np.ndarray, angle: float, group: str) -> None:
        """ANCF cable elements of a meshed ``beam`` in a body frame at ``origin`` [m], ``angle`` [rad]."""
        pts, (sx, sy) = beam.global_node_list(origin, angle)
        mbs = self.mbs
        beta = self.stiffness_damping_s
        beam.nodes = [mbs.AddNode(Point2DS1(referenceCoordinates=[x, y, sx, sy])) for x, y in pts]
        beam.elements = []
        for i in range(len(pts) - 1):
            le = float(beam.s_nodes[i + 1] - beam.s_nodes[i])
            e = mbs.AddObject(ObjectANCFCable2D(nodeNumbers=[beam.nodes[i], beam.nodes[i + 1]], length=le,
                                                massPerLength=beam.mu, bendingStiffness=beam.ei,
                                                axialStiffness=beam.ea, bendingDamping=beta * beam.ei,
                                                axialDamping=beta * beam.ea))
            beam.elements.append(e)
            self.add_gravity(e)
        self.groups.setdefault(group, []).extend(beam.nodes)

    def add_gravity(self, body: int) -> None:
        """Mass-proportional gravity load on ``body``."""
        m = self.mbs.AddMarker(MarkerBodyMass(bodyNumber=body))
        self.gravity_loads.append(self.mbs.AddLoad(LoadMassProportional(markerNumber=m,
                                                                        loadVector=[0.0, -self.gravity_m_s2, 0.0])))

    def marker(self, beam: Beam, s: float, t: float) -> int:
        """Marker at axis coordinate s [m] with lateral offset t [m] (a rigid lug; a node marker on the axis)."""
        if abs(t) < ON_AXIS_TOL_M:
            j = int(np.argmin(np.abs(beam.s_nodes - s)))
            if abs(beam.s_nodes[j] - s) < 1e-6:
                return self.mbs.AddMarker(MarkerNodePosition(nodeNumber=beam.nodes[j]))
        i, x = beam.locate(s)
        return self.mbs.AddMarker(MarkerBodyPosition(bodyNumber=beam.elements[i], localPosition=[x, t, 0.0]))

    def add_mass(self, name: str, beam: Beam, s: float, t: float, mass: float, pos_global: np.ndarray,
                 group: str, stiffness: float) -> None:
        """Point mass [kg] at (s, t) [m] of ``beam``: on the node if on the axis at a node, else a node at
        ``pos_global`` [m] tied to the (offset) marker by a Cartesian spring of ``stiffness`` [N/m]."""
        j = int(np.argmin(np.abs(beam.s_nodes - s)))
        if abs(t) < ON_AXIS_TOL_M and abs(beam.s_nodes[j] - s) <= STATION_MERGE_M:
            mp = self.mbs.AddObject(ObjectMassPoint2D(nodeNumber=beam.nodes[j], mass=mass))
        else:
            n = self.mbs.AddNode(NodePoint2D(referenceCoordinates=[pos_global[0], pos_global[1]]))
            mp = self.mbs.AddObject(ObjectMassPoint2D(nodeNumber=n, mass=mass))
            mk = self.marker(beam, s, t)
            mn = self.mbs.AddMarker(MarkerNodePosition(nodeNumber=n))
            self.mbs.AddObject(ObjectConnectorCartesianSpringDamper(markerNumbers=[mk, mn],
                                                                    stiffness=[stiffness, stiffness, 0.0]))
            self.free_mass_nodes[name] = (n, mk, np.array([s, t]))
            self.groups.setdefault(group, []).append(n)
        self.mass_points[name] = mp
        self.add_gravity(mp)

    def add_spring(self, name: str, kind: str, m0: int, m1: int, length: float, stiffness: float,
                   preload: float = 0.0, damping: float = 0.0) -> SpringInfo:
        """Axial spring between markers ``m0``, ``m1``: length [m], stiffness [N/m], preload [N, tension
        positive], damping [N s/m]."""
        o = self.mbs.AddObject(ObjectConnectorSpringDamper(markerNumbers=[m0, m1], referenceLength=length,
                                                           stiffness=stiffness, damping=damping, force=preload))
        info = SpringInfo(name, kind, o, (m0, m1), length, stiffness, preload)
        self.springs[name] = info
        return info

    def revolute(self, node0: int, node1: int) -> int:
        """Revolute joint between two coincident nodes (a linear constraint)."""
        m0 = self.mbs.AddMarker(MarkerNodePosition(nodeNumber=node0))
        m1 = self.mbs.AddMarker(MarkerNodePosition(nodeNumber=node1))
        return self.mbs.AddObject(ObjectJointRevolute2D(markerNumbers=[m0, m1]))

    def fix_coordinate(self, node: int, coordinate: int) -> int:
        """Fix one coordinate of ``node`` (a linear constraint to ground)."""
        m = self.mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=node, coordinate=coordinate))
        return self.mbs.AddObject(CoordinateConstraint(markerNumbers=[self.ground_coord, m]))

    def coordinate_spring(self, node: int, coordinate: int, stiffness: float) -> int:
        """Spring [N/m or N m/rad per unit coordinate] from one coordinate of ``node`` to ground."""
        m = self.mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=node, coordinate=coordinate))
        return self.mbs.AddObject(CoordinateSpringDamper(markerNumbers=[self.ground_coord, m], stiffness=stiffness))

    def coordinate_groups(self) -> dict[str, np.ndarray]:
        """ODE2 coordinate indices [-] of each component (after Assemble)."""
        out = {}
        for g, nodes in self.groups.items():
            idx = []
            for n in nodes:
                i0 = self.mbs.GetNodeODE2Index(n)
                nc = len(self.mbs.GetNodeParameter(n, "referenceCoordinates"))
                idx.extend(range(i0, i0 + nc))
            out[g] = np.array(idx, dtype=int)
        return out
