"""`freqmap export --format vectors`: reference vectors in CSV and a C harness; the harness, compiled with gcc,
replays them within their tolerances (and fails on a corrupted value); the vectors are the runtime's numbers."""

from __future__ import annotations

import io
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from freqmap._io import sha256_file
from freqmap.codegen.vectors import SAMPLE_TIME_S, reference_vectors
from freqmap.paths import DATA_DIR
from freqmap.runtime import AdaptiveLowPass2, FrequencyMap, PayloadEstimator
from freqmap.variants import load_crane

GCC = shutil.which("gcc")
needs_gcc = pytest.mark.skipif(GCC is None, reason="no gcc")
PATU = DATA_DIR / "maps" / "patu655-appendix-a.json"
STRICT = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-Wdouble-promotion", "-Wconversion", "-O2"]


def _write(folder: Path, files: dict[str, str]) -> Path:
    folder.mkdir()
    for name, text in files.items():
        (folder / name).write_text(text)
    return folder


def _replay(folder: Path) -> subprocess.CompletedProcess:
    r = subprocess.run([GCC, *STRICT, "-o", "replay", "replay.c", "-lm"], cwd=folder, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return subprocess.run(["./replay"], cwd=folder, capture_output=True, text=True)


def _read(text: str) -> pd.DataFrame:
    return pd.read_csv(io.StringIO(text), comment="#")


@needs_gcc
def test_cli_vectors_replay_in_c_float32(tmp_path, cli):
    out = tmp_path / "vec"
    code, _, err = cli("export", str(PATU), "--format", "vectors", "--precision", "float32", "-o", str(out))
    assert code == 0, err
    assert sorted(p.name for p in out.iterdir()) == ["README.txt", "lowpass_ramp.csv", "lowpass_step.csv", "map.csv",
                                                     "patu655.h", "payload.csv", "replay.c"]
    sha = sha256_file(PATU)
    assert all(sha in (out / n).read_text() for n in ("map.csv", "payload.csv", "replay.c", "patu655.h"))
    run = _replay(out)
    assert run.returncode == 0 and run.stdout.count("PASS") == 4 and "ALL PASS" in run.stdout, run.stdout
    # corrupt one frequency by 1e-4 relative (above the float bound): the harness says so
    lines = (out / "map.csv").read_text().splitlines()
    cols = lines[3].split(",")
    cols[4] = f"{float(cols[4]) * (1 + 1e-4):.17g}"
    (out / "map.csv").write_text("\n".join([*lines[:3], ",".join(cols), *lines[4:]]) + "\n")
    run = subprocess.run(["./replay"], cwd=out, capture_output=True, text=True)
    assert run.returncode == 1 and "map.csv (f1_hz)" in run.stdout and "FAIL" in run.stdout
    # never over a user's files
    code, _, err = cli("export", str(PATU), "--format", "vectors", "-o", str(out))
    assert code == 2 and "not an empty folder" in err


@needs_gcc
def test_double_vectors_with_two_maps_replay_in_c(two_maps, tmp_path):
    files = reference_vectors(two_maps, prefix="crane", coeffs_sha256="a" * 64)
    assert "payload.csv" not in files and "not written" in files["README.txt"]
    run = _replay(_write(tmp_path / "v", files))
    assert run.returncode == 0 and "map.csv (f_lateral_hz)" in run.stdout and "ALL PASS" in run.stdout, run.stdout
    t = _read(files["map.csv"])
    assert list(t.columns)[4:] == ["f1_hz", "clamped", "f_lateral_hz", "lateral_clamped"]


def test_vectors_are_the_runtime_numbers(patu):
    crane = load_crane("patu655")
    files = reference_vectors(patu, crane=crane)
    fm = FrequencyMap.from_dict(patu)
    t = _read(files["map.csv"])
    f, mask = fm.lowest_frequency_hz(t["lift_stroke_m"], t["jib_stroke_m"], t["tip_mass_kg"], t["extension_m"],
                                     return_mask=True)
    np.testing.assert_array_equal(t["f1_hz"], f)  # 17 digits: read back exactly
    np.testing.assert_array_equal(t["clamped"].astype(bool), mask)
    assert 0 < mask.sum() < len(mask) and len(t) > 400
    for name in ("lowpass_step.csv", "lowpass_ramp.csv"):
        lp = _read(files[name])
        ref = AdaptiveLowPass2(SAMPLE_TIME_S)
        np.testing.assert_array_equal(lp["output"], [ref.step(u, f) for u, f in zip(lp["command"], lp["f1_hz"],
                                                                                      strict=True)])
        assert lp["f1_hz"].min() == fm.f_min_hz and lp["f1_hz"].max() > 3.0 and lp["output"].iloc[-1] > 0.99
    p = _read(files["payload.csv"])
    est = PayloadEstimator(crane, SAMPLE_TIME_S)
    mass = [est.step(x, y, s, a, b) for x, y, s, a, b in p[["lift_stroke_m", "jib_stroke_m", "extension_m",
                                                            "lift_pressure_a_pa", "lift_pressure_b_pa"]].to_numpy()]
    np.testing.assert_array_equal(p["mass_kg"], mass)
    # the log means something: the estimate settles near the known tip mass after the pick-up
    end = p["time_s"] > 3.5
    assert np.all(np.abs(p["mass_kg"][end] - p["true_tip_mass_kg"][end]) < 0.05 * p["true_tip_mass_kg"][end])
    assert p["true_tip_mass_kg"].iloc[-1] > p["true_tip_mass_kg"].iloc[0] + 50
