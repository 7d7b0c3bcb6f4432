"""The one writer (freqmap._io): target checks before the work, atomic writes that fail in one line and leave
the previous file intact (a full disk, a read-only folder), results folders that are not written into twice."""

from __future__ import annotations

import errno
from pathlib import Path

import pytest

from freqmap import _io
from freqmap.errors import FreqmapError, ValidationError


def _fail_with(monkeypatch, code: int) -> None:
    def boom(tmp, data):
        Path(tmp).write_bytes(data[: len(data) // 2])  # half-written, as a disk that filled up
        raise OSError(code, "injected")

    monkeypatch.setattr(_io, "_write_file", boom)


@pytest.mark.parametrize("code, says", [(errno.ENOSPC, "no space left on the device"),
                                        (errno.EROFS, "read-only file system"),
                                        (errno.EACCES, "permission denied")])
def test_a_failed_write_is_one_line_and_leaves_the_previous_file(tmp_path, monkeypatch, code, says):
    target = tmp_path / "coeffs.json"
    target.write_text("previous\n")
    _fail_with(monkeypatch, code)
    with pytest.raises(_io.WriteError) as e:
        _io.atomic_write_text(target, "new text that would replace it\n")
    msg = str(e.value)
    assert "\n" not in msg and str(target) in msg and says in msg and "unchanged" in msg
    assert ("--resume" in msg) == (code == errno.ENOSPC)
    assert isinstance(e.value, FreqmapError)  # the CLI prints it as one error line
    assert target.read_text() == "previous\n"
    assert [p.name for p in tmp_path.iterdir()] == ["coeffs.json"]  # no temporary left behind


def test_a_failed_rename_cleans_up_without_hiding_the_error(tmp_path, monkeypatch):
    target = tmp_path / "a.h"

    def refuse(src, dst):
        raise OSError(errno.EROFS, "injected")

    monkeypatch.setattr(_io.os, "replace", refuse)
    with pytest.raises(_io.WriteError, match="read-only file system"):
        _io.atomic_write_bytes(target, b"x")
    assert not target.exists() and list(tmp_path.iterdir()) == []


def test_output_file_targets_are_checked(tmp_path):
    (tmp_path / "a_file").write_text("x")
    (tmp_path / "a_folder").mkdir()
    cases = [(tmp_path / "a_folder", "is a folder"), (tmp_path / "missing" / "x.json", "does not exist"),
             (tmp_path / "a_file" / "x.json", "is a file, not a folder")]
    for path, says in cases:
        with pytest.raises(ValidationError, match=says) as e:
            _io.check_output_file(path, "-o/--out")
        assert str(e.value).startswith(f"-o/--out {path}: ")
    assert _io.check_output_file(tmp_path / "ok.json") == tmp_path / "ok.json"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a_file", "a_folder"]  # the probe is gone


def test_a_read_only_folder_is_refused_before_the_work(tmp_path, monkeypatch):
    real = Path.write_bytes

    def ro(self, data):
        if self.name.startswith(".freqmap-write-test"):
            raise OSError(errno.EROFS, "injected")
        return real(self, data)

    monkeypatch.setattr(Path, "write_bytes", ro)
    with pytest.raises(ValidationError, match=r"does not take files \(read-only file system\)"):
        _io.check_output_file(tmp_path / "x.csv", "--plot")


def test_a_results_folder_is_not_written_into_twice(tmp_path):
    assert _io.check_results_folder(tmp_path / "new", ("summary.json",)) == []
    (tmp_path / "summary.json").write_text("{}")
    with pytest.raises(ValidationError, match=r"holds the results of an earlier run \(summary.json\); "
                                              r"--resume continues it, --overwrite starts again"):
        _io.check_results_folder(tmp_path, ("summary.json", ".runs"), resumable=True)
    with pytest.raises(ValidationError, match="--overwrite replaces them"):
        _io.check_results_folder(tmp_path, ("summary.json",))
    assert _io.check_results_folder(tmp_path, ("summary.json",), overwrite=True) == ["summary.json"]
    assert _io.check_results_folder(tmp_path, ("summary.json",), resume=True) == ["summary.json"]


def test_figures_go_through_the_atomic_writer(tmp_path, monkeypatch):
    from freqmap.report.plotting import pyplot

    plt = pyplot()
    fig, ax = plt.subplots()
    ax.plot([0, 1], [0, 1])
    for suffix, magic in ((".png", b"\x89PNG"), (".pdf", b"%PDF"), (".svg", b"<?xml")):
        p = _io.atomic_write_figure(fig, tmp_path / f"f{suffix}", dpi=50)
        assert p.read_bytes().startswith(magic)
    (tmp_path / "keep.png").write_bytes(b"old")
    _fail_with(monkeypatch, errno.ENOSPC)
    with pytest.raises(_io.WriteError):
        _io.atomic_write_figure(fig, tmp_path / "keep.png")
    plt.close(fig)
    assert (tmp_path / "keep.png").read_bytes() == b"old"
