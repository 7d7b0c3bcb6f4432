"""Beam layout of a crane: straight beam axes through the pins, stations, mesh and the mass split.

Pure geometry and bookkeeping (no Exudyn): :func:`crane_layout` turns a variant and an extension into the
meshed beams, the axis coordinates of every attachment point and the lumped masses that
:mod:`freqmap.model.build` then assembles.

* **Beam axes** (Kovanen 2003, section 3.1, Table 3.1). Each boom has a straight *beam axis through its
  pins*:

  - pillar: vertical axis from the base level (y = 0) up to the lift pin J1;
  - lift boom: J1 -> J2;
  - jib: along J2 -> J4, starting at the projection of the coupler pin J3 when J3 lies behind J2 (a marker
    must never extrapolate an element: docs/exudyn-notes.md, "Markers outside their element"), ending at
    the front slide bearing J4;
  - extension: along the jib-frame x axis through J4 (the sliding direction), from its inner end to the
    tip J5.

  Every attachment point gets a node at its projection on the axis (*station*: point loads inside ANCF
  elements converge slowly, docs/exudyn-notes.md, "Nodes at attachment points"); spans between stations
  are subdivided so that no element is longer than ``L_boom / elements_per_boom``. A point off the axis
  is reached through a rigid lateral offset of the cross-section (an ANCF marker at local ``[x, t]``:
  r(x) + t n(x)), i.e. the pin sits on a rigid lug of the boom.

* **Masses.** Each boom's ``mass_kg``, ``cm_m`` and ``inertia_kg_m2`` are the body totals. The beam
  carries ``section.mass_per_length_kg_m`` over its axis; the rest is lumped in two equal point masses
  placed symmetric about the point that makes the body CM exact, spaced along the axis so that Izz about
  the CM matches too where the distributed part leaves room (:func:`lump_masses`). The pillar's mass is
  spread uniformly. The four-bar pin J10 carries half the link and coupler masses, at least
  ``J10_MIN_MASS_KG`` (taken from the lift boom's lump so totals stay exact).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from freqmap.errors import ValidationError
from freqmap.model.parameters import Fidelity
from freqmap.variants import CraneVariant

__all__ = [
    "CONTACT_ARM_M",
    "J10_MIN_MASS_KG",
    "RIGID_FACTOR",
    "Beam",
    "CraneLayout",
    "beam_layout",
    "crane_layout",
    "frame_point_xy",
    "lump_masses",
]

#: Distance [m] from the extension's rear pad to the jib point its contact spring is anchored to.
CONTACT_ARM_M = 0.1
#: Smallest mass [kg] of the four-bar pin node J10 (a massless node would make M singular).
J10_MIN_MASS_KG = 1.0
#: Stiffness multiplier for a rigid pillar (EI, EA relative to the stiffest boom).
RIGID_FACTOR = 1.0e2
#: Stations closer than this [m] are merged into one node.
STATION_MERGE_M = 1e-4


def _cross2(a: np.ndarray, b: np.ndarray) -> float:
    return float(a[0] * b[1] - a[1] * b[0])


def frame_point_xy(loc: tuple[float, float], frame: tuple) -> list[float]:
    """Global [x, y] [m] of the body-frame point ``loc`` [m] for a body frame ``(origin [m], angle [rad])``.

    Plain floats: the build and the re-pose both use this, so their coordinates are bit-identical.
    """
    origin, ang = frame
    c, s = math.cos(ang), math.sin(ang)
    lx, ly = loc
    return [c * lx - s * ly + float(origin[0]), s * lx + c * ly + float(origin[1])]


@dataclass
class Beam:
    """A straight ANCF beam in a body frame: axis start ``a0`` [m], unit direction ``u``, ``length`` [m].

    Attachment points ``p`` (body frame) map to axis coordinates (s, t) [m]: s along the axis from a0, t the
    lateral offset (left of the axis positive). ``ei`` [N m^2], ``ea`` [N] and ``mu`` [kg/m] are the
    section properties, ``n_min`` the number of elements over the full length (before stations add more).
    :meth:`mesh` fills ``s_nodes`` [m] and ``local_nodes`` (body-frame node positions [m]); the Exudyn
    build fills ``nodes`` and ``elements`` (node and object numbers).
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
    local_nodes: list = field(default_factory=list)
    nodes: list = field(default_factory=list)
    elements: list = field(default_factory=list)

    def axis_coordinates(self, p) -> tuple[float, float]:
        """(s, t) [m] of the body-frame point ``p`` [m]."""
        d = np.asarray(p, float) - self.a0
        return float(d @ self.u), _cross2(self.u, d)

    def add_station(self, s: float) -> None:
        """Ask for a node at axis coordinate ``s`` [m] (an attachment point)."""
        if s < -1e-6 or s > self.length + 1e-6:
            raise ValidationError(f"{self.name}: attachment at s={s:.4g} m lies outside the beam span "
                                  f"[0, {self.length:.4g}] m")
        self.stations.append(min(max(s, 0.0), self.length))

    def mesh(self) -> None:
        """Nodes at the stations (merged within ``STATION_MERGE_M``), spans subdivided to <= length/n_min."""
        st = sorted(set([0.0, self.length] + self.stations))
        merged = [st[0]]
        for s in st[1:]:
            if s - merged[-1] > STATION_MERGE_M:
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
        a0x, a0y, ux, uy = float(self.a0[0]), float(self.a0[1]), float(self.u[0]), float(self.u[1])
        self.local_nodes = [(a0x + sk * ux, a0y + sk * uy) for sk in self.s_nodes.tolist()]

    def locate(self, s: float) -> tuple[int, float]:
        """Element index and local x [m] for axis coordinate s [m] (nearest element containing it)."""
        sn = self.s_nodes
        s = min(max(s, 0.0), self.length)
        i = int(np.searchsorted(sn, s, side="right") - 1)
        i = min(max(i, 0), len(sn) - 2)
        return i, float(s - sn[i])

    def node_at(self, s: float) -> int:
        """Index of the node at axis coordinate ``s`` [m].

        Raises
        ------
        ValidationError
            If no node lies within ``STATION_MERGE_M`` (the layout lost a station: cannot happen for a
            point passed to :meth:`add_station` before :meth:`mesh`).
        """
        j = int(np.argmin(np.abs(self.s_nodes - s)))
        if abs(self.s_nodes[j] - s) > STATION_MERGE_M:
            raise ValidationError(f"{self.name}: no node at s={s} m")  # pragma: no cover
        return j

    def global_node_list(self, origin, angle: float) -> tuple[list, tuple[float, float]]:
        """Global node positions [m] as a list of (x, y) and the unit slope (sx, sy), plain floats, for a
        body at ``origin`` [m], ``angle`` [rad] (the build and the re-pose both use this: bit-identical)."""
        ux, uy = float(self.u[0]), float(self.u[1])
        c, s = math.cos(angle), math.sin(angle)
        ox, oy = float(origin[0]), float(origin[1])
        return ([(c * lx - s * ly + ox, s * lx + c * ly + oy) for lx, ly in self.local_nodes],
                (c * ux - s * uy, s * ux + c * uy))

    def local_point(self, s: float, t: float) -> tuple[float, float]:
        """Body-frame position [m] of the point at axis coordinate s [m] with lateral offset t [m]."""
        ux, uy = float(self.u[0]), float(self.u[1])
        return float(self.a0[0]) + s * ux - t * uy, float(self.a0[1]) + s * uy + t * ux


def beam_layout(crane: CraneVariant, fidelity: Fidelity, extension_m: float) -> dict[str, Beam]:
    """The four beams (pillar, lift boom, jib, extension) of ``crane`` at extension ``extension_m`` [m].

    Not yet meshed (:func:`crane_layout` adds the stations first).

    Raises
    ------
    ValidationError
        If the lift pin is not above the base or the rear slide pad lies outside the jib.
    """
    c, f = crane, fidelity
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
    pillar = Beam("pillar", np.array([j1[0], 0.0]), np.array([0.0, 1.0]), hp, ei_p, ea_p,
                  c.pillar.mass_kg / hp, f.elements_pillar)
    # lift boom: J1 -> J2 in the lift frame
    j2 = np.array(lb.jib_pin_m)
    lift = Beam("lift_boom", np.zeros(2), j2 / np.linalg.norm(j2), float(np.linalg.norm(j2)),
                lb.section.ei_n_m2 * fac, lb.section.ea_n * fac, lb.section.mass_per_length_kg_m,
                f.elements_per_boom)
    # jib: along J2 -> J4, starting at J3's projection if J3 lies behind J2 (never extrapolate)
    j4 = np.array(jb.extension_base_m)
    uj = j4 / np.linalg.norm(j4)
    x_tip = j4[0] + ex.tip_offset_m + extension_m
    rb = np.array([x_tip - ex.rear_bearing_from_tip_m, j4[1]])  # rear pad (jib frame)
    # the jib box must reach every point attached to it: J3, J2 and the rear pad's anchor
    s0 = min(0.0, float(np.array(jb.link_pin_m) @ uj), float(rb @ uj),
             float((rb - np.array([0.0, CONTACT_ARM_M])) @ uj))
    jib = Beam("jib_boom", s0 * uj, uj, float(np.linalg.norm(j4)) - s0, jb.section.ei_n_m2 * fac,
               jb.section.ea_n * fac, jb.section.mass_per_length_kg_m, f.elements_per_boom)
    # extension: along the jib-frame x axis through J4, from its inner end to the tip
    ext = Beam("extension", np.array([x_tip - ex.length_m, j4[1]]), np.array([1.0, 0.0]), ex.length_m,
               ex.section.ei_n_m2 * fac, ex.section.ea_n * fac, ex.section.mass_per_length_kg_m,
               f.elements_per_boom)
    if ex.rear_bearing_from_tip_m <= ex.tip_offset_m + extension_m + 1e-3:
        raise ValidationError(f"{c.name}: at extension_m={extension_m:.4g} the rear slide pad "
                              f"({ex.rear_bearing_from_tip_m} m from the tip) is outside the jib (front "
                              f"bearing {ex.tip_offset_m + extension_m:.4g} m from the tip)")
    return {"pillar": pillar, "lift_boom": lift, "jib_boom": jib, "extension": ext}


def lump_masses(crane_name: str, beam: Beam, mass: float, cm: np.ndarray, izz: float) -> tuple[list, dict]:
    """Split a body's non-distributed mass into two axis-symmetric points matching mass, CM (and Izz).

    Parameters
    ----------
    crane_name : str
        For error messages.
    beam : Beam
        The body's beam (its distributed mass is ``mu * length``).
    mass, cm, izz : float, ndarray, float
        Body total mass [kg], centre of mass [m] (body frame) and Izz about the CM [kg m^2].

    Returns
    -------
    lumps : list of (s [m], t [m], m [kg])
    report : dict
        Total, distributed and lumped mass [kg], target vs model CM [m] and Izz [kg m^2].

    Raises
    ------
    ValidationError
        If the distributed mass exceeds the body's total mass.
    """
    m_b = beam.mu * beam.length
    c_b = beam.a0 + 0.5 * beam.length * beam.u
    m_l = mass - m_b
    rep = {"mass_kg": mass, "distributed_kg": m_b, "lumped_kg": m_l}
    if m_l < -1e-9:
        raise ValidationError(f"{crane_name}: {beam.name} distributed mass {m_b:.4g} kg exceeds "
                              f"its total mass {mass:.4g} kg (section.mass_per_length_kg_m too large)")
    if m_l < 1e-6:
        rep.update(izz_target_kg_m2=izz, izz_model_kg_m2=m_b * beam.length**2 / 12 + m_b * float(np.sum((c_b - cm)**2)))
        return [], rep
    c_l = (mass * cm - m_b * c_b) / m_l
    s_l, t_l = beam.axis_coordinates(c_l)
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


@dataclass
class CraneLayout:
    """Meshed beams and attachment layout of one build (one extension).

    Attributes
    ----------
    beams : dict of str to Beam
        Meshed beams by component.
    axis_points : dict
        Component -> pin name ('J1', 'J6', ..., 'RB' the rear pad) -> axis coordinates (s, t) [m].
    lumps : dict
        Component -> lumped point masses [(s [m], t [m], m [kg]), ...].
    mass_report : dict
        Per boom: see :func:`lump_masses`; the lift boom's also 'j10_node_kg'.
    j10_mass_kg : float
        Mass [kg] of the four-bar pin node J10.
    """

    beams: dict
    axis_points: dict
    lumps: dict
    mass_report: dict
    j10_mass_kg: float


def _attachment_points(crane: CraneVariant, ext: Beam, extension_m: float) -> dict:
    """Body-frame pin positions [m] per component (the rear pad 'RB' on both jib and extension)."""
    c = crane
    lb, jb, ex = c.lift_boom, c.jib_boom, c.extension
    rb_local = np.array([ex.length_m - ex.rear_bearing_from_tip_m, 0.0]) + ext.a0  # jib frame
    return {
        "pillar": {"J1": np.array(c.pillar.lift_pin_m), "J6": np.array(c.pillar.lift_cylinder_pin_m)},
        "lift_boom": {"J1": np.zeros(2), "J7": np.array(lb.lift_cylinder_pin_m),
                      "J9": np.array(lb.jib_cylinder_pin_m), "J8": np.array(lb.link_pin_m),
                      "J2": np.array(lb.jib_pin_m)},
        "jib_boom": {"J2": np.zeros(2), "J3": np.array(jb.link_pin_m), "J4": np.array(jb.extension_base_m),
                     "RB": rb_local - np.array([0.0, CONTACT_ARM_M])},
        "extension": {"RB": rb_local, "J4": np.array(jb.extension_base_m),
                      "J5": np.array([jb.extension_base_m[0] + ex.tip_offset_m + extension_m,
                                      jb.extension_base_m[1] + ex.tip_y_m])},
    }


def crane_layout(crane: CraneVariant, fidelity: Fidelity, extension_m: float) -> CraneLayout:
    """Beams meshed with nodes at every attachment point and lump, and the mass split, at ``extension_m`` [m].

    Raises
    ------
    ValidationError
        See :func:`beam_layout` and :func:`lump_masses`.
    """
    c = crane
    beams = beam_layout(c, fidelity, extension_m)
    lb, jb, ex = c.lift_boom, c.jib_boom, c.extension
    fb = c.four_bar
    m10 = max(0.5 * (fb.link_mass_kg + fb.coupler_mass_kg), J10_MIN_MASS_KG)
    # J10's share is taken from the lift boom (four-bar lumped there, Table 3.4 note)
    extra10 = m10 - 0.5 * (fb.link_mass_kg + fb.coupler_mass_kg)
    pts = _attachment_points(c, beams["extension"], extension_m)
    props = {"lift_boom": (lb.mass_kg - extra10, np.array(lb.cm_m), lb.inertia_kg_m2),
             "jib_boom": (jb.mass_kg, np.array(jb.cm_m), jb.inertia_kg_m2),
             "extension": (ex.mass_kg, np.array(pts["extension"]["J5"]) - np.array([ex.cm_from_tip_m, 0.0]),
                           ex.inertia_kg_m2)}
    st = {b: {k: beams[b].axis_coordinates(v) for k, v in pp.items()} for b, pp in pts.items()}
    lumps, mass_rep = {}, {}
    for b, (m, cm, izz) in props.items():
        lumps[b], mass_rep[b] = lump_masses(c.name, beams[b], m, cm, izz)
    mass_rep["lift_boom"]["j10_node_kg"] = m10
    for b in beams:
        for s, _t in st.get(b, {}).values():
            beams[b].add_station(s)
        for s, _t, _m in lumps.get(b, []):
            beams[b].add_station(s)
        beams[b].mesh()
    return CraneLayout(beams, st, lumps, mass_rep, m10)
