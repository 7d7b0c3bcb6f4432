"""CLI: ``freqmap calibrate CRANE -p PATH ...`` (model updating against thesis Appendix A eigendata)."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Annotated, Literal

import numpy as np

from freqmap.cli._common import JsonFlag, aliased, crane_arg, emit, print_table
from freqmap.cli._typer import typer
from freqmap.errors import ValidationError

__all__ = ["LOSSES", "calibrate_cmd", "calibrated_target", "register"]

#: robust losses of scipy.optimize.least_squares offered by --loss
LOSSES = ("linear", "soft_l1", "huber", "cauchy", "arctan")


def _parse_bounds(items: list[str] | None) -> dict[str, tuple[float, float]]:
    out = {}
    for it in items or []:
        path, _, rng = it.partition("=")
        lo, _, hi = rng.partition(":")
        try:
            out[path.strip()] = (float(lo), float(hi))
        except ValueError:
            raise ValidationError(f"--bounds {it!r}: expected PATH=LO:HI, e.g. hydraulics.beta_eff_pa=5e8:1.5e9") from None
    return out


def _spellings(crane, crane_pos, output, old_output, force, old_force, param, out):
    """The crane, variant file and --overwrite from the current or the deprecated spellings; -o naming a .toml
    (the variant file of 0.1) refused with the option that names it now."""
    crane = crane_arg(crane, crane_pos, "calibrate")
    output = aliased(output, old_output, "--output", "--variant-file")
    force = aliased(force, old_force, "--force", "--overwrite", default=False)
    if not param:
        raise ValidationError("freqmap calibrate: give the figures to fit with -p/--param PATH (repeat)")
    if out is not None and out.suffix == ".toml":
        raise ValidationError(f"-o/--out {out}: -o is the report folder now; give the calibrated variant's file "
                              f"with --variant-file {out}")
    return crane, output, force


def _check_loss(loss: str, f_scale_hz: float) -> None:
    if loss not in LOSSES:
        raise ValidationError(f"--loss {loss!r}: allowed values are {', '.join(LOSSES)}")
    if f_scale_hz <= 0:
        raise ValidationError(f"--f-scale-hz {f_scale_hz!r}: must be > 0 Hz")


def _trapped_choices(trapped: str, in_file: str, valid) -> list[str]:
    """``--trapped``: 'all' options, 'file' (the variant's own) or a comma list of ``valid`` ones."""
    if trapped == "all":
        return list(valid)
    if trapped == "file":
        return [in_file]
    choices = [c.strip() for c in trapped.split(",") if c.strip()]
    if not choices or any(c not in valid for c in choices):
        raise ValidationError(f"--trapped {trapped!r}: give 'all', 'file' or a comma list of {list(valid)}")
    return choices


def calibrated_target(base: str, src: Path, out_dir: Path, output: Path | None, write_variant: bool,
                      force: bool) -> Path:
    """Where the calibrated variant goes, checked before any work.

    Default ``<out_dir>/<base>-calibrated.toml`` (rewritten by every run into that folder); ``--write-variant``:
    next to the prior variant (e.g. ``data/cranes``, where ``freqmap`` finds it by name); ``-o PATH``: there.
    An existing file anywhere but in ``out_dir`` is overwritten only with ``--overwrite``.

    Raises
    ------
    ValidationError
        If ``--variant-file`` and ``--write-variant`` are both given, the target is a folder, or it exists without ``--overwrite``.
    """
    if output is not None and write_variant:
        raise ValidationError("--variant-file and --write-variant name two targets: give one of them")
    target = output if output is not None else (src.parent if write_variant else out_dir) / f"{base}-calibrated.toml"
    if target.is_dir():
        raise ValidationError(f"--variant-file {target}: is a folder; give the calibrated variant's file name (.toml)")
    if target.suffix != ".toml":
        raise ValidationError(f"--variant-file {target}: the calibrated variant must be a .toml file")
    in_out = target.resolve().parent == out_dir.resolve()
    if target.exists() and not in_out and not force:
        raise ValidationError(f"{target} exists (a variant: "
                              f"{'shipped' if write_variant else 'not in the report folder'}); add --overwrite to "
                              "overwrite it, or leave out --write-variant/--variant-file to write into the report "
                              "folder")
    return target


def calibrate_cmd(
    crane: Annotated[str | None, typer.Option("--crane", help="Variant to calibrate (registered name or TOML "
                                              "path; required).")] = None,
    param: Annotated[list[str] | None, typer.Option("-p", "--param", help="Dotted figure path to fit (repeat; "
                                                    "required); bounds = the figure's plausible range.")] = None,
    trapped: Annotated[str, typer.Option("--trapped", help="hydraulics.trapped_chambers options to compare: "
                                         "'all', 'file' (keep the variant's) or a comma list of both,piston,rod.")] = "all",
    holdout_mass: Annotated[list[float] | None, typer.Option("--holdout-mass", help="Tip mass [kg] held out for "
                                                             "validation (repeat); default the middle mass.")] = None,
    bounds: Annotated[list[str] | None, typer.Option("--bounds", help="PATH=LO:HI overriding a plausible range, "
                                                      "in the figure's own unit (repeat).")] = None,
    reference: Annotated[Path | None, typer.Option("--reference", help="Reference eigendata (default thesis Appendix A).")] = None,
    reference_crane: Annotated[str | None, typer.Option("--reference-crane", help="Crane key in the reference file.")] = None,
    output: Annotated[Path | None, typer.Option("--variant-file", help="Calibrated variant file to write (default "
                                                "<out>/<name>-calibrated.toml, next to the report).")] = None,
    write_variant: Annotated[bool, typer.Option("--write-variant", help="Write the calibrated variant next to the "
                                                "prior variant file (e.g. data/cranes/<name>-calibrated.toml), "
                                                "where freqmap finds it by name; an existing one needs --overwrite.")] = False,
    force: Annotated[bool, typer.Option("--overwrite", help="Replace an earlier run's report and calibrated "
                                        "variant (in the report folder, or with --write-variant or "
                                        "--variant-file); refused otherwise, before the calibration "
                                        "starts.")] = False,
    no_write: Annotated[bool, typer.Option("--no-write", help="Do not write the calibrated variant.")] = False,
    out: Annotated[Path | None, typer.Option("-o", "--out", help="Report folder (default out/calibrate/<name>); "
                                             "the calibrated variant goes there too unless --write-variant or "
                                             "--variant-file.")] = None,
    workers: Annotated[int, typer.Option("--workers", min=1, help="Worker processes.")] = 2,
    loss: Annotated[Literal[LOSSES], typer.Option("--loss", help="Robust loss of the first fit.")] = "soft_l1",
    f_scale_hz: Annotated[float, typer.Option("--f-scale-hz", help="Scale of the robust loss [Hz].")] = 0.03,
    max_nfev: Annotated[int, typer.Option("--max-nfev", min=2, help="Residual evaluations per fit stage.")] = 40,
    no_progress: Annotated[bool, typer.Option("--no-progress", help="No progress lines on stderr (default: one "
                                              "per iteration on a terminal, about every 10 s otherwise).")] = False,
    as_json: JsonFlag = False,
    crane_pos: Annotated[str | None, typer.Argument(hidden=True, metavar="", help="Deprecated: --crane.")] = None,
    old_output: Annotated[Path | None, typer.Option("--output", hidden=True, help="Deprecated: "
                                                    "--variant-file.")] = None,
    old_force: Annotated[bool, typer.Option("--force", hidden=True, help="Deprecated: --overwrite.")] = False,
) -> None:
    """Fit variant figures to reference f1 data; compare trapped-chamber options; validate on held-out masses.

    Writes the report and the calibrated variant into the report folder (out/calibrate/<name>); a variant in
    the crane folder (data/cranes) is written only with --write-variant, and overwritten only with --overwrite.
    Progress (iteration, cost, RMS [Hz], elapsed) goes to stderr.
    """
    import freqmap.calibration as cal
    from freqmap._io import check_results_folder
    from freqmap.variants import TRAPPED_CHOICES, crane_path, load_crane

    t0 = time.perf_counter()
    crane, output, force = _spellings(crane, crane_pos, output, old_output, force, old_force, param, out)
    _check_loss(loss, f_scale_hz)
    variant = load_crane(crane)
    src = crane_path(crane).resolve()
    base = cal.reference_name_for(variant)
    ref_key = reference_crane or base
    ref = cal.load_reference(ref_key, reference)
    bnds = _parse_bounds(bounds)
    cal.resolve_parameters(variant, param, bounds=bnds)  # fail fast on bad paths / missing plausible ranges
    choices = _trapped_choices(trapped, variant.hydraulics.trapped_chambers, TRAPPED_CHOICES)
    masses = sorted(set(float(m) for m in ref["tip_mass_kg"]))
    hold = [float(m) for m in (holdout_mass or [masses[len(masses) // 2]])]
    out_dir = out or Path("out") / "calibrate" / base
    check_results_folder(out_dir, ("report.md", "calibration.json", f"{base}-calibrated.toml"), overwrite=force)
    target = None if no_write else calibrated_target(base, src, out_dir, output, write_variant, force)

    pr = cal.CalibrationProgress(f"calibrate {variant.name}", enabled=not no_progress)
    label = cal.REFERENCE_NAME if reference is None else str(reference)
    kw = dict(reference=ref, reference_crane=ref_key, reference_label=label, bounds=bnds, loss=loss, f_scale_hz=f_scale_hz,
              max_nfev=max_nfev, progress=pr.on_step)
    with pr, cal.PointPool(str(src), ref, workers=workers, on_points=pr.on_points) as pool:
        prior_f, prior_metrics, best, table, ho = _run_fits(cal, pr, pool, str(src), param, ref, choices, hold, kw)
    written = None if target is None else str(cal.write_calibrated_variant(best, target, table, ho))
    files = cal.write_report(out_dir, best, table, ho, prior=prior_f, prior_metrics=prior_metrics,
                             variant_path=written)
    doc = _document(variant.name, ref_key, prior_metrics, best, table, ho, written, files, time.perf_counter() - t0)

    emit(doc, as_json, lambda: _print_calibration(variant.name, prior_metrics, best, table, ho,
                                                  best.fixed_overrides.get(cal.TRAPPED_PATH), written, files,
                                                  doc["total_s"]))


def _document(name: str, ref_key: str, prior_metrics: dict, best, table, ho, written: str | None, files: dict,
              total_s: float) -> dict:
    """The --json document of a calibration."""
    return {"crane": name, "reference_crane": ref_key, "prior": prior_metrics,
            "result": {k: v for k, v in best.to_dict().items() if k != "points"}, "trapped_chambers": table,
            "holdout": {"fit_masses_kg": ho.fit_masses_kg, "holdout_masses_kg": ho.holdout_masses_kg,
                        "fitted": ho.fitted, **{k: ho.metrics[k] for k in ("holdout_all", "holdout_unflagged")}},
            "variant": written, "files": files, "total_s": total_s}


def _run_fits(cal, pr, pool, src: str, param: list[str], ref, choices: list[str], hold: list[float], kw: dict):
    """Prior, the calibration per trapped-chamber option (the best kept), the held-out check."""
    pr.stage("[prior]")
    prior_f = pool.evaluate([{}])[0]["f1_hz"]
    prior_r = prior_f - ref["f1_hz"].to_numpy()
    prior_metrics = cal.residual_stats(prior_r)
    prior_metrics["n_failed"] = int((~np.isfinite(prior_r)).sum())
    if len(choices) > 1:
        pr.stage(f"[trapped chambers {', '.join(choices)}]")
        best, table, _all = cal.compare_trapped_chambers(src, param, choices=choices, pool=pool, **kw)
    else:
        pr.stage(f"[trapped chambers {choices[0]}]")
        best = cal.calibrate(src, param, fixed={cal.TRAPPED_PATH: choices[0]}, pool=pool, **kw)
        table = None
    pr.stage(f"[held-out masses {hold} kg]")
    flags = best.points["flagged"].to_numpy()
    ho = cal.holdout_validation(src, param, hold, fixed=dict(best.fixed_overrides), pool=pool,
                                x0=best.fitted, known_flags=flags, **kw)
    return prior_f, prior_metrics, best, table, ho


def _print_calibration(variant_name: str, prior_metrics: dict, best, table, ho, trapped_chambers,
                       written: str | None, files: dict, total_s: float) -> None:
    """The human-readable calibration result: prior, trapped-chamber ranking, parameters, errors, flags."""
    m = best.metrics
    typer.echo(f"prior {variant_name}: RMS {prior_metrics['rms_hz']:.4f} Hz, max {prior_metrics['max_hz']:.4f} Hz "
               f"on {prior_metrics['n']} points")
    if table:
        print_table("hydraulics.trapped_chambers: each option calibrated (RMS on the points no option flagged)",
                    ["option", "rank", "RMS common [Hz]", "RMS unflagged [Hz]", "max unflagged [Hz]",
                     "RMS all [Hz]", "flagged"],
                    [[t["trapped_chambers"], t["rank"], t["common"]["rms_hz"], t["unflagged"]["rms_hz"],
                      t["unflagged"]["max_hz"], t["all"]["rms_hz"], t["n_flagged"]]
                     for t in sorted(table, key=lambda t: t["rank"])])
    print_table(f"{variant_name}: fitted parameters (trapped_chambers = "
                f"{trapped_chambers})",
                ["figure", "unit", "prior", "plausible", "fitted", "std error", "rel."],
                [[p.path, p.unit, p.prior, f"[{p.lo:g}, {p.hi:g}]", best.fitted[p.path],
                  best.std_error[p.path]["std_error"], f"{100 * best.std_error[p.path]['rel_std_error']:.2f} %"]
                 for p in best.parameters], vertical=False)
    print_table("correlations", ["", *[p.path for p in best.parameters]],
                [[p.path, *[f"{c:+.3f}" for c in row]] for p, row in zip(best.parameters, best.correlation,
                                                                         strict=True)])
    for w in best.warnings:
        typer.echo(f"warning: {w}")
    print_table("error, model - reference f1 [Hz]", ["set", "n", "RMS [Hz]", "max [Hz]"],
                [["unflagged (headline)", m["fit_unflagged"]["n"], m["fit_unflagged"]["rms_hz"],
                  m["fit_unflagged"]["max_hz"]],
                 ["all points", m["fit_all"]["n"], m["fit_all"]["rms_hz"], m["fit_all"]["max_hz"]],
                 [f"held out {ho.holdout_masses_kg} kg (fit on {ho.fit_masses_kg} kg), all",
                  ho.metrics["holdout_all"]["n"], ho.metrics["holdout_all"]["rms_hz"], ho.metrics["holdout_all"]["max_hz"]],
                 ["held out, unflagged", ho.metrics["holdout_unflagged"]["n"], ho.metrics["holdout_unflagged"]["rms_hz"],
                  ho.metrics["holdout_unflagged"]["max_hz"]]])
    print_table(f"flagged reference points: {len(best.flagged)} (excluded from the headline)",
                ["X [m]", "Y [m]", "m [kg]", "ref f1 [Hz]", "model f1 [Hz]", "residual [Hz]", "reason"],
                [[f["lift_stroke_m"], f["jib_stroke_m"], f["tip_mass_kg"], f["f1_ref_hz"], f["f1_model_hz"],
                  f["residual_hz"], f["reason"]] for f in best.flagged], vertical=False)
    if best.failed:
        print_table(f"failed in the model: {len(best.failed)} (excluded)", ["X [m]", "Y [m]", "m [kg]", "error"],
                    [[f["lift_stroke_m"], f["jib_stroke_m"], f["tip_mass_kg"], f["error"]] for f in best.failed], vertical=False)
    if written:
        typer.echo(f"wrote {written}")
    typer.echo(f"wrote {files['report']} (+ {', '.join(Path(i).name for i in files['images'])})")
    times = ", ".join(f"{t['trapped_chambers']} {t['time_s']:.1f} s" for t in table) if table else f"{best.time_s:.1f} s"
    typer.echo(f"time per calibration: {times}; held-out calibration {ho.time_s:.1f} s; total {total_s:.1f} s")



def register(app: typer.Typer) -> None:
    """Add ``calibrate`` to the freqmap app."""
    app.command("calibrate")(calibrate_cmd)
