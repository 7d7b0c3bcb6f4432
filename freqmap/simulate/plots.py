"""Plots of a simulate run overlaying the controllers (thesis Figures 4.4-4.6, and the valve command)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from freqmap._io import atomic_write_figure
from freqmap.report.plotting import pyplot

__all__ = ["PLOTS", "write_plots"]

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
