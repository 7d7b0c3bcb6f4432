"""Sweep engine: grid expansion and spec validation, skipped/failed points, mode tracking, resume after
SIGKILL, Dask LocalCluster == local pool."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pandas as pd
import pytest

from freqmap.errors import FreqmapError, ValidationError
from freqmap.sweep.run import (
    AXES,
    THESIS_GRIDS,
    Grid,
    grid_hash,
    grid_points,
    load_spec,
    mac,
    parse_axis,
    parse_spec,
    run_sweep,
    snake_indices,
)

VOLATILE = ["elapsed_s"]  # wall-clock columns differ between runs


def small_doc(**over):
    doc = {
        "crane": "tj71f72",
        "grid": {"lift_stroke_m": [0.185, 0.33, 0.49, 0.61], "jib_stroke_m": {"start": 0.134, "stop": 0.73, "count": 5},
                 "extension_m": [0.0], "tip_mass_kg": [0, 400, 800]},
        "model": {"evaluator": "analytic"},
        "sweep": {"chunk_points": 7},
    }
    for k, v in over.items():
        doc[k] = {**doc.get(k, {}), **v} if isinstance(v, dict) else v
    return doc


def table(path) -> pd.DataFrame:
    return pd.read_parquet(path).sort_values("point_id").reset_index(drop=True)


# ----------------------------------------------------------------------------------------- grid
def test_parse_axis_list_and_range():
    assert parse_axis([0.3, 0.1, 0.2], "g") == (0.1, 0.2, 0.3)
    assert parse_axis({"start": 0.0, "stop": 1.0, "count": 5}, "g") == (0.0, 0.25, 0.5, 0.75, 1.0)
    assert parse_axis({"start": 2.0, "stop": 2.0, "count": 1}, "g") == (2.0,)


@pytest.mark.parametrize("shape", [(1, 1, 1, 1), (2, 3, 4, 5), (3, 1, 4, 2), (5, 2, 1, 7)])
def test_snake_order_is_a_neighbour_path_over_the_whole_grid(shape):
    n = int(np.prod(shape))
    idx = np.stack(snake_indices(np.arange(n), shape), axis=1)
    assert len({tuple(r) for r in idx}) == n  # a permutation of the cartesian product
    assert np.all(idx >= 0) and np.all(idx < np.array(shape))
    steps = np.abs(np.diff(idx, axis=0))
    assert np.all(steps.sum(axis=1) == 1)  # consecutive points: one axis, one step


def test_grid_points_by_index_matches_the_full_grid():
    g = Grid(lift_stroke_m=(0.2, 0.3, 0.4), jib_stroke_m=(0.1, 0.5), extension_m=(0.0, 1.0), tip_mass_kg=(0.0, 200.0))
    full = grid_points(g, 0, g.n_points)
    parts = [grid_points(g, s, s + 5) for s in range(0, g.n_points, 5)]
    for a in ("point_id", *AXES):
        assert np.array_equal(full[a], np.concatenate([p[a] for p in parts]))
    combos = set(zip(*(full[a].tolist() for a in AXES), strict=True))
    assert len(combos) == g.n_points == 24


def test_default_grids_are_the_thesis_appendix_a_grids():
    for name in ("patu655", "tj71f72", "tj71f100"):
        s = parse_spec({"crane": name})
        for a in AXES:
            assert list(getattr(s.grid, a)) == sorted(THESIS_GRIDS[name][a])
    assert parse_spec({"crane": "patu655"}).grid.n_points == 9 * 5 * 3
    assert parse_spec({"crane": "tj71f100"}).grid.shape == (4, 5, 4, 5)


def test_shipped_pipeline_specs_load(repo_dir):
    for name in ("patu655", "tj71f72", "tj71f100"):
        s = load_spec(repo_dir / "pipelines" / f"{name}.toml")
        assert s.crane_name == f"{name}-calibrated"  # the shipped pipelines use the calibrated variants
        assert s.out_dir.endswith(f"out/{name}")
        for a in AXES:
            assert list(getattr(s.grid, a)) == sorted(THESIS_GRIDS[name][a])


@pytest.mark.parametrize(
    "doc, needles",
    [
        ({"crane": "tj71f72", "colour": 1}, ["'colour'", "unknown key", "crane"]),
        ({"crane": "nosuch"}, ["'crane'", "'nosuch'", "tj71f72"]),
        ({}, ["'crane'", "missing"]),
        (small_doc(grid={"lift_stroke": [0.2]}), ["grid.lift_stroke", "unknown key", "lift_stroke_m"]),
        (small_doc(grid={"jib_stroke_m": {"start": 0.1, "stop": 0.5}}), ["grid.jib_stroke_m", "count"]),
        (small_doc(grid={"jib_stroke_m": {"start": 0.5, "stop": 0.1, "count": 3}}), ["grid.jib_stroke_m", "stop"]),
        (small_doc(grid={"jib_stroke_m": {"start": 0.1, "stop": 0.5, "count": 2.5}}), ["count", "2.5", "integer"]),
        (small_doc(grid={"tip_mass_kg": [0, "heavy"]}), ["grid.tip_mass_kg[1]", "'heavy'", "number"]),
        (small_doc(grid={"tip_mass_kg": [0, 200, 200]}), ["grid.tip_mass_kg", "duplicate", "200"]),
        (small_doc(grid={"tip_mass_kg": []}), ["grid.tip_mass_kg", "at least one"]),
        (small_doc(grid={"lift_stroke_m": [2.0, 3.0]}), ["grid.lift_stroke_m", "0.185", "0.61"]),
        (small_doc(model={"evaluator": "magic"}), ["model.evaluator", "'magic'", "analytic", "exudyn"]),
        (small_doc(model={"n_modes": 0}), ["model.n_modes", "0", "[1, 50]"]),
        (small_doc(model={"fidelity": 3}), ["model.fidelity", "table"]),
        (small_doc(sweep={"chunk_points": 0}), ["sweep.chunk_points", "0"]),
        (small_doc(sweep={"mac_min": 1.5}), ["sweep.mac_min", "1.5", "[0, 1]"]),
        (small_doc(sweep={"chunk_size": 3}), ["sweep.chunk_size", "unknown key", "chunk_points"]),
        (small_doc(fit={"stage1_basis": "cubic-spline"}), ["fit.stage1_basis", "cubic-spline"]),
        (small_doc(fit={"mass_offset_kg": -5}), ["fit.mass_offset_kg", "-5"]),
        (small_doc(fit={"exclude_glitches": "yes"}), ["fit.exclude_glitches", "'yes'", "true or false"]),
        (small_doc(output={"out_dir": ""}), ["output.out_dir"]),
        ({**small_doc(), "spec_version": "2.0"}, ["spec_version", "2.0"]),
    ],
)
def test_bad_specs_are_rejected_with_field_value_and_allowed(doc, needles):
    with pytest.raises(ValidationError) as ei:
        parse_spec(doc, origin="spec.toml")
    msg = str(ei.value)
    assert msg.startswith("spec.toml")
    for n in needles:
        assert n in msg, (n, msg)


def test_spec_file_resolves_crane_path_relative_to_the_spec(tmp_path, repo_dir):
    (tmp_path / "cr").mkdir()
    (tmp_path / "cr" / "mine.toml").write_bytes((repo_dir / "data/cranes/tj71f72.toml").read_bytes())
    (tmp_path / "p.toml").write_text('crane = "cr/mine.toml"\n[grid]\ntip_mass_kg = [0, 100]\n')
    s = load_spec(tmp_path / "p.toml")
    assert s.crane_ref == str((tmp_path / "cr" / "mine.toml").resolve())
    (tmp_path / "q.toml").write_text('crane = "cr/missing.toml"\n')
    with pytest.raises(ValidationError, match="missing.toml"):
        load_spec(tmp_path / "q.toml")
    (tmp_path / "r.toml").write_text('crane = "tj71f72"\n[grid\n')
    with pytest.raises(ValidationError, match="not valid TOML"):
        load_spec(tmp_path / "r.toml")


def test_grid_hash_changes_with_grid_model_and_chunking():
    base = parse_spec(small_doc())
    h = grid_hash(base)
    assert grid_hash(parse_spec(small_doc())) == h
    assert grid_hash(parse_spec(small_doc(grid={"tip_mass_kg": [0, 400]}))) != h
    assert grid_hash(parse_spec(small_doc(sweep={"chunk_points": 8}))) != h
    assert grid_hash(parse_spec(small_doc(model={"fidelity": {"k0_n_m": 2e5}}))) != h


# --------------------------------------------------------------------------------- sweep basics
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


def test_failed_points_are_kept_with_their_error(tmp_path):
    spec = parse_spec(small_doc(model={"fidelity": {"fail_point_ids": [3, 17, 40], "fail_above_lift_stroke_m": 0.6}}))
    r = run_sweep(spec, out_dir=tmp_path, workers=1)
    t = table(r.eigendata_path)
    failed = t[t["status"] == "failed"]
    expect = set(t.index[(t["lift_stroke_m"] > 0.6)]) | {3, 17, 40}
    assert set(failed["point_id"]) == expect
    assert failed["error"].str.contains("forced failure").all()
    assert failed["f1_hz"].isna().all()
    assert r.summary["failed"] == len(expect)
    assert {f["point_id"] for f in r.summary["failed_points"]} == expect
    # the point after a failure in the same chunk is still evaluated (and identical to a clean run)
    clean = table(run_sweep(parse_spec(small_doc()), out_dir=tmp_path / "clean", workers=1).eigendata_path)
    ok = t["status"] == "ok"
    assert np.array_equal(t.loc[ok, "f1_hz"].to_numpy(), clean.loc[ok, "f1_hz"].to_numpy())


def test_evaluator_that_cannot_be_built_aborts_with_a_clear_error(tmp_path):
    spec = parse_spec(small_doc(model={"fidelity": {"no_such_option": 1}}))
    with pytest.raises(ValidationError, match="no_such_option"):
        run_sweep(spec, out_dir=tmp_path, workers=1)


def test_mode_tracking_flags_a_switch_of_the_lowest_mode(tmp_path):
    spec = parse_spec(small_doc(model={"fidelity": {"mode_switch_point_ids": [12]}}))
    r = run_sweep(spec, out_dir=tmp_path, workers=1)
    t = table(r.eigendata_path)
    flagged = t[t["mode_flag"] != ""]
    # the switched point differs from both neighbours: 12 (vs 11) and 13 (vs 12)
    assert set(flagged["point_id"]) == {12, 13}
    assert "MAC" in flagged["mode_flag"].iloc[0] and "mode family" in flagged["mode_flag"].iloc[0]
    assert t.loc[t["point_id"] == 12, "mac_prev"].item() < 0.8
    assert t.loc[t["point_id"] == 5, "mac_prev"].item() > 0.99
    assert r.summary["n_mode_flagged"] == 2 and {f["point_id"] for f in r.summary["mode_flagged"]} == {12, 13}


def test_mac():
    assert mac([1, 0], [2, 0]) == pytest.approx(1.0)
    assert mac([1, 0], [0, 1]) == pytest.approx(0.0)
    assert mac([1, 1], [-1, -1]) == pytest.approx(1.0)
    assert np.isnan(mac([], []))


# --------------------------------------------------------------------------------------- resume
_CHILD = textwrap.dedent(
    """
    import json, sys
    from freqmap.sweep.run import parse_spec, run_sweep
    doc = json.loads(sys.argv[1])
    run_sweep(parse_spec(doc), out_dir=sys.argv[2], workers=int(sys.argv[3]))
    """
)


def slow_doc(delay_s: float):
    return small_doc(model={"fidelity": {"delay_s": delay_s, "fail_point_ids": [9]}}, sweep={"chunk_points": 4})


def test_resume_after_sigkill_loses_and_duplicates_nothing(tmp_path):
    doc = slow_doc(0.03)  # 60 points, 15 chunks, ~2 s in total on 2 workers
    out = tmp_path / "killed"
    proc = subprocess.Popen([sys.executable, "-c", _CHILD, json.dumps(doc), str(out), "2"],
                            start_new_session=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    parts = out / "eigendata.parts"
    t0 = time.monotonic()
    try:
        while len(list(parts.glob("chunk-*.parquet"))) < 3:
            assert proc.poll() is None, proc.stderr.read().decode()
            assert time.monotonic() - t0 < 60, "sweep subprocess wrote no chunks"
            time.sleep(0.01)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)  # the parent and its pool workers, no cleanup
        proc.wait()
    assert proc.returncode == -signal.SIGKILL
    n_before = len(list(parts.glob("chunk-*.parquet")))
    assert 3 <= n_before < 15 and not (out / "eigendata.parquet").exists()

    spec = parse_spec(doc)
    with pytest.raises(FreqmapError, match="--resume"):  # refuses to silently overwrite or mix
        run_sweep(spec, out_dir=out, workers=1)
    other = parse_spec(slow_doc(0.0))  # a different model setting -> a different grid hash
    with pytest.raises(FreqmapError, match="different grid"):
        run_sweep(other, out_dir=out, workers=1, resume=True)

    r = run_sweep(spec.replace(fidelity={**spec.fidelity}), out_dir=out, workers=2, resume=True)
    assert r.summary["resumed_chunks"] == n_before
    assert r.summary["computed_chunks"] == 15 - n_before
    resumed = table(r.eigendata_path)

    ref = table(run_sweep(spec, out_dir=tmp_path / "clean", workers=1).eigendata_path)
    assert resumed["point_id"].is_unique and len(resumed) == len(ref) == 60
    pd.testing.assert_frame_equal(resumed.drop(columns=VOLATILE), ref.drop(columns=VOLATILE))
    assert (resumed["status"] == "failed").sum() == 1

    again = run_sweep(spec, out_dir=out, workers=1, resume=True)  # already complete: nothing recomputed
    assert again.summary["computed_chunks"] == 0
    pd.testing.assert_frame_equal(table(again.eigendata_path), resumed)


def test_partial_run_then_resume_and_restart(tmp_path):
    spec = parse_spec(small_doc())
    part = run_sweep(spec, out_dir=tmp_path, workers=1, max_chunks=3)
    assert part.summary["partial"] and len(list((tmp_path / "eigendata.parts").glob("chunk-*.parquet"))) == 3
    (tmp_path / "eigendata.parts" / ".chunk-00004.parquet.tmp-1-1").write_bytes(b"half a file")  # killed mid-write
    r = run_sweep(spec, out_dir=tmp_path, workers=1, resume=True)
    assert r.summary["resumed_chunks"] == 3
    full = table(r.eigendata_path)
    r2 = run_sweep(spec, out_dir=tmp_path / "b", workers=1, max_chunks=2)
    r2 = run_sweep(spec, out_dir=tmp_path / "b", workers=1, restart=True)
    assert r2.summary["resumed_chunks"] == 0
    pd.testing.assert_frame_equal(table(r2.eigendata_path).drop(columns=VOLATILE), full.drop(columns=VOLATILE))


# ------------------------------------------------------------------------------------ executors
def test_dask_local_cluster_gives_the_same_table_as_the_local_pool(tmp_path):
    pytest.importorskip("distributed")
    spec = parse_spec(small_doc(model={"fidelity": {"fail_point_ids": [5]}}))
    pool = table(run_sweep(spec, out_dir=tmp_path / "pool", workers=2).eigendata_path)
    dsk = run_sweep(spec, out_dir=tmp_path / "dask", workers=2, dask=True, dask_processes=False)
    assert dsk.summary["executor"] == "dask"
    pd.testing.assert_frame_equal(table(dsk.eigendata_path).drop(columns=VOLATILE), pool.drop(columns=VOLATILE))
    inproc = table(run_sweep(spec, out_dir=tmp_path / "one", workers=1).eigendata_path)
    pd.testing.assert_frame_equal(inproc.drop(columns=VOLATILE), pool.drop(columns=VOLATILE))


def test_exudyn_evaluator_undamped_option_and_reset_equal_fresh_model():
    """fidelity.damped = false skips the damping ratios (zeros) and nothing else; a reset model gives the
    numbers of a new evaluator exactly; unknown keys still name the allowed ones."""
    from freqmap.sweep.run import make_exudyn_evaluator

    pts = [{"point_id": i, "lift_stroke_m": x, "jib_stroke_m": y, "extension_m": 0.0, "tip_mass_kg": m}
           for i, (x, y, m) in enumerate([(0.33, 0.417, 400.0), (0.49, 0.59, 0.0), (0.185, 0.134, 800.0)])]
    ev = make_exudyn_evaluator("tj71f72", {}, 4)
    ev_u = make_exudyn_evaluator("tj71f72", {"damped": False}, 4)
    first = [ev(p, i == 0) for i, p in enumerate(pts)]
    again = ev(pts[0], True)  # reset at a chunk start: same as the very first evaluation
    assert again == first[0]
    fresh = make_exudyn_evaluator("tj71f72", {}, 4)(pts[2], True)
    assert fresh == first[2]
    for p, r in zip(pts, first, strict=True):
        u = ev_u(p, False)
        assert u["frequencies_hz"] == r["frequencies_hz"] and u["mode_label"] == r["mode_label"]
        assert all(z == 0.0 for z in u["damping_ratios"]) and any(z > 0 for z in r["damping_ratios"])
    with pytest.raises(ValidationError, match="damped"):
        make_exudyn_evaluator("tj71f72", {"dampd": True}, 4)
    with pytest.raises(ValidationError, match="true or false"):
        make_exudyn_evaluator("tj71f72", {"damped": "yes"}, 4)


def test_worker_env_is_set_for_workers_and_restored(monkeypatch):
    from freqmap.sweep.run import WORKER_ENV, _WorkerEnv

    monkeypatch.delenv("OPENBLAS_NUM_THREADS", raising=False)
    monkeypatch.setenv("OMP_NUM_THREADS", "3")
    env = _WorkerEnv()
    assert os.environ["OPENBLAS_NUM_THREADS"] == "1" and os.environ["OMP_NUM_THREADS"] == "3"  # a user value is kept
    env.restore()
    assert "OPENBLAS_NUM_THREADS" not in os.environ and os.environ["OMP_NUM_THREADS"] == "3"
    assert set(WORKER_ENV) >= {"OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"}


def test_bench_evaluator_times_the_same_points_as_the_sweep():
    from freqmap.sweep import bench_evaluator, bench_sweep

    b = bench_evaluator("tj71f72", n_points=16, evaluator="analytic")
    s = bench_sweep("tj71f72", n_points=16, workers=[1], evaluator="analytic")
    assert b["n_points"] == s["runs"][0]["evaluated_points"] and b["ms_per_point"] > 0


@pytest.mark.parametrize("method", ["fork", "spawn"])
def test_exudyn_sweep_with_a_process_pool_equals_in_process(tmp_path, monkeypatch, method):
    """Forked workers drop the parent's cached evaluator and build their own model; forked or spawned,
    the table equals the in-process one exactly (every chunk starts from a reset model)."""
    import multiprocessing as mp

    if method not in mp.get_all_start_methods():
        pytest.skip(f"no {method} start method here")
    doc = {"crane": "tj71f72", "model": {"evaluator": "exudyn", "n_modes": 3},
           "grid": {"lift_stroke_m": [0.33, 0.49], "jib_stroke_m": [0.323, 0.417], "tip_mass_kg": [0, 400]},
           "sweep": {"chunk_points": 2}}
    spec = parse_spec(doc)
    one = run_sweep(spec, out_dir=tmp_path / "one", workers=1)
    monkeypatch.setenv("FREQMAP_START_METHOD", method)
    two = run_sweep(spec, out_dir=tmp_path / "two", workers=2)
    assert two.summary["executor"] == "process-pool"
    pd.testing.assert_frame_equal(table(one.eigendata_path).drop(columns=VOLATILE),
                                  table(two.eigendata_path).drop(columns=VOLATILE))


def test_ctrl_c_exits_130_with_a_resume_hint_and_keeps_finished_chunks(tmp_path):
    """SIGINT to the whole process group (what a terminal's Ctrl-C does) during `freqmap sweep`."""
    spec_path = tmp_path / "slow.toml"
    doc = slow_doc(0.03)
    out = tmp_path / "interrupted"
    lines = [f'crane = "{doc["crane"]}"', "[grid]"]
    def toml_value(v):
        if isinstance(v, dict):
            return "{ " + ", ".join(f"{k} = {json.dumps(x)}" for k, x in v.items()) + " }"
        return json.dumps(v)

    lines += [f"{k} = {toml_value(v)}" for k, v in doc["grid"].items()]
    lines += ["[model]", f'evaluator = "{doc["model"]["evaluator"]}"',
              "fidelity = { delay_s = 0.03, fail_point_ids = [9] }", "[sweep]", "chunk_points = 4"]
    spec_path.write_text("\n".join(lines) + "\n")

    def restore_sigint():
        signal.signal(signal.SIGINT, signal.SIG_DFL)  # a background test runner may ignore SIGINT

    proc = subprocess.Popen([sys.executable, "-c", "from freqmap.cli.app import app; app()", "sweep", str(spec_path),
                             "--out", str(out), "--workers", "2", "--no-progress"],
                            start_new_session=True, preexec_fn=restore_sigint,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    parts = out / "eigendata.parts"
    t0 = time.monotonic()
    try:
        while len(list(parts.glob("chunk-*.parquet"))) < 2:
            assert proc.poll() is None, proc.stderr.read()
            assert time.monotonic() - t0 < 60, "sweep subprocess wrote no chunks"
            time.sleep(0.01)
        os.killpg(proc.pid, signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 130, err
    assert "interrupted" in err and "--resume" in err and "Traceback" not in err
    n_kept = len(list(parts.glob("chunk-*.parquet")))
    assert 2 <= n_kept < 15
    r = run_sweep(parse_spec(doc), out_dir=out, workers=1, resume=True)
    assert r.summary["resumed_chunks"] == n_kept and len(table(r.eigendata_path)) == 60
