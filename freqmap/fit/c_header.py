"""Export a coefficient file as a C99 header: the coefficients, the validity box and ``<prefix>_f1_hz()``.

The header is what goes onto a controller programmed in C. ``<prefix>_f1_hz`` is
:meth:`freqmap.runtime.FrequencyMap.lowest_frequency_hz` in C: the same clamping to the validity box, the
same eq. 3.22 sum, eq. 3.23 inside the stored jib-stroke interval and the band ``[f_min_hz, f_max_hz]``.
Floats are printed with ``%.17g``, so the C constants are the file's doubles exactly.

A schema-2 file with a lateral map (3D crane model) also gets ``<prefix>_f_lateral_hz()``: the same
computation on its own constants ``<prefix>_lat_*`` (macros ``<PREFIX>_LAT_*``), i.e.
``FrequencyMap(d, family="lateral").lowest_frequency_hz``; ``<prefix>_f1_hz`` stays the vertical map, so
firmware written for a version-1 header compiles unchanged.

With ``shaper=`` (``freqmap export --format c-header --shaper zvd``) the header also carries the command
filter chosen for the crane (``freqmap tune``): the input shaper's amplitudes and phase offsets, the very
numbers of :func:`freqmap.runtime.shaper_impulses` and :class:`freqmap.runtime.InputShaper`, the design
damping ratio and ``<prefix>_shaper_buffer_samples(h)``, with the per-sample rule of the ring buffer in the
comment above them (a port of ``InputShaper.step_omega``).

Every identifier the header defines starts with a prefix (default: the crane name made a C identifier,
``tj71f72-calibrated`` -> ``tj71f72_calibrated``; macros in upper case), so the headers of two cranes can be
included in one firmware. Text from the file that goes into the opening comment is reduced to printable
ASCII without ``/*`` or ``*/``: a crane or basis name cannot close the comment and inject code (the crane
name is also restricted to ``[A-Za-z0-9_.-]`` by the validation).
"""

from __future__ import annotations

import math
import re
from typing import Any

from freqmap._checks import check_range
from freqmap.errors import ValidationError
from freqmap.fit.validation import validate_coeffs
from freqmap.runtime import DEFAULT_SHAPER_ZETA, SHAPER_ZETA_RANGE, SHAPERS, FrequencyMap, shaper_impulses
from freqmap.runtime.coeffs_format import families, map_section

__all__ = ["C_PREFIX_PATTERN", "SHAPER_MAX_OMEGA_H", "default_prefix", "export_c_header", "operation_count"]

#: A prefix for the generated identifiers: a C identifier of at most 40 characters that does not start with
#: an underscore (identifiers starting with ``__`` or ``_`` + capital are reserved to the implementation).
C_PREFIX_PATTERN = r"[A-Za-z][A-Za-z0-9_]{0,39}"
_PREFIX = re.compile(C_PREFIX_PATTERN)

#: Inputs in the order of ``<prefix>_box_min`` / ``<prefix>_box_max`` and of ``<prefix>_f1_hz``'s arguments.
_ORDER = ("lift_stroke_m", "jib_stroke_m", "tip_mass_kg", "extension_m")

# The evaluation: fixed C text, independent of the coefficients (they are the static arrays above it).
# @q@ / @Q@: the prefix of the map's constants / macros (<prefix>, or <prefix>_lat for the lateral map),
# @fn@: the function's name (<prefix>_f1_hz, <prefix>_f_lateral_hz).
_IPOW = """static inline double @p@_ipow_(double x, int n)
{
    double p = 1.0;
    for (int i = 0; i < n; ++i) p *= x;
    return p;
}
"""
_F1_FUNCTION = """
static inline double @fn@(double lift_stroke_m, double jib_stroke_m, double tip_mass_kg,
                                   double extension_m, int *clamped)
{
    double v[4] = {lift_stroke_m, jib_stroke_m, tip_mass_kg, extension_m};
    int c = 0;
    for (int i = 0; i < 4; ++i) {
        if (!isfinite(v[i])) {
            if (clamped) *clamped = -1;
            return NAN;
        }
        if (v[i] < @q@_box_min[i]) { v[i] = @q@_box_min[i]; c = 1; }
        else if (v[i] > @q@_box_max[i]) { v[i] = @q@_box_max[i]; c = 1; }
    }
    double p[@Q@_N_STAGE1];
    for (int j = 0; j < @Q@_N_STAGE1; ++j)  /* eq. 3.16 */
        p[j] = @p@_ipow_(v[0], @q@_stage1_exp_x[j]) * @p@_ipow_(v[1], @q@_stage1_exp_y[j]);
    double me = v[2] + @q@_m_offset_kg;
    double f = 0.0;
    for (int k = 0; k < @Q@_N_STAGE2; ++k) {  /* eq. 3.22 */
        double s = 0.0;
        for (int j = 0; j < @Q@_N_STAGE1; ++j) s += @q@_a[k][j] * p[j];
        f += pow(me, @q@_stage2_exp[k]) * s;
    }
    if (v[1] >= @q@_ext_jib_stroke_min_m && v[1] <= @q@_ext_jib_stroke_max_m)
        f -= @q@_k_e_hz_per_m * v[3];  /* eq. 3.23 */
    else if (v[3] != 0.0)
        c = 1;  /* extended where the workspace rule allows none: the s_E = 0 value, flagged */
    if (!(f > @q@_f_min_hz)) f = @q@_f_min_hz;  /* NaN included */
    if (f > @q@_f_max_hz) f = @q@_f_max_hz;
    if (clamped) *clamped = c;
    return f;
}
"""


# The polynomial form (schema 3, freqmap.runtime.polynomial_map): u_i = (t_i - center_i) / half_range_i,
# z = sum_k c_k prod_i u_i^e_ki, f = z or z^-1/2. @mass@: the mass transform of t_2, @out@: the output.
_POLY_FUNCTION = """
static inline double @fn@(double lift_stroke_m, double jib_stroke_m, double tip_mass_kg,
                                   double extension_m, int *clamped)
{
    double v[4] = {lift_stroke_m, jib_stroke_m, tip_mass_kg, extension_m};
    int c = 0;
    for (int i = 0; i < 4; ++i) {
        if (!isfinite(v[i])) {
            if (clamped) *clamped = -1;
            return NAN;
        }
        if (v[i] < @q@_box_min[i]) { v[i] = @q@_box_min[i]; c = 1; }
        else if (v[i] > @q@_box_max[i]) { v[i] = @q@_box_max[i]; c = 1; }
    }
    if (!(v[1] >= @q@_ext_jib_stroke_min_m && v[1] <= @q@_ext_jib_stroke_max_m)) {
        if (v[3] != 0.0) c = 1;  /* extended where the workspace rule allows none: the s_E = 0 value, flagged */
        v[3] = 0.0;
    }
    double t[4] = {v[0], v[1], @mass@, v[3]};
    double pw[4][@Q@_MAX_DEGREE + 1];
    for (int i = 0; i < 4; ++i) {
        double u = (t[i] - @q@_center[i]) / @q@_half_range[i];
        pw[i][0] = 1.0;
        for (int d = 1; d <= @Q@_MAX_DEGREE; ++d) pw[i][d] = pw[i][d - 1] * u;
    }
    double z = 0.0;
    for (int k = 0; k < @Q@_N_TERMS; ++k)
        z += @q@_coef[k] * pw[0][@q@_exp[k][0]] * pw[1][@q@_exp[k][1]] * pw[2][@q@_exp[k][2]] * pw[3][@q@_exp[k][3]];
    double f = @out@;
    if (!(f > @q@_f_min_hz)) f = @q@_f_min_hz;  /* NaN included */
    if (f > @q@_f_max_hz) f = @q@_f_max_hz;
    if (clamped) *clamped = c;
    return f;
}
"""


def operation_count(sec: dict[str, Any]) -> dict[str, int]:
    """Floating-point operations of one call of a map's C function (after the 8 box comparisons).

    ``mul`` multiplications and divisions, ``add`` additions and subtractions, ``pow`` calls of pow() or
    sqrt(). Two-stage: the stage-1 monomials by integer powers, one dot product per stage-2 term (eq. 3.22);
    polynomial: 4 normalisations, the power tables and 5 multiplications and one addition per term.
    """
    if sec.get("form", "two-stage") == "polynomial":
        p = sec["polynomial"]
        n, dmax = len(p["exponents"]), max(max(e) for e in p["exponents"])
        inv = p["mass_transform"] == "inverse_sqrt"
        out = p["target"] == "inverse_square"
        return {"mul": 4 + 4 * dmax + 4 * n + int(inv) + int(out), "add": 4 + n + int(inv),
                "pow": int(inv) + int(out)}
    e1 = [t["exponents"] for t in sec["stage1_basis"]["terms"]]
    n1, n2 = len(e1), len(sec["stage2_basis"]["terms"])
    return {"mul": sum(int(ex) + int(ey) for ex, ey in e1) + n1 + n2 * (n1 + 1) + 1,
            "add": n2 * (n1 + 1) + 2, "pow": n2}


#: omega h above which InputShaper (and the C rule) designs at the ceiling 0.5 / h (its default max_omega_h).
SHAPER_MAX_OMEGA_H = 0.5

# The command filter: comment with the runtime rule, constants, and the ring-buffer size (fixed text).
_SHAPER = """
/* Command filter: input shaper '@kind@' designed AT f1 for the mode's damping ratio @p@_shaper_zeta
 * (freqmap.runtime.shaper_impulses('@kind@', zeta); impulse i has amplitude @p@_shaper_amplitudes[i], sum 1,
 * and phase offset @p@_shaper_phases_rad[i] = 2 pi t_i / T_d, t_i / T_d in @p@_shaper_times_periods[i]).
 * Rule per sample k (freqmap.runtime.InputShaper.step_omega, sample time h [s]), for each joystick channel:
 *   f1_k = @p@_f1_hz(X, Y, m, s_E, &clamped), omega_k = 2 pi f1_k [rad/s], limited to
 *          [2 pi @p@_f_min_hz, @p@_shaper_max_omega_h / h];
 *   tau_k = tau_(k-1) + omega_k * @p@_shaper_damped_ratio * h   [rad], the phase of the damped mode;
 *   store (u_k, tau_k) in a ring buffer of @p@_shaper_buffer_samples(h) slots (allocate it once);
 *   y_k = sum_i A_i * u(tau_k - theta_i): impulse 0 is u_k itself; for i > 0, u(.) is linear between the
 *         two stored samples j, j+1 with tau_j <= tau_k - theta_i < tau_(j+1). Keep one read index j per
 *         impulse: it only moves forward (tau increases), so a change of f1 never replays an older input
 *         nor skips a newer one (no step or spike in y).
 *   When tau_k exceeds 1e6 rad, subtract it from every stored tau and from tau_k (keeps the digits).
 * Start at rest at u0: every stored u = u0, stored tau_j = -(n - 1 - j) * (theta_max + 1) for j = 0..n-1
 * (spaced wider than the shaper, so any read lands inside the history), tau = 0, read indices at n - 2.
 */
#define @P@_SHAPER_N @n@
#define @P@_SHAPER_NAME "@kind@"
static const double @p@_shaper_zeta = @zeta@;
static const double @p@_shaper_damped_ratio = @damped@;  /* sqrt(1 - zeta^2) = omega_d / omega */
static const double @p@_shaper_max_omega_h = @max_omega_h@;
static const double @p@_shaper_amplitudes[@P@_SHAPER_N] = {@amps@};
static const double @p@_shaper_phases_rad[@P@_SHAPER_N] = {@phases@};
static const double @p@_shaper_times_periods[@P@_SHAPER_N] = {@times@};

/* Ring-buffer length [samples] for sample time h [s]: the longest delay at f_min_hz, plus 3. */
static inline long @p@_shaper_buffer_samples(double h)
{
    double span = @p@_shaper_phases_rad[@P@_SHAPER_N - 1]
                  / (@two_pi@ * @p@_f_min_hz * @p@_shaper_damped_ratio * h);
    return (long)ceil(span) + 3;
}
"""


# The slew channel's ring buffer (a file with a lateral map): sized for the lateral map's f_min_hz.
_LAT_SHAPER = """
/* Slew channel (lateral map): the same rule with f_k = @p@_f_lateral_hz(X, Y, m, s_E, &clamped), omega_k
 * limited to [2 pi @p@_lat_f_min_hz, @p@_shaper_max_omega_h / h], and a ring buffer of
 * @p@_lat_shaper_buffer_samples(h) slots (the longest delay at the lateral map's f_min_hz, plus 3). */
static inline long @p@_lat_shaper_buffer_samples(double h)
{
    double span = @p@_shaper_phases_rad[@P@_SHAPER_N - 1]
                  / (@two_pi@ * @p@_lat_f_min_hz * @p@_shaper_damped_ratio * h);
    return (long)ceil(span) + 3;
}
"""


def _shaper_block(kind: str, zeta: float, lateral: bool = False) -> str:
    """The shaper's constants and rule (``_SHAPER``) for ``kind`` designed at damping ratio ``zeta``."""
    if kind not in SHAPERS:
        raise ValidationError(f"shaper: {kind!r} is not one of {', '.join(SHAPERS)}")
    z = check_range("shaper_zeta", zeta, *SHAPER_ZETA_RANGE, why="design damping ratio of the shaped mode")
    amps, times = shaper_impulses(kind, z)
    two_pi = 2.0 * math.pi
    fields = {"kind": kind, "n": str(len(amps)), "zeta": _c(z), "damped": _c(math.sqrt(1.0 - z ** 2)),
              "max_omega_h": _c(SHAPER_MAX_OMEGA_H), "two_pi": _c(two_pi),
              "amps": ", ".join(_c(a) for a in amps), "phases": ", ".join(_c(two_pi * t) for t in times),
              "times": ", ".join(_c(t) for t in times)}
    text = _SHAPER + (_LAT_SHAPER if lateral else "")
    for k, v in fields.items():
        text = text.replace(f"@{k}@", v)
    return text


def _c(v: float) -> str:
    """A C double literal that reads back as the same double (``%.17g``, with ``.0`` added to integers)."""
    s = f"{float(v):.17g}"
    return s if any(ch in s for ch in ".en") else s + ".0"


def _safe(text: Any, limit: int = 80) -> str:
    """``text`` for a C comment: printable ASCII only, no ``/*`` or ``*/``, at most ``limit`` characters."""
    t = "".join(ch if " " <= ch <= "~" else "?" for ch in str(text))
    while "*/" in t or "/*" in t:
        t = t.replace("*/", "*_").replace("/*", "_*")
    return t[:limit]


def default_prefix(crane: str) -> str:
    """The crane name as a C identifier: lower case, other characters ``_``, ``c_`` before a leading digit."""
    p = re.sub(r"[^a-z0-9_]", "_", crane.lower()).strip("_") or "crane"
    return ("c_" + p if not p[0].isalpha() else p)[:40]


def _basis_text(sec: dict[str, Any]) -> str:
    """One map's form in words for the comment, with its operation count."""
    ops = operation_count(sec)
    count = f"per call {ops['mul']} mul/div, {ops['add']} add, {ops['pow']} pow/sqrt (+ 8 comparisons)"
    if sec.get("form", "two-stage") == "polynomial":
        p = sec["polynomial"]
        return (f"polynomial basis '{_safe(p['name'])}' ({len(p['exponents'])} terms, target {p['target']}, mass "
                f"transform {p['mass_transform']}); {count}")
    return (f"stage-1 basis '{_safe(sec['stage1_basis']['name'])}', stage-2 basis "
            f"'{_safe(sec['stage2_basis']['name'])}'; {count}")


_FORMULA = {"two-stage": """ *   F = sum_k M_k(m_e) * sum_j a[k][j] * X^ex[j] * Y^ey[j] - k_E * s_E,  m_e = m + m_offset_kg
 *   f1 = min(max(F, f_min_hz), f_max_hz)""",
            "polynomial": """ *   u_i = (t_i - center_i) / half_range_i, t = (X, Y, T(m), s_E), T(m) = m or (m + m_offset_kg)^-1/2
 *   z = sum_k coef[k] * prod_i u_i^exp[k][i];  F = z or z^-1/2;  f1 = min(max(F, f_min_hz), f_max_hz)"""}


def _comment(d: dict[str, Any], prefix: str, shaper: str | None = None) -> str:
    """The header's opening comment: what the functions compute and where the numbers come from."""
    prov = d["provenance"]
    v = map_section(d, "vertical")
    filt = "" if shaper is None else f" * Command filter: input shaper '{shaper}' (constants {prefix}_shaper_*, rule below).\n"
    lat = ""
    if "lateral" in families(d):
        sl = map_section(d, "lateral")
        lat = (f" * Lateral (slew sway) frequency [Hz], the same formula with its own constants {prefix}_lat_*:\n"
               f" *   call {prefix}_f_lateral_hz(X, Y, m, s_E, &clamped); made at slew angle "
               f"{_safe(d['model']['slew_angle_deg'])} deg (no input),\n *   {_basis_text(sl)}.\n")
    return f"""/* freqmap coefficient header for crane '{_safe(d["crane"])}' -- generated, do not edit.
 * Lowest natural frequency f1 [Hz] of the vertical (luffing-plane) mode ({"Kovanen 2003, eq. 3.22-3.23" if v.get("form", "two-stage") == "two-stage" else "polynomial map, freqmap.runtime.polynomial_map"}):
{_FORMULA[v.get("form", "two-stage")]};  call {prefix}_f1_hz(X, Y, m, s_E, &clamped)
 * {_basis_text(v)}.
{lat} * source sha256 {_safe(prov["source_sha256"])}, created {_safe(prov["created_utc"])}, freqmap {_safe(prov["freqmap_version"])}.
 * Inputs: lift_stroke_m [m], jib_stroke_m [m], tip_mass_kg [kg] (gripper + rotator + payload), extension_m [m].
{filt} */
"""


def _constants(sec: dict[str, Any], f_max_hz: float, what: str) -> str:
    """One map's ``#define``s and ``static const`` arrays (names ``@q@_...``, ``@Q@_...``): sizes, box,
    offset, k_E, f_min, f_max, exponents, matrix a."""
    e1 = sec["stage1_basis"]["terms"]
    e2 = sec["stage2_basis"]["terms"]
    box = sec["validity_box"]
    ext = sec["extension"]
    a_rows = ",\n".join("    {" + ", ".join(_c(v) for v in row) + "}" for row in sec["coefficients"])
    return f"""/* {what} */
#define @Q@_N_STAGE1 {len(e1)}
#define @Q@_N_STAGE2 {len(e2)}

/* validity box, order: lift_stroke_m, jib_stroke_m, tip_mass_kg, extension_m */
static const double @q@_box_min[4] = {{{", ".join(_c(box[k][0]) for k in _ORDER)}}};
static const double @q@_box_max[4] = {{{", ".join(_c(box[k][1]) for k in _ORDER)}}};
static const double @q@_m_offset_kg = {_c(sec["m_offset_kg"])};
static const double @q@_k_e_hz_per_m = {_c(ext["k_e_hz_per_m"])};
static const double @q@_ext_jib_stroke_min_m = {_c(ext["jib_stroke_range_m"][0])};
static const double @q@_ext_jib_stroke_max_m = {_c(ext["jib_stroke_range_m"][1])};
static const double @q@_f_min_hz = {_c(sec["f_min_hz"])};
static const double @q@_f_max_hz = {_c(f_max_hz)};
static const int @q@_stage1_exp_x[@Q@_N_STAGE1] = {{{", ".join(str(int(t["exponents"][0])) for t in e1)}}};
static const int @q@_stage1_exp_y[@Q@_N_STAGE1] = {{{", ".join(str(int(t["exponents"][1])) for t in e1)}}};
static const double @q@_stage2_exp[@Q@_N_STAGE2] = {{{", ".join(_c(t["exponents"][0]) for t in e2)}}};
/* matrix a (eq. 3.20), n_stage2 x n_stage1 */
static const double @q@_a[@Q@_N_STAGE2][@Q@_N_STAGE1] = {{
{a_rows}
}};
"""


#: Per family: (constant prefix suffix, function name suffix, what the map is) of its part of the header.
_FAMILY_NAMES = {"vertical": ("", "_f1_hz", "vertical (luffing-plane) map: f1, the thesis's lowest natural frequency"),
                 "lateral": ("_lat", "_f_lateral_hz", "lateral (slew sway) map, made at one slew angle")}


def _poly_constants(sec: dict[str, Any], f_max_hz: float, what: str) -> tuple[str, str]:
    """A polynomial map's constants and its function text (mass transform and output filled in)."""
    p = sec["polynomial"]
    box, ext = sec["validity_box"], sec["extension"]
    exps = ",\n".join("    {" + ", ".join(str(int(v)) for v in e) + "}" for e in p["exponents"])
    coefs = ",\n".join("    " + ", ".join(_c(v) for v in p["coefficients"][i:i + 4])
                        for i in range(0, len(p["coefficients"]), 4))
    text = f"""/* {what} */
#define @Q@_N_TERMS {len(p["exponents"])}
#define @Q@_MAX_DEGREE {max(max(e) for e in p["exponents"])}

/* validity box, order: lift_stroke_m, jib_stroke_m, tip_mass_kg, extension_m */
static const double @q@_box_min[4] = {{{", ".join(_c(box[k][0]) for k in _ORDER)}}};
static const double @q@_box_max[4] = {{{", ".join(_c(box[k][1]) for k in _ORDER)}}};
static const double @q@_m_offset_kg = {_c(p["m_offset_kg"])};
static const double @q@_ext_jib_stroke_min_m = {_c(ext["jib_stroke_range_m"][0])};
static const double @q@_ext_jib_stroke_max_m = {_c(ext["jib_stroke_range_m"][1])};
static const double @q@_f_min_hz = {_c(sec["f_min_hz"])};
static const double @q@_f_max_hz = {_c(f_max_hz)};
/* normalisation of t = (X, Y, T(m), s_E) */
static const double @q@_center[4] = {{{", ".join(_c(v) for v in p["center"])}}};
static const double @q@_half_range[4] = {{{", ".join(_c(v) for v in p["half_range"])}}};
/* exponents of u = (X, Y, T(m), s_E) per term, and the coefficients */
static const unsigned char @q@_exp[@Q@_N_TERMS][4] = {{
{exps}
}};
static const double @q@_coef[@Q@_N_TERMS] = {{
{coefs}
}};
"""
    mass = "v[2]" if p["mass_transform"] == "identity" else "1.0 / sqrt(v[2] + @q@_m_offset_kg)"
    out = "z" if p["target"] == "f" else "(z > 0.0 ? 1.0 / sqrt(z) : NAN)"
    return text, _POLY_FUNCTION.replace("@mass@", mass).replace("@out@", out)


def _map_part(d: dict[str, Any], family: str, p: str) -> str:
    """Constants and evaluation function of one family's map, names filled in."""
    q_suffix, fn_suffix, what = _FAMILY_NAMES[family]
    q = p + q_suffix
    f_max = FrequencyMap.from_dict(d, family).f_max_hz
    sec = map_section(d, family)
    if sec.get("form", "two-stage") == "polynomial":
        consts, fn = _poly_constants(sec, f_max, what)
        text = consts + fn
    else:
        text = _constants(sec, f_max, what) + _F1_FUNCTION
    return text.replace("@fn@", p + fn_suffix).replace("@q@", q).replace("@Q@", q.upper())


def export_c_header(d: dict[str, Any], prefix: str | None = None, *, shaper: str | None = None,
                    shaper_zeta: float = DEFAULT_SHAPER_ZETA) -> str:
    """C99 header with the coefficients (``%.17g``), the box and ``<prefix>_f1_hz()`` (+ the lateral map, a shaper).

    ``<prefix>_f1_hz`` is the vertical map (the thesis's f1) and clamps its inputs to the validity box exactly
    as :meth:`freqmap.runtime.FrequencyMap.lowest_frequency_hz` does, applies eq. 3.23 inside the stored
    jib-stroke interval, floors at ``f_min_hz`` and caps at ``f_max_hz``; ``*clamped`` is 1 if an input left
    the validity box (the rule of ``last_clamped``: clamped to the box, or an extension at a jib stroke
    outside the k_E interval), 0 if not, and -1 (with a NaN result) for a non-finite input, where the Python
    runtime raises ValueError. A file with a lateral map (schema 2) also gets ``<prefix>_f_lateral_hz()``,
    the same computation on its own constants ``<prefix>_lat_*`` / ``<PREFIX>_LAT_*``
    (:meth:`FrequencyMap.lowest_frequency_hz` of ``FrequencyMap(d, family="lateral")``).

    Parameters
    ----------
    d : dict
        A coefficient-file dictionary, schema 1.x, 2.x or 3.x (validated first); a polynomial map (schema 3) gets
        the polynomial form's function (:mod:`freqmap.runtime.polynomial_map`). The opening comment states
        each map's operation count per call (:func:`operation_count`).
    prefix : str, optional
        Prefix of every identifier (`C_PREFIX_PATTERN`); default :func:`default_prefix` of the crane name.
        Functions and constants are ``<prefix>_...``, macros ``<PREFIX>_...``.
    shaper : {None, "zv", "mzv", "zvd", "ei", "2hump_ei"}, optional
        Also write the input shaper's constants (``<PREFIX>_SHAPER_N``, ``<PREFIX>_SHAPER_NAME``,
        ``<prefix>_shaper_amplitudes``, ``<prefix>_shaper_phases_rad``, ``<prefix>_shaper_times_periods``,
        ``<prefix>_shaper_zeta``, ``<prefix>_shaper_damped_ratio``, ``<prefix>_shaper_max_omega_h``) and
        ``<prefix>_shaper_buffer_samples(h)``, with the ring-buffer rule in a comment (designed on f1); with a
        lateral map also ``<prefix>_lat_shaper_buffer_samples(h)`` for the slew channel (its f_min_hz).
    shaper_zeta : float, default 0.015
        Design damping ratio of the shaper [-] (:data:`freqmap.runtime.DEFAULT_SHAPER_ZETA`), in
        :data:`freqmap.runtime.SHAPER_ZETA_RANGE`.

    Returns
    -------
    str
        The header text; the include guard is ``<PREFIX>_COEFFS_H``. ``<PREFIX>_COEFFS_SCHEMA_VERSION_MAJOR``
        / ``_MINOR`` are the version of the file as given (1.x stays 1.x).
    """
    v2 = validate_coeffs(d)
    filt = "" if shaper is None else _shaper_block(shaper, shaper_zeta, "lateral" in families(v2))
    p = default_prefix(v2["crane"]) if prefix is None else prefix
    if not isinstance(p, str) or not _PREFIX.fullmatch(p):
        raise ValidationError(f"prefix = {p!r}: must be a C identifier of 1-40 characters (letters, digits, _), "
                              "starting with a letter")
    big = p.upper()
    major, minor = d["schema_version"].split(".")
    guard = f"{big}_COEFFS_H"
    maps = "\n".join(_map_part(v2, fam, p) for fam in families(v2))
    body = (f"#ifndef {guard}\n#define {guard}\n\n#include <math.h>\n\n"
            f"#define @P@_COEFFS_SCHEMA_VERSION_MAJOR {int(major)}\n#define @P@_COEFFS_SCHEMA_VERSION_MINOR {int(minor)}\n\n"
            f"{_IPOW}\n{maps}{filt}\n#endif /* {guard} */\n")
    return _comment(v2, p, shaper) + body.replace("@p@", p).replace("@P@", big)
