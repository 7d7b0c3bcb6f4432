"""CLI: the ``freqmap bench`` group. ``bench runtime`` lives here; other areas add commands to ``bench_app``."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Annotated

import typer

from freqmap.cli._common import emit, print_table

bench_app = typer.Typer(name="bench", help="Benchmarks (print figures only).", no_args_is_help=True)


def _patu_map():
    from freqmap.fit import coeffs_from_fit, fit_surface, read_eigendata, sha256_file
    from freqmap.paths import REFERENCE_DIR
    from freqmap.runtime import FrequencyMap

    path = REFERENCE_DIR / "thesis_appendix_a.csv"
    res = fit_surface(read_eigendata(path), crane="patu655")
    return FrequencyMap.from_dict(coeffs_from_fit(res, source_sha256=sha256_file(path), source_name=path.name))


@bench_app.command("runtime")
def runtime_cmd(
    coeffs: Annotated[Path | None, typer.Option("--coeffs", help="Coefficient file; default: PATU 655 fit.")] = None,
    n_scalar: Annotated[int, typer.Option("--n-scalar", min=1)] = 200_000,
    n_vector: Annotated[int, typer.Option("--n-vector", min=1)] = 1_000_000,
    repeat: Annotated[int, typer.Option("--repeat", min=1)] = 5,
    as_json: Annotated[bool, typer.Option("--json")] = False,
) -> None:
    """Time the scalar and vectorised runtime evaluation of f1."""
    import numpy as np

    from freqmap.fit import load_coeffs
    from freqmap.runtime import FrequencyMap

    fm = FrequencyMap.from_dict(load_coeffs(coeffs)) if coeffs else _patu_map()
    (xl, xh), (yl, yh), (ml, mh) = (fm.box[k] for k in ("lift_stroke_m", "jib_stroke_m", "tip_mass_kg"))
    rng = np.random.default_rng(0)
    xs, ys, ms = rng.uniform(xl, xh, n_vector), rng.uniform(yl, yh, n_vector), rng.uniform(ml, mh, n_vector)
    f = fm.lowest_frequency_hz_scalar
    pts = list(zip(xs[:1000].tolist(), ys[:1000].tolist(), ms[:1000].tolist(), strict=True))
    best_s = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        for i in range(n_scalar):
            x, y, m = pts[i % 1000]
            f(x, y, m)
        best_s = min(best_s, (time.perf_counter() - t0) / n_scalar)
    fm.lowest_frequency_hz(xs, ys, ms)
    best_v = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fm.lowest_frequency_hz(xs, ys, ms)
        best_v = min(best_v, time.perf_counter() - t0)
    out = {
        "crane": fm.crane,
        "scalar_us_per_call": best_s * 1e6,
        "scalar_evals_per_s": 1.0 / best_s,
        "vector_n": n_vector,
        "vector_evals_per_s": n_vector / best_v,
    }
    out.update(_controller_bench(fm, repeat))
    emit(out, as_json, lambda: print_table("runtime benchmark (best of repeats)", list(out), [list(out.values())]))


def _controller_bench(fm, repeat: int, n: int = 20_000, sample_time_s: float = 0.001) -> dict:
    """Microseconds per adaptive-filter step and per full controller step (estimator + map + filters + damping)."""
    from freqmap.runtime import Controller, bench_filter_step
    from freqmap.variants import available_cranes, load_crane

    blocks = bench_filter_step(n=n, repeats=repeat, sample_time_s=sample_time_s)
    res = {k: v for k, v in blocks.items() if k.endswith("_us")}
    if fm.crane not in available_cranes():
        return res
    crane = load_crane(fm.crane)
    ctl = Controller(fm, crane, sample_time_s)
    x0 = sum(fm.box["lift_stroke_m"]) / 2
    y0 = sum(fm.box["jib_stroke_m"]) / 2
    p_a = 1.2e5 / crane.lift_cylinder.piston_area_m2
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        for k in range(n):
            ctl.step(1.0, 0.5, x0 + 1e-7 * k, y0, 0.0, p_a, 1e5)
        best = min(best, (time.perf_counter() - t0) / n)
    res["controller_step_us"] = best * 1e6
    return res


@bench_app.command("model")
def model_cmd(
    crane: Annotated[list[str] | None, typer.Option("--crane", help="Variant(s); default: all shipped.")] = None,
    n_points: Annotated[int, typer.Option("--n-points", min=1)] = 30,
    # = linearize.BENCH_REPEATS, not imported at module level: the CLI must start without loading Exudyn
    repeats: Annotated[int, typer.Option("--repeats", min=1, help="Passes over the points.")] = 5,
    as_json: Annotated[bool, typer.Option("--json")] = False,
) -> None:
    """Per variant: ms per operating point (re-pose + static + eigen) on one core, DOF, ratio to bare eigh.

    Best of --repeats passes (the median pass is shown too). Each pass is followed by its reference, the
    bare eigen solve on the same matrices; the ratio is the median over the passes of pass / reference.
    """
    from freqmap.model import bench_model
    from freqmap.variants import available_cranes

    rows = bench_model(crane or available_cranes(), n_points=n_points, repeats=repeats)
    emit({"model": rows}, as_json, lambda: print_table(
        f"model benchmark: best and median of {repeats} passes, ratio to the bare eigh: median "
        "(targets: <= 5 ms per point, ratio <= 3)",
        ["crane", "ms/point", "median", "DOF", "eigh ms", "ratio"],
        [(r["crane"], r["ms_per_point"], r["ms_per_point_median"], r["dof"], r["eigh_ms"], r["ratio"])
         for r in rows]))


@bench_app.command("sweep")
def sweep_cmd(
    crane: Annotated[str, typer.Option("--crane")] = "tj71f72",
    n_points: Annotated[int, typer.Option("--n-points", min=8)] = 400,
    evaluator: Annotated[str, typer.Option("--evaluator", help="exudyn | analytic | module:factory")] = "exudyn",
    chunk_points: Annotated[int, typer.Option("--chunk-points", min=1)] = 16,
    undamped: Annotated[bool, typer.Option("--undamped", help="exudyn evaluator without damping ratios")] = False,
    as_json: Annotated[bool, typer.Option("--json")] = False,
) -> None:
    """Points/s with 1 worker and with all cores; engine overhead against the bare evaluator.

    The bare figure is the same evaluator on the same points in a plain loop (no chunks, resets, workspace
    checks, processes, files); for the exudyn evaluator the model benchmark's undamped f1 path
    (``bench model``) is shown next to it, the difference being the evaluator's damping ratios and extra modes.
    """
    import os

    from freqmap.sweep import bench_evaluator, bench_sweep

    fidelity = {"damped": False} if (undamped and evaluator == "exudyn") else {}
    ncpu = os.cpu_count() or 1
    # the bare loop first: the process-wide one-off imports (scipy, Exudyn, pyarrow) are then charged to
    # neither figure; the sweeps still build their evaluators and (with >1 worker) start their processes
    bare = bench_evaluator(crane=crane, n_points=n_points, evaluator=evaluator, fidelity=fidelity)
    res = bench_sweep(crane=crane, n_points=n_points, workers=sorted({1, ncpu}), evaluator=evaluator,
                      chunk_points=chunk_points, fidelity=fidelity)
    runs = {r["workers"]: r for r in res["runs"]}
    one = runs[1]["points_per_s"]
    res["scaling"] = runs[ncpu]["points_per_s"] / one if ncpu in runs and one else float("nan")
    res["bare_ms_per_point"] = bare["ms_per_point"]
    res["engine_overhead"] = (1e3 / one) / bare["ms_per_point"] - 1.0
    extra = []
    if evaluator == "exudyn":
        from freqmap.model import bench_model

        res["model_ms_per_point"] = bench_model([crane], n_points=min(n_points, 60))[0]["ms_per_point"]
        extra = [("model f1 path", res["model_ms_per_point"], "ms/pt (bench model)", "", "", "")]
    emit(res, as_json, lambda: print_table(
        f"sweep benchmark: {crane}, {res['n_points']} grid points, evaluator {evaluator}"
        f"{' (undamped)' if fidelity else ''} (targets: overhead <= 10 %, scaling >= 1.8x on 2 cores)",
        ["workers", "points/s", "elapsed [s]", "ok", "failed", "skipped"],
        [(r["workers"], r["points_per_s"], r["elapsed_s"], r["ok"], r["failed"], r["skipped"])
         for r in res["runs"]]
        + [("scaling", res["scaling"], "", "", "", ""),
           ("engine overhead", res["engine_overhead"], f"bare {res['bare_ms_per_point']:.3g} ms/pt", "", "", "")]
        + extra))


def register(app: typer.Typer) -> None:
    """Add the ``bench`` group to the freqmap app."""
    app.add_typer(bench_app, name="bench")
