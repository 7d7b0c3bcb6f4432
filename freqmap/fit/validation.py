"""Validation of a ``coeffs-1`` coefficient dictionary: JSON Schema plus the runtime's own consistency checks.

Checks, in order: nesting depth, schema major version, non-finite numbers, the JSON Schema
(``freqmap/schemas/coeffs-1.schema.json``), the fit statistics' plausibility, then what
:class:`freqmap.runtime.FrequencyMap` checks when it loads a file (array shapes against the bases, box
min < max, finite values, the mass offset, and the plausibility bounds of :mod:`freqmap.runtime.bounds`:
box, exponents, every term of the surface, the band ``[f_min_hz, f_max_hz]``, the crane name). Every error
is a :class:`freqmap.errors.ValidationError` whose message starts with the offending field's JSON path.

Schema 1.1 adds the optional ``f_max_hz`` (upper end of the result band); 1.0 files load with the
default of :data:`freqmap.runtime.bounds.F_MAX_HZ_DEFAULT`.
"""

from __future__ import annotations

import json
import math
import re
from typing import Any

import jsonschema

from freqmap._checks import JSON_MAX_DEPTH
from freqmap.errors import ValidationError
from freqmap.paths import SCHEMAS_DIR
from freqmap.runtime import FrequencyMap
from freqmap.runtime.bounds import F_MAX_HZ_LIMIT

__all__ = ["SCHEMA_VERSION", "SCHEMA_PATH", "validate_coeffs"]

#: Version written into new coefficient files (1.1: ``f_max_hz`` stored).
SCHEMA_VERSION = "1.1"
#: Bound on every fit statistic in Hz (residual min/max/RMS, glitch f1 and residual): a residual larger
#: than the largest allowed f_max_hz means the fit did not describe the data at all (an eigendata row with
#: f1 = 1e300 gave RMS "None" and coefficients near 1e303).
STAT_LIMIT_HZ = F_MAX_HZ_LIMIT
#: JSON Schema of the ``coeffs-1`` format.
SCHEMA_PATH = SCHEMAS_DIR / "coeffs-1.schema.json"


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


def _check_fit_errors(d: dict[str, Any]) -> None:
    """Plausibility of the fit statistics and glitch list (finite, in range, see STAT_LIMIT_HZ)."""
    e = d["fit_errors"]
    blocks = [e, e.get("before_glitch_exclusion") or {}]
    for prefix, b in zip(("fit_errors", "fit_errors.before_glitch_exclusion"), blocks, strict=True):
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
    for i, g in enumerate(d["glitches"]):
        for k, lo in (("f1_hz", 0.0), ("residual_hz", -STAT_LIMIT_HZ)):
            v = g.get(k)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not lo <= v <= STAT_LIMIT_HZ:
                raise ValidationError(f"glitches[{i}].{k} = {v!r}: allowed [{lo:g}, {STAT_LIMIT_HZ:g}] Hz")


def _json_path(parts) -> str:
    out = ""
    for p in parts:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else str(p))
    return out or "<root>"


def validate_coeffs(d: Any) -> dict[str, Any]:
    """Validate a coefficient dictionary; raise ValidationError naming the offending field.

    Checks, in order: nesting depth, schema major version, non-finite numbers, the JSON Schema, the fit
    statistics, then the explicit consistency and plausibility checks of
    :class:`freqmap.runtime.frequency_map.FrequencyMap` (shapes vs bases, box min < max, bounds).
    """
    if not isinstance(d, dict):
        raise ValidationError("coefficient file: expected a JSON object")
    bad = _nonfinite(d)  # first: it also bounds the nesting depth for everything after it
    ver = d.get("schema_version")
    if ver is None:
        raise ValidationError("schema_version: missing field")
    if not isinstance(ver, str) or not re.fullmatch(r"\d+\.\d+", ver) or int(ver.split(".")[0]) != 1:
        raise ValidationError(f"schema_version: unsupported version {ver!r}; this freqmap reads major version 1")
    if bad:
        raise ValidationError(f"{bad}: non-finite number (NaN or inf) is not allowed")
    schema = json.loads(SCHEMA_PATH.read_text(encoding="utf-8"))
    errs = sorted(jsonschema.Draft202012Validator(schema).iter_errors(d), key=lambda e: list(e.absolute_path))
    if errs:
        e = errs[0]
        field = _json_path(e.absolute_path)
        if e.validator == "required":
            missing = [k for k in e.validator_value if k not in e.instance]
            field = _json_path([*e.absolute_path, missing[0]]) if missing else field
            raise ValidationError(f"{field}: missing field")
        raise ValidationError(f"{field}: {e.message}")
    for i, t in enumerate(d["stage1_basis"]["terms"]):
        if len(t["exponents"]) != len(d["stage1_basis"]["variables"]):
            raise ValidationError(f"stage1_basis.terms[{i}].exponents: length must equal number of variables")
    _check_fit_errors(d)
    FrequencyMap.from_dict(d)  # shapes, box order, finite values, m_offset, plausibility bounds
    return d
