"""Beam layout of a crane: straight beam axes through the pins, stations, mesh and the mass split.

Pure geometry and bookkeeping (no Exudyn): :func:`crane_layout` turns a variant and an extension into the
meshed beams, the axis coordinates of every attachment point and the lumped masses that
:mod:`freqmap.model.planar.build` then assembles.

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

* **Masses.** Each boom's ``mass_kg``, ``cm_m`` and ``inertia_kg_m2`` are the body totals. The four-bar's
  link and coupler are massless springs, so each member's mass goes half to either of its pins: half the
  link to J8 on the lift boom, half the coupler to J3 on the jib (both rigidly attached, added to the body
  by the parallel-axis theorem, :func:`composite_body`) and the other halves to the pin node J10 (at least
  ``J10_MIN_MASS_KG``, any extra taken from the lift boom so totals stay exact). The beam carries
  ``section.mass_per_length_kg_m`` over its axis; the rest is lumped in two equal point masses placed
  symmetric about the point that makes the body CM exact, spaced along the axis so that Izz about the CM
  matches too (:func:`lump_masses`). Where the uniform beam alone already has more Izz than the body, the
  mass per length is lowered until the split is exact (:func:`distributed_mass_kg`; recorded in
  ``CraneLayout.mass_notes``). The pillar's mass is spread uniformly. Model total = file total.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from freqmap.errors import ValidationError
from freqmap.model.core.parameters import Fidelity
from freqmap.variants import CraneVariant

__all__ = [
    "CONTACT_ARM_M",
    "J10_MIN_MASS_KG",
    "MIN_GAP_FRACTION",
    "OFFSET_TIP_NODE_MASS_KG",
    "ON_AXIS_TOL_M",
    "RIGID_FACTOR",
    "Beam",
    "CraneLayout",
    "beam_layout",
    "composite_body",
    "crane_layout",
    "distributed_mass_kg",
    "frame_point_xy",
    "lump_masses",
]

#: Lateral offsets [m] below this count as on the beam axis.
ON_AXIS_TOL_M = 1e-9
#: Mass [kg] of the extension carried by the tip node when the tip J5 lies off the extension's axis (a mass
#: node of its own, which must not be massless at zero payload); taken from the extension's lumps.
OFFSET_TIP_NODE_MASS_KG = 1e-2
#: Distance [m] from the extension's rear pad to the jib point its contact spring is anchored to.
CONTACT_ARM_M = 0.1
#: Smallest mass [kg] of the four-bar pin node J10 (a massless node would make M singular).
J10_MIN_MASS_KG = 1.0
#: Stiffness multiplier for a rigid pillar (EI, EA relative to the stiffest boom).
RIGID_FACTOR = 1.0e2
#: Stations closer than this [m] are merged into one node.
STATION_MERGE_M = 1e-4
#: An optional station (a marker) closer than this fraction of the element length L / n_min to another station
#: gets no node of its own (no sliver elements).
MIN_GAP_FRACTION = 0.02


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
    optional_stations: list = field(default_factory=list)
    s_nodes: np.ndarray | None = None
    local_nodes: list = field(default_factory=list)
    nodes: list = field(default_factory=list)
    elements: list = field(default_factory=list)

    def axis_coordinates(self, p) -> tuple[float, float]:
        """(s, t) [m] of the body-frame point ``p`` [m]."""
        d = np.asarray(p, float) - self.a0
        return float(d @ self.u), _cross2(self.u, d)

    def add_station(self, s: float, required: bool = True) -> None:
        """Ask for a node at axis coordinate ``s`` [m] (an attachment point).

        ``required``: the point needs a node (a pin joint, a mass on the axis); otherwise (a marker, which
        works anywhere in an element) the node is dropped when it would lie closer than
        ``MIN_GAP_FRACTION`` x L / n_min to another station.
        """
        if s < -1e-6 or s > self.length + 1e-6:
            raise ValidationError(f"{self.name}: attachment at s={s:.4g} m lies outside the beam span "
                                  f"[0, {self.length:.4g}] m")
        (self.stations if required else self.optional_stations).append(min(max(s, 0.0), self.length))

    def mesh(self) -> None:
        """Nodes at the stations (merged within ``STATION_MERGE_M``), spans subdivided to <= length/n_min.

        An optional station closer than ``MIN_GAP_FRACTION`` x length/n_min to another gets no node of its
        own: a sliver element (0.8 mm next to a 1.5 m one on the TJ71F100 jib) makes K so ill-conditioned
        that the static residual and the lowest mode are lost (f1 jumped from 1.37 to 3.02 Hz between 850
        and 900 kg).
        """
        st = sorted(set([0.0, self.length] + self.stations))
        merged = [st[0]]
        for s in st[1:]:
            if s - merged[-1] > STATION_MERGE_M:
                merged.append(s)
            else:
                merged[-1] = s if s == self.length else merged[-1]
        merged[-1] = self.length
        h = self.length / self.n_min
        gap = MIN_GAP_FRACTION * h
        for s in sorted(set(self.optional_stations)):
            if min(abs(s - m) for m in merged) > gap:
                merged.append(s)
        merged.sort()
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


def composite_body(mass: float, cm: np.ndarray, izz: float,
                   points: list[tuple[float, np.ndarray]]) -> tuple[float, np.ndarray, float]:
    """Mass [kg], CM [m] and Izz about the CM [kg m^2] of a body with point masses rigidly attached.

    ``points`` are (mass [kg], position [m]) in the body frame; Izz moves to the common CM by the parallel-axis
    theorem (a point mass has no inertia of its own).
    """
    cm = np.asarray(cm, float)
    m_c = mass + sum(m for m, _p in points)
    if not points:
        return mass, cm, izz
    c_c = (mass * cm + sum(m * np.asarray(p, float) for m, p in points)) / m_c
    i_c = izz + mass * float(np.sum((cm - c_c)**2)) + sum(m * float(np.sum((np.asarray(p, float) - c_c)**2))
                                                          for m, p in points)
    return m_c, c_c, i_c


def _lump_point(beam: Beam, mass: float, cm: np.ndarray, m_b: float) -> tuple[float, float, float, float]:
    """Where the lumped rest of a body with distributed mass ``m_b`` [kg] must sit for an exact CM.

    Returns (lumped mass [kg], s [m], t [m], Izz [kg m^2] about the body CM of beam + one lump there).
    """
    c_b = beam.a0 + 0.5 * beam.length * beam.u
    m_l = mass - m_b
    c_l = (mass * cm - m_b * c_b) / m_l
    s_l, t_l = beam.axis_coordinates(c_l)
    i_min = m_b * beam.length**2 / 12 + m_b * float(np.sum((c_b - cm)**2)) + m_l * float(np.sum((c_l - cm)**2))
    return m_l, s_l, t_l, i_min


def _exact_split_possible(beam: Beam, mass: float, cm: np.ndarray, izz: float, m_b: float) -> bool:
    """True if a distributed mass ``m_b`` [kg] leaves a lump split with the body's exact CM and Izz: the lump
    point on the span, its Izz not above the body's, and room on the span to spread two halves for the rest."""
    if mass - m_b <= 1e-9 * mass:
        return False
    m_l, s_l, _t, i_min = _lump_point(beam, mass, cm, m_b)
    if s_l < 0.0 or s_l > beam.length:
        return False
    room = min(s_l, beam.length - s_l)
    return i_min <= izz * (1 + 1e-12) and i_min + m_l * room * room >= izz * (1 - 1e-12)


def distributed_mass_kg(beam: Beam, mass: float, cm: np.ndarray, izz: float) -> float:
    """The beam's distributed mass [kg]: ``mu * length`` of the file, or less where that leaves no exact split.

    A uniform beam has Izz = m L^2 / 12 about its middle; where that alone (plus the lump that puts the CM
    right) already exceeds the body's Izz, the lumps would need a negative inertia. The compromise kept here
    is the body's rigid-body figures (mass, CM, Izz: from the thesis's tables or the public model, and what
    f1, a rigid-body motion on the oil columns, depends on), at the cost of the assumed mass-per-length: the
    largest distributed mass that still allows an exact split. ``nan`` if no distributed mass does (the file's
    mass per length is then kept and the deviation reported by :func:`lump_masses`).
    """
    m_file = beam.mu * beam.length
    if _exact_split_possible(beam, mass, cm, izz, m_file):
        return m_file
    # closed form first: one lump (no spread) with Izz exact,
    # (L^2/12) m^2 - (k M + Izz) m + Izz M = 0, k = L^2/12 + |c_b - cm|^2, smaller root in [0, M]
    c_b = beam.a0 + 0.5 * beam.length * beam.u
    q = beam.length**2 / 12
    k = q + float(np.sum((c_b - cm)**2))
    b = k * mass + izz
    m_i = 2 * izz * mass / (b + math.sqrt(max(b * b - 4 * q * izz * mass, 0.0)))  # stable form of the root
    if m_i < m_file and _exact_split_possible(beam, mass, cm, izz, m_i):
        return m_i
    hi = m_file  # a scan down for the first feasible value, then bisection between it and the one above
    for g in np.linspace(m_file, 0.0, 401)[1:].tolist():
        if _exact_split_possible(beam, mass, cm, izz, g):
            lo = g
            break
        hi = g
    else:
        return math.nan
    for _ in range(200):  # largest feasible value (a boundary of the feasible set)
        mid = 0.5 * (lo + hi)
        if mid in (lo, hi):
            break
        lo, hi = (mid, hi) if _exact_split_possible(beam, mass, cm, izz, mid) else (lo, mid)
    return lo


def lump_masses(crane_name: str, beam: Beam, mass: float, cm: np.ndarray, izz: float) -> tuple[list, dict]:
    """Split a body into the beam's distributed mass and two axis-symmetric point masses matching mass, CM and Izz.

    The beam's ``mu`` is lowered where the file's mass per length leaves no exact split
    (:func:`distributed_mass_kg`); where no split is exact at all the file's ``mu`` is kept, the lump is held on
    the span and the CM and Izz deviations are reported (``exact`` False).

    Parameters
    ----------
    crane_name : str
        For error messages.
    beam : Beam
        The body's beam (its distributed mass is ``mu * length``; ``mu`` may be lowered here).
    mass, cm, izz : float, ndarray, float
        Body total mass [kg], centre of mass [m] (body frame) and Izz about the CM [kg m^2].

    Returns
    -------
    lumps : list of (s [m], t [m], m [kg])
    report : dict
        Total, distributed and lumped mass [kg], file vs model mass per length [kg/m], target vs model CM [m]
        and Izz [kg m^2] (the model's from the lumps as placed), ``exact`` and a ``note`` where not the file's.

    Raises
    ------
    ValidationError
        If the distributed mass exceeds the body's total mass.
    """
    cm = np.asarray(cm, float)
    mu_file = beam.mu
    m_file = mu_file * beam.length
    if m_file - mass > 1e-9 * max(mass, 1.0):
        raise ValidationError(f"{crane_name}: {beam.name} distributed mass {m_file:.4g} kg exceeds "
                              f"its total mass {mass:.4g} kg (section.mass_per_length_kg_m too large)")
    m_b = distributed_mass_kg(beam, mass, cm, izz) if mass - m_file > 1e-6 else m_file
    note = ""
    if math.isnan(m_b):
        m_b = m_file
        note = (f"no split of {mass:.6g} kg over the {beam.length:.4g} m beam gives the file's CM and Izz "
                f"{izz:.6g} kg m^2: file's mass per length kept, lump held on the span")
    elif m_b < m_file:
        note = (f"mass per length lowered from the file's {mu_file:.6g} to {m_b / beam.length:.6g} kg/m: a "
                f"uniform {m_file:.6g} kg over {beam.length:.4g} m alone gives more than the file's Izz "
                f"{izz:.6g} kg m^2 about the CM (the rest is lumped; mass, CM and Izz exact)")
    beam.mu = m_b / beam.length
    c_b = beam.a0 + 0.5 * beam.length * beam.u
    m_l = mass - m_b
    i_dist = m_b * beam.length**2 / 12 + m_b * float(np.sum((c_b - cm)**2))
    rep = {"mass_kg": mass, "distributed_kg": m_b, "lumped_kg": m_l, "mu_file_kg_m": mu_file,
           "mu_model_kg_m": beam.mu, "izz_target_kg_m2": izz, "cm_target_m": list(map(float, cm))}
    if m_l < 1e-6:
        rep.update(izz_model_kg_m2=i_dist, cm_model_m=list(map(float, c_b)))
        lumps = []
    else:
        _m, s_l, t_l, _i = _lump_point(beam, mass, cm, m_b)
        s_l = min(max(s_l, 0.0), beam.length)  # only where no split is exact (reported)
        p_l = beam.a0 + s_l * beam.u + t_l * np.array([-beam.u[1], beam.u[0]])
        deficit = izz - i_dist - m_l * float(np.sum((p_l - cm)**2))
        a = math.sqrt(deficit / m_l) if deficit > 0 else 0.0
        a = min(a, s_l, beam.length - s_l)  # both halves stay inside the span
        lumps = [(s_l - a, t_l, 0.5 * m_l), (s_l + a, t_l, 0.5 * m_l)] if a > STATION_MERGE_M else [(s_l, t_l, m_l)]
        pts = [(m, beam.a0 + s * beam.u + t * np.array([-beam.u[1], beam.u[0]])) for s, t, m in lumps]
        cm_model = (m_b * c_b + sum(m * p for m, p in pts)) / mass
        i_model = (m_b * beam.length**2 / 12 + m_b * float(np.sum((c_b - cm_model)**2))
                   + sum(m * float(np.sum((p - cm_model)**2)) for m, p in pts))
        rep.update(izz_model_kg_m2=i_model, cm_model_m=list(map(float, cm_model)))
    dev = rep["izz_model_kg_m2"] - izz
    rep["izz_deviation_kg_m2"] = dev
    rep["exact"] = abs(dev) <= 1e-6 * izz and bool(np.allclose(rep["cm_model_m"], cm, rtol=0, atol=1e-9))
    if not rep["exact"] and not note:
        note = (f"Izz {rep['izz_model_kg_m2']:.6g} vs the file's {izz:.6g} kg m^2 (lump pair too close to merge "
                f"or the span too short)")
    rep["note"] = f"{beam.name}: {note}" if note else ""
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
        Per boom: see :func:`lump_masses` (the body with the four-bar halves at its pins, ``attached``); the
        lift boom's also 'j10_node_kg'.
    j10_mass_kg : float
        Mass [kg] of the four-bar pin node J10.
    tip_node_kg : float
        Mass [kg] of the extension on the tip node (``OFFSET_TIP_NODE_MASS_KG`` when J5 is off the axis).
    mass_notes : list of str
        Where the model departs from the file's figures (a lowered mass per length, an inexact split).
    """

    beams: dict
    axis_points: dict
    lumps: dict
    mass_report: dict
    j10_mass_kg: float
    tip_node_kg: float = 0.0
    mass_notes: list = field(default_factory=list)


#: Pins that are revolute joints between coincident nodes (each needs a node on both beams).
_NODE_PINS = {"pillar": ("J1",), "lift_boom": ("J1", "J2"), "jib_boom": ("J2", "J4"), "extension": ("J4",)}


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
    # link J8-J10 and coupler J10-J3 are massless springs: each member's mass goes half to either pin
    # (exact mass and CM of a uniform bar; its own Izz m l^2/4 instead of m l^2/12, < 0.5 kg m^2 here)
    half_link, half_coupler = 0.5 * fb.link_mass_kg, 0.5 * fb.coupler_mass_kg
    m10 = max(half_link + half_coupler, J10_MIN_MASS_KG)
    # a J10 share above the four-bar halves is taken from the lift boom at its CM (totals stay exact)
    extra10 = m10 - (half_link + half_coupler)
    pts = _attachment_points(c, beams["extension"], extension_m)
    j5 = pts["extension"]["J5"]
    tip_node = OFFSET_TIP_NODE_MASS_KG if abs(beams["extension"].axis_coordinates(j5)[1]) >= ON_AXIS_TOL_M else 0.0
    attached = {"lift_boom": [("J8 (half the link)", half_link, pts["lift_boom"]["J8"])] if half_link > 0 else [],
                "jib_boom": [("J3 (half the coupler)", half_coupler, pts["jib_boom"]["J3"])] if half_coupler > 0
                else [],
                "extension": [("J5 (on the tip node)", -tip_node, j5)] if tip_node > 0 else []}
    bodies = {"lift_boom": (lb.mass_kg - extra10, np.array(lb.cm_m), lb.inertia_kg_m2),
              "jib_boom": (jb.mass_kg, np.array(jb.cm_m), jb.inertia_kg_m2),
              "extension": (ex.mass_kg, np.array(pts["extension"]["J5"]) - np.array([ex.cm_from_tip_m, 0.0]),
                            ex.inertia_kg_m2)}
    props = {b: composite_body(*bodies[b], [(m, p) for _n, m, p in attached[b]]) for b in bodies}
    st = {b: {k: beams[b].axis_coordinates(v) for k, v in pp.items()} for b, pp in pts.items()}
    lumps, mass_rep = {}, {}
    for b, (m, cm, izz) in props.items():
        lumps[b], mass_rep[b] = lump_masses(c.name, beams[b], m, cm, izz)
        mass_rep[b]["attached"] = [{"at": n, "mass_kg": m_p, "position_m": list(map(float, p))}
                                   for n, m_p, p in attached[b]]
    mass_rep["lift_boom"]["j10_node_kg"] = m10
    notes = [r["note"] for r in mass_rep.values() if r["note"]]
    for b in beams:
        for k, (s, t) in st.get(b, {}).items():  # pins joined node to node, and the tip on the axis, need a node
            beams[b].add_station(s, required=k in _NODE_PINS.get(b, ()) or (k == "J5" and abs(t) < ON_AXIS_TOL_M))
        for s, _t, _m in lumps.get(b, []):  # a lump without a node of its own hangs on a marker
            beams[b].add_station(s, required=False)
        beams[b].mesh()
    return CraneLayout(beams, st, lumps, mass_rep, m10, tip_node, notes)
