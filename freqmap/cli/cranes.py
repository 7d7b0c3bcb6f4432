"""`freqmap cranes`, `freqmap show`, `freqmap kinematics`: crane variants and their geometry."""

from __future__ import annotations

import math

import numpy as np

from freqmap.cli._common import JSON_HELP, crane_arg, emit, fmt, print_record, print_table
from freqmap.cli._typer import typer

__all__ = ["register"]

CraneOpt = typer.Option(None, "--crane", help="Registered crane name (see `freqmap cranes`) or path to a TOML "
                                              "file (required).")
#: the positional crane of 0.1 (``freqmap show tj71f72``), kept hidden for one release with a warning
CranePos = typer.Argument(None, hidden=True, metavar="", help="Deprecated: --crane.")
JSON = typer.Option(False, "--json", help=JSON_HELP)


def register(app: typer.Typer) -> None:
    """Add the crane commands to ``app``."""

    @app.command("cranes")
    def cranes_cmd(as_json: bool = JSON) -> None:
        """List the shipped crane variants."""
        from freqmap.variants import available_cranes, load_crane

        rows = []
        for name in available_cranes():
            c = load_crane(name)
            rows.append({"name": name, "title": c.title, "lift_stroke_range_m": list(c.lift_cylinder.stroke_range_m),
                         "jib_stroke_range_m": list(c.jib_cylinder.stroke_range_m),
                         "extension_range_m": list(c.extension.extension_range_m),
                         "tip_mass_range_kg": list(c.tip.tip_mass_range_kg), "path": c.path})
        emit({"cranes": rows}, as_json, lambda: print_table(
            "freqmap crane variants", ["name", "title", "lift stroke [m]", "jib stroke [m]", "extension [m]",
                                       "tip mass [kg]"],
            [(r["name"], r["title"], _rng(r["lift_stroke_range_m"]), _rng(r["jib_stroke_range_m"]),
              _rng(r["extension_range_m"]), _rng(r["tip_mass_range_kg"])) for r in rows]))

    @app.command("show")
    def show_cmd(crane: str | None = CraneOpt, as_json: bool = JSON, crane_pos: str | None = CranePos) -> None:
        """Print every figure of a crane variant with its unit and source."""
        crane = crane_arg(crane, crane_pos, "show")
        from freqmap.variants import figure_table, load_crane

        c = load_crane(crane)
        rows = figure_table(c)
        emit({"name": c.name, "title": c.title, "description": c.description, "path": c.path, "figures": rows},
             as_json, lambda: print_table(
                 f"{c.name}: {c.title}", ["field", "value", "unit", "source"],
                 [(r["field"], _val(r["value"]), r["unit"],
                   r["source"] + (f"  [printed {r['printed']}; {r['note']}]" if r["printed"] is not None
                                  else (f"  [{r['note']}]" if r["note"] else "")))
                  for r in rows]))

    @app.command("kinematics")
    def kinematics_cmd(crane: str | None = CraneOpt,
                       lift_stroke: float = typer.Option(..., "--lift-stroke", help="Lift stroke X [m]."),
                       jib_stroke: float = typer.Option(..., "--jib-stroke", help="Jib stroke Y [m]."),
                       extension: float = typer.Option(0.0, "--extension", help="Extension s_E [m]."),
                       as_json: bool = JSON, crane_pos: str | None = CranePos) -> None:
        """Print lift and jib angles, joint positions and the tip position for given strokes."""
        crane = crane_arg(crane, crane_pos, "kinematics")
        from freqmap.errors import ValidationError
        from freqmap.variants import kinematics as kin
        from freqmap.variants import load_crane

        for name, v in (("lift_stroke_m", lift_stroke), ("jib_stroke_m", jib_stroke), ("extension_m", extension)):
            if not math.isfinite(v):
                raise ValidationError(f"{name} = {v}: expected a finite number [m]")
        c = load_crane(crane)
        ok, reason = kin.workspace_check(c, lift_stroke, jib_stroke, extension)
        p = kin.pose(c, lift_stroke, jib_stroke, extension)
        if not np.all(np.isfinite(p.j5)):
            raise ValidationError(f"the mechanism of '{c.name}' cannot assemble at lift_stroke_m={lift_stroke}, "
                                  f"jib_stroke_m={jib_stroke}")
        data = {
            "crane": c.name, "lift_stroke_m": lift_stroke, "jib_stroke_m": jib_stroke, "extension_m": extension,
            "lift_angle_deg": math.degrees(float(p.lift_angle_rad)),
            "jib_angle_deg": math.degrees(float(p.jib_angle_rad)),
            "jib_absolute_angle_deg": math.degrees(float(p.jib_absolute_angle_rad)),
            "tip_position_m": p.j5.tolist(),
            "lift_moment_arm_m": float(kin.lift_moment_arm_m(c, lift_stroke)),
            "lift_transmission_angle_deg": math.degrees(float(kin.lift_transmission_angle_rad(c, lift_stroke))),
            "in_workspace": bool(ok), "workspace_note": str(reason.item()),
            "points_m": {k: v.tolist() for k, v in p.points().items()},
        }

        emit(data, as_json, lambda: _print_kinematics(c.name, data))


def _print_kinematics(name: str, data: dict) -> None:
    print_record(f"{name} at X = {fmt(data['lift_stroke_m'], 'm')}, Y = {fmt(data['jib_stroke_m'], 'm')}, "
                 f"s_E = {fmt(data['extension_m'], 'm')}",
                 [("lift angle", data["lift_angle_deg"], "deg"),
                  ("jib angle (rel. lift boom)", data["jib_angle_deg"], "deg"),
                  ("jib angle (absolute)", data["jib_absolute_angle_deg"], "deg"),
                  ("tip x", data["tip_position_m"][0], "m"), ("tip y", data["tip_position_m"][1], "m"),
                  ("lift-cylinder moment arm", data["lift_moment_arm_m"], "m"),
                  ("force transmission angle beta", data["lift_transmission_angle_deg"], "deg"),
                  ("in workspace", "yes" if data["in_workspace"] else f"no: {data['workspace_note']}", "")])
    print_table("joint and CM positions (global frame)", ["point", "x [m]", "y [m]"],
                [(k, v[0], v[1]) for k, v in data["points_m"].items()], vertical=False)


def _rng(r: list) -> str:
    return f"{fmt(r[0])} .. {fmt(r[1])}"


def _val(v) -> str:
    return fmt(v)
