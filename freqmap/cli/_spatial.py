"""``freqmap linearize --model 3d``: both mode families of the 3D model (vertical and lateral) at one point, and
with ``--plot`` its static pose and the two lowest modes (side and top view, :mod:`freqmap.report.spatial_plot`)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from freqmap.cli._common import emit, print_record, print_table
from freqmap.errors import ValidationError

__all__ = ["MODEL_CHOICES", "check_model_choice", "linearize_3d_command", "lowest_mode_column", "spatial_drawing"]

#: Values of ``freqmap linearize --model``.
MODEL_CHOICES = ("planar", "3d")


def check_model_choice(model: str, slew_angle_deg: float) -> None:
    """Refuse an unknown ``--model`` and a slew angle without the 3D model (before any work).

    Raises
    ------
    ValidationError
        Naming the option, its value and what is allowed.
    """
    if model not in MODEL_CHOICES:
        raise ValidationError(f"--model {model!r}: allowed values are {list(MODEL_CHOICES)}")
    if model == "planar" and slew_angle_deg != 0.0:
        raise ValidationError(f"--slew-angle-deg {slew_angle_deg!r}: the planar model has no slew; use --model 3d")


def lowest_mode_column(result, family: str) -> int:
    """Column of ``result.mode_shapes`` holding the lowest structural mode of ``family`` ('vertical', 'lateral')."""
    for j, m in enumerate(result.modes):
        if m["kind"] == "structural" and m["family"] == family:
            return j
    raise ValueError(f"no structural {family} mode in the result")  # linearize_spatial guarantees one


def spatial_drawing(model, result):
    """What :func:`freqmap.report.spatial_plot.plot_spatial_modes` draws, read off a linearised
    :class:`~freqmap.model.SpatialCraneModel`.

    Node positions [m] of the static state are the nodes' reference positions plus their displacement
    coordinates (the first three ODE2 coordinates of every ``NodeRigidBodyRxyz``, as
    :mod:`freqmap.model.spatial.modes` reads them); a mode's node translations are the same three entries
    of its full-coordinate shape (``result.mode_shapes``).
    """
    from freqmap.report.spatial_plot import ModeDrawing, SpatialDrawing

    mbs = model.mbs
    q = np.asarray(mbs.systemData.GetODE2Coordinates())  # the current (static) configuration
    index = {b: [mbs.GetNodeODE2Index(n) for n in beam.nodes] for b, beam in model.beams.items()}
    static = {b: np.array([np.asarray(mbs.GetNodeParameter(n, "referenceCoordinates"), float)[:3] + q[i:i + 3]
                           for n, i in zip(beam.nodes, index[b], strict=True)]) for b, beam in model.beams.items()}
    labels = {"vertical": result.vertical_label, "lateral": result.lateral_label}
    modes = {}
    for family in ("vertical", "lateral"):
        j = lowest_mode_column(result, family)
        phi = np.asarray(result.mode_shapes)[:, j]
        modes[family] = ModeDrawing(family, float(result.modes[j]["f_hz"]), labels[family],
                                    {b: np.array([phi[i:i + 3] for i in idx]) for b, idx in index.items()})
    return SpatialDrawing(model.crane, dict(result.point), float(result.slew_angle_deg), static,
                          modes["vertical"], modes["lateral"])


def linearize_3d_command(crane: str, lift_stroke_m: float, jib_stroke_m: float, extension_m: float,
                         tip_mass_kg: float | None, n_modes: int, elements: int | None, slew_angle_deg: float,
                         as_json: bool, plot: Path | None = None) -> None:
    """Run the 3D model at one point and print (or emit as JSON) f_vertical_hz, f_lateral_hz, f1_hz (the lower),
    the family of f1, the labels and the modes; with ``plot`` (checked by the caller before this runs) also
    write the static pose and the two lowest modes."""
    from freqmap.model import Fidelity, SpatialCraneModel, linearize_spatial
    from freqmap.model.core.parameters import resolve_point
    from freqmap.report.spatial_plot import plot_spatial_modes
    from freqmap.variants import load_crane

    c, point = resolve_point(load_crane(crane), lift_stroke_m, jib_stroke_m, extension_m, tip_mass_kg, True)
    fid = Fidelity(dimension="3d") if elements is None else Fidelity(elements_per_boom=elements, dimension="3d")
    model = SpatialCraneModel(c, fid, point, slew_angle_deg)
    r = linearize_spatial(model, n_modes=n_modes)  # = freqmap.model.linearize_3d, keeping the model to draw
    if plot is not None:
        plot_spatial_modes(spatial_drawing(model, r), plot)
    modes = [{"f_hz": m["f_hz"], "family": m["family"], "kind": m["kind"],
              "inplane_mass_share": m["inplane_mass_share"],
              "slew_share": (m["shares"] or {}).get("strain", {}).get("slew_drive")} for m in r.modes]
    data = {"crane": c.name, "model": "3d", **r.point, "slew_angle_deg": r.slew_angle_deg,
            "k_slew_n_m_rad": r.k_slew_n_m_rad, "f_vertical_hz": r.f_vertical_hz, "f_lateral_hz": r.f_lateral_hz,
            "f1_hz": r.f1_hz, "f1_family": r.f1_family, "vertical_label": r.vertical_label,
            "lateral_label": r.lateral_label, "lateral_slew_share": r.lateral_slew_share, "modes": modes,
            "diagnostics": r.diagnostics}

    def human() -> None:
        print_record(f"{c.name} (3D): f1 = {r.f1_hz:.4f} Hz ({r.f1_family})",
                     {k: data[k] for k in ("f_vertical_hz", "vertical_label", "f_lateral_hz", "lateral_label",
                                           "lateral_slew_share", "slew_angle_deg", "k_slew_n_m_rad")})
        print_table("modes", ["mode", "f [Hz]", "family", "kind", "slew share [-]"],
                    [[i + 1, m["f_hz"], m["family"], m["kind"], m["slew_share"]] for i, m in enumerate(modes)],
                    vertical=False)

    emit(data, as_json, human)
