"""Chunk store: the grid hash, resume after SIGKILL (nothing lost or duplicated), partial runs, restart."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time

import pandas as pd
import pytest
from _sweep_cases import VOLATILE, slow_doc, small_doc, table

from freqmap.errors import FreqmapError
from freqmap.sweep import parse_spec, run_sweep
from freqmap.sweep.store import grid_hash


def test_grid_hash_changes_with_grid_model_and_chunking():
    base = parse_spec(small_doc())
    h = grid_hash(base)
    assert grid_hash(parse_spec(small_doc())) == h
    assert grid_hash(parse_spec(small_doc(grid={"tip_mass_kg": [0, 400]}))) != h
    assert grid_hash(parse_spec(small_doc(sweep={"chunk_points": 8}))) != h
    assert grid_hash(parse_spec(small_doc(model={"fidelity": {"k0_n_m": 2e5}}))) != h


_CHILD = textwrap.dedent(
    """
    import json, sys
    from freqmap.sweep import parse_spec, run_sweep
    doc = json.loads(sys.argv[1])
    run_sweep(parse_spec(doc), out_dir=sys.argv[2], workers=int(sys.argv[3]))
    """
)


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
