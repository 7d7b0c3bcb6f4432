"""Versioned coefficient files (``coeffs-1``): build from a fit, validate, save, load.

The file is JSON validated against ``freqmap/schemas/coeffs-1.schema.json`` and by explicit checks
(finite numbers, array shapes consistent with the bases, box min < max, plausibility bounds;
:mod:`freqmap.fit.validation`, :mod:`freqmap.runtime.bounds`).
Floats are written with repr precision, so save -> load is exact. Frequencies in Hz, strokes in m, masses
in kg. The C99 export is :mod:`freqmap.fit.c_header`.
"""

from __future__ import annotations

import datetime as _dt
import math
from importlib import metadata
from pathlib import Path
from typing import Any

from freqmap import __version__
from freqmap._checks import parse_json_text
from freqmap._io import atomic_write_json, sha256_file
from freqmap.errors import ValidationError
from freqmap.fit.c_header import export_c_header
from freqmap.fit.validation import SCHEMA_PATH, SCHEMA_VERSION, validate_coeffs
from freqmap.runtime.bounds import F_MAX_HZ_DEFAULT

__all__ = [
    "INPUTS",
    "coeffs_from_fit",
    "save_coeffs",
    "load_coeffs",
    # defined in freqmap._io, freqmap.fit.validation and freqmap.fit.c_header; importable here as before
    "sha256_file",
    "validate_coeffs",
    "export_c_header",
    "SCHEMA_PATH",
    "SCHEMA_VERSION",
]

#: The inputs of the map as the file describes them.
INPUTS = [
    {"name": "lift_stroke_m", "unit": "m", "symbol": "X", "description": "lift cylinder stroke"},
    {"name": "jib_stroke_m", "unit": "m", "symbol": "Y", "description": "jib cylinder stroke"},
    {"name": "tip_mass_kg", "unit": "kg", "symbol": "m", "description": "total tip mass: gripper + rotator + payload"},
    {"name": "extension_m", "unit": "m", "symbol": "s_E", "description": "extension cylinder stroke"},
]


def _version(dist: str) -> str | None:
    try:
        return metadata.version(dist)  # never import exudyn itself
    except metadata.PackageNotFoundError:
        return None


def _stats(s) -> dict[str, Any]:
    # count, min, max and RMS only (not the mean): the file format predates the shared ErrorStats
    return {"count": s.count, "min_hz": _num(s.min_hz), "max_hz": _num(s.max_hz), "rms_hz": _num(s.rms_hz)}


def _num(v: float) -> float | None:
    return float(v) if math.isfinite(v) else None


def _errors(diag) -> dict[str, Any]:
    return {
        "convention": "residual = fitted - simulated [Hz]",
        "overall": _stats(diag.overall),
        "per_mass": [
            {"tip_mass_kg": p.tip_mass_kg, **_stats(p.stats), "cv_rms_hz": _num(p.cv_rms_hz),
             "cv_max_abs_hz": _num(p.cv_max_abs_hz)}
            for p in diag.per_mass
        ],
        "cv_rms_hz": _num(diag.cv_rms_hz),
        "cv_note": diag.cv_note,
        "extension": _stats(diag.extension),
    }


def coeffs_from_fit(fit, *, source_sha256: str, source_name: str | None = None) -> dict[str, Any]:
    """Coefficient-file dictionary from a :class:`freqmap.fit.surface.SurfaceFit`.

    Parameters
    ----------
    fit : freqmap.fit.surface.SurfaceFit
        The fitted surface.
    source_sha256 : str
        sha256 of the eigendata file (or table bytes) the fit used.
    source_name : str, optional
        Human-readable name of the source.

    Returns
    -------
    dict
        The validated coefficient-file dictionary (``provenance.created_utc`` is the current UTC time).
    """
    errors = _errors(fit.diagnostics)
    errors["excluded_status_rows"] = fit.n_excluded_status
    errors["excluded_glitch_points"] = fit.n_excluded_glitches
    errors["before_glitch_exclusion"] = (
        None if fit.diagnostics_before_exclusion is None else _errors(fit.diagnostics_before_exclusion)
    )
    d = {
        "schema_version": SCHEMA_VERSION,
        "crane": fit.crane,
        "inputs": INPUTS,
        "output": {"name": "f1_hz", "unit": "Hz"},
        "validity_box": {k: [float(lo), float(hi)] for k, (lo, hi) in fit.box.items()},
        "stage1_basis": fit.stage1.to_dict(),
        "stage2_basis": fit.stage2.to_dict(),
        "coefficients": [[float(v) for v in row] for row in fit.a],  # matrix a, eq. 3.20
        "m_offset_kg": fit.m_offset_kg,
        "extension": {
            "k_e_hz_per_m": fit.k_e_hz_per_m,  # eq. 3.23
            "source": fit.k_e_source,
            "jib_stroke_range_m": list(fit.extension_jib_stroke_range_m),
        },
        "f_min_hz": fit.f_min_hz,
        "f_max_hz": F_MAX_HZ_DEFAULT,  # upper end of the result band (schema 1.1), see freqmap.runtime.bounds
        "fit_errors": errors,
        "glitches": [dict(g.__dict__) for g in fit.glitches],
        "provenance": {
            "freqmap_version": __version__,
            "exudyn_version": _version("exudyn"),
            "source_sha256": source_sha256,
            "source_name": source_name,
            "created_utc": _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%dT%H:%M:%SZ"),
            "stage1_basis": fit.stage1.name,
            "stage2_basis": fit.stage2.name,
            "options": fit.options,
        },
    }
    return validate_coeffs(d)


def save_coeffs(d: dict[str, Any], path: str | Path) -> Path:
    """Validate and write a coefficient file atomically (floats in repr precision; NaN refused)."""
    validate_coeffs(d)
    return atomic_write_json(Path(path), d)


def load_coeffs(path: str | Path) -> dict[str, Any]:
    """Load and validate a coefficient file."""
    try:
        text = Path(path).read_text(encoding="utf-8")
    except OSError as exc:
        raise ValidationError(f"cannot read coefficient file {path}: {exc}") from exc
    except ValueError as exc:  # invalid UTF-8
        raise ValidationError(f"coefficient file {path} is not valid UTF-8 text: {exc}") from exc
    return validate_coeffs(parse_json_text(text, f"coefficient file {path}"))
