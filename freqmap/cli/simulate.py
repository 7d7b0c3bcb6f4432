"""`freqmap simulate`: the virtual test drive of a scenario file (the crane in time, controllers in the loop)."""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Annotated

import typer

from freqmap.cli._common import JsonFlag, emit, print_table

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
    for c in doc["thesis"]["directions"]:
        if c["match"] is not None:
            typer.echo(f"{'match' if c['match'] else 'DIFFERS'}: {c['claim']}")
    typer.echo(f"wrote {doc['out_dir']}/timeseries.parquet, summary.json, summary.md, {', '.join(doc['plots'])}")


def _progress(name: str, done: int, total: int) -> None:
    sys.stderr.write(f"simulate: {name} ({done}/{total})\n")
    sys.stderr.flush()


def simulate_cmd(
    scenario: Annotated[Path, typer.Argument(help="Scenario file (TOML, e.g. pipelines/scenarios/step_stop.toml).")],
    controllers: Annotated[str | None, typer.Option("--controllers", help="Comma list instead of the scenario's: "
                                                    "raw, ramp<seconds>, af<percent>, af<percent>+sa<gain>, "
                                                    "an input shaper zv, mzv, zvd, ei, 2hump_ei (+sa<gain>) "
                                                    "(e.g. ramp0.4,ramp0.8,af25,af25+sa1,zvd).")] = None,
    duration: Annotated[float | None, typer.Option("--duration", help="Simulated time per controller [s] instead "
                                                   "of the scenario's.")] = None,
    out: Annotated[Path | None, typer.Option("--out", help="Output folder (default: "
                                             "out/<crane>/simulate/<scenario>).")] = None,
    workers: Annotated[int | None, typer.Option("--workers", min=1, help="Processes (default: one per core, "
                                                "at most one per controller).")] = None,
    no_plots: Annotated[bool, typer.Option("--no-plots", help="Skip the PNG plots.")] = False,
    max_steps: Annotated[int, typer.Option("--max-steps", min=1, help="Budget of integration steps over all "
                                           "controllers (default 1000000, about 1.5 CPU-minutes); a run above it is "
                                           "refused before it starts.")] = 1_000_000,
    as_json: JsonFlag = False,
) -> None:
    """Run the crane in time with each controller on the scenario's command; metrics, plots, thesis comparison.

    Writes timeseries.parquet, summary.json, summary.md and the plots (lift pressure, tip height, tip
    acceleration, valve command). Finished controllers are kept in <out>/.runs: a run stopped by Ctrl-C
    continues where it was when started again.
    """
    from freqmap.simulate import load_scenario, run_scenario

    scn = load_scenario(scenario)
    if controllers is not None:
        scn = scn.with_controllers([c.strip() for c in controllers.split(",") if c.strip()])
    if duration is not None:
        scn = scn.with_duration(duration)
    n = workers or min(os.cpu_count() or 1, len(scn.controllers))
    doc = run_scenario(scn, out, workers=n, progress=_progress, plots=not no_plots, max_steps=max_steps)
    emit(doc, as_json, lambda: _print(doc))


def register(app: typer.Typer) -> None:
    """Add `freqmap simulate` to ``app``."""
    app.command("simulate")(simulate_cmd)
