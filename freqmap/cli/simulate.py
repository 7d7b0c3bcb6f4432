"""`freqmap simulate`: the virtual test drive of a scenario file (the crane in time, controllers in the loop)."""

from __future__ import annotations

import os
import shutil
import sys
from pathlib import Path
from typing import Annotated

from freqmap.cli._common import JsonFlag, OverwriteFlag, emit, print_table
from freqmap.cli._typer import typer

__all__ = ["register", "simulate_cmd"]

_TABLE = (("controller", "controller", 1.0), ("lift_pressure_vibration_rms_pa", "p_A vib. RMS [kPa]", 1e-3),
          ("lift_pressure_vibration_rms_pa_pct", "% base", 1.0), ("tip_acceleration_rms_m_s2", "tip acc. RMS [m/s^2]", 1.0),
          ("tip_acceleration_rms_m_s2_pct", "% base", 1.0), ("residual_tip_pp_m", "residual tip p-p [mm]", 1e3),
          ("pressure_settling_s", "p_A settle 5 % [s]", 1.0), ("tip_settling_s", "tip settle 5 % [s]", 1.0),
          ("time_to_95pct_stroke_s", "95 % stroke [s]", 1.0), ("peak_lift_valve_v", "peak valve [V]", 1.0))


def _scaled(v, s: float):
    return v * s if isinstance(v, (int, float)) and not isinstance(v, bool) else v


def _print(doc: dict) -> None:
    s = doc["scenario"]
    print_table(f"{s['crane']}: {s['name']} ({s['command']}); metrics after the stop, % of {doc['baseline']}",
                [h for _k, h, _s in _TABLE], [[_scaled(r.get(k), sc) for k, _h, sc in _TABLE]
                                              for r in doc["controllers"]], vertical=False)
    if doc.get("cycle"):
        from freqmap.simulate.summary import CYCLE_COLUMNS

        print_table(f"loading cycle: {doc['cycle']['end_criterion']}", ["controller"] + [h for _k, h, _s in CYCLE_COLUMNS],
                    [[r["controller"]] + [_scaled(r.get(k), sc) for k, _h, sc in CYCLE_COLUMNS]
                     for r in doc["controllers"]], vertical=False)
        best = doc["cycle"].get("fastest_without_more_sway")
        if best:
            typer.echo(f"fastest with no more sway than {doc['baseline']}: {best['controller']} "
                       f"({best['cycle_time_s']:.2f} s, {best['cycle_time_ratio']:.2f} x; sway {best['sway_rms_ratio']:.2f} x)")
    for c in doc["thesis"]["directions"]:
        if c["match"] is not None:
            typer.echo(f"{'match' if c['match'] else 'DIFFERS'}: {c['claim']}")
    typer.echo(f"wrote {doc['out_dir']}/timeseries.parquet, summary.json, summary.md, {', '.join(doc['plots'])}")


def _progress(name: str, done: int, total: int) -> None:
    sys.stderr.write(f"simulate: {name} ({done}/{total})\n")
    sys.stderr.flush()


def simulate_cmd(
    scenario: Annotated[Path, typer.Argument(help="Scenario file (TOML) or the name of a shipped one (e.g. "
                                                  "step_stop; `freqmap scenarios` lists them).")],
    controllers: Annotated[str | None, typer.Option("--controllers", help="Comma list instead of the scenario's: "
                                                    "raw, ramp<seconds>, af<percent>, af<percent>+sa<gain>, "
                                                    "an input shaper zv, mzv, zvd, ei, 2hump_ei (+sa<gain>) "
                                                    "(e.g. ramp0.4,ramp0.8,af25,af25+sa1,zvd).")] = None,
    duration: Annotated[float | None, typer.Option("--duration", help="Simulated time per controller [s] instead "
                                                   "of the scenario's.")] = None,
    out: Annotated[Path | None, typer.Option("-o", "--out", help="Output folder (default: "
                                             "out/<crane>/simulate/<scenario>).")] = None,
    workers: Annotated[int | None, typer.Option("--workers", min=1, help="Processes (default: one per core, "
                                                "at most one per controller).")] = None,
    no_plots: Annotated[bool, typer.Option("--no-plots", help="Skip the PNG plots.")] = False,
    resume: Annotated[bool, typer.Option("--resume", help="Continue an earlier run into the output folder: the "
                                         "controllers finished there (<out>/.runs) are kept.")] = False,
    overwrite: OverwriteFlag = False,
    max_steps: Annotated[int, typer.Option("--max-steps", min=1, help="Budget of integration steps over all "
                                           "controllers (default 1000000, about 1.5 CPU-minutes); a run above it is "
                                           "refused before it starts.")] = 1_000_000,
    as_json: JsonFlag = False,
) -> None:
    """Run the crane in time with each controller on the scenario's command; metrics, plots, thesis comparison.

    Writes timeseries.parquet, summary.json, summary.md and the plots (lift pressure, tip height, tip
    acceleration, valve command). Finished controllers are kept in <out>/.runs: a run stopped by Ctrl-C
    continues where it was with --resume; a folder with results is written into again only with --resume or
    --overwrite.
    """
    from freqmap._io import check_results_folder
    from freqmap.errors import ValidationError
    from freqmap.simulate import default_out_dir, load_scenario, run_scenario
    from freqmap.simulate.run import check_step_budget
    from freqmap.sweep import out_dir_lock, prepare_out_dir

    scn = load_scenario(scenario)
    if controllers is not None:
        scn = scn.with_controllers([c.strip() for c in controllers.split(",") if c.strip()])
    if duration is not None:
        scn = scn.with_duration(duration)
    n = workers or min(os.cpu_count() or 1, len(scn.controllers))
    check_step_budget(scn, max_steps)  # before anything is printed or created
    if resume and overwrite:
        raise ValidationError("--resume keeps the finished controllers, --overwrite discards them: give one")
    target = Path(out) if out is not None else default_out_dir(scn)
    check_results_folder(target, ("summary.json", "timeseries.parquet", ".runs"), overwrite=overwrite,
                         resume=resume, resumable=True)
    with out_dir_lock(prepare_out_dir(target)):  # re-entrant: run_scenario takes it again
        if overwrite:
            shutil.rmtree(target / ".runs", ignore_errors=True)
        for spec in scn.controllers:  # how each name was read, before the long work
            typer.echo(f"simulate: {spec.name} read as {spec.reading}", err=True)
        doc = run_scenario(scn, target, workers=n, progress=_progress, plots=not no_plots,
                           max_steps=max_steps)
    emit(doc, as_json, lambda: _print(doc))


def scenarios_cmd(as_json: JsonFlag = False) -> None:
    """List the shipped scenarios of `freqmap simulate` (each runs by name from any folder)."""
    from freqmap.simulate.scenario import available_scenarios, load_scenario, scenario_path

    rows = []
    for name in available_scenarios():
        s = load_scenario(name)
        rows.append({"name": name, "crane": s.crane_name, "command": s.command.source, "duration_s": s.duration_s,
                     "controllers": [c.name for c in s.controllers], "path": str(scenario_path(name))})
    emit({"scenarios": rows}, as_json, lambda: print_table(
        "freqmap scenarios (freqmap simulate NAME)", ["name", "crane", "command", "duration [s]", "controllers"],
        [(r["name"], r["crane"], r["command"], r["duration_s"], ",".join(r["controllers"])) for r in rows],
        vertical=False))


#: the controller names ``simulate --controllers`` and ``tune --candidates`` take (freqmap.simulate.controllers,
#: freqmap.tune.candidates), with the allowed range of each number
def _controller_forms() -> list[dict]:
    from freqmap.runtime import SHAPERS
    from freqmap.simulate.controllers import GAIN_RANGE, RAMP_RANGE_S, TUNING_RANGE_PCT

    ramp, pct, gain = (f"{lo:g} .. {hi:g}" for lo, hi in (RAMP_RANGE_S, TUNING_RANGE_PCT, GAIN_RANGE))
    return [
        {"form": "raw", "example": "raw", "meaning": "the joystick straight to the valves", "range": "",
         "commands": "simulate"},
        {"form": "ramp<seconds>", "example": "ramp0.4", "meaning": "ramp limiter, 0 -> full scale in <seconds>",
         "range": f"simulate {ramp} s, tune 0 .. 10 s", "commands": "simulate, tune"},
        {"form": "af<percent>", "example": "af25", "meaning": "adaptive low-pass at <percent> of the map's f1",
         "range": f"{pct} %", "commands": "simulate"},
        {"form": "lp<percent>", "example": "lp25", "meaning": "the same low-pass, scored analytically",
         "range": "0 .. 50 % (open)", "commands": "tune"},
        {"form": "<shaper>", "example": "zvd", "meaning": "input shaper designed at the map's f1: "
         + ", ".join(SHAPERS), "range": "", "commands": "simulate, tune"},
        {"form": "<af or shaper>+sa<gain>", "example": "af25+sa1", "meaning": "with semi-active damping of that "
         "gain (eq. 3.61); without +sa: no damping", "range": f"gain {gain}", "commands": "simulate"},
    ]


def controllers_cmd(as_json: JsonFlag = False) -> None:
    """List the controller names of `simulate --controllers` and `tune --candidates`.

    Numbers are plain decimals without a leading zero: ramp0.4, not ramp04 (refused with a hint).
    """
    rows = _controller_forms()
    emit({"controllers": rows}, as_json, lambda: print_table(
        "controller names (numbers: plain decimals, ramp0.4 not ramp04)",
        ["form", "example", "meaning", "range", "commands"],
        [(r["form"], r["example"], r["meaning"], r["range"], r["commands"]) for r in rows], vertical=False))


def register(app: typer.Typer) -> None:
    """Add `freqmap simulate`, `freqmap scenarios` and `freqmap controllers` to ``app``."""
    app.command("simulate")(simulate_cmd)
    app.command("scenarios")(scenarios_cmd)
    app.command("controllers")(controllers_cmd)
