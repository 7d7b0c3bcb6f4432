"""Validation of a coefficient dictionary (``coeffs-2``, or ``coeffs-1`` upgraded): JSON Schema plus the runtime's checks.

Checks, in order: nesting depth, schema major version (1.x or 2.x; others refused naming the version),
non-finite numbers, the JSON Schema of the file's major version (``freqmap/schemas/coeffs-1.schema.json`` or
``coeffs-2.schema.json``), the ``model`` block, then for every map (family) the fit statistics' plausibility and
what :class:`freqmap.runtime.FrequencyMap` checks when it loads a file (array shapes against the bases, box
min < max, finite values, the mass offset, and the plausibility bounds of :mod:`freqmap.runtime.bounds`:
box, exponents, every term of the surface, the band ``[f_min_hz, f_max_hz]``, the crane name). Every error
is a :class:`freqmap.errors.ValidationError` whose message starts with the offending field's JSON path as
it is in the file (``maps.lateral.f_min_hz`` in a version-2 file, ``f_min_hz`` in a version-1 file).

Schema 3.0 adds the polynomial form and a map's ``validation`` / ``basis_selection`` blocks (checked for
plausibility here); schema 2.0 holds one map per mode family (:mod:`freqmap.runtime.coeffs_format`); a version-1 file is
validated against its own schema and returned upgraded to 2.0 (:func:`freqmap.runtime.coeffs_format.upgrade_coeffs`).
Schema 1.1 added the optional ``f_max_hz``; 1.0 files load with
:data:`freqmap.runtime.bounds.F_MAX_HZ_DEFAULT` = 10 Hz.
"""

from __future__ import annotations

import json
import math
from typing import Any

try:  # in freqmap[offline]; the runtime-only install checks the fields without the JSON Schema (see below)
    import jsonschema
except ImportError:
    jsonschema = None

from freqmap._checks import JSON_MAX_DEPTH, check_finite_tree
from freqmap.errors import ValidationError
from freqmap.paths import SCHEMAS_DIR
from freqmap.runtime import FrequencyMap
from freqmap.runtime.bounds import F_MAX_HZ_LIMIT
from freqmap.runtime.coeffs_format import (
    check_model,
    families,
    field_prefix,
    map_section,
    schema_major,
    upgrade_coeffs,
)
from freqmap.runtime.coeffs_limits import check_v2_keys

__all__ = ["SCHEMA_VERSION", "SCHEMA_PATH", "SCHEMA_PATHS", "validate_coeffs"]

#: Version written into new coefficient files (3.0: one map per mode family, ``maps.vertical`` required, each
#: map two-stage or polynomial, with its held-out validation and basis selection).
SCHEMA_VERSION = "3.0"
#: Bound on every fit statistic in Hz (residual min/max/RMS, glitch f1 and residual): a residual larger
#: than the largest allowed f_max_hz means the fit did not describe the data at all (an eigendata row with
#: f1 = 1e300 gave RMS "None" and coefficients near 1e303).
STAT_LIMIT_HZ = F_MAX_HZ_LIMIT
#: JSON Schema of each major version of the format.
SCHEMA_PATHS = {1: SCHEMAS_DIR / "coeffs-1.schema.json", 2: SCHEMAS_DIR / "coeffs-2.schema.json",
                3: SCHEMAS_DIR / "coeffs-3.schema.json"}
#: JSON Schema of the format new files are written in (``coeffs-3``).
SCHEMA_PATH = SCHEMA_PATHS[3]


def _nonfinite(obj: Any) -> str | None:
    """JSON path of the first non-finite float, or None; iterative, refuses nesting over JSON_MAX_DEPTH."""
    stack: list[tuple[Any, str, int]] = [(obj, "", 0)]
    while stack:
        o, path, depth = stack.pop()
        if isinstance(o, float) and not math.isfinite(o):
            return path or "<root>"
        if isinstance(o, (dict, list)):
            if depth >= JSON_MAX_DEPTH:
                raise ValidationError(f"{path or '<root>'}: nested deeper than {JSON_MAX_DEPTH} levels")
            items = o.items() if isinstance(o, dict) else enumerate(o)
            children = [(v, (f"{path}.{k}" if path else str(k)) if isinstance(o, dict) else f"{path}[{k}]", depth + 1)
                        for k, v in items]
            stack.extend(reversed(children))
    return None


def _check_stats(path: str, s: Any) -> None:
    """A statistics block ``{count, min_hz, max_hz, rms_hz}``: with count > 0 every value is a number within
    +/- STAT_LIMIT_HZ, RMS >= 0 and min <= max (a null there means the fit produced inf or NaN)."""
    if not isinstance(s, dict) or not s.get("count"):
        return
    for k in ("min_hz", "max_hz", "rms_hz"):
        v = s.get(k)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not abs(v) <= STAT_LIMIT_HZ:
            raise ValidationError(f"{path}.{k} = {v!r}: a fit statistic over {s['count']} points must be a number "
                                  f"in [-{STAT_LIMIT_HZ:g}, {STAT_LIMIT_HZ:g}] Hz")
    if s["rms_hz"] < 0 or s["min_hz"] > s["max_hz"]:
        raise ValidationError(f"{path}: inconsistent statistics (min {s['min_hz']!r}, max {s['max_hz']!r}, "
                              f"RMS {s['rms_hz']!r} Hz)")


def _check_fit_errors(d: dict[str, Any], at: str = "") -> None:
    """Plausibility of one map's fit statistics and glitch list (finite, in range, see STAT_LIMIT_HZ);
    ``at`` is the map's field prefix (``""`` or ``"maps.<family>."``)."""
    e = d["fit_errors"]
    blocks = [e, e.get("before_glitch_exclusion") or {}]
    _check_validation(d, at)
    for prefix, b in zip((f"{at}fit_errors", f"{at}fit_errors.before_glitch_exclusion"), blocks, strict=True):
        for name in ("overall", "extension"):
            _check_stats(f"{prefix}.{name}", b.get(name))
        for i, p in enumerate(b.get("per_mass") or []):
            _check_stats(f"{prefix}.per_mass[{i}]", p)
            for k in ("cv_rms_hz", "cv_max_abs_hz"):
                v = p.get(k)
                if v is not None and not (isinstance(v, (int, float)) and 0 <= v <= STAT_LIMIT_HZ):
                    raise ValidationError(f"{prefix}.per_mass[{i}].{k} = {v!r}: allowed null or [0, {STAT_LIMIT_HZ:g}] Hz")
        v = b.get("cv_rms_hz")
        if v is not None and not (isinstance(v, (int, float)) and 0 <= v <= STAT_LIMIT_HZ):
            raise ValidationError(f"{prefix}.cv_rms_hz = {v!r}: allowed null or [0, {STAT_LIMIT_HZ:g}] Hz")
    for i, g in enumerate(d.get("glitches") or []):
        for k, lo in (("f1_hz", 0.0), ("residual_hz", -STAT_LIMIT_HZ)):
            v = g.get(k)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not lo <= v <= STAT_LIMIT_HZ:
                raise ValidationError(f"{at}glitches[{i}].{k} = {v!r}: allowed [{lo:g}, {STAT_LIMIT_HZ:g}] Hz")


def _check_validation(d: dict[str, Any], at: str) -> None:
    """A map's held-out validation figures: finite, |error| within 100 % and STAT_LIMIT_HZ, RMS <= max."""
    v = d.get("validation")
    if not isinstance(v, dict) or not v.get("count"):
        return
    e = v["errors"]
    for k, lim in (("rms_pct", 100.0), ("p95_abs_pct", 100.0), ("max_abs_pct", 100.0), ("min_pct", 100.0),
                   ("max_pct", 100.0), ("rms_hz", STAT_LIMIT_HZ), ("max_abs_hz", STAT_LIMIT_HZ)):
        x = e.get(k)
        if isinstance(x, bool) or not isinstance(x, (int, float)) or not abs(x) <= lim:
            raise ValidationError(f"{at}validation.errors.{k} = {x!r}: a held-out error over {v['count']} points "
                                  f"must be a number within +/- {lim:g}")
    if e["rms_pct"] > e["max_abs_pct"] + 1e-12 or e["min_pct"] > e["max_pct"]:
        raise ValidationError(f"{at}validation.errors: inconsistent (RMS {e['rms_pct']!r} %, max |e| "
                              f"{e['max_abs_pct']!r} %, min {e['min_pct']!r} %, max {e['max_pct']!r} %)")


def _json_path(parts) -> str:
    out = ""
    for p in parts:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else str(p))
    return out or "<root>"


def _check_schema(d: dict[str, Any], major: int) -> None:
    """The JSON Schema of major version ``major``; the first error (in path order) names its field."""
    if jsonschema is None:
        # runtime-only install (numpy only): the depth, version, finiteness and plausibility checks and the
        # runtime's own reading of every field it uses still run; the structural schema needs freqmap[offline]
        return
    schema = json.loads(SCHEMA_PATHS[major].read_text(encoding="utf-8"))
    errs = sorted(jsonschema.Draft202012Validator(schema).iter_errors(d), key=lambda e: list(e.absolute_path))
    if errs:
        e = errs[0]
        field = _json_path(e.absolute_path)
        if e.validator == "required":
            missing = [k for k in e.validator_value if k not in e.instance]
            field = _json_path([*e.absolute_path, missing[0]]) if missing else field
            raise ValidationError(f"{field}: missing field")
        raise ValidationError(f"{field}: {e.message}")


def validate_coeffs(d: Any) -> dict[str, Any]:
    """Validate a coefficient dictionary; raise ValidationError naming the offending field.

    Checks, in order: nesting depth, schema major version, non-finite numbers, the JSON Schema of that
    version, ``model``, then per map the fit statistics and the explicit consistency and plausibility
    checks of :class:`freqmap.runtime.frequency_map.FrequencyMap` (shapes vs bases, box min < max, bounds).

    Parameters
    ----------
    d : dict
        Coefficient dictionary, schema 1.x or 2.x.

    Returns
    -------
    dict
        The version-2 dictionary: ``d`` itself for a 2.x ``d``, its upgrade
        (:func:`freqmap.runtime.coeffs_format.upgrade_coeffs`, a new dict) for a 1.x ``d``.
    """
    if not isinstance(d, dict):
        raise ValidationError("coefficient file: expected a JSON object")
    bad = _nonfinite(d)  # first: it also bounds the nesting depth for everything after it
    major = schema_major(d)
    check_v2_keys(d)
    if bad:
        raise ValidationError(f"{bad}: non-finite number (NaN or inf) is not allowed")
    check_finite_tree(d, "coefficient file")  # integers of hundreds of digits (OverflowError later)
    _check_schema(d, major)
    check_model(d)
    for fam in families(d):
        sec, at = map_section(d, fam), field_prefix(d, fam)
        for i, t in enumerate(sec["stage1_basis"]["terms"] if sec.get("form", "two-stage") == "two-stage" else []):
            if len(t["exponents"]) != len(sec["stage1_basis"]["variables"]):
                raise ValidationError(f"{at}stage1_basis.terms[{i}].exponents: length must equal number of variables")
        _check_fit_errors(sec, at)
        FrequencyMap.from_dict(d, fam)  # shapes, box order, finite values, m_offset, plausibility bounds
    return upgrade_coeffs(d)
