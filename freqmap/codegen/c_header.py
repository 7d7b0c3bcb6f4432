"""A coefficient file as a C99 header: the map(s), the validity box, the adaptive low-pass, optionally a shaper.

The header is what goes onto a controller programmed in C. ``<prefix>_f1_hz`` is
:meth:`freqmap.runtime.FrequencyMap.lowest_frequency_hz` in C: the same clamping to the validity box, the
same eq. 3.22 sum, eq. 3.23 inside the stored jib-stroke interval and the band ``[f_min_hz, f_max_hz]``.
``precision="float64"`` (default) writes ``double`` code with ``%.17g`` literals, the file's doubles exactly;
``"float32"`` writes ``float`` code (``powf``, ``f`` literals rounded to the nearest float) for single-precision
controllers: it compiles with ``gcc -std=c99 -Wall -Werror -Wdouble-promotion -Wconversion``, and its opening
comment states its relative error against the double map over the validity box (an a-priori bound and a
measurement at random points, :mod:`freqmap.codegen.accuracy`).

The header also carries the adaptive low-pass of the command filter (eq. 3.12 Tustin-discretised, eq.
3.24-3.28) in the time-warped realisation of :class:`freqmap.runtime.AdaptiveLowPass2`: ``<prefix>_lowpass_t``,
``<prefix>_lowpass_init`` and ``<prefix>_lowpass_step(&s, command, f1_hz)``, statement for statement the Python
``step``; at a fixed omega it is exactly the bilinear transform of eq. 3.26-3.27, and a jump of omega injects
no transient (see :mod:`freqmap.runtime.lowpass`).

A schema-2 file with a lateral map (3D crane model) also gets ``<prefix>_f_lateral_hz()``: the same
computation on its own constants ``<prefix>_lat_*`` (macros ``<PREFIX>_LAT_*``).

With ``shaper=`` (``freqmap export --format c-header --shaper zvd``) the header also carries the input shaper's
amplitudes and phase offsets (:func:`freqmap.runtime.shaper_impulses`), the design damping ratio and
``<prefix>_shaper_buffer_samples(h)``, with the per-sample rule of the ring buffer in the comment above them (a
port of ``InputShaper.step_omega``).

Every identifier starts with a prefix (default: the crane name made a C identifier, ``tj71f72-calibrated`` ->
``tj71f72_calibrated``; macros in upper case), so the headers of two cranes can be included in one firmware.
Text from the file that goes into the opening comment is reduced to printable ASCII without ``/*`` or ``*/``.
The opening comment names the freqmap version that wrote the header and the sha256 of the coefficient file.
"""

from __future__ import annotations

import math
import re
from typing import Any

from freqmap._checks import check_range
from freqmap.codegen._common import (
    Precision,
    basis_of,
    check_coeffs,
    comment_text,
    map_sections,
    precision,
    provenance_fields,
)
from freqmap.codegen.accuracy import measured_relative_error, relative_error_bound
from freqmap.errors import ValidationError
from freqmap.runtime import DEFAULT_SHAPER_ZETA, SHAPER_ZETA_RANGE, SHAPERS, shaper_impulses
from freqmap.runtime.coeffs_format import families, map_section

__all__ = ["C_PREFIX_PATTERN", "LOWPASS_FLOAT32_ATOL", "SHAPER_MAX_OMEGA_H", "default_prefix", "export_c_header",
           "operation_count"]

#: A prefix for the generated identifiers: a C identifier of at most 40 characters that does not start with
#: an underscore (identifiers starting with ``__`` or ``_`` + capital are reserved to the implementation).
C_PREFIX_PATTERN = r"[A-Za-z][A-Za-z0-9_]{0,39}"
_PREFIX = re.compile(C_PREFIX_PATTERN)

#: Inputs in the order of ``<prefix>_box_min`` / ``<prefix>_box_max`` and of ``<prefix>_f1_hz``'s arguments.
_ORDER = ("lift_stroke_m", "jib_stroke_m", "tip_mass_kg", "extension_m")

# Fixed C text. @p@ / @P@: prefix / PREFIX; @q@ / @Q@: the prefix of one map's constants / macros; @fn@: the
# function's name; @T@: the type; @F@: the math functions' suffix; @S@: the literal suffix.
_IPOW = """static inline @T@ @p@_ipow_(@T@ x, int n)
{
    @T@ p = 1.0@S@;
    for (int i = 0; i < n; ++i) p *= x;
    return p;
}
"""
# A map function's signature and input check, shared by both forms: a non-finite input gives NaN and
# *clamped = -1; an input outside the validity box is clamped into it and flagged.
_MAP_FUNCTION_HEAD = """
static inline @T@ @fn@(@T@ lift_stroke_m, @T@ jib_stroke_m, @T@ tip_mass_kg,
                                   @T@ extension_m, int *clamped)
{
    @T@ v[4] = {lift_stroke_m, jib_stroke_m, tip_mass_kg, extension_m};
    int c = 0;
    for (int i = 0; i < 4; ++i) {
        if (!isfinite(v[i])) {
            if (clamped) *clamped = -1;
            return NAN;
        }
        if (v[i] < @q@_box_min[i]) { v[i] = @q@_box_min[i]; c = 1; }
        else if (v[i] > @q@_box_max[i]) { v[i] = @q@_box_max[i]; c = 1; }
    }
"""
_F1_FUNCTION = _MAP_FUNCTION_HEAD + """    @T@ p[@Q@_N_STAGE1];
    for (int j = 0; j < @Q@_N_STAGE1; ++j)  /* eq. 3.16 */
        p[j] = @p@_ipow_(v[0], @q@_stage1_exp_x[j]) * @p@_ipow_(v[1], @q@_stage1_exp_y[j]);
    @T@ me = v[2] + @q@_m_offset_kg;
    @T@ f = 0.0@S@;
    for (int k = 0; k < @Q@_N_STAGE2; ++k) {  /* eq. 3.22 */
        @T@ s = 0.0@S@;
        for (int j = 0; j < @Q@_N_STAGE1; ++j) s += @q@_a[k][j] * p[j];
        f += pow@F@(me, @q@_stage2_exp[k]) * s;
    }
    if (v[1] >= @q@_ext_jib_stroke_min_m && v[1] <= @q@_ext_jib_stroke_max_m)
        f -= @q@_k_e_hz_per_m * v[3];  /* eq. 3.23 */
    else if (v[3] != 0.0@S@)
        c = 1;  /* extended where the workspace rule allows none: the s_E = 0 value, flagged */
    if (!(f > @q@_f_min_hz)) f = @q@_f_min_hz;  /* NaN included */
    if (f > @q@_f_max_hz) f = @q@_f_max_hz;
    if (clamped) *clamped = c;
    return f;
}
"""

# The adaptive low-pass: freqmap.runtime.AdaptiveLowPass2, realisation "warped", statement for statement.
_LOWPASS = """
/* Adaptive low-pass of the command filter (Kovanen 2003, eq. 3.12, Tustin eq. 3.26-3.28), one per joystick
 * channel: H(s) = w^2 / (s^2 + 2 zeta w s + w^2), w = tuning * 2 pi f1 [rad/s] (section 3.2.3), set every
 * sample. Time-warped state (y, dy/dtau), tau = integral(w dt): a jump of f1 injects no transient; at a fixed
 * f1 the output is eq. 3.28's (freqmap.runtime.AdaptiveLowPass2, realisation "warped"), with y summed
 * compensated (in double within 1e-15 of the Python filter; in float no dead band near a steady state).
 * Use: @p@_lowpass_t s; @p@_lowpass_init(&s, h, @p@_lowpass_zeta, @p@_lowpass_tuning, 0);
 *      every sample: y = @p@_lowpass_step(&s, command, @p@_f1_hz(X, Y, m, s_E, &clamped));
 * A non-finite command or an f1 that is not finite and > 0 is refused: the state is kept, the last output
 * returned and s.bad_samples counted (the Python runtime raises instead). */
typedef struct {
    @T@ half_h;        /* h / 2 [s] */
    @T@ two_zeta;      /* 2 zeta [-] */
    @T@ omega_per_hz;  /* tuning * 2 pi [rad/s per Hz] */
    @T@ omega_max;     /* Nyquist guard @p@_lowpass_max_omega_h / h [rad/s] */
    @T@ y;             /* output [command unit] */
    @T@ y_c;           /* compensation of y (Kahan): the output is y - y_c */
    @T@ d;             /* dy/dtau [command unit] */
    @T@ u_prev;        /* previous command [command unit] */
    @T@ omega;         /* omega of the latest step, after the guard [rad/s] */
    long bad_samples;  /* refused samples since init */
} @p@_lowpass_t;

static const @T@ @p@_lowpass_zeta = @zeta@;  /* damping ratio, section 3.2.1 */
static const @T@ @p@_lowpass_tuning = @tuning@;  /* fraction of f1, section 4.5.1 */
static const @T@ @p@_lowpass_max_omega_h = @max_omega_h@;  /* omega h <= 0.5: Tustin warping < 2.1 % */

/* Start at rest at initial_value. Returns 0, or -1 (s untouched) for h not in (0, 1] s, zeta not in (0, 2],
 * tuning not in (0, 0.5) or a non-finite initial value. */
static inline int @p@_lowpass_init(@p@_lowpass_t *s, @T@ h, @T@ zeta, @T@ tuning, @T@ initial_value)
{
    if (!(h > 0.0@S@ && h <= 1.0@S@) || !(zeta > 0.0@S@ && zeta <= 2.0@S@) || !(tuning > 0.0@S@ && tuning < 0.5@S@)
        || !isfinite(initial_value))
        return -1;
    s->half_h = 0.5@S@ * h;
    s->two_zeta = 2.0@S@ * zeta;
    s->omega_per_hz = tuning * @two_pi@;
    s->omega_max = @p@_lowpass_max_omega_h / h;
    s->y = initial_value;
    s->y_c = 0.0@S@;
    s->d = 0.0@S@;
    s->u_prev = initial_value;
    s->omega = 0.0@S@;
    s->bad_samples = 0;
    return 0;
}

static inline @T@ @p@_lowpass_step(@p@_lowpass_t *s, @T@ command, @T@ f1_hz)
{
    if (!isfinite(command) || !(f1_hz > 0.0@S@ && isfinite(f1_hz))) {
        s->bad_samples += 1;
        return s->y;
    }
    @T@ w = s->omega_per_hz * f1_hz;
    if (w > s->omega_max) w = s->omega_max;  /* Nyquist guard */
    s->omega = w;
    @T@ a = w * s->half_h;  /* w / c_a, c_a = 2 / h (eq. 3.27) */
    @T@ a2 = a * a;
    @T@ tz = s->two_zeta * a;
    /* y is held as y - y_c (compensated summation): in float the increment a (d + d_new) falls below half an
     * ulp of y near a steady state, and an uncompensated y would stop up to zeta / (2 a) ulps short of it */
    @T@ d_new = (s->d * (1.0@S@ - tz - a2) + a * (s->u_prev + command - 2.0@S@ * s->y + 2.0@S@ * s->y_c))
                / (1.0@S@ + tz + a2);
    @T@ inc = a * (s->d + d_new) - s->y_c;
    @T@ y_new = s->y + inc;
    s->y_c = (y_new - s->y) - inc;
    s->y = y_new;
    s->d = d_new;
    s->u_prev = command;
    return s->y;
}
"""


#: Stated tolerance of the float32 low-pass against the double one, for commands of size 1 [command unit]
#: (``tests/codegen/test_c_float32.py`` checks it at 1 ms and 10 ms).
LOWPASS_FLOAT32_ATOL = 2e-5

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
static const @T@ @p@_shaper_zeta = @zeta@;
static const @T@ @p@_shaper_damped_ratio = @damped@;  /* sqrt(1 - zeta^2) = omega_d / omega */
static const @T@ @p@_shaper_max_omega_h = @max_omega_h@;
static const @T@ @p@_shaper_amplitudes[@P@_SHAPER_N] = {@amps@};
static const @T@ @p@_shaper_phases_rad[@P@_SHAPER_N] = {@phases@};
static const @T@ @p@_shaper_times_periods[@P@_SHAPER_N] = {@times@};

/* Ring-buffer length [samples] for sample time h [s]: the longest delay at f_min_hz, plus 3. */
static inline long @p@_shaper_buffer_samples(@T@ h)
{
    @T@ span = @p@_shaper_phases_rad[@P@_SHAPER_N - 1]
                  / (@two_pi@ * @p@_f_min_hz * @p@_shaper_damped_ratio * h);
    return (long)ceil@F@(span) + 3;
}
"""


# The slew channel's ring buffer (a file with a lateral map): sized for the lateral map's f_min_hz.
_LAT_SHAPER = """
/* Slew channel (lateral map): the same rule with f_k = @p@_f_lateral_hz(X, Y, m, s_E, &clamped), omega_k
 * limited to [2 pi @p@_lat_f_min_hz, @p@_shaper_max_omega_h / h], and a ring buffer of
 * @p@_lat_shaper_buffer_samples(h) slots (the longest delay at the lateral map's f_min_hz, plus 3). */
static inline long @p@_lat_shaper_buffer_samples(@T@ h)
{
    @T@ span = @p@_shaper_phases_rad[@P@_SHAPER_N - 1]
                  / (@two_pi@ * @p@_lat_f_min_hz * @p@_shaper_damped_ratio * h);
    return (long)ceil@F@(span) + 3;
}
"""


def _fill(text: str, fields: dict[str, str]) -> str:
    for k, v in fields.items():
        text = text.replace(f"@{k}@", v)
    return text


def _shaper_block(kind: str, zeta: float, prec: Precision, lateral: bool = False) -> str:
    """The shaper's constants and rule (``_SHAPER``) for ``kind`` designed at damping ratio ``zeta``."""
    if kind not in SHAPERS:
        raise ValidationError(f"shaper: {kind!r} is not one of {', '.join(SHAPERS)}")
    z = check_range("shaper_zeta", zeta, *SHAPER_ZETA_RANGE, why="design damping ratio of the shaped mode")
    amps, times = shaper_impulses(kind, z)
    two_pi = 2.0 * math.pi
    c = prec.c
    fields = {"kind": kind, "n": str(len(amps)), "zeta": c(z), "damped": c(math.sqrt(1.0 - z ** 2)),
              "max_omega_h": c(SHAPER_MAX_OMEGA_H), "two_pi": c(two_pi),
              "amps": ", ".join(c(a) for a in amps), "phases": ", ".join(c(two_pi * t) for t in times),
              "times": ", ".join(c(t) for t in times)}
    return _fill(_SHAPER + (_LAT_SHAPER if lateral else ""), fields)


def _lowpass_block(prec: Precision) -> str:
    c = prec.c
    return _fill(_LOWPASS, {"zeta": c(0.95), "tuning": c(0.25), "max_omega_h": c(0.5), "two_pi": c(2.0 * math.pi)})


def default_prefix(crane: str) -> str:
    """The crane name as a C identifier: lower case, other characters ``_``, ``c_`` before a leading digit."""
    p = re.sub(r"[^a-z0-9_]", "_", crane.lower()).strip("_") or "crane"
    return ("c_" + p if not p[0].isalpha() else p)[:40]


def _accuracy_lines(d: dict[str, Any], prec: Precision) -> str:
    """The lower-precision header's statement of its error against the double map, one line per map, and one
    machine-readable line ``ACCURACY_BOUNDS family=bound ...``."""
    if prec.name == "float64":
        return ""
    out, tags = [], []
    for fam, _sec, fmap in map_sections(d):
        bound, meas = relative_error_bound(fmap, prec), measured_relative_error(fmap, prec)
        out.append(f" * {prec.name} error against the double map ({fam}), relative over the validity box: <= "
                   f"{bound:.2e} (a-priori bound, freqmap.codegen.accuracy); measured max {meas:.2e} at 20000 "
                   "random points.\n")
        tags.append(f"{fam}={bound:.2e}")
    lowpass = (f" * {prec.name} low-pass: within {LOWPASS_FLOAT32_ATOL:g} of the double filter for unit steps and ramps at "
               "h = 1 ms and 10 ms,\n * f1 from f_min_hz to f_max_hz; settled "
               "within 4e-8 of a constant command; stable (spectral radius < 1 with the rounded coefficients).\n")
    return "".join(out) + " * ACCURACY_BOUNDS " + " ".join(tags) + "\n" + lowpass


def _comment(d: dict[str, Any], prefix: str, prec: Precision, shaper: str | None, coeffs_sha256: str | None) -> str:
    """The header's opening comment: what the functions compute and where the numbers come from."""
    prov = d["provenance"]
    made = provenance_fields(coeffs_sha256)
    v = map_section(d, "vertical")
    safe = comment_text
    filt = "" if shaper is None else f" * Command filter: input shaper '{shaper}' (constants {prefix}_shaper_*, rule below).\n"
    lat = ""
    if "lateral" in families(d):
        sl = map_section(d, "lateral")
        lat = (f" * Lateral (slew sway) frequency [Hz], the same formula with its own constants {prefix}_lat_*:\n"
               f" *   call {prefix}_f_lateral_hz(X, Y, m, s_E, &clamped); made at slew angle "
               f"{safe(d['model']['slew_angle_deg'])} deg (no input),\n *   {_basis_text(sl)}.\n")
    form = v.get("form", "two-stage")
    source = "Kovanen 2003, eq. 3.22-3.23" if form == "two-stage" else "polynomial map, freqmap.runtime.polynomial_map"
    return f"""/* freqmap coefficient header for crane '{safe(d["crane"])}' -- generated, do not edit.
 * Lowest natural frequency f1 [Hz] of the vertical (luffing-plane) mode ({source}):
{_FORMULA[form]};  call {prefix}_f1_hz(X, Y, m, s_E, &clamped)
 * {_basis_text(v)}.
{lat} * Precision: {prec.name} ({prec.c_type}).
{_accuracy_lines(d, prec)} * Written by freqmap {made["freqmap_version"]} from the coefficient file with sha256 {made["coeffs_sha256"]}.
 * That file: eigendata sha256 {safe(prov["source_sha256"])}, created {safe(prov["created_utc"])}, freqmap {safe(prov["freqmap_version"])}.
 * Inputs: lift_stroke_m [m], jib_stroke_m [m], tip_mass_kg [kg] (gripper + rotator + payload), extension_m [m].
 * Adaptive low-pass of the command filter: {prefix}_lowpass_init / {prefix}_lowpass_step (eq. 3.24-3.28).
{filt} */
"""


def _constants(sec: dict[str, Any], f_max_hz: float, what: str, prec: Precision) -> str:
    """One map's ``#define``s and ``static const`` arrays (names ``@q@_...``, ``@Q@_...``): sizes, box,
    offset, k_E, f_min, f_max, exponents, matrix a (the two-stage basis)."""
    e1 = sec["stage1_basis"]["terms"]
    e2 = sec["stage2_basis"]["terms"]
    box = sec["validity_box"]
    ext = sec["extension"]
    c, ty = prec.c, prec.c_type
    a_rows = ",\n".join("    {" + ", ".join(c(v) for v in row) + "}" for row in sec["coefficients"])
    return f"""/* {what} */
#define @Q@_N_STAGE1 {len(e1)}
#define @Q@_N_STAGE2 {len(e2)}

/* validity box, order: lift_stroke_m, jib_stroke_m, tip_mass_kg, extension_m */
static const {ty} @q@_box_min[4] = {{{", ".join(c(box[k][0]) for k in _ORDER)}}};
static const {ty} @q@_box_max[4] = {{{", ".join(c(box[k][1]) for k in _ORDER)}}};
static const {ty} @q@_m_offset_kg = {c(sec["m_offset_kg"])};
static const {ty} @q@_k_e_hz_per_m = {c(ext["k_e_hz_per_m"])};
static const {ty} @q@_ext_jib_stroke_min_m = {c(ext["jib_stroke_range_m"][0])};
static const {ty} @q@_ext_jib_stroke_max_m = {c(ext["jib_stroke_range_m"][1])};
static const {ty} @q@_f_min_hz = {c(sec["f_min_hz"])};
static const {ty} @q@_f_max_hz = {c(f_max_hz)};
static const int @q@_stage1_exp_x[@Q@_N_STAGE1] = {{{", ".join(str(int(t["exponents"][0])) for t in e1)}}};
static const int @q@_stage1_exp_y[@Q@_N_STAGE1] = {{{", ".join(str(int(t["exponents"][1])) for t in e1)}}};
static const {ty} @q@_stage2_exp[@Q@_N_STAGE2] = {{{", ".join(c(t["exponents"][0]) for t in e2)}}};
/* matrix a (eq. 3.20), n_stage2 x n_stage1 */
static const {ty} @q@_a[@Q@_N_STAGE2][@Q@_N_STAGE1] = {{
{a_rows}
}};
"""


#: Per family: (constant prefix suffix, function name suffix, what the map is) of its part of the header.
_FAMILY_NAMES = {"vertical": ("", "_f1_hz", "vertical (luffing-plane) map: f1, the thesis's lowest natural frequency"),
                 "lateral": ("_lat", "_f_lateral_hz", "lateral (slew sway) map, made at one slew angle")}


def _two_stage_c(sec: dict[str, Any], f_max_hz: float, what: str, prec: Precision) -> str:
    """The two-stage basis (eq. 3.22-3.23) in C: its constants and its evaluation function."""
    return _constants(sec, f_max_hz, what, prec) + _F1_FUNCTION


# The polynomial form (schema 3, freqmap.runtime.polynomial_map): u_i = (t_i - center_i) / half_range_i,
# z = sum_k c_k prod_i u_i^e_ki, f = z or z^-1/2. @mass@: the mass transform of t_2, @out@: the output.
_POLY_FUNCTION = _MAP_FUNCTION_HEAD + """    if (!(v[1] >= @q@_ext_jib_stroke_min_m && v[1] <= @q@_ext_jib_stroke_max_m)) {
        if (v[3] != 0.0@S@) c = 1;  /* extended where the workspace rule allows none: the s_E = 0 value, flagged */
        v[3] = 0.0@S@;
    }
    @T@ t[4] = {v[0], v[1], @mass@, v[3]};
    @T@ pw[4][@Q@_MAX_DEGREE + 1];
    for (int i = 0; i < 4; ++i) {
        @T@ u = (t[i] - @q@_center[i]) / @q@_half_range[i];
        pw[i][0] = 1.0@S@;
        for (int d = 1; d <= @Q@_MAX_DEGREE; ++d) pw[i][d] = pw[i][d - 1] * u;
    }
    @T@ z = 0.0@S@;
    for (int k = 0; k < @Q@_N_TERMS; ++k)
        z += @q@_coef[k] * pw[0][@q@_exp[k][0]] * pw[1][@q@_exp[k][1]] * pw[2][@q@_exp[k][2]] * pw[3][@q@_exp[k][3]];
    @T@ f = @out@;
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


def _basis_text(sec: dict[str, Any]) -> str:
    """One map's form in words for the comment, with its operation count."""
    ops = operation_count(sec)
    count = f"per call {ops['mul']} mul/div, {ops['add']} add, {ops['pow']} pow/sqrt (+ 8 comparisons)"
    if sec.get("form", "two-stage") == "polynomial":
        p = sec["polynomial"]
        return (f"polynomial basis '{comment_text(p['name'])}' ({len(p['exponents'])} terms, target {p['target']}, "
                f"mass transform {p['mass_transform']}); {count}")
    return (f"stage-1 basis '{comment_text(sec['stage1_basis']['name'])}', stage-2 basis "
            f"'{comment_text(sec['stage2_basis']['name'])}'; {count}")


_FORMULA = {"two-stage": """ *   F = sum_k M_k(m_e) * sum_j a[k][j] * X^ex[j] * Y^ey[j] - k_E * s_E,  m_e = m + m_offset_kg
 *   f1 = min(max(F, f_min_hz), f_max_hz)""",
            "polynomial": """ *   u_i = (t_i - center_i) / half_range_i, t = (X, Y, T(m), s_E), T(m) = m or (m + m_offset_kg)^-1/2
 *   z = sum_k coef[k] * prod_i u_i^exp[k][i];  F = z or z^-1/2;  f1 = min(max(F, f_min_hz), f_max_hz)"""}


def _polynomial_c(sec: dict[str, Any], f_max_hz: float, what: str, prec: Precision) -> str:
    """The polynomial form (schema 3) in C: its constants and its evaluation function."""
    p = sec["polynomial"]
    box, ext = sec["validity_box"], sec["extension"]
    c, ty = prec.c, prec.c_type
    exps = ",\n".join("    {" + ", ".join(str(int(v)) for v in e) + "}" for e in p["exponents"])
    coefs = ",\n".join("    " + ", ".join(c(v) for v in p["coefficients"][i:i + 4])
                        for i in range(0, len(p["coefficients"]), 4))
    text = f"""/* {what} */
#define @Q@_N_TERMS {len(p["exponents"])}
#define @Q@_MAX_DEGREE {max(max(e) for e in p["exponents"])}

/* validity box, order: lift_stroke_m, jib_stroke_m, tip_mass_kg, extension_m */
static const {ty} @q@_box_min[4] = {{{", ".join(c(box[k][0]) for k in _ORDER)}}};
static const {ty} @q@_box_max[4] = {{{", ".join(c(box[k][1]) for k in _ORDER)}}};
static const {ty} @q@_m_offset_kg = {c(p["m_offset_kg"])};
static const {ty} @q@_ext_jib_stroke_min_m = {c(ext["jib_stroke_range_m"][0])};
static const {ty} @q@_ext_jib_stroke_max_m = {c(ext["jib_stroke_range_m"][1])};
static const {ty} @q@_f_min_hz = {c(sec["f_min_hz"])};
static const {ty} @q@_f_max_hz = {c(f_max_hz)};
/* normalisation of t = (X, Y, T(m), s_E) */
static const {ty} @q@_center[4] = {{{", ".join(c(v) for v in p["center"])}}};
static const {ty} @q@_half_range[4] = {{{", ".join(c(v) for v in p["half_range"])}}};
/* exponents of u = (X, Y, T(m), s_E) per term, and the coefficients */
static const unsigned char @q@_exp[@Q@_N_TERMS][4] = {{
{exps}
}};
static const {ty} @q@_coef[@Q@_N_TERMS] = {{
{coefs}
}};
"""
    mass = "v[2]" if p["mass_transform"] == "identity" else "1.0@S@ / sqrt@F@(v[2] + @q@_m_offset_kg)"
    out = "z" if p["target"] == "f" else "(z > 0.0@S@ ? 1.0@S@ / sqrt@F@(z) : (@T@)NAN)"  # NAN is a float
    return text + _POLY_FUNCTION.replace("@mass@", mass).replace("@out@", out)


#: One C writer per basis (:func:`freqmap.codegen._common.basis_of`).
_BASIS_WRITERS = {"two-stage": _two_stage_c, "polynomial": _polynomial_c}


def _map_part(sec: dict[str, Any], f_max_hz: float, family: str, p: str, prec: Precision) -> str:
    """Constants and evaluation function of one family's map, names filled in."""
    q_suffix, fn_suffix, what = _FAMILY_NAMES[family]
    q = p + q_suffix
    text = _BASIS_WRITERS[basis_of(sec)](sec, f_max_hz, what, prec)
    return text.replace("@fn@", p + fn_suffix).replace("@q@", q).replace("@Q@", q.upper())


def export_c_header(d: dict[str, Any], prefix: str | None = None, *, shaper: str | None = None,
                    shaper_zeta: float = DEFAULT_SHAPER_ZETA, precision_name: str = "float64",
                    coeffs_sha256: str | None = None) -> str:
    """C99 header with the coefficients, the box, ``<prefix>_f1_hz()``, the low-pass (+ the lateral map, a shaper).

    ``<prefix>_f1_hz`` is the vertical map (the thesis's f1) and clamps its inputs to the validity box exactly
    as :meth:`freqmap.runtime.FrequencyMap.lowest_frequency_hz` does, applies eq. 3.23 inside the stored
    jib-stroke interval, floors at ``f_min_hz`` and caps at ``f_max_hz``; ``*clamped`` is 1 if an input left
    the validity box (the rule of ``last_clamped``), 0 if not, and -1 (with a NaN result) for a non-finite
    input, where the Python runtime raises ValueError. A file with a lateral map also gets
    ``<prefix>_f_lateral_hz()`` on its own constants ``<prefix>_lat_*`` / ``<PREFIX>_LAT_*``.

    Parameters
    ----------
    d : dict
        A coefficient-file dictionary, schema 1.x or 2.x (checked by the runtime's validation first;
        :func:`freqmap.fit.export_c_header` also validates against the JSON schema).
    prefix : str, optional
        Prefix of every identifier (`C_PREFIX_PATTERN`); default :func:`default_prefix` of the crane name.
    shaper : {None, "zv", "mzv", "zvd", "ei", "2hump_ei"}, optional
        Also write the input shaper's constants and ``<prefix>_shaper_buffer_samples(h)``, with the
        ring-buffer rule in a comment (designed on f1); with a lateral map also
        ``<prefix>_lat_shaper_buffer_samples(h)``.
    shaper_zeta : float, default 0.015
        Design damping ratio of the shaper [-], in :data:`freqmap.runtime.SHAPER_ZETA_RANGE`.
    precision_name : {"float64", "float32"}, default "float64"
        ``double`` or ``float`` code (:data:`freqmap.codegen.PRECISIONS`).
    coeffs_sha256 : str, optional
        sha256 of the coefficient file (``freqmap export`` passes it), named in the opening comment.

    Returns
    -------
    str
        The header text; the include guard is ``<PREFIX>_COEFFS_H``. ``<PREFIX>_COEFFS_SCHEMA_VERSION_MAJOR``
        / ``_MINOR`` are the version of the file as given (1.x stays 1.x).
    """
    prec = precision(precision_name)
    v2 = check_coeffs(d)
    filt = "" if shaper is None else _shaper_block(shaper, shaper_zeta, prec, "lateral" in families(v2))
    p = default_prefix(v2["crane"]) if prefix is None else prefix
    if not isinstance(p, str) or not _PREFIX.fullmatch(p):
        raise ValidationError(f"prefix = {p!r}: must be a C identifier of 1-40 characters (letters, digits, _), "
                              "starting with a letter")
    big = p.upper()
    major, minor = d["schema_version"].split(".")
    guard = f"{big}_COEFFS_H"
    maps = "\n".join(_map_part(sec, fm.f_max_hz, fam, p, prec) for fam, sec, fm in map_sections(v2))
    body = (f"#ifndef {guard}\n#define {guard}\n\n#include <math.h>\n\n"
            f"#define @P@_COEFFS_SCHEMA_VERSION_MAJOR {int(major)}\n#define @P@_COEFFS_SCHEMA_VERSION_MINOR {int(minor)}\n\n"
            f"{_IPOW}\n{maps}{_lowpass_block(prec)}{filt}\n#endif /* {guard} */\n")
    body = body.replace("@T@", prec.c_type).replace("@F@", prec.c_math).replace("@S@", prec.c_suffix)
    return _comment(v2, p, prec, shaper, coeffs_sha256) + body.replace("@p@", p).replace("@P@", big)
