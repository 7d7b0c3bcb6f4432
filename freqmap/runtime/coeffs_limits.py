"""Bounds on a coefficient file as read: its size, and the keys a version-2 or -3 file may have (standard library only).

Called by both readers (:class:`freqmap.runtime.FrequencyMap` and :func:`freqmap.fit.load_coeffs` /
:func:`freqmap.fit.validate_coeffs`) before the file's numbers are used. The numbers themselves are bounded by
the readers (finite, no integer of more than 15 digits: :func:`freqmap._checks.check_finite_tree`, the runtime's
``_finite``) and :mod:`freqmap.runtime.bounds` (plausibility of every figure).

A version-2 or -3 file refuses keys it does not know, at the top level and in each map: a key a reader ignores
would be silently wrong (a version-2 file that also carried the version-1 fields ``coefficients``,
``validity_box``, ... at its top level had them ignored, while a reader of version 1 would have used them).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from freqmap._checks import check_file_size
from freqmap.errors import ValidationError

__all__ = ["V2_TOP_KEYS", "check_coeffs_file", "check_v2_keys"]

#: Top-level keys of a version-2 coefficient file.
V2_TOP_KEYS = ("schema_version", "crane", "inputs", "model", "maps", "provenance")
#: Keys of one map (``maps.<family>``), the per-map fields of :data:`freqmap.runtime.coeffs_format.MAP_FIELDS`.
_MAP_KEYS = ("output", "validity_box", "stage1_basis", "stage2_basis", "coefficients", "m_offset_kg", "extension",
             "f_min_hz", "f_max_hz", "fit_errors", "glitches")
#: Keys of one version-3 map by its ``form`` (the schema's ``map`` and ``poly_map``).
_MAP3_KEYS = {
    "two-stage": (*_MAP_KEYS, "form", "validation", "basis_selection"),
    "polynomial": ("output", "form", "validity_box", "polynomial", "extension", "f_min_hz", "f_max_hz", "fit_errors",
                   "glitches", "validation", "basis_selection"),
}
#: An unknown form: the schema names it; here any key of either form passes.
_MAP3_ANY = tuple(dict.fromkeys(k for keys in _MAP3_KEYS.values() for k in keys))


def check_coeffs_file(path: str | Path) -> None:
    """Refuse a coefficient file larger than ``FILE_SIZE_LIMITS["coefficient file"]`` before reading it."""
    check_file_size(path, "coefficient file")


def check_v2_keys(d: Mapping[str, Any]) -> None:
    """ValidationError for a key a version-2 or version-3 coefficient dictionary does not know (a version-1
    dictionary passes).

    The message names the key, says when it is a version-1 field (and where versions 2 and 3 keep it) and lists
    the keys allowed. A version-3 map's keys depend on its ``form`` (two-stage or polynomial).
    """
    ver = d.get("schema_version")
    major = ver.split(".")[0] if isinstance(ver, str) else None
    if major not in ("2", "3"):
        return
    for k in d:
        if k not in V2_TOP_KEYS:
            hint = (f" (a version-1 field: a version-{major} file keeps it in maps.<family>.{k})" if k in _MAP_KEYS
                    else "")
            raise ValidationError(f"coefficient file: field '{k}': unknown key in a version-{major} file{hint}; "
                                  f"allowed keys are {list(V2_TOP_KEYS)}")
    maps = d.get("maps")
    if isinstance(maps, Mapping):
        for fam, body in maps.items():
            if isinstance(body, Mapping):
                form = body.get("form", "two-stage")
                allowed = (_MAP_KEYS if major == "2" else
                           _MAP3_KEYS.get(form, _MAP3_ANY) if isinstance(form, str) else _MAP3_ANY)
                for k in body:
                    if k not in allowed:
                        raise ValidationError(f"coefficient file: field 'maps.{fam}.{k}': unknown key; allowed keys "
                                              f"are {list(allowed)}")
