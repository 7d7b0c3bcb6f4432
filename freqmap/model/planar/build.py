"""Planar flexible multibody model of a hydraulic log crane in Exudyn (:class:`CraneModel`).

The model follows the thesis's ADAMS model (Kovanen 2003, section 3.1, Table 3.1) in the luffing plane:

* **Booms as ANCF cable elements** (``ObjectANCFCable2D``, Euler-Bernoulli, 4 coordinates per node) along
  straight beam axes through the pins, with nodes at every attachment point and the body masses split
  into distributed and lumped parts (:mod:`freqmap.model.core.beams`).

* **Joints.** Pins on a beam axis (J1 pillar/lift boom, J2 lift boom/jib, J4 jib/extension front bearing)
  are revolute joints between coincident nodes; every joint that involves an offset is a spring element
  (:mod:`freqmap.model.core.assembly`): the four-bar link J8-J10 and coupler J10-J3 (massless two-force
  members -> axial springs of ``Fidelity.rigid_stiffness_n_m``), the lumped-mass attachments (Cartesian
  springs) and the cylinders.

* **Extension in the jib.** Front bearing at J4 (pin, which also holds the extension axially: its own
  cylinder is taken as rigid); rear pad on the extension at ``rear_bearing_from_tip_m`` from the tip: a
  contact spring of stiffness ``Fidelity.contact_stiffness_n_m`` normal to the sliding direction, from the
  pad to a jib point ``CONTACT_ARM_M`` below it (it carries only normal force; its tangential stiffness is
  the negligible geometric term force/arm). Overlap, bearing stations and the mass distribution follow s_E.

* **Cylinders** (lift J6-J7, jib J9-J10) as axial springs with the closed-valve hydraulic stiffness
  (:func:`freqmap.model.core.hydraulics.hydraulic_stiffness_n_m`, eq. 3.3-3.4 linearised at fixed oil mass) and a
  preload (the spring ``force``) that :func:`freqmap.model.analysis.statics.solve_static` iterates until the static
  pose holds the commanded stroke. Exudyn's hydraulic actuator is not used (docs/exudyn-notes.md,
  "Hydraulic actuators").

* **Base.** The pillar's base node is fixed in x, y and the axial slope component; the lateral slope
  component (the base rotation) is held by a coordinate spring of ``base_rotational_stiffness_n_m_rad``.
  All four coordinates of the clamped node are thus restrained (docs/exudyn-notes.md, "Clamping an ANCF
  node").

* **Tip.** Gripper + rotator + payload = total tip mass, a point mass at J5; gravity 9.81 m/s^2.

``CraneModel`` holds one Exudyn system and re-poses it for a new lift stroke, jib stroke and tip mass
(:mod:`freqmap.model.planar.repose`); a new extension rebuilds the system (its stations and element lengths
change). Never pickle the model; workers build their own from plain parameters (docs/exudyn-notes.md,
"Pickling").
"""

from __future__ import annotations

import exudyn as exu
import numpy as np
from exudyn.itemInterface import MarkerNodePosition, NodePoint2D, ObjectMassPoint2D

from freqmap.errors import ValidationError
from freqmap.model.core.assembly import (
    ON_AXIS_TOL_M,
    SpringAccess,
    SystemBuilder,
)
from freqmap.model.core.beams import (
    CONTACT_ARM_M,
    OFFSET_TIP_NODE_MASS_KG,
    Beam,
    CraneLayout,
    crane_layout,
    frame_point_xy,
)
from freqmap.model.core.interface import SystemCache
from freqmap.model.core.parameters import Fidelity, OperatingPoint, mid_stroke_point
from freqmap.model.core.quiet import quiet_exudyn
from freqmap.model.planar.repose import PoseLayout, pose_frames, write_cylinders, write_reference_pose
from freqmap.model.planar.tension_estimate import (
    TensionEstimateLayout,
    rigid_body_tensions_n,
    tension_estimate_layout,
)
from freqmap.runtime import ScalarGeometry
from freqmap.variants import CraneVariant

__all__ = ["CraneModel", "Fidelity", "OperatingPoint"]

#: Mass [kg] of the tip node beyond the tip mass when J5 lies off the extension's axis (a mass node of its own
#: must not be massless): taken from the extension (:data:`freqmap.model.core.beams.OFFSET_TIP_NODE_MASS_KG`).
MIN_OFFSET_TIP_MASS_KG = OFFSET_TIP_NODE_MASS_KG


def _beam_point(beam: Beam, frame: tuple, s: float, t: float) -> np.ndarray:
    """Global position [m] of the point (s, t) [m] of ``beam`` in the body ``frame``."""
    return np.array(frame_point_xy(beam.local_point(s, t), frame))


class CraneModel(SpringAccess):
    """One Exudyn system of a crane variant, re-posable over operating points.

    Fixed properties (``crane``, ``fidelity``, ``geometry``) are set here; the system and its bookkeeping are
    rebuilt for a new extension, and a new lift stroke, jib stroke or tip mass is written into it
    (:meth:`set_point`). The physics is done by functions: :mod:`freqmap.model.core.beams` (layout),
    :mod:`freqmap.model.planar.repose`, :mod:`freqmap.model.planar.tension_estimate`; statics, modes and linearisation
    take the model as an argument (:func:`freqmap.model.linearize_model`).

    Parameters
    ----------
    crane : CraneVariant
    fidelity : Fidelity, optional
    point : OperatingPoint, optional
        First operating point (default: middle of the stroke ranges, zero extension, zero tip mass).

    Attributes
    ----------
    builder : SystemBuilder
        The current build (Exudyn system ``mbs``, springs, point masses).
    beams : dict of str to Beam
        The current build's beams.
    layout : CraneLayout
        Axis coordinates of the pins, lumps and mass report of the current build.
    cache : SystemCache
        Values the analysis functions derive once per build.
    point : OperatingPoint
        The current operating point.
    n_builds : int
        Number of Exudyn systems built so far.
    beam_slopes : dict
        Unit reference slope (sx, sy) per beam in the current pose (the strain-energy shares use it).
    tip_node : tuple or None
        (extension node, tip mass [kg]) when J5 lies on the extension's axis (no node of its own).
    base_spring : tuple
        (base node, coordinate, stiffness [N m/rad]) of the base rotation spring.

    Notes
    -----
    After :meth:`set_point` the system is assembled in the *reference* (unloaded, commanded) pose; use
    :func:`freqmap.model.solve_static` and :func:`freqmap.model.modal_analysis`, or simply
    :func:`freqmap.model.linearize_model`.
    """

    def __init__(self, crane: CraneVariant, fidelity: Fidelity | None = None,
                 point: OperatingPoint | None = None) -> None:
        self.crane = crane
        self.fidelity = fidelity or Fidelity()
        if self.fidelity.dimension != "planar":  # the 3D model is another class: never build planar silently
            raise ValidationError(f"CraneModel is the planar model; Fidelity(dimension={self.fidelity.dimension!r}) "
                                  "needs freqmap.model.build_model (SpatialCraneModel)")
        #: scalar geometry of the variant (the variant is immutable)
        self.geometry = ScalarGeometry.from_crane(crane)
        if point is None:
            point = mid_stroke_point(crane)
        # per build
        self.builder: SystemBuilder | None = None
        self.mbs: exu.MainSystem | None = None
        self.beams: dict[str, Beam] = {}
        self.layout: CraneLayout | None = None
        self.cache = SystemCache()
        self.base_spring: tuple[int, int, float] | None = None
        self.tip_node: tuple[int, float] | None = None
        self.extension_m = 0.0
        self.n_builds = 0
        self._lump_owner: dict[str, str] = {}
        self._n10 = -1
        self._pose_layout: PoseLayout | None = None
        self._estimate_layout: TensionEstimateLayout | None = None
        self._tip_indices: tuple[int, int] = (-1, -1)
        # per operating point
        self.point: OperatingPoint | None = None
        self.beam_slopes: dict[str, tuple[float, float]] | None = None
        self._xy: dict = {}
        self._m_tip = 0.0
        self.set_point(point)

    # ------------------------------------------------------------------ build / re-pose
    def _build(self, p: OperatingPoint) -> None:
        """A new Exudyn system for the extension of ``p``, assembled in the reference pose of ``p``."""
        c, f = self.crane, self.fidelity
        j10, frames = pose_frames(self.geometry, p, c.name)
        lay = crane_layout(c, f, p.extension_m)
        beams, st = lay.beams, lay.axis_points
        B = SystemBuilder(f.gravity_m_s2, c.damping.stiffness_proportional_s)
        for b, beam in beams.items():
            B.add_beam(beam, *frames[b], group=b)
        self._add_joints(B, beams, st)
        mk = {(b, k): B.marker(beams[b], *st[b][k]) for b in st for k in st[b]}
        self._lump_owner = {}
        for b, ls in lay.lumps.items():
            for i, (s, t, m) in enumerate(ls):
                name = f"{b}_lump{i}"
                B.add_mass(name, beams[b], s, t, m, _beam_point(beams[b], frames[b], s, t), b,
                           f.rigid_stiffness_n_m)
                self._lump_owner[name] = b
        # tip mass at J5 (total tip mass: gripper + rotator + payload)
        ext = beams["extension"]
        s5, t5 = st["extension"]["J5"]
        on_axis = abs(t5) < ON_AXIS_TOL_M
        B.add_mass("tip", ext, s5, t5, p.tip_mass_kg + lay.tip_node_kg, _beam_point(ext, frames["extension"], s5, t5),
                   "tip", f.rigid_stiffness_n_m)
        self.tip_node = (ext.nodes[ext.node_at(s5)], p.tip_mass_kg) if on_axis else None
        m10k = self._add_four_bar_node(B, j10, lay.j10_mass_kg)
        self._add_springs(B, mk, m10k)
        self.builder, self.mbs, self.beams, self.layout = B, B.mbs, beams, lay
        self.cache = SystemCache()
        self.extension_m = p.extension_m
        self.n_builds += 1
        self._pose_layout = PoseLayout.of_build(beams, B.free_mass_nodes, self._lump_owner, self._n10)
        self._estimate_layout = tension_estimate_layout(B, beams, self._lump_owner, st["lift_boom"]["J2"][0])
        self._apply(p, j10, frames, first=True)
        tip_node = self.mbs.GetNodeODE2Index(self.mbs.GetObjectParameter(B.mass_points["tip"], "nodeNumber"))
        self._tip_indices = (tip_node, tip_node + 1)

    def _add_joints(self, B: SystemBuilder, beams: dict[str, Beam], st: dict) -> None:
        """Base clamp and rotation spring, and the pins between coincident nodes (linear constraints)."""
        c = self.crane
        pil, lift, jib, ext = beams["pillar"], beams["lift_boom"], beams["jib_boom"], beams["extension"]
        # base: fix x, y, axial slope; base rotation (lateral slope) on the rotational spring
        n_base = pil.nodes[0]
        for k in (0, 1, 3):
            B.fix_coordinate(n_base, k)
        B.coordinate_spring(n_base, 2, c.pillar.base_rotational_stiffness_n_m_rad)
        self.base_spring = (n_base, 2, c.pillar.base_rotational_stiffness_n_m_rad)
        B.revolute(pil.nodes[pil.node_at(st["pillar"]["J1"][0])], lift.nodes[lift.node_at(0.0)])
        B.revolute(lift.nodes[lift.node_at(st["lift_boom"]["J2"][0])], jib.nodes[jib.node_at(st["jib_boom"]["J2"][0])])
        B.revolute(jib.nodes[jib.node_at(st["jib_boom"]["J4"][0])], ext.nodes[ext.node_at(st["extension"]["J4"][0])])

    def _add_four_bar_node(self, B: SystemBuilder, j10: np.ndarray, m10: float) -> int:
        """Four-bar pin J10 at ``j10`` [m]: a point node with the link/coupler share of mass ``m10`` [kg];
        returns its marker."""
        mbs = B.mbs
        j10 = np.asarray(j10, float)
        n10 = mbs.AddNode(NodePoint2D(referenceCoordinates=list(j10)))
        B.mass_points["J10"] = mbs.AddObject(ObjectMassPoint2D(nodeNumber=n10, mass=m10))
        B.add_gravity(B.mass_points["J10"])
        B.groups.setdefault("four_bar", []).append(n10)
        self._n10 = n10
        return mbs.AddMarker(MarkerNodePosition(nodeNumber=n10))

    def _add_springs(self, B: SystemBuilder, mk: dict, m10k: int) -> None:
        """Cylinders (hydraulic; parameters written per pose), link and coupler (rigid two-force members),
        rear pad contact."""
        f, fb = self.fidelity, self.crane.four_bar
        damp_c = self.crane.damping.cylinder_damping_n_s_m
        B.add_spring("lift_cylinder", "cylinder", mk["pillar", "J6"], mk["lift_boom", "J7"], 1.0, 1.0, 0.0, damp_c)
        B.add_spring("jib_cylinder", "cylinder", mk["lift_boom", "J9"], m10k, 1.0, 1.0, 0.0, damp_c)
        B.add_spring("link", "rigid", mk["lift_boom", "J8"], m10k, fb.link_length_m, f.rigid_stiffness_n_m)
        B.add_spring("coupler", "rigid", m10k, mk["jib_boom", "J3"], fb.coupler_length_m, f.rigid_stiffness_n_m)
        B.add_spring("rear_pad", "contact", mk["jib_boom", "RB"], mk["extension", "RB"], CONTACT_ARM_M,
                     f.contact_stiffness_n_m)

    def _apply(self, p: OperatingPoint, j10: np.ndarray, frames: dict, first: bool = False) -> None:
        """Write the pose, cylinder stiffnesses/lengths and the tip mass into the system (assemble at a build)."""
        mbs, B = self.mbs, self.builder
        # reference position [m] of every node, for the static preload estimate
        self._xy, self.beam_slopes = write_reference_pose(mbs, self._pose_layout, frames,
                                                          np.asarray(j10, float), first)
        m_tip = p.tip_mass_kg + self.layout.tip_node_kg  # the extension's share on an off-axis tip node
        mbs.SetObjectParameter(B.mass_points["tip"], "mass", float(m_tip))
        self._m_tip = float(m_tip)
        if self.tip_node is not None:
            self.tip_node = (self.tip_node[0], float(m_tip))
        write_cylinders(mbs, self.crane, B.springs, p)
        self.point = p
        if first:  # re-pose: parameter changes need no Assemble (results bit-identical to a fresh build)
            mbs.Assemble()
            self.check_reference_pose()  # the reference pose is the commanded pose

    def check_reference_pose(self, tol_m: float = 1e-6) -> None:
        """Check that the pin-to-pin cylinder lengths of the reference pose equal the commanded ones (min
        length + stroke) within ``tol_m`` [m] (run at every build; the tests run it over re-posed grids).

        Raises
        ------
        ValidationError
            If a length differs (the variant's geometry and the kinematics disagree).
        """
        for name in ("lift_cylinder", "jib_cylinder"):
            length = self.spring_length_m(name, exu.ConfigurationType.Reference)
            if abs(length - self.springs[name].reference_length_m) > tol_m:
                raise ValidationError(f"{self.crane.name}: {name} model length {length:.6f} m differs from the "
                                      f"kinematic length {self.springs[name].reference_length_m:.6f} m")  # pragma: no cover

    def set_point(self, point: OperatingPoint) -> None:
        """Move the model to a new operating point (re-pose; a new extension rebuilds).

        Raises
        ------
        ValidationError
            If the pose cannot assemble or violates the model's geometry (rear pad outside the jib).
        """
        with quiet_exudyn():
            if self.point is None or abs(point.extension_m - self.extension_m) > 1e-12:
                self._build(point)
            else:
                j10, frames = pose_frames(self.geometry, point, self.crane.name)
                self._apply(point, j10, frames)

    def reset(self) -> None:
        """Put the model into the state a fresh build at the current operating point has.

        Zero displacements and velocities, zero cylinder preloads, closed-valve stiffnesses, full gravity.
        Cheap (no rebuild). Every static solve starts from this state anyway, so a re-posed model gives the
        same numbers as a fresh build bit for bit (``tests/model/planar/test_build.py``); the sweep calls this at
        the start of each chunk.
        """
        j10, frames = pose_frames(self.geometry, self.point, self.crane.name)
        self._apply(self.point, j10, frames)
        for ld in self.builder.gravity_loads:
            self.mbs.SetLoadParameter(ld, "loadVector", [0.0, -self.builder.gravity_m_s2, 0.0])
        z = np.zeros(self.mbs.systemData.ODE2Size())
        for cfg in (exu.ConfigurationType.Initial, exu.ConfigurationType.Current):
            self.mbs.systemData.SetODE2Coordinates(z, configuration=cfg)
            self.mbs.systemData.SetODE2Coordinates_t(z, configuration=cfg)

    # ------------------------------------------------------------------ accessors
    def static_tension_estimate_n(self) -> dict[str, float]:
        """Rigid-body estimate of the static cylinder tensions [N] (tension positive) in the reference pose
        (:func:`freqmap.model.planar.tension_estimate.rigid_body_tensions_n`; the statics use it as the first
        preload)."""
        return rigid_body_tensions_n(self.mbs, self._estimate_layout, self._xy, self._m_tip, self._n10,
                                     self.builder.gravity_m_s2)

    def tip_mass(self) -> tuple[int, tuple[int, int], float]:
        """The tip mass point: Exudyn object, ODE2 indices of its node's x and y, and its mass [kg] (the one
        mass that changes between operating points of a build)."""
        return self.builder.mass_points["tip"], self._tip_indices, self._m_tip

    def coordinate_groups(self) -> dict[str, np.ndarray]:
        """ODE2 coordinate indices [-] per component ('pillar', 'lift_boom', ..., 'tip', 'four_bar').

        Cached per build (re-posing keeps the numbering); treat the arrays as read-only.
        """
        if self.cache.coordinate_groups is None:
            self.cache.coordinate_groups = self.builder.coordinate_groups()
        return self.cache.coordinate_groups

    def n_ode2(self) -> int:
        """Number of ODE2 coordinates (before constraint projection)."""
        return int(self.mbs.systemData.ODE2Size())

    def mass_report(self) -> dict:
        """Per boom: total, distributed and lumped mass [kg], file vs model mass per length [kg/m], target vs
        model CM [m] and Izz [kg m^2] (:func:`freqmap.model.core.beams.lump_masses`)."""
        return {k: dict(v) for k, v in self.layout.mass_report.items()}

    def mass_notes(self) -> list[str]:
        """Where the model's mass distribution departs from the variant file (empty when it is the file's)."""
        return list(self.layout.mass_notes)

    def total_mass_kg(self) -> float:
        """Total moving + pillar mass [kg] in the model (beams + point masses)."""
        tot = sum(b.mu * b.length for b in self.beams.values())
        for o in self.builder.mass_points.values():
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
