"""Plots of a simulate run overlaying the controllers (thesis Figures 4.4-4.6, and the valve command)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from freqmap._io import atomic_write_figure
from freqmap.report.plotting import pyplot
from freqmap.simulate.cycle import DONE, SWAY_CORNER_FRACTION
from freqmap.simulate.metrics import highpass

__all__ = ["PLOTS", "write_cycle_plot", "write_plots"]

#: file name -> (column, y label, scale)
PLOTS = {
    "lift_pressure.png": ("lift_pressure_a_pa", "lift cylinder p_A [MPa]", 1e-6),   # Figure 4.4
    "tip_acceleration.png": ("tip_acceleration_y_m_s2", "tip vertical acceleration [m/s^2]", 1.0),  # Figure 4.5
    "tip_height.png": ("tip_y_m", "tip height y [m]", 1.0),  # Figure 4.6
    "valve_command.png": ("lift_valve_v", "lift valve command [V]", 1.0),
}


_STYLES = ("-", "--", ":")


def _style(name: str, bases: list[str]) -> tuple[str, str]:
    """Colour per controller without damping (tab10), line style per damping gain (none, 1, 2+)."""
    base, _, sa = name.partition("+sa")
    if base not in bases:
        bases.append(base)
    gain = float(sa) if sa else 0.0
    return f"C{bases.index(base) % 10}", _STYLES[min(int(round(gain)), 2) if gain else 0]


def write_plots(series: dict[str, dict[str, np.ndarray]], labels: dict[str, str], out_dir: Path, title: str,
                stop_s: float) -> list[str]:
    """One PNG per quantity of :data:`PLOTS` in ``out_dir``; returns the file names."""
    plt = pyplot()
    names = []
    for fname, (col, ylabel, scale) in PLOTS.items():
        fig, ax = plt.subplots(figsize=(8.0, 4.2))
        bases: list[str] = []
        for name, s in series.items():
            color, ls = _style(name, bases)
            ax.plot(s["time_s"], s[col] * scale, lw=1.0, color=color, ls=ls, label=labels.get(name, name))
        ax.axvline(stop_s, color="0.5", lw=0.8, ls="--")
        ax.set_xlabel("time [s] (dashed: joystick released)")
        ax.set_ylabel(ylabel)
        ax.set_title(title, fontsize=9)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, ncol=2)
        fig.tight_layout()
        atomic_write_figure(fig, out_dir / fname, dpi=110)  # the one writer (freqmap._io)
        plt.close(fig)
        names.append(fname)
    return names


def write_cycle_plot(series: dict[str, dict[str, np.ndarray]], labels: dict[str, str], out_dir: Path, title: str,
                     f1_min_hz: float) -> str:
    """``cycle.png``: the grapple's path, the sway (high-passed tip, :func:`freqmap.simulate.cycle.cycle_metrics`)
    and the strokes in time, one colour per controller, the end of each cycle marked; returns the file name."""
    plt = pyplot()
    fig, axes = plt.subplots(3, 1, figsize=(9.0, 10.0))
    bases: list[str] = []
    for name, s in series.items():
        color, ls = _style(name, bases)
        t = s["time_s"]
        h = float(t[1] - t[0])
        corner = SWAY_CORNER_FRACTION * f1_min_hz
        sway = np.hypot(highpass(s["tip_x_m"], h, corner), highpass(s["tip_y_m"], h, corner))
        done = np.flatnonzero(s["cycle_phase"] == DONE)
        lab = labels.get(name, name) + (f" ({t[done[0]]:.1f} s)" if done.size else " (not done)")
        axes[0].plot(s["tip_x_m"], s["tip_y_m"], lw=0.9, color=color, ls=ls, label=lab)
        axes[1].plot(t, sway * 1e3, lw=0.8, color=color, ls=ls)
        axes[2].plot(t, s["lift_stroke_m"], lw=0.9, color=color, ls=ls)
        axes[2].plot(t, s["jib_stroke_m"], lw=0.6, color=color, ls=":")
        if done.size:
            for ax in axes[1:]:
                ax.axvline(t[done[0]], color=color, lw=0.6, ls="--")
    axes[0].set_xlabel("tip x [m]")
    axes[0].set_ylabel("tip y [m]")
    axes[0].set_aspect("equal", adjustable="datalim")
    axes[0].legend(fontsize=7, ncol=2)
    axes[1].set_ylabel(f"sway (tip high-passed at {SWAY_CORNER_FRACTION * f1_min_hz:.2g} Hz) [mm]")
    axes[2].set_ylabel("lift (solid), jib (dotted) stroke [m]")
    axes[2].set_xlabel("time [s] (dashed: end criterion met)")
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[0].set_title(title, fontsize=9)
    fig.tight_layout()
    tmp = out_dir / ".cycle.png.tmp.png"
    fig.savefig(tmp, dpi=100)
    plt.close(fig)
    tmp.replace(out_dir / "cycle.png")
    return "cycle.png"
