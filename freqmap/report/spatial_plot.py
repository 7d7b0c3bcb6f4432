"""The 3D crane's modes on paper: its static pose with the lowest vertical mode in a side view (x-y, the
luffing plane) and the lowest lateral mode in a top view (x-z), cylinders and four-bar links drawn
(``freqmap linearize --model 3d --plot``).

What is drawn comes in as plain arrays (:class:`SpatialDrawing`: node positions [m] of the static state and
the mode shapes' node translations), so this module needs no Exudyn; ``freqmap.cli._spatial`` reads them off
the model. The axes are the 3D model's: x horizontal towards the tip, y up, z lateral (the luffing plane is
z = 0). The cylinders and links are drawn pin to pin from :func:`freqmap.variants.kinematics.pose`, the
reference pose of eq. 3.31-3.43, as the planar plot does: the static sag moves the pins by millimetres,
invisible at the scale of a crane.

An eigenvector has no amplitude of its own: each mode is drawn scaled so that its largest node translation is
:data:`MODE_SHAPE_FRACTION` of the crane's extent in the side view, and the legend states the tip
displacement that scale draws ('mode shape x 0.55 m at the tip').
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from freqmap._io import atomic_write_figure
from freqmap.report.plotting import pyplot
from freqmap.variants import CraneVariant, kinematics

__all__ = ["CYLINDER_JOINTS", "LINK_JOINTS", "MODE_SHAPE_FRACTION", "ModeDrawing", "SpatialDrawing", "mode_scale",
           "pin_segments", "plot_spatial_modes"]

#: Cylinders drawn: name -> the joints of the thesis's Figure 3.9 it acts between.
CYLINDER_JOINTS = {"lift_cylinder": ("j6", "j7"), "jib_cylinder": ("j9", "j10")}
#: The four-bar links the jib cylinder drives through (J8-J10 on the lift boom, J10-J3 to the jib), drawn thin.
LINK_JOINTS = {"link": ("j8", "j10"), "coupler": ("j10", "j3")}
#: Largest node translation of a drawn mode shape as a fraction of the crane's extent (side view).
MODE_SHAPE_FRACTION = 0.1
#: Plot axes of the two views: (horizontal, vertical) column of the 3D positions and their labels.
VIEWS = {"side": ((0, 1), ("x (horizontal, towards the tip) [m]", "y (up) [m]")),
         "top": ((0, 2), ("x (horizontal, towards the tip) [m]", "z (lateral) [m]"))}


@dataclass(frozen=True)
class ModeDrawing:
    """One mode to draw.

    Attributes
    ----------
    family : str
        'vertical' or 'lateral'.
    f_hz : float
        Its natural frequency [Hz].
    label : str
        Its label (e.g. 'lateral slew drive').
    translation : dict of str to ndarray
        Per boom (same keys and node order as :attr:`SpatialDrawing.static_m`), the mode shape's translation
        entries (n, 3) at the nodes (x, y, z; mass-normalised eigenvector entries, scaled before drawing).
    """

    family: str
    f_hz: float
    label: str
    translation: dict


@dataclass(frozen=True)
class SpatialDrawing:
    """The static pose and the two modes of a 3D linearisation.

    Attributes
    ----------
    crane : CraneVariant
        The variant (its kinematics give the cylinder pins).
    point : dict
        'lift_stroke_m', 'jib_stroke_m', 'extension_m' [m], 'tip_mass_kg' [kg].
    slew_angle_deg : float
        Slew angle [deg] (only k_slew depends on it; the model is not rotated).
    static_m : dict of str to ndarray
        Per boom, root to tip, node positions (n, 3) [m] of the static state; the last boom's last node is
        the tip.
    vertical, lateral : ModeDrawing
        The lowest structural mode of each family.
    """

    crane: CraneVariant
    point: dict
    slew_angle_deg: float
    static_m: dict
    vertical: ModeDrawing
    lateral: ModeDrawing


def pin_segments(crane: CraneVariant, point: dict, joints: dict) -> dict[str, np.ndarray]:
    """End points [m] (2, 2) (x, y) of ``joints`` (name -> two Pose joint names) in the reference pose
    (eq. 3.31-3.43) of ``point`` ('lift_stroke_m', 'jib_stroke_m', 'extension_m')."""
    p = kinematics.pose(crane, point["lift_stroke_m"], point["jib_stroke_m"], point["extension_m"])
    return {n: np.array([getattr(p, a), getattr(p, b)], dtype=float) for n, (a, b) in joints.items()}


def _extent_m(static_m: dict) -> float:
    pts = np.vstack(list(static_m.values()))
    return max(float(np.ptp(pts[:, 0])), float(np.ptp(pts[:, 1])))


def mode_scale(static_m: dict, translation: dict, fraction: float = MODE_SHAPE_FRACTION) -> float:
    """Factor [m per unit of the eigenvector] that draws the largest node translation of ``translation`` as
    ``fraction`` of the crane's extent (the larger of its x and y spans [m] in ``static_m``)."""
    largest = max(float(np.max(np.linalg.norm(t, axis=1))) for t in translation.values())
    return fraction * _extent_m(static_m) / max(largest, 1e-300)


def _draw_view(ax, d: SpatialDrawing, mode: ModeDrawing, view: str) -> dict:
    """Static pose (grey), the scaled mode (red), links and cylinders (blue) in one view; the drawn lines."""
    (i, j), (xlabel, ylabel) = VIEWS[view]
    scale = mode_scale(d.static_m, mode.translation)
    last = list(d.static_m)[-1]
    tip_m = scale * float(np.linalg.norm(mode.translation[last][-1]))
    out = {"static": {}, "mode": {}, "cylinders": {}, "links": {}, "scale": scale, "tip_displacement_m": tip_m}
    for k, (name, pts) in enumerate(d.static_m.items()):
        moved = pts + scale * mode.translation[name]
        (ls,) = ax.plot(pts[:, i], pts[:, j], "-o", color="0.5", ms=3, label="static pose" if k == 0 else None)
        (lm,) = ax.plot(moved[:, i], moved[:, j], "-", color="tab:red", label=(
            f"lowest {mode.family} mode: {mode.f_hz:.3f} Hz ({mode.label}), mode shape x {tip_m:.2f} m at the tip"
            if k == 0 else None))
        out["static"][name], out["mode"][name] = ls.get_xydata().copy(), lm.get_xydata().copy()

    def segment(ends):  # (2, 2) x, y of the reference pose -> this view's two coordinates (z = 0)
        return ends[:, [0, 1]] if view == "side" else np.column_stack([ends[:, 0], np.zeros(2)])

    for k, (name, ends) in enumerate(pin_segments(d.crane, d.point, LINK_JOINTS).items()):
        xy = segment(ends)
        (line,) = ax.plot(xy[:, 0], xy[:, 1], "--", color="tab:blue", lw=1, label="four-bar links" if k == 0 else None)
        out["links"][name] = line.get_xydata().copy()
    for k, (name, ends) in enumerate(pin_segments(d.crane, d.point, CYLINDER_JOINTS).items()):
        xy = segment(ends)
        (line,) = ax.plot(xy[:, 0], xy[:, 1], "-", color="tab:blue", lw=4, alpha=0.7, solid_capstyle="butt",
                          label="cylinders (lift, jib), pin to pin" if k == 0 else None)
        out["cylinders"][name] = line.get_xydata().copy()
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3)
    out["legend"] = [t.get_text() for t in ax.legend(loc="best", fontsize=7).texts]
    return out


def plot_spatial_modes(drawing: SpatialDrawing, path: str | Path, dpi: int = 120) -> dict:
    """Write the side view (lowest vertical mode) above the top view (lowest lateral mode) to ``path``.

    Parameters
    ----------
    drawing : SpatialDrawing
        What to draw.
    path : str or Path
        Image file (.png, .pdf, .svg; checked by :func:`freqmap.report.check_plot_path` beforehand).
    dpi : int
        Resolution of raster files [1/inch].

    Returns
    -------
    dict
        Per view ('side', 'top'), the drawn lines read back from the figure: 'static' and 'mode' (per boom,
        (n, 2) [m] in the view's two coordinates), 'cylinders' and 'links' ((2, 2) [m]), 'scale' (the factor
        applied to the mode shape [m per unit]), 'tip_displacement_m' (what the legend states [m]) and
        'legend' (its entries).
    """
    plt = pyplot()
    fig, (a_side, a_top) = plt.subplots(2, 1, figsize=(9, 9), height_ratios=(3, 2))
    drawn = {"side": _draw_view(a_side, drawing, drawing.vertical, "side"),
             "top": _draw_view(a_top, drawing, drawing.lateral, "top")}
    p = drawing.point
    a_side.set_title(f"side view (luffing plane): lowest vertical mode, {drawing.vertical.f_hz:.3f} Hz, drawn x "
                     f"{drawn['side']['scale']:.3g} m per unit of the mass-normalised shape", fontsize=9)
    a_top.set_title(f"top view: lowest lateral mode, {drawing.lateral.f_hz:.3f} Hz, drawn x "
                    f"{drawn['top']['scale']:.3g} m per unit of the mass-normalised shape", fontsize=9)
    fig.suptitle(f"{drawing.crane.name} (3D model): X={p['lift_stroke_m']} m, Y={p['jib_stroke_m']} m, "
                 f"s_E={p['extension_m']} m, tip mass {p['tip_mass_kg']} kg, slew angle {drawing.slew_angle_deg} deg",
                 fontsize=10)
    fig.tight_layout()
    atomic_write_figure(fig, path, dpi=dpi)
    plt.close(fig)
    return drawn
