"""Reference vectors for an acceptance test on the target, and a C harness that replays them.

``reference_vectors(d)`` returns the files of ``freqmap export --format vectors`` as ``{name: text}``:

- ``map.csv``: inputs -> frequency of every map of the file (:meth:`freqmap.runtime.FrequencyMap.lowest_frequency_hz`,
  eq. 3.22-3.23) and the ``clamped`` flag: the box's corners and centre, random points inside it and points
  outside it (clamped);
- ``lowpass_step.csv``, ``lowpass_ramp.csv``: the adaptive low-pass (:class:`freqmap.runtime.AdaptiveLowPass2`,
  eq. 3.24-3.28) at ``SAMPLE_TIME_S`` = 10 ms from rest at 0: a unit step and a ramp, with f1 moving across the
  map's band during them (the filter follows it every sample);
- ``payload.csv`` (when the crane variant is given): the payload estimate
  (:class:`freqmap.runtime.PayloadEstimator`: eq. 3.57 force, eq. 3.54 Newton-Euler mass, Figure 4.9 hold, eq.
  4.1-4.2 average) over a short log: the lift cylinder extending while a load is picked up; its pressures are the
  static balance of the known tip mass (eq. 3.30 read backwards);
- ``<prefix>.h``: the C header in the chosen precision (:func:`freqmap.codegen.export_c_header`);
- ``replay.c``: a C99 harness that reads ``map.csv`` and the two low-pass files, recomputes them with the header
  and prints the largest deviation of each against its tolerance (exit code 0 when all pass). The payload
  estimate is reference data only: the header holds no C payload estimator (it needs the crane's kinematics);
- ``README.txt``: how to build and run the harness, the columns and the tolerances.

Every CSV starts with one ``#`` line naming the freqmap version and the coefficient file's sha256; numbers have
17 significant digits, so the values read back exactly. Tolerances: float64 1e-12 (relative for frequencies,
absolute for commands of size 1); float32 the map's stated bound and ``LOWPASS_FLOAT32_ATOL``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from freqmap.codegen._common import check_coeffs, map_sections, precision, provenance_fields
from freqmap.codegen.accuracy import random_box_points, relative_error_bound
from freqmap.codegen.c_header import LOWPASS_FLOAT32_ATOL, default_prefix, export_c_header
from freqmap.errors import ValidationError
from freqmap.runtime import AdaptiveLowPass2, PayloadEstimator, ScalarGeometry
from freqmap.runtime.frequency_map import INPUTS

__all__ = ["MAP_RANDOM_POINTS", "SAMPLE_TIME_S", "reference_vectors"]

#: Sample time of the low-pass and payload vectors [s]: a crane controller's 10 ms cycle.
SAMPLE_TIME_S = 0.01
#: Random points inside the validity box in ``map.csv`` (besides corners, centre and points outside).
MAP_RANDOM_POINTS = 400
_VALUE = {"vertical": "f1_hz", "lateral": "f_lateral_hz"}
_FLAG = {"vertical": "clamped", "lateral": "lateral_clamped"}


def _num(v: float) -> str:
    return f"{float(v):.17g}"


def _csv(head: str, columns: list[str], rows) -> str:
    return head + ",".join(columns) + "\n" + "".join(",".join(_num(v) for v in r) + "\n" for r in rows)


def _map_points(fmap) -> np.ndarray:
    """Corners and centre of the box, random points inside, and points outside every face."""
    lo = np.array([fmap.box[k][0] for k in INPUTS])
    hi = np.array([fmap.box[k][1] for k in INPUTS])
    corners = np.array([[lo[i] if (c >> i) & 1 == 0 else hi[i] for i in range(4)] for c in range(16)])
    inside = random_box_points(fmap, MAP_RANDOM_POINTS, seed=2027)
    span = np.where(hi > lo, hi - lo, 1.0)
    outside = []
    for i in range(4):
        for side in (-1, 1):
            p = 0.5 * (lo + hi)
            p[i] = (lo[i] if side < 0 else hi[i]) + side * 0.2 * span[i]
            outside.append(p)
    return np.vstack([corners, 0.5 * (lo + hi), inside, np.array(outside)])


def _map_csv(d: dict[str, Any], head: str) -> str:
    maps = map_sections(d)
    pts = _map_points(maps[0][2])
    cols, values = list(INPUTS), [pts[:, i] for i in range(4)]
    for fam, _sec, fm in maps:
        f, mask = fm.lowest_frequency_hz(*pts.T, return_mask=True)
        cols += [_VALUE[fam], _FLAG[fam]]
        values += [f, mask.astype(float)]
    return _csv(head, cols, zip(*values, strict=True))


def _f1_track(fmap, n: int) -> np.ndarray:
    """f1 [Hz] over n samples: from the band's bottom to near its top and back, with two jumps."""
    k = np.arange(n)
    lo, hi = fmap.f_min_hz, min(fmap.f_max_hz, 4.7)
    f = lo + (hi - lo) * 0.5 * (1.0 - np.cos(2.0 * math.pi * k / n))
    return np.where((k > n // 3) & (k < n // 2), 0.5 * (lo + hi), f)


def _lowpass_csv(fmap, command: np.ndarray, head: str) -> str:
    f1 = _f1_track(fmap, len(command))
    lp = AdaptiveLowPass2(SAMPLE_TIME_S)
    rows = ((SAMPLE_TIME_S, u, f, lp.step(u, f)) for u, f in zip(command, f1, strict=True))
    return _csv(head, ["sample_time_s", "command", "f1_hz", "output"], rows)


def _payload_csv(crane, head: str) -> str:
    """A 4 s log: lift stroke extending at 0.05 m/s, a load picked up at 1.5 s (over 0.2 s)."""
    geom = ScalarGeometry.from_crane(crane)
    cyl = crane.lift_cylinder
    x0, x1 = cyl.stroke_range_m
    y0, y1 = crane.jib_cylinder.stroke_range_m
    m_grip = float(crane.tip.gripper_rotator_mass_kg)
    m_load = 0.3 * (float(crane.tip.tip_mass_range_kg[1]) - m_grip)
    est = PayloadEstimator(crane, SAMPLE_TIME_S)
    p_b = 1.0e6  # rod side [Pa]
    rows = []
    for k in range(int(round(4.0 / SAMPLE_TIME_S))):
        t = k * SAMPLE_TIME_S
        x = x0 + 0.3 * (x1 - x0) + 0.05 * t
        y = 0.5 * (y0 + y1)
        m = m_grip + m_load * min(max((t - 1.5) / 0.2, 0.0), 1.0)
        booms, lever = geom.moment_terms_about_j1(x, y, 0.0)
        force = (booms + m * lever) / geom.lift_moment_arm_m(x)  # eq. 3.30 read backwards
        p_a = (force + cyl.rod_side_area_m2 * p_b) / cyl.piston_area_m2  # eq. 3.58
        mass = est.step(x, y, 0.0, p_a, p_b)
        rows.append((t, x, y, 0.0, p_a, p_b, m, est.force_n, est.raw_kg, float(est.holding), mass))
    if not all(math.isfinite(v) for r in rows for v in r):
        raise ValidationError(f"payload vectors: the kinematics of crane {crane.name!r} do not close on the log's poses")
    return _csv(head, ["time_s", "lift_stroke_m", "jib_stroke_m", "extension_m", "lift_pressure_a_pa",
                       "lift_pressure_b_pa", "true_tip_mass_kg", "force_n", "raw_kg", "holding", "mass_kg"], rows)


# The harness: fixed C text; @...@ filled in by _harness.
_HARNESS = r"""/* replay.c -- freqmap reference-vector harness for crane '@crane@' (@precision@), generated, do not edit.
 * Written by freqmap @version@ from the coefficient file with sha256 @sha@.
 * Build and run in this folder:  cc -std=c99 -O2 -o replay replay.c -lm && ./replay
 * Recomputes map.csv and lowpass_*.csv with @prefix@.h and prints the largest deviation of each file against
 * its tolerance; exit code 0 when every file passes, 1 when one does not, 2 when a file cannot be read. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include "@prefix@.h"

typedef @ctype@ real_t;
#define N_MAPS @n_maps@
static const double map_rtol[N_MAPS] = {@map_rtol@};
static const double lowpass_atol = @lowpass_atol@;

/* next data row of a CSV (lines starting with '#' and the column names skipped): its first n numbers */
static int next_row(FILE *f, double *v, int n, int *header_seen)
{
    char line[1024];
    while (fgets(line, sizeof line, f)) {
        if (line[0] == '#' || line[0] == '\n') continue;
        if (!*header_seen) { *header_seen = 1; continue; }
        char *p = line, *end;
        for (int i = 0; i < n; ++i) {
            v[i] = strtod(p, &end);
            if (end == p) return 0;
            p = (*end == ',') ? end + 1 : end;
        }
        return 1;
    }
    return 0;
}

static FILE *open_csv(const char *name)
{
    FILE *f = fopen(name, "r");
    if (!f) { printf("%s: cannot open\n", name); exit(2); }
    return f;
}

static int replay_map(void)
{
    FILE *f = open_csv("map.csv");
    double v[4 + 2 * N_MAPS], worst[N_MAPS] = {0.0};
    int header = 0, rows = 0, flags = 0, ok = 1;
    while (next_row(f, v, 4 + 2 * N_MAPS, &header)) {
        for (int m = 0; m < N_MAPS; ++m) {
            int c = 0;
            real_t x = (real_t)v[0], y = (real_t)v[1], mass = (real_t)v[2], s = (real_t)v[3];
            real_t got = m == 0 ? @prefix@_f1_hz(x, y, mass, s, &c) : @lateral_call@;
            double err = fabs((double)got - v[4 + 2 * m]) / v[4 + 2 * m];
            if (!(err <= worst[m])) worst[m] = err;  /* NaN included */
            if (c != (int)v[5 + 2 * m]) flags += 1;
        }
        rows += 1;
    }
    fclose(f);
    for (int m = 0; m < N_MAPS; ++m) {
        int pass = rows > 0 && worst[m] <= map_rtol[m] && flags == 0;
        printf("map.csv (%s): %d rows, max relative error %.3g (tolerance %.3g), clamped flags differing: %d: %s\n",
               m == 0 ? "f1_hz" : "f_lateral_hz", rows, worst[m], map_rtol[m], flags, pass ? "PASS" : "FAIL");
        ok = ok && pass;
    }
    return ok;
}

static int replay_lowpass(const char *name)
{
    FILE *f = open_csv(name);
    double v[4], worst = 0.0;
    int header = 0, rows = 0;
    @prefix@_lowpass_t s;
    while (next_row(f, v, 4, &header)) {
        if (rows == 0 && @prefix@_lowpass_init(&s, (real_t)v[0], @prefix@_lowpass_zeta, @prefix@_lowpass_tuning,
                                               (real_t)0.0) != 0) {
            printf("%s: bad sample time %g\n", name, v[0]);
            return 0;
        }
        double err = fabs((double)@prefix@_lowpass_step(&s, (real_t)v[1], (real_t)v[2]) - v[3]);
        if (!(err <= worst)) worst = err;
        rows += 1;
    }
    fclose(f);
    int pass = rows > 0 && worst <= lowpass_atol && s.bad_samples == 0;
    printf("%s: %d rows, max error %.3g (tolerance %.3g): %s\n", name, rows, worst, lowpass_atol, pass ? "PASS" : "FAIL");
    return pass;
}

int main(void)
{
    int ok = replay_map();
    ok = replay_lowpass("lowpass_step.csv") && ok;
    ok = replay_lowpass("lowpass_ramp.csv") && ok;
    printf("@payload_note@\n");
    printf("%s\n", ok ? "ALL PASS" : "FAILED");
    return ok ? 0 : 1;
}
"""

_README = """freqmap reference vectors for crane '{crane}' ({precision}), written by freqmap {version}
from the coefficient file with sha256 {sha}.

Build and run the C harness here (it includes {prefix}.h, the C header of this export):
    cc -std=c99 -O2 -o replay replay.c -lm && ./replay
It recomputes map.csv, lowpass_step.csv and lowpass_ramp.csv and prints PASS / FAIL per file (exit code 0 when
all pass). On the target, replay the same rows through its own code and compare with the same tolerances.

Files (first line '#': version and sha256; then the column names; numbers with 17 significant digits):
  map.csv           lift_stroke_m, jib_stroke_m, tip_mass_kg, extension_m -> {map_cols}
                    (clamped 1 = an input left the validity box; values are clamped into it)
  lowpass_step.csv  sample_time_s, command, f1_hz -> output: adaptive low-pass (eq. 3.24-3.28, zeta 0.95,
  lowpass_ramp.csv  tuning 0.25) from rest at 0, one row per sample, f1 moving across the band
  payload.csv       {payload}
Tolerances: map relative {map_tol}; low-pass absolute {lp_tol} (commands of size 1).
"""


def _harness(p: str, prec, maps, bounds: list[float], payload_note: str, made: dict[str, str], crane: str) -> str:
    lateral = (f"{p}_f_lateral_hz(x, y, mass, s, &c)" if len(maps) > 1 else "(real_t)0")
    fields = {"crane": crane, "precision": prec.name, "version": made["freqmap_version"], "sha": made["coeffs_sha256"],
              "prefix": p, "ctype": prec.c_type, "n_maps": str(len(maps)),
              "map_rtol": ", ".join(f"{b:.17g}" for b in bounds), "lateral_call": lateral,
              "lowpass_atol": f"{1e-12 if prec.name == 'float64' else LOWPASS_FLOAT32_ATOL:.17g}",
              "payload_note": payload_note}
    text = _HARNESS
    for k, v in fields.items():
        text = text.replace(f"@{k}@", v)
    return text


def reference_vectors(d: dict[str, Any], *, prefix: str | None = None, precision_name: str = "float64",
                      coeffs_sha256: str | None = None, crane=None) -> dict[str, str]:
    """The files of ``freqmap export --format vectors`` (module docstring) as ``{file name: text}``.

    Parameters
    ----------
    d : dict
        A coefficient-file dictionary (schema 1.x or 2.x), checked by the runtime's validation.
    prefix : str, optional
        C prefix of the header (:func:`freqmap.codegen.c_header.default_prefix` of the crane name by default).
    precision_name : {"float64", "float32"}
        Precision of the header the harness builds with; sets the tolerances.
    coeffs_sha256 : str, optional
        sha256 of the coefficient file, named in every file.
    crane : freqmap.variants.schema.CraneVariant, optional
        The file's crane variant, for ``payload.csv`` (left out without it; README.txt says so).
    """
    prec = precision(precision_name)
    v2 = check_coeffs(d)
    p = default_prefix(v2["crane"]) if prefix is None else prefix
    made = provenance_fields(coeffs_sha256)
    head = (f"# freqmap {made['freqmap_version']} reference vectors for crane '{v2['crane']}', coefficient file "
            f"sha256 {made['coeffs_sha256']}\n")
    maps = map_sections(v2)
    fmap = maps[0][2]
    n = int(round(6.0 / SAMPLE_TIME_S))
    k = np.arange(n)
    files = {"map.csv": _map_csv(v2, head),
             "lowpass_step.csv": _lowpass_csv(fmap, np.where(k < 10, 0.0, 1.0), head),
             "lowpass_ramp.csv": _lowpass_csv(fmap, np.clip((k - 10) / 300.0, 0.0, 1.0), head)}
    if crane is not None:
        files["payload.csv"] = _payload_csv(crane, head)
        payload = ("time_s, strokes, pressures (and the true tip mass) -> force_n, raw_kg, holding, mass_kg: the "
                   "payload estimate\n                    (PayloadEstimator, h = 10 ms); reference only, the "
                   "harness does not replay it")
    else:
        payload = "not written: the coefficient file's crane is not a registered variant (no kinematics)"
    bounds = [1e-12 if prec.name == "float64" else relative_error_bound(fm, prec) for _f, _s, fm in maps]
    note = "payload.csv: reference only (no C payload estimator in the header)" if crane is not None else \
        "payload.csv: not written (no crane variant)"
    files[f"{p}.h"] = export_c_header(v2, p, precision_name=precision_name, coeffs_sha256=coeffs_sha256)
    files["replay.c"] = _harness(p, prec, maps, bounds, note, made, v2["crane"])
    map_cols = ", ".join(f"{_VALUE[f]}, {_FLAG[f]}" for f, _s, _m in maps)
    files["README.txt"] = _README.format(crane=v2["crane"], precision=prec.name, version=made["freqmap_version"],
                                         sha=made["coeffs_sha256"], prefix=p, map_cols=map_cols, payload=payload,
                                         map_tol=", ".join(f"{b:.3g}" for b in bounds),
                                         lp_tol=f"{1e-12 if prec.name == 'float64' else LOWPASS_FLOAT32_ATOL:g}")
    return files

