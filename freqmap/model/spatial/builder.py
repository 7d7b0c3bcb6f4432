"""The 3D crane model's Exudyn system under construction (:class:`SpatialBuilder`) and the placement rules
the build and the re-pose of :class:`freqmap.model.spatial.model.SpatialCraneModel` share.

Geometrically exact beams on Rxyz nodes with MacNeal's residual bending flexibility, position markers on
the beams (a rigid lug off the axis when offset), point masses, axial, Cartesian and coordinate springs,
linear coordinate constraints, and the bookkeeping the tangent's differences and the re-pose read (which
nodes a force couples, where every marker and mass sits in the mesh). Every value a re-pose writes is
computed by the same function as at the build (:func:`beam_reference`, :meth:`SpatialBuilder.section`,
:func:`marker_placement`), so a re-posed system equals a fresh build bit for bit.
"""

from __future__ import annotations

import math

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
    NodePoint,
    NodePointGround,
    NodeRigidBodyRxyz,
    ObjectBeamGeometricallyExact,
    ObjectConnectorCartesianSpringDamper,
    ObjectConnectorSpringDamper,
    ObjectGround,
    ObjectMassPoint,
)

from freqmap.model.core.assembly import ON_AXIS_TOL_M, SpringInfo
from freqmap.model.core.beams import STATION_MERGE_M, Beam

__all__ = ["LUG_AT_NODE_M", "SpatialBuilder", "beam_reference", "marker_placement", "mass_node_index",
           "residual_flexibility_section"]

#: An offset marker within this distance [m] of an element end moves with that node's rotation only.
LUG_AT_NODE_M = 1e-12


def residual_flexibility_section(stiff: tuple, le: float) -> tuple:
    """Section stiffness of one element with MacNeal's residual bending flexibility in the shear terms.

    A two-node element with linear interpolation and one-point integration bends too stiffly by a term of
    order (le / wavelength)^2 (a cantilever with a tip mass: +0.72 % at 4 elements, +0.16 % at 8). Adding
    le^2 / (12 EI) to the shear flexibility, GA_eff = 1 / (1/GA + le^2 / (12 EI)), makes the element's
    static stiffness equal to the cubic Euler-Bernoulli element's for end loads (MacNeal 1978); shear in
    local y pairs with bending about local z, shear in z with bending about y.

    Parameters
    ----------
    stiff : tuple
        (EA, GA_y, GA_z, GJ, EI_y, EI_z) [N, N m^2].
    le : float
        Element length [m].
    """
    ea, ga_y, ga_z, gj, ei_y, ei_z = stiff
    return (ea, 1.0 / (1.0 / ga_y + le * le / (12.0 * ei_z)), 1.0 / (1.0 / ga_z + le * le / (12.0 * ei_y)),
            gj, ei_y, ei_z)


def beam_reference(beam: Beam, origin, angle: float) -> tuple[list, float, np.ndarray]:
    """Global node positions [m] of a meshed ``beam`` in the body frame (``origin`` [m], ``angle`` [rad]), the
    reference luffing angle [rad] of its nodes and its rotation matrix (build and re-pose alike)."""
    pts, (sx, sy) = beam.global_node_list(origin, angle)
    th = math.atan2(sy, sx)
    c, s = math.cos(th), math.sin(th)
    return pts, th, np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def marker_placement(beam: Beam, s: float, t: float) -> tuple[tuple, list | None]:
    """Where a marker at (s, t) [m] sits in ``beam``'s mesh: (('node', j), None) on the axis at node j, else
    (('elem', i, ends), local position [m]) in element i, ``ends`` the element's node indices within
    ``LUG_AT_NODE_M`` of the point."""
    if abs(t) < ON_AXIS_TOL_M:
        j = int(np.argmin(np.abs(beam.s_nodes - s)))
        if abs(beam.s_nodes[j] - s) < 1e-6:
            return ("node", j), None
    i, x = beam.locate(s)
    le = float(beam.s_nodes[i + 1] - beam.s_nodes[i])
    ends = tuple(j for j, d in ((i, x), (i + 1, le - x)) if abs(d) <= LUG_AT_NODE_M)
    return ("elem", i, ends), [x - 0.5 * le, t, 0.0]


def mass_node_index(beam: Beam, s: float, t: float) -> int | None:
    """Node index of a point mass at (s, t) [m] on ``beam``: on the axis at a node, else None (own node)."""
    j = int(np.argmin(np.abs(beam.s_nodes - s)))
    return j if abs(t) < ON_AXIS_TOL_M and abs(beam.s_nodes[j] - s) <= STATION_MERGE_M else None


class SpatialBuilder:
    """One 3D Exudyn system under construction (the attributes :func:`freqmap.model.solve_static` reads:
    ``mbs``, ``gravity_m_s2``, ``gravity_loads``; and the bookkeeping of :class:`SpatialCraneModel`).

    Parameters
    ----------
    gravity_m_s2 : float
        Gravity [m/s^2] (downwards, -y).
    stiffness_damping_s : float
        Stiffness-proportional damping [s] of the beams.
    """

    def __init__(self, gravity_m_s2: float, stiffness_damping_s: float = 0.0) -> None:
        self.system_container = exu.SystemContainer()
        self.mbs = self.system_container.AddSystem()
        self.gravity_m_s2 = gravity_m_s2
        self.stiffness_damping_s = stiffness_damping_s
        self.ground = self.mbs.AddObject(ObjectGround())
        gn = self.mbs.AddNode(NodePointGround())
        self.ground_coord = self.mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=gn, coordinate=0))
        self.groups: dict[str, list[int]] = {}
        self.gravity_loads: list[int] = []
        self.mass_points: dict[str, int] = {}
        self.springs: dict[str, SpringInfo] = {}
        #: (object, coordinate spring name) of the base angle springs: 'base_pitch', 'base_roll', 'slew_drive'
        self.coordinate_springs: dict[str, tuple[int, int, int, float]] = {}
        #: Cartesian springs: name -> (object, marker0, marker1, stiffness per axis [N/m])
        self.cartesian_springs: dict[str, tuple[int, int, int, tuple]] = {}
        #: per beam: list of (element, length [m], stiffness diag, reference rotation 3x3, node numbers)
        self.elements: dict[str, list] = {}
        #: nodes of elements that carry a marker off the beam axis (their angle columns of K are completed
        #: by a central difference: docs/exudyn-notes.md, "Offset markers on 3D beams")
        self.offset_nodes: set[int] = set()
        #: the nodes whose rotation moves a ``MarkerBodyPosition`` (the node at the marker, or both of a
        #: mid-element marker): their angle columns of the hybrid tangent come from differences
        self.lug_nodes: set[int] = set()
        #: nodes whose coordinates each node's forces depend on (elements and connectors), for the
        #: column grouping of the tangent's finite differences
        self.node_links: dict[int, set[int]] = {}
        self.marker_nodes: dict[int, tuple[int, ...]] = {}
        #: where each marker and point mass sits in the mesh (the re-pose checks these are unchanged):
        #: marker -> [beam, s [m], t [m], placement]; (beam, s, t, placement) per point mass on a beam
        self.placements: dict[int, list] = {}
        self.mass_places: list[tuple] = []
        #: point-mass nodes off the beams: (node, beam, s [m], t [m]); section (stiff, inertia) per beam
        self.free_nodes: list[tuple] = []
        self.sections: dict[str, tuple] = {}
        #: pins as ((beam, node index), (beam, node index)); the J10 node; lateral-hold lug markers
        self.pin_indices: tuple = ()
        self.j10_node: int | None = None
        self.lateral_lugs: dict[int, str] = {}

    def link(self, nodes) -> None:
        """Record that the forces of an element or connector couple ``nodes``."""
        nodes = {int(x) for x in nodes}
        for a in nodes:
            self.node_links.setdefault(a, {a}).update(nodes)

    def node_marker(self, node: int) -> int:
        """Position marker on a node."""
        m = self.mbs.AddMarker(MarkerNodePosition(nodeNumber=node))
        self.marker_nodes[m] = (int(node),)
        return m

    def add_gravity(self, body: int) -> None:
        """Mass-proportional gravity load on ``body``."""
        m = self.mbs.AddMarker(MarkerBodyMass(bodyNumber=body))
        self.gravity_loads.append(self.mbs.AddLoad(LoadMassProportional(
            markerNumber=m, loadVector=[0.0, -self.gravity_m_s2, 0.0])))

    def add_beam(self, beam: Beam, origin, angle: float, group: str, stiff: tuple, inertia: tuple) -> None:
        """Geometrically exact elements of a meshed ``beam`` in the body frame (``origin`` [m], ``angle`` [rad]).

        ``stiff`` = (EA, GA, GA, GJ, EI_lat, EI) [N, N m^2], ``inertia`` = (rho J, rho I_y, rho I_z) [kg m].
        """
        pts, th, rot = beam_reference(beam, origin, angle)
        mbs = self.mbs
        beam.nodes = [mbs.AddNode(NodeRigidBodyRxyz(referenceCoordinates=[x, y, 0.0, 0.0, 0.0, th]))
                      for x, y in pts]
        beam.elements = []
        self.elements[group] = []
        self.sections[group] = (stiff, inertia)
        for i in range(len(pts) - 1):
            le, k_el, sec = self.section(beam, i, stiff, inertia)
            e = mbs.AddObject(ObjectBeamGeometricallyExact(nodeNumbers=[beam.nodes[i], beam.nodes[i + 1]],
                                                           length=le, sectionData=sec))
            beam.elements.append(e)
            self.elements[group].append((e, le, np.array(k_el, float), rot, (beam.nodes[i], beam.nodes[i + 1])))
            self.link((beam.nodes[i], beam.nodes[i + 1]))
            self.add_gravity(e)
        self.groups.setdefault(group, []).extend(beam.nodes)

    def section(self, beam: Beam, i: int, stiff: tuple, inertia: tuple) -> tuple[float, tuple, exu.BeamSection]:
        """Length [m], stiffness diag and Exudyn section of element ``i`` of ``beam`` (build and re-pose)."""
        le = float(beam.s_nodes[i + 1] - beam.s_nodes[i])
        sec = exu.BeamSection()
        k_el = residual_flexibility_section(stiff, le)
        sec.stiffnessMatrix = np.diag(k_el).tolist()
        sec.dampingMatrix = (self.stiffness_damping_s * np.diag(k_el)).tolist()
        sec.inertia = np.diag(inertia).tolist()
        sec.massPerLength = float(beam.mu)
        return le, k_el, sec

    def marker(self, beam: Beam, s: float, t: float) -> int:
        """Position marker at axis coordinate s [m], in-plane offset t [m] (a rigid lug off the axis).

        The element's local x runs over [-le/2, le/2]; :meth:`Beam.locate` always returns an element that
        contains the point (docs/exudyn-notes.md, "Markers outside their element").
        """
        place, local = marker_placement(beam, s, t)
        if place[0] == "node":
            m = self.node_marker(beam.nodes[place[1]])
            self.placements[m] = [beam.name, s, t, place]
            return m
        i, ends = place[1], place[2]
        if abs(t) >= ON_AXIS_TOL_M:
            self.offset_nodes.update((int(beam.nodes[i]), int(beam.nodes[i + 1])))
        # the rotations that move the marker point (at an element end only that node's; else both, on the
        # axis too: a mass at a dropped optional station): the hybrid tangent's difference columns
        self.lug_nodes.update(int(beam.nodes[j]) for j in (ends or (i, i + 1)))
        m = self.mbs.AddMarker(MarkerBodyPosition(bodyNumber=beam.elements[i], localPosition=local))
        self.marker_nodes[m] = (int(beam.nodes[i]), int(beam.nodes[i + 1]))
        self.placements[m] = [beam.name, s, t, place]
        return m

    def add_mass(self, name: str, beam: Beam, s: float, t: float, mass: float, pos, group: str,
                 stiffness: float) -> None:
        """Point mass [kg] at (s, t) [m]: on the node if on the axis at a node, else its own node at ``pos``
        [m] (x, y) held by a Cartesian spring of ``stiffness`` [N/m] in all three directions (as the planar
        :meth:`freqmap.model.core.assembly.SystemBuilder.add_mass`: an optional station too close to another has
        no node of its own)."""
        mbs = self.mbs
        j = mass_node_index(beam, s, t)
        self.mass_places.append((beam.name, s, t, j))
        if j is not None:
            mp = mbs.AddObject(ObjectMassPoint(nodeNumber=beam.nodes[j], mass=mass))
        else:
            n = mbs.AddNode(NodePoint(referenceCoordinates=[float(pos[0]), float(pos[1]), 0.0]))
            self.free_nodes.append((n, beam.name, s, t))
            mp = mbs.AddObject(ObjectMassPoint(nodeNumber=n, mass=mass))
            self.cartesian(f"{name}_attachment", self.marker(beam, s, t), self.node_marker(n), (stiffness,) * 3)
            self.groups.setdefault(group, []).append(n)
        self.mass_points[name] = mp
        self.add_gravity(mp)

    def cartesian(self, name: str, m0: int, m1: int, k: tuple) -> None:
        """Cartesian spring [N/m per global axis] between two position markers."""
        o = self.mbs.AddObject(ObjectConnectorCartesianSpringDamper(markerNumbers=[m0, m1], stiffness=list(k)))
        self.link(self.marker_nodes[m0] + self.marker_nodes[m1])
        self.cartesian_springs[name] = (o, m0, m1, tuple(float(v) for v in k))

    def add_spring(self, name: str, kind: str, m0: int, m1: int, length: float, stiffness: float,
                   damping: float = 0.0) -> None:
        """Axial spring (length [m], stiffness [N/m], damping [N s/m]) between two markers."""
        self.link(self.marker_nodes[m0] + self.marker_nodes[m1])
        o = self.mbs.AddObject(ObjectConnectorSpringDamper(markerNumbers=[m0, m1], referenceLength=length,
                                                           stiffness=stiffness, damping=damping, force=0.0))
        self.springs[name] = SpringInfo(name, kind, o, (m0, m1), length, stiffness, 0.0)

    def coordinate(self, node: int, k: int) -> int:
        """Marker on coordinate ``k`` of ``node``."""
        return self.mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=node, coordinate=k))

    def fix(self, node: int, k: int) -> None:
        """Coordinate ``k`` of ``node`` fixed (a linear constraint to ground)."""
        self.mbs.AddObject(CoordinateConstraint(markerNumbers=[self.ground_coord, self.coordinate(node, k)]))

    def tie(self, node0: int, node1: int, coords: tuple) -> None:
        """Equal coordinates ``coords`` of two nodes (linear constraints)."""
        for k in coords:
            self.mbs.AddObject(CoordinateConstraint(markerNumbers=[self.coordinate(node0, k),
                                                                   self.coordinate(node1, k)]))

    def ground_spring(self, name: str, node: int, k: int, stiffness: float) -> None:
        """Spring [N m/rad] from coordinate ``k`` of ``node`` to ground."""
        o = self.mbs.AddObject(CoordinateSpringDamper(markerNumbers=[self.ground_coord, self.coordinate(node, k)],
                                                      stiffness=float(stiffness)))
        self.coordinate_springs[name] = (o, node, k, float(stiffness))
