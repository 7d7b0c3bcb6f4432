"""Resume checks every chunk file it keeps: truncated, empty, wrongly shaped or misplaced chunks are computed
again (and the summary says which and why); stray files are reported and left alone. Resume over a finished
sweep of another grid is refused."""

from __future__ import annotations

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from _sweep_cases import VOLATILE, small_doc, table

from freqmap.errors import FreqmapError
from freqmap.sweep import parse_spec, run_sweep


def test_bad_chunks_are_recomputed_and_stray_files_reported(tmp_path):
    spec = parse_spec(small_doc())  # 60 points, chunks of 7 -> 9 chunks
    run_sweep(spec, out_dir=tmp_path, workers=1, max_chunks=6)
    parts = tmp_path / "eigendata.parts"
    c = {k: parts / f"chunk-{k:05d}.parquet" for k in range(6)}
    c[0].write_bytes(c[0].read_bytes()[:200])  # truncated
    c[1].write_bytes(b"")  # empty
    pq.write_table(pa.table({"point_id": list(range(7, 14))}), c[2])  # wrong columns
    c[3].write_bytes(c[4].read_bytes())  # readable, right schema, another chunk's point ids
    (parts / "notes.txt").write_text("not a chunk")
    (parts / "chunk-00099.parquet").write_bytes(c[5].read_bytes())  # beyond the grid's 9 chunks

    r = run_sweep(spec, out_dir=tmp_path, workers=1, resume=True)
    bad = {b["chunk"]: b["reason"] for b in r.summary["recomputed_bad_chunks"]}
    assert set(bad) == {0, 1, 2, 3}
    assert "not readable Parquet" in bad[0] and "not readable Parquet" in bad[1]
    assert "wrong columns" in bad[2] and "point ids" in bad[3]
    assert sorted(r.summary["stray_files"]) == ["chunk-00099.parquet", "notes.txt"]
    assert r.summary["resumed_chunks"] == 2 and r.summary["computed_chunks"] == 7  # only the bad and missing ones

    ref = table(run_sweep(spec, out_dir=tmp_path / "clean", workers=1).eigendata_path)
    got = table(r.eigendata_path)
    assert got["point_id"].is_unique and len(got) == 60
    pd.testing.assert_frame_equal(got.drop(columns=VOLATILE), ref.drop(columns=VOLATILE))


def test_resume_over_a_finished_sweep_of_another_grid_is_refused_and_keeps_it(tmp_path):
    spec = parse_spec(small_doc())
    done = run_sweep(spec, out_dir=tmp_path, workers=1)
    before = (tmp_path / "eigendata.parquet").read_bytes()
    edited = parse_spec(small_doc(grid={"tip_mass_kg": [0, 200, 400]}))
    with pytest.raises(FreqmapError, match="finished sweep of a different grid.*--overwrite"):
        run_sweep(edited, out_dir=tmp_path, workers=1, resume=True)
    assert (tmp_path / "eigendata.parquet").read_bytes() == before
    assert done.summary["n_points"] == 60
    r = run_sweep(edited, out_dir=tmp_path, workers=1, restart=True)  # explicit: replaced
    assert r.summary["n_points"] == 60 and r.summary["resumed_chunks"] == 0
    assert set(pd.read_parquet(tmp_path / "eigendata.parquet")["tip_mass_kg"]) == {0, 200, 400}


def test_resume_refuses_partial_results_of_another_code_version_or_input(tmp_path):
    """Issue 28: the resume manifest records the code version and the input files' sha256; another code version
    (or another crane file, through the input hash) is refused with --overwrite as the way out."""
    import json

    spec = parse_spec(small_doc())
    run_sweep(spec, out_dir=tmp_path, workers=1, max_chunks=1)
    man_path = tmp_path / "eigendata.parts" / "manifest.json"
    man = json.loads(man_path.read_text())
    assert len(man["sweep_code_sha256"]) == 64 and man["freqmap_version"]
    assert man["provenance"]["inputs"]["variant"]["sha256"] and man["provenance"]["command_line"] is not None
    man["sweep_code_sha256"] = "0" * 64
    man_path.write_text(json.dumps(man))
    with pytest.raises(FreqmapError, match="another code version.*--overwrite"):
        run_sweep(spec, out_dir=tmp_path, workers=1, resume=True)
    man["grid_hash"] = "f" * 64
    man_path.write_text(json.dumps(man))
    with pytest.raises(FreqmapError, match="input hash.*--overwrite"):
        run_sweep(spec, out_dir=tmp_path, workers=1, resume=True)
