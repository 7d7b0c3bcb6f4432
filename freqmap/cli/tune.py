"""`freqmap tune` (pick a command filter over the workspace) and `freqmap identify` (map vs a controller log)."""

from __future__ import annotations

import contextlib
import os
import sys
from pathlib import Path
from typing import Annotated, Literal

from freqmap.cli._common import JsonFlag, OverwriteFlag, emit, print_table
from freqmap.cli._typer import typer
from freqmap.cli._units import ClampFlag, MassUnit, PressureUnit

__all__ = ["identify_cmd", "identify_friction_cmd", "register", "tune_cmd"]

_TABLE = (("label", "candidate"), ("worst_pct", "worst [%]"), ("p95_pct", "p95 [%]"),
          ("failing_points", "failing points"), ("delay_at_f1_min_s", "delay f1 min [s]"),
          ("delay_at_f1_max_s", "delay f1 max [s]"), ("smoothing_at_f1_min_s", "smoothing f1 min [s]"))


def _print_tune(doc: dict) -> None:
    print_table(f"{doc['crane']}: residual vibration after a step over {doc['points']} operating points "
                f"x {doc['error_samples_per_point']} map errors", [h for _k, h in _TABLE],
                [[r[k] for k, _h in _TABLE] for r in doc["table"]], vertical=False)
    for d in doc.get("defaults", []):
        typer.echo(f"default {d['candidate']}: {d['verdict']}")
    if doc.get("simulate"):
        print_table("scored in time (freqmap simulate)", ["candidate", "sim. residual p95 [%]", "at scenario [%]",
                                                          "analytic p95 [%]", "cycles done", "cycle time [s]",
                                                          "sway RMS [mm]"],
                    [[r["label"], r["simulated_residual_p95_pct"], r["simulated_residual_at_scenario_pct"],
                      r["analytic_residual_p95_pct"], f"{r['cycles_done']}/{r['cycles']}", r["cycle_time_mean_s"],
                      1e3 * r["sway_rms_mean_m"]] for r in doc["simulate"]["summary"]], vertical=False)
        typer.echo(f"analytic recommendation: {doc['analytic_recommendation']['candidate']}")
        for d in doc["simulate"]["disagreements"]:
            typer.echo(f"analytic disagrees: {d['candidate']} on {d['scenario']}/{d['case']}: simulated "
                       f"{d['simulated_residual_pct']:.2f} %, analytic {d['analytic_residual_pct']:.2f} %")
    rec = doc["recommendation"]
    typer.echo(f"recommendation: {rec['candidate']}\nreason: {rec['reason']}\nrule: {rec['rule']}")
    typer.echo(f"wrote {doc['out_dir']}/report.md, tune.json, {', '.join(doc['plots'])}")


def tune_cmd(
    target: Annotated[Path, typer.Argument(help="Pipeline spec (.toml, or the name of a shipped one, e.g. "
                                                "tj71f72; its out_dir has coeffs.json and eigendata.parquet) or a "
                                                "coefficient file (.json, with --eigendata).")],
    eigendata: Annotated[Path | None, typer.Option("--eigendata", help="Eigendata table (parquet or CSV, e.g. "
                                                   "data/reference/thesis_appendix_a.csv): the operating points.")] = None,
    candidates: Annotated[str | None, typer.Option("--candidates", help="Comma list: zv, mzv, zvd, ei, 2hump_ei, "
                                                   "lp<percent>, ramp<seconds> (default: all five shapers, "
                                                   "lp20, lp25, lp30, ramp0.4, ramp0.8).")] = None,
    log: Annotated[Path | None, typer.Option("--log", help="Controller log CSV: use the map error measured there "
                                             "(freqmap identify) instead of the model-based one.")] = None,
    limit: Annotated[float, typer.Option("--limit", help="Residual-vibration limit [%].")] = 5.0,
    payload_error: Annotated[float, typer.Option("--payload-error", help="Payload-estimate error, 1 sigma [kg].")] = 70.0,
    calibration_rms: Annotated[float | None, typer.Option("--calibration-rms", help="Model error, 1 sigma [Hz] "
                                                          "(default: the variant's calibration RMS).")] = None,
    design_zeta: Annotated[float | None, typer.Option("--design-zeta", help="Shaper design damping ratio [-] "
                                                      "(default: the median of the eigendata's mode 1).")] = None,
    mode_zeta: Annotated[float | None, typer.Option("--mode-zeta", help="Damping ratio of the ringing mode [-] "
                                                    "(default: the eigendata's, else 0).")] = None,
    crane: Annotated[str | None, typer.Option("--crane", help="Variant name or TOML (default: the spec's or "
                                              "the coefficient file's crane).")] = None,
    out: Annotated[Path | None, typer.Option("-o", "--out", help="Output folder (default: <out_dir>/tune or "
                                             "out/<crane>/tune).")] = None,
    score: Annotated[Literal["analytic", "simulate"], typer.Option("--score", help="analytic (|G(p)| over the workspace) or simulate (also "
                                       "every candidate in time on --scenarios; resumable).")] = "analytic",
    scenarios: Annotated[str, typer.Option("--scenarios", help="With --score simulate: comma list of scenario "
                                           "names or files.")] = "step_stop,loading_cycle",
    sim_poses: Annotated[int, typer.Option("--sim-poses", help="With --score simulate: poses per step scenario "
                                           "(1-3).")] = 2,
    sim_masses: Annotated[int, typer.Option("--sim-masses", help="With --score simulate: tip masses per "
                                            "scenario (1-3).")] = 2,
    workers: Annotated[int | None, typer.Option("--workers", min=1, help="With --score simulate: processes "
                                                "(default: one per core).")] = None,
    overwrite: OverwriteFlag = False,
    as_json: JsonFlag = False,
) -> None:
    """Score command filters (input shapers, the adaptive low-pass, ramps) over the workspace; recommend one."""
    from freqmap._io import check_results_folder
    from freqmap.pipeline import pipeline_path
    from freqmap.tune.candidates import DEFAULT_CANDIDATES, candidate

    names = None if candidates is None else [c for c in candidates.split(",") if c.strip()]
    readings = [f"tune: {n} read as {candidate(n).reading}" for n in names or DEFAULT_CANDIDATES]  # strictly, first
    from freqmap.tune.run import resolve_inputs, run_tune
    from freqmap.tune.scored import SimulateScoring

    if not target.is_file() and not target.suffix and len(target.parts) == 1:
        target = pipeline_path(target)  # a shipped spec by name, from any folder
    inputs = resolve_inputs(target, eigendata, out, crane)
    scoring = SimulateScoring(tuple(s.strip() for s in scenarios.split(",") if s.strip()), sim_poses, sim_masses,
                              workers or (os.cpu_count() or 1))

    def progress(name: str, done: int, total: int) -> None:
        sys.stderr.write(f"tune: {name} ({done}/{total})\n")
        sys.stderr.flush()

    check_results_folder(inputs.out_dir, ("tune.json", "report.md"), overwrite=overwrite)
    doc = run_tune(inputs, names, limit_pct=limit, payload_sigma_kg=payload_error, calibration_rms_hz=calibration_rms,
                   design_zeta=design_zeta, mode_zeta=mode_zeta, log=log, score=score, scoring=scoring,
                   progress=progress)
    typer.echo("\n".join(readings), err=True)  # how each name was read (the scores are in the table)
    emit(doc, as_json, lambda: _print_tune(doc))


def _print_identify(doc: dict) -> None:
    cols = ["stop [s]", "X [m]", "Y [m]", "m [kg]", "f [Hz]", "f std [Hz]", "zeta [-]", "map f1 [Hz]",
            "error [%]", "used"]
    rows = [[s["stop_time_s"], s.get("lift_stroke_m"), s.get("jib_stroke_m"), s.get("tip_mass_kg"), s.get("f_hz"),
             s.get("f_std_hz"), s.get("zeta"), s.get("f_map_hz"),
             None if s.get("relative_error") is None else 100 * s["relative_error"],
             "yes" if s["ok"] else s.get("reason", "no")] for s in doc["stops"]]
    print_table(f"{doc['crane']}: ringing after each stop vs the map", cols, rows, vertical=False)
    for s in doc["stops"]:
        typer.echo(f"stop at {s['stop_time_s']:.3f} s: segment used {s['window_s'][0]:.3f} .. {s['window_s'][1]:.3f} s "
                   f"(rows {s['rows'][0]} .. {s['rows'][1]})" + ("" if s["ok"] else f", not used: {s.get('reason')}"))
    sm = doc["summary"]
    if sm["used"]:
        typer.echo(f"map error F - f over {sm['used']} stops: mean {sm['error_mean_hz']:+.4g} Hz, RMS "
                   f"{sm['error_rms_hz']:.4g} Hz ({100 * sm['relative_error_rms']:.3g} %)")
    typer.echo(f"wrote {doc['out_dir']}/identify.md, identify.json, identify.png")


def identify_cmd(
    coeffs: Annotated[Path, typer.Argument(help="Coefficient file (freqmap fit / freqmap run).")],
    log: Annotated[Path, typer.Argument(help="Controller log CSV (format: README) with lift_pressure_a_pa.")],
    crane: Annotated[str | None, typer.Option("--crane", help="Variant name or TOML (default: the coefficient "
                                              "file's crane).")] = None,
    neutral: Annotated[float, typer.Option("--neutral", help="Neutral band of the lift command [V].")] = 0.2,
    skip: Annotated[float, typer.Option("--skip", help="Time after a stop before the fit window [s].")] = 0.1,
    window: Annotated[float, typer.Option("--window", help="Longest fit window [s].")] = 4.0,
    out: Annotated[Path | None, typer.Option("-o", "--out", help="Output folder (default: out/<crane>/identify).")] = None,
    mass: Annotated[float | None, typer.Option("--mass", help="Known total tip mass [kg] for a log without a "
                                               "tip_mass_kg column (default: the payload estimate, and identify "
                                               "says how sure it is).")] = None,
    pressure_unit: PressureUnit = "Pa",
    mass_unit: MassUnit = "kg",
    clamp: ClampFlag = False,
    overwrite: OverwriteFlag = False,
    as_json: JsonFlag = False,
) -> None:
    """Ringing frequency and damping after each stop of a log, compared with the map's f1 there.

    Each stop names the segment of the log it used. Without a tip_mass_kg column give --mass; otherwise the map is
    evaluated at the payload estimate, and identify says the estimate, how sure it is and what it does to the error.
    """
    from freqmap._io import check_results_folder
    from freqmap.errors import ValidationError
    from freqmap.runtime import FrequencyMap
    from freqmap.sweep import prepare_out_dir, safe_path_name
    from freqmap.tune.identify import IdentifyOptions
    from freqmap.tune.run import run_identify

    for name, v, lo, hi in (("--neutral", neutral, 0.0, 5.0), ("--skip", skip, 0.0, 10.0), ("--window", window, 0.1, 60.0)):
        if not lo <= v <= hi:
            raise ValidationError(f"{name} = {v!r}: expected {lo:g} .. {hi:g}")
    if out is None:  # the crane name comes from the file: one safe path component below out/
        out = Path("out") / safe_path_name(FrequencyMap.load(coeffs).crane) / "identify"
    check_results_folder(out, ("identify.json", "identify.md", "identify.png"), overwrite=overwrite)
    created = not out.exists()
    prepare_out_dir(out)  # a file in the way, a read-only folder: refused before the work
    try:
        doc = run_identify(coeffs, log, out, crane, IdentifyOptions(neutral_v=neutral, skip_s=skip, window_s=window,
                                                                    mass_kg=mass, pressure_unit=pressure_unit,
                                                                    mass_unit=mass_unit, clamp=clamp))
    except BaseException:
        if created:  # a refused log leaves no empty folder behind
            with contextlib.suppress(OSError):
                out.rmdir()
        raise
    note = doc["summary"].get("tip_mass_note")
    if note:
        typer.echo(f"warning: {note}", err=True)
    emit(doc, as_json, lambda: _print_identify(doc))


def identify_friction_cmd(
    log: Annotated[Path, typer.Argument(help="Controller log CSV (format: README) of a known tip mass, the lift "
                                             "cylinder extending and retracting.")],
    crane: Annotated[str, typer.Option("--crane", help="Variant name or TOML (geometry, masses, lift cylinder).")],
    mass: Annotated[float | None, typer.Option("--mass", help="Known total tip mass [kg] for a log without a "
                                               "tip_mass_kg column.")] = None,
    pressure_unit: PressureUnit = "Pa",
    mass_unit: MassUnit = "kg",
    clamp: ClampFlag = False,
    as_json: JsonFlag = False,
) -> None:
    """Lift-cylinder friction (viscous, Coulomb) from a log of a known load: the variant's [friction] figures.

    Fits c v + F_C tanh(v / v_s) to what the rigid-body moment balance of the payload estimate (issue 25) leaves
    unexplained, through the estimator's own filters; prints the figures with standard errors and the TOML
    lines to put into the variant's [friction] section.
    """
    from freqmap.calibration.friction import identify_lift_friction
    from freqmap.cli._units import check_log
    from freqmap.cli.control import read_log
    from freqmap.variants import load_crane

    variant = load_crane(crane)
    df, h = read_log(log)
    df = check_log(df, variant, str(log), pressure_unit=pressure_unit, mass_unit=mass_unit, clamp=clamp)
    r = identify_lift_friction(variant, df, h, tip_mass_kg=mass)
    src = f"identified from {log.name} (freqmap identify-friction, {r['n_samples']} samples in motion)"
    r["toml"] = "".join(f"{k} = {{ value = {r[k]:.6g}, source = \"{src}, std {r[k + '_std']:.2g}\" }}\n"
                        for k in ("lift_viscous_n_s_m", "lift_coulomb_n"))
    rows = [["viscous c [N s/m]", f"{r['lift_viscous_n_s_m']:.4g}", f"{r['lift_viscous_n_s_m_std']:.2g}"],
            ["Coulomb F_C [N]", f"{r['lift_coulomb_n']:.4g}", f"{r['lift_coulomb_n_std']:.2g}"]]

    def human() -> None:
        print_table(f"{variant.name}: lift-cylinder friction from {log} (v_s {r['velocity_scale_m_s']:g} m/s, "
                    f"{r['n_samples']} samples, residual {r['rms_residual_n']:.0f} N rms)",
                    ["figure", "value", "std"], rows, vertical=False)
        typer.echo("[friction] lines for the variant:\n" + r["toml"].rstrip())

    emit(r, as_json, human)


def register(app: typer.Typer) -> None:
    """Add `freqmap tune`, `freqmap identify` and `freqmap identify-friction` to ``app``."""
    app.command("tune")(tune_cmd)
    app.command("identify")(identify_cmd)
    app.command("identify-friction")(identify_friction_cmd)
