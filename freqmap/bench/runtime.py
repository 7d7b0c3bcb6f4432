"""Benchmarks of the runtime side behind ``freqmap bench runtime``: microseconds per sample, evaluations per second.

Three figures a controls engineer sizes a controller task with: the frequency map (scalar per sample and
vectorised offline), each per-sample filter block, and a whole :meth:`freqmap.runtime.Controller.step`
(payload estimate + map + two adaptive filters + damping). Every figure is the best of ``repeat`` timing
runs; the Python call and loop overhead (about 0.05-0.1 us per call) is included, not subtracted.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np

from freqmap._checks import check_sample_time
from freqmap._io import sha256_file
from freqmap.errors import ValidationError
from freqmap.fit import coeffs_from_fit, fit_surface, load_coeffs, read_eigendata
from freqmap.paths import REFERENCE_DIR
from freqmap.runtime import (
    RAMP_TIME_NORMAL_S,
    REALISATIONS,
    AdaptiveLowPass2,
    Controller,
    FirstOrderLowPass,
    FrequencyMap,
    HighPass2,
    RampLimiter,
    RunningAverage,
    SemiActiveDamper,
    VibrationHold,
)
from freqmap.variants import available_cranes, load_crane

__all__ = ["bench_filter_step", "bench_frequency_map", "bench_controller", "bench_runtime", "patu655_map"]

#: Reference eigendata the default map is fitted to (the thesis's Appendix A).
APPENDIX_A = REFERENCE_DIR / "thesis_appendix_a.csv"


def _time_us(fn, args_list, repeats: int) -> float:
    """Best of ``repeats`` loops of ``fn(*args)`` over ``args_list``, in microseconds per call."""
    best = math.inf
    n = len(args_list)
    for _ in range(repeats):
        t0 = time.perf_counter()
        for args in args_list:
            fn(*args)
        best = min(best, time.perf_counter() - t0)
    return best / n * 1e6


def bench_filter_step(n: int = 20000, repeats: int = 3, sample_time_s: float = 0.001) -> dict:
    """Micro-benchmark of the per-sample ``step()`` methods.

    Parameters
    ----------
    n : int, default 20000
        Steps per timing run.
    repeats : int, default 3
        Timing runs per object; the best is reported.
    sample_time_s : float, default 0.001
        Sample time used to build the objects [s].

    Returns
    -------
    dict
        ``{"n": n, "repeats": repeats, "sample_time_s": h, "<object>_us": microseconds per step, ...}``.
        The argument tuples are built beforehand; the loop overhead is not subtracted.
    """
    if int(n) < 1:
        raise ValidationError(f"n must be >= 1, got {n!r}")
    n = int(n)
    h = check_sample_time(sample_time_s)
    rng = np.random.default_rng(0)
    cmd = rng.uniform(-10.0, 10.0, n).tolist()
    f1 = np.repeat(rng.choice([1.0, 4.7], size=n // 50 + 1), 50)[:n].tolist()  # f1 jumps every 50 samples
    pairs = list(zip(cmd, f1, strict=True))
    singles = [(c,) for c in cmd]
    res: dict = {"n": n, "repeats": repeats, "sample_time_s": h}
    for name in REALISATIONS:
        flt = AdaptiveLowPass2(h, realisation=name)
        res[f"adaptive_lowpass2_{name}_us"] = _time_us(flt.step, pairs, repeats)
    res["first_order_lowpass_us"] = _time_us(FirstOrderLowPass(h).step, pairs, repeats)
    res["ramp_limiter_us"] = _time_us(RampLimiter(h, RAMP_TIME_NORMAL_S).step, singles, repeats)
    res["highpass2_us"] = _time_us(HighPass2(h, 0.5).step, singles, repeats)
    damper = SemiActiveDamper(h, piston_area_m2=7.854e-3, rod_side_area_m2=5.391e-3)  # PATU 655 lift cylinder
    stroke = (0.2 + 0.01 * np.sin(np.arange(n) * h * 2 * np.pi)).tolist()
    pa = (8e6 + 1e6 * rng.standard_normal(n)).tolist()
    pb = (1e6 + 1e5 * rng.standard_normal(n)).tolist()
    dargs = [(c * 0.3, s, a, b) for c, s, a, b in zip(cmd, stroke, pa, pb, strict=True)]
    res["semi_active_damper_us"] = _time_us(damper.step, dargs, repeats)
    mass = (200.0 + 50.0 * rng.standard_normal(n)).tolist()
    res["running_average_us"] = _time_us(RunningAverage(1000, 200.0).step, [(m,) for m in mass], repeats)
    force = (5e4 + 3e4 * rng.standard_normal(n)).tolist()
    res["vibration_hold_us"] = _time_us(VibrationHold(h).step, list(zip(mass, force, strict=True)), repeats)
    return res


def patu655_map() -> FrequencyMap:
    """The PATU 655 map fitted to the thesis's Appendix A with the default options (the benchmark's default)."""
    res = fit_surface(read_eigendata(APPENDIX_A), crane="patu655")
    return FrequencyMap.from_dict(
        coeffs_from_fit(res, source_sha256=sha256_file(APPENDIX_A), source_name=APPENDIX_A.name)
    )


def bench_frequency_map(fm: FrequencyMap, n_scalar: int = 200_000, n_vector: int = 1_000_000,
                        repeat: int = 5) -> dict:
    """Evaluations of f1 per second: scalar (one sample, plain floats) and vectorised (numpy arrays).

    Parameters
    ----------
    fm : FrequencyMap
        The map to evaluate.
    n_scalar : int, default 200000
        Scalar calls per timing run (cycling through 1,000 random points of the box).
    n_vector : int, default 1000000
        Points of the one vectorised call.
    repeat : int, default 5
        Timing runs; the best is reported.

    Returns
    -------
    dict
        ``crane``, ``scalar_us_per_call`` [us], ``scalar_evals_per_s`` [1/s], ``vector_n``,
        ``vector_evals_per_s`` [1/s].
    """
    (xl, xh), (yl, yh), (ml, mh) = (fm.box[k] for k in ("lift_stroke_m", "jib_stroke_m", "tip_mass_kg"))
    rng = np.random.default_rng(0)
    xs, ys, ms = rng.uniform(xl, xh, n_vector), rng.uniform(yl, yh, n_vector), rng.uniform(ml, mh, n_vector)
    f = fm.lowest_frequency_hz_scalar
    pts = list(zip(xs[:1000].tolist(), ys[:1000].tolist(), ms[:1000].tolist(), strict=True))
    best_s = math.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        for i in range(n_scalar):
            x, y, m = pts[i % 1000]
            f(x, y, m)
        best_s = min(best_s, (time.perf_counter() - t0) / n_scalar)
    fm.lowest_frequency_hz(xs, ys, ms)  # warm-up call, not timed
    best_v = math.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        fm.lowest_frequency_hz(xs, ys, ms)
        best_v = min(best_v, time.perf_counter() - t0)
    return {
        "crane": fm.crane,
        "scalar_us_per_call": best_s * 1e6,
        "scalar_evals_per_s": 1.0 / best_s,
        "vector_n": n_vector,
        "vector_evals_per_s": n_vector / best_v,
    }


def bench_controller(fm: FrequencyMap, repeat: int = 5, n: int = 20_000, sample_time_s: float = 0.001) -> dict:
    """Microseconds per filter block and per full controller step (estimator + map + filters + damping).

    Parameters
    ----------
    fm : FrequencyMap
        The map; the full controller step is timed only if ``fm.crane`` is a shipped variant.
    repeat : int, default 5
        Timing runs; the best is reported.
    n : int, default 20000
        Steps per timing run.
    sample_time_s : float, default 0.001
        Controller sample time [s].

    Returns
    -------
    dict
        The ``*_us`` figures of :func:`bench_filter_step` and ``controller_step_us`` [us].
    """
    blocks = bench_filter_step(n=n, repeats=repeat, sample_time_s=sample_time_s)
    res = {k: v for k, v in blocks.items() if k.endswith("_us")}
    if fm.crane not in available_cranes():
        return res
    crane = load_crane(fm.crane)
    ctl = Controller(fm, crane, sample_time_s, damping=True)  # the full per-sample path
    x0 = sum(fm.box["lift_stroke_m"]) / 2
    y0 = sum(fm.box["jib_stroke_m"]) / 2
    p_a = 1.2e5 / crane.lift_cylinder.piston_area_m2  # piston pressure of a 120 kN load [Pa]
    best = math.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        for k in range(n):
            ctl.step(1.0, 0.5, x0 + 1e-7 * k, y0, 0.0, p_a, 1e5)
        best = min(best, (time.perf_counter() - t0) / n)
    res["controller_step_us"] = best * 1e6
    return res


def bench_runtime(coeffs: str | Path | None = None, n_scalar: int = 200_000, n_vector: int = 1_000_000,
                  repeat: int = 5) -> dict:
    """Everything ``freqmap bench runtime`` prints: :func:`bench_frequency_map` and :func:`bench_controller`.

    Parameters
    ----------
    coeffs : str or Path, optional
        Coefficient file (validated with :func:`freqmap.fit.load_coeffs`); default: :func:`patu655_map`.
    n_scalar, n_vector, repeat : int
        See :func:`bench_frequency_map`.

    Returns
    -------
    dict
        One flat dict of figures.
    """
    fm = FrequencyMap.from_dict(load_coeffs(coeffs)) if coeffs else patu655_map()
    out = bench_frequency_map(fm, n_scalar=n_scalar, n_vector=n_vector, repeat=repeat)
    out.update(bench_controller(fm, repeat))
    return out
