"""A coefficient file as IEC 61131-3 Structured Text (CODESYS, TwinCAT): function blocks for the controller.

``export_structured_text(d)`` writes, all named ``FB_<prefix>_...``:

- ``FB_<prefix>_F1``: the vertical map, :meth:`freqmap.runtime.FrequencyMap.lowest_frequency_hz` (eq.
  3.22-3.23, inputs clamped to the validity box, the result inside ``[F_MIN_HZ, F_MAX_HZ]``; ``clamped`` as
  ``last_clamped``; a non-finite input sets ``fault`` and gives ``F_MIN_HZ``, the slow, safe end);
  ``FB_<prefix>_F_LATERAL`` likewise for a file's lateral map;
- ``FB_<prefix>_LowPass``: the adaptive low-pass of eq. 3.12 (Tustin, eq. 3.24-3.28) with omega = tuning 2 pi
  f1 set every sample, the time-warped realisation of :class:`freqmap.runtime.AdaptiveLowPass2`, statement for
  statement (its state: output, dy/dtau, the previous command);
- with ``shaper=``: ``FB_<prefix>_Shaper``, :class:`freqmap.runtime.InputShaper` (impulses in the phase of
  the damped mode, designed at f1) with its ring buffer declared for sample times down to
  ``SHAPER_MIN_SAMPLE_TIME_S`` (a shorter one sets ``fault``);
- ``FB_<prefix>_CommandFilter``: the map and one filter per joystick channel (lift, jib; slew on the lateral
  map when the file has one), scheduled on the map's frequency at the current pose and tip mass, as
  :class:`freqmap.runtime.Controller` runs them (without its payload estimate, damping and valve clipping).

``precision_name`` chooses LREAL (float64, default) or REAL (float32) for every real variable. A bad sample
(non-finite command, a frequency that is not finite and > 0) leaves the filter's state untouched and holds its
output, with ``fault`` set (the Python runtime raises). Names reaching the code are checked
(:func:`freqmap.codegen._common.st_prefix`), comment text cannot close the comment, and the opening comment
names the freqmap version and the coefficient file's sha256.
"""

from __future__ import annotations

import math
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
    st_prefix,
    two_stage_terms,
)
from freqmap.errors import ValidationError
from freqmap.runtime import DEFAULT_SHAPER_ZETA, SHAPER_ZETA_RANGE, SHAPERS, FrequencyMap, shaper_impulses

__all__ = ["FINITE_LIMIT", "SHAPER_MIN_SAMPLE_TIME_S", "export_structured_text"]

#: Inputs beyond +/- this are treated as not finite (Structured Text has no isfinite; NaN fails every comparison).
FINITE_LIMIT = 1.0e30
#: Shortest sample time the shaper's ring buffer is declared for [s] (a PLC cycle is 1-10 ms).
SHAPER_MIN_SAMPLE_TIME_S = 1e-3

_ST = ("(*", "*)")


def _arr(values, fmt) -> str:
    return "[" + ", ".join(fmt(v) for v in values) + "]"


# The interface both forms' function blocks declare (the @interface@ of their text).
_ST_INTERFACE = """FUNCTION_BLOCK @name@
VAR_INPUT
    lift_stroke_m : @T@;  (* X [m] *)
    jib_stroke_m : @T@;  (* Y [m] *)
    tip_mass_kg : @T@;  (* m [kg]: gripper + rotator + payload *)
    extension_m : @T@;  (* s_E [m] *)
END_VAR
VAR_OUTPUT
    f_hz : @T@;  (* frequency [Hz] *)
    clamped : BOOL;  (* an input left the validity box *)
    fault : BOOL;  (* a non-finite input: f_hz = F_MIN_HZ *)
END_VAR
"""
# The input check both forms' function blocks open with (the @inputs@ of their bodies): a non-finite input
# faults (f_hz = F_MIN_HZ), an input outside the validity box is clamped into it and flagged.
_ST_INPUTS = """v[0] := lift_stroke_m;
v[1] := jib_stroke_m;
v[2] := tip_mass_kg;
v[3] := extension_m;
clamped := FALSE;
fault := FALSE;
FOR i := 0 TO 3 DO
    IF NOT (v[i] >= -FINITE_LIMIT AND v[i] <= FINITE_LIMIT) THEN
        fault := TRUE;
    ELSIF v[i] < BOX_MIN[i] THEN
        v[i] := BOX_MIN[i];
        clamped := TRUE;
    ELSIF v[i] > BOX_MAX[i] THEN
        v[i] := BOX_MAX[i];
        clamped := TRUE;
    END_IF;
END_FOR;
IF fault THEN
    f_hz := F_MIN_HZ;
    RETURN;
END_IF;
"""
_MAP_ST = """
(* @what@: f [Hz] = min(max(F, F_MIN_HZ), F_MAX_HZ),
   F = sum_k EXPT(m_e, EXP_M[k]) * sum_j A[k, j] * X^EXP_X[j] * Y^EXP_Y[j] - K_E_HZ_PER_M * s_E (eq. 3.22-3.23),
   m_e = tip_mass_kg + M_OFFSET_KG; the k_E term only for jib_stroke_m in [EXT_JIB_STROKE_MIN_M, EXT_JIB_STROKE_MAX_M]. *)
@interface@VAR CONSTANT
    BOX_MIN : ARRAY[0..3] OF @T@ := @box_min@;
    BOX_MAX : ARRAY[0..3] OF @T@ := @box_max@;
    M_OFFSET_KG : @T@ := @m_offset@;
    K_E_HZ_PER_M : @T@ := @k_e@;
    EXT_JIB_STROKE_MIN_M : @T@ := @ext_lo@;
    EXT_JIB_STROKE_MAX_M : @T@ := @ext_hi@;
    F_MIN_HZ : @T@ := @f_min@;
    F_MAX_HZ : @T@ := @f_max@;
    EXP_X : ARRAY[0..@n1m1@] OF DINT := @ix@;
    EXP_Y : ARRAY[0..@n1m1@] OF DINT := @iy@;
    EXP_M : ARRAY[0..@n2m1@] OF @T@ := @e2@;
    A : ARRAY[0..@n2m1@, 0..@n1m1@] OF @T@ := @a@;  (* matrix a, eq. 3.20, row by row *)
    FINITE_LIMIT : @T@ := @finite@;
END_VAR
VAR
    v : ARRAY[0..3] OF @T@;
    p : ARRAY[0..@n1m1@] OF @T@;
    px : @T@;
    py : @T@;
    me : @T@;
    f : @T@;
    s : @T@;
    i : DINT;
    j : DINT;
    k : DINT;
END_VAR
@inputs@FOR j := 0 TO @n1m1@ DO  (* eq. 3.16 *)
    px := 1.0;
    FOR k := 1 TO EXP_X[j] DO
        px := px * v[0];
    END_FOR;
    py := 1.0;
    FOR k := 1 TO EXP_Y[j] DO
        py := py * v[1];
    END_FOR;
    p[j] := px * py;
END_FOR;
me := v[2] + M_OFFSET_KG;
f := 0.0;
FOR k := 0 TO @n2m1@ DO  (* eq. 3.22 *)
    s := 0.0;
    FOR j := 0 TO @n1m1@ DO
        s := s + A[k, j] * p[j];
    END_FOR;
    f := f + EXPT(me, EXP_M[k]) * s;
END_FOR;
IF v[1] >= EXT_JIB_STROKE_MIN_M AND v[1] <= EXT_JIB_STROKE_MAX_M THEN
    f := f - K_E_HZ_PER_M * v[3];  (* eq. 3.23 *)
ELSIF v[3] <> 0.0 THEN
    clamped := TRUE;  (* extended where the workspace rule allows none: the s_E = 0 value, flagged *)
END_IF;
IF NOT (f > F_MIN_HZ) THEN
    f := F_MIN_HZ;
END_IF;
IF f > F_MAX_HZ THEN
    f := F_MAX_HZ;
END_IF;
f_hz := f;
END_FUNCTION_BLOCK
"""


def _two_stage_st(name: str, fmap: FrequencyMap, what: str, prec: Precision) -> str:
    """The two-stage basis (eq. 3.22-3.23) as a function block: constants from the runtime's loaded map."""
    t = two_stage_terms(fmap)
    L = prec.st
    order = ("lift_stroke_m", "jib_stroke_m", "tip_mass_kg", "extension_m")
    fields = {"what": what, "name": name, "T": prec.st_type, "box_min": _arr((t["box"][k][0] for k in order), L),
              "box_max": _arr((t["box"][k][1] for k in order), L), "m_offset": L(t["m_offset_kg"]),
              "k_e": L(t["k_e_hz_per_m"]), "ext_lo": L(t["ext_y"][0]), "ext_hi": L(t["ext_y"][1]),
              "f_min": L(t["f_min_hz"]), "f_max": L(t["f_max_hz"]), "n1m1": str(len(t["ix"]) - 1),
              "n2m1": str(len(t["e2"]) - 1), "ix": _arr(t["ix"], str), "iy": _arr(t["iy"], str),
              "e2": _arr(t["e2"], L), "a": _arr([v for row in t["a"] for v in row], L), "finite": L(FINITE_LIMIT)}
    return _fill(_MAP_ST, fields)


def _fill(text: str, fields: dict[str, str]) -> str:
    text = text.replace("@interface@", _ST_INTERFACE).replace("@inputs@", _ST_INPUTS)
    for k, v in fields.items():
        text = text.replace(f"@{k}@", v)
    return text


_POLY_ST = """
(* @what@: the polynomial form (freqmap.runtime.polynomial_map): f [Hz] = min(max(F, F_MIN_HZ), F_MAX_HZ),
   u_i = (t_i - CENTER[i]) / HALF_RANGE[i], t = (X, Y, @tm@, s_E), z = sum_k COEF[k] * prod_i u_i^EXP_i[k],
   F = @fz@; s_E counts as 0 outside jib_stroke_m in [EXT_JIB_STROKE_MIN_M, EXT_JIB_STROKE_MAX_M]. *)
@interface@VAR CONSTANT
    BOX_MIN : ARRAY[0..3] OF @T@ := @box_min@;
    BOX_MAX : ARRAY[0..3] OF @T@ := @box_max@;
    M_OFFSET_KG : @T@ := @m_offset@;
    EXT_JIB_STROKE_MIN_M : @T@ := @ext_lo@;
    EXT_JIB_STROKE_MAX_M : @T@ := @ext_hi@;
    F_MIN_HZ : @T@ := @f_min@;
    F_MAX_HZ : @T@ := @f_max@;
    CENTER : ARRAY[0..3] OF @T@ := @center@;
    HALF_RANGE : ARRAY[0..3] OF @T@ := @half@;
    EXP_X : ARRAY[0..@nm1@] OF DINT := @exp_x@;  (* per term: exponent of u_X *)
    EXP_Y : ARRAY[0..@nm1@] OF DINT := @exp_y@;
    EXP_M : ARRAY[0..@nm1@] OF DINT := @exp_m@;
    EXP_S : ARRAY[0..@nm1@] OF DINT := @exp_s@;
    COEF : ARRAY[0..@nm1@] OF @T@ := @coef@;
    FINITE_LIMIT : @T@ := @finite@;
END_VAR
VAR
    v : ARRAY[0..3] OF @T@;
    pw : ARRAY[0..3, 0..@dmax@] OF @T@;
    u : @T@;
    z : @T@;
    f : @T@;
    term : @T@;
    i : DINT;
    j : DINT;
    k : DINT;
END_VAR
@inputs@IF NOT (v[1] >= EXT_JIB_STROKE_MIN_M AND v[1] <= EXT_JIB_STROKE_MAX_M) THEN
    IF v[3] <> 0.0 THEN
        clamped := TRUE;  (* extended where the workspace rule allows none: the s_E = 0 value, flagged *)
    END_IF;
    v[3] := 0.0;
END_IF;
@mass_line@FOR i := 0 TO 3 DO
    u := (v[i] - CENTER[i]) / HALF_RANGE[i];
    pw[i, 0] := 1.0;
    FOR j := 1 TO @dmax@ DO
        pw[i, j] := pw[i, j - 1] * u;
    END_FOR;
END_FOR;
z := 0.0;
FOR k := 0 TO @nm1@ DO
    term := COEF[k] * pw[0, EXP_X[k]];  (* one product per statement: the C header's order *)
    term := term * pw[1, EXP_Y[k]];
    term := term * pw[2, EXP_M[k]];
    term := term * pw[3, EXP_S[k]];
    z := z + term;
END_FOR;
@out_line@IF NOT (f > F_MIN_HZ) THEN
    f := F_MIN_HZ;
END_IF;
IF f > F_MAX_HZ THEN
    f := F_MAX_HZ;
END_IF;
f_hz := f;
END_FUNCTION_BLOCK
"""


def _polynomial_st(name: str, fmap: FrequencyMap, what: str, prec: Precision) -> str:
    """The polynomial form (schema 3) as a function block, from the runtime's loaded map."""
    p, L = fmap.poly, prec.st
    order = ("lift_stroke_m", "jib_stroke_m", "tip_mass_kg", "extension_m")
    inv = p.mass_transform == "inverse_sqrt"
    mass_line = "v[2] := 1.0 / SQRT(v[2] + M_OFFSET_KG);  (* T(m) = (m + m_offset)^-1/2 *)\n" if inv else ""
    if p.target == "f":
        out_line = "f := z;\n"
    else:  # z <= 0 gives the floor, as the runtime's NaN does
        out_line = "IF z > 0.0 THEN\n    f := 1.0 / SQRT(z);\nELSE\n    f := F_MIN_HZ;\nEND_IF;\n"
    fields = {"what": what, "name": name, "T": prec.st_type,
              "box_min": _arr((fmap.box[k][0] for k in order), L), "box_max": _arr((fmap.box[k][1] for k in order), L),
              "m_offset": L(p.m_offset_kg), "ext_lo": L(fmap.ext_y[0]), "ext_hi": L(fmap.ext_y[1]),
              "f_min": L(fmap.f_min_hz), "f_max": L(fmap.f_max_hz), "center": _arr(p.center, L),
              "half": _arr(p.half_range, L), "nm1": str(p.n_terms - 1),
              "exp_x": _arr([e[0] for e in p.exponents], str), "exp_y": _arr([e[1] for e in p.exponents], str),
              "exp_m": _arr([e[2] for e in p.exponents], str), "exp_s": _arr([e[3] for e in p.exponents], str),
              "coef": _arr(p.coefficients, L),
              "finite": L(FINITE_LIMIT), "dmax": str(max(max(e) for e in p.exponents)),
              "tm": "(m + M_OFFSET_KG)^-1/2" if inv else "m", "fz": "z" if p.target == "f" else "z^-1/2",
              "mass_line": mass_line, "out_line": out_line}
    return _fill(_POLY_ST, fields)


#: One Structured Text writer per basis (:func:`freqmap.codegen._common.basis_of`).
_BASIS_WRITERS = {"two-stage": _two_stage_st, "polynomial": _polynomial_st}

_LOWPASS = """
(* Adaptive low-pass (eq. 3.12, Tustin eq. 3.24-3.28), omega = tuning * 2 pi f1_hz [rad/s] every call
   (section 3.2.3): freqmap.runtime.AdaptiveLowPass2, realisation "warped" (states y and dy/dtau, tau =
   integral(omega dt)), so a jump of f1 injects no transient. reset (or the first call) starts at rest at
   initial_value. A bad parameter or sample sets fault, keeps the state and holds output. *)
FUNCTION_BLOCK FB_@p@_LowPass
VAR_INPUT
    command : @T@;  (* joystick command [V] *)
    f1_hz : @T@;  (* frequency the filter follows [Hz] *)
    sample_time_s : @T@ := 1.0E-2;  (* h [s], the task's cycle time *)
    zeta : @T@ := @zeta@;  (* damping ratio [-], section 3.2.1 *)
    tuning : @T@ := @tuning@;  (* fraction of f1 [-], section 4.5.1 *)
    reset : BOOL;
    initial_value : @T@;
END_VAR
VAR_OUTPUT
    output : @T@;  (* filtered command [V] *)
    omega_rad_s : @T@;  (* omega of this call, after the Nyquist guard [rad/s] *)
    fault : BOOL;
END_VAR
VAR CONSTANT
    TWO_PI : @T@ := @two_pi@;
    MAX_OMEGA_H : @T@ := @max_omega_h@;  (* omega h <= 0.5: Tustin warping < 2.1 % *)
    FINITE_LIMIT : @T@ := @finite@;
END_VAR
VAR
    y : @T@;
    y_c : @T@;
    d : @T@;
    u_prev : @T@;
    initialised : BOOL;
    inc : @T@;
    y_new : @T@;
    w : @T@;
    a : @T@;
    a2 : @T@;
    tz : @T@;
    d_new : @T@;
END_VAR
fault := FALSE;
IF NOT (sample_time_s > 0.0 AND sample_time_s <= 1.0 AND zeta > 0.0 AND zeta <= 2.0 AND tuning > 0.0
        AND tuning < 0.5 AND initial_value >= -FINITE_LIMIT AND initial_value <= FINITE_LIMIT) THEN
    fault := TRUE;
    output := y;
    RETURN;
END_IF;
IF reset OR NOT initialised THEN
    y := initial_value;
    y_c := 0.0;
    d := 0.0;
    u_prev := initial_value;
    initialised := TRUE;
END_IF;
IF NOT (command >= -FINITE_LIMIT AND command <= FINITE_LIMIT AND f1_hz > 0.0 AND f1_hz <= FINITE_LIMIT) THEN
    fault := TRUE;
    output := y;
    RETURN;
END_IF;
w := tuning * TWO_PI * f1_hz;
IF w > MAX_OMEGA_H / sample_time_s THEN
    w := MAX_OMEGA_H / sample_time_s;  (* Nyquist guard *)
END_IF;
omega_rad_s := w;
a := w * (0.5 * sample_time_s);  (* w / c_a, c_a = 2 / h (eq. 3.27) *)
a2 := a * a;
tz := 2.0 * zeta * a;
(* y is held as y - y_c (compensated summation): in REAL the increment a (d + d_new) falls below half an ulp
   of y near a steady state, and an uncompensated y would stop up to zeta / (2 a) ulps short of it *)
d_new := (d * (1.0 - tz - a2) + a * (u_prev + command - 2.0 * y + 2.0 * y_c)) / (1.0 + tz + a2);
inc := a * (d + d_new) - y_c;
y_new := y + inc;
y_c := (y_new - y) - inc;
y := y_new;
d := d_new;
u_prev := command;
output := y;
END_FUNCTION_BLOCK
"""

_SHAPER = """
(* Input shaper '@kind@' designed AT f1 for the damping ratio ZETA: freqmap.runtime.InputShaper, realisation
   "phase" (impulse i reads the command where the phase of the damped mode was THETA[i] lower, linear between
   stored samples; read indices only move forward, so a change of f1 gives no step or spike). The ring buffer
   holds BUF_N samples: enough for sample_time_s >= SHAPER_MIN_SAMPLE_TIME_S at F_MIN_HZ (a shorter cycle time
   sets fault). f1_hz is limited to [F_MIN_HZ, MAX_OMEGA_H / (2 pi h)]. reset (or the first call, or a new
   sample_time_s) starts at rest at initial_value. *)
FUNCTION_BLOCK FB_@p@_Shaper
VAR_INPUT
    command : @T@;  (* joystick command [V] *)
    f1_hz : @T@;  (* frequency the shaper is designed at [Hz] *)
    sample_time_s : @T@ := 1.0E-2;  (* h [s], the task's cycle time *)
    reset : BOOL;
    initial_value : @T@;
END_VAR
VAR_OUTPUT
    output : @T@;  (* shaped command [V] *)
    omega_rad_s : @T@;  (* 2 pi f1 after the limits [rad/s] *)
    fault : BOOL;
END_VAR
VAR CONSTANT
    AMPS : ARRAY[0..@nm1@] OF @T@ := @amps@;
    THETA : ARRAY[0..@nm1@] OF @T@ := @phases@;  (* phase offsets [rad] *)
    ZETA : @T@ := @zeta@;
    DAMPED : @T@ := @damped@;  (* sqrt(1 - zeta^2) *)
    W_MIN : @T@ := @w_min@;  (* 2 pi F_MIN_HZ [rad/s] *)
    MAX_OMEGA_H : @T@ := @max_omega_h@;
    SHAPER_MIN_SAMPLE_TIME_S : @T@ := @h_min@;
    FINITE_LIMIT : @T@ := @finite@;
END_VAR
VAR
    ub : ARRAY[0..@bufm1@] OF @T@;  (* stored commands *)
    tb : ARRAY[0..@bufm1@] OF @T@;  (* their phases [rad] *)
    ptr : ARRAY[0..@nm1@] OF DINT;
    n : DINT;
    kk : DINT;
    i : DINT;
    j : DINT;
    p : DINT;
    q : DINT;
    h_now : @T@;
    span : @T@;
    gap : @T@;
    tau : @T@;
    w : @T@;
    target : @T@;
    tp : @T@;
    tq : @T@;
    up : @T@;
    y : @T@;
    initialised : BOOL;
END_VAR
fault := FALSE;
IF NOT (sample_time_s >= SHAPER_MIN_SAMPLE_TIME_S AND sample_time_s <= 1.0 AND initial_value >= -FINITE_LIMIT
        AND initial_value <= FINITE_LIMIT) THEN
    fault := TRUE;
    output := y;
    RETURN;
END_IF;
IF reset OR NOT initialised OR sample_time_s <> h_now THEN
    h_now := sample_time_s;
    span := THETA[@nm1@] / (W_MIN * DAMPED * sample_time_s);  (* samples the longest delay needs *)
    n := TRUNC(span);
    IF @to_real@(n) < span THEN
        n := n + 1;
    END_IF;
    n := n + 3;
    IF n > @buf@ THEN
        fault := TRUE;
        output := y;
        RETURN;
    END_IF;
    gap := THETA[@nm1@] + 1.0;  (* history spaced wider than the shaper: any read lands inside it *)
    FOR j := 0 TO n - 1 DO
        ub[j] := initial_value;
        tb[j] := @to_real@(j - (n - 1)) * gap;
    END_FOR;
    kk := n - 1;
    tau := 0.0;
    FOR i := 0 TO @nm1@ DO
        ptr[i] := n - 2;
    END_FOR;
    y := initial_value;
    initialised := TRUE;
END_IF;
IF NOT (command >= -FINITE_LIMIT AND command <= FINITE_LIMIT AND f1_hz > 0.0 AND f1_hz <= FINITE_LIMIT) THEN
    fault := TRUE;
    output := y;
    RETURN;
END_IF;
w := @two_pi@ * f1_hz;
IF w < W_MIN THEN
    w := W_MIN;
ELSIF w > MAX_OMEGA_H / sample_time_s THEN
    w := MAX_OMEGA_H / sample_time_s;
END_IF;
omega_rad_s := w;
kk := (kk + 1) MOD n;
tau := tau + w * DAMPED * sample_time_s;
ub[kk] := command;
tb[kk] := tau;
y := AMPS[0] * command;
FOR i := 1 TO @nm1@ DO
    target := tau - THETA[i];
    p := ptr[i];
    q := (p + 1) MOD n;
    tq := tb[q];
    WHILE tq <= target DO
        p := q;
        q := (p + 1) MOD n;
        tq := tb[q];
    END_WHILE;
    ptr[i] := p;
    tp := tb[p];
    up := ub[p];
    y := y + AMPS[i] * (up + (target - tp) / (tq - tp) * (ub[q] - up));
END_FOR;
IF tau > 1.0E6 THEN  (* keeps the digits on a machine that runs for months *)
    FOR j := 0 TO n - 1 DO
        tb[j] := tb[j] - tau;
    END_FOR;
    tau := 0.0;
END_IF;
output := y;
END_FUNCTION_BLOCK
"""


def _filter_block(prec: Precision, p: str, shaper: str | None, shaper_zeta: float, f_min_hz: float) -> str:
    L = prec.st
    common = {"p": p, "T": prec.st_type, "two_pi": L(2.0 * math.pi), "max_omega_h": L(0.5),
              "finite": L(FINITE_LIMIT)}
    if shaper is None:
        text, fields = _LOWPASS, {**common, "zeta": L(0.95), "tuning": L(0.25)}
    else:
        if shaper not in SHAPERS:
            raise ValidationError(f"shaper: {shaper!r} is not one of {', '.join(SHAPERS)}")
        z = check_range("shaper_zeta", shaper_zeta, *SHAPER_ZETA_RANGE, why="design damping ratio of the shaped mode")
        amps, times = shaper_impulses(shaper, z)
        damped = math.sqrt(1.0 - z * z)
        w_min = 2.0 * math.pi * f_min_hz
        thetas = [2.0 * math.pi * c for c in times]
        buf = int(math.ceil(thetas[-1] / (w_min * damped * SHAPER_MIN_SAMPLE_TIME_S))) + 3
        fields = {**common, "kind": shaper, "nm1": str(len(amps) - 1), "amps": _arr(amps, L),
                  "phases": _arr(thetas, L), "zeta": L(z), "damped": L(damped), "w_min": L(w_min),
                  "h_min": L(SHAPER_MIN_SAMPLE_TIME_S), "buf": str(buf), "bufm1": str(buf - 1),
                  "to_real": f"DINT_TO_{prec.st_type}"}
        text = _SHAPER
    return _fill(text, fields)


def _top_block(p: str, prec: Precision, kind: str, lateral: bool) -> str:
    """``FB_<p>_CommandFilter``: the map and one filter (``kind``: LowPass or Shaper) per joystick channel."""
    T = prec.st_type
    slew_in = f"    joystick_slew_v : {T};  (* slew command [V], filtered on the lateral map *)\n" if lateral else ""
    slew_out = (f"    slew_valve_v : {T};  (* [V] *)\n    f_lateral_hz : {T};  (* lateral frequency [Hz] *)\n"
                "    lateral_clamped : BOOL;\n") if lateral else ""
    slew_var = f"    lat : FB_{p}_F_LATERAL;\n    slew : FB_{p}_{kind};\n" if lateral else ""
    slew_body = ("""lat(lift_stroke_m := lift_stroke_m, jib_stroke_m := jib_stroke_m, tip_mass_kg := tip_mass_kg,
    extension_m := extension_m);
f_lateral_hz := lat.f_hz;
lateral_clamped := lat.clamped;
slew(command := joystick_slew_v, f1_hz := lat.f_hz, sample_time_s := sample_time_s, reset := reset);
slew_valve_v := slew.output;
fault := fault OR lat.fault OR slew.fault;
""" if lateral else "")
    return f"""
(* Command filter of one crane: the map at the current pose and tip mass, and one {kind} per joystick channel
   scheduled on it (freqmap.runtime.Controller without its payload estimate, damping and valve clipping). *)
FUNCTION_BLOCK FB_{p}_CommandFilter
VAR_INPUT
    joystick_lift_v : {T};  (* [V] *)
    joystick_jib_v : {T};  (* [V] *)
{slew_in}    lift_stroke_m : {T};  (* [m] *)
    jib_stroke_m : {T};  (* [m] *)
    tip_mass_kg : {T};  (* gripper + rotator + payload [kg] *)
    extension_m : {T};  (* [m] *)
    sample_time_s : {T} := 1.0E-2;  (* the task's cycle time [s] *)
    reset : BOOL;  (* start the filters at rest at 0 V *)
END_VAR
VAR_OUTPUT
    lift_valve_v : {T};  (* [V] *)
    jib_valve_v : {T};  (* [V] *)
{slew_out}    f1_hz : {T};  (* [Hz] *)
    omega_rad_s : {T};  (* frequency the filters ran at [rad/s] *)
    clamped : BOOL;  (* an input left the validity box *)
    fault : BOOL;  (* a non-finite input or bad parameter: outputs held *)
END_VAR
VAR
    map : FB_{p}_F1;
    lift : FB_{p}_{kind};
    jib : FB_{p}_{kind};
{slew_var}END_VAR
map(lift_stroke_m := lift_stroke_m, jib_stroke_m := jib_stroke_m, tip_mass_kg := tip_mass_kg,
    extension_m := extension_m);
f1_hz := map.f_hz;
clamped := map.clamped;
lift(command := joystick_lift_v, f1_hz := map.f_hz, sample_time_s := sample_time_s, reset := reset);
jib(command := joystick_jib_v, f1_hz := map.f_hz, sample_time_s := sample_time_s, reset := reset);
lift_valve_v := lift.output;
jib_valve_v := jib.output;
omega_rad_s := lift.omega_rad_s;
fault := map.fault OR lift.fault OR jib.fault;
{slew_body}END_FUNCTION_BLOCK
"""


_MAP_NAMES = {"vertical": ("F1", "vertical (luffing-plane) map: f1, the thesis's lowest natural frequency"),
              "lateral": ("F_LATERAL", "lateral (slew sway) map, made at one slew angle")}


def export_structured_text(d: dict[str, Any], prefix: str | None = None, *, shaper: str | None = None,
                           shaper_zeta: float = DEFAULT_SHAPER_ZETA, precision_name: str = "float64",
                           coeffs_sha256: str | None = None) -> str:
    """IEC 61131-3 Structured Text: the map function block(s), the command filter and ``FB_<prefix>_CommandFilter``.

    Parameters
    ----------
    d : dict
        A coefficient-file dictionary (schema 1.x or 2.x), checked by the runtime's validation.
    prefix : str, optional
        Prefix of the function blocks' names (:func:`freqmap.codegen._common.st_prefix`); default the crane
        name made an IEC identifier.
    shaper : {None, "zv", "mzv", "zvd", "ei", "2hump_ei"}, optional
        Filter every channel with this input shaper instead of the adaptive low-pass.
    shaper_zeta : float, default 0.015
        Design damping ratio of the shaper [-].
    precision_name : {"float64", "float32"}, default "float64"
        LREAL or REAL.
    coeffs_sha256 : str, optional
        sha256 of the coefficient file, named in the opening comment.

    Returns
    -------
    str
        The source text (parses with blark, the IEC 61131-3 parser).
    """
    prec = precision(precision_name)
    v2 = check_coeffs(d)
    p = st_prefix(v2["crane"], prefix)
    made = provenance_fields(coeffs_sha256)
    maps = map_sections(v2)
    blocks = []
    for fam, sec, fmap in maps:
        suffix, what = _MAP_NAMES[fam]
        blocks.append(_BASIS_WRITERS[basis_of(sec)](f"FB_{p}_{suffix}", fmap, what, prec))
    f_min = min(fm.f_min_hz for _f, _s, fm in maps)
    blocks.append(_filter_block(prec, p, shaper, shaper_zeta, f_min))
    kind = "LowPass" if shaper is None else "Shaper"
    blocks.append(_top_block(p, prec, kind, any(f == "lateral" for f, _s, _m in maps)))
    c = lambda t: comment_text(t, closers=_ST)  # noqa: E731
    filt = "adaptive low-pass (eq. 3.24-3.28)" if shaper is None else f"input shaper '{shaper}'"
    head = (f"(* freqmap Structured Text for crane '{c(v2['crane'])}' -- generated, do not edit.\n"
            f"   Function blocks FB_{p}_*: the map(s) (eq. 3.22-3.23), the {filt} and FB_{p}_CommandFilter.\n"
            f"   Precision: {prec.name} ({prec.st_type}). Maps: {', '.join(f for f, _s, _m in maps)}.\n"
            f"   Written by freqmap {made['freqmap_version']} from the coefficient file with sha256 "
            f"{made['coeffs_sha256']}.\n"
            f"   That file: eigendata sha256 {c(v2['provenance']['source_sha256'])}, created "
            f"{c(v2['provenance']['created_utc'])}, freqmap {c(v2['provenance']['freqmap_version'])}. *)\n")
    return head + "".join(blocks)
