"""Shared pieces of the code generators: precisions, literals, safe comment text, identifiers, provenance, bases.

Standard library, numpy, ``freqmap.errors``, ``freqmap._checks`` and ``freqmap.runtime`` only (the runtime-only
install exports code). Everything a generator takes from a coefficient file passes through here: numbers become
literals that read back as the value of the chosen precision, text for comments is reduced to printable ASCII
that cannot close the comment, and identifiers are checked against one pattern per language.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

import freqmap
from freqmap.errors import UnknownNameError, ValidationError
from freqmap.runtime import FrequencyMap
from freqmap.runtime.coeffs_format import families, map_section, upgrade_coeffs

__all__ = ["BASES", "PRECISIONS", "Precision", "basis_of", "check_coeffs", "comment_text", "map_sections",
           "precision", "provenance_fields", "st_prefix", "two_stage_terms"]


@dataclass(frozen=True)
class Precision:
    """One floating-point precision of the generated code.

    ``c_type`` / ``st_type``: the C and Structured Text type; ``c_suffix``: the C literal suffix (``f`` for
    float); ``digits``: significant digits that make a literal read back as the same value of that type;
    ``c_math``: suffix of the C math functions (``powf``); ``dtype``: the numpy type of the same width;
    ``unit_roundoff``: u = 2^-p [-].
    """

    name: str
    c_type: str
    st_type: str
    c_suffix: str
    c_math: str
    digits: int
    dtype: type
    unit_roundoff: float

    def value(self, v: float) -> float:
        """``v`` rounded to this precision (the value the target holds) [as a Python float]."""
        return float(self.dtype(v))

    def c(self, v: float) -> str:
        """A C literal that reads back as ``v`` rounded to this precision (``.0`` added to integers)."""
        s = f"{self.value(v):.{self.digits}g}"
        s = s if any(ch in s for ch in ".en") else s + ".0"
        return s + self.c_suffix

    def st(self, v: float) -> str:
        """A Structured Text literal of ``v`` in this precision (``1.0E-3`` form: a decimal point always)."""
        s = f"{self.value(v):.{self.digits}g}".upper()
        mant, _, exp = s.partition("E")
        if "." not in mant:
            mant += ".0"
        return mant + ("E" + exp if exp else "")


#: The precisions of ``freqmap export --precision``: float64 (C double, ST LREAL; the default) and float32 (C
#: float, ST REAL: single-precision controllers).
PRECISIONS = {
    "float64": Precision("float64", "double", "LREAL", "", "", 17, np.float64, 2.0 ** -53),
    "float32": Precision("float32", "float", "REAL", "f", "f", 9, np.float32, 2.0 ** -24),
}


def precision(name: str) -> Precision:
    """The :class:`Precision` called ``name`` (``"float64"`` or ``"float32"``); UnknownNameError otherwise."""
    if name not in PRECISIONS:
        raise UnknownNameError(f"precision {name!r}: valid are {', '.join(PRECISIONS)}")
    return PRECISIONS[name]


def comment_text(text: Any, limit: int = 80, closers: tuple[str, str] = ("/*", "*/")) -> str:
    """``text`` for a block comment: printable ASCII only, without the comment's opener and closer.

    ``closers`` is ``("/*", "*/")`` for C, ``("(*", "*)")`` for Structured Text; at most ``limit`` characters.
    """
    t = "".join(ch if " " <= ch <= "~" else "?" for ch in str(text))
    opener, closer = closers
    while opener in t or closer in t:
        t = t.replace(closer, closer[0] + "_").replace(opener, "_" + opener[1])
    return t[:limit]


#: A Structured Text prefix: a letter, then letters and digits with single underscores between them (IEC
#: 61131-3 forbids two underscores in a row; a trailing one would make ``FB_<prefix>_...`` contain two).
_ST_PREFIX = re.compile(r"[A-Za-z](?:_?[A-Za-z0-9]){0,39}")


def st_prefix(crane: str, prefix: str | None = None) -> str:
    """The Structured Text prefix: ``prefix`` checked, or the crane name made an IEC identifier.

    ``tj71f72-calibrated`` -> ``tj71f72_calibrated`` (other characters ``_``, runs of ``_`` collapsed, ``c_``
    before a leading digit). ValidationError for a ``prefix`` that is no such identifier.
    """
    if prefix is None:
        p = re.sub(r"_+", "_", re.sub(r"[^a-z0-9]", "_", crane.lower())).strip("_") or "crane"
        p = ("c_" + p if not p[0].isalpha() else p)[:40].rstrip("_")
    else:
        p = prefix
    if not isinstance(p, str) or not _ST_PREFIX.fullmatch(p):
        raise ValidationError(f"prefix = {p!r}: a Structured Text prefix is 1-40 letters and digits with single "
                              "underscores between them, starting with a letter")
    return p


def provenance_fields(coeffs_sha256: str | None) -> dict[str, str]:
    """What every generated file says about where it came from: the freqmap version that wrote it and the
    sha256 of the coefficient file it was made from (``"not given"`` when exported from a dictionary)."""
    sha = "not given" if coeffs_sha256 is None else str(coeffs_sha256)
    if coeffs_sha256 is not None and not re.fullmatch(r"[0-9a-f]{64}", sha):
        raise ValidationError(f"coeffs_sha256 = {sha!r}: expected 64 lower-case hex digits")
    return {"freqmap_version": comment_text(freqmap.__version__, 40), "coeffs_sha256": sha}


def check_coeffs(d: Mapping[str, Any]) -> dict[str, Any]:
    """A coefficient dictionary upgraded to version 2 and checked by the runtime's own validation.

    Every map is loaded with :class:`freqmap.runtime.FrequencyMap` (the plausibility bounds included), so a
    generator only sees numbers the runtime would evaluate; the crane name is checked by it as well.
    """
    v2 = upgrade_coeffs(d)
    for fam in families(v2):
        FrequencyMap.from_dict(v2, fam)
    return v2


#: Bases (map forms) the generators know (see :func:`basis_of`).
BASES = ("two-stage", "polynomial")


def basis_of(sec: Mapping[str, Any]) -> str:
    """Which basis a map section (:func:`freqmap.runtime.coeffs_format.map_section`) is written in.

    ``"two-stage"``: the thesis's stage-1 polynomial in the strokes times a stage-2 function of the mass
    (eq. 3.14-3.22) plus the extension term of eq. 3.23 (schemas 1 and 2, and ``form = "two-stage"`` in 3);
    ``"polynomial"``: the polynomial over all four normalised inputs of schema 3
    (:mod:`freqmap.runtime.polynomial_map`). UnknownNameError for a form this export does not know.
    """
    form = sec.get("form", "two-stage")
    if form not in BASES:
        raise UnknownNameError(f"map of family {sec.get('family')!r}: form {form!r} is none this export knows "
                               f"({', '.join(BASES)})")
    return form


def two_stage_terms(fmap: FrequencyMap) -> dict[str, Any]:
    """The two-stage map (eq. 3.22-3.23) as the generators write it, read from the runtime's loaded map.

    Returns ``ix``, ``iy`` (stage-1 exponents of X and Y, ints), ``e2`` (stage-2 exponents of m_e), ``a``
    (matrix a, rows stage 2, eq. 3.20), ``m_offset_kg``, ``k_e_hz_per_m``, ``ext_y`` (the jib-stroke interval of
    eq. 3.23 [m]), ``box`` (input -> (lo, hi)), ``f_min_hz``, ``f_max_hz``.
    """
    return {"ix": [int(e[0]) for e in fmap.e1], "iy": [int(e[1]) for e in fmap.e1], "e2": [float(e) for e in fmap.e2],
            "a": [[float(v) for v in row] for row in fmap.a], "m_offset_kg": fmap.m_offset_kg,
            "k_e_hz_per_m": fmap.k_e_hz_per_m, "ext_y": tuple(fmap.ext_y), "box": dict(fmap.box),
            "f_min_hz": fmap.f_min_hz, "f_max_hz": fmap.f_max_hz}


def map_sections(d: Mapping[str, Any]) -> list[tuple[str, dict[str, Any], FrequencyMap]]:
    """``(family, section, loaded map)`` for every map of a (checked) coefficient dictionary."""
    return [(fam, map_section(d, fam), FrequencyMap.from_dict(d, fam)) for fam in families(d)]
