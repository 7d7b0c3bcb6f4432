"""`freqmap info FILE`: where a file freqmap wrote came from (its provenance record, :mod:`freqmap.provenance`)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated, Any

from freqmap.cli._common import JsonFlag, emit, print_record, print_table
from freqmap.cli._typer import typer
from freqmap.errors import ValidationError
from freqmap.provenance import MARKDOWN_TAG, PARQUET_KEY, from_markdown, sha256_file

__all__ = ["INFO_MAX_BYTES", "read_provenance", "register"]

#: Largest JSON or Markdown file ``info`` reads [bytes] (a coefficient file is ~20 kB; a report ~50 kB).
INFO_MAX_BYTES = 16 * 1024 * 1024


def _text(path: Path) -> str:
    size = path.stat().st_size
    if size > INFO_MAX_BYTES:
        raise ValidationError(f"{path}: {size} bytes, more than the {INFO_MAX_BYTES} bytes freqmap info reads")
    try:
        return path.read_text(encoding="utf-8")
    except (OSError, ValueError) as exc:
        raise ValidationError(f"{path}: cannot read: {exc}") from None


def read_provenance(path: Path) -> dict[str, Any] | None:
    """The provenance record of a file freqmap wrote (JSON, Parquet, Markdown), or None when it has none."""
    if not path.is_file():
        raise ValidationError(f"{path}: no such file")
    suffix = path.suffix.lower()
    if suffix == ".parquet":
        import pyarrow.parquet as pq  # offline-only: `freqmap info` of a JSON or Markdown file needs no pyarrow

        try:
            meta = pq.read_schema(path).metadata or {}
        except Exception as exc:  # noqa: BLE001 - not Parquet
            raise ValidationError(f"{path}: not a readable Parquet file ({exc})") from None
        raw = meta.get(PARQUET_KEY.encode())
        if raw is None and b"freqmap_manifest" in meta:
            raw = json.dumps(json.loads(meta[b"freqmap_manifest"]).get("provenance"))
        doc = json.loads(raw) if raw else None
        return doc if isinstance(doc, dict) else None
    text = _text(path)
    if suffix == ".md" or MARKDOWN_TAG in text[-100_000:]:
        return from_markdown(text)
    try:
        doc = json.loads(text)
    except ValueError:
        return None
    prov = doc.get("provenance") if isinstance(doc, dict) else None
    if prov is None and (path.parent / "provenance.json").is_file() and path.name != "provenance.json":
        return read_provenance(path.parent / "provenance.json")  # simulate's summary.json
    return prov if isinstance(prov, dict) else None


def _status(entry: Any) -> str:
    if not isinstance(entry, dict) or not entry.get("sha256"):
        return "not recorded"
    p = Path(str(entry.get("path", "")))
    if not p.is_file():
        return "missing now"
    return "unchanged" if sha256_file(p) == entry["sha256"] else "CHANGED since"


def info_cmd(
    file: Annotated[Path, typer.Argument(help="A file freqmap wrote: coefficient file, eigendata.parquet, report.md, "
                                              "a sweep manifest, simulate/tune/identify outputs.")],
    as_json: JsonFlag = False,
) -> None:
    """Print where a file came from: input files and their sha256 (and whether they changed since), code version,
    command line, time."""
    prov = read_provenance(file)
    if prov is None:
        raise ValidationError(f"{file}: no freqmap provenance record in it (written by an older freqmap, or not by "
                              "freqmap)")
    inputs = prov.get("inputs") if isinstance(prov.get("inputs"), dict) else {}
    doc = {"file": str(file), "provenance": prov,
           "inputs_now": {role: _status(e) for role, e in inputs.items()}}

    def human() -> None:
        print_record(f"{file}: provenance", [(k, v, "") for k, v in prov.items() if k != "inputs"
                                            and not isinstance(v, (dict, list))])
        if inputs:
            print_table("input files", ["role", "path", "sha256", "bytes", "now"],
                        [[r, e.get("path"), e.get("sha256"), e.get("bytes"), doc["inputs_now"][r]]
                         for r, e in inputs.items() if isinstance(e, dict)], vertical=False)

    emit(doc, as_json, human)


def register(app: typer.Typer) -> None:
    """Add `freqmap info` to ``app``."""
    app.command("info")(info_cmd)
