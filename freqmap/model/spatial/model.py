"""3D flexible multibody model of a log crane in Exudyn (:class:`SpatialCraneModel`): luffing and slewing.

The same layout as the planar :class:`~freqmap.model.CraneModel` (:func:`freqmap.model.core.beams.crane_layout`:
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
  stiffness k_slew(psi) (:mod:`freqmap.model.spatial.slew`; Rxyz nodes are singular when the y angle reaches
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

**Re-pose.** A new operating point of the same extension whose mesh and marker places are unchanged is
written into the built system (node reference coordinates, element lengths and sections, marker offsets,
point-mass nodes, J10, the cylinders, the tip mass, k_slew; the state reset as at a build) instead of a
rebuild; the model keeps up to ``MAX_SYSTEMS`` built systems, since the lift boom's mesh follows the J10
lug station (the jib stroke). The result equals a fresh build's bit for bit
(``tests/model/spatial/test_spatial_repose.py``), so no point depends on the previous one. The builder:
:mod:`freqmap.model.spatial.builder`. Never pickle the model.
"""

from __future__ import annotations

import dataclasses
import math

import exudyn as exu
import numpy as np
from exudyn.itemInterface import NodePoint, ObjectMassPoint

from freqmap.errors import ValidationError
from freqmap.model.core.assembly import ON_AXIS_TOL_M, SpringInfo, set_spring_preload, spring_tension_n
from freqmap.model.core.beams import (
    CONTACT_ARM_M,
    RIGID_FACTOR,
    Beam,
    crane_layout,
    frame_point_xy,
)
from freqmap.model.core.interface import SystemCache
from freqmap.model.core.parameters import Fidelity, OperatingPoint, mid_stroke_point
from freqmap.model.core.quiet import quiet_exudyn
from freqmap.model.planar.build import CraneModel
from freqmap.model.planar.repose import pose_frames, write_cylinders
from freqmap.model.spatial.builder import (
    SpatialBuilder,
    beam_reference,
    marker_placement,
    mass_node_index,
    residual_flexibility_section,
)
from freqmap.model.spatial.slew import slew_stiffness_n_m_rad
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
#: Built systems a model keeps for re-posing: the lift boom's mesh changes with the J10 lug station (the jib
#: stroke), so a grid of one extension cycles through a few meshes.
MAX_SYSTEMS = 8
#: The attributes of one built system (swapped together when a kept system is re-posed).
_SYSTEM_ATTRS = ("builder", "mbs", "beams", "layout", "cache", "fd_groups", "fd_groups_hybrid", "hybrid_columns",
                 "inplane_mask", "base_spring", "point")
#: Coordinates of a rigid-body node and of a point node that move in the luffing plane (x, y, angle z).
INPLANE_RIGID = (0, 1, 5)
INPLANE_POINT = (0, 1)


def spatial_fidelity(fidelity: Fidelity | None = None) -> Fidelity:
    """The fidelity the 3D model uses: ``fidelity`` with at least ``SPATIAL_ELEMENTS_PER_BOOM`` elements per
    boom and pillar."""
    f = fidelity or Fidelity()
    return dataclasses.replace(f, elements_per_boom=max(f.elements_per_boom, SPATIAL_ELEMENTS_PER_BOOM),
                               elements_pillar=max(f.elements_pillar, SPATIAL_ELEMENTS_PER_BOOM))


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


def _pin_indices(beams: dict[str, Beam], st: dict) -> tuple:
    """The pins J1, J2, J4 as ((beam, node index), (beam, node index))."""
    def at(b: str, s: float) -> tuple[str, int]:
        return b, beams[b].node_at(s)
    return ((at("pillar", st["pillar"]["J1"][0]), at("lift_boom", 0.0)),
            (at("lift_boom", st["lift_boom"]["J2"][0]), at("jib_boom", st["jib_boom"]["J2"][0])),
            (at("jib_boom", st["jib_boom"]["J4"][0]), at("extension", st["extension"]["J4"][0])))


class SpatialCraneModel:
    """A 3D Exudyn model of a crane variant at one operating point and slew angle.

    Satisfies :class:`freqmap.model.StructuralModel`, so :func:`freqmap.model.solve_static` and
    :func:`freqmap.model.analysis.linear_system.linear_system` work on it; :func:`freqmap.model.linearize_spatial`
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
        #: column groups of the tangent's finite differences (per build; freqmap.model.spatial.modes)
        self.fd_groups: list | None = None
        #: column groups and columns of the hybrid tangent's differences (per build)
        self.fd_groups_hybrid: list | None = None
        self.hybrid_columns: np.ndarray | None = None
        #: the planar model at the same point: its rigid-body cylinder tensions start the 3D statics
        #: (the loads are in the luffing plane, so they are the 3D model's too); re-posed, cheap
        self.planar_twin: CraneModel | None = None
        self._tension_estimate: dict[str, float] = {}
        #: re-pose a point of the same extension (and mesh) instead of rebuilding; False: always rebuild
        self.repose = True
        #: the built systems kept for re-posing (most recently used first, at most MAX_SYSTEMS)
        self._systems: list[dict] = []
        self._layouts: dict[float, object] = {}
        self.set_point(point, slew_angle_deg)

    # ------------------------------------------------------------------ build
    def set_point(self, point: OperatingPoint, slew_angle_deg: float | None = None) -> None:
        """Move the model to ``point`` [m, kg] and ``slew_angle_deg`` [deg] (None: keep the angle).

        Re-poses the built system (``self.repose``) when the extension, the mesh and every marker's place in it
        are unchanged (the lift boom's J10 lug station moves with the jib stroke), else rebuilds; either
        way the result does not depend on the previous point.
        """
        psi = self.slew_angle_deg if slew_angle_deg is None else float(slew_angle_deg)
        k_slew = slew_stiffness_n_m_rad(self.crane.slew, self.crane.hydraulics, math.radians(psi))
        if self.planar_twin is None:
            self.planar_twin = CraneModel(self.crane, dataclasses.replace(self.fidelity, elements_per_boom=2,
                                                                          elements_pillar=2, dimension="planar"), point)
        else:
            self.planar_twin.set_point(point)
        self._tension_estimate = self.planar_twin.static_tension_estimate_n()
        with quiet_exudyn():
            j10, frames = pose_frames(self.geometry, point, self.crane.name)
            lay = self._layout(point.extension_m)
            self.beams_tmp, self.layout_tmp = lay.beams, lay
            self._lug_stations(lay.beams, lay.axis_points, j10, frames)
            if not (self.repose and self._repose_any(point, k_slew, j10, frames, lay)):
                self._build(point, k_slew, j10, frames, lay)
                self._systems = [self._system_state()] + self._systems[:MAX_SYSTEMS - 1]
        self.slew_angle_deg, self.k_slew_n_m_rad = psi, k_slew

    def _build(self, p: OperatingPoint, k_slew: float, j10, frames: dict, lay) -> None:
        c, f = self.crane, self.fidelity
        beams, st = lay.beams, lay.axis_points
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

    def _layout(self, extension_m: float):
        """:func:`freqmap.model.core.beams.crane_layout` at ``extension_m`` [m], computed once per extension: a copy
        whose beams take new stations and meshes (the lug stations) without touching the kept one."""
        lay = self._layouts.get(extension_m)
        if lay is None:
            lay = self._layouts[extension_m] = crane_layout(self.crane, self.fidelity, extension_m)
            if len(self._layouts) > 4 * MAX_SYSTEMS:
                self._layouts.pop(next(iter(self._layouts)))
        beams = {b: dataclasses.replace(bm, stations=list(bm.stations), optional_stations=list(bm.optional_stations),
                                        nodes=[], elements=[]) for b, bm in lay.beams.items()}
        return dataclasses.replace(lay, beams=beams)

    def _system_state(self) -> dict:
        return {a: getattr(self, a) for a in _SYSTEM_ATTRS}

    def _repose_any(self, p: OperatingPoint, k_slew: float, j10, frames: dict, lay) -> bool:
        """Re-pose the current system, else another kept one of the same extension whose mesh fits (made the
        current one); False if none fits."""
        if self.builder is None:
            return False
        current = self._system_state()
        others = [d for d in self._systems if d["builder"] is not self.builder]
        memo: dict = {}  # marker places in the new mesh, shared by the tries (the same (beam, s, t) recur)
        for d in [current] + others:
            if d["point"].extension_m != p.extension_m:
                continue
            for a, v in d.items():
                setattr(self, a, v)
            if self._repose(p, k_slew, j10, frames, lay, memo):
                self._systems = [self._system_state()] + [o for o in self._systems if o["builder"] is not self.builder]
                return True
        for a, v in current.items():
            setattr(self, a, v)
        return False

    def _repose(self, p: OperatingPoint, k_slew: float, j10, frames: dict, lay, memo: dict) -> bool:
        """Write the pose ``p`` into the built system if its mesh and every marker's and mass's place in it are
        unchanged (else False: rebuild). Values are computed by the build's own functions, so the result
        equals a fresh build's (``tests/model/spatial/test_spatial_repose.py``); the state is reset as a build's."""
        B, beams, st = self.builder, lay.beams, lay.axis_points
        if (B is None or self.point is None or p.extension_m != self.point.extension_m
                or any(len(beams[b].s_nodes) != len(self.beams[b].s_nodes) for b in beams)
                or _pin_indices(beams, st) != B.pin_indices):
            return False
        places = {m: (b, *self._lateral_lug_st(beams, frames, B.lateral_lugs[m], j10), pl)
                  if m in B.lateral_lugs else (b, s, t, pl) for m, (b, s, t, pl) in B.placements.items()}
        for b, s, t, _pl in places.values():
            if (b, s, t) not in memo:
                memo[b, s, t] = marker_placement(beams[b], s, t)
        new_places = {m: memo[b, s, t] for m, (b, s, t, _pl) in places.items()}
        if any(new_places[m][0] != places[m][3] for m in places) or \
                any(mass_node_index(beams[b], s, t) != j for b, s, t, j in B.mass_places):
            return False
        mbs = self.mbs
        for b, beam in beams.items():
            old = self.beams[b]
            beam.nodes, beam.elements = old.nodes, old.elements
            pts, th, rot = beam_reference(beam, *frames[b])
            for n, (x, y) in zip(beam.nodes, pts, strict=True):
                mbs.SetNodeParameter(n, "referenceCoordinates", [x, y, 0.0, 0.0, 0.0, th])
            stiff, inertia = B.sections[b]
            for i, (e, le_old, k_el, _rot, nds) in enumerate(B.elements[b]):
                if float(beam.s_nodes[i + 1] - beam.s_nodes[i]) != le_old:  # the element length as the build's
                    le_old, k_new, sec = B.section(beam, i, stiff, inertia)
                    mbs.SetObjectParameter(e, "length", le_old)
                    mbs.SetObjectParameter(e, "sectionData", sec)
                    k_el = np.array(k_new, float)
                B.elements[b][i] = (e, le_old, k_el, rot, nds)
        for m, (b, s, t, _pl) in places.items():
            B.placements[m] = [b, s, t, new_places[m][0]]
            if new_places[m][1] is not None:
                mbs.SetMarkerParameter(m, "localPosition", new_places[m][1])
        for n, b, s, t in B.free_nodes:
            q = frame_point_xy(beams[b].local_point(s, t), frames[b])
            mbs.SetNodeParameter(n, "referenceCoordinates", [float(q[0]), float(q[1]), 0.0])
        mbs.SetNodeParameter(B.j10_node, "referenceCoordinates", [float(j10[0]), float(j10[1]), 0.0])
        s5, t5 = st["extension"]["J5"]
        m_tip = p.tip_mass_kg if abs(t5) < ON_AXIS_TOL_M else max(p.tip_mass_kg, MIN_OFFSET_TIP_MASS_KG)
        mbs.SetObjectParameter(B.mass_points["tip"], "mass", m_tip)
        o, node, k, _k = B.coordinate_springs["slew_drive"]
        mbs.SetObjectParameter(o, "stiffness", float(k_slew))
        B.coordinate_springs["slew_drive"] = (o, node, k, float(k_slew))
        write_cylinders(mbs, self.crane, B.springs, p)
        self._reset_state()
        self.beams, self.layout, self.point = beams, lay, p
        self.cache.beam_operators = self.cache.absolute_tolerance_n = None  # element lengths may change
        self.check_reference_pose()
        return True

    def _reset_state(self) -> None:
        """Zero coordinates and velocities (initial and current) and full gravity, as at a build (the cylinders'
        preloads and stiffnesses: :func:`freqmap.model.planar.repose.write_cylinders`)."""
        mbs, B = self.mbs, self.builder
        for ld in B.gravity_loads:
            mbs.SetLoadParameter(ld, "loadVector", [0.0, -B.gravity_m_s2, 0.0])
        z = np.zeros(mbs.systemData.ODE2Size())
        for cfg in (exu.ConfigurationType.Initial, exu.ConfigurationType.Current):
            mbs.systemData.SetODE2Coordinates(z, configuration=cfg)
            mbs.systemData.SetODE2Coordinates_t(z, configuration=cfg)

    def _lateral_lug_st(self, beams: dict, frames: dict, body: str, j10) -> tuple[float, float]:
        """(s, t) [m] of a lateral hold's lug point at this pose: J10 on 'lift_boom', the pad on 'jib_boom'."""
        p_global = j10 if body == "lift_boom" else self._pad_point(beams, self.layout_tmp.axis_points, frames)
        return self._axis_coordinates_of(beams[body], frames[body], p_global)

    def _joints(self, B: SpatialBuilder, beams: dict[str, Beam], st: dict, k_slew: float) -> None:
        """Base (fixed displacements, three angle springs) and the pins J1, J2, J4 (exact revolutes about z)."""
        c = self.crane
        n0 = beams["pillar"].nodes[0]
        for k in (0, 1, 2):
            B.fix(n0, k)
        B.ground_spring("base_roll", n0, 3, c.lateral.base_roll_stiffness_n_m_rad)
        B.ground_spring("slew_drive", n0, 4, k_slew)
        B.ground_spring("base_pitch", n0, 5, c.pillar.base_rotational_stiffness_n_m_rad)
        self.base_spring = (n0, 5, c.pillar.base_rotational_stiffness_n_m_rad)
        B.pin_indices = _pin_indices(beams, st)
        for (ba, ia), (bb, ib) in B.pin_indices:
            B.tie(beams[ba].nodes[ia], beams[bb].nodes[ib], (0, 1, 2, 3, 4))

    def _four_bar_and_springs(self, B: SpatialBuilder, mk: dict, j10, m10: float, frames: dict) -> None:
        """J10 (point mass, held laterally by the lift boom), cylinders, link, coupler, rear pad (contact and
        lateral).

        The lateral holds tie a point to the lug point of a body *at the same position*, so that no rigid
        motion of the crane strains them: the link is pinned about z at J8, so J10 moves out of the plane
        with the lift boom; the extension's pad point moves with the jib's point there.
        """
        f, fb, mbs = self.fidelity, self.crane.four_bar, B.mbs
        n10 = B.j10_node = mbs.AddNode(NodePoint(referenceCoordinates=[float(j10[0]), float(j10[1]), 0.0]))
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
        lug = self._lug_at(B, "lift_boom", j10, frames)
        B.lateral_lugs[lug] = "lift_boom"
        B.cartesian("four_bar_lateral", lug, m10k, (0.0, 0.0, k_r))
        pad = self._pad_point(self.beams_tmp, self.layout_tmp.axis_points, frames)
        lug = self._lug_at(B, "jib_boom", pad, frames)
        B.lateral_lugs[lug] = "jib_boom"
        B.cartesian("rear_pad_lateral", lug, mk["extension", "RB"], (0.0, 0.0, f.contact_stiffness_n_m))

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
