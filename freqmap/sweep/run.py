"""Run (or resume) the sweep of a pipeline spec: chunks fanned out to an executor, then consolidated.

See :mod:`freqmap.sweep` for the pieces: the grid order (:mod:`~freqmap.sweep.grid`), the evaluators
(:mod:`~freqmap.sweep.evaluators`), the chunk store and resume (:mod:`~freqmap.sweep.store`), the mode tracking
(:mod:`~freqmap.sweep.tracking`) and the executors (:mod:`~freqmap.sweep.executors`).
"""

from __future__ import annotations

import json
import os
import shutil
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from freqmap.errors import FreqmapError, ValidationError
from freqmap.sweep.evaluators import check_evaluator
from freqmap.sweep.executors import DEAD_WORKER_ERRORS, ChunkTask, DaskExecutor, Executor, LocalExecutor
from freqmap.sweep.grid import AXES, grid_points
from freqmap.sweep.outdir import out_dir_lock, prepare_out_dir, remove_stale_temporaries
from freqmap.sweep.progress import DEFAULT_PROGRESS_INTERVAL_S, make_progress
from freqmap.sweep.spec import PipelineSpec, check_grid_size
from freqmap.sweep.store import (
    STATUSES,
    ResumeState,
    consolidate,
    grid_hash,
    manifest,
    open_store,
    parts_dir,
    read_status_counts,
    write_chunk,
)
from freqmap.variants import load_crane, workspace_check

__all__ = ["SweepResult", "run_sweep"]


@dataclass
class SweepResult:
    """Outcome of :func:`run_sweep`: the eigendata file (or the parts directory of a partial run) and a
    JSON-safe ``summary`` (counts, flagged and failed points, times [s], points per second)."""

    eigendata_path: Path
    summary: dict


def longest_first(spec: PipelineSpec, todo: list[int]) -> list[int]:
    """The chunks ``todo`` in descending order of their workspace points (ties in chunk order).

    A chunk costs about its number of evaluated points (the others are skipped); running the cheapest last
    shortens the tail where fewer chunks than workers are left (longest-processing-time-first). Each chunk
    starts from a reset model, so the order changes no result. One workspace check per chunk, streamed
    (memory stays flat).
    """
    crane = load_crane(spec.crane_ref)
    n_points, cp = spec.grid.n_points, spec.chunk_points
    work = {}
    for k in todo:
        pts = grid_points(spec.grid, k * cp, min((k + 1) * cp, n_points))
        ok, _ = workspace_check(crane, pts["lift_stroke_m"], pts["jib_stroke_m"], pts["extension_m"],
                                pts["tip_mass_kg"])
        work[k] = int(ok.sum())
    return sorted(todo, key=lambda k: -work[k])


def _chunk_tasks(spec: PipelineSpec, todo: list[int]) -> Iterator[ChunkTask]:
    n_points, cp = spec.grid.n_points, spec.chunk_points
    for k in todo:
        yield ChunkTask(k, k * cp, min((k + 1) * cp, n_points), spec.crane_ref, spec.grid, spec.evaluator,
                        spec.evaluator_options, spec.n_modes, spec.families)


def _compute(ex: Executor, spec: PipelineSpec, out: Path, todo: list[int], progress: bool,
             progress_interval_s: float) -> tuple[dict[str, int], float]:
    """Run the chunks ``todo`` on ``ex`` and write each as it completes; returns counts per status and the
    ``time.perf_counter()`` of the last chunk written (the executor's shutdown follows it).

    Raises
    ------
    FreqmapError
        If a worker died (the chunks written so far are kept for ``resume``).
    """
    n_points, cp = spec.grid.n_points, spec.chunk_points
    n_todo_points = sum(min(cp, n_points - k * cp) for k in todo)
    counts = dict.fromkeys(STATUSES, 0)
    bar = make_progress(progress, f"sweep {spec.crane_name}", n_todo_points, interval_s=progress_interval_s)
    t_last = time.perf_counter()
    try:
        for task, cols in ex.map_unordered(_chunk_tasks(spec, todo)):
            write_chunk(out, task.chunk_id, cols, spec.n_modes, spec.families)
            t_last = time.perf_counter()
            for st in cols["status"]:
                counts[st] += 1
            bar.advance(len(cols["status"]), counts)
    except DEAD_WORKER_ERRORS as exc:
        raise FreqmapError(f"a sweep worker died ({exc}); chunks written so far are kept: rerun with --resume") from exc
    finally:
        bar.close()
        ex.close()
    return counts, t_last


def _already_complete(spec: PipelineSpec, final: Path, n_chunks: int) -> SweepResult:
    c = read_status_counts(final)
    summary = {"crane": spec.crane_name, "eigendata": str(final), "n_points": c["n_points"],
               **{s: c[s] for s in STATUSES}, "n_mode_flagged": c["n_mode_flagged"], "mode_flagged": [],
               "failed_points": []}
    summary.update(resumed_chunks=n_chunks, computed_chunks=0, elapsed_s=0.0, points_per_s=None,
                   note="already complete; nothing to do")
    return SweepResult(final, summary)


def _rate(n: int, seconds: float) -> float | None:
    """Points per second, or None when nothing was evaluated (never NaN in a summary)."""
    return n / seconds if n and seconds > 0 else None


def _check_request(spec: PipelineSpec, resume: bool, restart: bool) -> None:
    """What can be refused before the output folder is touched: flags, grid size, the evaluator factory."""
    if resume and restart:
        raise ValidationError("--resume and --overwrite exclude each other: --resume continues the unfinished sweep, "
                              "--overwrite discards it")
    check_grid_size(dict(zip(AXES, spec.grid.shape, strict=True)), spec.evaluator, spec.path or "<spec>")
    check_evaluator(spec.evaluator)


def _resume_notes(state: ResumeState) -> dict:
    """The summary's account of what resume found unusable (bad chunks recomputed, stray files ignored)."""
    return {"recomputed_bad_chunks": list(state.bad_chunks), "stray_files": list(state.stray_files)}


def run_sweep(spec: PipelineSpec, *, out_dir: str | Path | None = None, workers: int | None = None,
              resume: bool = False, restart: bool = False, dask: bool = False, scheduler: str | None = None,
              dask_processes: bool = True, progress: bool = False, max_chunks: int | None = None,
              progress_interval_s: float = DEFAULT_PROGRESS_INTERVAL_S) -> SweepResult:
    """Run (or resume) the sweep of ``spec`` and write ``<out>/eigendata.parquet``.

    Parameters
    ----------
    spec : PipelineSpec
        Validated spec.
    out_dir : str or Path, optional
        Output directory (default ``spec.out_dir``); locked for the run (:func:`freqmap.sweep.outdir.out_dir_lock`).
    workers : int, optional
        Worker processes (default: all cores); 1 runs in this process. With ``dask`` the LocalCluster size.
    resume : bool
        Keep the chunks already written by an interrupted run with the same grid hash and compute the rest;
        chunk files that are unreadable, of another schema or with the wrong point ids are computed again.
    restart : bool
        Discard the chunks of an interrupted run (or a finished sweep) and start over.
    dask, scheduler : bool, str
        Run on a Dask LocalCluster (``dask``) or on the cluster of scheduler address ``scheduler``.
    dask_processes : bool
        LocalCluster with worker processes (else threads in this process).
    progress : bool
        Show progress on stderr: a rich bar on a terminal, else a plain line every ``progress_interval_s``.
    max_chunks : int, optional
        Stop after this many newly computed chunks, without consolidating (for tests and benchmarks).
    progress_interval_s : float
        Seconds between plain progress lines [s].

    Returns
    -------
    SweepResult
        ``summary["elapsed_s"]`` [s] wall time; ``summary["warmup_s"]`` [s] the start of the workers (or of
        this process's evaluator), each warmed on one point (:func:`freqmap.sweep.executors.warm_up`);
        ``summary["teardown_s"]`` [s] the executor's shutdown after the last chunk was written;
        ``summary["points_per_s"]`` evaluated points per second of evaluation wall time between them, the
        steady-state rate (None when nothing was evaluated).

    Raises
    ------
    FreqmapError
        ``resume`` with ``restart``, a grid above the size limit, an evaluator string that names no evaluator
        factory, an output folder that cannot be written or is locked by another run, unfinished chunks
        without ``resume``/``restart``, a manifest or finished sweep of a different grid on ``resume``, a worker
        that died, or an evaluator that cannot be built.
    """
    _check_request(spec, resume, restart)
    out = prepare_out_dir(out_dir or spec.out_dir)
    with out_dir_lock(out):
        remove_stale_temporaries(out)
        return _run_locked(spec, out, workers=workers, resume=resume, restart=restart, dask=dask,
                           scheduler=scheduler, dask_processes=dask_processes, progress=progress,
                           max_chunks=max_chunks, progress_interval_s=progress_interval_s)


def _run_locked(spec: PipelineSpec, out: Path, *, workers: int | None, resume: bool, restart: bool, dask: bool,
                scheduler: str | None, dask_processes: bool, progress: bool, max_chunks: int | None,
                progress_interval_s: float) -> SweepResult:
    """:func:`run_sweep` once the output folder is checked and locked."""
    n_points, cp = spec.grid.n_points, spec.chunk_points
    n_chunks = (n_points + cp - 1) // cp
    ghash = grid_hash(spec)
    t_start = time.perf_counter()
    state = open_store(out, spec, ghash, n_chunks, resume=resume, restart=restart)
    if state.complete:
        return _already_complete(spec, out / "eigendata.parquet", n_chunks)
    todo = [k for k in range(n_chunks) if k not in state.done_chunks]
    if max_chunks is not None:
        todo = todo[:max_chunks]
    todo = longest_first(spec, todo)

    n_workers = workers or os.cpu_count() or 1
    use_dask = dask or bool(scheduler)
    t_warm = time.perf_counter()
    ex: Executor = (DaskExecutor(n_workers, scheduler, dask_processes) if use_dask
                    else LocalExecutor(n_workers, warm_task=next(_chunk_tasks(spec, todo[:1]), None)))
    t_eval = time.perf_counter()
    warm_s = t_eval - t_warm
    counts, t_last = _compute(ex, spec, out, todo, progress, progress_interval_s)
    # the steady state ends with the last chunk written; the pool's shutdown (~10-15 ms for 2 processes) is a
    # fixed cost like the warm-up, in elapsed_s and teardown_s
    teardown_s = time.perf_counter() - t_last
    eval_s = t_last - t_eval
    n_eval = counts["ok"] + counts["failed"]
    if max_chunks is not None and len(state.done_chunks) + len(todo) < n_chunks:
        return SweepResult(parts_dir(out), {
            "partial": True, "computed_chunks": len(todo), "counts": counts, "elapsed_s": eval_s,
            "points_per_s": _rate(n_eval, eval_s), **_resume_notes(state)})
    man = manifest(spec, ghash, n_chunks)
    cons = consolidate(out, n_chunks, spec.n_modes, mac_min=spec.mac_min, f1_jump_max_ratio=spec.f1_jump_max_ratio,
                       families=spec.families, metadata={"freqmap_grid_hash": ghash, "freqmap_crane": spec.crane_name,
                                 "freqmap_manifest": json.dumps(man),
                                 "freqmap_provenance": json.dumps(man["provenance"])})
    shutil.rmtree(parts_dir(out))
    summary = {"crane": spec.crane_name, "dimension": spec.dimension, "families": list(spec.families),
               "eigendata": cons["path"], "n_points": n_points, **cons["counts"],
               "n_mode_flagged": cons["n_flagged"], "mode_flagged": cons["flagged"], "failed_points": cons["failed"],
               "n_chunks": n_chunks, "resumed_chunks": len(state.done_chunks), "computed_chunks": len(todo),
               **_resume_notes(state), "workers": ex.workers,
               "executor": "dask" if use_dask else ("in-process" if n_workers == 1 else "process-pool"),
               "elapsed_s": time.perf_counter() - t_start, "warmup_s": warm_s, "teardown_s": teardown_s,
               "evaluated_points": n_eval,
               "points_per_s": _rate(n_eval, eval_s), "grid_hash": ghash}
    return SweepResult(Path(cons["path"]), summary)
