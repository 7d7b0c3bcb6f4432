"""The output folder of a run: checked before the work starts, locked against a second run, cleaned of the
temporary files of runs that were killed.

* :func:`prepare_out_dir` makes the folder (or says in one line why it cannot: a file in the way, no
  permission, a read-only file system) and checks that it is writable, before anything is computed.
* :func:`out_dir_lock` holds ``<out>/.freqmap.lock`` with ``fcntl.flock`` while a run writes there. A second
  run into the same folder is refused with a clear message; the kernel drops the lock of a process that
  died (SIGKILL included), so a stale lock file never blocks. The lock is re-entrant within one process
  (``run_pipeline`` holds it around ``run_sweep``); forked sweep workers close their inherited copy
  (:func:`close_inherited_locks`).
* :func:`remove_stale_temporaries` deletes ``.<name>.tmp-<pid>-<thread>`` files (:func:`freqmap._io.temporary_path`)
  whose process no longer runs, e.g. a consolidation killed half-way.
* :func:`safe_path_name` turns a crane name into a path component that cannot leave its folder.
"""

from __future__ import annotations

import contextlib
import os
import re
from collections.abc import Iterator
from pathlib import Path

from freqmap.errors import FreqmapError

try:  # POSIX; elsewhere the lock is a no-op
    import fcntl
except ImportError:  # pragma: no cover - Windows
    fcntl = None

__all__ = [
    "LOCK_NAME",
    "close_inherited_locks",
    "out_dir_lock",
    "prepare_out_dir",
    "remove_stale_temporaries",
    "safe_path_name",
]

LOCK_NAME = ".freqmap.lock"
_SAFE = re.compile(r"[^A-Za-z0-9._-]")
_TMP = re.compile(r"^\..+\.tmp-(\d+)(?:-\d+)?$")
_HELD: dict[Path, list[int]] = {}  # resolved lock path -> [fd, depth], locks this process holds


def safe_path_name(name: str) -> str:
    """``name`` restricted to ``A-Z a-z 0-9 . _ -`` (others become ``_``), without leading dots.

    ``"../../x"`` becomes ``"_.._x"``: a single path component that stays inside its parent folder.
    """
    s = _SAFE.sub("_", str(name)).lstrip(".")
    return s or "crane"


def prepare_out_dir(out: str | Path) -> Path:
    """Create ``out`` (and its parents) and check that files can be written in it.

    Raises
    ------
    FreqmapError
        In one line: a file where a folder should be, a folder that cannot be created, or one that is not
        writable.
    """
    out = Path(out)
    for p in (out, *out.parents):
        if p.exists() and not p.is_dir():
            raise FreqmapError(f"output folder {out}: {p} is a file, not a folder")
        if p.exists():
            break
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise FreqmapError(f"output folder {out} cannot be created: {exc.strerror or exc}") from None
    if not os.access(out, os.W_OK | os.X_OK):
        raise FreqmapError(f"output folder {out} is not writable")
    probe = out / f".freqmap-write-test-{os.getpid()}"
    try:
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as exc:
        raise FreqmapError(f"output folder {out} is not writable: {exc.strerror or exc}") from None
    return out


@contextlib.contextmanager
def out_dir_lock(out: str | Path) -> Iterator[Path]:
    """Hold ``<out>/.freqmap.lock`` (exclusive, non-blocking ``flock``) for the duration of the block.

    Raises
    ------
    FreqmapError
        If another process holds the lock (another run writes into this folder).
    """
    path = (Path(out) / LOCK_NAME).resolve()
    held = _HELD.get(path)
    if held is not None:  # re-entrant within this process
        held[1] += 1
        try:
            yield path
        finally:
            held[1] -= 1
        return
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        if fcntl is not None:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                raise FreqmapError(f"another freqmap run is writing into {Path(out)} (it holds {path}); wait for it "
                                   "to finish or choose another --out") from None
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
        _HELD[path] = [fd, 1]
        yield path
    finally:
        _HELD.pop(path, None)
        os.close(fd)  # releases the flock


def close_inherited_locks() -> None:
    """In a forked child: close the lock files inherited from the parent (the parent keeps its lock)."""
    for fd, _ in _HELD.values():
        with contextlib.suppress(OSError):
            os.close(fd)
    _HELD.clear()


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's process
        return True
    return True


def remove_stale_temporaries(folder: str | Path) -> list[Path]:
    """Delete the temporary files of atomic writes in ``folder`` whose writing process is gone.

    Returns
    -------
    list of Path
        The files removed.
    """
    removed = []
    folder = Path(folder)
    if not folder.is_dir():
        return removed
    for p in folder.iterdir():
        m = _TMP.match(p.name)
        if m and p.is_file() and int(m.group(1)) != os.getpid() and not _pid_alive(int(m.group(1))):
            with contextlib.suppress(OSError):
                p.unlink()
                removed.append(p)
    return removed
