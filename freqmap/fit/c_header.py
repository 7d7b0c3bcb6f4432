"""Export a coefficient file as a C99 header: the coefficients, the validity box and ``freqmap_f1_hz()``.

The header is what goes onto a controller programmed in C. ``freqmap_f1_hz`` is
:meth:`freqmap.runtime.FrequencyMap.lowest_frequency_hz` in C: the same clamping to the validity box, the
same eq. 3.22 sum, eq. 3.23 inside the stored jib-stroke interval and the floor at ``f_min_hz``. Floats are
printed with ``%.17g``, so the C constants are the file's doubles exactly.
"""

from __future__ import annotations

import re
from typing import Any

from freqmap.fit.validation import validate_coeffs

__all__ = ["export_c_header"]

#: Inputs in the order of ``freqmap_box_min`` / ``freqmap_box_max`` and of ``freqmap_f1_hz``'s arguments.
_ORDER = ("lift_stroke_m", "jib_stroke_m", "tip_mass_kg", "extension_m")

# The evaluation: fixed C text, independent of the coefficients (they are the static arrays above it).
_F1_FUNCTION = """static inline double freqmap_ipow_(double x, int n)
{
    double p = 1.0;
    for (int i = 0; i < n; ++i) p *= x;
    return p;
}

static inline double freqmap_f1_hz(double lift_stroke_m, double jib_stroke_m, double tip_mass_kg,
                                   double extension_m, int *clamped)
{
    double v[4] = {lift_stroke_m, jib_stroke_m, tip_mass_kg, extension_m};
    int c = 0;
    for (int i = 0; i < 4; ++i) {
        if (!isfinite(v[i])) {
            if (clamped) *clamped = -1;
            return NAN;
        }
        if (v[i] < freqmap_box_min[i]) { v[i] = freqmap_box_min[i]; c = 1; }
        else if (v[i] > freqmap_box_max[i]) { v[i] = freqmap_box_max[i]; c = 1; }
    }
    double p[FREQMAP_N_STAGE1];
    for (int j = 0; j < FREQMAP_N_STAGE1; ++j)  /* eq. 3.16 */
        p[j] = freqmap_ipow_(v[0], freqmap_stage1_exp_x[j]) * freqmap_ipow_(v[1], freqmap_stage1_exp_y[j]);
    double me = v[2] + freqmap_m_offset_kg;
    double f = 0.0;
    for (int k = 0; k < FREQMAP_N_STAGE2; ++k) {  /* eq. 3.22 */
        double s = 0.0;
        for (int j = 0; j < FREQMAP_N_STAGE1; ++j) s += freqmap_a[k][j] * p[j];
        f += pow(me, freqmap_stage2_exp[k]) * s;
    }
    if (v[1] >= freqmap_ext_jib_stroke_min_m && v[1] <= freqmap_ext_jib_stroke_max_m)
        f -= freqmap_k_e_hz_per_m * v[3];  /* eq. 3.23 */
    if (!(f > freqmap_f_min_hz)) f = freqmap_f_min_hz;
    if (clamped) *clamped = c;
    return f;
}
"""


def _c(v: float) -> str:
    """A C double literal that reads back as the same double (``%.17g``, with ``.0`` added to integers)."""
    s = f"{float(v):.17g}"
    return s if any(ch in s for ch in ".en") else s + ".0"


def _comment(d: dict[str, Any]) -> str:
    """The header's opening comment: what the function computes and where the numbers come from."""
    prov = d["provenance"]
    return f"""/* freqmap coefficient header for crane '{d["crane"]}' -- generated, do not edit.
 * Lowest natural frequency f1 [Hz] (Kovanen 2003, eq. 3.22-3.23):
 *   F = sum_k M_k(m_e) * sum_j a[k][j] * X^ex[j] * Y^ey[j] - k_E * s_E,  m_e = m + m_offset_kg
 * stage-1 basis '{d["stage1_basis"]["name"]}', stage-2 basis '{d["stage2_basis"]["name"]}'.
 * source sha256 {prov["source_sha256"]}, created {prov["created_utc"]}, freqmap {prov["freqmap_version"]}.
 * Inputs: lift_stroke_m [m], jib_stroke_m [m], tip_mass_kg [kg] (gripper + rotator + payload), extension_m [m].
 */
"""


def _constants(d: dict[str, Any]) -> str:
    """The ``#define``s and ``static const`` arrays: sizes, box, offset, k_E, f_min, exponents, matrix a."""
    major, minor = d["schema_version"].split(".")
    e1 = d["stage1_basis"]["terms"]
    e2 = d["stage2_basis"]["terms"]
    box = d["validity_box"]
    ext = d["extension"]
    a_rows = ",\n".join("    {" + ", ".join(_c(v) for v in row) + "}" for row in d["coefficients"])
    return f"""#define FREQMAP_COEFFS_SCHEMA_VERSION_MAJOR {int(major)}
#define FREQMAP_COEFFS_SCHEMA_VERSION_MINOR {int(minor)}
#define FREQMAP_N_STAGE1 {len(e1)}
#define FREQMAP_N_STAGE2 {len(e2)}

/* validity box, order: lift_stroke_m, jib_stroke_m, tip_mass_kg, extension_m */
static const double freqmap_box_min[4] = {{{", ".join(_c(box[k][0]) for k in _ORDER)}}};
static const double freqmap_box_max[4] = {{{", ".join(_c(box[k][1]) for k in _ORDER)}}};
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
"""


def export_c_header(d: dict[str, Any]) -> str:
    """C99 header with the coefficients (``%.17g``), the box and ``freqmap_f1_hz()``.

    ``freqmap_f1_hz`` clamps its inputs to the validity box exactly as
    :meth:`freqmap.runtime.FrequencyMap.lowest_frequency_hz` does, applies eq. 3.23 inside the stored
    jib-stroke interval and floors at ``f_min_hz``; ``*clamped`` is 1 if an input was clamped, 0 if not,
    and -1 (with a NaN result) for a non-finite input, where the Python runtime raises ValueError.

    Parameters
    ----------
    d : dict
        A coefficient-file dictionary (validated first).

    Returns
    -------
    str
        The header text; the include guard is ``FREQMAP_COEFFS_<CRANE>_H``.
    """
    validate_coeffs(d)
    guard = f"FREQMAP_COEFFS_{re.sub(r'[^A-Za-z0-9]', '_', d['crane']).upper()}_H"
    return (f"{_comment(d)}#ifndef {guard}\n#define {guard}\n\n#include <math.h>\n\n{_constants(d)}\n"
            f"{_F1_FUNCTION}\n#endif /* {guard} */\n")
