"""`freqmap export --precision float32`: the float header compiles with gcc -std=c99 -Wall -Werror
-Wdouble-promotion -Wconversion, its map is within the relative error bound its comment states (and that bound is
<= 1e-4) at random points of the validity box, and its low-pass is stable and follows the double filter at 1 ms
and 10 ms sample times. The double header's low-pass is AdaptiveLowPass2 to 1e-12."""

from __future__ import annotations

import math
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from freqmap.codegen import PRECISIONS, export_c_header
from freqmap.codegen.accuracy import random_box_points
from freqmap.codegen.c_header import LOWPASS_FLOAT32_ATOL as STATED_ATOL
from freqmap.runtime import AdaptiveLowPass2, FrequencyMap

GCC = shutil.which("gcc")
pytestmark = pytest.mark.skipif(GCC is None, reason="no gcc")
FLAGS = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-Wdouble-promotion", "-Wconversion", "-O2"]

MAIN = r"""
#include <stdio.h>
#include "m.h"
/* "m X Y m s_E" -> f [clamped] of both maps; "l h f1 u" -> one low-pass step (filter re-initialised when h changes) */
int main(void) {
    char op;
    double a, b, c, d;
    m_lowpass_t s;
    double h_now = -1.0;
    if (m_lowpass_init(&s, (T)0.01, m_lowpass_zeta, m_lowpass_tuning, (T)0.0) != 0) return 3;
    while (scanf(" %c %lf %lf %lf %lf", &op, &a, &b, &c, &d) == 5) {
        if (op == 'm') {
            int c1 = 0;
            T f = m_f1_hz((T)a, (T)b, (T)c, (T)d, &c1);
            printf("%.17g %d\n", (double)f, c1);
        } else {
            if (a != h_now) {
                if (m_lowpass_init(&s, (T)a, m_lowpass_zeta, m_lowpass_tuning, (T)0.0) != 0) return 3;
                h_now = a;
            }
            printf("%.17g\n", (double)m_lowpass_step(&s, (T)c, (T)b));
        }
    }
    return 0;
}
"""


def _build(tmp_path: Path, header: str, ctype: str) -> Path:
    (tmp_path / "m.h").write_text(header)
    (tmp_path / "main.c").write_text(f"typedef {ctype} T;\n" + MAIN)
    exe = tmp_path / "main"
    r = subprocess.run([GCC, *FLAGS, "-o", str(exe), "main.c", "-lm"], capture_output=True, text=True, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    return exe


def _run(exe: Path, lines: list[str]) -> list[str]:
    r = subprocess.run([str(exe)], input="\n".join(lines) + "\n", capture_output=True, text=True, check=True)
    return r.stdout.splitlines()


def _stated_bound(header: str) -> float:
    return float(re.search(r"ACCURACY_BOUNDS vertical=(\S+)", header).group(1))


def test_float32_map_within_its_stated_bound(patu, tmp_path):
    header = export_c_header(patu, prefix="m", precision_name="float32")
    bound = _stated_bound(header)
    assert 0 < bound <= 1e-4
    code = re.sub(r"/\*.*?\*/", "", header, flags=re.S)
    assert "static const float m_a[" in header and "double" not in code
    exe = _build(tmp_path, header, "float")
    fm = FrequencyMap.from_dict(patu)
    pts = random_box_points(fm, 20000, seed=12345)  # other points than the header's own measurement (seed 0)
    got = np.array([float(line.split()[0]) for line in _run(exe, [
        "m " + " ".join(f"{v:.17g}" for v in p) for p in pts])])
    ref = fm.lowest_frequency_hz(*pts.T)
    err = np.abs(got - ref) / ref
    assert err.max() <= bound, (err.max(), bound)
    assert err.max() > 1e-9  # really single precision (a double evaluation would be ~1e-16)
    measured = float(re.search(r"measured max (\S+) at 20000", header).group(1))
    assert measured <= bound and 0.1 < err.max() / measured < 10


def test_float32_map_clamps_and_flags_as_the_runtime(patu, tmp_path):
    exe = _build(tmp_path, export_c_header(patu, prefix="m", precision_name="float32"), "float")
    fm = FrequencyMap.from_dict(patu)
    pts = np.array([[0.1, 0.3, 200.0, 0.0], [-5.0, 0.3, 200.0, 0.0], [0.1, 9.0, -50.0, 0.0], [0.1, 0.3, 1e4, 2.0]])
    out = [line.split() for line in _run(exe, ["m " + " ".join(f"{v:.17g}" for v in p) for p in pts] +
                                         ["m nan 0.3 200 0"])]
    f, mask = fm.lowest_frequency_hz(*pts.T, return_mask=True)
    np.testing.assert_allclose([float(o[0]) for o in out[:4]], f, rtol=1e-6)
    assert [int(o[1]) for o in out[:4]] == mask.astype(int).tolist() == [0, 1, 1, 1]
    assert out[4][1] == "-1" and out[4][0].lower().lstrip("-") == "nan"


def _steps(h: float, f1_hz: float | np.ndarray, seconds: float = 24.0):
    """Unit step at 0.05 s, from 6 s a ramp down to -1 over 4 s, held (settled at f_min_hz by 24 s)."""
    n = int(round(seconds / h))
    t = np.arange(n) * h
    u = np.where(t < 0.05, 0.0, 1.0) - np.clip((t - 6.0) / 4.0, 0.0, 1.0) * 2.0
    f1 = np.broadcast_to(np.asarray(f1_hz, dtype=float), u.shape)
    return u, f1


#: Tolerance of the float low-pass against the double one, for commands of size 1 [command unit] (the C header's
#: comment states it): measured max 1.0e-5 at h = 1 ms (f1 = f_min_hz, the slowest filter: the most samples to
#: accumulate the rounding of d), 6.3e-6 at 1 Hz, 2e-7 at 10 Hz; at h = 10 ms 7.8e-7 .. 6e-8. Settled at a
#: constant command within 4e-8. For a +/-10 V valve command 2e-5 is 0.2 mV, below a 12-bit DAC's step.
LOWPASS_FLOAT32_ATOL = 2e-5
assert STATED_ATOL == LOWPASS_FLOAT32_ATOL


@pytest.mark.parametrize("h", [0.001, 0.01])
def test_float32_lowpass_follows_the_double_filter(patu, tmp_path, h):
    exe = _build(tmp_path, export_c_header(patu, prefix="m", precision_name="float32"), "float")
    fm = FrequencyMap.from_dict(patu)
    cases = [fm.f_min_hz, 1.0, 4.7, fm.f_max_hz]
    lines, refs = [], []
    for f in cases:
        u, f1 = _steps(h, f)
        lines += [f"l {h:.17g} {b:.17g} {a:.17g} 0" for a, b in zip(u, f1, strict=True)]
        lp = AdaptiveLowPass2(h)
        refs.append(np.array([lp.step(a, b) for a, b in zip(u, f1, strict=True)]))
        h = h * (1 + 1e-12) if f != cases[-1] else h  # a new h re-initialises the C filter for the next case
    got = np.array([float(v) for v in _run(exe, lines)])
    ref = np.concatenate(refs)
    assert np.max(np.abs(got - ref)) <= LOWPASS_FLOAT32_ATOL
    ends = np.cumsum([len(r) for r in refs]) - 1
    assert np.max(np.abs(got[ends] - ref[ends])) <= 1e-6  # settled at -1: no dead band (compensated y)


def test_float32_lowpass_with_jumping_f1(patu, tmp_path):
    exe = _build(tmp_path, export_c_header(patu, prefix="m", precision_name="float32"), "float")
    h = 0.01
    u, _ = _steps(h, 1.0)
    f1 = np.where(np.arange(len(u)) % 150 < 70, 0.5, 4.0)
    got = np.array([float(v) for v in _run(exe, [f"l {h:.17g} {b:.17g} {a:.17g} 0" for a, b in zip(u, f1, strict=True)])])
    lp = AdaptiveLowPass2(h)
    ref = np.array([lp.step(a, b) for a, b in zip(u, f1, strict=True)])
    assert np.max(np.abs(got - ref)) <= LOWPASS_FLOAT32_ATOL


@pytest.mark.parametrize("h", [0.001, 0.01])
def test_float32_lowpass_coefficients_are_stable(patu, h):
    """The per-sample map (y, d) -> (y', d') with the coefficients rounded to float as the C code rounds them:
    spectral radius < 1 from f_min_hz to the Nyquist guard (independent computation in numpy)."""
    f32 = np.float32
    fm = FrequencyMap.from_dict(patu)
    w_lo, w_hi = 0.25 * 2 * math.pi * fm.f_min_hz, 0.5 / h
    radii = []
    for w in np.geomspace(w_lo, w_hi, 400):
        a = f32(f32(w) * (f32(0.5) * f32(h)))
        tz = f32(f32(2.0) * f32(0.95)) * a
        num, den = f32(f32(f32(1.0) - tz) - a * a), f32(f32(f32(1.0) + tz) + a * a)
        c1, c2, a = float(num) / float(den), float(a) / float(den), float(a)
        m = np.array([[1.0 - 2.0 * a * c2, a * (1.0 + c1)], [-2.0 * c2, c1]])
        radii.append(max(abs(np.linalg.eigvals(m))))
    assert max(radii) < 1.0 - 1e-5, max(radii)


def test_double_lowpass_is_adaptive_lowpass2(patu, tmp_path):
    exe = _build(tmp_path, export_c_header(patu, prefix="m"), "double")
    h = 0.002
    u, _ = _steps(h, 1.0, seconds=6.0)
    f1 = np.where(np.arange(len(u)) % 97 < 40, 0.9, 3.1)
    got = np.array([float(v) for v in _run(exe, [f"l {h:.17g} {b:.17g} {a:.17g} 0" for a, b in zip(u, f1, strict=True)])])
    lp = AdaptiveLowPass2(h)
    np.testing.assert_allclose(got, [lp.step(a, b) for a, b in zip(u, f1, strict=True)], rtol=0, atol=1e-12)


def test_float_literals_read_back_as_the_rounded_value():
    p = PRECISIONS["float32"]
    for v in (0.1, 1 / 3, 2.5e-7, -123456.789, 1e30):
        assert np.float32(float(p.c(v).rstrip("f"))) == np.float32(v) and p.c(v).endswith("f")
    assert PRECISIONS["float64"].c(0.1) == "0.10000000000000001"


def test_float32_header_with_shaper_and_lateral_map_compiles_strictly(two_maps, tmp_path):
    header = export_c_header(two_maps, prefix="m", shaper="2hump_ei", precision_name="float32")
    assert re.search(r"ACCURACY_BOUNDS vertical=\S+ lateral=\S+", header)
    (tmp_path / "m.h").write_text(header)
    (tmp_path / "main.c").write_text(r"""
#include <stdio.h>
#include "m.h"
int main(void) {
    int c = 0;
    float f = m_f_lateral_hz(0.1f, 0.3f, 200.0f, 0.0f, &c);
    long n = m_shaper_buffer_samples(0.01f) + m_lat_shaper_buffer_samples(0.01f);
    printf("%.9g %ld %d\n", (double)f, n, M_SHAPER_N);
    return 0;
}
""")
    r = subprocess.run([GCC, *FLAGS, "-o", "main", "main.c", "-lm"], cwd=tmp_path, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    f, n, k = subprocess.run(["./main"], cwd=tmp_path, capture_output=True, text=True, check=True).stdout.split()
    ref = FrequencyMap.from_dict(two_maps, "lateral").lowest_frequency_hz(0.1, 0.3, 200.0)
    assert abs(float(f) - ref) / ref < 1e-4 and int(k) == 4 and int(n) > 100
