"""Planar flexible multibody model of a hydraulic log crane in Exudyn (the ONLY module that builds models).

The model follows the thesis's ADAMS model (Kovanen 2003, section 3.1, Table 3.1) in the luffing plane:

* **Booms as ANCF cable elements** (``ObjectANCFCable2D``, Euler-Bernoulli, 4 coordinates per node). Each
  boom has a straight *beam axis through its pins*:

  - pillar: vertical axis from the base level (y = 0) up to the lift pin J1;
  - lift boom: J1 -> J2;
  - jib: along J2 -> J4, starting at the projection of the coupler pin J3 when J3 lies behind J2 (the
    findings' pitfall: never extrapolate an element), ending at the front slide bearing J4;
  - extension: along the jib-frame x axis through J4 (the sliding direction), from its inner end to the
    tip J5.

  Every attachment point gets a node at its projection on the axis (*station*); spans between stations are
  subdivided so that no element is longer than ``L_boom / elements_per_boom``. A point off the axis is
  reached through a **rigid lateral offset** of the cross-section (an ANCF marker with local position
  ``[x, t]``: r(x) + t n(x)), i.e. the pin sits on a rigid lug of the boom.

* **Joints.** Pins on a beam axis (J1 pillar/lift boom, J2 lift boom/jib, J4 jib/extension front bearing)
  are ``ObjectJointRevolute2D`` between *coincident node positions*: linear constraints, so the missing
  geometric stiffness of constraints (findings) does not matter. Every joint that involves an offset is a
  spring element instead, whose analytic Jacobian carries the geometric stiffness of its force: the
  four-bar link J8-J10 and coupler J10-J3 (massless two-force members -> axial springs of
  ``Fidelity.rigid_stiffness_n_m``), the lumped-mass attachments (Cartesian springs) and the cylinders.

* **Extension in the jib.** Front bearing at J4 (pin, which also holds the extension axially: its own
  cylinder is taken as rigid); rear pad on the extension at ``rear_bearing_from_tip_m`` from the tip: a
  contact spring of stiffness ``Fidelity.contact_stiffness_n_m`` normal to the sliding direction, from the
  pad to a jib point ``CONTACT_ARM_M`` below it (it carries only normal force; its tangential stiffness is
  the negligible geometric term force/arm). Overlap, bearing stations and the mass distribution follow s_E.

* **Cylinders** (lift J6-J7, jib J9-J10) as axial springs with the closed-valve hydraulic stiffness
  k = beta_eff (A1^2/V1 + A2^2/V2), V1 = A1 s + V_dead1, V2 = A2 (s_max - s) + V_dead2 (eq. 3.3-3.4
  linearised at fixed oil mass; ``trapped_chambers`` 'piston' drops the A2 term, 'rod' the A1 term), and a
  preload (the spring ``force``) that :mod:`freqmap.model.analysis` iterates until the static pose holds the
  commanded stroke. Exudyn's hydraulic actuator is not used: its pressures are ODE1 states that the eigen
  routines ignore (findings).

* **Masses.** Each boom's ``mass_kg``, ``cm_m`` and ``inertia_kg_m2`` are the body totals. The beam carries
  ``section.mass_per_length_kg_m`` over its axis; the rest is lumped in two equal point masses placed
  symmetric about the point that makes the body CM exact, spaced along the axis so that Izz about the CM
  matches too where the distributed part leaves room (see :meth:`CraneModel.mass_report`). A lump off the
  beam axis is a mass node tied to an offset marker by a stiff Cartesian spring. The pillar's mass is
  spread uniformly. The four-bar pin J10 carries half the link and coupler masses, at least
  ``J10_MIN_MASS_KG`` (taken from the lift boom's lump so totals stay exact).

* **Base.** The pillar's base node is fixed in x, y and the axial slope component; the lateral slope
  component (the base rotation) is held by a coordinate spring of ``base_rotational_stiffness_n_m_rad``.
  All four coordinates of the clamped node are thus restrained (findings pitfall).

* **Tip.** Gripper + rotator + payload = total tip mass, a point mass at J5; gravity 9.81 m/s^2.

``CraneModel`` holds one Exudyn system and re-poses it for a new lift stroke, jib stroke and tip mass by
rewriting reference coordinates, spring parameters and the tip mass (same topology); a new extension
rebuilds the system (its stations and element lengths change). Never pickle the model; workers build their
own from plain parameters.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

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

from freqmap.errors import ValidationError
from freqmap.runtime import ScalarGeometry
from freqmap.variants import CraneVariant, Cylinder, Hydraulics
from freqmap.variants import kinematics as kin

GRAVITY_M_S2 = 9.81
#: Return-line pressure [Pa, gauge] assumed in the non-loaded chamber when splitting a cylinder force.
RETURN_PRESSURE_PA = 0.0
#: Distance [m] from the extension's rear pad to the jib point its contact spring is anchored to.
CONTACT_ARM_M = 0.1
#: Smallest mass [kg] of the four-bar pin node J10 (a massless node would make M singular).
J10_MIN_MASS_KG = 1.0
#: Stiffness multiplier for a rigid pillar (EI, EA relative to the stiffest boom).
RIGID_FACTOR = 1.0e2
_TOL = 1e-9


# --------------------------------------------------------------------------------------------------
# Console
# --------------------------------------------------------------------------------------------------
class quiet_exudyn:
    """Context manager: Exudyn's console output (solver banners, warnings) off, restored on exit.

    Exudyn prints through its own stream (``exu.Print``, C++ ``pout``), switched by
    ``exu.config.printToConsole`` (formerly ``exu.SetWriteToConsole``). Nested use is fine. Failures still
    arrive as exceptions / return values; ``freqmap linearize --json`` and the sweep workers rely on a
    clean stdout. Used around every Exudyn call of :mod:`freqmap.model.build` and :mod:`freqmap.model.analysis`.
    """

    _depth = 0
    _saved = True

    def __enter__(self):
        if quiet_exudyn._depth == 0:
            quiet_exudyn._saved = bool(exu.config.printToConsole)
            exu.config.printToConsole = False
        quiet_exudyn._depth += 1
        return self

    def __exit__(self, *exc):
        quiet_exudyn._depth -= 1
        if quiet_exudyn._depth == 0:
            exu.config.printToConsole = quiet_exudyn._saved
        return False


# --------------------------------------------------------------------------------------------------
# Parameters
# --------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Fidelity:
    """Discretisation and modelling options.

    Defaults were chosen from the measured mesh convergence (see ``tests/test_model.py`` and the module
    docstring of :mod:`freqmap.model.analysis`): with nodes at every attachment point, f1 of TJ71F72 changes by
    less than 0.05 % from 2 to 8 elements per boom.

    Parameters
    ----------
    elements_per_boom : int
        Maximum element length is L_boom / elements_per_boom for lift boom, jib and extension (stations
        at attachment points may add elements).
    elements_pillar : int
        Same for the pillar.
    flexible_pillar : bool or None
        None: as the variant file says; False: pillar rigid (EI, EA x ``RIGID_FACTOR``).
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
    """Lift stroke X [m], jib stroke Y [m], extension s_E [m] and total tip mass [kg]."""

    lift_stroke_m: float
    jib_stroke_m: float
    extension_m: float = 0.0
    tip_mass_kg: float = 0.0


# --------------------------------------------------------------------------------------------------
# Hydraulics (closed valve)
# --------------------------------------------------------------------------------------------------
def hydraulic_stiffness_n_m(cyl: Cylinder, hyd: Hydraulics, stroke_m: float) -> float:
    """Closed-valve axial stiffness [N/m] of a cylinder at stroke ``stroke_m`` [m].

    k = beta_eff (A1^2/V1 + A2^2/V2) with V1 = A1 s + V_dead1, V2 = A2 (s_max - s) + V_dead2: eq. 3.3-3.4
    with Q_i = Q_o = 0 give dp = -beta/V dV, and dF = A1 dp1 - A2 dp2. ``trapped_chambers`` = 'piston'
    keeps only the A1 term (rod side open to a soft line), 'rod' only the A2 term.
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
    """
    a1, a2 = cyl.piston_area_m2, cyl.rod_side_area_m2
    if push_force_n >= 0.0:
        return (push_force_n + return_pressure_pa * a2) / a1, return_pressure_pa
    return return_pressure_pa, (return_pressure_pa * a1 - push_force_n) / a2


# --------------------------------------------------------------------------------------------------
# Geometry of one beam (in its body frame)
# --------------------------------------------------------------------------------------------------
def _cross2(a: np.ndarray, b: np.ndarray) -> float:
    return float(a[0] * b[1] - a[1] * b[0])


@dataclass
class _Beam:
    """A straight ANCF beam in a body frame: axis start ``a0``, unit direction ``u``, length.

    Attachment points ``p`` (body frame) map to axis coordinates (s, t): s along the axis from a0, t the
    lateral offset (left of the axis positive).
    """

    name: str
    a0: np.ndarray
    u: np.ndarray
    length: float
    ei: float
    ea: float
    mu: float
    n_min: int
    stations: list = field(default_factory=list)
    s_nodes: np.ndarray | None = None
    nodes: list = field(default_factory=list)
    elements: list = field(default_factory=list)

    def st(self, p) -> tuple[float, float]:
        d = np.asarray(p, float) - self.a0
        return float(d @ self.u), _cross2(self.u, d)

    def add_station(self, s: float) -> None:
        if s < -1e-6 or s > self.length + 1e-6:
            raise ValidationError(f"{self.name}: attachment at s={s:.4g} m lies outside the beam span "
                                  f"[0, {self.length:.4g}] m")
        self.stations.append(min(max(s, 0.0), self.length))

    def mesh(self) -> None:
        st = sorted(set([0.0, self.length] + self.stations))
        merged = [st[0]]
        for s in st[1:]:
            if s - merged[-1] > 1e-4:  # merge stations closer than 0.1 mm
                merged.append(s)
            else:
                merged[-1] = s if s == self.length else merged[-1]
        merged[-1] = self.length
        h = self.length / self.n_min
        nodes = [merged[0]]
        for a, b in zip(merged[:-1], merged[1:], strict=True):
            n = max(1, math.ceil((b - a) / h - 1e-9))
            nodes.extend(a + (b - a) * (i + 1) / n for i in range(n))
        self.s_nodes = np.array(nodes)

    def locate(self, s: float) -> tuple[int, float]:
        """Element index and local x [m] for axis coordinate s (nearest element containing it)."""
        sn = self.s_nodes
        s = min(max(s, 0.0), self.length)
        i = int(np.searchsorted(sn, s, side="right") - 1)
        i = min(max(i, 0), len(sn) - 2)
        return i, float(s - sn[i])

    def node_at(self, s: float) -> int:
        j = int(np.argmin(np.abs(self.s_nodes - s)))
        if abs(self.s_nodes[j] - s) > 1e-4:
            raise AssertionError(f"{self.name}: no node at s={s}")  # pragma: no cover
        return j

    def global_node_list(self, origin, angle: float) -> tuple[list, tuple[float, float]]:
        """Global node positions [m] as a list of (x, y) and the unit slope (sx, sy), plain floats, for a
        body at ``origin``, ``angle`` (the build and the re-pose both use this: bit-identical)."""
        loc = self.__dict__.get("_loc")
        if loc is None or loc[0] is not self.s_nodes:  # body-frame node positions, per mesh
            a0x, a0y, ux, uy = float(self.a0[0]), float(self.a0[1]), float(self.u[0]), float(self.u[1])
            loc = self._loc = (self.s_nodes, [(a0x + sk * ux, a0y + sk * uy) for sk in self.s_nodes.tolist()],
                               ux, uy)
        _, pts, ux, uy = loc
        c, s = math.cos(angle), math.sin(angle)
        ox, oy = float(origin[0]), float(origin[1])
        return ([(c * lx - s * ly + ox, s * lx + c * ly + oy) for lx, ly in pts],
                (c * ux - s * uy, s * ux + c * uy))

    def local_point(self, s: float, t: float) -> tuple[float, float]:
        """Body-frame position [m] of the point at axis coordinate s with lateral offset t."""
        ux, uy = float(self.u[0]), float(self.u[1])
        return float(self.a0[0]) + s * ux - t * uy, float(self.a0[1]) + s * uy + t * ux

    def global_nodes(self, origin: np.ndarray, angle: float) -> tuple[np.ndarray, np.ndarray]:
        """Global node positions [m] (n, 2) and unit slope (2,) for a body at ``origin``, ``angle``."""
        pts, slope = self.global_node_list(origin, angle)
        return np.array(pts), np.array(slope)


@dataclass
class SpringInfo:
    """An axial spring of the model (cylinder, link, coupler, contact)."""

    name: str
    kind: str  # 'cylinder' | 'rigid' | 'contact'
    obj: int
    markers: tuple
    reference_length_m: float = 0.0
    stiffness_n_m: float = 0.0
    preload_n: float = 0.0  # tension positive (Exudyn 'force')


# --------------------------------------------------------------------------------------------------
# Common assembly helpers (shared by the crane and the verification models)
# --------------------------------------------------------------------------------------------------
class _Builder:
    """Small helper around one Exudyn system: beams, masses, springs, gravity loads, bookkeeping."""

    def __init__(self, gravity: float, beta_struct: float = 0.0) -> None:
        self.SC = exu.SystemContainer()
        self.mbs = self.SC.AddSystem()
        self.gravity = gravity
        self.beta = beta_struct
        self.ground = self.mbs.AddObject(ObjectGround())
        self.ground_node = self.mbs.AddNode(NodePointGround())
        self.ground_coord = self.mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=self.ground_node, coordinate=0))
        self.groups: dict[str, list[int]] = {}   # component -> node numbers
        self.gravity_loads: list[int] = []
        self.mass_points: dict[str, int] = {}
        self.free_mass_nodes: dict[str, tuple[int, int, np.ndarray]] = {}  # name -> (node, beam-marker, local)
        self.springs: dict[str, SpringInfo] = {}

    def add_beam(self, beam: _Beam, origin: np.ndarray, angle: float, group: str) -> None:
        pts, (sx, sy) = beam.global_node_list(origin, angle)
        mbs = self.mbs
        beam.nodes = [mbs.AddNode(Point2DS1(referenceCoordinates=[x, y, sx, sy])) for x, y in pts]
        beam.elements = []
        for i in range(len(pts) - 1):
            le = float(beam.s_nodes[i + 1] - beam.s_nodes[i])
            e = mbs.AddObject(ObjectANCFCable2D(nodeNumbers=[beam.nodes[i], beam.nodes[i + 1]], length=le,
                                                massPerLength=beam.mu, bendingStiffness=beam.ei,
                                                axialStiffness=beam.ea, bendingDamping=self.beta * beam.ei,
                                                axialDamping=self.beta * beam.ea))
            beam.elements.append(e)
            self._gravity(e)
        self.groups.setdefault(group, []).extend(beam.nodes)

    def _gravity(self, body: int) -> None:
        m = self.mbs.AddMarker(MarkerBodyMass(bodyNumber=body))
        self.gravity_loads.append(self.mbs.AddLoad(LoadMassProportional(markerNumber=m,
                                                                        loadVector=[0.0, -self.gravity, 0.0])))

    def marker(self, beam: _Beam, s: float, t: float) -> int:
        """Marker at axis coordinate s [m] with lateral offset t [m] (rigid lug)."""
        if abs(t) < _TOL:
            j = int(np.argmin(np.abs(beam.s_nodes - s)))
            if abs(beam.s_nodes[j] - s) < 1e-6:
                return self.mbs.AddMarker(MarkerNodePosition(nodeNumber=beam.nodes[j]))
        i, x = beam.locate(s)
        return self.mbs.AddMarker(MarkerBodyPosition(bodyNumber=beam.elements[i], localPosition=[x, t, 0.0]))

    def add_mass(self, name: str, beam: _Beam, s: float, t: float, mass: float, pos_global: np.ndarray,
                 group: str, stiffness: float) -> None:
        """Point mass [kg] at (s, t) of ``beam``: on the node if on the axis, else a node + stiff spring."""
        if abs(t) < _TOL:
            j = beam.node_at(s)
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
        self._gravity(mp)

    def add_spring(self, name: str, kind: str, m0: int, m1: int, length: float, stiffness: float,
                   preload: float = 0.0, damping: float = 0.0) -> SpringInfo:
        o = self.mbs.AddObject(ObjectConnectorSpringDamper(markerNumbers=[m0, m1], referenceLength=length,
                                                           stiffness=stiffness, damping=damping, force=preload))
        info = SpringInfo(name, kind, o, (m0, m1), length, stiffness, preload)
        self.springs[name] = info
        return info

    def revolute(self, node0: int, node1: int) -> int:
        m0 = self.mbs.AddMarker(MarkerNodePosition(nodeNumber=node0))
        m1 = self.mbs.AddMarker(MarkerNodePosition(nodeNumber=node1))
        return self.mbs.AddObject(ObjectJointRevolute2D(markerNumbers=[m0, m1]))

    def fix_coordinate(self, node: int, coordinate: int) -> int:
        m = self.mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=node, coordinate=coordinate))
        return self.mbs.AddObject(CoordinateConstraint(markerNumbers=[self.ground_coord, m]))

    def coordinate_spring(self, node: int, coordinate: int, stiffness: float) -> int:
        m = self.mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=node, coordinate=coordinate))
        return self.mbs.AddObject(CoordinateSpringDamper(markerNumbers=[self.ground_coord, m], stiffness=stiffness))

    def coordinate_groups(self) -> dict[str, np.ndarray]:
        """ODE2 coordinate indices of each component (after Assemble)."""
        out = {}
        for g, nodes in self.groups.items():
            idx = []
            for n in nodes:
                i0 = self.mbs.GetNodeODE2Index(n)
                nc = len(self.mbs.GetNodeParameter(n, "referenceCoordinates"))
                idx.extend(range(i0, i0 + nc))
            out[g] = np.array(idx, dtype=int)
        return out


# --------------------------------------------------------------------------------------------------
# The crane model
# --------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class _PoseLite:
    """What the model needs of a pose: lift and absolute jib angle [rad], J1, J2, J10 [m]."""

    lift_angle_rad: float
    jib_absolute_angle_rad: float
    j1: np.ndarray
    j2: np.ndarray
    j10: np.ndarray


def _rot(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s], [s, c]])


class CraneModel:
    """One Exudyn system of a crane variant, re-posable over operating points.

    Parameters
    ----------
    crane : CraneVariant
    fidelity : Fidelity, optional
    point : OperatingPoint, optional
        First operating point (default: middle of the stroke ranges, zero extension, zero tip mass).

    Notes
    -----
    After :meth:`set_point` the system is assembled in the *reference* (unloaded, commanded) pose; use
    :func:`freqmap.model.analysis.solve_static` and :func:`freqmap.model.analysis.eigen` or simply
    :meth:`linearize`.
    """

    def __init__(self, crane: CraneVariant, fidelity: Fidelity | None = None,
                 point: OperatingPoint | None = None) -> None:
        self.crane = crane
        self.fidelity = fidelity or Fidelity()
        if point is None:
            lx, hx = crane.lift_cylinder.stroke_range_m
            ly, hy = crane.jib_cylinder.stroke_range_m
            point = OperatingPoint(0.5 * (lx + hx), 0.5 * (ly + hy), 0.0, 0.0)
        self.point: OperatingPoint | None = None
        self.n_builds = 0
        self._preload_cache: dict[str, float] = {}
        self.set_point(point)

    # ------------------------------------------------------------------ geometry
    def _beams(self, s_e: float) -> dict[str, _Beam]:
        c, f = self.crane, self.fidelity
        fac = f.boom_stiffness_factor
        lb, jb, ex = c.lift_boom, c.jib_boom, c.extension
        j1 = np.array(c.pillar.lift_pin_m)
        # pillar: vertical axis from y = 0 to J1 (global frame)
        flex_p = c.pillar.flexible if f.flexible_pillar is None else f.flexible_pillar
        hp = float(j1[1])
        if hp <= 0.05:
            raise ValidationError(f"{c.name}: pillar.lift_pin_m y = {hp} m must be above the base (y = 0)")
        if flex_p and c.pillar.section is not None:
            ei_p, ea_p = c.pillar.section.ei_n_m2 * fac, c.pillar.section.ea_n * fac
        else:  # rigid pillar: a beam stiffer than anything else in the model
            ei_p = RIGID_FACTOR * max(lb.section.ei_n_m2, jb.section.ei_n_m2)
            ea_p = RIGID_FACTOR * max(lb.section.ea_n, jb.section.ea_n)
        pillar = _Beam("pillar", np.array([j1[0], 0.0]), np.array([0.0, 1.0]), hp, ei_p, ea_p,
                       c.pillar.mass_kg / hp, f.elements_pillar)
        # lift boom: J1 -> J2 in the lift frame
        j2 = np.array(lb.jib_pin_m)
        lift = _Beam("lift_boom", np.zeros(2), j2 / np.linalg.norm(j2), float(np.linalg.norm(j2)),
                     lb.section.ei_n_m2 * fac, lb.section.ea_n * fac, lb.section.mass_per_length_kg_m,
                     f.elements_per_boom)
        # jib: along J2 -> J4, starting at J3's projection if J3 lies behind J2 (never extrapolate)
        j4 = np.array(jb.extension_base_m)
        uj = j4 / np.linalg.norm(j4)
        x_tip = j4[0] + ex.tip_offset_m + s_e
        rb = np.array([x_tip - ex.rear_bearing_from_tip_m, j4[1]])  # rear pad (jib frame)
        # the jib box must reach every point attached to it: J3, J2 and the rear pad's anchor
        s0 = min(0.0, float(np.array(jb.link_pin_m) @ uj), float(rb @ uj),
                 float((rb - np.array([0.0, CONTACT_ARM_M])) @ uj))
        jib = _Beam("jib_boom", s0 * uj, uj, float(np.linalg.norm(j4)) - s0, jb.section.ei_n_m2 * fac,
                    jb.section.ea_n * fac, jb.section.mass_per_length_kg_m, f.elements_per_boom)
        # extension: along the jib-frame x axis through J4, from its inner end to the tip
        ext = _Beam("extension", np.array([x_tip - ex.length_m, j4[1]]), np.array([1.0, 0.0]), ex.length_m,
                    ex.section.ei_n_m2 * fac, ex.section.ea_n * fac, ex.section.mass_per_length_kg_m,
                    f.elements_per_boom)
        if ex.rear_bearing_from_tip_m <= ex.tip_offset_m + s_e + 1e-3:
            raise ValidationError(f"{c.name}: at extension_m={s_e:.4g} the rear slide pad "
                                  f"({ex.rear_bearing_from_tip_m} m from the tip) is outside the jib (front "
                                  f"bearing {ex.tip_offset_m + s_e:.4g} m from the tip)")
        return {"pillar": pillar, "lift_boom": lift, "jib_boom": jib, "extension": ext}

    def _lumps(self, beam: _Beam, mass: float, cm: np.ndarray, izz: float) -> tuple[list, dict]:
        """Split a body's non-distributed mass into two axis-symmetric points matching mass, CM (and Izz).

        Returns ``[(s, t, m), ...]`` and a report dict.
        """
        m_b = beam.mu * beam.length
        c_b = beam.a0 + 0.5 * beam.length * beam.u
        m_l = mass - m_b
        rep = {"mass_kg": mass, "distributed_kg": m_b, "lumped_kg": m_l}
        if m_l < -1e-9:
            raise ValidationError(f"{self.crane.name}: {beam.name} distributed mass {m_b:.4g} kg exceeds "
                                  f"its total mass {mass:.4g} kg (section.mass_per_length_kg_m too large)")
        if m_l < 1e-6:
            rep.update(izz_target_kg_m2=izz, izz_model_kg_m2=m_b * beam.length**2 / 12 + m_b * float(np.sum((c_b - cm)**2)))
            return [], rep
        c_l = (mass * cm - m_b * c_b) / m_l
        s_l, t_l = beam.st(c_l)
        if s_l < 0 or s_l > beam.length:
            s_l = min(max(s_l, 0.0), beam.length)  # keep the lump on the member; CM then deviates (reported)
        i_dist = m_b * beam.length**2 / 12 + m_b * float(np.sum((c_b - cm)**2))
        p_l = beam.a0 + s_l * beam.u + t_l * np.array([-beam.u[1], beam.u[0]])
        i_point = m_l * float(np.sum((p_l - cm)**2))
        deficit = izz - i_dist - i_point
        a = math.sqrt(deficit / m_l) if deficit > 0 else 0.0
        a = min(a, s_l, beam.length - s_l)  # both halves stay inside the span
        lumps = [(s_l - a, t_l, 0.5 * m_l), (s_l + a, t_l, 0.5 * m_l)] if a > 1e-4 else [(s_l, t_l, m_l)]
        cm_model = (m_b * c_b + m_l * p_l) / mass
        rep.update(izz_target_kg_m2=izz, izz_model_kg_m2=i_dist + i_point + m_l * a * a,
                   cm_target_m=list(map(float, cm)), cm_model_m=list(map(float, cm_model)))
        return lumps, rep

    # ------------------------------------------------------------------ build / re-pose
    @property
    def _geom(self) -> ScalarGeometry:
        """Scalar geometry of the variant (cached; the variant is immutable)."""
        g = getattr(self, "_geom_cache", None)
        if g is None:
            g = self._geom_cache = ScalarGeometry.from_crane(self.crane)
        return g

    def _pose_frames(self, p: OperatingPoint):
        """Lift angle, absolute jib angle, J1, J2, J10 [rad, m] of an operating point and the body frames.

        Uses :class:`freqmap.runtime.scalar_kinematics.ScalarGeometry` (the scalar twin of
        :func:`freqmap.variants.kinematics.pose`, tested against it to 1e-12); the full
        :class:`~freqmap.variants.kinematics.Pose` is available as :attr:`pose`.
        """
        g = self._geom
        th1 = g.lift_angle_rad(p.lift_stroke_m)
        j10l, (j3x, j3y) = g.fourbar_lift_frame(p.jib_stroke_m)
        th2 = (math.atan2(j3y - g.j2y, j3x - g.j2x) - g.a23 + math.pi) % (2.0 * math.pi) - math.pi
        thj = th1 + th2
        if not (math.isfinite(th1) and math.isfinite(thj)):
            raise ValidationError(f"{self.crane.name}: pose undefined at lift_stroke_m={p.lift_stroke_m}, "
                                  f"jib_stroke_m={p.jib_stroke_m} (mechanism cannot assemble)")
        c1, s1 = math.cos(th1), math.sin(th1)
        pj1 = np.array((g.j1x, g.j1y))
        pj2 = pj1 + np.array([c1 * g.j2x - s1 * g.j2y, s1 * g.j2x + c1 * g.j2y])
        pj10 = pj1 + np.array([c1 * j10l[0] - s1 * j10l[1], s1 * j10l[0] + c1 * j10l[1]])
        pz = _PoseLite(th1, thj, pj1, pj2, pj10)
        frames = {"pillar": (np.zeros(2), 0.0), "lift_boom": (pj1, th1), "jib_boom": (pj2, thj),
                  "extension": (pj2, thj)}
        return pz, frames

    @property
    def pose(self) -> kin.Pose:
        """Full kinematic pose (:func:`freqmap.variants.kinematics.pose`) of the current operating point."""
        p = self.point
        return kin.pose(self.crane, p.lift_stroke_m, p.jib_stroke_m, p.extension_m)

    def _build(self, p: OperatingPoint) -> None:
        c, f = self.crane, self.fidelity
        pz, frames = self._pose_frames(p)
        beams = self._beams(p.extension_m)
        lb, jb, ex = c.lift_boom, c.jib_boom, c.extension
        pil, lift, jib, ext = beams["pillar"], beams["lift_boom"], beams["jib_boom"], beams["extension"]
        fb = c.four_bar
        m10 = max(0.5 * (fb.link_mass_kg + fb.coupler_mass_kg), J10_MIN_MASS_KG)
        # J10's share is taken from the lift boom (four-bar lumped there, Table 3.4 note)
        extra10 = m10 - 0.5 * (fb.link_mass_kg + fb.coupler_mass_kg)
        rb_local = np.array([ex.length_m - ex.rear_bearing_from_tip_m, 0.0]) + ext.a0  # jib frame
        pts = {
            "pillar": {"J1": np.array(c.pillar.lift_pin_m), "J6": np.array(c.pillar.lift_cylinder_pin_m)},
            "lift_boom": {"J1": np.zeros(2), "J7": np.array(lb.lift_cylinder_pin_m),
                          "J9": np.array(lb.jib_cylinder_pin_m), "J8": np.array(lb.link_pin_m),
                          "J2": np.array(lb.jib_pin_m)},
            "jib_boom": {"J2": np.zeros(2), "J3": np.array(jb.link_pin_m), "J4": np.array(jb.extension_base_m),
                         "RB": rb_local - np.array([0.0, CONTACT_ARM_M])},
            "extension": {"RB": rb_local, "J4": np.array(jb.extension_base_m),
                          "J5": np.array([jb.extension_base_m[0] + ex.tip_offset_m + p.extension_m,
                                          jb.extension_base_m[1] + ex.tip_y_m])},
        }
        props = {"lift_boom": (lb.mass_kg - extra10, np.array(lb.cm_m), lb.inertia_kg_m2),
                 "jib_boom": (jb.mass_kg, np.array(jb.cm_m), jb.inertia_kg_m2),
                 "extension": (ex.mass_kg, np.array(pts["extension"]["J5"]) - np.array([ex.cm_from_tip_m, 0.0]),
                               ex.inertia_kg_m2)}
        st = {b: {k: beams[b].st(v) for k, v in pp.items()} for b, pp in pts.items()}
        lumps, mass_rep = {}, {}
        for b, (m, cm, izz) in props.items():
            lumps[b], mass_rep[b] = self._lumps(beams[b], m, cm, izz)
        mass_rep["lift_boom"]["j10_node_kg"] = m10
        for b in beams:
            for s, _t in st.get(b, {}).values():
                beams[b].add_station(s)
            for s, _t, _m in lumps.get(b, []):
                beams[b].add_station(s)
            beams[b].mesh()

        beta = c.damping.stiffness_proportional_s
        B = _Builder(f.gravity_m_s2, beta)
        for b, beam in beams.items():
            B.add_beam(beam, *frames[b], group=b)
        mbs = B.mbs
        # base: fix x, y, axial slope; base rotation (lateral slope) on the rotational spring
        n_base = pil.nodes[0]
        for k in (0, 1, 3):
            B.fix_coordinate(n_base, k)
        B.coordinate_spring(n_base, 2, c.pillar.base_rotational_stiffness_n_m_rad)
        self.base_spring = (n_base, 2, c.pillar.base_rotational_stiffness_n_m_rad)
        # pins between coincident nodes (linear constraints)
        B.revolute(pil.nodes[pil.node_at(st["pillar"]["J1"][0])], lift.nodes[lift.node_at(0.0)])
        B.revolute(lift.nodes[lift.node_at(st["lift_boom"]["J2"][0])], jib.nodes[jib.node_at(st["jib_boom"]["J2"][0])])
        B.revolute(jib.nodes[jib.node_at(st["jib_boom"]["J4"][0])], ext.nodes[ext.node_at(st["extension"]["J4"][0])])
        mk = {(b, k): B.marker(beams[b], *st[b][k]) for b in st for k in st[b]}
        # lumped masses
        self._lump_layout = {}
        for b, ls in lumps.items():
            for i, (s, t, m) in enumerate(ls):
                name = f"{b}_lump{i}"
                B.add_mass(name, beams[b], s, t, m, self._beam_point(beams[b], frames[b], s, t), b,
                           f.rigid_stiffness_n_m)
                self._lump_layout[name] = (b, s, t)
        # tip mass at J5 (total tip mass: gripper + rotator + payload)
        s5, t5 = st["extension"]["J5"]
        B.add_mass("tip", ext, s5, t5, p.tip_mass_kg if abs(t5) < _TOL else max(p.tip_mass_kg, 1e-2),
                   self._beam_point(ext, frames["extension"], s5, t5), "tip", f.rigid_stiffness_n_m)
        self.tip_node = (ext.nodes[ext.node_at(s5)], p.tip_mass_kg) if abs(t5) < _TOL else None
        # four-bar pin J10: point node with the link/coupler share of mass
        j10 = np.asarray(pz.j10, float)
        n10 = mbs.AddNode(NodePoint2D(referenceCoordinates=list(j10)))
        B.mass_points["J10"] = mbs.AddObject(ObjectMassPoint2D(nodeNumber=n10, mass=m10))
        B._gravity(B.mass_points["J10"])
        B.groups.setdefault("four_bar", []).append(n10)
        m10k = mbs.AddMarker(MarkerNodePosition(nodeNumber=n10))
        self._n10 = n10
        # springs: cylinders (hydraulic), link and coupler (rigid two-force members), rear pad contact
        damp_c = c.damping.cylinder_damping_n_s_m
        B.add_spring("lift_cylinder", "cylinder", mk["pillar", "J6"], mk["lift_boom", "J7"], 1.0, 1.0, 0.0, damp_c)
        B.add_spring("jib_cylinder", "cylinder", mk["lift_boom", "J9"], m10k, 1.0, 1.0, 0.0, damp_c)
        B.add_spring("link", "rigid", mk["lift_boom", "J8"], m10k, fb.link_length_m, f.rigid_stiffness_n_m)
        B.add_spring("coupler", "rigid", m10k, mk["jib_boom", "J3"], fb.coupler_length_m, f.rigid_stiffness_n_m)
        B.add_spring("rear_pad", "contact", mk["jib_boom", "RB"], mk["extension", "RB"], CONTACT_ARM_M,
                     f.contact_stiffness_n_m)
        self.B, self.mbs, self.beams, self._st = B, mbs, beams, st
        self._mass_report = mass_rep
        self._extension = p.extension_m
        self.n_builds += 1
        self._apply(p, pz, frames, first=True)

    def _beam_point(self, beam: _Beam, frame, s: float, t: float) -> np.ndarray:
        return np.array(self._beam_point_xy(beam.local_point(s, t), frame))

    @staticmethod
    def _beam_point_xy(loc, frame) -> list:
        """Global [x, y] [m] of the body-frame point ``loc`` (plain floats; the build and re-pose use it)."""
        origin, ang = frame
        c, s = math.cos(ang), math.sin(ang)
        lx, ly = loc
        return [c * lx - s * ly + float(origin[0]), s * lx + c * ly + float(origin[1])]

    def _apply(self, p: OperatingPoint, pz, frames, first: bool = False) -> None:
        """Write the pose, cylinder stiffnesses/lengths and the tip mass into the system (assemble at a build)."""
        c, mbs, B = self.crane, self.mbs, self.B
        xy = {}  # reference position [m] of every node, for the static preload estimate
        lay = self.__dict__.get("_apply_layout")
        if lay is None or lay[0] is not B:  # per build: node numbers and body-frame points of the free masses
            free = []
            for name, (n, _mk, (s, t)) in B.free_mass_nodes.items():
                b = self._lump_layout[name][0] if name in self._lump_layout else "extension"
                free.append((n, int(n), b, self.beams[b].local_point(float(s), float(t))))
            lay = self._apply_layout = (B, [(b, beam, [(n, int(n)) for n in beam.nodes])
                                            for b, beam in self.beams.items()], free)
        _, beams, free = lay
        pillar = None if first else self.__dict__.get("_pillar_ref")
        slopes = {}
        for b, beam, nodes in beams:
            if b == "pillar" and pillar is not None:  # its frame does not depend on the pose: nothing to write
                xy.update(pillar[0])
                slopes[b] = pillar[1]
                continue
            pts, (sx, sy) = beam.global_node_list(*frames[b])
            slopes[b] = (sx, sy)
            for (n, ni), (x, y) in zip(nodes, pts, strict=True):
                if not first:
                    mbs.SetNodeParameter(n, "referenceCoordinates", [x, y, sx, sy])
                xy[ni] = (x, y)
            if b == "pillar":
                self._pillar_ref = ({ni: xy[ni] for _n, ni in nodes}, (sx, sy))
        #: unit reference slope (sx, sy) per beam in the current pose (the strain-energy shares use it)
        self.beam_slopes = slopes
        for n, ni, b, loc in free:
            q = self._beam_point_xy(loc, frames[b])
            if not first:
                mbs.SetNodeParameter(n, "referenceCoordinates", q)
            xy[ni] = q
        j10 = np.asarray(pz.j10, float)
        if not first:
            mbs.SetNodeParameter(self._n10, "referenceCoordinates", list(j10))
        xy[int(self._n10)] = j10
        self._xy = xy
        # tip mass
        m_tip = p.tip_mass_kg if "tip" not in B.free_mass_nodes else max(p.tip_mass_kg, 1e-2)
        mbs.SetObjectParameter(B.mass_points["tip"], "mass", float(m_tip))
        self._m_tip = float(m_tip)
        if getattr(self, "tip_node", None) is not None:
            self.tip_node = (self.tip_node[0], float(m_tip))
        # cylinders: closed-valve stiffness at the commanded stroke, reference length = commanded length
        hyd = c.hydraulics
        for name, cyl, stroke in (("lift_cylinder", c.lift_cylinder, p.lift_stroke_m),
                                  ("jib_cylinder", c.jib_cylinder, p.jib_stroke_m)):
            sp = B.springs[name]
            sp.reference_length_m = cyl.min_length_m + stroke
            sp.stiffness_n_m = hydraulic_stiffness_n_m(cyl, hyd, stroke)
            sp.preload_n = 0.0  # statics find it (locked-cylinder solve); 0 keeps re-pose == fresh build
            mbs.SetObjectParameter(sp.obj, "referenceLength", sp.reference_length_m)
            mbs.SetObjectParameter(sp.obj, "stiffness", sp.stiffness_n_m)
            mbs.SetObjectParameter(sp.obj, "force", sp.preload_n)
        self.point = p
        if first:  # re-pose: parameter changes need no Assemble (results bit-identical to a fresh build)
            mbs.Assemble()
            self.check_reference_pose()  # the reference pose is the commanded pose

    def check_reference_pose(self, tol_m: float = 1e-6) -> None:
        """Raise AssertionError unless the model's pin-to-pin cylinder lengths in the reference pose equal the
        commanded ones (min length + stroke) within ``tol_m`` [m] (run at every build; the tests run it over
        re-posed grids)."""
        for name in ("lift_cylinder", "jib_cylinder"):
            length = self.spring_length_m(name, exu.ConfigurationType.Reference)
            if abs(length - self.B.springs[name].reference_length_m) > tol_m:
                raise AssertionError(f"{name}: model length {length:.6f} m differs from the kinematic length "
                                     f"{self.B.springs[name].reference_length_m:.6f} m")  # pragma: no cover

    def set_point(self, point: OperatingPoint) -> None:
        """Move the model to a new operating point (re-pose; a new extension rebuilds).

        Raises
        ------
        ValidationError
            If the pose cannot assemble or violates the model's geometry (rear pad outside the jib).
        """
        with quiet_exudyn():
            if self.point is None or abs(point.extension_m - self._extension) > 1e-12:
                self._build(point)
            else:
                pz, frames = self._pose_frames(point)
                self._apply(point, pz, frames)

    def reset(self) -> None:
        """Put the model into the state a fresh build at the current operating point has.

        Zero displacements and velocities, zero cylinder preloads, closed-valve stiffnesses, full gravity.
        Cheap (no rebuild). Every static solve starts from this state anyway, so a re-posed model gives the
        same numbers as a fresh build bit for bit (``tests/test_model.py``); the sweep calls this at the
        start of each chunk.
        """
        pz, frames = self._pose_frames(self.point)
        self._apply(self.point, pz, frames)
        for ld in self.B.gravity_loads:
            self.mbs.SetLoadParameter(ld, "loadVector", [0.0, -self.B.gravity, 0.0])
        z = np.zeros(self.mbs.systemData.ODE2Size())
        for cfg in (exu.ConfigurationType.Initial, exu.ConfigurationType.Current):
            self.mbs.systemData.SetODE2Coordinates(z, configuration=cfg)
            self.mbs.systemData.SetODE2Coordinates_t(z, configuration=cfg)

    # ------------------------------------------------------------------ accessors
    def static_tension_estimate_n(self) -> dict[str, float]:
        """Rigid-body estimate of the static cylinder tensions [N] (tension positive) in the reference pose.

        Moment balance of the whole boom about J1 gives the lift cylinder; the jib (with extension and tip)
        about J2 gives the coupler force, and the force balance of the four-bar node J10 (coupler, link, jib
        cylinder, J10's mass) the jib cylinder. Masses: beams at their element midpoints, point masses at
        their nodes. Elastic deflection is ignored (error ~0.1 %); the statics use it as the first preload.
        """
        mbs, B, ref = self.mbs, self.B, exu.ConfigurationType.Reference
        g = float(B.gravity)
        xy = self._xy
        est = getattr(self, "_est_layout", None)
        if est is None or est[0] is not mbs:  # per build: masses and which of them sit on the jib side
            beams = []
            for b in ("lift_boom", "jib_boom", "extension"):
                beam = self.beams[b]
                nodes = [int(n) for n in beam.nodes]
                me = (beam.mu * np.diff(beam.s_nodes)).tolist()
                # sum m x over the elements = sum_k w_k x_k with w_k = (m_{k-1} + m_k) / 2 (midpoint rule)
                w = [0.5 * (a + c) for a, c in zip([0.0] + me, me + [0.0], strict=True)]
                beams.append((b != "lift_boom", nodes, w, float(sum(me))))
            pts = []
            for name, obj in B.mass_points.items():  # masses are fixed per build, except the tip's (None)
                owner = self._lump_layout[name][0] if name in self._lump_layout else ("extension" if name == "tip" else "")
                m = None if name == "tip" else float(mbs.GetObjectParameter(obj, "mass"))
                pts.append((m, int(mbs.GetObjectParameter(obj, "nodeNumber")), owner in ("jib_boom", "extension")))
            lift = self.beams["lift_boom"]
            j2_node = int(lift.nodes[lift.node_at(self._st["lift_boom"]["J2"][0])])
            sp = B.springs
            markers = (*sp["lift_cylinder"].markers, *sp["jib_cylinder"].markers, sp["link"].markers[0],
                       sp["coupler"].markers[1])
            est = self._est_layout = (mbs, beams, pts, int(lift.nodes[0]), j2_node, markers)
        _, beams, pts, j1_node, j2_node, markers = est
        ml = mxl = mj = mxj = 0.0  # mass and first moment (x) beyond J1 / of the jib side
        for on_jib, nodes, w, m_b in beams:
            mx = sum(wk * xy[n][0] for wk, n in zip(w, nodes, strict=True))
            ml += m_b
            mxl += mx
            if on_jib:
                mj += m_b
                mxj += mx
        m10 = 0.0
        m_tip = self._m_tip
        for m, node, on_jib in pts:
            if m is None:
                m = m_tip
            mx = m * xy[node][0]
            ml += m
            mxl += mx
            if on_jib:
                mj += m
                mxj += mx
            if node == int(self._n10):
                m10 = m
        j6, j7, j9, j10, j8, j3 = (mbs.GetMarkerOutput(mk, exu.OutputVariableType.Position, ref) for mk in markers)
        j1x, j1y = xy[j1_node][0], xy[j1_node][1]
        j2x, j2y = xy[j2_node][0], xy[j2_node][1]

        def unit(a, b):
            dx, dy = b[0] - a[0], b[1] - a[1]
            d = math.hypot(dx, dy)
            return dx / d, dy / d

        ex, ey = unit(j6, j7)
        push_lift = g * (mxl - ml * j1x) / ((j7[0] - j1x) * ey - (j7[1] - j1y) * ex)
        ux, uy = unit(j10, j3)
        push_c = g * (mxj - mj * j2x) / ((j3[0] - j2x) * uy - (j3[1] - j2y) * ux)
        (lx, ly), (cx, cy) = unit(j8, j10), unit(j9, j10)
        rx, ry = push_c * ux, push_c * uy + m10 * g
        det = lx * cy - ly * cx  # [u_link u_cyl] [f_link, f_cyl]^T = rhs (Cramer)
        push_jib = (lx * ry - ly * rx) / det
        return {"lift_cylinder": -float(push_lift), "jib_cylinder": -float(push_jib)}

    def tip_mass(self) -> tuple[int, tuple[int, int], float]:
        """The tip mass point: Exudyn object, ODE2 indices of its node's x and y, and its mass [kg] (the one
        mass that changes between operating points of a build)."""
        lay = self.__dict__.get("_tip_layout")
        if lay is None or lay[0] is not self.mbs:
            obj = self.B.mass_points["tip"]
            i = self.mbs.GetNodeODE2Index(self.mbs.GetObjectParameter(obj, "nodeNumber"))
            lay = self._tip_layout = (self.mbs, obj, (i, i + 1))
        return lay[1], lay[2], self._m_tip

    def set_preload(self, name: str, tension_n: float) -> None:
        """Set a cylinder preload [N] (tension positive, Exudyn convention) without re-assembling."""
        sp = self.B.springs[name]
        sp.preload_n = float(tension_n)
        self._preload_cache[name] = sp.preload_n
        self.mbs.SetObjectParameter(sp.obj, "force", sp.preload_n)

    def spring_length_m(self, name: str, configuration=None) -> float:
        """Pin-to-pin length [m] of spring ``name`` (default: current configuration)."""
        cfg = configuration or exu.ConfigurationType.Current
        if cfg == exu.ConfigurationType.Current:  # one call instead of two marker positions (within 1 ulp)
            return float(self.mbs.GetObjectOutput(self.B.springs[name].obj, exu.OutputVariableType.Distance))
        m0, m1 = self.B.springs[name].markers
        p0 = self.mbs.GetMarkerOutput(m0, exu.OutputVariableType.Position, cfg)
        p1 = self.mbs.GetMarkerOutput(m1, exu.OutputVariableType.Position, cfg)
        return math.hypot(p1[0] - p0[0], p1[1] - p0[1])

    def spring_tension_n(self, name: str) -> float:
        """Current spring force [N], tension positive (Exudyn ``ForceLocal``)."""
        return float(self.mbs.GetObjectOutput(self.B.springs[name].obj, exu.OutputVariableType.ForceLocal))

    @property
    def springs(self) -> dict[str, SpringInfo]:
        return self.B.springs

    def coordinate_groups(self) -> dict[str, np.ndarray]:
        """ODE2 coordinate indices [-] per component ('pillar', 'lift_boom', ..., 'tip', 'four_bar').

        Cached per build (re-posing keeps the numbering); treat the arrays as read-only.
        """
        g = self.mbs.sys.get("freqmap_coordinate_groups")
        if g is None:
            g = self.mbs.sys["freqmap_coordinate_groups"] = self.B.coordinate_groups()
        return g

    def n_ode2(self) -> int:
        """Number of ODE2 coordinates (before constraint projection)."""
        return int(self.mbs.systemData.ODE2Size())

    def mass_report(self) -> dict:
        """Per boom: total, distributed and lumped mass [kg], target vs model CM [m] and Izz [kg m^2]."""
        return {k: dict(v) for k, v in self._mass_report.items()}

    def total_mass_kg(self) -> float:
        """Total moving + pillar mass [kg] in the model (beams + point masses)."""
        tot = sum(b.mu * b.length for b in self.beams.values())
        for o in self.B.mass_points.values():
            tot += float(self.mbs.GetObjectParameter(o, "mass"))
        return tot

    def node_positions(self, configuration=None) -> dict[str, np.ndarray]:
        """Beam node positions [m] (n, 2) per boom in the given configuration (default current)."""
        cfg = configuration or exu.ConfigurationType.Current
        out = {}
        for b, beam in self.beams.items():
            out[b] = np.array([np.asarray(self.mbs.GetNodeOutput(n, exu.OutputVariableType.Position, cfg))[:2]
                               for n in beam.nodes])
        return out

    def linearize(self, point: OperatingPoint | None = None, n_modes: int = 6, damped: bool = True):
        """Re-pose (if ``point`` given), solve statics and the eigenproblem; see :func:`freqmap.model.analysis.linearize_model`."""
        from freqmap.model.analysis import linearize_model

        if point is not None:
            self.set_point(point)
        return linearize_model(self, n_modes=n_modes, damped=damped)


# --------------------------------------------------------------------------------------------------
# Verification models (same building blocks)
# --------------------------------------------------------------------------------------------------
class CantileverModel:
    """Horizontal ANCF cantilever, clamped at x = 0, with a tip point mass (verification).

    Parameters
    ----------
    length_m, ei_n_m2, ea_n, mass_per_length_kg_m, tip_mass_kg : float
    n_elements : int
    gravity_m_s2 : float
        0 for the pure Euler-Bernoulli comparison.
    """

    def __init__(self, length_m: float, ei_n_m2: float, ea_n: float, mass_per_length_kg_m: float,
                 tip_mass_kg: float, n_elements: int, gravity_m_s2: float = 0.0) -> None:
        beam = _Beam("cantilever", np.zeros(2), np.array([1.0, 0.0]), length_m, ei_n_m2, ea_n,
                     mass_per_length_kg_m, n_elements)
        beam.mesh()
        B = _Builder(gravity_m_s2)
        B.add_beam(beam, np.zeros(2), 0.0, "beam")
        for k in range(4):  # clamp: all four coordinates (findings)
            B.fix_coordinate(beam.nodes[0], k)
        B.add_mass("tip", beam, length_m, 0.0, tip_mass_kg, np.array([length_m, 0.0]), "tip", 1.0)
        B.mbs.Assemble()
        self.B, self.mbs, self.beams = B, B.mbs, {"beam": beam}
        self.springs = B.springs

    def coordinate_groups(self) -> dict[str, np.ndarray]:
        return self.B.coordinate_groups()


class CylinderArmModel:
    """Rigid arm on a pivot, held by one closed-valve cylinder, with a point mass (verification).

    The arm (a very stiff ANCF beam of length ``arm_length_m``) pivots at the origin, horizontal; the
    cylinder pushes at ``cylinder_pin_m`` along the arm from a base pin straight below it at distance
    ``cylinder_length_m`` (so the cylinder stands perpendicular to the arm), and the mass sits at the arm's
    end.

    Parameters
    ----------
    cylinder : Cylinder
    hydraulics : Hydraulics
    stroke_m : float
        Cylinder stroke [m]; the cylinder length is ``cylinder.min_length_m + stroke_m``.
    arm_length_m, cylinder_pin_m, mass_kg, arm_mass_per_length_kg_m : float
    """

    def __init__(self, cylinder: Cylinder, hydraulics: Hydraulics, stroke_m: float, arm_length_m: float,
                 cylinder_pin_m: float, mass_kg: float, arm_mass_per_length_kg_m: float = 1.0,
                 gravity_m_s2: float = GRAVITY_M_S2, n_elements: int = 2) -> None:
        ei = 1e12
        beam = _Beam("arm", np.zeros(2), np.array([1.0, 0.0]), arm_length_m, ei, 1e13, arm_mass_per_length_kg_m,
                     n_elements)
        beam.add_station(cylinder_pin_m)
        beam.mesh()
        B = _Builder(gravity_m_s2)
        B.add_beam(beam, np.zeros(2), 0.0, "arm")
        B.fix_coordinate(beam.nodes[0], 0)
        B.fix_coordinate(beam.nodes[0], 1)
        B.add_mass("tip", beam, arm_length_m, 0.0, mass_kg, np.array([arm_length_m, 0.0]), "tip", 1.0)
        length = cylinder.min_length_m + stroke_m
        nb = B.mbs.AddNode(NodePointGround(referenceCoordinates=[cylinder_pin_m, -length, 0.0]))
        mb = B.mbs.AddMarker(MarkerNodePosition(nodeNumber=nb))
        k = hydraulic_stiffness_n_m(cylinder, hydraulics, stroke_m)
        B.add_spring("cylinder", "cylinder", mb, B.marker(beam, cylinder_pin_m, 0.0), length, k)
        B.mbs.Assemble()
        self.B, self.mbs, self.beams = B, B.mbs, {"arm": beam}
        self.springs = B.springs
        self.stiffness_n_m = k
        self.cylinder = cylinder
        self._preload_cache: dict[str, float] = {}

    def coordinate_groups(self) -> dict[str, np.ndarray]:
        return self.B.coordinate_groups()

    set_preload = CraneModel.set_preload
    spring_length_m = CraneModel.spring_length_m
    spring_tension_n = CraneModel.spring_tension_n
