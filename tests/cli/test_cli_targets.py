"""Nothing overwritten silently, nothing half-written (issue 28 item 5), through the CLI in this process.

Regression tests for the classes of the hostile-input sweep: output targets (a folder, a missing folder, below a
file, read-only) for fit, export (every format), filter, identify and --plot, refused in one ``error:`` line
before any work; a full disk (an injected ENOSPC) in export, fit and a sweep, one line, the previous file
intact and the sweep resumable; a read-only export; a second run into a folder with results.
"""

from __future__ import annotations

import errno
import importlib
import json
from pathlib import Path

import pytest

from freqmap import _io
from freqmap.paths import DATA_DIR, MAPS_DIR, REFERENCE_DIR

cli_app = importlib.import_module("freqmap.cli.main")

PATU_MAP = MAPS_DIR / "patu655-appendix-a.json"
LOG = DATA_DIR / "examples" / "tj71f72_step_log.csv"
APPENDIX_A = REFERENCE_DIR / "thesis_appendix_a.csv"


def _cli(capsys, *args) -> tuple[int, str, str]:
    with pytest.raises(SystemExit) as e:
        cli_app.app([str(a) for a in args])
        raise SystemExit(0)
    out = capsys.readouterr()
    return e.value.code or 0, out.out, out.err


def _one_error_line(code: int, err: str, *parts: str) -> None:
    assert code == 2, err
    lines = [ln for ln in err.strip().splitlines() if " read as " not in ln]  # simulate/tune say how names read
    assert len(lines) == 1 and lines[0].startswith("error: ") and "Traceback" not in err, err
    for p in parts:
        assert p in lines[0], err


@pytest.fixture
def targets(tmp_path):
    (tmp_path / "a_file").write_text("x")
    (tmp_path / "a_folder").mkdir()
    return {"folder": (tmp_path / "a_folder", "is a folder"),
            "missing parent": (tmp_path / "missing" / "x.out", "does not exist"),
            "below a file": (tmp_path / "a_file" / "x.out", "is a file, not a folder")}


def _read_only(monkeypatch):
    """A folder that takes no files: os.access lies to root, so the write probe is what fails (EROFS)."""
    real = Path.write_bytes

    def ro(self, data):
        if self.name.startswith(".freqmap-write-test"):
            raise OSError(errno.EROFS, "Read-only file system")
        return real(self, data)

    monkeypatch.setattr(Path, "write_bytes", ro)


COMMANDS = {
    "fit": lambda t: ["fit", APPENDIX_A, "--crane", "tj71f72", "-o", t],
    "export c-header": lambda t: ["export", PATU_MAP, "-o", t],
    "export csv": lambda t: ["export", PATU_MAP, "--format", "csv", "-o", t],
    "export mat": lambda t: ["export", PATU_MAP, "--format", "mat", "-o", t],
    "filter": lambda t: ["filter", PATU_MAP, LOG, "-o", t],
    "filter --plot": lambda t: ["filter", PATU_MAP, LOG, "-o", Path(t).parent / "ok.csv", "--plot",
                                Path(t).with_suffix(".png")],
}


@pytest.mark.parametrize("command", list(COMMANDS))
@pytest.mark.parametrize("kind", ["folder", "missing parent", "below a file", "read-only"])
def test_output_targets_are_refused_in_one_line_before_the_work(command, kind, targets, tmp_path, monkeypatch,
                                                                capsys):
    if kind == "read-only":
        _read_only(monkeypatch)
        target, says = tmp_path / "x.out", "does not take files (read-only file system)"
    else:
        target, says = targets[kind]
        if command == "filter --plot" and kind == "folder":
            target = tmp_path / "a_folder.png"
            target.mkdir()
    before = sorted(p.name for p in tmp_path.rglob("*"))
    code, _out, err = _cli(capsys, *COMMANDS[command](target))
    _one_error_line(code, err, says)
    assert sorted(p.name for p in tmp_path.rglob("*")) == before  # nothing written, not even a log's output


@pytest.mark.parametrize("kind", ["below a file", "read-only"])
def test_identify_output_folder_is_checked_before_the_work(kind, targets, tmp_path, monkeypatch, capsys):
    if kind == "read-only":
        _read_only(monkeypatch)
        target = tmp_path / "rep"
    else:
        target = targets[kind][0]
    code, _out, err = _cli(capsys, "identify", PATU_MAP, LOG, "-o", target)
    _one_error_line(code, err, str(target))


@pytest.mark.parametrize("args", [["export", PATU_MAP], ["export", PATU_MAP, "--format", "csv"],
                                  ["fit", APPENDIX_A, "--crane", "patu655"]])
@pytest.mark.parametrize("code_", [errno.ENOSPC, errno.EROFS])
def test_a_full_disk_or_read_only_folder_is_one_line_and_keeps_the_previous_file(args, code_, tmp_path,
                                                                                  monkeypatch, capsys):
    target = tmp_path / "result.out"
    target.write_text("the previous result\n")

    def full(tmp, data):
        Path(tmp).write_bytes(data[:10])
        raise OSError(code_, "injected")

    monkeypatch.setattr(_io, "_write_file", full)
    code, _out, err = _cli(capsys, *args, "-o", target)
    _one_error_line(code, err, f"cannot write {target}", "unchanged")
    assert target.read_text() == "the previous result\n"
    assert [p.name for p in tmp_path.iterdir()] == ["result.out"]


SPEC = """\
spec_version = "1.0"
crane = "tj71f72-calibrated"
[grid]
lift_stroke_m = [0.185, 0.33, 0.49, 0.61]
jib_stroke_m = [0.134, 0.323, 0.59, 0.73]
extension_m = [0.0]
tip_mass_kg = [0, 400, 800]
[model]
evaluator = "analytic"
[sweep]
chunk_points = 8
[output]
out_dir = "out/small"
"""


def test_a_full_disk_during_a_sweep_is_one_line_and_resumable(tmp_path, monkeypatch, capsys):
    """The disk fills at the third chunk, then again in the consolidation: one line each time, the chunks
    written so far kept, and --resume finishes the sweep once there is space."""
    import pyarrow.parquet as pq

    import freqmap.sweep.store as store

    spec = tmp_path / "small.toml"
    spec.write_text(SPEC)
    out = tmp_path / "o"
    sweep = ["sweep", spec, "-o", out, "--workers", "1", "--no-progress"]
    real_write, real_writer, calls = pq.write_table, store.pq.ParquetWriter, []

    def write_table(table, where, *a, **kw):
        if "chunk-" in str(where):
            calls.append(where)
            if len(calls) == 3:
                raise OSError(errno.ENOSPC, "No space left on device")
        return real_write(table, where, *a, **kw)

    def no_space(*a, **kw):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(pq, "write_table", write_table)
    code, _o, err = _cli(capsys, *sweep)
    _one_error_line(code, err, "no space left on the device", "chunk-", "--resume")
    assert len(list((out / "eigendata.parts").glob("chunk-*.parquet"))) == 2
    code, _o, err = _cli(capsys, *sweep)
    _one_error_line(code, err, "unfinished sweep", "--resume", "--overwrite")
    monkeypatch.setattr(store.pq, "ParquetWriter", no_space)  # now the consolidation finds the disk full
    code, _o, err = _cli(capsys, *sweep, "--resume")
    _one_error_line(code, err, "no space left on the device", "--resume")
    assert not (out / "eigendata.parquet").exists() and not list(out.glob(".eigendata.parquet.tmp*"))
    monkeypatch.setattr(store.pq, "ParquetWriter", real_writer)
    code, o, err = _cli(capsys, *sweep, "--resume", "--json")
    assert code == 0, err
    s = json.loads(o)
    assert s["resumed_chunks"] == 6 and s["n_points"] == 48 and s["ok"] + s["failed"] + s["skipped"] == 48


def test_a_second_sweep_into_a_folder_with_results_needs_resume_or_overwrite(tmp_path, capsys):
    spec = tmp_path / "small.toml"
    spec.write_text(SPEC)
    out = tmp_path / "o"
    code, _o, err = _cli(capsys, "sweep", spec, "-o", out, "--workers", "1", "--no-progress")
    assert code == 0, err
    first = (out / "eigendata.parquet").read_bytes()
    code, _o, err = _cli(capsys, "sweep", spec, "-o", out, "--workers", "1", "--no-progress")
    _one_error_line(code, err, "holds the results of an earlier run (eigendata.parquet)", "--resume", "--overwrite")
    assert (out / "eigendata.parquet").read_bytes() == first
    code, _o, err = _cli(capsys, "sweep", spec, "-o", out, "--workers", "1", "--no-progress", "--overwrite")
    assert code == 0, err
    code, _o, err = _cli(capsys, "sweep", spec, "-o", out, "--workers", "1", "--no-progress", "--restart")
    assert code == 0 and "warning: --restart is deprecated" in err


@pytest.mark.parametrize("command, results", [
    (lambda o: ["identify", PATU_MAP, LOG, "-o", o], "identify.json"),
    (lambda o: ["simulate", "step_stop", "-o", o], "summary.json"),
    (lambda o: ["tune", PATU_MAP, "--eigendata", APPENDIX_A, "-o", o], "tune.json"),
    (lambda o: ["calibrate", "--crane", "tj71f72", "-p", "hydraulics.beta_eff_pa", "-o", o], "report.md"),
])
def test_a_second_run_into_a_results_folder_is_refused_before_the_work(command, results, tmp_path, capsys):
    (tmp_path / results).write_text("an earlier run's result\n")
    code, _o, err = _cli(capsys, *command(tmp_path))
    _one_error_line(code, err, "holds the results of an earlier run", "--overwrite")
    assert (tmp_path / results).read_text() == "an earlier run's result\n"
