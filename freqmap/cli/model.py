"""``freqmap linearize``: lowest natural frequencies of a crane at one operating point."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Literal

import numpy as np

from freqmap.cli._common import JSON_HELP, aliased, crane_arg, emit, print_table
from freqmap.cli._spatial import MODEL_CHOICES, check_model_choice, linearize_3d_command
from freqmap.cli._typer import typer

__all__ = ["register"]


def _plot(result, model, path: Path) -> dict[str, np.ndarray]:
    """Crane in its static pose (grey), its cylinders (blue) and the f1 mode shape (red); axes in metres.

    The mode shape is scaled so that its largest node displacement is :data:`MODE_SHAPE_FRACTION` of the
    crane's extent; the legend states the tip displacement that scale draws (an eigenvector has no
    amplitude of its own). The cylinders are drawn pin to pin from the kinematics' reference pose: the
    static sag under gravity moves the pins by millimetres, invisible at this scale. Returns the drawn
    cylinder end points (name -> (2, 2) [m]), read back from the plotted lines.
    """
    from freqmap._io import atomic_write_figure
    from freqmap.report.plotting import pyplot
    from freqmap.report.spatial_plot import CYLINDER_JOINTS, LINK_JOINTS, MODE_SHAPE_FRACTION, pin_segments

    plt = pyplot()
    phi = result.mode_shapes[:, result.mode_index]
    q = np.asarray(model.mbs.systemData.GetODE2Coordinates())  # the current (static) configuration
    static = model.node_positions()
    span = max(float(np.ptp(np.vstack(list(static.values()))[:, i])) for i in (0, 1))
    scale = MODE_SHAPE_FRACTION * span / max(float(np.max(np.abs(phi))), 1e-300)
    model.mbs.systemData.SetODE2Coordinates(q + scale * phi)
    moved = model.node_positions()
    model.mbs.systemData.SetODE2Coordinates(q)
    last = list(static)[-1]  # the outermost boom; its last node is the tip
    tip_m = float(np.linalg.norm(moved[last][-1] - static[last][-1]))
    fig, ax = plt.subplots(figsize=(8, 5))
    for name, pts in static.items():
        first = name == next(iter(static))
        ax.plot(pts[:, 0], pts[:, 1], "-o", color="0.5", ms=3, label="static pose" if first else None)
        ax.plot(moved[name][:, 0], moved[name][:, 1], "-", color="tab:red",
                label=f"mode 1: {result.f1_hz:.3f} Hz ({result.mode_label}), mode shape x {tip_m:.2f} m at the tip"
                if first else None)
    for k, ends in enumerate(pin_segments(model.crane, result.point, LINK_JOINTS).values()):
        ax.plot(ends[:, 0], ends[:, 1], "--", color="tab:blue", lw=1, label="four-bar links" if k == 0 else None)
    drawn = {}
    for k, (name, ends) in enumerate(pin_segments(model.crane, result.point, CYLINDER_JOINTS).items()):
        (line,) = ax.plot(ends[:, 0], ends[:, 1], "-", color="tab:blue", lw=4, alpha=0.7, solid_capstyle="butt",
                          label="cylinders (lift, jib), pin to pin" if k == 0 else None)
        drawn[name] = np.asarray(line.get_xydata(), dtype=float)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    p = result.point
    ax.set_title(f"{model.crane.name}: X={p['lift_stroke_m']} m, Y={p['jib_stroke_m']} m, "
                 f"s_E={p['extension_m']} m, tip mass {p['tip_mass_kg']} kg")
    ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    atomic_write_figure(fig, path, dpi=120)
    plt.close(fig)
    return drawn


def register(app: typer.Typer) -> None:
    @app.command("linearize")
    def linearize_cmd(
        crane: str | None = typer.Option(None, "--crane", help="Registered crane name (see `freqmap cranes`) or "
                                         "path to a TOML file (required)."),
        lift_stroke: float = typer.Option(..., "--lift-stroke", help="Lift cylinder stroke X [m]."),
        jib_stroke: float = typer.Option(..., "--jib-stroke", help="Jib cylinder stroke Y [m]."),
        extension: float = typer.Option(0.0, "--extension", help="Extension s_E [m]."),
        mass: float = typer.Option(None, "--mass", help="Total tip mass, gripper + rotator + payload [kg] "
                                   "(default: gripper and rotator only)."),
        modes: int = typer.Option(6, "--modes", min=1, help="Number of modes shown."),
        elements: int = typer.Option(None, "--elements", help="Beam elements per boom, 1 to 32 (default 2, the "
                                     "model's standard fidelity; f1 changes by 7e-5 from 8 to 32 elements and the "
                                     "eigen solve grows with the cube of the element count, so more are refused)."),
        as_json: bool = typer.Option(False, "--json", help=JSON_HELP),
        plot: Annotated[Path | None, typer.Option("--plot", help="Write the static pose and the f1 mode shape "
                                                  "(.png, .pdf or .svg file); with --model 3d the lowest "
                                                  "vertical mode in a side view (x-y) and the lowest lateral "
                                                  "mode in a top view (x-z).")] = None,
        model_dim: Annotated[Literal[MODEL_CHOICES], typer.Option(
            "--model", help="planar (luffing plane) or 3d (also the lateral/slew modes: f_vertical_hz, "
                            "f_lateral_hz, f1_hz the lower).")] = "planar",
        slew_angle: float = typer.Option(0.0, "--slew-angle-deg", help="Slew angle [deg] of the 3D model (0 = "
                                         "mid stroke of the slew cylinders)."),
        crane_pos: str | None = typer.Argument(None, hidden=True, metavar="", help="Deprecated: --crane."),
        old_slew: float | None = typer.Option(None, "--slew-angle", hidden=True, help="Deprecated: "
                                              "--slew-angle-deg [deg]."),
    ) -> None:
        """Static equilibrium and eigenfrequencies [Hz] of a crane (--crane) at one operating point."""
        crane = crane_arg(crane, crane_pos, "linearize")
        slew_angle = aliased(slew_angle, old_slew, "--slew-angle", "--slew-angle-deg", default=0.0)
        from freqmap.model import CraneModel, Fidelity, OperatingPoint, linearize_model
        from freqmap.report import check_plot_path
        from freqmap.variants import load_crane, require_in_workspace

        check_model_choice(model_dim, slew_angle)
        if plot is not None:
            check_plot_path(plot)  # before the model is built, not after
        if model_dim == "3d":
            return linearize_3d_command(crane, lift_stroke, jib_stroke, extension, mass, modes, elements,
                                        slew_angle, as_json, plot)
        c = load_crane(crane)
        m = c.tip.gripper_rotator_mass_kg if mass is None else mass
        require_in_workspace(c, lift_stroke, jib_stroke, extension, m)
        fid = Fidelity() if elements is None else Fidelity(elements_per_boom=elements)
        model = CraneModel(c, fid, OperatingPoint(lift_stroke, jib_stroke, extension, m))
        r = linearize_model(model, n_modes=modes)
        if plot is not None:
            _plot(r, model, plot)
        data = {"crane": c.name, **r.point, "f1_hz": r.f1_hz, "mode_label": r.mode_label,
                "frequencies_hz": r.frequencies_hz, "damping_ratios": r.damping_ratios,
                "mode_kinds": r.mode_kinds, "static_pressures_pa": r.static_pressures_pa,
                "static_cylinder_forces_n": r.static_cylinder_forces_n,
                "cylinder_stiffness_n_m": r.cylinder_stiffness_n_m, "diagnostics": r.diagnostics,
                "mass_notes": model.mass_notes()}

        def human() -> None:
            rows = []
            for i, (f, z, k) in enumerate(zip(r.frequencies_hz, r.damping_ratios, r.mode_kinds, strict=True)):
                lab = r.mode_label if i == r.mode_index else ""
                rows.append([i + 1, f, z, k, lab])
            print_table(f"{c.name}: f1 = {r.f1_hz:.4f} Hz ({r.mode_label})",
                        ["mode", "f [Hz]", "damping ratio [-]", "kind", "label"], rows, vertical=False)
            print_table("static cylinders", ["cylinder", "push force [N]", "p1 [Pa]", "p2 [Pa]", "k [N/m]"],
                        [[n, r.static_cylinder_forces_n[n], r.static_pressures_pa[f"{n}_p1_pa"],
                          r.static_pressures_pa[f"{n}_p2_pa"], r.cylinder_stiffness_n_m[n]]
                         for n in ("lift_cylinder", "jib_cylinder")])
            for note in data["mass_notes"]:  # where the model's mass distribution is not the file's
                typer.echo(f"note: {note}", err=True)

        emit(data, as_json, human)
