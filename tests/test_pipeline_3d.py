"""3D pipelines: one sweep, two fitted maps (vertical and lateral) in one coefficient file, header and report.

The analytic evaluator's rigid-boom slew mode checks the lateral fit against a known surface; the shipped
``pipelines/tj71f72-3d.toml`` (Exudyn 3D model) runs once, and its maps are checked against ``linearize_3d`` at
points between the grid nodes.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from freqmap.fit import load_coeffs
from freqmap.model import linearize_3d
from freqmap.pipeline import fit_eigendata, parse_spec, run_pipeline
from freqmap.runtime import FrequencyMap
from freqmap.runtime.coeffs_format import families, map_section

FREQMAP = str(Path(sys.executable).parent / "freqmap")


def _doc(**model):
    return {"crane": "tj71f72", "model": {"evaluator": "analytic", "dimension": "3d", **model},
            "grid": {"lift_stroke_m": [0.185, 0.33, 0.49, 0.61], "jib_stroke_m": [0.134, 0.323, 0.417, 0.59, 0.73],
                     "extension_m": [0.0, 0.625, 1.25], "tip_mass_kg": [0, 200, 400, 600, 800]},
            "fit": {"basis": "thesis", "mass_offset_kg": 250.0}}  # the two-stage fit's own statistics are checked


def test_analytic_3d_pipeline_fits_both_families(tmp_path):
    spec = parse_spec(_doc(fidelity={"fail_point_ids": [3]})).replace(out_dir=str(tmp_path))
    res = run_pipeline(spec, workers=1)
    coeffs = load_coeffs(tmp_path / "coeffs.json")
    assert families(coeffs) == ("vertical", "lateral")
    assert coeffs["model"]["dimension"] == "3d"
    t = pd.read_parquet(tmp_path / "eigendata.parquet")
    ok = t[t["status"] == "ok"]
    for fam, col in (("vertical", "f1_hz"), ("lateral", "f_lateral_1_hz")):
        sec = map_section(coeffs, fam)
        fm = FrequencyMap.load(tmp_path / "coeffs.json", family=fam)
        base = ok[ok["extension_m"] == 0]
        r = fm.lowest_frequency_hz(base["lift_stroke_m"].to_numpy(), base["jib_stroke_m"].to_numpy(),
                                   base["tip_mass_kg"].to_numpy()) - base[col].to_numpy()
        e = sec["fit_errors"]["overall"]
        assert e["count"] == len(base) and sec["fit_errors"]["excluded_status_rows"] == int((t["status"] != "ok").sum())
        assert np.sqrt(np.mean(r**2)) == pytest.approx(e["rms_hz"], rel=1e-6)  # the file states its own error
        assert np.max(np.abs(r)) < 0.03 * base[col].min(), fam  # smooth analytic surfaces: the thesis basis fits
        assert res["fit"]["families"][fam]["n_fitted"] == len(ok)
    # the lateral map is a fit of the lateral column, not a copy of the vertical map
    lat = FrequencyMap.load(tmp_path / "coeffs.json", family="lateral")
    ver = FrequencyMap.load(tmp_path / "coeffs.json")
    assert abs(lat.lowest_frequency_hz_scalar(0.33, 0.417, 400.0) - ver.lowest_frequency_hz_scalar(0.33, 0.417, 400.0)) > 0.3
    header = (tmp_path / "coeffs.h").read_text()
    assert "tj71f72_f1_hz(" in header and "tj71f72_f_lateral_hz(" in header
    rep = (tmp_path / "report.md").read_text()
    assert "# Lateral map" in rep and "lateral_parity.png" in rep and "maps: vertical, lateral" in rep
    for png in ("f1_surfaces.png", "lateral_surfaces.png", "lateral_parity.png", "lateral_residuals.png",
                "lateral_extension.png"):
        assert (tmp_path / png).stat().st_size > 10_000, png


def test_planar_eigendata_refused_for_a_3d_spec(tmp_path):
    planar = parse_spec({**_doc(), "model": {"evaluator": "analytic"}}).replace(out_dir=str(tmp_path))
    run_pipeline(planar, workers=1, report=False)
    from freqmap.errors import FreqmapError
    with pytest.raises(FreqmapError, match=r"no column\(s\) \['f_lateral_1_hz'\]"):
        fit_eigendata(parse_spec(_doc()), tmp_path / "eigendata.parquet")


def test_lateral_flags_exclude_lateral_rows_only(tmp_path):
    spec = parse_spec({**_doc(fidelity={"lateral_mode_switch_point_ids": [2]}),
                       "fit": {"exclude_mode_flagged": True}}).replace(out_dir=str(tmp_path))
    res = run_pipeline(spec, workers=1, report=False)
    fam = res["fit"]["families"]
    assert fam["lateral"]["n_mode_flagged_excluded"] == 2 and fam["vertical"]["n_mode_flagged_excluded"] == 0
    assert fam["lateral"]["n_fitted"] == fam["vertical"]["n_fitted"] - 2


@pytest.fixture(scope="module")
def shipped_3d(tmp_path_factory, repo_dir):
    """`freqmap run pipelines/tj71f72-3d.toml` as shipped (Exudyn 3D model)."""
    out = tmp_path_factory.mktemp("tj71f72-3d")
    r = subprocess.run([FREQMAP, "run", str(repo_dir / "pipelines/tj71f72-3d.toml"), "--out", str(out),
                        "--workers", "2", "--json"], capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stderr
    return out, json.loads(r.stdout)


@pytest.mark.slow
@pytest.mark.parametrize("point", [(0.26, 0.37, 0.0, 300.0), (0.55, 0.50, 0.0, 700.0), (0.40, 0.25, 0.9, 500.0)])
def test_shipped_3d_maps_follow_the_3d_model_between_grid_nodes(shipped_3d, point):
    out, res = shipped_3d
    assert res["sweep"]["failed"] == 0
    x, y, s, m = point
    r = linearize_3d("tj71f72-calibrated", x, y, s, m)
    for fam, want in (("vertical", r.f_vertical_hz), ("lateral", r.f_lateral_hz)):
        fm = FrequencyMap.load(out / "coeffs.json", family=fam)
        got = fm.lowest_frequency_hz_scalar(x, y, m, s)
        assert not fm.last_clamped
        # the vertical map is the planar pipeline's basis on the same grid; the lateral fit is of the same kind
        assert abs(got / want - 1.0) < 0.08, (fam, got, want)


@pytest.mark.parametrize("name", ["tj71f72-3d", "tj71f100-3d", "patu655-3d"])
def test_shipped_3d_specs_are_3d_specs_of_their_planar_twins(name):
    """Each shipped 3D spec sweeps its planar pipeline's crane and grid (so the vertical maps compare)."""
    from freqmap.pipeline import load_spec, pipeline_path

    s3, s2 = load_spec(pipeline_path(name)), load_spec(pipeline_path(name.removesuffix("-3d")))
    assert s3.dimension == "3d" and s3.families == ("vertical", "lateral") and s3.slew_angle_deg == 0.0
    assert (s3.crane_ref, s3.grid, s3.fit) == (s2.crane_ref, s2.grid, s2.fit)
    assert s3.out_dir.endswith(name)


@pytest.mark.slow
def test_freqmap_fit_of_3d_eigendata_is_the_runs_two_maps(shipped_3d, tmp_path):
    """`freqmap fit` of a 3D sweep's eigendata fits both families: the same coefficients as `freqmap run`; a CSV
    copy (no manifest) needs the slew angle given."""
    out, _ = shipped_3d
    r = subprocess.run([FREQMAP, "fit", str(out / "eigendata.parquet"), "--basis", "auto", "-o",
                        str(tmp_path / "refit.json")],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert "(vertical map)" in r.stdout and "(lateral map)" in r.stdout
    a, b = load_coeffs(tmp_path / "refit.json"), load_coeffs(out / "coeffs.json")
    assert a["model"] == {"dimension": "3d", "slew_angle_deg": 0.0}
    assert {k: b["model"][k] for k in a["model"]} == a["model"] and b["model"]["slew_stiffness_n_m_rad"] > 0
    refined = (out / "refine").is_dir() and any((out / "refine").iterdir())  # the run fitted more rows than the grid
    for fam in ("vertical", "lateral"):
        for key in ("validity_box", "extension") + (() if refined else ("polynomial", "f_min_hz")):
            assert a["maps"][fam][key] == b["maps"][fam][key], (fam, key)
        if not refined:
            assert a["maps"][fam]["validation"]["errors"] == b["maps"][fam]["validation"]["errors"]
        assert a["maps"][fam]["validation"]["count"] == b["maps"][fam]["validation"]["count"] == 128
    pd.read_parquet(out / "eigendata.parquet").drop(columns=["mode_shape", "lateral_mode_shape"]).to_csv(
        tmp_path / "e.csv", index=False)
    r = subprocess.run([FREQMAP, "fit", str(tmp_path / "e.csv")], capture_output=True, text=True, timeout=300)
    assert r.returncode == 2 and "give --slew-angle-deg" in r.stderr
    r = subprocess.run([FREQMAP, "fit", str(tmp_path / "e.csv"), "--slew-angle-deg", "0", "--basis", "auto", "--json"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["coeffs"]["maps"]["lateral"]["polynomial"] == a["maps"]["lateral"]["polynomial"]
