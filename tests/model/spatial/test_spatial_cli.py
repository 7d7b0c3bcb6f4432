"""`freqmap linearize --model 3d --json`: both families, the lower as f1, labels; refusals before any work."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest


def _run(*args: str) -> subprocess.CompletedProcess:
    code = "from freqmap.cli.main import app; app()"
    return subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True, timeout=300)


@pytest.mark.slow
def test_linearize_3d_json_gives_both_families():
    p = _run("linearize", "--crane", "tj71f72", "--lift-stroke", "0.33", "--jib-stroke", "0.323", "--mass", "400",
             "--model", "3d", "--slew-angle-deg", "20", "--json")
    assert p.returncode == 0, p.stderr
    d = json.loads(p.stdout)
    for key in ("f_vertical_hz", "f_lateral_hz", "f1_hz", "vertical_label", "lateral_label", "f1_family"):
        assert key in d
    assert d["f1_hz"] == min(d["f_vertical_hz"], d["f_lateral_hz"])
    assert d["vertical_label"].startswith("vertical ") and d["lateral_label"].startswith("lateral ")
    assert d["slew_angle_deg"] == 20.0 and d["k_slew_n_m_rad"] > 0
    # the vertical family is the planar model's f1 (within the 3D beams' discretisation)
    planar = json.loads(_run("linearize", "--crane", "tj71f72", "--lift-stroke", "0.33", "--jib-stroke", "0.323", "--mass",
                             "400", "--json").stdout)
    assert d["f_vertical_hz"] == pytest.approx(planar["f1_hz"], rel=5e-3)


@pytest.mark.parametrize("args, msg", [
    (["--model", "2d"], "--model"),
    (["--slew-angle-deg", "10"], "--slew-angle-deg"),
    (["--model", "3d", "--slew-angle-deg", "89"], "slew_angle_range_deg"),
])
def test_linearize_refusals_are_one_error_line(args, msg):
    p = _run("linearize", "--crane", "tj71f72", "--lift-stroke", "0.33", "--jib-stroke", "0.323", *args)
    assert p.returncode == 2
    assert p.stderr.startswith("error:") and msg in p.stderr.splitlines()[0]


def test_bench_model_3d_report_shape():
    from freqmap.bench.model_3d import bench_model_3d

    (row,) = bench_model_3d(["patu655"], n_points=1, repeats=1)
    for key in ("ms_per_point", "eigh_ms", "ratio", "dof", "tangent_ms", "static_ms", "block_eigh_ms"):
        assert row[key] > 0
    assert row["dof"] == row["dof_vertical"] + row["dof_lateral"]
