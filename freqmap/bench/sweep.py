"""Sweep benchmarks behind ``freqmap bench sweep``: points per second of the engine and of the bare evaluator,
the machine's own two-process reference, the model path on the sweep's points and the evaluator's memory.

This machine's two cores do not always deliver twice the throughput of one (two copies of a CPU-bound loop
gave 1.07x to 1.77x at different times), so the sweep's 2-worker speed-up is read against a fixed CPU-bound
reference (:func:`cpu_reference`) run alone and as two processes side by side in the same benchmark.
"""

from __future__ import annotations

import contextlib
import math
import multiprocessing as mp
import os
import sys
import tempfile
import threading
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa

from freqmap.model import CraneModel, OperatingPoint, modal_analysis, single_thread_blas, solve_static
from freqmap.sweep import (
    DEFAULT_CHUNK_POINTS,
    EXUDYN_EXTRA_MODES,
    PipelineSpec,
    grid_points,
    parse_spec,
    resolve_factory,
    run_sweep,
)
from freqmap.variants import load_crane, workspace_check

__all__ = ["REFERENCE_ITERATIONS", "RSS_MARKS", "bench_evaluator", "bench_rss", "bench_sweep", "cpu_reference",
           "reference_work"]

#: Tip masses of the benchmark grid.
BENCH_TIP_MASSES = 4
#: Extensions of the benchmark grid of a crane with an extension (0 .. the variant's largest).
BENCH_EXTENSIONS = 4
#: Iterations of :func:`reference_work`: about 1 s on one idle core of the development machine.
REFERENCE_ITERATIONS = 250_000
#: Points after which :func:`bench_rss` reads the resident memory.
RSS_MARKS = (200, 500, 1000)
#: The grid size the resident memory is extrapolated to [points].
RSS_TARGET_POINTS = 100_000


def _bench_spec(crane: str, n_points: int, evaluator: str, fidelity: Mapping[str, Any] | None,
                chunk_points: int, n_extensions: int | None = None) -> PipelineSpec:
    """The benchmark grid: a square-ish X x Y grid [m] at 4 tip masses [kg] and, for a crane with an
    extension, ``n_extensions`` (default 4) extensions [m] from 0 to the largest; about ``n_points`` points."""
    c = load_crane(crane)
    (xl, xh), (yl, yh), (ml, mh) = c.lift_cylinder.stroke_range_m, c.jib_cylinder.stroke_range_m, c.tip.tip_mass_range_kg
    e_hi = float(c.extension.extension_range_m[1]) if c.extension is not None else 0.0
    n_ext = 1 if e_hi <= 0.0 else (BENCH_EXTENSIONS if n_extensions is None else max(1, int(n_extensions)))
    ext = {"start": 0.0, "stop": e_hi, "count": n_ext} if n_ext > 1 else [0.0]
    n_side = max(2, int(round(math.sqrt(max(n_points, 8) / (BENCH_TIP_MASSES * n_ext)))))
    doc = {"crane": crane, "grid": {"lift_stroke_m": {"start": xl, "stop": xh, "count": n_side},
                                    "jib_stroke_m": {"start": yl, "stop": yh, "count": n_side},
                                    "extension_m": ext,
                                    "tip_mass_kg": {"start": ml, "stop": mh, "count": BENCH_TIP_MASSES}},
           "model": {"evaluator": evaluator, "fidelity": dict(fidelity or {})},
           "sweep": {"chunk_points": chunk_points}}
    return parse_spec(doc, origin="<bench>")


def _workspace_points(spec: PipelineSpec, max_points: int | None) -> list[dict]:
    """The grid's workspace points in snake order, as evaluator point dicts; at most ``max_points``, then
    evenly spaced over all of them (the same mix of extensions and masses as the whole sweep, whose cost the
    bare loop stands for: the first 200 of a 1600-point grid lie at its smallest masses and extensions)."""
    pts = grid_points(spec.grid, 0, spec.grid.n_points)
    ok, _ = workspace_check(load_crane(spec.crane_ref), pts["lift_stroke_m"], pts["jib_stroke_m"],
                            pts["extension_m"], pts["tip_mass_kg"])
    ids = np.flatnonzero(ok)
    if max_points is not None and ids.size > max_points:
        ids = ids[np.unique(np.linspace(0, ids.size - 1, max_points).round().astype(int))]
    return [{k: (int(v[i]) if k == "point_id" else float(v[i])) for k, v in pts.items()} for i in ids]


# ------------------------------------------------------------------------------- CPU reference
def reference_work(n_iter: int = REFERENCE_ITERATIONS) -> float:
    """The fixed CPU-bound reference: ``n_iter`` rounds of small numpy products and Python float arithmetic
    (the mix of an evaluator point: interpreter work and small dense kernels, no memory traffic to speak of).
    Returns a checksum (so nothing is optimised away)."""
    a = np.linspace(0.0, 1.0, 24).reshape(4, 6)
    acc = 0.0
    for i in range(n_iter):
        b = a @ a.T
        x = float(b[1, 2]) + i * 1e-9
        for _ in range(8):
            x = math.sqrt(x * x + 1.0) - 0.5
        acc += x
    return acc


def _reference_child(n_iter: int, barrier, queue) -> None:
    """One copy of the reference in a child process: waits at ``barrier``, puts (start, stop) [s] on ``queue``."""
    reference_work(200)  # warm-up outside the timed part
    barrier.wait()
    t0 = time.monotonic()
    reference_work(n_iter)
    queue.put((t0, time.monotonic()))


def _side_by_side(target, args: tuple, n_proc: int, method: str) -> float:
    """Wall time [s] of ``n_proc`` processes of ``target(*args, barrier, queue)`` timed from the first start to
    the last stop each puts on ``queue`` (they start together at ``barrier``, after their own warm-up)."""
    ctx = mp.get_context(method)
    barrier, queue = ctx.Barrier(n_proc), ctx.Queue()
    procs = [ctx.Process(target=target, args=(*args, barrier, queue)) for _ in range(n_proc)]
    for p in procs:
        p.start()
    spans = [queue.get() for _ in procs]
    for p in procs:
        p.join()
    return max(s[1] for s in spans) - min(s[0] for s in spans)


def _reference_run(n_proc: int, n_iter: int) -> float:
    """Wall time [s] of ``n_proc`` copies of :func:`reference_work` started together in fresh processes."""
    return _side_by_side(_reference_child, (n_iter,), n_proc, "spawn")


def cpu_reference(n_iter: int = REFERENCE_ITERATIONS, n_proc: int = 2) -> dict:
    """The machine's own parallel speed-up now: :func:`reference_work` once alone, then ``n_proc`` copies side by
    side (each in its own process, same start).

    Returns
    -------
    dict
        ``alone_s`` [s], ``side_by_side_s`` [s] (wall time of the copies) and ``speedup`` [-] =
        ``n_proc`` x alone / side by side (the throughput of the copies over that of one).
    """
    alone = _reference_run(1, n_iter)
    both = _reference_run(n_proc, n_iter)
    return {"alone_s": alone, "side_by_side_s": both, "speedup": n_proc * alone / both, "processes": n_proc}


# --------------------------------------------------------------------------- workload reference
def _workload_child(spec: PipelineSpec, points: Sequence[dict], barrier, queue) -> None:
    """One copy of the sweep's own work in a child: build the evaluator, warm up, wait at ``barrier``, evaluate
    every point of ``points`` and put (start, stop) [s] on ``queue``."""
    evaluate = resolve_factory(spec.evaluator)(spec.crane_ref, dict(spec.evaluator_options), spec.n_modes)
    _evaluator_pass(evaluate, points[:3])
    barrier.wait()
    t0 = time.monotonic()
    _evaluator_pass(evaluate, points)
    queue.put((t0, time.monotonic()))


def _workload_run(spec: PipelineSpec, points: Sequence[dict], n_proc: int) -> float:
    """Wall time [s] of ``n_proc`` copies of :func:`_workload_child` started together."""
    method = "fork" if sys.platform.startswith("linux") and threading.active_count() == 1 else "spawn"
    return _side_by_side(_workload_child, (spec, points), n_proc, method)


def workload_reference(spec: PipelineSpec, points: Sequence[dict], n_proc: int = 2) -> dict:
    """The sweep's own work run side by side without the sweep engine: the evaluator over ``points`` in one
    process, then in ``n_proc`` processes at once (each all the points, no pool, no chunks, no files).

    The CPU reference (:func:`cpu_reference`) measures what two cores give a cache-resident loop; this one
    what they give the crane model itself (its dense kernels share caches and memory bandwidth). The sweep's
    speed-up over this one is the sweep engine's own parallel efficiency.

    Returns
    -------
    dict
        ``alone_s``, ``side_by_side_s`` [s] and ``speedup`` [-] = ``n_proc`` x alone / side by side.
    """
    alone = _workload_run(spec, points, 1)
    both = _workload_run(spec, points, n_proc)
    return {"alone_s": alone, "side_by_side_s": both, "speedup": n_proc * alone / both, "processes": n_proc,
            "n_points": len(points)}


# ------------------------------------------------------------------ bare evaluator vs model path
def _model_path_pass(model: CraneModel, points: Sequence[dict], n_modes: int, damped: bool) -> float:
    """Seconds per point of the model path (re-pose, statics, modal analysis on the fast path) over ``points``."""
    t0 = time.perf_counter()
    for p in points:
        model.set_point(OperatingPoint(p["lift_stroke_m"], p["jib_stroke_m"], p["extension_m"], p["tip_mass_kg"]))
        with contextlib.suppress(Exception):  # a failed point costs time in a sweep as well
            solve_static(model)
            modal_analysis(model, n_modes=n_modes, damped=damped, all_shares=False)
    return (time.perf_counter() - t0) / max(len(points), 1)


def _evaluator_pass(evaluate, points: Sequence[dict]) -> float:
    """Seconds per point of ``evaluate`` over ``points`` (a new chunk at the first)."""
    t0 = time.perf_counter()
    for j, point in enumerate(points):
        with contextlib.suppress(Exception):  # failed points cost time in a sweep as well
            evaluate(point, j == 0)
    return (time.perf_counter() - t0) / max(len(points), 1)


def bench_evaluator(crane: str = "tj71f72", n_points: int = 400, evaluator: str = "exudyn",
                    fidelity: Mapping[str, Any] | None = None, max_points: int | None = None,
                    repeats: int = 1, n_extensions: int | None = None) -> dict:
    """Bare evaluator time per point: the evaluator of :func:`bench_sweep`'s grid called in a plain loop.

    Same factory, same points in the same (snake) order, one model re-posed throughout; no chunks, resets,
    workspace checks, processes or files. This is what :func:`freqmap.sweep.run_sweep` adds its engine
    overhead to. For the ``exudyn`` evaluator each pass is followed by the model path on the same points
    (:func:`freqmap.model.solve_static` + :func:`freqmap.model.modal_analysis` on the fast path, undamped,
    once with the evaluator's number of solved modes, ``n_modes`` + ``EXUDYN_EXTRA_MODES``, and once with
    damping ratios), so the ratios compare like with like within seconds.

    Parameters
    ----------
    crane : str
        Crane variant.
    n_points : int
        Approximate grid size.
    evaluator : str
        ``"exudyn"``, ``"analytic"`` or ``module:factory``.
    fidelity : mapping, optional
        Evaluator options.
    max_points : int, optional
        Time at most this many (workspace) points.
    repeats : int
        Passes; ``ms_per_point`` is the median pass, the ratios the medians of the per-pass ratios.
    n_extensions : int, optional
        Extensions of the grid (:func:`_bench_spec`).

    Returns
    -------
    dict
        ``ms_per_point`` [ms], ``n_points`` timed, ``build_s`` [s] (factory, not included); for ``exudyn``
        also ``model_ms_per_point`` [ms] (undamped, same modes), ``model_damped_ms_per_point`` [ms],
        ``evaluator_over_model`` [-], ``damped_over_undamped`` [-] and ``n_modes_solved``.
    """
    spec = _bench_spec(crane, n_points, evaluator, fidelity, DEFAULT_CHUNK_POINTS, n_extensions)
    points = _workspace_points(spec, max_points)
    t0 = time.perf_counter()
    evaluate = resolve_factory(spec.evaluator)(spec.crane_ref, dict(spec.fidelity), spec.n_modes)
    build_s = time.perf_counter() - t0
    exudyn = spec.evaluator == "exudyn"
    n_solved = spec.n_modes + EXUDYN_EXTRA_MODES
    model = CraneModel(load_crane(spec.crane_ref)) if exudyn and points else None
    ev, und, dam = [], [], []
    with single_thread_blas():
        if model is not None:  # warm-up of the model path's one-offs (caches per build)
            _model_path_pass(model, points[:2], n_solved, True)
        for _ in range(max(1, repeats)):
            ev.append(_evaluator_pass(evaluate, points))
            if model is not None:
                und.append(_model_path_pass(model, points, n_solved, False))
                dam.append(_model_path_pass(model, points, n_solved, True))
    out = {"crane": crane, "evaluator": evaluator, "n_points": len(points), "ms_per_point": 1e3 * float(np.median(ev)),
           "build_s": build_s, "passes": len(ev)}
    if model is not None:
        out.update({"n_modes_solved": n_solved, "model_ms_per_point": 1e3 * float(np.median(und)),
                    "model_damped_ms_per_point": 1e3 * float(np.median(dam)),
                    "evaluator_over_model": float(np.median([e / u for e, u in zip(ev, und, strict=True)])),
                    "damped_over_undamped": float(np.median([d / u for d, u in zip(dam, und, strict=True)]))})
    return out


# ------------------------------------------------------------------------------ resident memory
def _rss_bytes() -> int:
    """Resident set size [bytes] of this process now (Linux /proc; 0 elsewhere)."""
    try:
        with open("/proc/self/statm") as f:
            return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError, IndexError):  # pragma: no cover - not Linux
        return 0


def _rss_child(crane: str, evaluator: str, fidelity: dict, marks: tuple[int, ...], n_ext: int | None,
               queue) -> None:
    """The evaluator over ``max(marks)`` grid points in a fresh process; puts [(points, RSS [bytes])] on ``queue``."""
    try:
        spec = _bench_spec(crane, 3 * max(marks), evaluator, fidelity, DEFAULT_CHUNK_POINTS, n_ext)
        points = _workspace_points(spec, None)
        if not points:
            raise ValueError(f"no workspace point on the grid of {crane}")
        evaluate = resolve_factory(spec.evaluator)(spec.crane_ref, dict(spec.fidelity), spec.n_modes)
        out, n = [(0, _rss_bytes())], 0
        with single_thread_blas():
            while n < max(marks):
                # the grid again if it has fewer workspace points (a chunk starts at each round)
                for j, point in enumerate(points[:max(marks) - n]):
                    with contextlib.suppress(Exception):
                        evaluate(point, j % DEFAULT_CHUNK_POINTS == 0)
                    n += 1
                    if n in marks:
                        out.append((n, _rss_bytes()))
        queue.put(out)
    except Exception as exc:  # noqa: BLE001 - reported by the parent
        queue.put(f"{type(exc).__name__}: {exc}")


def bench_rss(crane: str = "tj71f72", evaluator: str = "exudyn", fidelity: Mapping[str, Any] | None = None,
              marks: Sequence[int] = RSS_MARKS, n_extensions: int | None = None) -> dict:
    """Resident memory of a sweep worker's evaluator over a slice of ``max(marks)`` points, extrapolated.

    Runs the evaluator in a fresh (spawned) process, like a sweep worker, over the benchmark grid's workspace
    points and reads its resident set size after each of ``marks`` points. The growth per point is the slope
    from the first to the last mark; ``rss_at_target_mib`` = RSS at the last mark + slope x (the
    remaining points to ``RSS_TARGET_POINTS``), to be compared with 1 GiB.

    Returns
    -------
    dict
        ``rss_mib`` ([(points, RSS [MiB])], the first entry after the build), ``growth_kib_per_point`` [KiB],
        ``target_points`` and ``rss_at_target_mib`` [MiB].

    Raises
    ------
    RuntimeError
        If the child process fails.
    """
    marks = tuple(sorted({int(m) for m in marks if int(m) > 0}))
    ctx = mp.get_context("spawn")
    queue = ctx.Queue()
    p = ctx.Process(target=_rss_child, args=(crane, evaluator, dict(fidelity or {}), marks, n_extensions, queue))
    p.start()
    res = queue.get()
    p.join()
    if isinstance(res, str):
        raise RuntimeError(f"bench_rss: the evaluator process failed: {res}")
    mib = [(n, b / 2**20) for n, b in res]
    (n0, r0), (n1, r1) = mib[1], mib[-1]
    slope = (r1 - r0) / (n1 - n0) if n1 > n0 else 0.0
    return {"crane": crane, "evaluator": evaluator, "rss_mib": mib, "growth_kib_per_point": 1024.0 * slope,
            "target_points": RSS_TARGET_POINTS, "rss_at_target_mib": r1 + max(slope, 0.0) * (RSS_TARGET_POINTS - n1)}


# ------------------------------------------------------------------------------------- sweeps
def bench_sweep(crane: str = "tj71f72", n_points: int = 2000, workers: Sequence[int] = (1, 2),
                evaluator: str = "analytic", fidelity: Mapping[str, Any] | None = None,
                chunk_points: int = DEFAULT_CHUNK_POINTS, out_dir: str | Path | None = None,
                reference_iterations: int = 0, n_extensions: int | None = None,
                workload_points: int = 0) -> dict:
    """Time sweeps of about ``n_points`` points (a square-ish X x Y grid at 4 masses) for each worker count.

    With ``reference_iterations`` > 0 the machine's two-process reference (:func:`cpu_reference`) runs before
    and after the sweeps; ``reference_speedup`` is the mean of the two, ``parallel_efficiency`` the sweep's
    speed-up (most workers over 1) divided by it.

    Parameters
    ----------
    crane : str
        Crane variant.
    n_points : int
        Approximate grid size.
    workers : sequence of int
        Worker counts to time (1 = in-process).
    evaluator : str
        ``"analytic"`` or ``"exudyn"`` (or ``module:factory``).
    fidelity : mapping, optional
        Evaluator options.
    chunk_points : int
        Points per chunk.
    out_dir : path, optional
        Scratch directory (default: a temporary directory, removed afterwards).
    reference_iterations : int
        Iterations of the CPU reference (0: none).
    n_extensions : int, optional
        Extensions of the grid (default: 4 for a crane with an extension, else 1).
    workload_points : int
        Points of the workload reference (:func:`workload_reference`; 0: none), run after the sweeps.

    Returns
    -------
    dict
        ``{"crane", "evaluator", "n_points", "runs": [{"workers", "elapsed_s", "points_per_s", ...}]}``;
        ``elapsed_s`` [s] the whole sweep (worker start, warm-up, chunks, consolidation), ``warmup_s`` [s] its
        worker start and warm-up; ``points_per_s`` counts evaluated (not skipped) points over the evaluation
        wall time after the warm-up (the steady state, as both references are timed); ``scaling`` [-] its
        ratio most workers / 1, ``wall_scaling`` [-] the ratio of the whole sweeps' wall times; with the reference also ``reference`` (both runs), ``reference_speedup`` [-] and
        ``parallel_efficiency`` [-]; with the workload reference also ``workload_reference`` and
        ``engine_efficiency`` [-] (the sweep's speed-up over the workload's own).
    """
    spec = _bench_spec(crane, n_points, evaluator, fidelity, chunk_points, n_extensions)
    # process-wide one-offs of the parent are not charged to the runs: pyarrow's first table (~0.25 s)
    pa.Table.from_pydict({"x": [0.0]})
    n_par = max(workers)
    refs = [cpu_reference(reference_iterations, n_par)] if reference_iterations and n_par > 1 else []
    runs = []
    with tempfile.TemporaryDirectory() if out_dir is None else contextlib.nullcontext(out_dir) as tmp:
        for w in workers:
            r = run_sweep(spec, out_dir=Path(tmp) / f"w{w}", workers=w, restart=True)
            s = r.summary
            runs.append({"workers": w, "elapsed_s": s["elapsed_s"], "warmup_s": s.get("warmup_s"),
                         "points_per_s": s["points_per_s"],
                         "evaluated_points": s["evaluated_points"], "ok": s["ok"], "failed": s["failed"],
                         "skipped": s["skipped"]})
    if refs:
        refs.append(cpu_reference(reference_iterations, n_par))
    by_w = {r["workers"]: r["points_per_s"] for r in runs}
    scaling = by_w[n_par] / by_w[1] if 1 in by_w and n_par in by_w and by_w[1] else float("nan")
    wall = {r["workers"]: r["elapsed_s"] for r in runs}
    wall_scaling = wall[1] / wall[n_par] if 1 in wall and n_par in wall and wall[n_par] else float("nan")
    out = {"crane": crane, "evaluator": evaluator, "n_points": spec.grid.n_points, "chunk_points": chunk_points,
           "grid_shape": list(spec.grid.shape), "runs": runs, "scaling": scaling, "wall_scaling": wall_scaling}
    if refs:
        ref = float(np.mean([r["speedup"] for r in refs]))
        out.update({"reference": refs, "reference_speedup": ref, "parallel_efficiency": scaling / ref})
    if workload_points and n_par > 1:
        wl = workload_reference(spec, _workspace_points(spec, workload_points), n_par)
        out.update({"workload_reference": wl, "engine_efficiency": scaling / wl["speedup"]})
    return out
