"""Where a file came from: the provenance record every file freqmap writes carries (standard library only).

A record (:func:`record`) holds the sha256 and size of each input file by its role (``variant``, ``spec``,
``eigendata``, ``coeffs``, ``log``, ...), the code version (``freqmap_version`` and ``code_sha256``, a hash
of the package's own source files, so two checkouts of one version number are told apart), the command line
and the time (UTC)::

    {"freqmap_version": "0.1.0", "code_sha256": "3f2a...", "command_line": "freqmap run pipelines/tj71f72.toml",
     "created_utc": "2026-12-25T13:40:00Z",
     "inputs": {"variant": {"path": "data/cranes/tj71f72.toml", "sha256": "9c1e...", "bytes": 6123}}}

Where it goes: a JSON file's top-level ``provenance`` object (coefficient file, simulate's summary.json,
tune.json, identify.json), the ``freqmap_provenance`` key of a Parquet file's schema metadata (eigendata,
simulate's timeseries), an HTML comment at the end of a Markdown report (:func:`markdown_block`), the
``provenance`` of a sweep's resume manifest. ``freqmap info FILE`` prints it; :func:`changed_inputs` says
which inputs differ from the files on disk now (``eval``, ``filter``, ``export`` warn about the variant).
"""

from __future__ import annotations

import datetime as _dt
import hashlib
import json
import re
import shlex
import sys
from collections.abc import Mapping
from functools import cache
from pathlib import Path
from typing import Any

import freqmap

__all__ = ["MARKDOWN_TAG", "PARQUET_KEY", "changed_inputs", "code_sha256", "file_entry", "from_markdown",
           "markdown_block", "record", "sha256_file", "variant_warning"]

#: Key of the record in a Parquet file's schema metadata.
PARQUET_KEY = "freqmap_provenance"
#: Opening of the HTML comment that carries the record in a Markdown report.
MARKDOWN_TAG = "<!-- freqmap-provenance"
_MD = re.compile(re.escape(MARKDOWN_TAG) + r"\s*(\{.*?\})\s*-->", re.S)
_PKG = Path(freqmap.__file__).resolve().parent


def sha256_file(path: str | Path) -> str:
    """Hex sha256 of a file's bytes (read in 1 MiB blocks: memory flat for large files)."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


@cache
def code_sha256(*subpackages: str) -> str:
    """sha256 over the source files (``*.py``, paths and bytes) of freqmap, or of the given subpackages only.

    ``code_sha256("model", "sweep", "variants")`` is the code that determines a sweep's chunk contents.
    """
    roots = [_PKG / s for s in subpackages] if subpackages else [_PKG]
    h = hashlib.sha256()
    for root in roots:
        files = sorted(root.rglob("*.py")) if root.is_dir() else [root.with_suffix(".py")]
        for f in files:
            if "__pycache__" in f.parts or not f.is_file():
                continue
            h.update(str(f.relative_to(_PKG)).encode())
            h.update(b"\0")
            h.update(f.read_bytes())
    return h.hexdigest()


def file_entry(path: str | Path) -> dict[str, Any]:
    """``{"path", "sha256", "bytes"}`` of an input file, the path absolute (``sha256`` None when unreadable)."""
    p = Path(path).absolute()
    try:
        return {"path": str(p), "sha256": sha256_file(p), "bytes": p.stat().st_size}
    except OSError:
        return {"path": str(p), "sha256": None, "bytes": None}


def record(inputs: Mapping[str, str | Path | None] | None = None, **extra: Any) -> dict[str, Any]:
    """The provenance record of a file about to be written (module docstring).

    Parameters
    ----------
    inputs : Mapping[str, path or None]
        Input files by role; None values are left out.
    **extra
        Further JSON-safe fields (they may not replace the standard ones).
    """
    rec = {"freqmap_version": freqmap.__version__, "code_sha256": code_sha256(),
           "command_line": shlex.join([Path(sys.argv[0]).name, *sys.argv[1:]]) if sys.argv and sys.argv[0] else "",
           "created_utc": _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%dT%H:%M:%SZ"),
           "inputs": {k: file_entry(v) for k, v in (inputs or {}).items() if v is not None}}
    clash = set(extra) & set(rec)
    if clash:
        raise ValueError(f"provenance: extra fields {sorted(clash)} would replace standard ones")
    return rec | extra


def markdown_block(rec: Mapping[str, Any]) -> str:
    """The record as the HTML comment that ends a Markdown report (invisible when rendered)."""
    return f"\n{MARKDOWN_TAG}\n{json.dumps(rec, indent=1, sort_keys=True)}\n-->\n"


def from_markdown(text: str) -> dict[str, Any] | None:
    """The record embedded in a Markdown report by :func:`markdown_block`, or None."""
    m = _MD.search(text)
    if m is None:
        return None
    try:
        doc = json.loads(m.group(1))
    except ValueError:
        return None
    return doc if isinstance(doc, dict) else None


def changed_inputs(rec: Mapping[str, Any], roles: tuple[str, ...] | None = None) -> list[str]:
    """One phrase per input of ``rec`` whose file now differs from the recorded sha256 (or is gone)."""
    out = []
    inputs = rec.get("inputs") if isinstance(rec, Mapping) else None
    if not isinstance(inputs, Mapping):
        return out
    for role, e in inputs.items():
        if roles is not None and role not in roles or not isinstance(e, Mapping) or not e.get("sha256"):
            continue
        path = Path(str(e.get("path", "")))
        if not path.is_file():
            out.append(f"the {role} file {path} recorded in it is missing")
            continue
        now = sha256_file(path)
        if now != e["sha256"]:
            out.append(f"the {role} file {path} has changed since (sha256 {str(e['sha256'])[:12]} then, "
                       f"{now[:12]} now)")
    return out


def variant_warning(doc: Mapping[str, Any], what: str) -> str | None:
    """A one-line warning when the variant file named in ``doc["provenance"]`` changed since, else None."""
    prov = doc.get("provenance") if isinstance(doc, Mapping) else None
    if not isinstance(prov, Mapping):
        return None
    changes = changed_inputs(prov, ("variant",))
    if not changes:
        return None
    return f"warning: {what}: {changes[0]}; the map may not describe the crane data behind it (rerun freqmap run)"
