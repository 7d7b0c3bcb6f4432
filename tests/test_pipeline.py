"""The pipeline (``freqmap run`` / ``freqmap sweep`` end to end): eigendata -> coefficient file -> runtime evaluation."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from freqmap.fit import load_coeffs
from freqmap.pipeline import fit_eigendata, parse_spec, run_pipeline
from freqmap.runtime import FrequencyMap
from freqmap.runtime.coeffs_format import map_section
from freqmap.sweep import run_sweep

FREQMAP = str(Path(sys.executable).parent / "freqmap")

SPEC = """\
spec_version = "1.0"
crane = "cranes/my_crane.toml"

[grid]
lift_stroke_m = {{ start = 0.185, stop = 0.61, count = 4 }}
jib_stroke_m = [0.134, 0.323, 0.417, 0.59, 0.73]
extension_m = {extension}
tip_mass_kg = [0, 200, 400, 800]

[model]
evaluator = "analytic"
n_modes = 3
fidelity = {{ fail_point_ids = [7] }}

[sweep]
chunk_points = 9

[fit]
basis = "thesis"   # these tests check the two-stage fit's own statistics
mass_offset_kg = 250.0

[output]
out_dir = "{out}"
"""


def write_spec(tmp_path: Path, repo_dir: Path, extension: str = "[0.0]", crane: str = "tj71f100") -> Path:
    (tmp_path / "cranes").mkdir(exist_ok=True)
    (tmp_path / "cranes" / "my_crane.toml").write_bytes((repo_dir / f"data/cranes/{crane}.toml").read_bytes())
    p = tmp_path / "spec.toml"
    p.write_text(SPEC.format(extension=extension, out=(tmp_path / "out").as_posix()), encoding="utf-8")
    return p


def cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([FREQMAP, *args], capture_output=True, text=True, timeout=120)


@pytest.mark.slow
def test_run_end_to_end_coefficients_match_the_eigendata_within_the_fit_error(tmp_path, repo_dir):
    spec = write_spec(tmp_path, repo_dir, extension="[0.0, 0.5, 1.0]")
    r = cli("run", str(spec), "--workers", "2", "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    d = tmp_path / "out"
    for name in ("eigendata.parquet", "coeffs.json", "coeffs.h", "report.md", "f1_surfaces.png", "residuals.png",
                 "extension.png"):
        assert (d / name).is_file() and (d / name).stat().st_size > 0, name
    assert not (d / "eigendata.parts").exists()

    t = pd.read_parquet(d / "eigendata.parquet")
    assert len(t) == 4 * 5 * 3 * 4
    n_failed, n_skipped = int((t["status"] == "failed").sum()), int((t["status"] == "skipped").sum())
    assert n_failed == 1 and n_skipped > 0
    assert out["fit"]["n_failed"] == 1 and out["fit"]["n_skipped"] == n_skipped
    assert out["fit"]["n_fitted"] == len(t) - n_failed - n_skipped

    coeffs = map_section(load_coeffs(d / "coeffs.json"))
    assert coeffs["crane"] == "tj71f100"
    assert coeffs["fit_errors"]["excluded_status_rows"] == n_failed + n_skipped
    assert coeffs["extension"]["source"] == "fitted" and coeffs["extension"]["k_e_hz_per_m"] > 0
    fm = FrequencyMap.load(d / "coeffs.json")
    ok = t[t["status"] == "ok"]
    base = ok[ok["extension_m"] == 0]
    f = fm.lowest_frequency_hz(base["lift_stroke_m"].to_numpy(), base["jib_stroke_m"].to_numpy(),
                               base["tip_mass_kg"].to_numpy())
    resid = f - base["f1_hz"].to_numpy()
    e = coeffs["fit_errors"]["overall"]
    assert e["count"] == len(base)
    assert e["min_hz"] - 1e-9 <= resid.min() and resid.max() <= e["max_hz"] + 1e-9
    assert np.sqrt(np.mean(resid**2)) == pytest.approx(e["rms_hz"], rel=1e-6)
    assert np.max(np.abs(resid)) < 0.05  # the analytic surface is smooth: the thesis basis fits it well
    ext = ok[ok["extension_m"] > 0]
    fe = fm.lowest_frequency_hz(ext["lift_stroke_m"].to_numpy(), ext["jib_stroke_m"].to_numpy(),
                                ext["tip_mass_kg"].to_numpy(), ext["extension_m"].to_numpy())
    ee = coeffs["fit_errors"]["extension"]
    re = fe - ext["f1_hz"].to_numpy()
    assert ee["count"] == len(ext) and ee["min_hz"] - 1e-9 <= re.min() and re.max() <= ee["max_hz"] + 1e-9
    # the failed point's pose is still covered by the map, but its (missing) value never entered the fit
    assert t.loc[t["status"] == "failed", "f1_hz"].isna().all()

    header = (d / "coeffs.h").read_text()
    assert "tj71f100_f1_hz(" in header  # the C header prefixes every identifier with the crane name
    report = (d / "report.md").read_text()
    assert "| tip mass [kg] |" in report and "f1_surfaces.png" in report and "1 failed" in report


@pytest.mark.slow
def test_sweep_command_and_resume_flag(tmp_path, repo_dir):
    spec = write_spec(tmp_path, repo_dir)
    r = cli("sweep", str(spec), "--workers", "1", "--out", str(tmp_path / "s"), "--no-progress")
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "s" / "eigendata.parquet").is_file() and not (tmp_path / "s" / "coeffs.json").exists()
    r = cli("sweep", str(spec), "--workers", "1", "--out", str(tmp_path / "s"), "--resume", "--json")
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["computed_chunks"] == 0


@pytest.mark.slow
def test_cli_errors_are_one_line(tmp_path, repo_dir):
    bad = tmp_path / "bad.toml"
    bad.write_text('crane = "tj71f72"\n[grid]\ntip_mass_kg = { start = 0, stop = 800 }\n')
    r = cli("run", str(bad))
    assert r.returncode == 2
    assert r.stderr.startswith("error: ") and r.stderr.count("\n") == 1
    assert "grid.tip_mass_kg" in r.stderr and "count" in r.stderr
    r = cli("sweep", str(tmp_path / "nope.toml"))
    assert r.returncode == 2 and "does not exist" in r.stderr
    spec = write_spec(tmp_path, repo_dir)
    r = cli("run", str(spec), "--evaluator", "guesswork")
    assert r.returncode == 2 and "analytic" in r.stderr


def test_fit_gets_only_ok_rows_and_mode_flagged_can_be_excluded(tmp_path):
    doc = {"crane": "tj71f72", "grid": {"extension_m": [0.0]},
           "model": {"evaluator": "analytic", "fidelity": {"mode_switch_point_ids": [30], "fail_point_ids": [50, 51]}}}
    spec = parse_spec(doc).replace(out_dir=str(tmp_path))
    res = run_pipeline(spec, workers=1, report=False)
    assert res["sweep"]["failed"] == 2 and res["sweep"]["n_mode_flagged"] == 2
    assert res["fit"]["n_fitted"] == 98 and res["fit"]["n_mode_flagged_excluded"] == 0
    spec2 = spec.replace(fit={**spec.fit, "exclude_mode_flagged": True})
    _, summ, _ = fit_eigendata(spec2, tmp_path / "eigendata.parquet")
    assert summ["n_fitted"] == 96 and summ["n_mode_flagged_excluded"] == 2


def test_exudyn_evaluator_smoke(tmp_path):
    doc = {"crane": "tj71f72", "model": {"evaluator": "exudyn", "n_modes": 4},
           "grid": {"lift_stroke_m": [0.33, 0.49], "jib_stroke_m": [0.417], "extension_m": [0.0], "tip_mass_kg": [0, 400]},
           "sweep": {"chunk_points": 2}}
    spec = parse_spec(doc)
    r = run_sweep(spec, out_dir=tmp_path, workers=1)
    t = pd.read_parquet(r.eigendata_path).sort_values("point_id")
    # resume is exact with the Exudyn model too: each chunk starts from a rebuilt model (no warm-start history)
    run_sweep(spec, out_dir=tmp_path / "b", workers=1, max_chunks=1)
    rb = run_sweep(spec, out_dir=tmp_path / "b", workers=1, resume=True)
    assert rb.summary["resumed_chunks"] == 1
    pd.testing.assert_frame_equal(pd.read_parquet(rb.eigendata_path).drop(columns="elapsed_s"),
                                  pd.read_parquet(r.eigendata_path).drop(columns="elapsed_s"))
    assert (t["status"] == "ok").all(), t["error"].tolist()
    assert ((t["f1_hz"] > 0.5) & (t["f1_hz"] < 20)).all()
    assert (t["f2_hz"] >= t["f1_hz"]).all()
    m0 = t[t["tip_mass_kg"] == 0].set_index("lift_stroke_m")["f1_hz"]
    m4 = t[t["tip_mass_kg"] == 400].set_index("lift_stroke_m")["f1_hz"]
    assert (m4.sort_index() < m0.sort_index()).all()  # more tip mass, lower frequency


@pytest.fixture(scope="module")
def shipped_tj71f72(tmp_path_factory, repo_dir):
    """`freqmap run pipelines/tj71f72.toml` as shipped (Exudyn model, about 10 s on 2 cores)."""
    out = tmp_path_factory.mktemp("tj71f72")
    r = subprocess.run([FREQMAP, "run", str(repo_dir / "pipelines/tj71f72.toml"), "--out", str(out), "--workers", "2",
                        "--json"], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    return out, json.loads(r.stdout)


def test_shipped_tj71f72_map_follows_the_model_at_extension_1m(shipped_tj71f72):
    """Issue 13 item 1: the map read the s_E = 0 value (clamped) at s_E = 1 m, 12 % high; within 5 % now."""
    out, res = shipped_tj71f72
    args = ["--lift-stroke", "0.33", "--jib-stroke", "0.323", "--mass", "400", "--json"]
    ev = json.loads(cli("eval", str(out / "coeffs.json"), *args, "--extension", "1.0").stdout)
    lin = json.loads(cli("linearize", "--crane", "tj71f72-calibrated", *args, "--extension", "1.0").stdout)
    assert ev["clamped"] is False
    assert abs(ev["f1_hz"] - lin["f1_hz"]) / lin["f1_hz"] < 0.05, (ev["f1_hz"], lin["f1_hz"])
    coeffs = map_section(load_coeffs(out / "coeffs.json"))
    assert coeffs["validity_box"]["extension_m"] == [0.0, 1.25]  # the variant's whole extension range
    assert coeffs["extension"]["source"] == "fitted variable"  # issue 24: s_E inside the fit (basis = "auto")
    per = {p["extension_m"]: p for p in res["fit"]["per_extension"]}
    assert set(per) == {0.0, 0.625, 1.25} and per[0.0]["n_skipped"] == 0
    assert per[1.25]["n_skipped"] == 4 * 5 and per[1.25]["n_fitted"] == 4 * 4 * 5  # Y = 0.73 m is -121 deg


@pytest.mark.slow
def test_run_and_fit_share_one_validity_rule(shipped_tj71f72, tmp_path):
    out, _ = shipped_tj71f72
    r = cli("fit", str(out / "eigendata.parquet"), "--basis", "auto", "--json")
    assert r.returncode == 0, r.stderr
    fitted = map_section(json.loads(r.stdout)["coeffs"])
    run = map_section(load_coeffs(out / "coeffs.json"))
    assert fitted["validity_box"] == run["validity_box"]
    assert fitted["extension"]["jib_stroke_range_m"] == run["extension"]["jib_stroke_range_m"]
    assert run["basis_selection"]["chosen"]["name"] == fitted["polynomial"]["name"]
    if not res_refined(out):  # no refinement rows: the same rows, the same map
        assert fitted["polynomial"] == run["polynomial"] and fitted["validation"]["errors"] == run["validation"]["errors"]
    # eigendata of s_E = 0 only: both give the box [0, 0] (the map claims no extension it was not fitted to)
    t = pd.read_parquet(out / "eigendata.parquet")
    t[t["extension_m"] == 0].to_parquet(tmp_path / "e0.parquet")
    f0 = map_section(json.loads(cli("fit", str(tmp_path / "e0.parquet"), "--json").stdout)["coeffs"])
    assert f0["validity_box"]["extension_m"] == [0.0, 0.0]


def res_refined(out: Path) -> bool:
    """Whether the run added refinement batches."""
    return (out / "refine").is_dir() and any((out / "refine").iterdir())


def test_report_states_what_was_fitted(shipped_tj71f72):
    out, _ = shipped_tj71f72
    rep = (out / "report.md").read_text()
    for needle in ("## Held-out validation", "unsafe", "## Basis", "Training error", "heldout_error.png",
                   "## Validity box", "extension s_E [m] | 0 | 1.25", "extension s_E is a variable", "## Provenance",
                   "sha256", "Exudyn", "## Rows per extension", "parity.png", "## Largest residuals"):
        assert needle in rep, needle
    for png in ("f1_surfaces.png", "parity.png", "residuals.png", "extension.png"):
        assert (out / png).stat().st_size > 10_000, png
