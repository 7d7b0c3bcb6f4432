"""File helpers of the offline side: atomic writes, file hashes and JSON-safe values.

Every file freqmap writes goes through :func:`atomic_write_bytes` (or a wrapper of it): the bytes go to a
temporary file in the target's folder and are moved over the target with ``os.replace``, so a reader, or a
run resumed after SIGKILL, sees either the old file or the complete new one, never a torn one.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import threading
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow.parquet as pq

__all__ = [
    "atomic_write_bytes",
    "atomic_write_text",
    "atomic_write_json",
    "atomic_write_table",
    "temporary_path",
    "sha256_file",
    "to_jsonable",
]


def temporary_path(path: str | Path) -> Path:
    """A hidden temporary path beside ``path``, unique per process and thread."""
    path = Path(path)
    return path.with_name(f".{path.name}.tmp-{os.getpid()}-{threading.get_ident()}")


def _replace(tmp: Path, path: Path) -> None:
    try:
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def atomic_write_bytes(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically (temporary file in the same folder, then ``os.replace``)."""
    path = Path(path)
    tmp = temporary_path(path)
    try:
        tmp.write_bytes(data)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    _replace(tmp, path)
    return path


def atomic_write_text(path: str | Path, text: str) -> Path:
    """Write UTF-8 ``text`` to ``path`` atomically."""
    return atomic_write_bytes(path, text.encode("utf-8"))


def atomic_write_json(path: str | Path, doc: Any, indent: int = 2) -> Path:
    """Write ``doc`` as JSON (NaN and infinities refused) to ``path`` atomically."""
    return atomic_write_text(path, json.dumps(doc, indent=indent, allow_nan=False) + "\n")


def atomic_write_table(table, path: str | Path, metadata: Mapping[str, str] | None = None) -> Path:
    """Write a pyarrow ``table`` as Parquet to ``path`` atomically, ``metadata`` added to its schema."""
    path = Path(path)
    tmp = temporary_path(path)
    if metadata:
        table = table.replace_schema_metadata({**(table.schema.metadata or {}), **metadata})
    try:
        pq.write_table(table, tmp)
    except BaseException:
        tmp.unlink(missing_ok=True)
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
