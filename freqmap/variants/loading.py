"""Parse and validate a crane-variant document (TOML) into a :class:`~freqmap.variants.schema.CraneVariant`.

Every check names the file, the dotted field, the offending value and what is allowed (see
:func:`freqmap.errors.where`), so a user can fix a variant file from the message alone.
"""

from __future__ import annotations

import dataclasses
import datetime
import math
import re
import tomllib
from pathlib import Path
from typing import Any

from freqmap._checks import check_file_size, check_finite_tree
from freqmap.errors import ValidationError, where
from freqmap.quantities import likely_mistake
from freqmap.variants.schema import (
    OPTIONAL_SECTIONS,
    SCHEMA_VERSION,
    SECTIONS,
    SUPPORTED_MAJOR,
    TRAPPED_CHOICES,
    BeamSection,
    CraneVariant,
    Cylinder,
    Figure,
    figure_value,
)

__all__ = ["CALIBRATION_REQUIRED", "VARIANT_NAME_PATTERN", "check_variant_name", "parse_crane", "parse_field_value",
           "read_document", "validate_calibration"]

#: SI units of variant figures whose likely unit mistakes :func:`freqmap.quantities.likely_mistake` names.
_UNIT_KINDS = {"Pa": "pressure", "m": "length", "kg": "mass"}

#: Allowed variant names (``meta.name``): a subset of the coefficient file's ``freqmap._checks.CRANE_NAME_PATTERN``.
VARIANT_NAME_PATTERN = r"[a-z0-9][a-z0-9_.\-]{0,63}"
_VARIANT_NAME = re.compile(VARIANT_NAME_PATTERN)
#: Keys a ``[calibration]`` table must have.
CALIBRATION_REQUIRED = ("reference", "date", "method", "parameters")


def parse_field_value(raw: Any, meta: dict, origin: str, path: str) -> Any:
    """Validate one figure value against its field metadata (see :func:`freqmap.variants.schema.q`).

    Parameters
    ----------
    raw : Any
        The ``value`` of the figure as parsed from TOML (a number, ``[x, y]``, ``[min, max]``, bool, str or int).
    meta : dict
        The field's metadata: ``unit``, ``lo``, ``hi``, ``shape``, ``lo_open``.
    origin, path : str
        File (or argument) and dotted field, for the message.

    Returns
    -------
    Any
        ``float`` in the field's unit for scalars, a tuple of two floats for points and ranges, else ``raw``.

    Raises
    ------
    ValidationError
        Wrong type, non-finite, or outside the field's range (the message gives the range and unit).
    """
    shape = meta["shape"]
    lo, hi = meta["lo"], meta["hi"]
    loc = where(origin, path)
    if shape == "bool":
        if not isinstance(raw, bool):
            raise ValidationError(f"{loc} = {raw!r}: expected true or false")
        return raw
    if shape == "str":
        if not isinstance(raw, str):
            raise ValidationError(f"{loc} = {raw!r}: expected a string")
        return raw
    if shape == "int":
        if not isinstance(raw, int) or isinstance(raw, bool) or raw not in (-1, 1):
            raise ValidationError(f"{loc} = {raw!r}: expected +1 or -1")
        return raw

    def number(x: Any, label: str) -> float:
        if isinstance(x, bool) or not isinstance(x, (int, float)):
            raise ValidationError(f"{loc}{label} = {x!r}: expected a number")
        x = float(x)
        if not math.isfinite(x):
            raise ValidationError(f"{loc}{label} = {x!r}: expected a finite number")
        return x

    def check_range(x: float, label: str) -> None:
        unit = meta["unit"]
        if (lo is not None and (x < lo or (meta["lo_open"] and x == lo))) or (hi is not None and x > hi):
            brk = "(" if meta["lo_open"] else "["
            kind = _UNIT_KINDS.get(unit)
            mistake = likely_mistake(kind, x, lo, hi) if kind and lo is not None and hi is not None else ""
            raise ValidationError(f"{loc}{label} = {x:.6g} {unit} is outside the allowed range "
                                  f"{brk}{lo:g}, {hi:g}] {unit}" + (f"; {mistake}: give {unit}" if mistake else ""))

    if shape == "scalar":
        x = number(raw, "")
        check_range(x, "")
        return x
    if shape in ("point", "range"):
        if not isinstance(raw, list) or len(raw) != 2:
            raise ValidationError(f"{loc} = {raw!r}: expected a list of two numbers "
                                  f"({'[x, y]' if shape == 'point' else '[min, max]'})")
        vals = tuple(number(x, f"[{i}]") for i, x in enumerate(raw))
        if shape == "point":
            for i, x in enumerate(vals):
                if abs(x) > 50.0:
                    raise ValidationError(f"{loc}[{i}] = {x!r} m is outside the allowed range [-50, 50] m")
        else:
            for i, x in enumerate(vals):
                check_range(x, f"[{i}]")
            if vals[0] > vals[1]:
                raise ValidationError(f"{loc} = {list(vals)!r}: min must not exceed max")
        return vals
    raise ValidationError(f"{loc}: the schema declares an unknown shape {shape!r}")  # pragma: no cover


def _build(cls: type, table: Any, origin: str, prefix: str, figures: dict) -> Any:
    if not isinstance(table, dict):
        raise ValidationError(f"{where(origin, prefix)}: expected a table, got {table!r}")
    kwargs: dict[str, Any] = {}
    known = {f.name for f in dataclasses.fields(cls)}
    for key in table:
        if key not in known:
            raise ValidationError(f"{where(origin, prefix + '.' + key)}: unknown field; "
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
            raise ValidationError(f"{where(origin, path)}: missing (unit {meta['unit']}; {meta['doc'] or 'required'})")
        entry = table[f.name]
        if not isinstance(entry, dict) or "value" not in entry or "source" not in entry:
            raise ValidationError(f"{where(origin, path)} = {entry!r}: every figure must be a table "
                                  "{{ value = ..., source = \"...\" }} (optional: printed, note)")
        extra = set(entry) - {"value", "source", "printed", "note", "plausible"}
        if extra:
            raise ValidationError(f"{where(origin, path)}: unknown keys {sorted(extra)}; "
                                  "allowed: value, source, printed, note, plausible")
        src = entry["source"]
        if not isinstance(src, str) or not src.strip():
            raise ValidationError(f"{where(origin, path)}.source = {src!r}: expected a non-empty string "
                                  "('thesis Table 3.2', 'public PATU 655 model' or 'assumption: <reason>')")
        if "printed" in entry and not entry.get("note"):
            raise ValidationError(f"{where(origin, path)}: a corrected figure (with 'printed') needs a 'note' "
                                  "saying why it was changed")
        kwargs[f.name] = parse_field_value(entry["value"], meta, origin, path)
        plausible = None
        if "plausible" in entry:
            plausible = _parse_plausible(entry, kwargs[f.name], meta, origin, path)
        figures[path] = Figure(source=src, printed=entry.get("printed"), note=entry.get("note", ""),
                               plausible=plausible)
    return cls(**kwargs)


def _parse_plausible(entry: dict, value: Any, meta: dict, origin: str, path: str) -> tuple[float, float]:
    """Validate ``plausible = [lo, hi]`` of a scalar figure: inside the field's range, containing the value."""
    loc = where(origin, path + ".plausible")
    unit = meta["unit"]
    if meta["shape"] != "scalar":
        raise ValidationError(f"{loc}: a plausible range is only allowed on scalar figures "
                              f"(this one is a {meta['shape']})")
    if not entry.get("note"):
        raise ValidationError(f"{where(origin, path)}: a figure with 'plausible' needs a 'note' giving the "
                              "reason for the range")
    raw = entry["plausible"]
    if not isinstance(raw, list) or len(raw) != 2:
        raise ValidationError(f"{loc} = {raw!r}: expected a list of two numbers [lo, hi] in {unit}")
    lo, hi = (parse_field_value(x, meta, origin, f"{path}.plausible[{i}]") for i, x in enumerate(raw))
    if not lo < hi:
        raise ValidationError(f"{loc} = {list(raw)!r} {unit}: lo must be below hi")
    if not lo <= value <= hi:
        raise ValidationError(f"{where(origin, path)} = {value:.6g} {unit} lies outside its stated plausible "
                              f"range [{lo:g}, {hi:g}] {unit}")
    return lo, hi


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
    if not isinstance(table, dict):
        raise ValidationError(f"{where(origin, 'calibration')}: expected a table")
    for key in CALIBRATION_REQUIRED:
        if key not in table:
            raise ValidationError(f"{where(origin, 'calibration.' + key)}: missing; a [calibration] table needs "
                                  f"{list(CALIBRATION_REQUIRED)}")
    for key in ("reference", "date", "method"):
        if not isinstance(table[key], str) or not table[key].strip():
            raise ValidationError(f"{where(origin, 'calibration.' + key)} = {table[key]!r}: expected a non-empty "
                                  "string")
    try:
        datetime.date.fromisoformat(table["date"][:10])
    except ValueError:
        raise ValidationError(f"{where(origin, 'calibration.date')} = {table['date']!r}: expected an ISO 8601 "
                              "date (YYYY-MM-DD...)") from None
    params = table["parameters"]
    if not isinstance(params, dict) or not params:
        raise ValidationError(f"{where(origin, 'calibration.parameters')}: expected a non-empty table of "
                              "fitted figures")
    for path, rec in params.items():
        w = where(origin, f"calibration.parameters.{path}")
        if path not in crane.figures:
            raise ValidationError(f"{w}: no such figure in this variant")
        if not isinstance(rec, dict) or not all(isinstance(rec.get(k), (int, float)) and not isinstance(rec.get(k), bool)
                                                for k in ("prior", "fitted")):
            raise ValidationError(f"{w} = {rec!r}: expected a table with numbers 'prior' and 'fitted'")
        value = figure_value(crane, path)
        if not math.isclose(float(rec["fitted"]), float(value), rel_tol=1e-9, abs_tol=0.0):
            raise ValidationError(f"{w}.fitted = {rec['fitted']!r} differs from the figure's value {value!r}")
    return table


def _cross_checks(c: CraneVariant, origin: str) -> None:
    """Checks that involve several fields."""
    for cname in ("lift_cylinder", "jib_cylinder"):
        cyl: Cylinder = getattr(c, cname)
        if cyl.rod_diameter_m >= cyl.bore_diameter_m:
            raise ValidationError(f"{where(origin, cname + '.rod_diameter_m')} = {cyl.rod_diameter_m!r} m "
                                  f"must be smaller than bore_diameter_m = {cyl.bore_diameter_m!r} m")
        lo, hi = cyl.stroke_range_m
        if hi > cyl.stroke_max_m:
            raise ValidationError(f"{where(origin, cname + '.stroke_range_m')} = {[lo, hi]!r} m must lie "
                                  f"within [0, stroke_max_m = {cyl.stroke_max_m!r}] m")
    if c.hydraulics.trapped_chambers not in TRAPPED_CHOICES:
        raise ValidationError(f"{where(origin, 'hydraulics.trapped_chambers')} = "
                              f"{c.hydraulics.trapped_chambers!r}: allowed values are {list(TRAPPED_CHOICES)}")
    if c.pillar.flexible and c.pillar.section is None:
        raise ValidationError(f"{where(origin, 'pillar.section')}: missing, but pillar.flexible is true")
    for name in ("lift_boom", "jib_boom", "extension"):
        if getattr(c, name).section is None:
            raise ValidationError(f"{where(origin, name + '.section')}: missing (EI, EA, mass per length)")
    ext = c.extension
    if ext.rear_bearing_from_tip_m > ext.length_m:
        raise ValidationError(f"{where(origin, 'extension.rear_bearing_from_tip_m')} = "
                              f"{ext.rear_bearing_from_tip_m!r} m must not exceed extension.length_m = "
                              f"{ext.length_m!r} m")


def check_variant_name(name: str, field: str = "meta.name") -> str:
    """A variant name of :data:`VARIANT_NAME_PATTERN`, else ValidationError naming ``field``.

    The name becomes a folder (``out/<name>``), a file name, a C identifier prefix and comment text: so
    lower-case letters, digits and ``_ . -``, starting with a letter or digit (no ``..``, no ``/``, no
    ``*/``), at most 64 characters (the shipped names have 7 to 18).
    """
    if not isinstance(name, str) or not _VARIANT_NAME.fullmatch(name):
        raise ValidationError(f"{field} = {name!r}: not an allowed crane name (1-64 characters of a-z 0-9 _ . -, "
                              "starting with a letter or digit; the name becomes a folder, a file name and a C "
                              "identifier prefix)")
    return name


def parse_crane(doc: dict, origin: str = "<crane>") -> CraneVariant:
    """Validate a parsed TOML document and build a :class:`CraneVariant`.

    Raises
    ------
    ValidationError
        Naming the field, its value and what is allowed.
    """
    ver = doc.get("schema_version")
    if not isinstance(ver, str):
        raise ValidationError(f"{where(origin, 'schema_version')}: missing; expected \"{SCHEMA_VERSION}\"")
    try:
        major = int(ver.split(".")[0])
    except ValueError:
        raise ValidationError(f"{where(origin, 'schema_version')} = {ver!r}: expected \"MAJOR.MINOR\"") from None
    if major != SUPPORTED_MAJOR:
        raise ValidationError(f"{where(origin, 'schema_version')} = {ver!r}: this freqmap reads major "
                              f"version {SUPPORTED_MAJOR} only")
    meta = doc.get("meta")
    if not isinstance(meta, dict):
        raise ValidationError(f"{where(origin, 'meta')}: missing table with name, title, description")
    for key in ("name", "title", "description"):
        if not isinstance(meta.get(key), str) or not meta[key].strip():
            raise ValidationError(f"{where(origin, 'meta.' + key)}: missing or not a non-empty string")
    check_variant_name(meta["name"], where(origin, "meta.name"))
    allowed_top = {"schema_version", "meta", "calibration", *SECTIONS}
    for key in doc:
        if key not in allowed_top:
            raise ValidationError(f"{where(origin, key)}: unknown section; valid sections are "
                                  f"{sorted(allowed_top)}")
    figures: dict[str, Figure] = {}
    parts: dict[str, Any] = {}
    for sname, cls in SECTIONS.items():
        if sname not in doc and sname in OPTIONAL_SECTIONS:
            continue
        if sname not in doc:
            raise ValidationError(f"{where(origin, sname)}: missing section")
        parts[sname] = _build(cls, doc[sname], origin, sname, figures)
    crane = CraneVariant(name=meta["name"], title=meta["title"], description=meta["description"],
                         figures=figures, path=origin, **parts)
    _cross_checks(crane, origin)
    if "calibration" in doc:
        crane = dataclasses.replace(crane, calibration=validate_calibration(doc["calibration"], crane, origin))
    return crane


def read_document(path: str | Path) -> dict:
    """The parsed TOML document of a variant file.

    Raises
    ------
    ValidationError
        If the file is not valid TOML (the message names the file and the parser's reason).
    """
    check_file_size(path, "crane variant")
    with open(path, "rb") as fh:
        data = fh.read()
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:  # TOML is UTF-8 (tomllib would raise a bare UnicodeDecodeError)
        line = data[: exc.start].count(b"\n") + 1
        raise ValidationError(f"{path}: not valid TOML: invalid UTF-8 at byte {exc.start} (line {line}): "
                              f"{data[exc.start:exc.end]!r}; TOML files must be UTF-8 text") from None
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ValidationError(f"{path}: not valid TOML: {exc}") from None
    check_finite_tree(doc, str(path))
    return doc
