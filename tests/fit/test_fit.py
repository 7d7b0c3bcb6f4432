"""Two-stage surface fit (freqmap.fit.surface): thesis acceptance, exact recovery, independent checks, glitches."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import scipy.linalg
from numpy.testing import assert_allclose

from freqmap.errors import UnknownNameError, ValidationError
from freqmap.fit import map_section
from freqmap.fit import surface as F
from freqmap.paths import REFERENCE_DIR

APPENDIX_A = REFERENCE_DIR / "thesis_appendix_a.csv"
FREQMAP = Path(sys.executable).parent / "freqmap"


@pytest.fixture(scope="module")
def table() -> pd.DataFrame:
    return F.read_eigendata(APPENDIX_A)


def synthetic(a, masses, *, offset=250.0, noise=0.0, seed=0, ext=None):
    """Tidy table generated from matrix a (thesis bases) on a 6 x 5 stroke grid per mass."""
    rng = np.random.default_rng(seed)
    xg, yg = np.meshgrid(np.linspace(0.05, 0.6, 6), np.linspace(0.1, 0.7, 5))
    x, y = xg.ravel(), yg.ravel()
    rows = []
    b1, b2 = F.get_basis(1, "thesis-quadratic"), F.get_basis(2, "thesis")
    for m in masses:
        f = F.evaluate_surface(a, b1, b2, offset, x, y, np.full_like(x, m)) + noise * rng.standard_normal(x.size)
        rows.append(pd.DataFrame({"crane": "syn", "lift_stroke_m": x, "jib_stroke_m": y, "extension_m": 0.0,
                                  "tip_mass_kg": float(m), "f1_hz": f, "status": "ok"}))
    if ext is not None:
        k, s = ext
        m = np.full(s.size, masses[1], dtype=float)
        xs, ys = np.full(s.size, 0.3), np.full(s.size, 0.4)
        f = F.evaluate_surface(a, b1, b2, offset, xs, ys, m) - k * s
        rows.append(pd.DataFrame({"crane": "syn", "lift_stroke_m": xs, "jib_stroke_m": ys, "extension_m": s,
                                  "tip_mass_kg": m, "f1_hz": f, "status": "ok"}))
    return pd.concat(rows, ignore_index=True)


A_TRUE = np.array(
    [
        [1.0, 0.5, 1.2, -0.4, 0.3, 0.8],
        [400.0, -100.0, 150.0, 50.0, -30.0, 80.0],
        [-2e-7, 1e-7, 3e-7, -1e-7, 2e-7, 1e-7],
    ]
)


def print_table(res: F.SurfaceFit) -> None:
    d = res.diagnostics
    print(f"\n{res.crane}: residual = fitted - simulated [Hz], m_offset {res.m_offset_kg:g} kg")
    print(f"{'mass kg':>8} {'n':>4} {'min':>8} {'max':>8} {'rms':>8} {'cv_rms':>8}")
    for p in d.per_mass:
        s = p.stats
        print(f"{p.tip_mass_kg:8g} {s.count:4d} {s.min_hz:8.4f} {s.max_hz:8.4f} {s.rms_hz:8.4f} {p.cv_rms_hz:8.4f}")
    o = d.overall
    print(f"{'all':>8} {o.count:4d} {o.min_hz:8.4f} {o.max_hz:8.4f} {o.rms_hz:8.4f} {d.cv_rms_hz:8.4f}  {d.cv_note}")
    for g in res.glitches:
        print(f"  glitch: m={g.tip_mass_kg:g} X={g.lift_stroke_m} Y={g.jib_stroke_m} f1={g.f1_hz} "
              f"r_loo={g.residual_hz:+.3f} z={g.robust_z:+.1f}")


# ------------------------------------------------------------------------------ thesis acceptance
def test_patu655_acceptance_min_max_error(table):
    res = F.fit_surface(table, crane="patu655")
    print_table(res)
    o = res.diagnostics.overall
    assert o.count == 135
    assert_allclose(o.min_hz, -0.28, atol=0.01)  # thesis section 3.2.2: -0.28 Hz ... +0.36 Hz
    assert_allclose(o.max_hz, 0.36, atol=0.01)
    worst = res.diagnostics.per_mass[2]
    assert worst.tip_mass_kg == 400.0
    assert_allclose([worst.stats.min_hz, worst.stats.max_hz], [-0.283, 0.365], atol=0.001)


def test_patu655_error_independent_of_mass_offset(table):
    """Three masses and three stage-2 terms: stage 2 interpolates, the offset cannot matter."""
    ref = F.fit_surface(table, crane="patu655").diagnostics.overall
    for off in (10.0, 1000.0):
        o = F.fit_surface(table, crane="patu655", m_offset_kg=off).diagnostics.overall
        assert_allclose([o.min_hz, o.max_hz, o.rms_hz], [ref.min_hz, ref.max_hz, ref.rms_hz], atol=1e-9)


def test_patu655_cv_not_available(table):
    d = F.fit_surface(table, crane="patu655").diagnostics
    assert np.isnan(d.cv_rms_hz)
    assert "n/a" in d.cv_note and ">= 4" in d.cv_note
    assert all(np.isnan(p.cv_rms_hz) for p in d.per_mass)


@pytest.mark.parametrize("crane", ["tj71f72", "tj71f100"])
def test_tj_cranes_sanity(table, crane):
    res = F.fit_surface(table, crane=crane)
    print_table(res)
    d = res.diagnostics
    assert d.overall.rms_hz < 0.2
    assert np.isfinite(d.cv_rms_hz) and d.cv_rms_hz < 0.3
    assert d.overall.count == 100 if crane == "tj71f72" else 80


def test_default_offset_near_cv_optimum(table):
    """The documented CV evidence: 250 kg beats 100 kg and 400 kg on TJ71F72 (pooled LOMO RMS)."""
    cv = {off: F.fit_surface(table, crane="tj71f72", m_offset_kg=off).diagnostics.cv_rms_hz
          for off in (100.0, F.DEFAULT_MASS_OFFSET_KG, 400.0)}
    print("\nTJ71F72 CV RMS by offset [Hz]:", cv)
    assert_allclose(cv[250.0], 0.0959, atol=0.001)
    assert cv[250.0] < cv[100.0] and cv[250.0] < cv[400.0]


# ------------------------------------------------------------------------------ exact recovery
def test_exact_recovery_from_basis_span():
    masses = [0.0, 200.0, 400.0, 600.0, 800.0]
    res = F.fit_surface(synthetic(A_TRUE, masses))
    row = np.abs(A_TRUE).max(axis=1, keepdims=True)  # rows differ by 1e9 in size
    assert_allclose(res.a / row, A_TRUE / row, atol=1e-9)
    d = res.diagnostics
    assert_allclose([d.overall.min_hz, d.overall.max_hz, d.overall.rms_hz], 0.0, atol=1e-9)
    assert_allclose(d.cv_rms_hz, 0.0, atol=1e-8)
    assert res.glitches == ()
    assert res.k_e_source == "default" and res.k_e_hz_per_m == F.DEFAULT_EXTENSION_SLOPE_HZ_PER_M


def test_extension_slope_recovered():
    s = np.linspace(0.2, 2.0, 7)
    res = F.fit_surface(synthetic(A_TRUE, [0.0, 200.0, 400.0, 600.0], ext=(0.123, s)),
                        extension_jib_stroke_range_m=(0.3, 0.5))
    assert res.k_e_source == "fitted"
    assert_allclose(res.k_e_hz_per_m, 0.123, atol=1e-9)
    assert res.box["extension_m"] == (0.0, 2.0)
    assert res.extension_jib_stroke_range_m == (0.3, 0.5)
    assert_allclose(res.diagnostics.extension.rms_hz, 0.0, atol=1e-9)
    assert res.diagnostics.extension.count == 7


def test_extension_rows_outside_interval_are_not_fitted():
    s = np.linspace(0.2, 2.0, 7)
    res = F.fit_surface(synthetic(A_TRUE, [0.0, 200.0, 400.0, 600.0], ext=(0.123, s)),
                        extension_jib_stroke_range_m=(0.5, 0.7), extension_slope_hz_per_m=0.2)
    assert res.k_e_source == "default" and res.k_e_hz_per_m == 0.2


# ------------------------------------------------------------------------------ independent checks
def test_stage1_against_polyvander2d_and_scipy(table):
    h = table[(table.crane == "patu655") & (table.tip_mass_kg == 200)]
    x, y, f = (h[c].to_numpy(float) for c in ("lift_stroke_m", "jib_stroke_m", "f1_hz"))
    v = np.polynomial.polynomial.polyvander2d(x, y, [2, 2])  # column i*3 + j is x^i y^j
    order = [(0, 0), (1, 0), (0, 1), (2, 0), (1, 1), (0, 2)]  # eq. 3.16
    p = v[:, [i * 3 + j for i, j in order]]
    c_ref = scipy.linalg.lstsq(p, f, lapack_driver="gelsy")[0]
    assert_allclose(F.fit_stage1(x, y, f, F.get_basis(1, "thesis-quadratic")), c_ref, rtol=1e-10, atol=1e-10)


def test_stage2_against_direct_solve_and_normal_equations():
    rng = np.random.default_rng(3)
    c = rng.normal(size=(3, 6))
    m = np.array([0.0, 200.0, 400.0])
    me = m + 250.0
    mm = np.stack([np.ones(3), 1.0 / me, me**2], axis=1)  # eq. 3.19 written out
    assert_allclose(F.fit_stage2(m, c, F.get_basis(2, "thesis"), 250.0), np.linalg.solve(mm, c), rtol=1e-9)
    c5 = rng.normal(size=(5, 6))
    m5 = np.array([0.0, 200.0, 400.0, 600.0, 800.0])
    me5 = (m5 + 250.0) / 1000.0  # scaled normal equations, then unscaled
    mm5 = np.stack([np.ones(5), 1.0 / me5, me5**2], axis=1)
    a_scaled = np.linalg.solve(mm5.T @ mm5, mm5.T @ c5)
    a_ref = a_scaled * np.array([[1.0], [1000.0], [1e-6]])
    assert_allclose(F.fit_stage2(m5, c5, F.get_basis(2, "thesis"), 250.0), a_ref, rtol=1e-8)


def test_evaluate_is_p_dot_m_a():
    b1, b2 = F.get_basis(1, "thesis-quadratic"), F.get_basis(2, "thesis")
    x, y, m = 0.3, 0.4, 300.0
    p = np.array([1, x, y, x * x, x * y, y * y])
    me = m + 250.0
    mv = np.array([1, 1 / me, me * me])
    assert_allclose(F.evaluate_surface(A_TRUE, b1, b2, 250.0, x, y, m), p @ (mv @ A_TRUE), rtol=1e-13)


def test_other_bases_fit(table):
    for s1, s2 in [("cubic", "thesis"), ("thesis-quadratic", "inverse-sqrt"), ("linear", "quadratic")]:
        res = F.fit_surface(table, crane="tj71f72", stage1_basis=s1, stage2_basis=s2)
        assert res.a.shape == (res.stage2.size, res.stage1.size)
        assert res.diagnostics.overall.rms_hz < 0.2


# ------------------------------------------------------------------------------ glitches
def test_glitch_detector_flags_injected_outlier_only():
    t = synthetic(A_TRUE, [0.0, 200.0, 400.0, 600.0], noise=0.005, seed=1)
    assert F.fit_surface(t).glitches == ()
    t.loc[40, "f1_hz"] += 0.3
    res = F.fit_surface(t)
    assert len(res.glitches) == 1
    g = res.glitches[0]
    assert (g.tip_mass_kg, g.lift_stroke_m, g.jib_stroke_m) == (
        t.tip_mass_kg[40], t.lift_stroke_m[40], t.jib_stroke_m[40])
    assert g.residual_hz < -0.2  # fitted - simulated: the point is too high
    ex = F.fit_surface(t, exclude_glitches=True)
    assert ex.n_excluded_glitches == 1 and ex.diagnostics_before_exclusion is not None
    assert ex.diagnostics.overall.count == res.diagnostics.overall.count - 1
    assert ex.diagnostics.overall.rms_hz < 0.5 * res.diagnostics.overall.rms_hz


def test_glitch_detector_flags_appendix_a_misprint(table):
    res = F.fit_surface(table, crane="tj71f100")
    hits = [(g.tip_mass_kg, g.lift_stroke_m, g.jib_stroke_m) for g in res.glitches]
    assert (300.0, 0.185, 0.73) in hits
    ex = F.fit_surface(table, crane="tj71f100", exclude_glitches=True)
    print_table(ex)
    assert ex.diagnostics.overall.rms_hz < res.diagnostics.overall.rms_hz


# ------------------------------------------------------------------------------ bad input
def test_rejects_missing_columns(table):
    with pytest.raises(ValidationError, match="f1_hz"):
        F.fit_surface(table.drop(columns="f1_hz"), crane="patu655")


def test_rejects_nan(table):
    t = table.copy()
    t.loc[3, "f1_hz"] = np.nan
    with pytest.raises(ValidationError, match="f1_hz.*non-finite"):
        F.fit_surface(t, crane="patu655")


def test_status_not_ok_excluded_and_counted(table):
    t = table.copy()
    t.loc[[3, 4], "status"] = "failed"
    t.loc[3, "f1_hz"] = np.nan  # failed rows may carry NaN; they are never fitted
    res = F.fit_surface(t, crane="patu655")
    assert res.n_excluded_status == 2
    assert res.diagnostics.overall.count == 133


def test_rejects_too_few_points_and_masses(table):
    t = table[table.crane == "patu655"]
    with pytest.raises(ValidationError, match="5 point"):
        F.fit_surface(pd.concat([t[t.tip_mass_kg > 0], t[t.tip_mass_kg == 0].iloc[:5]]))
    with pytest.raises(ValidationError, match="need at least 3 masses"):
        F.fit_surface(t[t.tip_mass_kg < 400])


def test_mass_offset_zero_rules(table):
    with pytest.raises(ValidationError, match="m_offset_kg = 0 is not allowed.*0 kg"):
        F.fit_surface(table, crane="tj71f72", m_offset_kg=0.0)
    res = F.fit_surface(table, crane="tj71f100", m_offset_kg=0.0)  # all masses > 0
    assert res.m_offset_kg == 0.0 and res.box["tip_mass_kg"] == (300.0, 1000.0)
    with pytest.raises(ValidationError, match="m_offset_kg"):
        F.fit_surface(table, crane="tj71f100", m_offset_kg=-1.0)


def test_unknown_names(table):
    with pytest.raises(UnknownNameError, match="cubic.*thesis-quadratic"):
        F.fit_surface(table, crane="patu655", stage1_basis="quartic")
    with pytest.raises(UnknownNameError, match="valid: inverse, inverse-sqrt, quadratic, thesis"):
        F.get_basis(2, "nope")
    with pytest.raises(UnknownNameError, match="patu655, tj71f100, tj71f72"):
        F.fit_surface(table, crane="patu")
    with pytest.raises(ValidationError, match="several cranes"):
        F.fit_surface(table)


def test_basis_dict_round_trip():
    for reg in (F.STAGE1_BASES, F.STAGE2_BASES):
        for b in reg.values():
            assert F.Basis.from_dict(b.to_dict()) == b


# ------------------------------------------------------------------------------ CLI
def test_cli_fit_json(tmp_path):
    out = tmp_path / "tmp.json"
    r = subprocess.run([str(FREQMAP), "fit", str(APPENDIX_A), "--crane", "patu655", "-o", str(out), "--json"],
                       capture_output=True, text=True, check=False)
    assert r.returncode == 0, r.stderr
    import json

    doc = json.loads(r.stdout)
    assert doc["output_path"] == str(out) and out.is_file()
    o = map_section(doc["coeffs"])["fit_errors"]["overall"]
    assert_allclose([o["min_hz"], o["max_hz"]], [-0.28, 0.36], atol=0.01)


def test_cli_fit_table_output(tmp_path):
    r = subprocess.run([str(FREQMAP), "fit", str(APPENDIX_A), "--crane", "tj71f100", "--exclude-glitches",
                        "--extension-jib-stroke-range", "0.1", "0.6", "--extension-range", "0", "1.5", "--json"],
                       capture_output=True, text=True, check=False)
    assert r.returncode == 0, r.stderr
    import json

    d = map_section(json.loads(r.stdout)["coeffs"])
    assert d["validity_box"]["extension_m"] == [0.0, 1.5]
    assert d["extension"]["jib_stroke_range_m"] == [0.1, 0.6]
    assert d["fit_errors"]["excluded_glitch_points"] == 1 and d["fit_errors"]["before_glitch_exclusion"]


@pytest.mark.parametrize(
    "args, msg",
    [
        (["fit", "/nonexistent/eigendata.csv"], "not found"),
        (["fit", str(APPENDIX_A)], "several cranes"),
        (["fit", str(APPENDIX_A), "--crane", "nope"], "valid: patu655"),
        (["fit", str(APPENDIX_A), "--crane", "patu655", "--stage2-basis", "x"],
         "'x' is not one of 'thesis', 'inverse-sqrt', 'inverse', 'quadratic'"),
        (["fit", str(APPENDIX_A), "--crane", "tj71f72", "--mass-offset-kg", "0"], "m_offset_kg"),
    ],
)
def test_cli_fit_bad_input_exit_2(args, msg):
    r = subprocess.run([str(FREQMAP), *args], capture_output=True, text=True, check=False)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    # one error line; a value outside the choices --help lists is a usage error and adds one hint line
    assert lines[0].startswith("error: ") and msg in lines[0] and lines[1:] in ([], ["hint: freqmap fit --help"])


def test_cli_fit_garbage_file(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("a,b\n1,2\n")
    r = subprocess.run([str(FREQMAP), "fit", str(bad)], capture_output=True, text=True, check=False)
    assert r.returncode == 2 and r.stderr.startswith("error: ") and "lacks column" in r.stderr


def test_cli_fit_takes_extension_ranges_from_the_crane_variant(tmp_path):
    """`freqmap fit --crane tj71f100` gets eq. 3.23's jib-stroke interval from the kinematics and the extension box
    from the data (Appendix A has s_E = 0 only: the box is [0, 0], not the variant's [0, 2.2] m, which the map
    was never fitted to; `freqmap run` applies the same rule, freqmap.fit.validity_rule)."""
    import json
    import subprocess
    import sys

    from freqmap.variants import extension_jib_stroke_range_m, load_crane

    out = tmp_path / "c.json"
    r = subprocess.run([sys.executable, "-c", "from freqmap.cli.main import app; app()", "fit",
                        "data/reference/thesis_appendix_a.csv", "--crane", "tj71f100", "-o", str(out), "--json"],
                       capture_output=True, text=True, timeout=120, cwd=Path(__file__).resolve().parents[2])
    assert r.returncode == 0, r.stderr
    d = map_section(json.loads(out.read_text()))
    crane = load_crane("tj71f100")
    np.testing.assert_allclose(d["extension"]["jib_stroke_range_m"], extension_jib_stroke_range_m(crane), rtol=1e-12)
    assert d["validity_box"]["extension_m"] == [0.0, 0.0]


def _table(rows):
    return pd.DataFrame(rows, columns=["lift_stroke_m", "jib_stroke_m", "tip_mass_kg", "f1_hz", "status"])


def _grid_rows(f1=lambda x, y, m: 2.0 - x + 0.5 * y - m / 1000):
    return [(x, y, m, f1(x, y, m), "ok") for m in (0.0, 200.0, 400.0, 800.0)
            for x in (0.2, 0.3, 0.4, 0.5) for y in (0.15, 0.3, 0.45, 0.6)]


@pytest.mark.parametrize("column, value, needle", [("f1_hz", 1e300, "f1_hz = 1e+300 Hz"),
                                                   ("f1_hz", 0.001, "f1_hz = 0.001 Hz"),
                                                   ("lift_stroke_m", -3.0, "lift_stroke_m = -3 m"),
                                                   ("tip_mass_kg", 1e9, "tip_mass_kg = 1e+09 kg")])
def test_implausible_eigendata_are_refused_with_the_row_and_the_reason(column, value, needle):
    t = _table(_grid_rows())
    t.loc[17, column] = value
    with pytest.raises(ValidationError) as e:
        F.fit_surface(t)
    msg = str(e.value)
    assert "row 17" in msg and needle in msg and "plausible range" in msg


def test_fit_statistics_are_finite_for_plausible_data():
    res = F.fit_surface(_table(_grid_rows()))
    o = res.diagnostics.overall
    assert all(np.isfinite([o.rms_hz, o.min_hz, o.max_hz])) and np.all(np.isfinite(res.a))
