"""Crane variants as data: schema, validation, registry and loading.

A crane variant is one TOML file in ``data/cranes/<name>.toml`` (or any path a user gives). Every
number in it is a *figure with a source*::

    jib_pin_m = { value = [3.55, 0.20], source = "thesis Table 3.2 (1-2)" }

and, where the printed figure had to be corrected for a consistent geometry, also the printed value and
why it was changed::

    lift_cylinder_pin_m = { value = [0.192, 0.4533], printed = [0.192, 0.6],
                            source = "thesis Table 3.2 (0-6)", note = "corrected: ..." }

A scalar figure that is a calibration candidate may state its *plausible* range ``[lo, hi]`` (same unit);
the reason for the range goes into ``note`` (required then), and the value must lie inside it.
:mod:`freqmap.calibration.calibrate` takes its bounds from there::

    beta_eff_pa = { value = 8.0e8, plausible = [5.0e8, 1.5e9], source = "assumption: ...",
                    note = "plausible: oil 1.4-1.8 GPa softened by hoses ..." }

A calibrated variant (written by ``freqmap calibrate``) also has an optional top-level ``[calibration]``
table: ``reference``, ``date`` (ISO 8601), ``method`` (strings) and ``parameters`` (one table per fitted
dotted path with at least ``prior`` and ``fitted``; ``fitted`` must equal the figure's value), plus free-form
metrics. It is kept as a plain dict in :attr:`CraneVariant.calibration` (see :func:`validate_calibration`).

A bare number is rejected: a figure without a source is not a figure. Units are part of every key
(``_m``, ``_kg``, ``_pa``, ``_m3`` ...). Points are planar ``[x, y]`` in the body's own frame:

* global frame (pillar): origin at the pillar base (point 0 of the thesis's Figure 3.9), x horizontal
  towards the boom tip, y up;
* lift-boom frame: origin at the lift pin J1, rotated by the lift angle theta_1 (Appendix B);
* jib-boom frame: origin at the jib pin J2, rotated by theta_1 + theta_2 (theta_2 < 0 folds the jib
  down; Appendix B uses -theta_2 with theta_2 > 0 for the same);
* the extension slides along the jib-frame x axis.

The loader validates everything on load and names the offending field, its value and the allowed range.
``load_crane(name_or_path)`` accepts a registered name or a path to a TOML file.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from freqmap.errors import UnknownNameError, ValidationError
from freqmap.paths import CRANES_DIR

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
    """One crane variant, validated. Build with :func:`load_crane`."""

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
}
TRAPPED_CHOICES = ("both", "piston", "rod")


# --------------------------------------------------------------------------------------------------
# Validation
# --------------------------------------------------------------------------------------------------
def _where(origin: str, path: str) -> str:
    return f"{origin}: field '{path}'"


def _parse_value(raw: Any, meta: dict, origin: str, path: str) -> Any:
    shape = meta["shape"]
    lo, hi = meta["lo"], meta["hi"]
    where = _where(origin, path)
    if shape == "bool":
        if not isinstance(raw, bool):
            raise ValidationError(f"{where} = {raw!r}: expected true or false")
        return raw
    if shape == "str":
        if not isinstance(raw, str):
            raise ValidationError(f"{where} = {raw!r}: expected a string")
        return raw
    if shape == "int":
        if not isinstance(raw, int) or isinstance(raw, bool) or raw not in (-1, 1):
            raise ValidationError(f"{where} = {raw!r}: expected +1 or -1")
        return raw

    def number(x: Any, label: str) -> float:
        if isinstance(x, bool) or not isinstance(x, (int, float)):
            raise ValidationError(f"{where}{label} = {x!r}: expected a number")
        x = float(x)
        if not math.isfinite(x):
            raise ValidationError(f"{where}{label} = {x!r}: expected a finite number")
        return x

    def check_range(x: float, label: str) -> None:
        unit = meta["unit"]
        if lo is not None and (x < lo or (meta["lo_open"] and x == lo)):
            brk = "(" if meta["lo_open"] else "["
            raise ValidationError(f"{where}{label} = {x:.6g} {unit} is outside the allowed range "
                                  f"{brk}{lo:g}, {hi:g}] {unit}")
        if hi is not None and x > hi:
            brk = "(" if meta["lo_open"] else "["
            raise ValidationError(f"{where}{label} = {x:.6g} {unit} is outside the allowed range "
                                  f"{brk}{lo:g}, {hi:g}] {unit}")

    if shape == "scalar":
        x = number(raw, "")
        check_range(x, "")
        return x
    if shape in ("point", "range"):
        if not isinstance(raw, list) or len(raw) != 2:
            raise ValidationError(f"{where} = {raw!r}: expected a list of two numbers "
                                  f"({'[x, y]' if shape == 'point' else '[min, max]'})")
        vals = tuple(number(x, f"[{i}]") for i, x in enumerate(raw))
        if shape == "point":
            for i, x in enumerate(vals):
                if abs(x) > 50.0:
                    raise ValidationError(f"{where}[{i}] = {x!r} m is outside the allowed range [-50, 50] m")
        else:
            for i, x in enumerate(vals):
                check_range(x, f"[{i}]")
            if vals[0] > vals[1]:
                raise ValidationError(f"{where} = {list(vals)!r}: min must not exceed max")
        return vals
    raise AssertionError(shape)  # pragma: no cover


def _build(cls: type, table: Any, origin: str, prefix: str, figures: dict) -> Any:
    if not isinstance(table, dict):
        raise ValidationError(f"{_where(origin, prefix)}: expected a table, got {table!r}")
    kwargs: dict[str, Any] = {}
    known = {f.name for f in dataclasses.fields(cls)}
    for key in table:
        if key not in known:
            raise ValidationError(f"{_where(origin, prefix + '.' + key)}: unknown field; "
                                  f"valid fields are {sorted(known)}")
    for f in dataclasses.fields(cls):
        path = f"{prefix}.{f.name}"
        if f.name == "section":
            sub = table.get("section")
            kwargs["section"] = None if sub is None else _build(BeamSection, sub, origin, path, figures)
            continue
        meta = f.metadata
        if f.name not in table:
            if meta.get("optional"):
                kwargs[f.name] = None
                continue
            raise ValidationError(f"{_where(origin, path)}: missing (unit {meta['unit']}; {meta['doc'] or 'required'})")
        entry = table[f.name]
        if not isinstance(entry, dict) or "value" not in entry or "source" not in entry:
            raise ValidationError(f"{_where(origin, path)} = {entry!r}: every figure must be a table "
                                  "{{ value = ..., source = \"...\" }} (optional: printed, note)")
        extra = set(entry) - {"value", "source", "printed", "note", "plausible"}
        if extra:
            raise ValidationError(f"{_where(origin, path)}: unknown keys {sorted(extra)}; "
                                  "allowed: value, source, printed, note, plausible")
        src = entry["source"]
        if not isinstance(src, str) or not src.strip():
            raise ValidationError(f"{_where(origin, path)}.source = {src!r}: expected a non-empty string "
                                  "('thesis Table 3.2', 'public PATU 655 model' or 'assumption: <reason>')")
        if "printed" in entry and not entry.get("note"):
            raise ValidationError(f"{_where(origin, path)}: a corrected figure (with 'printed') needs a 'note' "
                                  "saying why it was changed")
        kwargs[f.name] = _parse_value(entry["value"], meta, origin, path)
        plausible = None
        if "plausible" in entry:
            plausible = _parse_plausible(entry, kwargs[f.name], meta, origin, path)
        figures[path] = Figure(source=src, printed=entry.get("printed"), note=entry.get("note", ""),
                               plausible=plausible)
    return cls(**kwargs)


def _parse_plausible(entry: dict, value: Any, meta: dict, origin: str, path: str) -> tuple[float, float]:
    """Validate ``plausible = [lo, hi]`` of a scalar figure: inside the field's range, containing the value."""
    where = _where(origin, path + ".plausible")
    unit = meta["unit"]
    if meta["shape"] != "scalar":
        raise ValidationError(f"{where}: a plausible range is only allowed on scalar figures "
                              f"(this one is a {meta['shape']})")
    if not entry.get("note"):
        raise ValidationError(f"{_where(origin, path)}: a figure with 'plausible' needs a 'note' giving the "
                              "reason for the range")
    raw = entry["plausible"]
    if not isinstance(raw, list) or len(raw) != 2:
        raise ValidationError(f"{where} = {raw!r}: expected a list of two numbers [lo, hi] in {unit}")
    lo, hi = (_parse_value(x, meta, origin, f"{path}.plausible[{i}]") for i, x in enumerate(raw))
    if not lo < hi:
        raise ValidationError(f"{where} = {list(raw)!r} {unit}: lo must be below hi")
    if not lo <= value <= hi:
        raise ValidationError(f"{_where(origin, path)} = {value:.6g} {unit} lies outside its stated plausible "
                              f"range [{lo:g}, {hi:g}] {unit}")
    return lo, hi


CALIBRATION_REQUIRED = ("reference", "date", "method", "parameters")


def validate_calibration(table: Any, crane: CraneVariant, origin: str) -> dict:
    """Check the ``[calibration]`` table of a calibrated variant against the figures it describes.

    Required: ``reference``, ``date`` (ISO 8601 date), ``method`` (strings) and ``parameters``: one table
    per fitted dotted figure path with numbers ``prior`` and ``fitted``; ``fitted`` must equal the figure's
    value (relative 1e-9) and lie inside the figure's plausible range when one is stated. Other keys
    (metrics, flagged points, comparisons) are free-form.

    Returns
    -------
    dict
        The table, unchanged.

    Raises
    ------
    ValidationError
        Naming the key and what is expected.
    """
    import datetime

    if not isinstance(table, dict):
        raise ValidationError(f"{_where(origin, 'calibration')}: expected a table")
    for key in CALIBRATION_REQUIRED:
        if key not in table:
            raise ValidationError(f"{_where(origin, 'calibration.' + key)}: missing; a [calibration] table needs "
                                  f"{list(CALIBRATION_REQUIRED)}")
    for key in ("reference", "date", "method"):
        if not isinstance(table[key], str) or not table[key].strip():
            raise ValidationError(f"{_where(origin, 'calibration.' + key)} = {table[key]!r}: expected a non-empty "
                                  "string")
    try:
        datetime.date.fromisoformat(table["date"][:10])
    except ValueError:
        raise ValidationError(f"{_where(origin, 'calibration.date')} = {table['date']!r}: expected an ISO 8601 "
                              "date (YYYY-MM-DD...)") from None
    params = table["parameters"]
    if not isinstance(params, dict) or not params:
        raise ValidationError(f"{_where(origin, 'calibration.parameters')}: expected a non-empty table of "
                              "fitted figures")
    for path, rec in params.items():
        w = _where(origin, f"calibration.parameters.{path}")
        if path not in crane.figures:
            raise ValidationError(f"{w}: no such figure in this variant")
        if not isinstance(rec, dict) or not all(isinstance(rec.get(k), (int, float)) and not isinstance(rec.get(k), bool)
                                                for k in ("prior", "fitted")):
            raise ValidationError(f"{w} = {rec!r}: expected a table with numbers 'prior' and 'fitted'")
        value = figure_value(crane, path)
        if not math.isclose(float(rec["fitted"]), float(value), rel_tol=1e-9, abs_tol=0.0):
            raise ValidationError(f"{w}.fitted = {rec['fitted']!r} differs from the figure's value {value!r}")
    return table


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


def _cross_checks(c: CraneVariant, origin: str) -> None:
    """Checks that involve several fields."""
    for cname in ("lift_cylinder", "jib_cylinder"):
        cyl: Cylinder = getattr(c, cname)
        if cyl.rod_diameter_m >= cyl.bore_diameter_m:
            raise ValidationError(f"{_where(origin, cname + '.rod_diameter_m')} = {cyl.rod_diameter_m!r} m "
                                  f"must be smaller than bore_diameter_m = {cyl.bore_diameter_m!r} m")
        lo, hi = cyl.stroke_range_m
        if hi > cyl.stroke_max_m:
            raise ValidationError(f"{_where(origin, cname + '.stroke_range_m')} = {[lo, hi]!r} m must lie "
                                  f"within [0, stroke_max_m = {cyl.stroke_max_m!r}] m")
    if c.hydraulics.trapped_chambers not in TRAPPED_CHOICES:
        raise ValidationError(f"{_where(origin, 'hydraulics.trapped_chambers')} = "
                              f"{c.hydraulics.trapped_chambers!r}: allowed values are {list(TRAPPED_CHOICES)}")
    if c.pillar.flexible and c.pillar.section is None:
        raise ValidationError(f"{_where(origin, 'pillar.section')}: missing, but pillar.flexible is true")
    for name in ("lift_boom", "jib_boom", "extension"):
        if getattr(c, name).section is None:
            raise ValidationError(f"{_where(origin, name + '.section')}: missing (EI, EA, mass per length)")
    ext = c.extension
    if ext.rear_bearing_from_tip_m > ext.length_m:
        raise ValidationError(f"{_where(origin, 'extension.rear_bearing_from_tip_m')} = "
                              f"{ext.rear_bearing_from_tip_m!r} m must not exceed extension.length_m = "
                              f"{ext.length_m!r} m")


def parse_crane(doc: dict, origin: str = "<crane>") -> CraneVariant:
    """Validate a parsed TOML document and build a :class:`CraneVariant`.

    Raises
    ------
    ValidationError
        Naming the field, its value and what is allowed.
    """
    ver = doc.get("schema_version")
    if not isinstance(ver, str):
        raise ValidationError(f"{_where(origin, 'schema_version')}: missing; expected \"{SCHEMA_VERSION}\"")
    try:
        major = int(ver.split(".")[0])
    except ValueError:
        raise ValidationError(f"{_where(origin, 'schema_version')} = {ver!r}: expected \"MAJOR.MINOR\"") from None
    if major != SUPPORTED_MAJOR:
        raise ValidationError(f"{_where(origin, 'schema_version')} = {ver!r}: this freqmap reads major "
                              f"version {SUPPORTED_MAJOR} only")
    meta = doc.get("meta")
    if not isinstance(meta, dict):
        raise ValidationError(f"{_where(origin, 'meta')}: missing table with name, title, description")
    for key in ("name", "title", "description"):
        if not isinstance(meta.get(key), str) or not meta[key].strip():
            raise ValidationError(f"{_where(origin, 'meta.' + key)}: missing or not a non-empty string")
    allowed_top = {"schema_version", "meta", "calibration", *SECTIONS}
    for key in doc:
        if key not in allowed_top:
            raise ValidationError(f"{_where(origin, key)}: unknown section; valid sections are "
                                  f"{sorted(allowed_top)}")
    figures: dict[str, Figure] = {}
    parts: dict[str, Any] = {}
    for sname, cls in SECTIONS.items():
        if sname not in doc:
            raise ValidationError(f"{_where(origin, sname)}: missing section")
        parts[sname] = _build(cls, doc[sname], origin, sname, figures)
    crane = CraneVariant(name=meta["name"], title=meta["title"], description=meta["description"],
                         figures=figures, path=origin, **parts)
    _cross_checks(crane, origin)
    if "calibration" in doc:
        crane = dataclasses.replace(crane, calibration=validate_calibration(doc["calibration"], crane, origin))
    return crane


# --------------------------------------------------------------------------------------------------
# Registry and loading
# --------------------------------------------------------------------------------------------------
def available_cranes() -> list[str]:
    """Names of the shipped crane variants (``data/cranes/*.toml``)."""
    return sorted(p.stem for p in CRANES_DIR.glob("*.toml"))


def crane_path(name_or_path: str | Path) -> Path:
    """Resolve a registered name or a file path to the variant file.

    Raises
    ------
    UnknownNameError
        If it is neither a registered name nor an existing file; the message lists the valid names.
    """
    p = Path(name_or_path)
    if p.suffix == ".toml" or p.exists() or len(p.parts) > 1:
        if not p.is_file():
            raise UnknownNameError(f"crane file '{p}' does not exist")
        return p
    cand = CRANES_DIR / f"{name_or_path}.toml"
    if cand.is_file():
        return cand
    raise UnknownNameError(f"unknown crane '{name_or_path}'; valid names are {available_cranes()} "
                           "(or give the path to a TOML file)")


def load_crane(name_or_path: str | Path) -> CraneVariant:
    """Load and validate a crane variant by registered name or TOML path.

    Parameters
    ----------
    name_or_path : str or Path
        ``'tj71f72'`` or ``'path/to/my_crane.toml'``.

    Returns
    -------
    CraneVariant
    """
    path = crane_path(name_or_path)
    try:
        with open(path, "rb") as fh:
            doc = tomllib.load(fh)
    except tomllib.TOMLDecodeError as exc:
        raise ValidationError(f"{path}: not valid TOML: {exc}") from None
    return parse_crane(doc, origin=str(path))


# --------------------------------------------------------------------------------------------------
# Introspection (for `freqmap show`)
# --------------------------------------------------------------------------------------------------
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


def replace_figure(crane: CraneVariant, path: str, value: Any) -> CraneVariant:
    """Return a copy of ``crane`` with the figure at dotted ``path`` replaced (validated).

    Used by calibration and sensitivity studies. The provenance becomes ``'override'``; a stated plausible
    range is kept (not enforced here: calibration bounds its parameters by it).
    """
    parts = path.split(".")
    objs = [crane]
    for p in parts[:-1]:
        objs.append(getattr(objs[-1], p))
    leaf_owner = objs[-1]
    fmeta = {f.name: f.metadata for f in dataclasses.fields(leaf_owner)}
    if parts[-1] not in fmeta:
        raise ValidationError(f"field '{path}' does not exist")
    parsed = _parse_value(list(value) if isinstance(value, tuple) else value, fmeta[parts[-1]], "<override>", path)
    new = dataclasses.replace(leaf_owner, **{parts[-1]: parsed})
    for obj, name in zip(reversed(objs[:-1]), reversed(parts[:-1]), strict=True):
        new = dataclasses.replace(obj, **{name: new})
    figs = dict(crane.figures)
    old = figs.get(path, Figure(""))
    figs[path] = Figure(source=f"override (was {old.source})", plausible=old.plausible)
    return dataclasses.replace(new, figures=figs)
