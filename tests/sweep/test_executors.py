"""Executors: Dask LocalCluster == local pool == in-process, worker environment, forked and spawned Exudyn
workers equal in-process, Ctrl-C handled once by the parent."""

from __future__ import annotations

import contextlib
import json
import multiprocessing as mp
import os
import signal
import subprocess
import sys
import time

import pandas as pd
import pytest
from _sweep_cases import VOLATILE, slow_doc, small_doc, table

from freqmap.sweep import parse_spec, run_sweep
from freqmap.sweep.executors import WORKER_ENV, _WorkerEnv


def test_dask_local_cluster_gives_the_same_table_as_the_local_pool(tmp_path):
    pytest.importorskip("distributed")
    spec = parse_spec(small_doc(model={"fidelity": {"fail_point_ids": [5]}}))
    pool = table(run_sweep(spec, out_dir=tmp_path / "pool", workers=2).eigendata_path)
    dsk = run_sweep(spec, out_dir=tmp_path / "dask", workers=2, dask=True, dask_processes=False)
    assert dsk.summary["executor"] == "dask"
    pd.testing.assert_frame_equal(table(dsk.eigendata_path).drop(columns=VOLATILE), pool.drop(columns=VOLATILE))
    inproc = table(run_sweep(spec, out_dir=tmp_path / "one", workers=1).eigendata_path)
    pd.testing.assert_frame_equal(inproc.drop(columns=VOLATILE), pool.drop(columns=VOLATILE))


def test_worker_env_is_set_for_workers_and_restored(monkeypatch):
    monkeypatch.delenv("OPENBLAS_NUM_THREADS", raising=False)
    monkeypatch.setenv("OMP_NUM_THREADS", "3")
    env = _WorkerEnv()
    assert os.environ["OPENBLAS_NUM_THREADS"] == "1" and os.environ["OMP_NUM_THREADS"] == "3"  # a user value is kept
    env.restore()
    assert "OPENBLAS_NUM_THREADS" not in os.environ and os.environ["OMP_NUM_THREADS"] == "3"
    assert set(WORKER_ENV) >= {"OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"}


@pytest.mark.parametrize("method", ["fork", "spawn"])
def test_exudyn_sweep_with_a_process_pool_equals_in_process(tmp_path, monkeypatch, method):
    """Forked workers drop the parent's cached evaluator and build their own model; forked or spawned,
    the table equals the in-process one exactly (every chunk starts from a reset model)."""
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

    proc = subprocess.Popen([sys.executable, "-c", "from freqmap.cli.main import app; app()", "sweep", str(spec_path),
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


_POOL_PARENT = """
import json, sys, time
from freqmap.sweep import parse_spec
from freqmap.sweep.executors import LocalExecutor, run_chunk
from freqmap.sweep.run import _chunk_tasks
spec = parse_spec(json.loads(sys.argv[1]))
ex = LocalExecutor(2)
futs = [ex.pool.submit(run_chunk, t) for t in _chunk_tasks(spec, list(range(10)))]
time.sleep(0.5)  # spawned workers start on the first submits
print(json.dumps(sorted(ex.pool._processes)), flush=True)
time.sleep(300)
"""


def _gone(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] in ("Z", "X")  # a zombie no longer runs
    except FileNotFoundError:
        return True


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
@pytest.mark.parametrize("start_method", ["fork", "spawn"])
@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM])
def test_pool_workers_exit_when_their_parent_is_killed(start_method, sig):
    env = {**os.environ, "FREQMAP_START_METHOD": start_method}
    doc = slow_doc(0.5)  # busy workers: each chunk takes 2 s
    parent = subprocess.Popen([sys.executable, "-c", _POOL_PARENT, json.dumps(doc)], stdout=subprocess.PIPE,
                              text=True, env=env, start_new_session=True)
    try:
        workers = json.loads(parent.stdout.readline())
        assert len(workers) == 2 and not any(_gone(p) for p in workers)
        parent.send_signal(sig)  # the parent only, not its process group
        parent.wait(timeout=10)
        t0 = time.monotonic()
        while not all(_gone(p) for p in workers) and time.monotonic() - t0 < 5.0:
            time.sleep(0.05)
        assert all(_gone(p) for p in workers), f"workers {workers} outlived their parent ({sig.name})"
    finally:
        for p in workers if "workers" in locals() else []:
            with contextlib.suppress(ProcessLookupError):
                os.kill(p, signal.SIGKILL)
        with contextlib.suppress(ProcessLookupError):
            os.killpg(parent.pid, signal.SIGKILL)


@pytest.mark.parametrize("workers", [1, 2])
def test_every_worker_is_warmed_on_one_point_before_the_chunks(tmp_path, workers):
    """Each process builds its evaluator and evaluates the first workspace point once before any chunk
    (LocalExecutor(warm_task=...)); the table is the same as without the warm-up (run_chunk in this process)."""
    from _sweep_cases import small_doc, table

    from freqmap.sweep import parse_spec, run_sweep
    from freqmap.sweep.executors import ChunkTask, run_chunk

    log = tmp_path / "calls.log"
    spec = parse_spec(small_doc(model={"evaluator": "_sweep_cases:factory_logging_calls",
                                       "fidelity": {"log_path": str(log)}}))
    r = run_sweep(spec, out_dir=tmp_path / "out", workers=workers)
    assert r.summary["warmup_s"] > 0 and r.summary["teardown_s"] >= 0
    lines = log.read_text().split("\n")[:-1]
    builds = [ln.split()[1] for ln in lines if ln.startswith("build")]
    calls = [ln.split() for ln in lines if not ln.startswith("build")]
    pids = {p for p, _ in calls}
    assert sorted(builds) == sorted(pids) and len(pids) == workers  # one build per process that evaluated
    for pid in pids:  # its first call is the warm-up point (point 0: inside the workspace), then chunks
        first = next(int(i) for p, i in calls if p == pid)
        assert first == 0
    assert len(calls) == r.summary["evaluated_points"] + workers  # each process evaluated one extra point
    direct = [run_chunk(ChunkTask(k, k * spec.chunk_points, min((k + 1) * spec.chunk_points, spec.grid.n_points),
                                  spec.crane_ref, spec.grid, spec.evaluator, spec.evaluator_options, spec.n_modes))
              for k in range(-(-spec.grid.n_points // spec.chunk_points))]
    f1 = [v for c in direct for v in c["f1_hz"]]
    t = table(r.eigendata_path)
    assert t["f1_hz"].fillna(-1).tolist() == [-1 if v != v else v for v in f1]
