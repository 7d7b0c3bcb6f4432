"""Versioned coefficient files (``coeffs-2``; ``coeffs-1`` still loads): build from fits, validate, save, load.

A schema-2.0 file holds one map per mode family (``maps.vertical``: the thesis's f1, luffing plane, required;
``maps.lateral``: the slew sway of the 3D model, optional; layout in :mod:`freqmap.runtime.coeffs_format`).
:func:`map_section` is the one way to read one map's fields flat (``validity_box``, ``coefficients``, ...);
version-1 files are upgraded on load. The file is JSON validated against
``freqmap/schemas/coeffs-2.schema.json`` (``coeffs-1.schema.json`` for version-1 files) and by explicit checks
(finite numbers, array shapes consistent with the bases, box min < max, plausibility bounds;
:mod:`freqmap.fit.validation`, :mod:`freqmap.runtime.bounds`).
Floats are written with repr precision, so save -> load is exact. Frequencies in Hz, strokes in m, masses
in kg. The C99 export is :mod:`freqmap.fit.c_header`.
"""

from __future__ import annotations

import datetime as _dt
import json
import math
import re
from collections.abc import Mapping
from importlib import metadata
from pathlib import Path
from typing import Any

from freqmap import __version__
from freqmap._checks import parse_json_text
from freqmap._io import atomic_write_text, sha256_file
from freqmap.errors import UnknownNameError, ValidationError
from freqmap.fit.c_header import export_c_header
from freqmap.fit.poly import INPUT_ORDER
from freqmap.fit.validation import SCHEMA_PATH, SCHEMA_VERSION, validate_coeffs
from freqmap.provenance import record as provenance_record
from freqmap.runtime.bounds import F_MAX_HZ_DEFAULT
from freqmap.runtime.coeffs_format import FAMILIES, OUTPUT_NAMES, families, map_section, upgrade_coeffs
from freqmap.runtime.coeffs_limits import check_coeffs_file

__all__ = [
    "FAMILIES",
    "INPUTS",
    "coeffs_from_fit",
    "coeffs_from_fits",
    "families",
    "map_section",
    "upgrade_coeffs",
    "save_coeffs",
    "load_coeffs",
    # defined in freqmap._io, freqmap.fit.validation, freqmap.fit.c_header and freqmap.runtime.coeffs_format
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


def _poly_body(fit, family: str) -> dict[str, Any]:
    """One polynomial map's BODY from a :class:`freqmap.fit.map_fit.PolyMapFit` (evaluation form:
    :mod:`freqmap.runtime.polynomial_map`)."""
    p = fit.poly
    return {
        "output": {"name": OUTPUT_NAMES[family], "unit": "Hz", "family": family},
        "form": "polynomial",
        "validity_box": {k: [float(lo), float(hi)] for k, (lo, hi) in fit.box.items()},
        "polynomial": {
            "name": p.basis.name, "target": p.basis.target, "mass_transform": p.basis.mass_transform,
            "m_offset_kg": float(p.m_offset_kg), "variables": list(INPUT_ORDER),
            "center": [float(v) for v in p.center], "half_range": [float(v) for v in p.half_range],
            "exponents": [[int(v) for v in e] for e in p.exponents],
            "coefficients": [float(v) for v in p.coefficients],
        },
        "extension": {"jib_stroke_range_m": [float(v) for v in fit.extension_jib_stroke_range_m],
                      "source": "fitted variable"},
        "f_min_hz": fit.f_min_hz,
        "f_max_hz": F_MAX_HZ_DEFAULT,
        "fit_errors": {"convention": "residual = fitted - simulated [Hz] (training rows: grid and refinement)",
                       "overall": _stats(fit.overall), "extension": _stats(fit.extension),
                       "cv_rms_hz": _num(fit.cv_rms_hz),
                       "cv_note": "k-fold cross validation of the chosen basis (see basis_selection)"},
        "glitches": [],
    }


def _map_body(fit, family: str) -> dict[str, Any]:
    """One map's BODY (``maps.<family>``) from a :class:`freqmap.fit.surface.SurfaceFit` or
    :class:`freqmap.fit.map_fit.PolyMapFit`."""
    if hasattr(fit, "poly"):
        return _poly_body(fit, family)
    errors = _errors(fit.diagnostics)
    errors["excluded_status_rows"] = fit.n_excluded_status
    errors["excluded_glitch_points"] = fit.n_excluded_glitches
    errors["before_glitch_exclusion"] = (
        None if fit.diagnostics_before_exclusion is None else _errors(fit.diagnostics_before_exclusion)
    )
    return {
        "output": {"name": OUTPUT_NAMES[family], "unit": "Hz", "family": family},
        "form": "two-stage",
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
        "f_max_hz": F_MAX_HZ_DEFAULT,  # upper end of the result band, see freqmap.runtime.bounds
        "fit_errors": errors,
        "glitches": [dict(g.__dict__) for g in fit.glitches],
    }


def _check_fits(fits: Mapping[str, Any]) -> str:
    """The families are known and include "vertical", and every fit is of one crane; returns that crane."""
    if not isinstance(fits, Mapping) or "vertical" not in fits:
        raise ValidationError(f"fits: expected a mapping {{family: SurfaceFit}} with a 'vertical' fit, got "
                              f"{list(fits) if isinstance(fits, Mapping) else type(fits).__name__}")
    unknown = [f for f in fits if f not in FAMILIES]
    if unknown:
        raise UnknownNameError(f"fits: unknown family {unknown[0]!r}; valid: {', '.join(FAMILIES)}")
    cranes = {f: fit.crane for f, fit in fits.items()}
    if len(set(cranes.values())) != 1:
        raise ValidationError(f"fits: the maps of one file are of one crane, got {cranes}")
    return cranes["vertical"]


def coeffs_from_fits(fits: Mapping[str, Any], *, source_sha256: str, source_name: str | None = None,
                     model: Mapping[str, Any] | None = None,
                     inputs: Mapping[str, str | Path | None] | None = None) -> dict[str, Any]:
    """Schema-3.0 coefficient-file dictionary with one map per mode family (two-stage or polynomial form).

    Parameters
    ----------
    fits : Mapping[str, freqmap.fit.surface.SurfaceFit]
        ``{"vertical": fit}`` or ``{"vertical": fit_v, "lateral": fit_l}`` (:data:`FAMILIES`), all of one
        crane, each fitted with :func:`freqmap.fit.fit_surface` (eq. 3.14-3.23) or :func:`freqmap.fit.fit_map`
        (a :class:`freqmap.fit.map_fit.PolyMapFit`) to that family's frequency.
    source_sha256 : str
        sha256 of the eigendata file (or table bytes) the fits used.
    source_name : str, optional
        Human-readable name of the source.
    model : Mapping, optional
        ``{"dimension": "planar" | "3d", "slew_angle_deg": float | None}``: the crane model of the sweep and
        the slew angle [deg] it was made at (0 = slew rack at mid stroke, the softest). Default planar,
        no slew angle; a lateral map needs ``"3d"`` and a slew angle.
    inputs : Mapping, optional
        Input files by role (``eigendata``, ``variant``, ``spec``): their sha256 go into ``provenance.inputs``
        with the code version and the command line (:func:`freqmap.provenance.record`). Writers of files pass
        it; without it (an in-memory fit) the provenance holds no command line.

    Returns
    -------
    dict
        The validated dictionary (``provenance.created_utc`` is the current UTC time; ``provenance.options``
        and the bases named there are the vertical fit's, ``provenance.map_options`` holds each map's options).
        One map's fields are ``d["maps"][family]``, or flat through :func:`map_section`.
    """
    crane = _check_fits(fits)
    v = fits["vertical"]
    mdl = {"dimension": "planar", "slew_angle_deg": None} if model is None else dict(model)
    d = {
        "schema_version": SCHEMA_VERSION,
        "crane": crane,
        "inputs": INPUTS,
        "model": mdl,
        "maps": {f: _map_body(fits[f], f) for f in FAMILIES if f in fits},
        "provenance": {
            # the record of the files a writer passes (an in-memory fit has none: no clock, no command line)
            **(provenance_record(inputs) if inputs is not None else {}),
            "freqmap_version": __version__,
            "exudyn_version": _version("exudyn"),
            "source_sha256": source_sha256,
            "source_name": source_name,
            "created_utc": _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%dT%H:%M:%SZ"),
            "stage1_basis": v.stage1.name if hasattr(v, "stage1") else None,
            "stage2_basis": v.stage2.name if hasattr(v, "stage2") else None,
            "basis": v.poly.basis.name if hasattr(v, "poly") else "thesis",
            "options": v.options,
            "map_options": {f: fits[f].options for f in FAMILIES if f in fits},
        },
    }
    return validate_coeffs(d)


def coeffs_from_fit(fit, *, source_sha256: str, source_name: str | None = None,
                    model: Mapping[str, Any] | None = None,
                    inputs: Mapping[str, str | Path | None] | None = None) -> dict[str, Any]:
    """Coefficient-file dictionary (schema 2.0) with the one vertical map of ``fit``.

    ``coeffs_from_fits({"vertical": fit}, ...)``; see :func:`coeffs_from_fits` for the parameters.
    """
    return coeffs_from_fits({"vertical": fit}, source_sha256=source_sha256, source_name=source_name, model=model,
                            inputs=inputs)


#: A JSON list of numbers only (no nested list or object): written on one line.
_NUMBER_LIST = re.compile(r"\[\s*(-?[0-9][-+0-9.eE]*(?:,\s*-?[0-9][-+0-9.eE]*)*)\s*\]")


#: A list whose items are one-line number lists, one per line (the exponents): written on one line.
_LIST_OF_LISTS = re.compile(r"\[\n\s*(\[[-+0-9.eE, ]*\](?:,\n\s*\[[-+0-9.eE, ]*\])*)\n\s*\]")


def coeffs_text(d: dict[str, Any]) -> str:
    """The file text of a validated dictionary: indented JSON with every list of numbers on one line (a
    70-term map's exponents and coefficients stay a few kB, not one line per number); floats in repr precision."""
    text = json.dumps(d, indent=1, allow_nan=False)
    def one_line(mt: re.Match) -> str:  # only lists json.dumps broke over lines (never text inside a string)
        if "\n" not in mt.group(0):
            return mt.group(0)
        return "[" + ", ".join(v.strip() for v in mt.group(1).split(",")) + "]"

    text = _NUMBER_LIST.sub(one_line, text)
    return _LIST_OF_LISTS.sub(lambda mt: "[" + ", ".join(v.strip() for v in mt.group(1).split(",\n")) + "]", text) + "\n"


def save_coeffs(d: dict[str, Any], path: str | Path) -> Path:
    """Validate and write a coefficient file atomically (floats in repr precision; NaN refused).

    A version-1 dictionary is written upgraded to 2.0; new files are 3.0. Text: :func:`coeffs_text`.
    """
    return atomic_write_text(Path(path), coeffs_text(validate_coeffs(d)))


def load_coeffs(path: str | Path) -> dict[str, Any]:
    """Load and validate a coefficient file (schema 1.x or 2.x); returns the version-2.0 dictionary.

    A version-1 file is upgraded (:func:`freqmap.runtime.coeffs_format.upgrade_coeffs`: its map becomes
    ``maps.vertical``, numbers unchanged). Read one map's fields with :func:`map_section`.
    """
    check_coeffs_file(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except OSError as exc:
        raise ValidationError(f"cannot read coefficient file {path}: {exc}") from exc
    except ValueError as exc:  # invalid UTF-8
        raise ValidationError(f"coefficient file {path} is not valid UTF-8 text: {exc}") from exc
    return validate_coeffs(parse_json_text(text, f"coefficient file {path}"))
