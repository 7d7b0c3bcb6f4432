"""CLI: the ``freqmap bench`` group. ``bench runtime`` lives here; other areas add commands to ``bench_app``."""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Annotated, Literal

from freqmap.cli._common import JsonFlag, aliased, emit, print_table
from freqmap.cli._typer import typer

__all__ = ["bench_app", "map_cmd", "model_cmd", "payload_cmd", "register", "runtime_cmd", "simulate_cmd",
           "sweep_cmd"]

# plain help like the main app: rich markup would drop the units in brackets
bench_app = typer.Typer(name="bench", help="Benchmarks (print figures only).", no_args_is_help=True,
                        rich_markup_mode=None)


@bench_app.command("runtime")
def runtime_cmd(
    coeffs: Annotated[Path | None, typer.Option("--coeffs", help="Coefficient file; default: PATU 655 fitted to "
                                                "the thesis's Appendix A.")] = None,
    n_scalar: Annotated[int, typer.Option("--n-scalar", min=1, help="Scalar f1 calls per timing run.")] = 200_000,
    n_vector: Annotated[int, typer.Option("--n-vector", min=1, help="Points of the vectorised f1 call.")] = 1_000_000,
    repeat: Annotated[int, typer.Option("--repeats", min=1, help="Timing runs; the best is shown.")] = 5,
    as_json: JsonFlag = False,
    old_repeat: Annotated[int | None, typer.Option("--repeat", min=1, hidden=True, help="Deprecated: "
                                                   "--repeats.")] = None,
) -> None:
    """Time the scalar and vectorised runtime evaluation of f1, the filter blocks and a controller step."""
    from freqmap.bench.runtime import bench_runtime

    repeat = aliased(repeat, old_repeat, "--repeat", "--repeats", default=5)
    out = bench_runtime(coeffs, n_scalar=n_scalar, n_vector=n_vector, repeat=repeat)
    emit(out, as_json, lambda: print_table("runtime benchmark (best of repeats)", list(out), [list(out.values())]))


@bench_app.command("startup")
def startup_cmd(
    repeats: Annotated[int, typer.Option("--repeats", min=1, help="Runs of each command (fresh processes, "
                                         "interleaved); the median is shown.")] = 7,
    as_json: JsonFlag = False,
) -> None:
    """Start-up time of `freqmap --version` and `freqmap --help` next to a bare `python -c "import numpy"`.

    Target (issue 27): within 0.3 s of the numpy import. The three run interleaved, so the ratios are
    comparable on a loaded host; the seconds are that host's.
    """
    from freqmap.bench.startup import bench_startup

    out = bench_startup(repeats)
    emit(out, as_json, lambda: print_table(
        f"start-up: median of {repeats} fresh processes each (target: within {out['target_s']:g} s of the numpy "
        "import)", ["command", "median [s]", "over numpy [s]", "ratio to numpy", "within target"],
        [("python -c 'import numpy'", out["numpy_import_s"], 0.0, 1.0, ""),
         ("freqmap --version", out["version_s"], out["version_over_numpy_s"], out["version_ratio"],
          out["version_within_target"]),
         ("freqmap --help", out["help_s"], out["help_over_numpy_s"], out["help_ratio"], out["help_within_target"])],
        vertical=False))


@bench_app.command("model")
def model_cmd(
    crane: Annotated[list[str] | None, typer.Option("--crane", help="Variant to time (repeat for several); "
                                                    "default: all shipped.")] = None,
    n_points: Annotated[int, typer.Option("--n-points", min=1, help="Operating points per pass.")] = 30,
    # = linearize.BENCH_REPEATS, not imported at module level: the CLI must start without loading Exudyn
    repeats: Annotated[int, typer.Option("--repeats", min=1, help="Passes over the points.")] = 5,
    model_dim: Annotated[Literal["planar", "3d"], typer.Option("--model", help="planar or 3d (the 3D model: "
                                                               "build + static + tangent + both "
                                                               "families).")] = "planar",
    as_json: JsonFlag = False,
) -> None:
    """Per variant: ms per operating point (re-pose + static + eigen) on one core, DOF, ratio to bare eigh.

    Best of --repeats passes (the median pass is shown too). Each pass is followed by its reference, the
    bare eigen solve on the same matrices; the ratio is the median over the passes of pass / reference.
    """
    from freqmap.bench.model import bench_model
    from freqmap.variants import available_cranes

    if model_dim != "planar":
        return _bench_model_3d(crane or available_cranes(), n_points, repeats, model_dim, as_json)
    rows = bench_model(crane or available_cranes(), n_points=n_points, repeats=repeats)
    emit({"model": rows}, as_json, lambda: print_table(
        f"model benchmark: best and median of {repeats} passes, ratio to the bare eigh: median "
        "(issue 15 target: ratio <= 2.0)",
        ["crane", "ms/point", "median", "DOF", "eigh ms", "ratio"],
        [(r["crane"], r["ms_per_point"], r["ms_per_point_median"], r["dof"], r["eigh_ms"], r["ratio"])
         for r in rows]))


def _bench_model_3d(cranes: list[str], n_points: int, repeats: int, model_dim: str, as_json: bool) -> None:
    """``bench model --model 3d`` (freqmap.bench.model_3d)."""
    from freqmap.bench.model_3d import bench_model_3d
    from freqmap.errors import ValidationError

    if model_dim != "3d":
        raise ValidationError(f"--model {model_dim!r}: allowed values are ['planar', '3d']")
    rows = bench_model_3d(cranes, n_points=n_points, repeats=repeats)
    emit({"model_3d": rows}, as_json, lambda: print_table(
        f"3D model benchmark: best and median of {repeats} passes, ratio to the bare eigh of the full reduced "
        "matrices: median", ["crane", "ms/point", "median", "DOF", "eigh ms", "ratio", "set_point ms", "static ms",
                             "tangent ms", "block eigh ms", "builds per pass"],
        [(r["crane"], r["ms_per_point"], r["ms_per_point_median"], r["dof"], r["eigh_ms"], r["ratio"],
          r.get("set_point_ms"), r["static_ms"], r["tangent_ms"], r["block_eigh_ms"], r.get("builds_per_pass"))
         for r in rows]))


@bench_app.command("sweep")
def sweep_cmd(
    crane: Annotated[str, typer.Option("--crane", help="Variant to sweep.")] = "tj71f72",
    # 1600: the 2-worker sweep lasts ~2 s; at 400 points it lasted 0.5 s, where one host hiccup or the last
    # chunk running alone moved the efficiency by 5 % (0.86-0.94 over runs of the same code)
    n_points: Annotated[int, typer.Option("--n-points", min=8, help="About this many grid points (a square "
                                          "X x Y grid at 4 tip masses and --extensions extensions).")] = 1600,
    evaluator: Annotated[str, typer.Option("--evaluator", help="Evaluator: exudyn, analytic or "
                                           "package.module:factory.")] = "exudyn",
    chunk_points: Annotated[int, typer.Option("--chunk-points", min=1, help="Grid points per chunk.")] = 16,
    undamped: Annotated[bool, typer.Option("--undamped", help="Exudyn evaluator without damping "
                                           "ratios.")] = False,
    workers: Annotated[list[int] | None, typer.Option("--workers", min=1, help="Worker counts to time "
                                                      "(repeat); default: 1 and all cores.")] = None,
    extensions: Annotated[int | None, typer.Option("--extensions", min=1, help="Extensions from 0 to the "
                                                   "largest (crane with an extension); default 4.")] = None,
    bare_points: Annotated[int, typer.Option("--bare-points", min=0, help="Points of the bare evaluator and "
                                             "model-path loops (0: skip them).")] = 200,
    repeats: Annotated[int, typer.Option("--repeats", min=1, help="Passes of the bare loops.")] = 3,
    rss_points: Annotated[int, typer.Option("--rss-points", min=0, help="Points of the resident-memory slice "
                                            "(RSS after 200, 500 and this many; 0: skip).")] = 1000,
    no_reference: Annotated[bool, typer.Option("--no-reference", help="Skip the two-process CPU reference "
                                               "(run before and after the sweeps).")] = False,
    as_json: JsonFlag = False,
) -> None:
    """Points/s per worker count, parallel speed-up against the machine's own two-process reference (a CPU loop)
    and against the evaluator's own (the same points in two plain processes, no sweep engine), engine
    overhead against the bare evaluator, the evaluator against the model path on the same points, and the
    evaluator's resident memory over a slice, extrapolated to 100,000 points.

    The bare figure is the same evaluator on the same points in a plain loop (no chunks, resets, workspace
    checks, processes, files); for the exudyn evaluator each pass is followed by the model path on the same
    points with the same number of solved modes, without and with damping ratios.
    """
    from freqmap.bench.sweep import REFERENCE_ITERATIONS, bench_evaluator, bench_rss, bench_sweep

    fidelity = {"damped": False} if (undamped and evaluator == "exudyn") else {}
    ncpu = os.cpu_count() or 1
    # the bare loop first: the process-wide one-off imports (scipy, Exudyn, pyarrow) are then charged to
    # neither figure; the sweeps still build their evaluators and (with >1 worker) start their processes
    bare = bench_evaluator(crane=crane, n_points=n_points, evaluator=evaluator, fidelity=fidelity,
                           max_points=bare_points, repeats=repeats, n_extensions=extensions) if bare_points else None
    res = bench_sweep(crane=crane, n_points=n_points, workers=sorted(set(workers or (1, ncpu))),
                      evaluator=evaluator, chunk_points=chunk_points, fidelity=fidelity, n_extensions=extensions,
                      reference_iterations=0 if no_reference else REFERENCE_ITERATIONS,
                      workload_points=0 if no_reference else n_points)
    one = next((r["points_per_s"] for r in res["runs"] if r["workers"] == 1), None)
    if bare is not None:
        res["bare"] = bare
        res["engine_overhead"] = (1e3 / one) / bare["ms_per_point"] - 1.0 if one else float("nan")
    if rss_points and evaluator == "exudyn":
        res["rss"] = bench_rss(crane, evaluator, fidelity, marks=sorted({min(200, rss_points),
                                                                          min(500, rss_points), rss_points}),
                               n_extensions=extensions)
    emit(res, as_json, lambda: _print_sweep(res, evaluator, bool(fidelity)))


def _print_sweep(res: dict, evaluator: str, undamped: bool) -> None:
    """The human tables of ``bench sweep``."""
    rows = [(r["workers"], r["points_per_s"], r["elapsed_s"], r["ok"], r["failed"], r["skipped"])
            for r in res["runs"]]
    rows.append(("speed-up", res["scaling"], "steady state (after each worker's warm-up point)", "", "", ""))
    rows.append(("wall speed-up", res.get("wall_scaling"), "whole sweeps: start, warm-up, chunks, consolidation",
                 "", "", ""))
    if "reference_speedup" in res:
        ref = res["reference"]
        rows.append(("reference", res["reference_speedup"], "2-process CPU loop, before/after "
                     + "/".join(f"{r['speedup']:.2f}" for r in ref), f"{ref[0]['alone_s']:.2f} s alone", "", ""))
        rows.append(("efficiency", res["parallel_efficiency"], "speed-up / reference", "", "", ""))
    if "workload_reference" in res:
        wl = res["workload_reference"]
        rows.append(("workload ref", wl["speedup"], f"the evaluator alone vs {wl['processes']} side by side, "
                     f"{wl['n_points']} points, no engine", f"{wl['alone_s']:.2f} s alone", "", ""))
        rows.append(("engine eff.", res["engine_efficiency"], "speed-up / workload ref", "", "", ""))
    bare = res.get("bare")
    if bare is not None:
        rows.append(("engine overhead", res["engine_overhead"], f"bare {bare['ms_per_point']:.3g} ms/pt", "", "", ""))
    if bare is not None and "model_ms_per_point" in bare:
        rows.append(("model path", bare["model_ms_per_point"], f"ms/pt, {bare['n_modes_solved']} modes, same "
                     f"{bare['n_points']} points", "", "", ""))
        rows.append(("model damped", bare["model_damped_ms_per_point"], "ms/pt, with damping ratios", "", "", ""))
        rows.append(("evaluator/model", bare["evaluator_over_model"], "same points, median of passes", "", "", ""))
        rows.append(("damped/undamped", bare["damped_over_undamped"], "model path", "", "", ""))
    print_table(f"sweep benchmark: {res['crane']}, {res['n_points']} grid points {tuple(res['grid_shape'])}, "
                f"evaluator {evaluator}{' (undamped)' if undamped else ''} (targets: overhead <= 10 %, "
                "efficiency >= 0.9, evaluator/model <= 1.3)",
                ["workers", "points/s", "elapsed [s]", "ok", "failed", "skipped"], rows)
    rss = res.get("rss")
    if rss is not None:
        print_table(f"resident memory of the {rss['evaluator']} evaluator in one process (target: < 1 GiB at "
                    f"{rss['target_points']} points)", ["points", "RSS [MiB]"],
                    [(n, r) for n, r in rss["rss_mib"]]
                    + [("growth [KiB/pt]", rss["growth_kib_per_point"]),
                       (f"at {rss['target_points']} (extrapolated)", rss["rss_at_target_mib"])])


@bench_app.command("simulate")
def simulate_cmd(
    crane: Annotated[str, typer.Option("--crane", help="Variant (needs a [valves] section).")] = "tj71f72-calibrated",
    controller: Annotated[str, typer.Option("--controller", help="Controller in the loop (raw, ramp0.4, af25, "
                                            "af25+sa1, ...).")] = "af25+sa1",
    duration: Annotated[float, typer.Option("--duration", min=0.5, max=600.0, help="Simulated time [s].")] = 10.0,
    sample_time: Annotated[float, typer.Option("--sample-time", help="Controller sample time [s].")] = 0.01,
    step: Annotated[float, typer.Option("--step", help="Integration step [s].")] = 0.002,
    repeats: Annotated[int, typer.Option("--repeats", min=1, help="Timing runs; the best is shown.")] = 3,
    as_json: JsonFlag = False,
) -> None:
    """Real-time factor of the crane in time with a controller in the loop (one core; target >= 5x).

    The thesis's step test on the variant (lift 0.25 m, jib 0.4 m, 425 kg, an 8 V lift step); the model
    build and statics are in the time. Wall and CPU time are both shown (best of --repeats).
    """
    from freqmap.bench.simulate import bench_simulate

    out = bench_simulate(crane, controller, duration, sample_time, step, repeats)
    emit(out, as_json, lambda: print_table(
        f"simulate benchmark: {out['crane']}, {out['controller']}, {out['simulated_s']:g} s simulated "
        f"(target: real-time factor >= {out['target']:g} on one core)",
        ["real-time factor (wall)", "real-time factor (CPU)", "step [s]", "sample time [s]", "steps",
         "us/step (CPU)", "elapsed [s]"],
        [(out["real_time_factor"], out["real_time_factor_cpu"], out["step_s"], out["sample_time_s"], out["steps"],
          out["us_per_step"], out["elapsed_s"])], vertical=True))


@bench_app.command("payload")
def payload_cmd(
    crane: Annotated[str, typer.Option("--crane", help="Variant (needs a [valves] section).")] = "tj71f72-calibrated",
    estimator: Annotated[str, typer.Option("--estimator", help="'motion' (the default estimator) or 'thesis' "
                                           "(eq. 3.54, Figure 4.9, eq. 4.1-4.2).")] = "motion",
    quick: Annotated[bool, typer.Option("--quick", help="One pose, two masses, three motions (seconds, for "
                                        "tests).")] = False,
    as_json: JsonFlag = False,
) -> None:
    """The payload estimate against the time-domain crane's true tip mass over poses, masses and motions.

    Each case is a run of the time-domain crane with raw valve commands; its sensors get realistic errors
    (pressure noise 0.25 % of 40 MPa, strokes quantised to 0.1 mm) and drive the estimator sample by sample.
    Figures in % of full scale (the variant's tip-mass range) from 1 s after each onset or load change.
    """
    from freqmap.bench.payload import bench_payload, grouped, target_rows

    def progress(label: str, i: int, n: int) -> None:
        print(f"[{i}/{n}] {label}", file=sys.stderr, flush=True)

    out = bench_payload(crane, estimator=estimator, quick=quick, progress=progress)
    emit(out, as_json, lambda: _print_payload(out, grouped, target_rows))


def _print_payload(out: dict, grouped, target_rows) -> None:
    """The human tables of ``bench payload``."""
    cols = ["p95 [% FS]", "max [% FS]", "max [% reading]", "standstill [% FS]", "settle [s]", "cases"]
    for key, title in (("motion", "by motion"), ("tip_mass_kg", "by true tip mass [kg] (loading cycles: loaded)")):
        print_table(f"payload benchmark {out['crane']}, estimator {out['estimator']}: {title}", [key, *cols],
                    [(g[key], g["p95_fs_pct"], g["max_fs_pct"], g["max_reading_pct"], g["standstill_fs_pct"],
                      g["settle_s"], g["n_cases"]) for g in grouped(out["rows"], key)])
    s = out["summary"]
    print_table(f"payload benchmark: whole table, {s['n_cases']} cases, {s['n_samples']} samples in motion, full "
                f"scale {out['full_scale_kg']:g} kg, {out['elapsed_s']:.0f} s (issue 25 targets)",
                ["figure", "measured", "target", "verdict"], target_rows(s))


@bench_app.command("map")
def map_cmd(
    crane: Annotated[list[str] | None, typer.Option("--crane", help="Shipped planar pipeline (repeat for several); "
                                                    "default: tj71f72, tj71f100, patu655.")] = None,
    workers: Annotated[int, typer.Option("--workers", min=1, help="Sweep workers.")] = 2,
    as_json: JsonFlag = False,
) -> None:
    """Per crane: model runs until the held-out error meets RMS <= 1 %, p95 <= 2 %, max <= 4 % (limit: 2x grid)."""
    from freqmap.bench.map import bench_map

    rows = bench_map(crane or ["tj71f72", "tj71f100", "patu655"], workers=workers)
    emit({"map": rows}, as_json, lambda: print_table(
        "map benchmark: model runs to reach the held-out targets (grid + held-out + refinement <= 2x grid)",
        ["pipeline", "grid", "held-out", "refine", "total", "limit", "met", "basis", "RMS [%]", "p95 [%]", "max [%]"],
        [[r["pipeline"], r["grid_runs"], r["holdout_runs"], r["refine_runs_needed"], r["total_runs"], r["limit_runs"],
          r["met"], r["basis"], r["heldout_rms_pct"], r["heldout_p95_pct"], r["heldout_max_pct"]] for r in rows],
        vertical=False))


def register(app: typer.Typer) -> None:
    """Add the ``bench`` group to the freqmap app."""
    app.add_typer(bench_app, name="bench")
