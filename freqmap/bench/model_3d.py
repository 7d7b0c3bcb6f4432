"""3D model benchmark behind ``freqmap bench model --model 3d``: ms per operating point (re-pose or build +
static + tangent + both families' eigen solves) and its ratio to the bare dense eigen solve of the same
matrices.

Tests check the report's shape, never its times.
"""

from __future__ import annotations

import statistics
import time

import numpy as np

from freqmap.bench.model import BENCH_REPEATS, _random_points, bare_dense_eigh
from freqmap.model import Fidelity, SpatialCraneModel, linearize_spatial, single_thread_blas
from freqmap.model.spatial.modes import spatial_matrices
from freqmap.variants import load_crane

__all__ = ["bench_model_3d"]


def _reduced(model: SpatialCraneModel) -> tuple[np.ndarray, np.ndarray]:
    """Reduced K, M of the model's current (static) state."""
    M, K, N = spatial_matrices(model)
    return N @ K @ N.T, N @ M @ N.T


def bench_model_3d(crane_names: list[str], n_points: int = 10, fidelity: Fidelity | None = None, seed: int = 0,
                   repeats: int = BENCH_REPEATS) -> list[dict]:
    """Time the 3D model per operating point on one core.

    Each pass runs ``n_points`` random points (zero extension, slew angle 0) through one model (built before
    the pass), as a sweep's evaluator does (:meth:`SpatialCraneModel.set_point`: a re-pose of a kept system
    where the mesh fits, else a build: ``builds_per_pass``, 1-2 of 10 random points on the calibrated TJ71F72,
    TJ71F100 and PATU 655; a sweep's inner loop over the tip mass re-poses), then the statics, the hybrid tangent, the two block eigen solves
    and the labels (:func:`freqmap.model.linearize_spatial`, two modes). Its reference, run right after the
    pass: the bare dense eigen solve of all eigenpairs of each point's full reduced K, M
    (:func:`bare_dense_eigh`, the planar benchmark's reference). ``ratio`` is the median over passes of pass
    time / reference time, ``ms_per_point`` the best pass; the parts are medians over all points.

    Returns
    -------
    list of dict
        Per variant: ``ms_per_point``, ``ms_per_point_median``, ``eigh_ms`` [ms], ``ratio`` [-], ``dof`` (and
        per family), ``set_point_ms`` (re-pose or build), ``static_ms``, ``tangent_ms`` (M, K, nullspace),
        ``block_eigh_ms`` [ms], ``builds_per_pass`` [-], ``f_vertical_hz`` and ``f_lateral_hz`` of the last
        point.
    """
    rows = []
    for name in crane_names:
        crane = load_crane(name)
        pts = _random_points(crane, n_points, np.random.default_rng(seed))
        passes, refs, parts = [], [], {"time_set_point_s": [], "time_static_s": [], "time_matrices_s": [],
                                       "time_eigh_s": []}
        r, builds = None, 0
        with single_thread_blas():
            for _ in range(repeats):
                mats = []
                m = SpatialCraneModel(crane, fidelity)  # built at mid stroke, not timed (a sweep builds once)
                n0 = m.n_builds
                t0 = time.perf_counter()
                for p in pts:
                    ts = time.perf_counter()
                    m.set_point(p)
                    parts["time_set_point_s"].append(time.perf_counter() - ts)
                    r = linearize_spatial(m, n_modes=2)
                    tm = time.perf_counter()
                    mats.append(_reduced(m))  # the reference's matrices (not timed)
                    t0 += time.perf_counter() - tm
                    for k in parts:
                        if k in r.diagnostics:
                            parts[k].append(r.diagnostics[k])
                passes.append((time.perf_counter() - t0) / len(pts))
                builds = m.n_builds - n0
                t1 = time.perf_counter()
                for K, M in mats:
                    bare_dense_eigh(K, M)
                refs.append((time.perf_counter() - t1) / len(pts))
        best = int(np.argmin(passes))
        rows.append({"crane": name, "ms_per_point": 1e3 * passes[best],
                     "ms_per_point_median": 1e3 * statistics.median(passes), "eigh_ms": 1e3 * refs[best],
                     "ratio": statistics.median(p / q for p, q in zip(passes, refs, strict=True)),
                     "dof": r.diagnostics["n_dof"], "dof_vertical": r.diagnostics["n_dof_vertical"],
                     "dof_lateral": r.diagnostics["n_dof_lateral"],
                     "set_point_ms": 1e3 * statistics.median(parts["time_set_point_s"]),
                     "static_ms": 1e3 * statistics.median(parts["time_static_s"]),
                     "tangent_ms": 1e3 * statistics.median(parts["time_matrices_s"]),
                     "block_eigh_ms": 1e3 * statistics.median(parts["time_eigh_s"]), "builds_per_pass": builds,
                     "f_vertical_hz": r.f_vertical_hz, "f_lateral_hz": r.f_lateral_hz})
    return rows
