"""Model benchmark behind ``freqmap bench model``: ms per operating point (re-pose + static + eigen).

Benchmarks import the model, never the reverse; tests check the report's shape, never its times.
"""

from __future__ import annotations

import time

import numpy as np
import scipy.linalg as sla

from freqmap.model import (
    CraneModel,
    Fidelity,
    OperatingPoint,
    linearize_model,
    modal_analysis,
    single_thread_blas,
    solve_static,
)
from freqmap.variants import load_crane

__all__ = ["BENCH_REPEATS", "bare_dense_eigh", "bench_model"]

#: Passes of :func:`bench_model` (and ``freqmap bench model --repeats``).
BENCH_REPEATS = 5


def bare_dense_eigh(K: np.ndarray, M: np.ndarray) -> None:
    """The fixed reference of the model benchmark: the dense ``scipy.linalg.eigh(K, M)`` (LAPACK sygvd, all
    eigenpairs), the solve the model path made before issue 15; independent of what the model path now uses."""
    sla.eigh(K, M, driver="gvd", check_finite=False)


def _random_points(crane, n_points: int, rng: np.random.Generator) -> list[OperatingPoint]:
    """``n_points`` uniform random operating points (zero extension) of ``crane``."""
    lx, hx = crane.lift_cylinder.stroke_range_m
    ly, hy = crane.jib_cylinder.stroke_range_m
    lm, hm = crane.tip.tip_mass_range_kg
    return [OperatingPoint(float(rng.uniform(lx, hx)), float(rng.uniform(ly, hy)), 0.0,
                           float(rng.uniform(lm, hm))) for _ in range(n_points)]


def bench_model(crane_names: list[str], n_points: int = 20, fidelity: Fidelity | None = None,
                seed: int = 0, repeats: int = BENCH_REPEATS) -> list[dict]:
    """Time re-pose + static + eigen per operating point on one core.

    Each variant's ``n_points`` random operating points are run in ``repeats`` passes (each re-poses
    through all of them). Each pass is followed at once by its reference: the bare dense eigen solve of the
    same reduced M, K (:func:`bare_dense_eigh`, the dense solve of all eigenpairs), once on every point's
    matrices, and the same points with damping ratios. The ratio of a
    pass is its time over its reference's, both measured within ~0.1 s, so a slow phase of a shared machine
    (seconds long here) moves both; ``ratio`` is the median over the passes. ``ms_per_point`` is the best
    pass (like :mod:`timeit`: noise only adds time), ``eigh_ms`` the reference of that pass.

    Returns
    -------
    list of dict
        Per variant: ``ms_per_point`` [ms], ``ms_per_point_median`` [ms], ``dof`` (after constraint
        projection), ``n_ode2``, ``eigh_ms`` [ms], ``ratio`` [-], ``ratios`` (per pass) and, for reference,
        ``eigh_in_loop_ms`` [ms] (median of that call's time inside the timed passes, where it runs after
        Exudyn's work with colder caches; it is part of ms_per_point), ``damped_ms_per_point`` [ms] (best
        pass with damping ratios) and ``damped_ratio`` [-] (median of damped / undamped pass).
    """
    rows = []
    rng = np.random.default_rng(seed)
    for name in crane_names:
        crane = load_crane(name)
        pts = _random_points(crane, n_points, rng)
        model = CraneModel(crane, fidelity, pts[0])
        linearize_model(model, damped=False)  # warm-up
        passes, bare, damped, t_in, last, st = [], [], [], [], None, None
        with single_thread_blas():
            for _ in range(max(1, repeats)):
                mats = []
                t0 = time.perf_counter()
                for p in pts:
                    model.set_point(p)
                    st = solve_static(model)
                    last = modal_analysis(model, n_modes=6, damped=False, all_shares=False)
                    t_in.append(last["t_eigh_s"])
                    mats.append((last["Kr"], last["Mr"]))
                passes.append((time.perf_counter() - t0) / n_points)
                t1 = time.perf_counter()
                for Kr, Mr in mats:
                    bare_dense_eigh(Kr, Mr)
                bare.append((time.perf_counter() - t1) / n_points)
                t2 = time.perf_counter()
                for p in pts:  # the same points with damping ratios (the sweep evaluator's extra work)
                    model.set_point(p)
                    solve_static(model)
                    modal_analysis(model, n_modes=6, damped=True, all_shares=False)
                damped.append((time.perf_counter() - t2) / n_points)
        ratios = [a / b for a, b in zip(passes, bare, strict=True)]
        k = int(np.argmin(passes))
        rows.append({"crane": name, "n_points": n_points, "repeats": len(passes), "ms_per_point": 1e3 * passes[k],
                     "ms_per_point_median": 1e3 * float(np.median(passes)), "dof": int(last["Mr"].shape[0]),
                     "n_ode2": int(last["n_ode2"]), "eigh_ms": 1e3 * bare[k], "ratio": float(np.median(ratios)),
                     "ratios": ratios, "eigh_in_loop_ms": 1e3 * float(np.median(t_in)),
                     "static_path_last": st.path, "damped_ms_per_point": 1e3 * min(damped),
                     "damped_ratio": float(np.median([d / a for d, a in zip(damped, passes, strict=True)]))})
    return rows
