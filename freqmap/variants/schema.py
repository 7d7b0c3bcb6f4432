"""Crane variants as data: the schema (one frozen dataclass per section, field metadata with units and ranges).

A crane variant is one TOML file in ``data/cranes/<name>.toml`` (or any path a user gives). Every
number in it is a *figure with a source*::

    jib_pin_m = { value = [3.55, 0.20], source = "thesis Table 3.2 (1-2)" }

and, where the printed figure had to be corrected for a consistent geometry, also the printed value and
why it was changed::

    lift_cylinder_pin_m = { value = [0.192, 0.4533], printed = [0.192, 0.6],
                            source = "thesis Table 3.2 (0-6)", note = "corrected: ..." }

A scalar figure that is a calibration candidate may state its *plausible* range ``[lo, hi]`` (same unit);
the reason for the range goes into ``note`` (required then), and the value must lie inside it.
:mod:`freqmap.calibration` takes its bounds from there::

    beta_eff_pa = { value = 8.0e8, plausible = [5.0e8, 1.5e9], source = "assumption: ...",
                    note = "plausible: oil 1.4-1.8 GPa softened by hoses ..." }

A calibrated variant (written by ``freqmap calibrate``) also has an optional top-level ``[calibration]``
table: ``reference``, ``date`` (ISO 8601), ``method`` (strings) and ``parameters`` (one table per fitted
dotted path with at least ``prior`` and ``fitted``; ``fitted`` must equal the figure's value), plus free-form
metrics. It is kept as a plain dict in :attr:`CraneVariant.calibration` (checked by
:func:`freqmap.variants.loading.validate_calibration`).

A bare number is rejected: a figure without a source is not a figure. Units are part of every key
(``_m``, ``_kg``, ``_pa``, ``_m3`` ...). Points are planar ``[x, y]`` in the body's own frame:

* global frame (pillar): origin at the pillar base (point 0 of the thesis's Figure 3.9), x horizontal
  towards the boom tip, y up;
* lift-boom frame: origin at the lift pin J1, rotated by the lift angle theta_1 (Appendix B);
* jib-boom frame: origin at the jib pin J2, rotated by theta_1 + theta_2 (theta_2 < 0 folds the jib
  down; Appendix B uses -theta_2 with theta_2 > 0 for the same);
* the extension slides along the jib-frame x axis.

This module declares the data; :mod:`freqmap.variants.loading` validates a document against it (naming the
offending field, its value and the allowed range), :mod:`freqmap.variants.registry` finds and loads variants by
name or path, :mod:`freqmap.variants.writing` changes figures and writes variant files.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any

from freqmap.errors import ValidationError

__all__ = [
    "SCHEMA_VERSION",
    "SUPPORTED_MAJOR",
    "SECTIONS",
    "OPTIONAL_SECTIONS",
    "TRAPPED_CHOICES",
    "q",
    "Figure",
    "BeamSection",
    "Pillar",
    "LiftBoom",
    "FourBar",
    "JibBoom",
    "Extension",
    "Cylinder",
    "Hydraulics",
    "Valves",
    "Slew",
    "Lateral",
    "Tip",
    "Damping",
    "Workspace",
    "CraneVariant",
    "figure_value",
    "figure_table",
]

SCHEMA_VERSION = "1.0"
SUPPORTED_MAJOR = 1


# --------------------------------------------------------------------------------------------------
# Field metadata
# --------------------------------------------------------------------------------------------------
def q(unit: str, lo: float | None = None, hi: float | None = None, *, shape: str = "scalar",
      lo_open: bool = False, optional: bool = False, doc: str = "") -> Any:
    """Declare a sourced physical quantity field.

    Parameters
    ----------
    unit : str
        SI unit shown by ``freqmap show`` (the key also carries it).
    lo, hi : float, optional
        Inclusive plausibility range (``lo_open`` makes the lower bound exclusive).
    shape : {"scalar", "point", "range", "bool", "str", "int"}
        ``point`` is ``[x, y]``; ``range`` is ``[min, max]`` with min <= max.
    optional : bool
        Field may be absent (then ``None``).
    doc : str
        What the figure is (shown in error messages for a missing field).

    Returns
    -------
    dataclasses.Field
        A field defaulting to ``None`` whose metadata the loader validates against.
    """
    return field(default=None, metadata={"unit": unit, "lo": lo, "hi": hi, "shape": shape,
                                         "lo_open": lo_open, "optional": optional, "doc": doc})


@dataclass(frozen=True)
class Figure:
    """Provenance of one figure: where it comes from and, if corrected, what was printed and why."""

    source: str
    printed: Any = None
    note: str = ""
    #: Plausible range ``(lo, hi)`` in the figure's unit (calibration bounds), or None.
    plausible: tuple | None = None


# --------------------------------------------------------------------------------------------------
# Sections
# --------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class BeamSection:
    """Elastic and mass properties of a boom modelled as a beam (uniform over the boom)."""

    ei_n_m2: float = q("N m^2", 1e3, 1e10, lo_open=True, doc="bending stiffness EI in the luffing plane")
    ea_n: float = q("N", 1e5, 1e11, lo_open=True, doc="axial stiffness EA")
    mass_per_length_kg_m: float = q("kg/m", 0.0, 1e3, doc="distributed structural mass (the rest is lumped)")


@dataclass(frozen=True)
class Pillar:
    """Pillar (column) fixed to the base; points in the global frame."""

    lift_pin_m: tuple = q("m", shape="point", doc="J1, lift-boom pivot")
    lift_cylinder_pin_m: tuple = q("m", shape="point", doc="J6, lift-cylinder base pin")
    mass_kg: float = q("kg", 0.0, 1e4)
    flexible: bool = q("-", shape="bool", doc="model the pillar as a beam (else rigid)")
    section: BeamSection | None = None
    base_rotational_stiffness_n_m_rad: float = q("N m/rad", 1e4, 1e12, lo_open=True,
                                                 doc="compliance of the pillar base / carrier (luffing plane)")


@dataclass(frozen=True)
class LiftBoom:
    """Lift (main) boom; points in the lift-boom frame (origin J1)."""

    jib_pin_m: tuple = q("m", shape="point", doc="J2, jib pivot")
    lift_cylinder_pin_m: tuple = q("m", shape="point", doc="J7, lift-cylinder rod pin")
    jib_cylinder_pin_m: tuple = q("m", shape="point", doc="J9, jib-cylinder base pin")
    link_pin_m: tuple = q("m", shape="point", doc="J8, four-bar link pivot")
    mass_kg: float = q("kg", 1.0, 1e4)
    cm_m: tuple = q("m", shape="point", doc="centre of mass")
    inertia_kg_m2: float = q("kg m^2", 0.0, 1e5, lo_open=True, doc="Izz about the centre of mass")
    section: BeamSection | None = None


@dataclass(frozen=True)
class FourBar:
    """Four-bar linkage between lift boom and jib (Appendix C): J8-J10 link, J10-J3 coupler.

    The jib cylinder acts between J9 (lift boom) and J10 (the link/coupler pin).
    """

    link_length_m: float = q("m", 0.01, 5.0, lo_open=True, doc="J8-J10")
    coupler_length_m: float = q("m", 0.01, 5.0, lo_open=True, doc="J10-J3")
    link_branch: int = q("-", shape="int", doc="+1/-1: side of line J9-J8 on which J10 lies (assembly mode)")
    coupler_branch: int = q("-", shape="int", doc="+1/-1: side of line J10-J2 on which J3 lies")
    link_mass_kg: float = q("kg", 0.0, 1e3, doc="mass of the J8-J10 link (0 if lumped into the lift boom)")
    coupler_mass_kg: float = q("kg", 0.0, 1e3, doc="mass of the J10-J3 coupler (0 if lumped)")


@dataclass(frozen=True)
class JibBoom:
    """Jib (outer) boom; points in the jib frame (origin J2)."""

    link_pin_m: tuple = q("m", shape="point", doc="J3, coupler pin on the jib")
    extension_base_m: tuple = q("m", shape="point", doc="J4, front slide bearing / extension reference")
    mass_kg: float = q("kg", 1.0, 1e4)
    cm_m: tuple = q("m", shape="point")
    inertia_kg_m2: float = q("kg m^2", 0.0, 1e5, lo_open=True)
    section: BeamSection | None = None


@dataclass(frozen=True)
class Extension:
    """Telescopic extension sliding along the jib-frame x axis."""

    tip_offset_m: float = q("m", 0.0, 5.0, doc="J4 -> J5 (tip) along the jib axis at zero extension")
    tip_y_m: float = q("m", -1.0, 1.0, doc="tip height above the jib x axis (jib frame)")
    length_m: float = q("m", 0.1, 10.0, lo_open=True, doc="length of the extension beam")
    rear_bearing_from_tip_m: float = q("m", 0.1, 10.0, lo_open=True,
                                       doc="rear slide bearing (inner end pad) measured from the tip, along x")
    extension_range_m: tuple = q("m", 0.0, 10.0, shape="range", doc="usable extension s_E")
    mass_kg: float = q("kg", 0.0, 1e4)
    cm_from_tip_m: float = q("m", 0.0, 10.0, doc="centre of mass measured back from the tip")
    inertia_kg_m2: float = q("kg m^2", 0.0, 1e5, lo_open=True)
    section: BeamSection | None = None


@dataclass(frozen=True)
class Cylinder:
    """A hydraulic cylinder: geometry, stroke and the trapped oil volumes."""

    bore_diameter_m: float = q("m", 0.02, 0.5, lo_open=True)
    rod_diameter_m: float = q("m", 0.01, 0.4, lo_open=True)
    min_length_m: float = q("m", 0.1, 5.0, lo_open=True, doc="pin-to-pin length at zero stroke")
    stroke_max_m: float = q("m", 0.05, 5.0, lo_open=True, doc="full mechanical stroke")
    stroke_range_m: tuple = q("m", 0.0, 5.0, shape="range", doc="operating range used for maps")
    dead_volume_piston_m3: float = q("m^3", 0.0, 0.1, doc="piston side: cylinder dead + hose + valve volume")
    dead_volume_rod_m3: float = q("m^3", 0.0, 0.1, doc="rod side: cylinder dead + hose + valve volume")
    mass_kg: float = q("kg", 0.0, 1e3, optional=True, doc="cylinder mass (informative; lumped in booms)")
    # End stops and cushions (the time simulation, :mod:`freqmap.model.dynamic.hydraulics`); optional: a
    # variant without them gets the defaults stated there.
    end_stop_stiffness_n_m: float = q("N/m", 1e6, 1e11, lo_open=True, optional=True,
                                      doc="axial contact stiffness at either stroke end (piston on the head)")
    end_stop_damping_n_s_m: float = q("N s/m", 0.0, 1e8, optional=True,
                                      doc="viscous damping of that contact (acts while in contact)")
    cushion_length_m: float = q("m", 0.0, 0.2, optional=True,
                                doc="end-of-stroke cushion length at each end (0: no cushion)")
    cushion_damping_n_s_m: float = q("N s/m", 0.0, 1e8, optional=True,
                                     doc="viscous damping of the cushion, towards the end only, inside its length")

    @property
    def piston_area_m2(self) -> float:
        """Piston-side area A1 [m^2]."""
        return math.pi / 4.0 * self.bore_diameter_m**2

    @property
    def rod_side_area_m2(self) -> float:
        """Annulus (rod-side) area A2 [m^2]."""
        return math.pi / 4.0 * (self.bore_diameter_m**2 - self.rod_diameter_m**2)


@dataclass(frozen=True)
class Hydraulics:
    """Oil properties and the closed-valve representation at a linearisation point."""

    beta_eff_pa: float = q("Pa", 1e8, 2.5e9, doc="effective bulk modulus (oil, hoses, walls)")
    trapped_chambers: str = q("-", shape="str", doc="'both', 'piston' or 'rod': chambers closed by the valve")
    supply_pressure_pa: float = q("Pa", 1e6, 5e7)
    # Limits of the chamber pressures in the time simulation (gauge, as every pressure here); optional.
    vapour_pressure_pa: float = q("Pa", -1.0e5, 0.0, optional=True,
                                  doc="gauge pressure below which a chamber cavitates (vapour / gas release)")
    relief_pressure_pa: float = q("Pa", 1e6, 6e7, optional=True, doc="port (shock) relief valve setting")
    relief_override_pa: float = q("Pa", 1e4, 1e7, lo_open=True, optional=True,
                                  doc="pressure rise above the setting at the valve's nominal flow")


@dataclass(frozen=True)
class Valves:
    """Proportional directional valves of the lift and jib cylinders and the tank line (the time simulation).

    Orifice flow (thesis eq. 3.2) scaled from the catalogue point: Q = Q_N u sqrt(dp / dp_N) per metering
    edge, u the relative spool opening in [-1, 1]; the spool follows the command with first-order dynamics
    of the stated bandwidth. The supply pressure is ``hydraulics.supply_pressure_pa``.
    """

    tank_pressure_pa: float = q("Pa", 0.0, 1e6, doc="return-line (tank) pressure")
    command_range_v: tuple = q("V", -24.0, 24.0, shape="range", doc="valve command that gives full opening")
    nominal_pressure_drop_pa: float = q("Pa", 1e5, 1e7, doc="pressure drop per metering edge at the nominal flow")
    lift_nominal_flow_m3_s: float = q("m^3/s", 1e-5, 1e-2, lo_open=True,
                                      doc="lift valve flow at full opening and the nominal pressure drop")
    jib_nominal_flow_m3_s: float = q("m^3/s", 1e-5, 1e-2, lo_open=True,
                                     doc="jib valve flow at full opening and the nominal pressure drop")
    spool_bandwidth_hz: float = q("Hz", 0.5, 500.0, lo_open=True,
                                  doc="-3 dB frequency of the spool position (first-order lag)")


@dataclass(frozen=True)
class Slew:
    """Slew drive of the 3D model (optional; the thesis's ADAMS model has "slew: rigid, two cylinders,
    coupler", Table 3.1, and gives no dimensions).

    The closed-valve drive is a torsional oil spring about the pillar axis: the cylinders act on a lever
    (or a rack on a pinion) of radius r, so a slew rotation dpsi strokes each cylinder by r dpsi and
    k_slew = beta_eff r^2 sum_c (A1^2/V1c + A2^2/V2c) over the trapped chambers
    (:func:`freqmap.model.spatial.slew.slew_stiffness_n_m_rad`). Slew angle 0 is the middle of the stroke; with two
    cylinders they work against each other (one extends by r psi while the other retracts).
    """

    drive_type: str = q("-", shape="str", doc="'lever' (cylinders on a lever/coupler) or 'rack-and-pinion'")
    cylinder_count: float = q("-", 1.0, 2.0, doc="number of slew cylinders (1 or 2)")
    bore_diameter_m: float = q("m", 0.02, 0.5, lo_open=True)
    rod_diameter_m: float = q("m", 0.0, 0.4, doc="0 for a plunger or rack cylinder without rod")
    stroke_max_m: float = q("m", 0.02, 2.0, lo_open=True, doc="full stroke of each cylinder")
    lever_radius_m: float = q("m", 0.01, 1.0, lo_open=True, doc="lever arm or pinion pitch radius")
    dead_volume_piston_m3: float = q("m^3", 0.0, 0.05)
    dead_volume_rod_m3: float = q("m^3", 0.0, 0.05)
    trapped_chambers: str = q("-", shape="str", doc="'both', 'piston' or 'rod': chambers closed by the valve")
    slew_angle_range_deg: tuple = q("deg", -360.0, 360.0, shape="range", doc="usable slew angle psi")


@dataclass(frozen=True)
class Lateral:
    """Out-of-plane figures of the 3D model (optional): base roll stiffness and, per boom, lateral bending
    stiffness EI_lat (bending out of the luffing plane), torsional stiffness GJ and the mass moments the
    planar model does not need: about the boom's long axis (torsion) and about the axis normal to the boom in
    the luffing plane (lateral), both through the body's CM. For the pillar the torsion moment is the one
    about the vertical (slew) axis.
    """

    base_roll_stiffness_n_m_rad: float = q("N m/rad", 1e4, 1e12, lo_open=True,
                                           doc="base rotation about the horizontal axis in the luffing plane")
    pillar_lateral_ei_n_m2: float = q("N m^2", 1e3, 1e11, lo_open=True)
    pillar_torsion_gj_n_m2: float = q("N m^2", 1e3, 1e11, lo_open=True)
    pillar_torsion_inertia_kg_m2: float = q("kg m^2", 0.0, 1e4)
    lift_boom_lateral_ei_n_m2: float = q("N m^2", 1e3, 1e10, lo_open=True)
    lift_boom_torsion_gj_n_m2: float = q("N m^2", 1e3, 1e10, lo_open=True)
    lift_boom_torsion_inertia_kg_m2: float = q("kg m^2", 0.0, 1e4)
    lift_boom_lateral_inertia_kg_m2: float = q("kg m^2", 0.0, 1e5)
    jib_boom_lateral_ei_n_m2: float = q("N m^2", 1e3, 1e10, lo_open=True)
    jib_boom_torsion_gj_n_m2: float = q("N m^2", 1e3, 1e10, lo_open=True)
    jib_boom_torsion_inertia_kg_m2: float = q("kg m^2", 0.0, 1e4)
    jib_boom_lateral_inertia_kg_m2: float = q("kg m^2", 0.0, 1e5)
    extension_lateral_ei_n_m2: float = q("N m^2", 1e3, 1e10, lo_open=True)
    extension_torsion_gj_n_m2: float = q("N m^2", 1e3, 1e10, lo_open=True)
    extension_torsion_inertia_kg_m2: float = q("kg m^2", 0.0, 1e4)
    extension_lateral_inertia_kg_m2: float = q("kg m^2", 0.0, 1e5)


@dataclass(frozen=True)
class Tip:
    """Gripper, rotator and payload at the extension tip J5."""

    gripper_rotator_mass_kg: float = q("kg", 0.0, 2e3)
    tip_mass_range_kg: tuple = q("kg", 0.0, 1e4, shape="range",
                                 doc="total tip mass (gripper + rotator + payload) the maps cover")


@dataclass(frozen=True)
class Damping:
    """Damping used for the complex (damped) eigen analysis."""

    stiffness_proportional_s: float = q("s", 0.0, 1.0, doc="Rayleigh beta: D = beta K (structure)")
    cylinder_damping_n_s_m: float = q("N s/m", 0.0, 1e7, doc="viscous damping of each cylinder")


@dataclass(frozen=True)
class Workspace:
    """Limits of the workspace check."""

    extension_jib_angle_range_deg: tuple = q("deg", -360.0, 360.0, shape="range",
                                             doc="jib angles for which extension is allowed (section 3.2.2)")


@dataclass(frozen=True)
class CraneVariant:
    """One crane variant, validated. Build with :func:`freqmap.variants.load_crane`."""

    name: str
    title: str
    description: str
    pillar: Pillar
    lift_boom: LiftBoom
    four_bar: FourBar
    jib_boom: JibBoom
    extension: Extension
    lift_cylinder: Cylinder
    jib_cylinder: Cylinder
    hydraulics: Hydraulics
    tip: Tip
    damping: Damping
    workspace: Workspace
    #: Valve and tank figures for the time simulation (optional section: None if the file has none).
    valves: Valves | None = None
    #: Slew drive and out-of-plane figures of the 3D model (optional sections: None if absent).
    slew: Slew | None = None
    lateral: Lateral | None = None
    figures: dict = field(default_factory=dict, repr=False, compare=False)
    path: str = ""
    #: The ``[calibration]`` table of a calibrated variant (plain dict; empty if not calibrated).
    calibration: dict = field(default_factory=dict, repr=False, compare=False)

    def iter_figures(self) -> Iterator[tuple[str, Any, str, Figure]]:
        """Yield ``(path, value, unit, Figure)`` for every figure, in file order."""
        yield from _iter_leaves(self, "", self.figures)

    def figure(self, path: str) -> Figure:
        """Provenance of the figure at dotted ``path`` (e.g. ``'lift_boom.jib_pin_m'``)."""
        return self.figures[path]


SECTIONS: dict[str, type] = {
    "pillar": Pillar,
    "lift_boom": LiftBoom,
    "four_bar": FourBar,
    "jib_boom": JibBoom,
    "extension": Extension,
    "lift_cylinder": Cylinder,
    "jib_cylinder": Cylinder,
    "hydraulics": Hydraulics,
    "tip": Tip,
    "damping": Damping,
    "workspace": Workspace,
    "valves": Valves,
    "slew": Slew,
    "lateral": Lateral,
}
#: Sections a variant file may leave out (then the attribute is None).
OPTIONAL_SECTIONS = frozenset({"valves", "slew", "lateral"})
TRAPPED_CHOICES = ("both", "piston", "rod")


# --------------------------------------------------------------------------------------------------
# Introspection (for `freqmap show`, calibration and overrides)
# --------------------------------------------------------------------------------------------------
def figure_value(crane: CraneVariant, path: str) -> Any:
    """Value of the figure at dotted ``path`` (e.g. ``'hydraulics.beta_eff_pa'``).

    Raises
    ------
    ValidationError
        If the path does not name a field.
    """
    obj: Any = crane
    for part in path.split("."):
        if not dataclasses.is_dataclass(obj) or part not in {f.name for f in dataclasses.fields(obj)}:
            raise ValidationError(f"field '{path}' does not exist")
        obj = getattr(obj, part)
    if dataclasses.is_dataclass(obj):
        raise ValidationError(f"field '{path}' is a section, not a figure")
    return obj


def _iter_leaves(obj: Any, prefix: str, figures: dict) -> Iterator[tuple[str, Any, str, Figure]]:
    for f in dataclasses.fields(obj):
        if f.name in ("figures", "path", "name", "title", "description", "calibration"):
            continue
        val = getattr(obj, f.name)
        path = f"{prefix}{f.name}"
        if dataclasses.is_dataclass(val):
            yield from _iter_leaves(val, path + ".", figures)
        elif path in figures:
            yield path, val, f.metadata.get("unit", ""), figures[path]


def figure_table(crane: CraneVariant) -> list[dict]:
    """Rows ``{field, value, unit, source, printed, note, plausible}`` for every figure of ``crane``."""
    return [{"field": path, "value": list(val) if isinstance(val, tuple) else val, "unit": unit,
             "source": fig.source, "printed": fig.printed, "note": fig.note,
             "plausible": None if fig.plausible is None else list(fig.plausible)}
            for path, val, unit, fig in crane.iter_figures()]
