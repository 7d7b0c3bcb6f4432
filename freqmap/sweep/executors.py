"""Running chunks: the worker side (:class:`ChunkTask`, :func:`run_chunk`) and the executors that fan them out.

:class:`LocalExecutor` runs in this process (``workers == 1``) or on a process pool (one BLAS thread per
worker, :data:`WORKER_ENV`); :class:`DaskExecutor` on a Dask LocalCluster or an existing scheduler. Both
offer what :class:`Executor` says. Each worker process builds the evaluator once per (factory, crane,
fidelity, n_modes) and reuses it for all its chunks.

Dask is an optional dependency (``pip install 'freqmap[dask]'``): it is imported once, here, and only
:class:`DaskExecutor` needs it.
"""

from __future__ import annotations

import ctypes
import json
import math
import multiprocessing as mp
import os
import signal
import sys
import threading
import time
from collections.abc import Iterable, Iterator, Mapping
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from freqmap.errors import FreqmapError, ValidationError
from freqmap.model import single_thread_blas
from freqmap.sweep.evaluators import Evaluator, check_result, resolve_factory
from freqmap.sweep.grid import AXES, Grid, grid_points
from freqmap.sweep.outdir import close_inherited_locks
from freqmap.sweep.store import chunk_columns
from freqmap.variants import CraneVariant, load_crane, workspace_check

try:  # optional: only DaskExecutor needs it
    from distributed import Client, KilledWorker, LocalCluster, as_completed
except ImportError:  # pragma: no cover - dask is an optional dependency
    Client = LocalCluster = as_completed = None
    KilledWorker = BrokenProcessPool  # stands in the tuple below; never raised by Dask then

__all__ = [
    "DEAD_WORKER_ERRORS",
    "MAX_ERROR_CHARS",
    "PARENT_WATCH_INTERVAL_S",
    "WORKER_ENV",
    "ChunkTask",
    "DaskExecutor",
    "Executor",
    "LocalExecutor",
    "run_chunk",
]

#: Environment of worker processes: one BLAS/OpenMP thread each (the matrices are ~100 x 100; threaded
#: OpenBLAS on the shared cores made the eigen solve 30x slower). A value the user set is kept.
WORKER_ENV = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1",
              "NUMEXPR_NUM_THREADS": "1", "VECLIB_MAXIMUM_THREADS": "1"}
MAX_ERROR_CHARS = 500  # of a failed point's error message
#: What an executor raises when a worker process died (a resume then continues from the chunks written).
DEAD_WORKER_ERRORS: tuple[type[BaseException], ...] = (BrokenProcessPool, KilledWorker)
#: A worker polls its parent's pid this often [s] and exits when the parent is gone (the fallback of
#: PR_SET_PDEATHSIG, which Linux only offers).
PARENT_WATCH_INTERVAL_S = 0.5
_PR_SET_PDEATHSIG = 1  # <linux/prctl.h>
#: Longest wait [s] of a warmed worker for the others (a worker that never comes leaves the barrier broken).
WARM_UP_TIMEOUT_S = 120.0


# ---------------------------------------------------------------------------------------- worker side
@dataclass(frozen=True)
class ChunkTask:
    """Everything a worker needs for one chunk: plain, picklable parameters only.

    Point ids ``[start, stop)`` of ``grid``; ``evaluator`` an evaluator string
    (:func:`freqmap.sweep.evaluators.resolve_factory`).
    """

    chunk_id: int
    start: int
    stop: int
    crane_ref: str
    grid: Grid
    evaluator: str
    fidelity: dict
    n_modes: int
    families: tuple[str, ...] = ("vertical",)


class _WorkerCache(threading.local):
    """Per worker (thread): the last evaluator and crane built; one model per worker."""

    def __init__(self) -> None:
        self.evaluators: dict[tuple, Evaluator] = {}
        self.checked: set[tuple] = set()  # evaluators whose first result passed check_result
        self.cranes: dict[str, CraneVariant] = {}


_WORKER = _WorkerCache()


def _worker_evaluator(task: ChunkTask) -> Evaluator:
    key = (task.evaluator, task.crane_ref, json.dumps(task.fidelity, sort_keys=True, default=repr), task.n_modes)
    cache = _WORKER.evaluators
    if key not in cache:
        cache.clear()  # one model per worker
        _WORKER.checked.clear()
        evaluate = resolve_factory(task.evaluator)(task.crane_ref, dict(task.fidelity), task.n_modes)
        if not callable(evaluate):
            raise ValidationError(f"evaluator {task.evaluator!r}: the factory returned {type(evaluate).__name__} "
                                  f"{str(evaluate)[:80]!r}, not an evaluator (a callable evaluate(point, reset))")
        cache[key] = evaluate
    return cache[key]


def _checked_once(task: ChunkTask, res: Any) -> None:
    """:func:`check_result` on the first result of this worker's evaluator (a protocol breach aborts the sweep)."""
    key = (task.evaluator, task.crane_ref)
    if key not in _WORKER.checked:
        check_result(task.evaluator, res, task.families)
        _WORKER.checked.add(key)


def _worker_crane(crane_ref: str) -> CraneVariant:
    cranes = _WORKER.cranes
    if crane_ref not in cranes:
        cranes.clear()
        cranes[crane_ref] = load_crane(crane_ref)
    return cranes[crane_ref]


def _evaluate_point(evaluate: Evaluator, point: Mapping[str, Any], reset: bool,
                    task: ChunkTask) -> tuple[str, str, dict | None]:
    """(status, error, result) of one point inside the workspace; every failure of the point is recorded, never
    raised; a result that breaks the evaluator protocol raises (a configuration error, :func:`_checked_once`)."""
    try:
        res = evaluate(point, reset)
    except Exception as exc:  # noqa: BLE001 - every point failure is recorded, never lost
        return "failed", f"{type(exc).__name__}: {exc}"[:MAX_ERROR_CHARS], None
    _checked_once(task, res)
    try:
        fr = [float(v) for v in res["frequencies_hz"]]
        if not fr or not all(math.isfinite(v) and v > 0 for v in fr[:1]):
            raise FreqmapError(f"evaluator returned a non-positive or non-finite f1: {fr[:1]}")
        if "lateral" in task.families:
            lat = [float(v) for v in (res.get("lateral") or {}).get("frequencies_hz") or []]
            if not lat or not (math.isfinite(lat[0]) and lat[0] > 0):
                raise FreqmapError(f"evaluator returned no positive finite lateral frequency: {lat[:1]}")
    except Exception as exc:  # noqa: BLE001 - every point failure is recorded, never lost
        return "failed", f"{type(exc).__name__}: {exc}"[:MAX_ERROR_CHARS], None
    return "ok", "", res


def _append_row(cols: dict[str, list], task: ChunkTask, crane_name: str, point: Mapping[str, Any], status: str,
                err: str, res: dict | None, elapsed_s: float) -> None:
    cols["point_id"].append(point["point_id"])
    cols["chunk_id"].append(task.chunk_id)
    cols["crane"].append(crane_name)
    for a in AXES:
        cols[a].append(point[a])
    cols["status"].append(status)
    cols["error"].append(err)
    fr = list(res["frequencies_hz"]) if res else []
    dr = list(res.get("damping_ratios") or []) if res else []
    for i in range(task.n_modes):
        cols[f"f{i + 1}_hz"].append(float(fr[i]) if i < len(fr) else math.nan)
        cols[f"damping_ratio_{i + 1}"].append(float(dr[i]) if i < len(dr) else math.nan)
    cols["mode_label"].append((res.get("mode_label") or "") if res else "")
    cols["mode_shape"].append([float(v) for v in (res.get("mode_shape") or [])] if res else [])
    cols["solver_path"].append((res.get("solver_path") or "") if res else "")
    cols["elapsed_s"].append(elapsed_s)
    if "lateral" in task.families:
        _append_lateral(cols, task.n_modes, res, fr[0] if fr else math.nan)


def _append_lateral(cols: dict[str, list], n_modes: int, res: dict | None, f_vertical_hz: float) -> None:
    """The lateral family's columns of a row (:func:`freqmap.sweep.store.lateral_columns`) and the lower of the
    two families' lowest frequencies [Hz]."""
    lat = (res or {}).get("lateral") or {}
    fr = [float(v) for v in lat.get("frequencies_hz") or []]
    for i in range(n_modes):
        cols[f"f_lateral_{i + 1}_hz"].append(fr[i] if i < len(fr) else math.nan)
    cols["lateral_mode_label"].append(str(lat.get("mode_label") or ""))
    cols["lateral_mode_shape"].append([float(v) for v in (lat.get("mode_shape") or [])])
    cols["lateral_slew_share"].append(float(lat.get("slew_share", math.nan)))
    f_lat = fr[0] if fr else math.nan
    # which family is the lowest; its frequency is in f1_hz or f_lateral_1_hz (one name per quantity: no
    # f_lowest_hz copy of one of them)
    cols["lowest_family"].append("" if not res else ("vertical" if f_vertical_hz <= f_lat else "lateral"))


def run_chunk(task: ChunkTask) -> dict[str, list]:
    """Evaluate one chunk; returns its rows as a dict of column lists (see :func:`freqmap.sweep.store.chunk_columns`).

    Points outside the workspace are ``skipped`` (not evaluated); an exception of the evaluator marks the point
    ``failed`` with its message and resets the model at the next point; a failure to build the evaluator
    propagates (a configuration error).
    """
    crane = _worker_crane(task.crane_ref)
    pts = grid_points(task.grid, task.start, task.stop)
    ok, reason = workspace_check(crane, pts["lift_stroke_m"], pts["jib_stroke_m"], pts["extension_m"],
                                 pts["tip_mass_kg"])
    evaluate = _worker_evaluator(task) if bool(np.any(ok)) else None
    cols: dict[str, list] = {k: [] for k in chunk_columns(task.n_modes, task.families)}
    reset = True
    for j in range(pts["point_id"].size):
        point = {k: (int(v[j]) if k == "point_id" else float(v[j])) for k, v in pts.items()}
        t0 = time.perf_counter()
        if not ok[j]:
            status, err, res = "skipped", str(reason[j]), None
        else:
            status, err, res = _evaluate_point(evaluate, point, reset, task)
            reset = status != "ok"
        _append_row(cols, task, crane.name, point, status, err, res, time.perf_counter() - t0)
    return cols


# ---------------------------------------------------------------------------------------- worker setup
class _WorkerEnv:
    """Put :data:`WORKER_ENV` into ``os.environ`` while worker processes are started (they inherit it at
    spawn); :meth:`restore` puts the previous values back."""

    def __init__(self) -> None:
        self.saved = {k: os.environ.get(k) for k in WORKER_ENV}
        for k, v in WORKER_ENV.items():
            os.environ.setdefault(k, v)

    def restore(self) -> None:
        """The environment as it was before."""
        for k, v in self.saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def _start_method() -> str:
    """Process start method of the local pool: ``FREQMAP_START_METHOD`` if set, else ``fork`` on Linux while
    this process runs a single thread (workers then start in milliseconds with the modules already
    imported, instead of ~0.5 s of interpreter start-up and scipy/Exudyn imports per worker, which on
    a few hundred points cost more than the scaling target allows), else ``spawn``."""
    forced = os.environ.get("FREQMAP_START_METHOD", "").strip()
    if forced:
        return forced
    if sys.platform.startswith("linux") and "fork" in mp.get_all_start_methods() and threading.active_count() == 1:
        return "fork"
    return "spawn"


def _exit_with_parent(parent_pid: int) -> None:  # pragma: no cover - runs in worker processes
    """End this worker when ``parent_pid`` dies (SIGKILL or SIGTERM of the parent left idle workers for ever).

    Linux: ``prctl(PR_SET_PDEATHSIG, SIGTERM)``, so the kernel signals the worker when the parent's thread that
    started it ends. Everywhere: a daemon thread that polls the parent pid every
    :data:`PARENT_WATCH_INTERVAL_S` and calls ``os._exit`` once the worker was re-parented.
    """
    if sys.platform.startswith("linux"):
        try:
            ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, int(signal.SIGTERM), 0, 0, 0)
        except (OSError, AttributeError):  # no prctl: the watchdog below still works
            pass
    if os.getppid() != parent_pid:  # the parent died before the signal was armed
        os._exit(1)

    def watch() -> None:
        while os.getppid() == parent_pid:
            time.sleep(PARENT_WATCH_INTERVAL_S)
        os._exit(1)

    threading.Thread(target=watch, name="freqmap-parent-watch", daemon=True).start()


def warm_up(task: ChunkTask) -> None:
    """Build this process's evaluator for ``task`` and evaluate the first workspace point of its chunk once
    (result discarded), so that the sweep's chunks run on a warm process: the first points of a fresh worker
    cost ~3x a later one (model build, first-touch of its memory, lazy initialisations).

    The next chunk starts with ``reset`` as every chunk does, so the results do not change (a reset model is a
    fresh build, bit for bit). A failure here is no failure of the sweep: the point is evaluated again in its
    chunk and recorded there.
    """
    try:
        crane = _worker_crane(task.crane_ref)
        pts = grid_points(task.grid, task.start, task.stop)
        ok, _ = workspace_check(crane, pts["lift_stroke_m"], pts["jib_stroke_m"], pts["extension_m"],
                                pts["tip_mass_kg"])
        idx = np.flatnonzero(ok)
        if idx.size:
            j = int(idx[0])
            _worker_evaluator(task)({k: (int(v[j]) if k == "point_id" else float(v[j])) for k, v in pts.items()},
                                    True)
    except Exception:  # noqa: BLE001 - recorded where it counts: in the point's chunk
        pass


def _worker_init(parent_pid: int | None = None, warm_task: ChunkTask | None = None,
                 barrier: Any = None) -> None:  # pragma: no cover - runs in worker processes
    """Worker start: exit with the parent (:func:`_exit_with_parent`), close inherited out-dir locks, drop
    evaluators/cranes inherited from a forked parent (each worker builds its own model), one BLAS thread for
    the worker's lifetime (the environment only acts on a fresh BLAS load); with ``warm_task``, :func:`warm_up`
    and a wait at ``barrier`` for the other workers."""
    if parent_pid is not None:
        _exit_with_parent(parent_pid)
    close_inherited_locks()
    # Ctrl-C is the parent's to handle (it stops submitting, lets running chunks finish and exits 130);
    # workers that took it too would print a KeyboardInterrupt traceback each
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _WORKER.evaluators.clear()
    _WORKER.checked.clear()
    _WORKER.cranes.clear()
    for k, v in WORKER_ENV.items():
        os.environ.setdefault(k, v)
    single_thread_blas().__enter__()  # never left: the worker's lifetime
    if warm_task is not None:
        warm_up(warm_task)
        if barrier is not None:  # every worker warm before any takes a chunk (no worker takes two warm-ups)
            try:
                barrier.wait(timeout=WARM_UP_TIMEOUT_S)
            except threading.BrokenBarrierError:
                pass


# ------------------------------------------------------------------------------------------ executors
class Executor(Protocol):
    """What :func:`freqmap.sweep.run.run_sweep` needs of an executor."""

    workers: int

    def map_unordered(self, tasks: Iterable[ChunkTask]) -> Iterator[tuple[ChunkTask, dict]]:
        """``(task, run_chunk(task))`` pairs in completion order, a bounded number of tasks in flight."""
        ...

    def close(self) -> None:
        """Stop the workers."""
        ...


class LocalExecutor:
    """In-process (``workers == 1``) or a process pool (see :func:`_start_method`; one BLAS thread each).

    Parameters
    ----------
    workers : int
        Worker processes; 1 runs every chunk in this process.
    warm_task : ChunkTask, optional
        Warm every worker (this process for 1) on this chunk's first workspace point before any chunk runs
        (:func:`warm_up`); the constructor returns when all are warm.
    """

    def __init__(self, workers: int, warm_task: ChunkTask | None = None) -> None:
        self.workers = workers
        self.pool: ProcessPoolExecutor | None = None
        self.env: _WorkerEnv | None = None
        self.start_method: str | None = None
        if workers <= 1:
            if warm_task is not None:
                warm_up(warm_task)
            return
        self.start_method = _start_method()
        ctx = mp.get_context(self.start_method)
        barrier = ctx.Barrier(workers) if warm_task is not None else None
        self.env = _WorkerEnv()  # spawned workers start on the first submits, inside map_unordered
        self.pool = ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_worker_init,
                                        initargs=(os.getpid(), warm_task, barrier))
        if warm_task is not None:  # start and warm every worker now (one submit each starts a spawned one)
            for f in [self.pool.submit(os.getpid) for _ in range(workers)]:
                f.result()
        elif self.start_method == "fork":  # fork all workers now, before a progress bar starts its thread
            self.pool.submit(os.getpid).result()

    def __enter__(self) -> LocalExecutor:
        return self

    def __exit__(self, *exc: object) -> bool:
        self.close()
        return False

    def map_unordered(self, tasks: Iterable[ChunkTask]) -> Iterator[tuple[ChunkTask, dict]]:
        """``(task, run_chunk(task))`` in completion order; at most ``2 * workers`` in flight (flat memory)."""
        if self.pool is None:
            for t in tasks:
                yield t, run_chunk(t)
            return
        pending: dict[Future, ChunkTask] = {}
        it = iter(tasks)
        limit = 2 * self.workers
        while True:
            while len(pending) < limit:
                t = next(it, None)
                if t is None:
                    break
                pending[self.pool.submit(run_chunk, t)] = t
            if not pending:
                return
            done, _ = wait(pending, return_when=FIRST_COMPLETED)
            for fut in done:
                yield pending.pop(fut), fut.result()

    def close(self) -> None:
        """Shut the pool down (queued chunks cancelled) and restore the environment."""
        if self.pool is not None:
            self.pool.shutdown(wait=True, cancel_futures=True)
        if self.env is not None:
            self.env.restore()
            self.env = None


class DaskExecutor:
    """A Dask distributed client: a given scheduler address, or a LocalCluster of ``workers`` processes.

    Parameters
    ----------
    workers : int
        LocalCluster size (ignored with ``scheduler``).
    scheduler : str, optional
        Address of a running scheduler, ``tcp://host:8786``.
    processes : bool
        LocalCluster with worker processes (else threads in this process).

    Raises
    ------
    FreqmapError
        Without dask[distributed] installed, or if the scheduler cannot be reached.
    """

    def __init__(self, workers: int, scheduler: str | None, processes: bool = True) -> None:
        if Client is None:  # pragma: no cover - dask is an optional dependency
            raise FreqmapError("--dask/--scheduler need dask[distributed] (pip install 'freqmap[dask]')")
        self.cluster = None
        if scheduler:
            try:
                self.client = Client(scheduler, timeout="20s")
            except OSError as exc:
                raise FreqmapError(f"cannot connect to the Dask scheduler {scheduler}: {exc}") from exc
        else:
            env = _WorkerEnv()
            try:
                self.cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=processes,
                                            dashboard_address=None)
            finally:
                env.restore()
            self.client = Client(self.cluster)
        self.workers = max(1, len(self.client.scheduler_info().get("workers", {})) or workers)

    def map_unordered(self, tasks: Iterable[ChunkTask]) -> Iterator[tuple[ChunkTask, dict]]:
        """``(task, run_chunk(task))`` in completion order; at most ``2 * workers`` in flight."""
        it = iter(tasks)
        limit = 2 * self.workers
        futs = {}
        ac = as_completed()
        for t in it:
            f = self.client.submit(run_chunk, t, pure=False)
            futs[f.key] = t
            ac.add(f)
            if len(futs) >= limit:
                break
        for f in ac:
            t = futs.pop(f.key)
            yield t, f.result()
            nxt = next(it, None)
            if nxt is not None:
                g = self.client.submit(run_chunk, nxt, pure=False)
                futs[g.key] = nxt
                ac.add(g)

    def close(self) -> None:
        """Close the client (and the LocalCluster it started)."""
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()
