"""Issue 24: the map validated off the grid, the extension inside the fit, the basis chosen by CV.

The held-out figures a run stores are checked against an independent evaluation of the model (the analytic
evaluator's formula called directly; with Exudyn, ``freqmap.model.linearize`` at held-out points), a map shifted
by 2 % fails the accuracy check, and the thesis basis still reproduces the two-stage fit of Appendix A.
"""

from __future__ import annotations

import copy
import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from numpy.testing import assert_allclose
from scipy.stats import qmc

from freqmap.fit import MAP_BASES, fit_map, fit_surface, heldout_distribution, read_eigendata
from freqmap.fit.heldout import error_summary, heldout_validation
from freqmap.fit.selection import select_basis
from freqmap.model import single_thread_blas
from freqmap.pipeline import parse_spec, run_pipeline
from freqmap.runtime import FrequencyMap
from freqmap.sweep import make_analytic_evaluator
from freqmap.variants import extension_jib_stroke_range_m, load_crane, workspace_check

AXES = ("lift_stroke_m", "jib_stroke_m", "tip_mass_kg", "extension_m")
TARGETS = {"rms_pct": 1.0, "p95_abs_pct": 2.0, "max_abs_pct": 4.0}  # issue 24, vertical map


def accuracy_failures(errors: dict, targets: dict = TARGETS) -> list[str]:
    """The targets an error summary misses (empty: the map is accurate)."""
    return [f"{k} {errors[k]:.3g} > {v:g}" for k, v in targets.items() if not errors[k] <= v]


def _analytic_spec(tmp_path: Path, holdout: int = 64, refine: bool = False) -> object:
    doc = {"spec_version": "1.0", "crane": "tj71f72",
           "grid": {"lift_stroke_m": [0.185, 0.33, 0.49, 0.61], "jib_stroke_m": [0.134, 0.323, 0.417, 0.59, 0.73],
                    "extension_m": [0.0, 0.625, 1.25], "tip_mass_kg": [0.0, 200.0, 400.0, 600.0, 800.0]},
           "model": {"evaluator": "analytic", "n_modes": 2}, "holdout": {"points": holdout, "seed": 7},
           "refine": {"enabled": refine, "batch_points": 16, "max_model_runs": 32},
           "output": {"out_dir": str(tmp_path / "out")}}
    return parse_spec(doc, origin="<test>")


@pytest.fixture(scope="module")
def analytic_run(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("analytic")
    spec = _analytic_spec(tmp)
    r = run_pipeline(spec, workers=1, report=False)
    return spec, r, json.loads(Path(r["files"]["coeffs"]).read_text())


def test_heldout_points_are_the_seeded_sobol_set_inside_the_workspace(analytic_run):
    spec, r, _ = analytic_run
    ho = read_eigendata(r["files"]["holdout_eigendata"])
    # independent: scipy's Sobol with the spec's seed, scaled to the grid's box by hand
    u = qmc.Sobol(4, scramble=True, seed=7).random(64)
    lo = np.array([0.0, 0.0, 0.185, 0.134])
    hi = np.array([800.0, 1.25, 0.61, 0.73])
    v = lo + (hi - lo) * u  # columns in the sweep's axes order: m, s_E, X, Y
    assert_allclose(ho["tip_mass_kg"], v[:, 0], rtol=0, atol=0)
    assert_allclose(ho["lift_stroke_m"], v[:, 2], rtol=0, atol=0)
    assert_allclose(ho["jib_stroke_m"], v[:, 3], rtol=0, atol=0)
    ok, _ = workspace_check(load_crane("tj71f72"), ho["lift_stroke_m"], ho["jib_stroke_m"], ho["extension_m"],
                            ho["tip_mass_kg"])
    assert ok.all() and (ho["status"] == "ok").all()
    s = ho["extension_m"].to_numpy()
    assert np.all((s == 0) | np.isclose(s, v[:, 1]))  # extension kept where allowed, else 0
    assert 0.4 < np.mean(s > 0) < 0.95


def test_stored_heldout_figures_match_an_independent_model_evaluation(analytic_run):
    spec, r, d = analytic_run
    ho = read_eigendata(r["files"]["holdout_eigendata"])
    evaluate = make_analytic_evaluator("tj71f72", {}, 2)  # the model, called directly (no sweep, no store)
    f_model = np.array([evaluate({"point_id": i, **{a: float(ho[a][i]) for a in AXES}})["frequencies_hz"][0]
                        for i in range(len(ho))])
    fm = FrequencyMap.from_dict(d)
    f_map = np.array([fm.lowest_frequency_hz_scalar(*(float(ho[a][i]) for a in AXES)) for i in range(len(ho))])
    e = 100 * (f_map - f_model) / f_model
    v = d["maps"]["vertical"]["validation"]
    assert v["count"] == 64 and v["seed"] == 7
    assert_allclose(v["quantiles_pct"], np.quantile(e, np.linspace(0, 1, 21)), atol=6e-5)
    stored = v["errors"]
    assert_allclose(stored["rms_pct"], np.sqrt(np.mean(e**2)), rtol=1e-9)
    assert_allclose(stored["p95_abs_pct"], np.percentile(np.abs(e), 95), rtol=1e-9)
    assert_allclose(stored["max_pct"], e.max(), rtol=1e-9)
    assert_allclose(stored["max_hz"], np.max(f_map - f_model), rtol=1e-9)
    assert r["fit"]["holdout"]["rms_pct"] == stored["rms_pct"]
    assert not accuracy_failures(stored)  # the 1-DOF model is in the family's reach: well inside the targets


def test_a_map_shifted_by_2_percent_fails_the_accuracy_check(analytic_run):
    _, r, d = analytic_run
    ho = read_eigendata(r["files"]["holdout_eigendata"])
    shifted = copy.deepcopy(d)
    p = shifted["maps"]["vertical"]["polynomial"]
    scale = 1.02 if p["target"] == "f" else 1.02**-2  # f = z or z^-1/2
    p["coefficients"] = [c * scale for c in p["coefficients"]]
    v = heldout_validation(shifted, ho, seed=7)["errors"]
    assert accuracy_failures(v) and v["rms_pct"] > 1.5 and v["min_pct"] > 0  # every point reads high: unsafe
    assert not accuracy_failures(heldout_validation(d, ho, seed=7)["errors"])


def test_model_runs_and_file_size(analytic_run, tmp_path):
    _, r, d = analytic_run
    assert r["model_runs"] == {"grid": 260, "holdout": 64, "refine": 0, "total": 324}
    assert Path(r["files"]["coeffs"]).stat().st_size <= 16_000
    dist = heldout_distribution(r["files"]["coeffs"])
    assert dist.errors_pct.size == 21 and dist.unsafe_p95_pct >= 0


@pytest.mark.slow
def test_refinement_adds_points_in_batches_within_the_budget(tmp_path, monkeypatch):
    import freqmap.pipeline as P

    monkeypatch.setattr(P, "CV_MARGIN", -1.0)  # never within the targets: the budget stops it
    spec = _analytic_spec(tmp_path, holdout=16, refine=True)
    r = run_pipeline(spec, workers=1, report=False)
    assert r["refine"]["model_runs"] == 32
    assert [b.get("added_model_runs") for b in r["refine"]["batches"]] == [16, 16, None]
    assert r["model_runs"]["total"] == 260 + 16 + 32 and r["fit"]["n_refine_rows"] == 32
    assert r["refine"]["stopped"] == "budget of model runs spent"
    ho = read_eigendata(r["files"]["holdout_eigendata"])
    ref = read_eigendata(tmp_path / "out/refine/batch-000/eigendata.parquet")
    assert not set(zip(ref["lift_stroke_m"], ref["jib_stroke_m"], strict=True)) & set(zip(ho["lift_stroke_m"], ho["jib_stroke_m"], strict=True))
    # deterministic: a resumed run finds every batch already swept and adds the same points
    r2 = run_pipeline(spec, workers=1, report=False, resume=True)
    assert r2["refine"]["batches"] == r["refine"]["batches"]
    assert r2["sweep"].get("note") == "already complete; nothing to do"


@pytest.mark.parametrize("crane", ["tj71f72", "tj71f100", "patu655"])
def test_thesis_basis_is_the_two_stage_fit_of_appendix_a(crane):
    t = pd.read_csv(Path(__file__).parents[2] / "freqmap/data/reference/thesis_appendix_a.csv")
    ref = fit_surface(t, crane=crane)
    got, sel = fit_map(t, crane=crane, basis="thesis")
    assert sel is None and np.array_equal(got.a, ref.a) and got.k_e_hz_per_m == ref.k_e_hz_per_m
    # and "auto" ranks the thesis form among the candidates on the same rows
    _, sel = fit_map(t, crane=crane, basis="auto")
    assert "thesis" in [r.name for r in sel.ranking]


def test_selection_is_reproducible_and_finds_a_shape_in_the_family():
    rng = np.random.default_rng(3)
    n = 300
    x, y = rng.uniform(0.2, 0.6, n), rng.uniform(0.1, 0.7, n)
    m, s = rng.uniform(0, 800, n), rng.uniform(0, 1.2, n)
    f = np.sqrt((2e5 * (1 + x - 0.5 * y**2 - 0.1 * s)) / (250 + m)) / (2 * np.pi)  # 1/f^2 linear in m
    box = {"lift_stroke_m": (0.2, 0.6), "jib_stroke_m": (0.1, 0.7), "tip_mass_kg": (0, 800), "extension_m": (0, 1.2)}
    with single_thread_blas():  # ~300 small least-squares fits: threaded BLAS on shared cores is 20x slower
        a = select_basis(box, (x, y, m, s, f), m_offset_kg=250.0)
        b = select_basis(box, (x, y, m, s, f), m_offset_kg=250.0)
    assert a.chosen == b.chosen and [r.name for r in a.ranking] == [r.name for r in b.ranking]
    assert a.ranking[0].rms_pct < 0.05  # the spring-mass shape fits it (nearly) exactly
    assert MAP_BASES[a.chosen] is not None


def test_error_summary_signs_and_units():
    e = error_summary(np.array([1.01, 0.98, 2.0]), np.array([1.0, 1.0, 2.0]))
    assert_allclose([e["max_pct"], e["min_pct"], e["max_hz"], e["min_hz"]], [1.0, -2.0, 0.01, -0.02], atol=1e-12)
    assert_allclose(e["unsafe_fraction"], 1 / 3) and e["count"] == 3


@pytest.mark.slow
def test_shipped_tj71f72_map_meets_the_targets_against_linearize(tmp_path):
    """The shipped spec end to end with Exudyn; at 8 held-out points the stored error is rechecked against
    ``linearize`` called directly."""
    from freqmap.model import linearize
    from freqmap.pipeline import load_spec

    spec = load_spec("tj71f72")
    r = run_pipeline(spec, out_dir=tmp_path / "out", workers=2, report=False)
    d = json.loads(Path(r["files"]["coeffs"]).read_text())
    v = d["maps"]["vertical"]["validation"]
    assert not accuracy_failures(v["errors"]), v["errors"]
    assert r["model_runs"]["total"] <= 2 * r["model_runs"]["grid"]
    ho = read_eigendata(r["files"]["holdout_eigendata"])
    crane = load_crane(spec.crane_ref)
    fm = FrequencyMap.from_dict(d)
    for i in range(0, 128, 16):
        pt = {a: float(ho[a][i]) for a in AXES}
        f = linearize(crane, **pt).f1_hz
        assert_allclose(ho["f1_hz"][i], f, rtol=1e-9)  # the held-out sweep's f1 is the model's
    e = 100 * (fm.lowest_frequency_hz(*(ho[a].to_numpy() for a in AXES)) - ho["f1_hz"]) / ho["f1_hz"]
    assert_allclose(v["errors"]["rms_pct"], np.sqrt(np.mean(e**2)), rtol=1e-9)
    assert extension_jib_stroke_range_m(crane)[1] == pytest.approx(d["maps"]["vertical"]["extension"][
        "jib_stroke_range_m"][1])
