"""C header with the command filter (issue 17): `freqmap export --format c-header --shaper KIND` writes the input
shaper's constants (the numbers of freqmap.runtime.shaper_impulses / InputShaper) and documents the ring-buffer
rule; compiled with the system cc -Werror, the constants equal Python's to 1e-12, and a C loop written from the
header's comment reproduces InputShaper sample for sample. Also the validity rule of issue 17 item 4 in C:
an extension at a jib stroke outside the k_E interval sets ``*clamped``."""

from __future__ import annotations

import math
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from freqmap.errors import ValidationError
from freqmap.fit import (
    coeffs_from_fit,
    export_c_header,
    fit_surface,
    read_eigendata,
    save_coeffs,
    sha256_file,
)
from freqmap.paths import REFERENCE_DIR
from freqmap.runtime import DEFAULT_SHAPER_ZETA, SHAPERS, FrequencyMap, InputShaper, shaper_impulses

FREQMAP = Path(sys.executable).parent / "freqmap"
CC = shutil.which("cc") or shutil.which("gcc")
needs_cc = pytest.mark.skipif(CC is None, reason="no C compiler")
ZETAS = {"zv": 0.0, "mzv": 0.03, "zvd": DEFAULT_SHAPER_ZETA, "ei": 0.1, "2hump_ei": DEFAULT_SHAPER_ZETA}


@pytest.fixture(scope="module")
def doc() -> dict:
    res = fit_surface(read_eigendata(REFERENCE_DIR / "thesis_appendix_a.csv"), crane="tj71f72",
                      extension_jib_stroke_range_m=(0.134, 0.59), extension_range_m=(0.0, 1.25))
    return coeffs_from_fit(res, source_sha256="0" * 64)


def _prefix(kind: str) -> str:
    return "s_" + kind


def _compile(tmp_path: Path, main: str, headers: dict[str, str]) -> Path:
    for name, text in headers.items():
        (tmp_path / name).write_text(text)
    (tmp_path / "main.c").write_text(main)
    exe = tmp_path / "main"
    r = subprocess.run([CC, "-std=c99", "-Wall", "-Wextra", "-Werror", "-O2", "-o", str(exe), "main.c", "-lm"],
                       capture_output=True, text=True, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    return exe


def _print_constants(p: str) -> str:
    P = p.upper()
    return f"""
    printf("{p} %d %s %.17g %.17g %.17g %ld %ld\\n", {P}_SHAPER_N, {P}_SHAPER_NAME, {p}_shaper_zeta,
           {p}_shaper_damped_ratio, {p}_shaper_max_omega_h, {p}_shaper_buffer_samples(0.002),
           {p}_shaper_buffer_samples(1e-4));
    for (int i = 0; i < {P}_SHAPER_N; ++i)
        printf("%.17g %.17g %.17g\\n", {p}_shaper_amplitudes[i], {p}_shaper_phases_rad[i],
               {p}_shaper_times_periods[i]);
"""


@needs_cc
def test_every_shaper_in_one_program_matches_python(doc, tmp_path):
    """Five headers (one per shaper, own prefix) in one program: every constant as Python's to 1e-12."""
    headers = {f"{k}.h": export_c_header(doc, prefix=_prefix(k), shaper=k, shaper_zeta=ZETAS[k]) for k in SHAPERS}
    main = "#include <stdio.h>\n" + "".join(f'#include "{k}.h"\n' for k in SHAPERS) + "int main(void) {\n" + \
        "".join(_print_constants(_prefix(k)) for k in SHAPERS) + "    return 0;\n}\n"
    out = subprocess.run([str(_compile(tmp_path, main, headers))], capture_output=True, text=True,
                         check=True).stdout.splitlines()
    fmap = FrequencyMap.from_dict(doc)
    for kind in SHAPERS:
        i = out.index(next(line for line in out if line.startswith(_prefix(kind) + " ")))
        head = out[i].split()
        amps, times = shaper_impulses(kind, ZETAS[kind])
        n = len(amps)
        assert int(head[1]) == n and head[2] == f'{kind}'
        assert float(head[3]) == pytest.approx(ZETAS[kind], rel=1e-12, abs=1e-15)
        assert float(head[4]) == pytest.approx(math.sqrt(1 - ZETAS[kind] ** 2), rel=1e-12)
        assert float(head[5]) == 0.5
        for h, got in ((0.002, head[6]), (1e-4, head[7])):  # the ring buffer InputShaper allocates
            assert int(got) == InputShaper(h, kind, zeta=ZETAS[kind], min_f1_hz=fmap.f_min_hz).buffer_samples
        rows = np.array([[float(v) for v in line.split()] for line in out[i + 1:i + 1 + n]])
        np.testing.assert_allclose(rows[:, 0], amps, rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(rows[:, 1], [2 * math.pi * t for t in times], rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(rows[:, 2], times, rtol=1e-12, atol=1e-15)
        s = InputShaper(0.002, kind, zeta=ZETAS[kind], min_f1_hz=fmap.f_min_hz)
        np.testing.assert_allclose(rows[:, 0], s.amplitudes, rtol=1e-12)
        assert abs(rows[:, 0].sum() - 1.0) < 1e-12


# A port of InputShaper.step_omega written from the rule in the header's comment (realisation "phase").
RULE_MAIN = r"""
#include <stdio.h>
#include "shaper.h"
#define NMAX 100000
static double ub[NMAX], tb[NMAX];
int main(void) {
    const double h = 0.002;
    long n = c_shaper_buffer_samples(h), k, ptr[C_SHAPER_N];
    if (n > NMAX) return 2;
    double theta_max = c_shaper_phases_rad[C_SHAPER_N - 1], tau = 0.0, u, f1;
    for (long j = 0; j < n; ++j) { ub[j] = 0.0; tb[j] = -(double)(n - 1 - j) * (theta_max + 1.0); }
    for (int i = 0; i < C_SHAPER_N; ++i) ptr[i] = n - 2;
    k = n - 1;
    double w_min = 6.283185307179586 * c_f_min_hz, w_max = c_shaper_max_omega_h / h;
    while (scanf("%lf %lf", &u, &f1) == 2) {
        double w = 6.283185307179586 * f1;
        if (w < w_min) w = w_min; else if (w > w_max) w = w_max;
        k += 1;
        tau += w * c_shaper_damped_ratio * h;
        ub[k % n] = u; tb[k % n] = tau;
        double y = c_shaper_amplitudes[0] * u;
        for (int i = 1; i < C_SHAPER_N; ++i) {
            double target = tau - c_shaper_phases_rad[i];
            long p = ptr[i];
            while (tb[(p + 1) % n] <= target) ++p;
            ptr[i] = p;
            double tp = tb[p % n], tq = tb[(p + 1) % n], up = ub[p % n];
            y += c_shaper_amplitudes[i] * (up + (target - tp) / (tq - tp) * (ub[(p + 1) % n] - up));
        }
        if (tau > 1e6) { for (long j = 0; j < n; ++j) tb[j] -= tau; tau = 0.0; }
        printf("%.17g\n", y);
    }
    return 0;
}
"""


@needs_cc
@pytest.mark.parametrize("kind", ["zvd", "2hump_ei"])
def test_the_documented_rule_reproduces_input_shaper(doc, tmp_path, kind):
    """Steps and a ramp while f1 jumps (0.2 Hz: below f_min, clamped; 0.9, 2.7 and 4 Hz): the C loop built from
    the header comment gives InputShaper's output to 1e-12."""
    exe = _compile(tmp_path, RULE_MAIN, {"shaper.h": export_c_header(doc, prefix="c", shaper=kind)})
    n = 3000
    t = np.arange(n) * 0.002
    u = np.where(t < 1.0, 5.0, np.where(t < 3.0, -2.0 + t, 0.5))
    f1 = np.select([t < 0.7, t < 1.5, t < 2.2, t < 4.0], [0.9, 2.7, 0.2, 4.0], 1.3)
    stdin = "\n".join(f"{a:.17g} {b:.17g}" for a, b in zip(u, f1, strict=True))
    got = np.array([float(v) for v in subprocess.run([str(exe)], input=stdin, capture_output=True, text=True,
                                                     check=True).stdout.split()])
    s = InputShaper(0.002, kind, zeta=DEFAULT_SHAPER_ZETA, min_f1_hz=FrequencyMap.from_dict(doc).f_min_hz)
    ref = np.array([s.step(a, b) for a, b in zip(u, f1, strict=True)])
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12)
    assert np.ptp(ref) > 4.5  # the commands really move the output


@needs_cc
def test_extension_outside_the_k_e_interval_is_clamped_in_c(doc, tmp_path):
    main = r"""
#include <stdio.h>
#include "m.h"
int main(void) {
    double x, y, m, s;
    int c;
    while (scanf("%lf %lf %lf %lf", &x, &y, &m, &s) == 4) {
        double f = m_f1_hz(x, y, m, s, &c);
        printf("%.17g %d\n", f, c);
    }
    return 0;
}
"""
    exe = _compile(tmp_path, main, {"m.h": export_c_header(doc, prefix="m")})
    pts = np.array([[0.4, 0.5, 400, 0.8], [0.4, 0.65, 400, 0.8], [0.4, 0.65, 400, 0.0], [0.4, 0.59, 400, 0.8]])
    stdin = "\n".join(" ".join(f"{v:.17g}" for v in p) for p in pts)
    got = np.array([[float(v) for v in line.split()] for line in subprocess.run(
        [str(exe)], input=stdin, capture_output=True, text=True, check=True).stdout.splitlines()])
    fmap = FrequencyMap.from_dict(doc)
    f, mask = fmap.lowest_frequency_hz(*pts.T, return_mask=True)
    np.testing.assert_allclose(got[:, 0], f, rtol=1e-12, atol=0)
    np.testing.assert_array_equal(got[:, 1].astype(bool), [False, True, False, False])
    np.testing.assert_array_equal(mask, [False, True, False, False])


@pytest.mark.slow
def test_cli_export_shaper_and_its_refusals(doc, tmp_path):
    p = save_coeffs(doc, tmp_path / "c.json")
    r = subprocess.run([str(FREQMAP), "export", str(p), "--format", "c-header", "--shaper", "zvd", "--shaper-zeta",
                        "0.02"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    sha = sha256_file(p)
    assert r.stdout == export_c_header(doc, shaper="zvd", shaper_zeta=0.02, coeffs_sha256=sha)
    assert "#define TJ71F72_SHAPER_N 3" in r.stdout and "tj71f72_shaper_amplitudes[TJ71F72_SHAPER_N]" in r.stdout
    assert "ring buffer" in r.stdout and "input shaper 'zvd'" in r.stdout
    plain = subprocess.run([str(FREQMAP), "export", str(p)], capture_output=True, text=True).stdout
    assert plain == export_c_header(doc, coeffs_sha256=sha) and "shaper" not in plain
    r = subprocess.run([str(FREQMAP), "export", str(p), "--shaper", "ei2"], capture_output=True, text=True)
    assert r.returncode == 2 and r.stderr.splitlines() == [  # a choice --help lists: a usage error, error + hint
        "error: Invalid value for '--shaper': 'ei2' is not one of 'zv', 'mzv', 'zvd', 'ei', '2hump_ei'.",
        "hint: freqmap export --help"], r.stderr
    for args, part in (
                       (["--shaper", "zvd", "--format", "csv"], "--shaper goes into a C header only"),
                       (["--shaper-zeta", "0.02"], "--shaper-zeta is the design damping of a shaper"),
                       (["--shaper", "zvd", "--shaper-zeta", "0.5"],
                        "--shaper-zeta = 0.5 is outside the allowed range [0, 0.3]")):
        r = subprocess.run([str(FREQMAP), "export", str(p), *args], capture_output=True, text=True)
        assert r.returncode == 2 and r.stderr.startswith("error: ") and len(r.stderr.strip().splitlines()) == 1
        assert part in r.stderr, r.stderr
    with pytest.raises(ValidationError, match="shaper: 'zz' is not one of"):
        export_c_header(doc, shaper="zz")
    with pytest.raises(ValidationError, match=r"shaper_zeta = -0.1 is outside the allowed range"):
        export_c_header(doc, shaper="zv", shaper_zeta=-0.1)
