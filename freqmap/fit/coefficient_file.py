"""Versioned coefficient files (``coeffs-1``): build from a fit, validate, save, load, export to C99.

The file is JSON validated against ``freqmap/schemas/coeffs-1.schema.json`` and by explicit checks
(finite numbers, array shapes consistent with the bases, box min < max). Floats are written with repr
precision, so save -> load is exact. Frequencies in Hz, strokes in m, masses in kg.
"""

from __future__ import annotations

import datetime as _dt
import hashlib
import json
import math
import re
from importlib import metadata
from pathlib import Path
from typing import Any

from freqmap.errors import ValidationError
from freqmap.paths import SCHEMAS_DIR

SCHEMA_VERSION = "1.0"
SCHEMA_PATH = SCHEMAS_DIR / "coeffs-1.schema.json"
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


def sha256_file(path: str | Path) -> str:
    """Hex sha256 of a file's bytes."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def _stats(s) -> dict[str, Any]:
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
    """
    from freqmap import __version__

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
    import jsonschema

    from freqmap.runtime import FrequencyMap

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


def save_coeffs(d: dict[str, Any], path: str | Path) -> Path:
    """Validate and write a coefficient file (floats in repr precision; NaN refused)."""
    validate_coeffs(d)
    path = Path(path)
    path.write_text(json.dumps(d, indent=2, allow_nan=False) + "\n", encoding="utf-8")
    return path


def load_coeffs(path: str | Path) -> dict[str, Any]:
    """Load and validate a coefficient file."""
    try:
        d = json.loads(Path(path).read_text(encoding="utf-8"))
    except OSError as exc:
        raise ValidationError(f"cannot read coefficient file {path}: {exc}") from exc
    except ValueError as exc:
        raise ValidationError(f"coefficient file {path} is not valid JSON: {exc}") from exc
    return validate_coeffs(d)


# ---------------------------------------------------------------------------------------- C export
def _c(v: float) -> str:
    s = f"{float(v):.17g}"
    return s if any(ch in s for ch in ".en") else s + ".0"


def export_c_header(d: dict[str, Any]) -> str:
    """C99 header with the coefficients (``%.17g``), the box and ``freqmap_f1_hz()``.

    ``freqmap_f1_hz`` clamps its inputs to the validity box exactly as
    :meth:`freqmap.runtime.frequency_map.FrequencyMap.lowest_frequency_hz` does, applies eq. 3.23 inside the stored
    jib-stroke interval and floors at ``f_min_hz``; ``*clamped`` is 1 if an input was clamped, 0 if not,
    and -1 (with a NaN result) for a non-finite input, where the Python runtime raises ValueError.
    """
    validate_coeffs(d)
    crane = re.sub(r"[^A-Za-z0-9]", "_", d["crane"]).upper()
    guard = f"FREQMAP_COEFFS_{crane}_H"
    major, minor = d["schema_version"].split(".")
    e1 = d["stage1_basis"]["terms"]
    e2 = d["stage2_basis"]["terms"]
    n1, n2 = len(e1), len(e2)
    box = d["validity_box"]
    order = ("lift_stroke_m", "jib_stroke_m", "tip_mass_kg", "extension_m")
    a_rows = ",\n".join("    {" + ", ".join(_c(v) for v in row) + "}" for row in d["coefficients"])
    ext = d["extension"]
    prov = d["provenance"]
    return f"""/* freqmap coefficient header for crane '{d["crane"]}' -- generated, do not edit.
 * Lowest natural frequency f1 [Hz] (Kovanen 2003, eq. 3.22-3.23):
 *   F = sum_k M_k(m_e) * sum_j a[k][j] * X^ex[j] * Y^ey[j] - k_E * s_E,  m_e = m + m_offset_kg
 * stage-1 basis '{d["stage1_basis"]["name"]}', stage-2 basis '{d["stage2_basis"]["name"]}'.
 * source sha256 {prov["source_sha256"]}, created {prov["created_utc"]}, freqmap {prov["freqmap_version"]}.
 * Inputs: lift_stroke_m [m], jib_stroke_m [m], tip_mass_kg [kg] (gripper + rotator + payload), extension_m [m].
 */
#ifndef {guard}
#define {guard}

#include <math.h>

#define FREQMAP_COEFFS_SCHEMA_VERSION_MAJOR {int(major)}
#define FREQMAP_COEFFS_SCHEMA_VERSION_MINOR {int(minor)}
#define FREQMAP_N_STAGE1 {n1}
#define FREQMAP_N_STAGE2 {n2}

/* validity box, order: lift_stroke_m, jib_stroke_m, tip_mass_kg, extension_m */
static const double freqmap_box_min[4] = {{{", ".join(_c(box[k][0]) for k in order)}}};
static const double freqmap_box_max[4] = {{{", ".join(_c(box[k][1]) for k in order)}}};
static const double freqmap_m_offset_kg = {_c(d["m_offset_kg"])};
static const double freqmap_k_e_hz_per_m = {_c(ext["k_e_hz_per_m"])};
static const double freqmap_ext_jib_stroke_min_m = {_c(ext["jib_stroke_range_m"][0])};
static const double freqmap_ext_jib_stroke_max_m = {_c(ext["jib_stroke_range_m"][1])};
static const double freqmap_f_min_hz = {_c(d["f_min_hz"])};
static const int freqmap_stage1_exp_x[FREQMAP_N_STAGE1] = {{{", ".join(str(int(t["exponents"][0])) for t in e1)}}};
static const int freqmap_stage1_exp_y[FREQMAP_N_STAGE1] = {{{", ".join(str(int(t["exponents"][1])) for t in e1)}}};
static const double freqmap_stage2_exp[FREQMAP_N_STAGE2] = {{{", ".join(_c(t["exponents"][0]) for t in e2)}}};
/* matrix a (eq. 3.20), n_stage2 x n_stage1 */
static const double freqmap_a[FREQMAP_N_STAGE2][FREQMAP_N_STAGE1] = {{
{a_rows}
}};

static inline double freqmap_ipow_(double x, int n)
{{
    double p = 1.0;
    for (int i = 0; i < n; ++i) p *= x;
    return p;
}}

static inline double freqmap_f1_hz(double lift_stroke_m, double jib_stroke_m, double tip_mass_kg,
                                   double extension_m, int *clamped)
{{
    double v[4] = {{lift_stroke_m, jib_stroke_m, tip_mass_kg, extension_m}};
    int c = 0;
    for (int i = 0; i < 4; ++i) {{
        if (!isfinite(v[i])) {{
            if (clamped) *clamped = -1;
            return NAN;
        }}
        if (v[i] < freqmap_box_min[i]) {{ v[i] = freqmap_box_min[i]; c = 1; }}
        else if (v[i] > freqmap_box_max[i]) {{ v[i] = freqmap_box_max[i]; c = 1; }}
    }}
    double p[FREQMAP_N_STAGE1];
    for (int j = 0; j < FREQMAP_N_STAGE1; ++j)  /* eq. 3.16 */
        p[j] = freqmap_ipow_(v[0], freqmap_stage1_exp_x[j]) * freqmap_ipow_(v[1], freqmap_stage1_exp_y[j]);
    double me = v[2] + freqmap_m_offset_kg;
    double f = 0.0;
    for (int k = 0; k < FREQMAP_N_STAGE2; ++k) {{  /* eq. 3.22 */
        double s = 0.0;
        for (int j = 0; j < FREQMAP_N_STAGE1; ++j) s += freqmap_a[k][j] * p[j];
        f += pow(me, freqmap_stage2_exp[k]) * s;
    }}
    if (v[1] >= freqmap_ext_jib_stroke_min_m && v[1] <= freqmap_ext_jib_stroke_max_m)
        f -= freqmap_k_e_hz_per_m * v[3];  /* eq. 3.23 */
    if (!(f > freqmap_f_min_hz)) f = freqmap_f_min_hz;
    if (clamped) *clamped = c;
    return f;
}}

#endif /* {guard} */
"""
