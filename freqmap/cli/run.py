"""CLI: ``freqmap run SPEC`` (sweep -> fit -> coefficient file, C header, report) and ``freqmap sweep SPEC``."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

from freqmap._io import check_results_folder
from freqmap.cli._common import JsonFlag, OverwriteFlag, aliased, emit, print_table
from freqmap.cli._typer import typer
from freqmap.errors import ValidationError

__all__ = ["register", "run_cmd", "sweep_cmd"]

SpecArg = Annotated[Path, typer.Argument(help="Pipeline spec file (e.g. pipelines/tj71f72.toml) or the name of a "
                                              "shipped one (e.g. tj71f72).")]
ResumeOpt = Annotated[bool, typer.Option("--resume", help="Continue an interrupted sweep (same grid hash).")]
RestartOpt = Annotated[bool, typer.Option("--restart", hidden=True, help="Deprecated: --overwrite.")]
WorkersOpt = Annotated[int | None, typer.Option("--workers", min=1, help="Worker processes (default: all cores).")]
DaskOpt = Annotated[bool, typer.Option("--dask", help="Run on a Dask LocalCluster of --workers processes.")]
SchedOpt = Annotated[str | None, typer.Option("--scheduler", help="Dask scheduler address, tcp://host:8786.")]
OutOpt = Annotated[Path | None, typer.Option("-o", "--out", help="Output directory (default: the spec's out_dir).")]
EvalOpt = Annotated[str | None, typer.Option("--evaluator", help="Override model.evaluator: exudyn, analytic, module:factory.")]
NoProgOpt = Annotated[bool, typer.Option("--no-progress", help="No progress bar.")]
RefineOpt = Annotated[bool, typer.Option("--refine", help="Adaptive sampling where the cross-validated error is "
                                                          "largest, until the [refine] targets or budget.")]
JsonOpt = JsonFlag


#: what a finished sweep / pipeline leaves in its folder (a second run into it needs --resume or --overwrite)
SWEEP_RESULTS = ("eigendata.parquet",)
RUN_RESULTS = ("eigendata.parquet", "coeffs.json", "coeffs.h", "report.md")


def _guard(s, out: Path | None, results: tuple[str, ...], resume: bool, overwrite: bool, restart: bool) -> bool:
    """Refuse a second run into a folder with results before any work; returns the engine's ``restart``."""
    overwrite = aliased(overwrite, restart, "--restart", "--overwrite", default=False)
    check_results_folder(out or Path(s.out_dir), results, overwrite=overwrite, resume=resume, resumable=True)
    return overwrite


def _load(spec: Path, evaluator: str | None):
    from freqmap.pipeline import load_spec
    from freqmap.sweep import EVALUATORS

    s = load_spec(spec)
    if evaluator is not None:
        if evaluator not in EVALUATORS and ":" not in evaluator:
            raise ValidationError(f"--evaluator {evaluator!r}: allowed values are {sorted(EVALUATORS)} "
                                  "or 'package.module:factory'")
        s = s.replace(evaluator=evaluator, fidelity={} if evaluator != s.evaluator else s.fidelity)
    return s


def _print_sweep(s: dict) -> None:
    print_table(f"{s['crane']}: sweep", ["points", "ok", "failed", "skipped", "mode-flagged", "time [s]", "points/s",
                                         "executor", "resumed chunks"],
                [[s["n_points"], s["ok"], s["failed"], s["skipped"], s["n_mode_flagged"], s.get("elapsed_s"),
                  s.get("points_per_s"), f"{s.get('executor', '')} x{s.get('workers', '')}", s.get("resumed_chunks")]])
    if s.get("mode_flagged"):
        lateral = "lateral" in (s.get("families") or [])
        head = ["point", "X [m]", "Y [m]", "s_E [m]", "m [kg]", "f1 [Hz]", "flag"]
        print_table("mode-tracking flags (first 20)", head + (["f_lateral [Hz]", "lateral flag"] if lateral else []),
                    [[f["point_id"], f["lift_stroke_m"], f["jib_stroke_m"], f["extension_m"], f["tip_mass_kg"],
                      f.get("f1_hz"), f.get("mode_flag", "")]
                     + ([f.get("f_lateral_1_hz"), f.get("lateral_mode_flag", "")] if lateral else [])
                     for f in s["mode_flagged"][:20]], vertical=False)
    if s.get("failed_points"):
        print_table("failed points (first 20)", ["point", "X [m]", "Y [m]", "s_E [m]", "m [kg]", "error"],
                    [[f["point_id"], f["lift_stroke_m"], f["jib_stroke_m"], f["extension_m"], f["tip_mass_kg"],
                      f["error"]] for f in s["failed_points"][:20]], vertical=False)
    typer.echo(f"wrote {s['eigendata']}")


def sweep_cmd(spec: SpecArg, resume: ResumeOpt = False, overwrite: OverwriteFlag = False, workers: WorkersOpt = None,
              dask: DaskOpt = False, scheduler: SchedOpt = None, out: OutOpt = None, evaluator: EvalOpt = None,
              no_progress: NoProgOpt = False, as_json: JsonOpt = False, restart: RestartOpt = False) -> None:
    """Run only the sweep of a pipeline spec: <out>/eigendata.parquet.

    A folder that holds an earlier sweep (finished or interrupted) is written into again only with --resume
    (continue it) or --overwrite (start again).
    """
    s = _load(spec, evaluator)
    restart = _guard(s, out, SWEEP_RESULTS, resume, overwrite, restart)
    from freqmap.sweep import run_sweep

    r = run_sweep(s, out_dir=out, workers=workers, resume=resume, restart=restart, dask=dask, scheduler=scheduler,
                  progress=not (no_progress or as_json))
    emit(r.summary, as_json, lambda: _print_sweep(r.summary))


def run_cmd(spec: SpecArg, resume: ResumeOpt = False, overwrite: OverwriteFlag = False, workers: WorkersOpt = None,
            dask: DaskOpt = False, scheduler: SchedOpt = None, out: OutOpt = None, evaluator: EvalOpt = None,
            no_progress: NoProgOpt = False, as_json: JsonOpt = False, restart: RestartOpt = False,
            refine: RefineOpt = False) -> None:
    """Sweep -> held-out set -> (refinement) -> fit -> eigendata.parquet, coeffs.json, coeffs.h and report.md.

    A folder that holds an earlier run (finished or interrupted) is written into again only with --resume
    (continue it; a finished sweep is kept and fitted again) or --overwrite (start again).
    """
    s = _load(spec, evaluator)
    restart = _guard(s, out, RUN_RESULTS, resume, overwrite, restart)
    from freqmap.pipeline import run_pipeline

    r = run_pipeline(s, out_dir=out, workers=workers, resume=resume, restart=restart, dask=dask, scheduler=scheduler,
                     progress=not (no_progress or as_json), refine=True if refine else None)

    def human() -> None:
        _print_sweep(r["sweep"])
        rl = r.get("refine")
        if rl:
            typer.echo(f"refine: {rl['model_runs']} model run(s) added (budget {rl['budget_model_runs']}; "
                       f"{rl['stopped']})")
        for fam, f in r["fit"]["families"].items():
            k_e = ("s_E fitted" if f.get("k_e_hz_per_m") is None
                   else f"k_E {f['k_e_hz_per_m']:.4g} Hz/m ({f.get('k_e_source', '')})")
            typer.echo(f"fit ({fam} map, {f['column']}, basis {f.get('basis')}): {f['n_fitted']} ok rows fitted; "
                       f"excluded {f['n_failed']} failed, {f['n_skipped']} skipped, {f['n_mode_flagged_excluded']} "
                       f"mode-flagged; training RMS {f['fit_rms_hz']:.4g} Hz, max |error| {f['fit_max_abs_hz']:.4g} "
                       f"Hz; {k_e}")
            h = f.get("holdout")
            if h and h.get("count"):
                typer.echo(f"held-out ({fam}, {h['count']} points, map - model): RMS {h['rms_pct']:.3g} % "
                           f"({h['rms_hz']:.3g} Hz), p95 {h['p95_abs_pct']:.3g} %, max {h['max_abs_pct']:.3g} %; "
                           f"signed {h['min_pct']:+.3g} .. {h['max_pct']:+.3g} % (positive = map high, unsafe)")
        k = r["fit"].get("slew_stiffness_n_m_rad")
        if k:
            typer.echo(f"slew drive: k_slew = {k:.4g} N m/rad at slew angle {r['fit'].get('slew_angle_deg') or 0.0:g} "
                       "deg (freqmap.model.slew_stiffness_n_m_rad from the variant's [slew] and [hydraulics])")
        mr = r.get("model_runs")
        if mr:
            typer.echo(f"model runs: {mr['total']} (grid {mr['grid']}, held-out {mr['holdout']}, "
                       f"refinement {mr['refine']})")
        for k, v in r["files"].items():
            typer.echo(f"wrote {k}: {v}")
        typer.echo(f"total {r['total_s']:.1f} s")

    emit(r, as_json, human)


def register(app: typer.Typer) -> None:
    """Add ``run`` and ``sweep`` to the freqmap app."""
    app.command("run")(run_cmd)
    app.command("sweep")(sweep_cmd)
