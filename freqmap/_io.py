"""The one writer of every command's outputs: target checks, atomic writes, file hashes and JSON-safe values.

Every file freqmap writes goes through :func:`atomic_write_bytes` (or a wrapper of it: text, JSON, Parquet,
figures): the bytes go to a temporary file in the target's folder and are moved over the target with
``os.replace``, so a reader, or a run resumed after SIGKILL, sees either the old file or the complete new one,
never a torn one. A write that fails (a full disk, a read-only file system) removes its temporary file and
raises :class:`WriteError`: one line that names the target and says the previous file is unchanged.

Before any long work a command checks its targets: :func:`check_output_file` (a file the user named: not a
folder, its folder exists, is a folder and takes a file) and :func:`check_results_folder` (a folder that
holds the results of an earlier run is not written into again unless ``--overwrite`` or ``--resume``).
"""

from __future__ import annotations

import contextlib
import errno
import hashlib
import io
import json
import math
import os
import threading
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from freqmap.errors import FreqmapError, ValidationError

__all__ = [
    "DISK_ERRORS",
    "WriteError",
    "atomic_write_bytes",
    "atomic_write_figure",
    "atomic_write_text",
    "atomic_write_json",
    "atomic_write_table",
    "check_output_file",
    "check_results_folder",
    "temporary_path",
    "sha256_file",
    "to_jsonable",
    "write_failure",
]


class WriteError(FreqmapError, OSError):
    """A file could not be written (full disk, read-only file system, no permission); the message is one line
    naming the target, and the previous file at that path is unchanged."""


#: errno values that mean "the disk said no" rather than a bug: said in one line, with what to do
DISK_ERRORS = {errno.ENOSPC: "no space left on the device", errno.EDQUOT: "disk quota exceeded",
                errno.EROFS: "read-only file system", errno.EACCES: "permission denied",
                errno.EPERM: "operation not permitted", errno.EFBIG: "file too large", errno.EIO: "input/output error"}


def write_failure(exc: OSError, target: str | Path | None = None) -> str:
    """One line for a failed write: what the disk said, the target, and that the previous file is intact."""
    what = DISK_ERRORS.get(exc.errno or 0) or exc.strerror or str(exc)
    name = target if target is not None else (exc.filename or "a file")
    tail = "; the finished work is on disk: free some space and run again (with --resume where the command has it)" \
        if exc.errno in (errno.ENOSPC, errno.EDQUOT, errno.EFBIG) else ""
    return f"cannot write {name}: {what}; the previous file there (if any) is unchanged{tail}"


def _probe(folder: Path, option: str, path: Path) -> None:
    """Create and remove a file in ``folder``: os.access says yes to root on a read-only mount's mode bits."""
    probe = folder / f".freqmap-write-test-{os.getpid()}-{threading.get_ident()}"
    try:
        probe.write_bytes(b"")
    except OSError as exc:
        raise ValidationError(f"{option} {path}: folder {folder} does not take files "
                              f"({DISK_ERRORS.get(exc.errno or 0) or exc.strerror})") from None
    with contextlib.suppress(OSError):
        probe.unlink()


def check_output_file(path: str | Path, option: str = "-o/--out") -> Path:
    """Check a file target before the work starts: not a folder, not below a file, its folder there and writable.

    Raises
    ------
    ValidationError
        One line naming the option, the path and what is wrong.
    """
    path = Path(path)
    if path.is_dir():
        raise ValidationError(f"{option} {path}: is a folder; give a file name")
    for p in path.parents:
        if p.exists() and not p.is_dir():
            raise ValidationError(f"{option} {path}: {p} is a file, not a folder")
        if p.exists():
            break
    folder = path.parent
    if not folder.is_dir():
        raise ValidationError(f"{option} {path}: folder {folder} does not exist")
    _probe(folder, option, path)
    return path


def check_results_folder(folder: str | Path, results: list[str] | tuple[str, ...], *, overwrite: bool = False,
                         resume: bool = False, resumable: bool = False, option: str = "-o/--out") -> list[str]:
    """Refuse to write into a folder that holds an earlier run's ``results`` unless asked to.

    Returns the names found (empty: a fresh folder). ``resumable`` commands name ``--resume`` in the message.

    Raises
    ------
    ValidationError
        ``folder`` holds any of ``results`` and neither ``overwrite`` nor ``resume`` is set.
    """
    folder = Path(folder)
    found = [n for n in results if (folder / n).exists()]
    if found and not (overwrite or resume):
        how = "--resume continues it, --overwrite starts again" if resumable else "--overwrite replaces them"
        raise ValidationError(f"{option} {folder}: holds the results of an earlier run ({', '.join(found)}); {how}, "
                              f"or choose another {option}")
    return found


def temporary_path(path: str | Path) -> Path:
    """A hidden temporary path beside ``path``, unique per process and thread."""
    path = Path(path)
    return path.with_name(f".{path.name}.tmp-{os.getpid()}-{threading.get_ident()}")


def _discard(tmp: Path) -> None:
    """Remove a temporary file; a clean-up that fails (read-only folder) must not hide the first error."""
    with contextlib.suppress(OSError):
        tmp.unlink(missing_ok=True)


def _replace(tmp: Path, path: Path) -> None:
    try:
        os.replace(tmp, path)
    except OSError as exc:
        _discard(tmp)
        raise WriteError(write_failure(exc, path)) from None
    except BaseException:
        _discard(tmp)
        raise


def _write_file(tmp: Path, data: bytes) -> None:
    """Write ``data`` to ``tmp`` and flush it to the device (a full disk shows here, not at the rename)."""
    with open(tmp, "wb") as fh:
        fh.write(data)
        fh.flush()
        os.fsync(fh.fileno())


def atomic_write_bytes(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically (temporary file in the same folder, then ``os.replace``)."""
    path = Path(path)
    tmp = temporary_path(path)
    try:
        _write_file(tmp, data)
    except OSError as exc:
        _discard(tmp)
        raise WriteError(write_failure(exc, path)) from None
    except BaseException:
        _discard(tmp)
        raise
    _replace(tmp, path)
    return path


def atomic_write_figure(fig: Any, path: str | Path, **savefig_kw: Any) -> Path:
    """Render a matplotlib figure in ``path``'s format (png, pdf, svg) and write it atomically."""
    path = Path(path)
    buf = io.BytesIO()
    fig.savefig(buf, format=path.suffix.lstrip(".").lower() or "png", **savefig_kw)
    return atomic_write_bytes(path, buf.getvalue())


def atomic_write_text(path: str | Path, text: str) -> Path:
    """Write UTF-8 ``text`` to ``path`` atomically."""
    return atomic_write_bytes(path, text.encode("utf-8"))


def atomic_write_json(path: str | Path, doc: Any, indent: int = 2) -> Path:
    """Write ``doc`` as JSON (NaN and infinities refused) to ``path`` atomically."""
    return atomic_write_text(path, json.dumps(doc, indent=indent, allow_nan=False) + "\n")


def atomic_write_table(table, path: str | Path, metadata: Mapping[str, str] | None = None) -> Path:
    """Write a pyarrow ``table`` as Parquet to ``path`` atomically, ``metadata`` added to its schema."""
    import pyarrow.parquet as pq  # offline side only: the runtime-only install has no pyarrow

    path = Path(path)
    tmp = temporary_path(path)
    if metadata:
        table = table.replace_schema_metadata({**(table.schema.metadata or {}), **metadata})
    try:
        pq.write_table(table, tmp)
    except OSError as exc:  # pyarrow's IO errors are OSErrors
        _discard(tmp)
        raise WriteError(write_failure(exc, path)) from None
    except BaseException:
        _discard(tmp)
        raise
    _replace(tmp, path)
    return path


def sha256_file(path: str | Path) -> str:
    """Hex sha256 of a file's bytes."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def to_jsonable(obj: Any) -> Any:
    """Convert numpy scalars/arrays, tuples and non-finite floats (to ``None``) into JSON-safe values."""
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    if isinstance(obj, np.generic):
        return to_jsonable(obj.item())
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj
