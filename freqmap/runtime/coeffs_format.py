"""Coefficient-file layout: schema major versions, the v1 -> v2 upgrade, and one family's flat view.

Standard library only (``copy``; no jsonschema): the runtime reads coefficient files with it, and
:mod:`freqmap.fit.coefficient_file` / :mod:`freqmap.fit.validation` import it, so the upgrade exists once.

Schema 2 (``coeffs-2``, ``schema_version`` "2.x") holds one map per *mode family* of the crane model:

- ``"vertical"``: the luffing-plane mode, the thesis's f1 (Kovanen 2003, eq. 3.14-3.23); always present;
- ``"lateral"``: the slew sway / out-of-plane mode of the 3D model (optional), made at one slew angle
  (``model.slew_angle_deg``; 0 deg = the slew rack at mid stroke, the softest). The slew angle is not an
  input of the map.

Top level: ``schema_version``, ``crane``, ``inputs`` (lift_stroke_m, jib_stroke_m, tip_mass_kg, extension_m:
the same four inputs for both families), ``model`` (``{"dimension": "planar" | "3d", "slew_angle_deg": float |
null}``), ``maps`` (``{"vertical": BODY, "lateral": BODY}``) and ``provenance``. A BODY holds what a version-1
file holds for its one map (:data:`MAP_FIELDS`): ``output`` (``{"name": "f_vertical_hz" | "f_lateral_hz",
"unit": "Hz", "family": ...}``), ``validity_box``, ``stage1_basis``, ``stage2_basis``, ``coefficients`` (matrix a,
eq. 3.20), ``m_offset_kg``, ``extension`` (k_E, eq. 3.23), ``f_min_hz``, ``f_max_hz``, ``fit_errors``, ``glitches``.

Schema 3 (``coeffs-3``, "3.x") has the layout of schema 2; a map BODY states its ``form`` (:data:`MAP_FORMS`):
``"two-stage"`` (the BODY of schema 2) or ``"polynomial"`` (``polynomial`` block instead of the stage bases,
``coefficients`` and k_E; ``extension.jib_stroke_range_m`` as before), and may carry ``validation`` (the held-out
error, :mod:`freqmap.fit.heldout`) and ``basis_selection`` (the cross validation that chose the basis). A
version-2 map is a two-stage map.

Version-1 files (1.0, 1.1: one flat map, the vertical family, ``output.name = "f1_hz"``) are read through
:func:`upgrade_coeffs`; version-1.0 files (no ``f_max_hz``) get
:data:`freqmap.runtime.bounds.F_MAX_HZ_DEFAULT` = 10 Hz, the value the runtime always used for them, so a
version-1 file gives the same numbers after the upgrade, bit for bit.
"""

from __future__ import annotations

import copy
import math
import re
from collections.abc import Mapping
from typing import Any

from freqmap.errors import UnknownNameError, ValidationError
from freqmap.runtime.bounds import F_MAX_HZ_DEFAULT

__all__ = [
    "FAMILIES",
    "MAP_FIELDS",
    "MAP_FORMS",
    "MODEL_DIMENSIONS",
    "OUTPUT_NAMES",
    "SCHEMA_MAJORS",
    "SLEW_ANGLE_DEG_RANGE",
    "check_model",
    "families",
    "field_prefix",
    "map_section",
    "schema_major",
    "upgrade_coeffs",
]

#: Schema major versions this freqmap reads (it writes the last one).
SCHEMA_MAJORS = (1, 2, 3)
#: ``form`` of a map BODY in schema 3: the thesis's two-stage surface (the only form of schemas 1 and 2) or the
#: polynomial over all four inputs (:mod:`freqmap.runtime.polynomial_map`).
MAP_FORMS = ("two-stage", "polynomial")
#: Mode families a schema-2 file may hold a map for; "vertical" is required.
FAMILIES = ("vertical", "lateral")
#: ``output.name`` of each family's map [Hz].
OUTPUT_NAMES = {"vertical": "f_vertical_hz", "lateral": "f_lateral_hz"}
#: ``model.dimension``: the crane model the sweep ran on.
MODEL_DIMENSIONS = ("planar", "3d")
#: Allowed ``model.slew_angle_deg`` [deg]: one turn around the slew axis.
SLEW_ANGLE_DEG_RANGE = (-180.0, 180.0)
#: Fields of one map's BODY (``maps.<family>``), the per-map fields of a version-1.1 file.
MAP_FIELDS = ("output", "validity_box", "stage1_basis", "stage2_basis", "coefficients", "m_offset_kg", "extension",
              "f_min_hz", "f_max_hz", "fit_errors", "glitches")
_VERSION = re.compile(r"(\d+)\.(\d+)")
_READS = ", ".join(f"{m}.x" for m in SCHEMA_MAJORS)


def schema_major(d: Mapping[str, Any]) -> int:
    """Major version of a coefficient dictionary's ``schema_version`` ("MAJOR.MINOR"), one of :data:`SCHEMA_MAJORS`.

    Raises
    ------
    ValidationError
        Missing, malformed, or a major version this freqmap does not read (the message names the version
        and the versions read: "1.x, 2.x").
    """
    if not isinstance(d, Mapping):
        raise ValidationError("coefficient file: expected a JSON object")
    if "schema_version" not in d:
        raise ValidationError("schema_version: missing field")
    ver = d["schema_version"]
    m = _VERSION.fullmatch(ver) if isinstance(ver, str) else None
    if m is None:
        raise ValidationError(f"schema_version: expected 'MAJOR.MINOR', got {ver!r}; this freqmap reads {_READS}")
    major = int(m.group(1))
    if major not in SCHEMA_MAJORS:
        raise ValidationError(f"schema_version: unsupported major version {ver!r}; this freqmap reads {_READS}")
    return major


def upgrade_coeffs(d: Mapping[str, Any]) -> dict[str, Any]:
    """A version-1 coefficient dictionary as version 2.0 (pure: ``d`` is not modified).

    The flat map becomes ``maps.vertical`` (``output`` ``{"name": "f_vertical_hz", "unit": "Hz", "family":
    "vertical"}``; the thesis's f1 is the luffing-plane mode), ``model`` is ``{"dimension": "planar",
    "slew_angle_deg": None}``, a missing ``f_max_hz`` (schema 1.0) is :data:`F_MAX_HZ_DEFAULT` (10 Hz) and
    ``provenance.upgraded_from_schema_version`` records the file's version. Every other number is copied
    unchanged (a deep copy), so the map evaluates bit-identically. Fields a light-weight dictionary lacks
    (``inputs``, ``fit_errors``, ...) stay missing. A version-2 dictionary is returned as it is (the same
    object).

    Parameters
    ----------
    d : Mapping
        A coefficient dictionary of schema major version 1 or 2.

    Returns
    -------
    dict
        The version-2 dictionary.
    """
    if schema_major(d) >= 2:
        return d  # type: ignore[return-value]
    src = copy.deepcopy(dict(d))
    ver = src.pop("schema_version")
    body = {k: src.pop(k) for k in MAP_FIELDS if k in src}
    body["output"] = {"name": OUTPUT_NAMES["vertical"], "unit": "Hz", "family": "vertical"}
    body.setdefault("f_max_hz", F_MAX_HZ_DEFAULT)
    out: dict[str, Any] = {"schema_version": "2.0"}
    for k in ("crane", "inputs"):
        if k in src:
            out[k] = src.pop(k)
    out["model"] = {"dimension": "planar", "slew_angle_deg": None}
    out["maps"] = {"vertical": body}
    prov = src.pop("provenance", None)
    if isinstance(prov, dict):
        out["provenance"] = {**prov, "upgraded_from_schema_version": ver}
    elif prov is not None:
        out["provenance"] = prov  # malformed: left for the validation to name
    out.update(src)  # anything else a version-1 file carried, unchanged
    return out


def _maps(d: Mapping[str, Any]) -> Mapping[str, Any]:
    maps = d.get("maps")
    if maps is None:
        raise ValidationError("maps: missing field")
    if not isinstance(maps, Mapping):
        raise ValidationError(f"maps: expected an object {{family: map}}, got {type(maps).__name__}")
    return maps


def families(d: Mapping[str, Any]) -> tuple[str, ...]:
    """Mode families a coefficient dictionary holds a map for, in :data:`FAMILIES` order.

    A version-1 dictionary holds ``("vertical",)``; versions 2 and 3 list ``maps``. Names outside :data:`FAMILIES` are not listed (the
    validation refuses them).
    """
    if schema_major(d) == 1:
        return ("vertical",)
    maps = _maps(d)
    return tuple(f for f in FAMILIES if f in maps)


def field_prefix(d: Mapping[str, Any], family: str = "vertical") -> str:
    """Where one map's fields sit in the file as written: ``""`` for version 1, ``"maps.<family>."`` for 2 and 3.

    Error messages name a field by this prefix plus its name, so they point into the file the user has.
    """
    return "" if schema_major(d) == 1 else f"maps.{family}."


def map_section(d: Mapping[str, Any], family: str = "vertical") -> dict[str, Any]:
    """The flat, version-1.1-shaped view of one family's map.

    Parameters
    ----------
    d : Mapping
        A coefficient dictionary, version 1 (upgraded first, :func:`upgrade_coeffs`) or 2.
    family : {"vertical", "lateral"}, default "vertical"
        Which map.

    Returns
    -------
    dict
        ``crane``, ``inputs``, ``model``, ``provenance`` (those present at the top level), ``family`` and the
        map's own fields (:data:`MAP_FIELDS`: ``output``, ``validity_box``, ``coefficients``, ``extension``,
        ``f_min_hz`` [Hz], ``f_max_hz`` [Hz], ``fit_errors``, ``glitches``, ...). A new dict whose values are
        the file's own objects for a version-2 ``d`` (editing ``view["fit_errors"]["..."]`` edits ``d``; rebinding
        ``view["f_min_hz"]`` does not), and copies for a version-1 ``d``.

    Raises
    ------
    UnknownNameError
        ``family`` is not a map of this file; the message lists the families it has.
    """
    v2 = upgrade_coeffs(d)
    maps = _maps(v2)
    if not isinstance(family, str) or family not in maps or family not in FAMILIES:
        have = ", ".join(families(v2)) or "none"
        raise UnknownNameError(f"family {family!r}: this coefficient file has a map for {have} "
                               f"(families: {', '.join(FAMILIES)})")
    body = maps[family]
    if not isinstance(body, Mapping):
        raise ValidationError(f"maps.{family}: expected an object, got {type(body).__name__}")
    top = {k: v for k, v in v2.items() if k not in ("schema_version", "maps")}
    return {**top, "family": family, **body}


def check_model(d: Mapping[str, Any]) -> tuple[str, float | None]:
    """``model`` of a version-2 dictionary: ``(dimension, slew_angle_deg)``, checked.

    ``dimension`` is one of :data:`MODEL_DIMENSIONS`; ``slew_angle_deg`` [deg] is null or a finite number in
    :data:`SLEW_ANGLE_DEG_RANGE`. A lateral map needs the 3D model and its slew angle (the map is made at that
    one angle; the angle is no input of the map). A version-1 dictionary is planar, no slew angle.
    """
    if schema_major(d) == 1:
        return "planar", None
    model = d.get("model")
    if not isinstance(model, Mapping):
        raise ValidationError(f"model: expected {{\"dimension\": \"planar\" | \"3d\", \"slew_angle_deg\": number | "
                              f"null}}, got {model!r}")
    dim = model.get("dimension")
    if dim not in MODEL_DIMENSIONS:
        raise ValidationError(f"model.dimension = {dim!r}: allowed {', '.join(MODEL_DIMENSIONS)}")
    ang = model.get("slew_angle_deg")
    lo, hi = SLEW_ANGLE_DEG_RANGE
    if ang is not None and (isinstance(ang, bool) or not isinstance(ang, (int, float)) or not math.isfinite(ang)
                            or not lo <= ang <= hi):
        raise ValidationError(f"model.slew_angle_deg = {ang!r}: allowed null or a number in [{lo:g}, {hi:g}] deg")
    if "lateral" in _maps(d) and (dim != "3d" or ang is None):
        raise ValidationError(f"model = {dict(model)!r}: a lateral map comes from the 3D model at one slew angle; "
                              "expected dimension '3d' and a number slew_angle_deg")
    return dim, None if ang is None else float(ang)
