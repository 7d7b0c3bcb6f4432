"""The C99 header export, validated against the coefficient file's JSON schema first.

The generator is :mod:`freqmap.codegen.c_header` (runtime-only: numpy and the standard library); this module
adds the full validation of :func:`freqmap.fit.validation.validate_coeffs` for the offline side and keeps the
old import path.
"""

from __future__ import annotations

from typing import Any

from freqmap.codegen import c_header as _c
from freqmap.codegen.c_header import C_PREFIX_PATTERN, SHAPER_MAX_OMEGA_H, default_prefix, operation_count
from freqmap.fit.validation import validate_coeffs
from freqmap.runtime import DEFAULT_SHAPER_ZETA

__all__ = ["C_PREFIX_PATTERN", "SHAPER_MAX_OMEGA_H", "default_prefix", "export_c_header", "operation_count"]


def export_c_header(d: dict[str, Any], prefix: str | None = None, *, shaper: str | None = None,
                    shaper_zeta: float = DEFAULT_SHAPER_ZETA, precision_name: str = "float64",
                    coeffs_sha256: str | None = None) -> str:
    """:func:`freqmap.codegen.export_c_header` of ``d`` after :func:`validate_coeffs` (the JSON schema)."""
    validate_coeffs(d)
    return _c.export_c_header(d, prefix, shaper=shaper, shaper_zeta=shaper_zeta, precision_name=precision_name,
                              coeffs_sha256=coeffs_sha256)
