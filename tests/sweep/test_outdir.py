"""The output folder: checked before the work starts (one error line), locked against a second run (a SIGKILLed
run's lock never blocks), crane names that cannot leave ./out, stale temporaries of killed runs removed."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from _sweep_cases import small_doc

from freqmap.errors import FreqmapError
from freqmap.sweep import parse_spec, run_sweep
from freqmap.sweep.outdir import LOCK_NAME, out_dir_lock, prepare_out_dir, safe_path_name
from freqmap.sweep.spec import _parse_out_dir

FREQMAP = str(Path(sys.executable).parent / "freqmap")


def test_a_file_where_the_folder_should_be_is_one_error_before_any_work(tmp_path):
    (tmp_path / "f").write_text("x")
    spec = parse_spec(small_doc())
    for out in (tmp_path / "f", tmp_path / "f" / "sub"):
        with pytest.raises(FreqmapError, match="is a file, not a folder"):
            run_sweep(spec, out_dir=out, workers=1)


def test_a_folder_that_cannot_be_written_is_refused(tmp_path, monkeypatch):
    monkeypatch.setattr(os, "access", lambda *a, **k: False)  # root ignores file modes: simulate a read-only folder
    with pytest.raises(FreqmapError, match="is not writable"):
        prepare_out_dir(tmp_path / "ro")


def test_cli_output_folder_errors_are_one_line(tmp_path):
    (tmp_path / "f").write_text("x")
    spec = tmp_path / "s.toml"
    spec.write_text('crane = "tj71f72"\n[model]\nevaluator = "analytic"\n', encoding="utf-8")
    r = subprocess.run([FREQMAP, "run", str(spec), "--out", str(tmp_path / "f" / "o"), "--workers", "1"],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode != 0 and r.stderr.startswith("error: ") and r.stderr.count("\n") == 1, r.stderr
    assert "is a file" in r.stderr


_HOLD = textwrap.dedent("""
    import sys, time
    from freqmap.sweep.outdir import out_dir_lock
    with out_dir_lock(sys.argv[1]):
        print("locked", flush=True)
        time.sleep(120)
""")


def test_a_second_run_into_the_same_folder_is_refused_and_a_killed_runs_lock_does_not_block(tmp_path):
    holder = subprocess.Popen([sys.executable, "-c", _HOLD, str(tmp_path)], stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "locked"
        spec = parse_spec(small_doc())
        with pytest.raises(FreqmapError, match="another freqmap run is writing into"):
            run_sweep(spec, out_dir=tmp_path, workers=1)
        assert not (tmp_path / "eigendata.parts").exists()
    finally:
        holder.send_signal(signal.SIGKILL)
        holder.wait()
    assert (tmp_path / LOCK_NAME).exists()  # the stale lock file stays ...
    r = run_sweep(parse_spec(small_doc()), out_dir=tmp_path, workers=1)  # ... and does not block
    assert r.summary["n_points"] == 60


def test_the_lock_is_reentrant_within_a_process_and_released_after(tmp_path):
    with out_dir_lock(tmp_path), out_dir_lock(tmp_path):
        pass
    r = subprocess.run([sys.executable, "-c", _HOLD.replace("time.sleep(120)", "pass"), str(tmp_path)],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and "locked" in r.stdout


@pytest.mark.parametrize("name, want", [("../../x", "_.._x"), ("tj71f72", "tj71f72"), ("a/b\\c d", "a_b_c_d"),
                                        ("..", "crane"), ("", "crane")])
def test_names_in_paths_are_sanitised_and_the_default_out_dir_stays_in_out(name, want):
    assert safe_path_name(name) == want
    out = Path(_parse_out_dir({}, name, "<spec>"))
    assert out.parent == Path("out").absolute()


def test_stale_temporaries_of_dead_processes_are_removed_at_the_next_run(tmp_path):
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    stale = tmp_path / f".eigendata.parquet.tmp-{dead.pid}-1234"
    live = tmp_path / f".eigendata.parquet.tmp-{os.getppid()}-1"  # a running process's file is not touched
    stale.write_bytes(b"half a file")
    live.write_bytes(b"in use")
    run_sweep(parse_spec(small_doc()), out_dir=tmp_path, workers=1)
    assert not stale.exists() and live.exists()


