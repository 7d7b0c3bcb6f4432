"""CLI: the ``freqmap bench`` group. ``bench runtime`` lives here; other areas add commands to ``bench_app``."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Annotated

import typer

from freqmap.bench.runtime import bench_runtime
from freqmap.cli._common import JsonFlag, emit, print_table

__all__ = ["bench_app", "model_cmd", "register", "runtime_cmd", "sweep_cmd"]

# plain help like the main app: rich markup would drop the units in brackets
bench_app = typer.Typer(name="bench", help="Benchmarks (print figures only).", no_args_is_help=True,
                        rich_markup_mode=None)


@bench_app.command("runtime")
def runtime_cmd(
    coeffs: Annotated[Path | None, typer.Option("--coeffs", help="Coefficient file; default: PATU 655 fitted to "
                                                "the thesis's Appendix A.")] = None,
    n_scalar: Annotated[int, typer.Option("--n-scalar", min=1, help="Scalar f1 calls per timing run.")] = 200_000,
    n_vector: Annotated[int, typer.Option("--n-vector", min=1, help="Points of the vectorised f1 call.")] = 1_000_000,
    repeat: Annotated[int, typer.Option("--repeat", min=1, help="Timing runs; the best is shown.")] = 5,
    as_json: JsonFlag = False,
) -> None:
    """Time the scalar and vectorised runtime evaluation of f1, the filter blocks and a controller step."""
    out = bench_runtime(coeffs, n_scalar=n_scalar, n_vector=n_vector, repeat=repeat)
    emit(out, as_json, lambda: print_table("runtime benchmark (best of repeats)", list(out), [list(out.values())]))


@bench_app.command("model")
def model_cmd(
    crane: Annotated[list[str] | None, typer.Option("--crane", help="Variant to time (repeat for several); "
                                                    "default: all shipped.")] = None,
    n_points: Annotated[int, typer.Option("--n-points", min=1, help="Operating points per pass.")] = 30,
    # = linearize.BENCH_REPEATS, not imported at module level: the CLI must start without loading Exudyn
    repeats: Annotated[int, typer.Option("--repeats", min=1, help="Passes over the points.")] = 5,
    as_json: JsonFlag = False,
) -> None:
    """Per variant: ms per operating point (re-pose + static + eigen) on one core, DOF, ratio to bare eigh.

    Best of --repeats passes (the median pass is shown too). Each pass is followed by its reference, the
    bare eigen solve on the same matrices; the ratio is the median over the passes of pass / reference.
    """
    from freqmap.bench.model import bench_model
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
    crane: Annotated[str, typer.Option("--crane", help="Variant to sweep.")] = "tj71f72",
    n_points: Annotated[int, typer.Option("--n-points", min=8, help="About this many grid points (a square "
                                          "X x Y grid at 4 tip masses).")] = 400,
    evaluator: Annotated[str, typer.Option("--evaluator", help="Evaluator: exudyn, analytic or "
                                           "package.module:factory.")] = "exudyn",
    chunk_points: Annotated[int, typer.Option("--chunk-points", min=1, help="Grid points per chunk.")] = 16,
    undamped: Annotated[bool, typer.Option("--undamped", help="Exudyn evaluator without damping "
                                           "ratios.")] = False,
    as_json: JsonFlag = False,
) -> None:
    """Points/s with 1 worker and with all cores; engine overhead against the bare evaluator.

    The bare figure is the same evaluator on the same points in a plain loop (no chunks, resets, workspace
    checks, processes, files); for the exudyn evaluator the model benchmark's undamped f1 path
    (``bench model``) is shown next to it, the difference being the evaluator's damping ratios and extra modes.
    """
    from freqmap.bench.sweep import bench_evaluator, bench_sweep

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
        from freqmap.bench.model import bench_model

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
