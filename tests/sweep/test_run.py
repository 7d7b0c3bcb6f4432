"""run_sweep: the eigendata table's columns, skipped points, the summary; names that left the package."""

from __future__ import annotations

import pytest
from _sweep_cases import table

from freqmap.sweep import parse_spec, run_sweep


def test_sweep_table_columns_skips_and_summary(tmp_path):
    spec = parse_spec({"crane": "tj71f100", "model": {"evaluator": "analytic", "n_modes": 4},
                       "grid": {"extension_m": [0.0, 1.0], "tip_mass_kg": [300, 1000]}})
    r = run_sweep(spec, out_dir=tmp_path, workers=1)
    t = table(r.eigendata_path)
    assert len(t) == spec.grid.n_points == 4 * 5 * 2 * 2
    assert t["point_id"].tolist() == list(range(len(t)))
    for c in ("lift_stroke_m", "jib_stroke_m", "extension_m", "tip_mass_kg", "f1_hz", "f4_hz", "damping_ratio_4",
              "mode_label", "status", "error", "solver_path", "elapsed_s", "crane", "mac_prev", "mode_flag"):
        assert c in t.columns, c
    assert "f5_hz" not in t.columns
    sk = t[t["status"] == "skipped"]
    # extension only at jib angles 0..-90 deg: Y = 0.73 m (-120 deg) with s_E = 1 m is outside
    assert len(sk) > 0 and (sk["extension_m"] > 0).all() and (sk["jib_stroke_m"] == 0.73).any()
    assert sk["error"].str.contains("jib angle").all() and sk["f1_hz"].isna().all()
    ok = t[t["status"] == "ok"]
    assert (ok["f1_hz"] > 0).all() and (ok["error"] == "").all()
    assert r.summary["ok"] + r.summary["skipped"] + r.summary["failed"] == len(t)
    assert r.summary["skipped"] == len(sk) and r.summary["failed"] == 0
    assert not (tmp_path / "eigendata.parts").exists()  # consolidated and cleaned up
    assert r.summary["points_per_s"] > 0


@pytest.mark.parametrize("name, new", [("run_pipeline", "freqmap.pipeline"), ("fit_eigendata", "freqmap.pipeline"),
                                       ("bench_sweep", "freqmap.bench.sweep"),
                                       ("bench_evaluator", "freqmap.bench.sweep")])
def test_names_that_moved_out_of_the_package_say_where_they_are(name, new):
    with pytest.raises(ImportError, match=f"from {new} import {name}"):
        exec(f"from freqmap.sweep import {name}", {})


def test_chunks_run_longest_first_and_the_order_changes_no_result(tmp_path, monkeypatch):
    """longest_first orders chunks by their workspace points (counted here point by point with the scalar
    kinematics check), ties in chunk order; a sweep run in plain chunk order gives the same table."""
    import numpy as np

    import freqmap.sweep.run as run_mod
    from freqmap.sweep.grid import grid_points
    from freqmap.variants import load_crane, workspace_check

    spec = parse_spec({"crane": "tj71f100", "model": {"evaluator": "analytic", "n_modes": 4},
                       "grid": {"extension_m": [0.0, 1.0, 2.0], "tip_mass_kg": [300, 1000]},
                       "sweep": {"chunk_points": 6}})
    crane = load_crane(spec.crane_ref)
    n_chunks = -(-spec.grid.n_points // spec.chunk_points)
    counts = []
    for k in range(n_chunks):
        pts = grid_points(spec.grid, k * spec.chunk_points, (k + 1) * spec.chunk_points)
        counts.append(sum(bool(workspace_check(crane, *(np.array([pts[a][j]]) for a in
                                                       ("lift_stroke_m", "jib_stroke_m", "extension_m",
                                                        "tip_mass_kg")))[0][0]) for j in range(pts["point_id"].size)))
    assert len(set(counts)) > 1  # the case has chunks of different cost
    order = run_mod.longest_first(spec, list(range(n_chunks)))
    assert sorted(order) == list(range(n_chunks))
    assert [counts[k] for k in order] == sorted(counts, reverse=True)
    for a, b in zip(order[:-1], order[1:], strict=True):
        assert counts[a] > counts[b] or a < b  # ties keep chunk order
    sorted_run = table(run_sweep(spec, out_dir=tmp_path / "a", workers=1).eigendata_path)
    monkeypatch.setattr(run_mod, "longest_first", lambda spec, todo: list(todo))
    plain_run = table(run_sweep(spec, out_dir=tmp_path / "b", workers=1).eigendata_path)
    cols = [c for c in sorted_run.columns if c != "elapsed_s"]
    assert sorted_run[cols].equals(plain_run[cols])
