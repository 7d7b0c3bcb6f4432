"""The chunk store of a sweep: chunk files, their schema, the manifest and grid hash, resume, consolidation.

Files (``<out>/``): ``eigendata.parts/manifest.json`` (grid hash), ``eigendata.parts/chunk-00000.parquet`` ...
(each written to a temporary file and ``os.replace``-d, so a killed run leaves only complete chunks), and at
the end ``eigendata.parquet`` (consolidated chunk by chunk, also atomically, with the mode-tracking columns
``mac_prev`` and ``mode_flag`` of :mod:`freqmap.sweep.tracking`); the parts directory is then removed.
A 3D sweep (spec ``model.dimension = "3d"``) writes both mode families: the vertical one in the planar
columns (``f1_hz`` ...), the lateral one in ``f_lateral_1_hz`` ..., each tracked on its own
(``lateral_mac_prev``, ``lateral_mode_flag``).

The grid hash covers everything that determines the chunk contents: the crane file's bytes, the grid, the
evaluator string as written in the spec, ``n_modes``, ``fidelity`` and the chunking. A resume is refused
when it differs, so chunks of two different sweeps are never mixed.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import re
import shutil
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq

import freqmap
from freqmap._io import atomic_write_json, atomic_write_table, sha256_file, temporary_path
from freqmap.errors import FreqmapError
from freqmap.provenance import code_sha256
from freqmap.provenance import record as provenance_record
from freqmap.sweep.grid import AXES
from freqmap.sweep.spec import PipelineSpec
from freqmap.sweep.tracking import ModeTracker, TrackedPoint
from freqmap.variants import crane_path

__all__ = [
    "ENGINE_VERSION",
    "MAX_LISTED_POINTS",
    "STATUSES",
    "ResumeState",
    "check_chunk",
    "chunk_columns",
    "chunk_path",
    "completed_eigendata_hash",
    "consolidate",
    "eigendata_schema",
    "FAMILY_PREFIX",
    "family_column",
    "lateral_columns",
    "tracking_columns",
    "grid_hash",
    "manifest",
    "open_store",
    "parts_dir",
    "read_status_counts",
    "write_chunk",
]

ENGINE_VERSION = 2  # 2: no f_lowest_hz column in 3D chunks; part of the grid hash: bump when the point order or the chunk contents change
STATUSES = ("ok", "failed", "skipped")
MAX_LISTED_POINTS = 50  # flagged and failed points listed in a consolidation's summary


# ---------------------------------------------------------------------------------------- chunk files
def chunk_columns(n_modes: int, families: Sequence[str] = ("vertical",)) -> list[str]:
    """Column names of a chunk, in file order.

    ``f{i}_hz``, ``damping_ratio_{i}``, ``mode_label`` and ``mode_shape`` are the vertical (luffing-plane) family's:
    in the planar model every mode is vertical. A 3D sweep (``families`` with ``"lateral"``) adds the lateral
    family's :func:`lateral_columns` and ``lowest_family`` (which family's lowest frequency, ``f1_hz`` or
    ``f_lateral_1_hz``, is the lower; older files also hold its value as ``f_lowest_hz``, still readable, not used).
    """
    cols = (["point_id", "chunk_id", "crane", *AXES, "status", "error"]
            + [f"f{i + 1}_hz" for i in range(n_modes)] + [f"damping_ratio_{i + 1}" for i in range(n_modes)]
            + ["mode_label", "mode_shape", "solver_path", "elapsed_s"])
    if "lateral" in families:
        cols += lateral_columns(n_modes) + ["lowest_family"]
    return cols


def lateral_columns(n_modes: int) -> list[str]:
    """The lateral family's columns: ``f_lateral_{i}_hz`` [Hz] (NaN past the modes found), its label, its MAC
    vector and the slew drive's strain-energy share [-] of the lowest lateral mode."""
    return ([f"f_lateral_{i + 1}_hz" for i in range(n_modes)]
            + ["lateral_mode_label", "lateral_mode_shape", "lateral_slew_share"])


def family_column(family: str) -> str:
    """The column of a family's lowest frequency [Hz]: ``f1_hz`` (vertical) or ``f_lateral_1_hz``."""
    if family not in FAMILY_PREFIX:
        raise FreqmapError(f"mode family {family!r}: allowed values are {sorted(FAMILY_PREFIX)}")
    return "f1_hz" if family == "vertical" else "f_lateral_1_hz"


#: Prefix of a family's label, shape and tracking columns (``mode_label`` / ``lateral_mode_label``).
FAMILY_PREFIX = {"vertical": "", "lateral": "lateral_"}
_TYPES = {"point_id": pa.int64(), "chunk_id": pa.int32(), "crane": pa.string(), "status": pa.string(),
          "error": pa.string(), "mode_label": pa.string(), "mode_shape": pa.list_(pa.float64()),
          "solver_path": pa.string(), "lateral_mode_label": pa.string(),
          "lateral_mode_shape": pa.list_(pa.float64()), "lowest_family": pa.string(), "mode_flag": pa.string(),
          "lateral_mode_flag": pa.string()}


def tracking_columns(families: Sequence[str] = ("vertical",)) -> list[str]:
    """The mode-tracking columns consolidation adds: ``mac_prev`` [-] and ``mode_flag`` per family."""
    return [f"{FAMILY_PREFIX[f]}{c}" for f in families for c in ("mac_prev", "mode_flag")]


def eigendata_schema(n_modes: int, consolidated: bool = False, families: Sequence[str] = ("vertical",)) -> pa.Schema:
    """pyarrow schema of a chunk file (``consolidated`` adds :func:`tracking_columns`).

    Frequencies in Hz, strokes and extension in m, tip mass in kg, damping ratios [-], ``elapsed_s`` in s.
    """
    names = chunk_columns(n_modes, families) + (tracking_columns(families) if consolidated else [])
    return pa.schema([pa.field(c, _TYPES.get(c, pa.float64())) for c in names])


def parts_dir(out_dir: str | Path) -> Path:
    """Directory of the chunk files of a sweep."""
    return Path(out_dir) / "eigendata.parts"


def chunk_path(out_dir: str | Path, chunk_id: int) -> Path:
    """Path of chunk ``chunk_id``."""
    return parts_dir(out_dir) / f"chunk-{chunk_id:05d}.parquet"


def write_chunk(out_dir: str | Path, chunk_id: int, cols: Mapping[str, list], n_modes: int,
                families: Sequence[str] = ("vertical",)) -> Path:
    """Write one chunk's rows (column lists, see :func:`chunk_columns`) atomically."""
    table = pa.Table.from_pydict(dict(cols), schema=eigendata_schema(n_modes, families=families))
    return atomic_write_table(table, chunk_path(out_dir, chunk_id))


# ------------------------------------------------------------------------------- manifest and resume
def grid_hash(spec: PipelineSpec) -> str:
    """sha256 over everything that determines the chunk contents (crane file bytes, grid, model, chunking)."""
    doc = {"engine": ENGINE_VERSION, "crane": spec.crane_name, "crane_sha256": sha256_file(crane_path(spec.crane_ref)),
           "grid": spec.grid.to_dict(), "evaluator": spec.evaluator, "n_modes": spec.n_modes,
           "fidelity": spec.evaluator_options, "chunk_points": spec.chunk_points}
    return hashlib.sha256(json.dumps(doc, sort_keys=True, default=repr).encode()).hexdigest()


def sweep_code_version() -> dict[str, str]:
    """The code version partial results depend on: freqmap's version and the sha256 of the model, sweep and
    variants sources (:func:`freqmap.provenance.code_sha256`); resume refuses chunks of another one."""
    return {"freqmap_version": freqmap.__version__, "sweep_code_sha256": code_sha256("model", "sweep", "variants")}


def manifest(spec: PipelineSpec, ghash: str, n_chunks: int) -> dict[str, Any]:
    """The manifest of a sweep's parts directory (also stored in the consolidated file's metadata), with the code
    version (:func:`sweep_code_version`) and the provenance record (spec and variant file sha256)."""
    return {**sweep_code_version(),
            "provenance": provenance_record({"spec": spec.path or None, "variant": crane_path(spec.crane_ref)}),
            "format": "freqmap-eigendata-parts-1", "grid_hash": ghash, "crane": spec.crane_name,
            "crane_ref": spec.crane_ref, "grid": spec.grid.to_dict(), "axes_order": list(AXES),
            "n_points": spec.grid.n_points, "chunk_points": spec.chunk_points, "n_chunks": n_chunks,
            "evaluator": spec.evaluator, "fidelity": spec.fidelity, "n_modes": spec.n_modes,
            "dimension": spec.dimension, "slew_angle_deg": spec.slew_angle_deg, "families": list(spec.families)}


def completed_eigendata_hash(path: Path) -> str | None:
    """Grid hash in the metadata of a consolidated ``eigendata.parquet`` (None if unreadable or absent)."""
    try:
        meta = pq.read_schema(path).metadata or {}
    except Exception:  # noqa: BLE001 - unreadable -> not complete
        return None
    v = meta.get(b"freqmap_grid_hash")
    return None if v is None else v.decode()


@dataclass(frozen=True)
class ResumeState:
    """What :func:`open_store` found: the chunk ids already written, or a sweep that is already complete.

    ``bad_chunks`` lists the chunk files found unusable at resume (``{"chunk", "file", "reason"}``; deleted, so
    they are computed again), ``stray_files`` the names in the parts folder that are no chunk of this sweep
    (left alone, not read).
    """

    done_chunks: frozenset[int] = field(default_factory=frozenset)
    complete: bool = False
    bad_chunks: tuple[dict, ...] = ()
    stray_files: tuple[str, ...] = ()


_CHUNK_NAME = re.compile(r"^chunk-(\d{5,})\.parquet$")


def check_chunk(path: Path, chunk_id: int, n_points: int, chunk_points: int, n_modes: int,
                families: Sequence[str] = ("vertical",)) -> str:
    """Why the chunk file ``path`` cannot be kept at resume, or ``""`` when it can.

    A kept chunk is readable Parquet with exactly the schema of :func:`eigendata_schema` and holds the point ids
    ``chunk_id * chunk_points ...`` of its chunk, in order, each once, with a known status.
    """
    try:
        pf = pq.ParquetFile(path)
        schema = pf.schema_arrow
    except Exception as exc:  # noqa: BLE001 - truncated, empty or not Parquet: recompute
        return f"not readable Parquet ({type(exc).__name__}: {str(exc)[:120]})"
    want = eigendata_schema(n_modes, families=families)
    if schema.remove_metadata() != want:
        missing = sorted(set(want.names) - set(schema.names))
        extra = sorted(set(schema.names) - set(want.names))
        return (f"wrong columns (missing {missing[:5]}, unexpected {extra[:5]})" if missing or extra
                else "wrong column types or order")
    start = chunk_id * chunk_points
    expected = list(range(start, min(start + chunk_points, n_points)))
    try:
        t = pf.read(columns=["point_id", "chunk_id", "status"])
    except Exception as exc:  # noqa: BLE001 - damaged data pages
        return f"unreadable data ({type(exc).__name__}: {str(exc)[:120]})"
    if t.column("point_id").to_pylist() != expected:
        return f"point ids are not {expected[0]}..{expected[-1]}" if expected else "chunk beyond the grid"
    if set(t.column("chunk_id").to_pylist()) != {chunk_id}:
        return f"chunk_id column is not {chunk_id}"
    if not set(t.column("status").to_pylist()) <= set(STATUSES):
        return f"unknown status values (allowed: {list(STATUSES)})"
    return ""


def _scan_parts(parts: Path, spec: PipelineSpec, n_chunks: int) -> ResumeState:
    """The chunks of an interrupted run worth keeping; bad ones deleted, stray files listed."""
    done, bad, stray = set(), [], []
    for p in sorted(parts.iterdir()):
        if p.name == "manifest.json":
            continue
        if p.name.startswith(".") and ".tmp-" in p.name:  # a chunk write killed half-way
            p.unlink(missing_ok=True)
            continue
        m = _CHUNK_NAME.match(p.name)
        k = int(m.group(1)) if m else -1
        if not (p.is_file() and 0 <= k < n_chunks and p.name == chunk_path(parts.parent, k).name):
            stray.append(p.name)
            continue
        why = check_chunk(p, k, spec.grid.n_points, spec.chunk_points, spec.n_modes, spec.families)
        if why:
            bad.append({"chunk": k, "file": p.name, "reason": why})
            p.unlink()
        else:
            done.add(k)
    return ResumeState(frozenset(done), bad_chunks=tuple(bad), stray_files=tuple(stray))


def open_store(out: Path, spec: PipelineSpec, ghash: str, n_chunks: int, *, resume: bool,
               restart: bool) -> ResumeState:
    """Prepare the parts directory of a sweep: keep the chunks of a matching interrupted run, or start over.

    Parameters
    ----------
    out : Path
        Output directory (exists).
    spec, ghash, n_chunks
        The sweep, its :func:`grid_hash` and its number of chunks (for a new manifest).
    resume, restart : bool
        Keep the chunks of an interrupted run with the same grid hash / discard them.

    Returns
    -------
    ResumeState

    Raises
    ------
    FreqmapError
        Unfinished chunks without ``resume``/``restart``, a missing or different manifest on ``resume``, or
        ``resume`` over a finished sweep of a different grid hash (refused unless ``restart``).
    """
    parts, final = parts_dir(out), out / "eigendata.parquet"
    man_path = parts / "manifest.json"
    if parts.exists() and not restart:
        if not resume:
            n_have = len(list(parts.glob("chunk-*.parquet")))
            raise FreqmapError(f"{parts} holds {n_have} chunk(s) of an unfinished sweep; pass --resume to continue "
                               "it or --overwrite to discard it")
        try:
            old = json.loads(man_path.read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:
            raise FreqmapError(f"cannot resume: {man_path} is missing or unreadable ({exc}); use --overwrite") from exc
        if old.get("grid_hash") != ghash:
            raise FreqmapError(f"cannot resume: {man_path} belongs to a different grid/model/chunking or crane file "
                               f"(input hash {str(old.get('grid_hash'))[:12]} != {ghash[:12]}); use --overwrite to "
                               "start over")
        now = sweep_code_version()
        then = {k: old.get(k) for k in now}
        if then != now:
            raise FreqmapError(f"cannot resume: the partial results in {parts} were written by another code version "
                               f"(freqmap {then['freqmap_version']}, code {str(then['sweep_code_sha256'])[:12]}; this "
                               f"is freqmap {now['freqmap_version']}, code {now['sweep_code_sha256'][:12]}); use "
                               "--overwrite to start over")
        return _scan_parts(parts, spec, n_chunks)
    if resume and not parts.exists() and final.is_file():
        done_hash = completed_eigendata_hash(final)
        if done_hash == ghash:
            return ResumeState(complete=True)
        raise FreqmapError(f"cannot resume: {final} is a finished sweep of a different grid/model/chunking (grid hash "
                           f"{str(done_hash)[:12]} != {ghash[:12]}); pass --overwrite to replace it")
    if parts.exists():
        shutil.rmtree(parts)
    parts.mkdir(parents=True)
    atomic_write_json(man_path, manifest(spec, ghash, n_chunks))
    return ResumeState()


def read_status_counts(path: Path) -> dict[str, int]:
    """Rows, rows per status and mode-flagged rows (flagged in any family) of a consolidated eigendata file."""
    names = pq.read_schema(path).names
    flag_cols = [c for c in ("mode_flag", "lateral_mode_flag") if c in names]
    t = pq.read_table(path, columns=["status", *flag_cols])
    st = t.column("status").to_pylist()
    flags = [t.column(c).to_pylist() for c in flag_cols]
    return {"n_points": len(st), **{s: st.count(s) for s in STATUSES},
            "n_mode_flagged": sum(1 for row in zip(*flags, strict=True) if any(row))}


# ------------------------------------------------------------------------------------- consolidation
@dataclass
class _Tally:
    """Counts per status and the first flagged and failed points of a consolidation."""

    counts: dict[str, int] = field(default_factory=lambda: dict.fromkeys(STATUSES, 0))
    n_flagged: int = 0
    flagged: list[dict] = field(default_factory=list)
    failed: list[dict] = field(default_factory=list)


def _tracked(d: Mapping[str, list], j: int, family: str) -> TrackedPoint:
    """What the tracker of ``family`` keeps of row ``j``."""
    pre = FAMILY_PREFIX[family]
    return TrackedPoint(point_id=d["point_id"][j], shape=d[pre + "mode_shape"][j], f1_hz=d[family_column(family)][j],
                        label=d[pre + "mode_label"][j], tip_mass_kg=d["tip_mass_kg"][j],
                        pose=(d["lift_stroke_m"][j], d["jib_stroke_m"][j], d["extension_m"][j]))


def _track_chunk(k: int, d: Mapping[str, list], first_id: int, trackers: Mapping[str, ModeTracker],
                 tally: _Tally) -> dict[str, list]:
    """The tracking columns (:func:`tracking_columns`) of chunk ``k`` (rows ``d``, first id ``first_id``): each
    family is tracked along the snake path by its own :class:`ModeTracker`."""
    cols: dict[str, list] = {c: [] for c in tracking_columns(tuple(trackers))}
    for j, pid in enumerate(d["point_id"]):
        if pid != first_id + j:
            raise FreqmapError(f"chunk {k}: point {pid} where {first_id + j} was expected (corrupt parts)")
        st = d["status"][j]
        tally.counts[st] += 1
        if st == "failed" and len(tally.failed) < MAX_LISTED_POINTS:
            tally.failed.append({"point_id": pid, **{a: d[a][j] for a in AXES}, "error": d["error"][j]})
        row = {}
        for fam, tracker in trackers.items():
            m_prev, flag = tracker.step(_tracked(d, j, fam)) if st == "ok" else (math.nan, "")
            pre = FAMILY_PREFIX[fam]
            cols[pre + "mac_prev"].append(m_prev)
            cols[pre + "mode_flag"].append(flag)
            if flag:
                row[pre + "mode_flag"] = flag
        if row:  # both families' frequencies [Hz], whichever was flagged
            row = {**{family_column(f): d[family_column(f)][j] for f in trackers}, **row}
            tally.n_flagged += 1
            if len(tally.flagged) < MAX_LISTED_POINTS:
                tally.flagged.append({"point_id": pid, **{a: d[a][j] for a in AXES}, **row})
    return cols


def consolidate(out_dir: str | Path, n_chunks: int, n_modes: int, *, mac_min: float, f1_jump_max_ratio: float,
                metadata: Mapping[str, str], families: Sequence[str] = ("vertical",)) -> dict[str, Any]:
    """Stream the chunk files into ``eigendata.parquet`` (atomically) adding the mode-tracking columns.

    Only one chunk is held in memory at a time; see :class:`freqmap.sweep.tracking.ModeTracker` for the flags.

    Parameters
    ----------
    out_dir : str or Path
        Output directory holding ``eigendata.parts``.
    n_chunks, n_modes : int
        Chunks to read (all of the grid) and frequency columns per row.
    mac_min, f1_jump_max_ratio : float
        Mode-tracking thresholds [-] (the same for every family).
    metadata : mapping
        Schema metadata of the consolidated file (grid hash, manifest).
    families : sequence of str
        Mode families of the chunks (:func:`chunk_columns`); each is tracked on its own.

    Returns
    -------
    dict
        Counts per status, the flagged points and the failed points (at most :data:`MAX_LISTED_POINTS` listed
        each), the path written.

    Raises
    ------
    FreqmapError
        If the chunks do not hold the point ids 0, 1, 2, ... in order (corrupt parts).
    """
    out = Path(out_dir) / "eigendata.parquet"
    tmp = temporary_path(out)
    schema = eigendata_schema(n_modes, consolidated=True, families=families).with_metadata(dict(metadata))
    trackers = {f: ModeTracker(mac_min, f1_jump_max_ratio) for f in families}
    tally = _Tally()
    next_id = 0
    try:
        with pq.ParquetWriter(tmp, schema) as writer:
            for k in range(n_chunks):
                t = pq.read_table(chunk_path(out_dir, k))
                extra = _track_chunk(k, t.to_pydict(), next_id, trackers, tally)
                next_id += t.num_rows
                for name, values in extra.items():
                    t = t.append_column(name, pa.array(values, _TYPES.get(name, pa.float64())))
                writer.write_table(t.cast(schema))
                del t
        os.replace(tmp, out)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return {"counts": tally.counts, "n_flagged": tally.n_flagged, "flagged": tally.flagged, "failed": tally.failed,
            "path": str(out)}
