"""3D flexible multibody model of a log crane in Exudyn (:class:`SpatialCraneModel`): luffing and slewing.

The same layout as the planar :class:`~freqmap.model.CraneModel` (:func:`freqmap.model.beams.crane_layout`:
beam axes through the pins, stations, the mass split, the four-bar pin J10, the rear pad), built in 3D:
x horizontal towards the tip, y up, z lateral; the luffing plane is z = 0.

* **Booms** as ``ObjectBeamGeometricallyExact`` elements on ``NodeRigidBodyRxyz`` nodes (6 coordinates per
  node: displacement and Tait-Bryan angles x, y, z). Local x runs along the beam, local y is the in-plane
  normal, local z = global z. Section stiffness diag(EA, GA, GA, GJ, EI_lat, EI): EI about local z is the
  planar model's luffing-plane EI, EI_lat (about local y) bends out of the plane, GJ twists; the shear
  stiffness is ``SHEAR_FACTOR`` x EA so that the beams act as the planar Euler-Bernoulli cables
  (docs/exudyn-notes.md, "3D beams"). Section rotary inertias: torsion and lateral mass moments from the
  variant's ``[lateral]`` section (what the point masses of the split do not already give), in-plane
  mu EI/EA (the section's own; needed for a regular mass matrix).
* **Angles.** Every node has reference angles (0, 0, theta): at zero Tait-Bryan x and y angles the angular
  velocity is (dpsi_x, dpsi_y, dpsi_z), so the angle coordinates are global rotations about x (roll), y
  (slew) and z (luffing). The slew angle is never a rotation of the model: it enters only through the slew
  stiffness k_slew(psi) (:mod:`freqmap.model.slew`; Rxyz nodes are singular when the y angle reaches
  90 deg: docs/exudyn-notes.md, "Rxyz rotation parameters").
* **Pins** J1, J2, J4 between coincident nodes: ``CoordinateConstraint`` on the three displacements and on
  the x and y angles. With equal x and y angles the relative rotation of two Rxyz frames is a pure rotation
  about their common z axis, so this is an exact revolute joint, and the constraints are linear
  (no geometric stiffness to lose: docs/exudyn-notes.md, "Geometric stiffness of constraints"). At J4 this
  also holds the extension's twist and lateral swing in the jib box.
* **Base**: the pillar's base node is fixed in x, y, z; springs on its angles: luffing-plane base rotation
  (``base_rotational_stiffness_n_m_rad``, as planar), roll (``lateral.base_roll_stiffness_n_m_rad``) and the
  slew drive k_slew(psi) about the vertical axis.
* **Offset pins, lumps, four-bar, cylinders, rear pad** as in the planar model (axial springs between
  markers; ``MarkerBodyPosition`` at a local offset on an element is a point on a rigid lug of the beam).
  Out-of-plane freedoms the planar model never had are held by springs of ``Fidelity.rigid_stiffness_n_m``:
  the four-bar pin J10 laterally to the link pin J8 on the lift boom (the link is pinned about z), and the
  rear pad laterally (a z spring beside the contact spring).

The model is rebuilt for every operating point (no re-pose yet); never pickle it.
"""

from __future__ import annotations

import dataclasses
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

from freqmap.errors import ValidationError
from freqmap.model.assembly import ON_AXIS_TOL_M, SpringInfo, set_spring_preload, spring_tension_n
from freqmap.model.beams import (
    CONTACT_ARM_M,
    RIGID_FACTOR,
    STATION_MERGE_M,
    Beam,
    crane_layout,
    frame_point_xy,
)
from freqmap.model.build import CraneModel
from freqmap.model.interface import SystemCache
from freqmap.model.parameters import Fidelity, OperatingPoint, mid_stroke_point
from freqmap.model.quiet import quiet_exudyn
from freqmap.model.repose import pose_frames, write_cylinders
from freqmap.model.slew import slew_stiffness_n_m_rad
from freqmap.runtime import ScalarGeometry
from freqmap.variants import CraneVariant

__all__ = ["SHEAR_FACTOR", "SPATIAL_ELEMENTS_PER_BOOM", "SpatialBuilder", "SpatialCraneModel", "build_model",
           "residual_flexibility_section", "spatial_fidelity"]

#: Shear stiffness GA of the 3D beams as a multiple of EA: shear-rigid enough to match the planar
#: Euler-Bernoulli cables (the cantilever test bounds the error), soft enough to keep K well conditioned.
SHEAR_FACTOR = 10.0
#: Smallest element count per boom of the 3D model. With the residual bending flexibility
#: (:func:`residual_flexibility_section`) the linear elements are within 0.2 % of a cantilever's
#: Euler-Bernoulli frequency at 4 elements, and the crane's vertical f1 moves < 0.1 % between 2 and 4
#: per boom (stations add elements): docs/exudyn-notes.md, "3D beams".
SPATIAL_ELEMENTS_PER_BOOM = 2
#: Smallest tip mass [kg] when the tip lies off the extension's axis (as the planar model).
MIN_OFFSET_TIP_MASS_KG = 1e-2
#: An offset marker within this distance [m] of an element end moves with that node's rotation only.
LUG_AT_NODE_M = 1e-12
#: Coordinates of a rigid-body node and of a point node that move in the luffing plane (x, y, angle z).
INPLANE_RIGID = (0, 1, 5)
INPLANE_POINT = (0, 1)


def spatial_fidelity(fidelity: Fidelity | None = None) -> Fidelity:
    """The fidelity the 3D model uses: ``fidelity`` with at least ``SPATIAL_ELEMENTS_PER_BOOM`` elements per
    boom and pillar."""
    f = fidelity or Fidelity()
    return dataclasses.replace(f, elements_per_boom=max(f.elements_per_boom, SPATIAL_ELEMENTS_PER_BOOM),
                               elements_pillar=max(f.elements_pillar, SPATIAL_ELEMENTS_PER_BOOM))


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
        pts, (sx, sy) = beam.global_node_list(origin, angle)
        th = math.atan2(sy, sx)
        mbs = self.mbs
        beam.nodes = [mbs.AddNode(NodeRigidBodyRxyz(referenceCoordinates=[x, y, 0.0, 0.0, 0.0, th]))
                      for x, y in pts]
        c, s = math.cos(th), math.sin(th)
        rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        beam.elements = []
        self.elements[group] = []
        for i in range(len(pts) - 1):
            le = float(beam.s_nodes[i + 1] - beam.s_nodes[i])
            sec = exu.BeamSection()
            k_el = residual_flexibility_section(stiff, le)
            sec.stiffnessMatrix = np.diag(k_el).tolist()
            sec.dampingMatrix = (self.stiffness_damping_s * np.diag(k_el)).tolist()
            sec.inertia = np.diag(inertia).tolist()
            sec.massPerLength = float(beam.mu)
            e = mbs.AddObject(ObjectBeamGeometricallyExact(nodeNumbers=[beam.nodes[i], beam.nodes[i + 1]],
                                                           length=le, sectionData=sec))
            beam.elements.append(e)
            self.elements[group].append((e, le, np.array(k_el, float), rot, (beam.nodes[i], beam.nodes[i + 1])))
            self.link((beam.nodes[i], beam.nodes[i + 1]))
            self.add_gravity(e)
        self.groups.setdefault(group, []).extend(beam.nodes)

    def marker(self, beam: Beam, s: float, t: float) -> int:
        """Position marker at axis coordinate s [m], in-plane offset t [m] (a rigid lug off the axis).

        The element's local x runs over [-le/2, le/2]; :meth:`Beam.locate` always returns an element that
        contains the point (docs/exudyn-notes.md, "Markers outside their element").
        """
        if abs(t) < ON_AXIS_TOL_M:
            j = int(np.argmin(np.abs(beam.s_nodes - s)))
            if abs(beam.s_nodes[j] - s) < 1e-6:
                return self.node_marker(beam.nodes[j])
        i, x = beam.locate(s)
        le = float(beam.s_nodes[i + 1] - beam.s_nodes[i])
        if abs(t) >= ON_AXIS_TOL_M:
            self.offset_nodes.update((int(beam.nodes[i]), int(beam.nodes[i + 1])))
        # the rotations that move the marker point (at an element end only that node's; else both, on the
        # axis too: a mass at a dropped optional station): the hybrid tangent's difference columns
        ends = [j for j, d in ((i, x), (i + 1, le - x)) if abs(d) <= LUG_AT_NODE_M]
        self.lug_nodes.update(int(beam.nodes[j]) for j in (ends or (i, i + 1)))
        m = self.mbs.AddMarker(MarkerBodyPosition(bodyNumber=beam.elements[i], localPosition=[x - 0.5 * le, t, 0.0]))
        self.marker_nodes[m] = (int(beam.nodes[i]), int(beam.nodes[i + 1]))
        return m

    def add_mass(self, name: str, beam: Beam, s: float, t: float, mass: float, pos, group: str,
                 stiffness: float) -> None:
        """Point mass [kg] at (s, t) [m]: on the node if on the axis at a node, else its own node at ``pos``
        [m] (x, y) held by a Cartesian spring of ``stiffness`` [N/m] in all three directions (as the planar
        :meth:`freqmap.model.assembly.SystemBuilder.add_mass`: an optional station too close to another has
        no node of its own)."""
        mbs = self.mbs
        j = int(np.argmin(np.abs(beam.s_nodes - s)))
        if abs(t) < ON_AXIS_TOL_M and abs(beam.s_nodes[j] - s) <= STATION_MERGE_M:
            mp = mbs.AddObject(ObjectMassPoint(nodeNumber=beam.nodes[j], mass=mass))
        else:
            n = mbs.AddNode(NodePoint(referenceCoordinates=[float(pos[0]), float(pos[1]), 0.0]))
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


def _section(crane: CraneVariant, f: Fidelity, name: str, beam: Beam, lump_list: list) -> tuple[tuple, tuple]:
    """Stiffness diag (EA, GA, GA, GJ, EI_lat, EI) and rotary inertia per length (rho J, rho I_y, rho I_z)."""
    la = crane.lateral
    fac = f.boom_stiffness_factor
    if name == "pillar":
        flex = crane.pillar.flexible if f.flexible_pillar is None else f.flexible_pillar
        if flex and crane.pillar.section is not None:
            ei_lat, gj = la.pillar_lateral_ei_n_m2, la.pillar_torsion_gj_n_m2
        else:  # rigid pillar: as the planar model, RIGID_FACTOR x the stiffest boom
            ei_lat = RIGID_FACTOR * max(la.lift_boom_lateral_ei_n_m2, la.jib_boom_lateral_ei_n_m2)
            gj = RIGID_FACTOR * max(la.lift_boom_torsion_gj_n_m2, la.jib_boom_torsion_gj_n_m2)
        i_tor, i_lat = la.pillar_torsion_inertia_kg_m2, 0.0
    else:
        ei_lat = getattr(la, f"{name}_lateral_ei_n_m2") * fac
        gj = getattr(la, f"{name}_torsion_gj_n_m2") * fac
        i_tor = getattr(la, f"{name}_torsion_inertia_kg_m2")
        i_lat = getattr(la, f"{name}_lateral_inertia_kg_m2")
    ea, ei, mu, length = beam.ea, beam.ei, beam.mu, beam.length
    stiff = (ea, SHEAR_FACTOR * ea, SHEAR_FACTOR * ea, gj, ei_lat, ei)
    # mass moments the point masses of the split already carry: torsion m t^2, lateral m (s - s_cm)^2
    m_tot = mu * length + sum(m for _s, _t, m in lump_list)
    s_cm = (mu * length * 0.5 * length + sum(m * s for s, _t, m in lump_list)) / max(m_tot, 1e-12)
    tor_pts = sum(m * t * t for _s, t, m in lump_list)
    lat_pts = mu * length**3 / 12 + mu * length * (0.5 * length - s_cm) ** 2 + \
        sum(m * (s - s_cm) ** 2 for s, _t, m in lump_list)
    # the rest is spread as section rotary inertia; floors at a fraction of the section's own (M regular)
    rho_j = max((i_tor - tor_pts) / length, 0.05 * mu * (ei + ei_lat) / ea)
    rho_y = max((i_lat - lat_pts) / length, mu * ei_lat / ea)
    rho_z = mu * ei / ea
    return stiff, (rho_j, rho_y, rho_z)


class SpatialCraneModel:
    """A 3D Exudyn model of a crane variant at one operating point and slew angle.

    Satisfies :class:`freqmap.model.StructuralModel`, so :func:`freqmap.model.solve_static` and
    :func:`freqmap.model.linear_system.linear_system` work on it; :func:`freqmap.model.linearize_spatial`
    runs statics, eigen solve and the mode families.

    Parameters
    ----------
    crane : CraneVariant
        Must have the ``[slew]`` and ``[lateral]`` sections.
    fidelity : Fidelity, optional
        Passed through :func:`spatial_fidelity`.
    point : OperatingPoint, optional
        Default: middle of the stroke ranges, zero extension, zero tip mass.
    slew_angle_deg : float
        Slew angle psi [deg] (0 = mid stroke of the slew cylinders); only k_slew depends on it.

    Raises
    ------
    ValidationError
        If the variant has no ``[slew]`` or ``[lateral]`` section, or the pose or slew angle is invalid.
    """

    def __init__(self, crane: CraneVariant, fidelity: Fidelity | None = None, point: OperatingPoint | None = None,
                 slew_angle_deg: float = 0.0) -> None:
        if crane.slew is None or crane.lateral is None:
            raise ValidationError(f"{crane.name}: the 3D model needs the [slew] and [lateral] sections "
                                  f"(missing: {[s for s in ('slew', 'lateral') if getattr(crane, s) is None]})")
        self.crane = crane
        self.fidelity = spatial_fidelity(fidelity)
        self.geometry = ScalarGeometry.from_crane(crane)
        if point is None:
            point = mid_stroke_point(crane)
        self.builder: SpatialBuilder | None = None
        self.mbs: exu.MainSystem | None = None
        self.beams: dict[str, Beam] = {}
        self.layout = None
        self.cache = SystemCache()
        self.point: OperatingPoint | None = None
        self.slew_angle_deg = 0.0
        self.k_slew_n_m_rad = 0.0
        self.beam_slopes = None
        self.tip_node = None
        self.base_spring = None
        self.n_builds = 0
        self.inplane_mask: np.ndarray | None = None
        #: column groups of the tangent's finite differences (per build; freqmap.model.spatial_modes)
        self.fd_groups: list | None = None
        #: column groups and columns of the hybrid tangent's differences (per build)
        self.fd_groups_hybrid: list | None = None
        self.hybrid_columns: np.ndarray | None = None
        #: the planar model at the same point: its rigid-body cylinder tensions start the 3D statics
        #: (the loads are in the luffing plane, so they are the 3D model's too); re-posed, cheap
        self.planar_twin: CraneModel | None = None
        self._tension_estimate: dict[str, float] = {}
        self.set_point(point, slew_angle_deg)

    # ------------------------------------------------------------------ build
    def set_point(self, point: OperatingPoint, slew_angle_deg: float | None = None) -> None:
        """Build the system for ``point`` [m, kg] and ``slew_angle_deg`` [deg] (None: keep the angle)."""
        psi = self.slew_angle_deg if slew_angle_deg is None else float(slew_angle_deg)
        k_slew = slew_stiffness_n_m_rad(self.crane.slew, self.crane.hydraulics, math.radians(psi))
        if self.planar_twin is None:
            self.planar_twin = CraneModel(self.crane, dataclasses.replace(self.fidelity, elements_per_boom=2,
                                                                          elements_pillar=2, dimension="planar"), point)
        else:
            self.planar_twin.set_point(point)
        self._tension_estimate = self.planar_twin.static_tension_estimate_n()
        with quiet_exudyn():
            self._build(point, k_slew)
        self.slew_angle_deg, self.k_slew_n_m_rad = psi, k_slew

    def _build(self, p: OperatingPoint, k_slew: float) -> None:
        c, f = self.crane, self.fidelity
        j10, frames = pose_frames(self.geometry, p, c.name)
        lay = crane_layout(c, f, p.extension_m)
        beams, st = lay.beams, lay.axis_points
        self.beams_tmp, self.layout_tmp = beams, lay
        self._lug_stations(beams, st, j10, frames)
        B = SpatialBuilder(f.gravity_m_s2, c.damping.stiffness_proportional_s)
        for b, beam in beams.items():
            stiff, inertia = _section(c, f, b, beam, lay.lumps.get(b, []))
            B.add_beam(beam, *frames[b], group=b, stiff=stiff, inertia=inertia)
        self._joints(B, beams, st, k_slew)
        mk = {(b, k): B.marker(beams[b], *st[b][k]) for b in st for k in st[b]}
        for b, ls in lay.lumps.items():
            for i, (s, t, m) in enumerate(ls):
                B.add_mass(f"{b}_lump{i}", beams[b], s, t, m,
                           frame_point_xy(beams[b].local_point(s, t), frames[b]), b, f.rigid_stiffness_n_m)
        ext = beams["extension"]
        s5, t5 = st["extension"]["J5"]
        m_tip = p.tip_mass_kg if abs(t5) < ON_AXIS_TOL_M else max(p.tip_mass_kg, MIN_OFFSET_TIP_MASS_KG)
        B.add_mass("tip", ext, s5, t5, m_tip, frame_point_xy(ext.local_point(s5, t5), frames["extension"]), "tip",
                   f.rigid_stiffness_n_m)
        self._four_bar_and_springs(B, mk, j10, lay.j10_mass_kg, frames)
        self.builder, self.mbs, self.beams, self.layout = B, B.mbs, beams, lay
        self.cache = SystemCache()
        self.fd_groups = self.fd_groups_hybrid = self.hybrid_columns = None
        self.point = p
        write_cylinders(B.mbs, c, B.springs, p)
        B.mbs.Assemble()
        self.n_builds += 1
        self._masks()
        self.check_reference_pose()

    def _joints(self, B: SpatialBuilder, beams: dict[str, Beam], st: dict, k_slew: float) -> None:
        """Base (fixed displacements, three angle springs) and the pins J1, J2, J4 (exact revolutes about z)."""
        c = self.crane
        pil, lift, jib, ext = beams["pillar"], beams["lift_boom"], beams["jib_boom"], beams["extension"]
        n0 = pil.nodes[0]
        for k in (0, 1, 2):
            B.fix(n0, k)
        B.ground_spring("base_roll", n0, 3, c.lateral.base_roll_stiffness_n_m_rad)
        B.ground_spring("slew_drive", n0, 4, k_slew)
        B.ground_spring("base_pitch", n0, 5, c.pillar.base_rotational_stiffness_n_m_rad)
        self.base_spring = (n0, 5, c.pillar.base_rotational_stiffness_n_m_rad)
        pins = ((pil.nodes[pil.node_at(st["pillar"]["J1"][0])], lift.nodes[lift.node_at(0.0)]),
                (lift.nodes[lift.node_at(st["lift_boom"]["J2"][0])], jib.nodes[jib.node_at(st["jib_boom"]["J2"][0])]),
                (jib.nodes[jib.node_at(st["jib_boom"]["J4"][0])], ext.nodes[ext.node_at(st["extension"]["J4"][0])]))
        for a, b in pins:
            B.tie(a, b, (0, 1, 2, 3, 4))

    def _four_bar_and_springs(self, B: SpatialBuilder, mk: dict, j10, m10: float, frames: dict) -> None:
        """J10 (point mass, held laterally by the lift boom), cylinders, link, coupler, rear pad (contact and
        lateral).

        The lateral holds tie a point to the lug point of a body *at the same position*, so that no rigid
        motion of the crane strains them: the link is pinned about z at J8, so J10 moves out of the plane
        with the lift boom; the extension's pad point moves with the jib's point there.
        """
        f, fb, mbs = self.fidelity, self.crane.four_bar, B.mbs
        n10 = mbs.AddNode(NodePoint(referenceCoordinates=[float(j10[0]), float(j10[1]), 0.0]))
        B.mass_points["J10"] = mbs.AddObject(ObjectMassPoint(nodeNumber=n10, mass=m10))
        B.add_gravity(B.mass_points["J10"])
        B.groups.setdefault("four_bar", []).append(n10)
        m10k = B.node_marker(n10)
        k_r = f.rigid_stiffness_n_m
        damp_c = self.crane.damping.cylinder_damping_n_s_m
        B.add_spring("lift_cylinder", "cylinder", mk["pillar", "J6"], mk["lift_boom", "J7"], 1.0, 1.0, damp_c)
        B.add_spring("jib_cylinder", "cylinder", mk["lift_boom", "J9"], m10k, 1.0, 1.0, damp_c)
        B.add_spring("link", "rigid", mk["lift_boom", "J8"], m10k, fb.link_length_m, k_r)
        B.add_spring("coupler", "rigid", m10k, mk["jib_boom", "J3"], fb.coupler_length_m, k_r)
        B.add_spring("rear_pad", "contact", mk["jib_boom", "RB"], mk["extension", "RB"], CONTACT_ARM_M,
                     f.contact_stiffness_n_m)
        # out-of-plane holds the planar model never needed (the link and the pad are pinned/guided about z)
        B.cartesian("four_bar_lateral", self._lug_at(B, "lift_boom", j10, frames), m10k, (0.0, 0.0, k_r))
        pad = self._pad_point(self.beams_tmp, self.layout_tmp.axis_points, frames)
        B.cartesian("rear_pad_lateral", self._lug_at(B, "jib_boom", pad, frames), mk["extension", "RB"],
                    (0.0, 0.0, f.contact_stiffness_n_m))

    @staticmethod
    def _axis_coordinates_of(beam: Beam, frame: tuple, p_global) -> tuple[float, float]:
        """(s, t) [m] on ``beam`` of the global point ``p_global`` [m] (x, y) for the body ``frame``."""
        (ox, oy), ang = frame
        c, s = math.cos(ang), math.sin(ang)
        dx, dy = float(p_global[0]) - float(ox), float(p_global[1]) - float(oy)
        return beam.axis_coordinates((c * dx + s * dy, -s * dx + c * dy))

    def _pad_point(self, beams: dict, st: dict, frames: dict):
        return frame_point_xy(beams["extension"].local_point(*st["extension"]["RB"]), frames["extension"])

    def _lug_stations(self, beams: dict, st: dict, j10, frames: dict) -> None:
        """Nodes at the lateral-hold lug points too (J10 on the lift boom, the pad point on the jib), re-meshed.

        An off-axis ``MarkerBodyPosition`` inside an ``ObjectBeamGeometricallyExact`` element has a force
        Jacobian that disagrees with its position (docs/exudyn-notes.md, "Offset markers on 3D beams"); at an
        element end the two agree, so every offset marker of the 3D model sits at a station.
        """
        for body, p in (("lift_boom", j10), ("jib_boom", self._pad_point(beams, st, frames))):
            s, _t = self._axis_coordinates_of(beams[body], frames[body], p)
            if 0.0 <= s <= beams[body].length:
                beams[body].add_station(s)
                beams[body].mesh()

    def _lug_at(self, B: SpatialBuilder, body: str, p_global, frames: dict) -> int:
        """Marker on ``body``'s beam at the global point ``p_global`` [m] (x, y) of the reference pose."""
        beam = self.beams_tmp[body]
        return B.marker(beam, *self._axis_coordinates_of(beam, frames[body], p_global))

    def _masks(self) -> None:
        """Which ODE2 coordinates move in the luffing plane (x, y, z-angle) and each component's indices."""
        mbs = self.mbs
        n = int(mbs.systemData.ODE2Size())
        mask = np.zeros(n, dtype=bool)
        groups = {}
        for g, nodes in self.builder.groups.items():
            idx = []
            for nd in nodes:
                i0 = mbs.GetNodeODE2Index(nd)
                nc = len(mbs.GetNodeParameter(nd, "referenceCoordinates"))
                idx.extend(range(i0, i0 + nc))
                for k in (INPLANE_RIGID if nc == 6 else INPLANE_POINT):
                    mask[i0 + k] = True
            groups[g] = np.array(idx, dtype=int)
        self.inplane_mask = mask
        self.cache.coordinate_groups = groups

    def check_reference_pose(self, tol_m: float = 1e-6) -> None:
        """The pin-to-pin cylinder lengths of the reference pose equal the commanded ones within ``tol_m`` [m].

        Raises
        ------
        ValidationError
            If a length differs (the variant's geometry and the kinematics disagree).
        """
        for name in ("lift_cylinder", "jib_cylinder"):
            length = self.spring_length_m(name, exu.ConfigurationType.Reference)
            if abs(length - self.springs[name].reference_length_m) > tol_m:  # pragma: no cover
                raise ValidationError(f"{self.crane.name}: {name} 3D model length {length:.6f} m differs from "
                                      f"the kinematic length {self.springs[name].reference_length_m:.6f} m")

    # ------------------------------------------------------------------ StructuralModel
    @property
    def springs(self) -> dict[str, SpringInfo]:
        """Axial springs by name."""
        return self.builder.springs

    def coordinate_groups(self) -> dict[str, np.ndarray]:
        """ODE2 coordinate indices [-] per component (read-only arrays)."""
        return self.cache.coordinate_groups

    def static_tension_estimate_n(self) -> dict[str, float]:
        """Rigid-body cylinder tensions [N] of the planar twin at the same point (the statics' first preload)."""
        return dict(self._tension_estimate)

    def tip_mass(self) -> None:
        """None: the mass matrix is assembled by Exudyn (the planar shortcut adds the tip on x, y only)."""
        return None

    def set_preload(self, name: str, tension_n: float) -> None:
        """Set a spring preload [N] (tension positive)."""
        set_spring_preload(self.mbs, self.builder.springs[name], tension_n)

    def spring_length_m(self, name: str, configuration=None) -> float:
        """Pin-to-pin length [m] of spring ``name`` (default: current configuration)."""
        cfg = configuration or exu.ConfigurationType.Current
        m0, m1 = self.springs[name].markers
        p0 = np.asarray(self.mbs.GetMarkerOutput(m0, exu.OutputVariableType.Position, cfg))
        p1 = np.asarray(self.mbs.GetMarkerOutput(m1, exu.OutputVariableType.Position, cfg))
        return float(np.linalg.norm(p1 - p0))

    def spring_tension_n(self, name: str) -> float:
        """Current spring force [N], tension positive."""
        return spring_tension_n(self.mbs, self.builder.springs[name])

    def n_ode2(self) -> int:
        """Number of ODE2 coordinates (before constraint projection)."""
        return int(self.mbs.systemData.ODE2Size())


def build_model(crane: CraneVariant, fidelity: Fidelity | None = None, point: OperatingPoint | None = None,
                slew_angle_deg: float = 0.0) -> CraneModel | SpatialCraneModel:
    """The model ``fidelity.dimension`` asks for: :class:`~freqmap.model.CraneModel` ('planar', the default;
    ``slew_angle_deg`` must then be 0) or :class:`SpatialCraneModel` ('3d').

    Raises
    ------
    ValidationError
        A slew angle for the planar model (it has no slew), or see the model classes.
    """
    f = fidelity or Fidelity()
    if f.dimension == "3d":
        return SpatialCraneModel(crane, f, point, slew_angle_deg)
    if slew_angle_deg != 0.0:
        raise ValidationError(f"slew_angle_deg = {slew_angle_deg!r}: the planar model has no slew; use "
                              f"Fidelity(dimension='3d')")
    return CraneModel(crane, f, point)
