"""Validation of a ``coeffs-1`` coefficient dictionary: JSON Schema plus the runtime's own consistency checks.

Checks, in order: schema major version, non-finite numbers, the JSON Schema
(``freqmap/schemas/coeffs-1.schema.json``), then what :class:`freqmap.runtime.FrequencyMap` checks when it
loads a file (array shapes against the bases, box min < max, finite values, the mass offset). Every error
is a :class:`freqmap.errors.ValidationError` whose message starts with the offending field's JSON path.
"""

from __future__ import annotations

import json
import math
import re
from typing import Any

import jsonschema

from freqmap.errors import ValidationError
from freqmap.paths import SCHEMAS_DIR
from freqmap.runtime import FrequencyMap

__all__ = ["SCHEMA_VERSION", "SCHEMA_PATH", "validate_coeffs"]

#: Version written into new coefficient files.
SCHEMA_VERSION = "1.0"
#: JSON Schema of the ``coeffs-1`` format.
SCHEMA_PATH = SCHEMAS_DIR / "coeffs-1.schema.json"


def _nonfinite(obj: Any, path: str = "") -> str | None:
    if isinstance(obj, float) and not math.isfinite(obj):
        return path or "<root>"
    if isinstance(obj, dict):
        for k, v in obj.items():
            p = _nonfinite(v, f"{path}.{k}" if path else str(k))
            if p:
                return p
    if isinstance(obj, list):
        for i, v in enumerate(obj):
            p = _nonfinite(v, f"{path}[{i}]")
            if p:
                return p
    return None


def _json_path(parts) -> str:
    out = ""
    for p in parts:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else str(p))
    return out or "<root>"


def validate_coeffs(d: Any) -> dict[str, Any]:
    """Validate a coefficient dictionary; raise ValidationError naming the offending field.

    Checks, in order: schema major version, non-finite numbers, the JSON Schema, then the explicit
    consistency checks of :class:`freqmap.runtime.frequency_map.FrequencyMap` (shapes vs bases, box min < max).
    """
    if not isinstance(d, dict):
        raise ValidationError("coefficient file: expected a JSON object")
    ver = d.get("schema_version")
    if ver is None:
        raise ValidationError("schema_version: missing field")
    if not isinstance(ver, str) or not re.fullmatch(r"\d+\.\d+", ver) or int(ver.split(".")[0]) != 1:
        raise ValidationError(f"schema_version: unsupported version {ver!r}; this freqmap reads major version 1")
    bad = _nonfinite(d)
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
    FrequencyMap.from_dict(d)  # shapes, box order, finite values, m_offset
    return d
