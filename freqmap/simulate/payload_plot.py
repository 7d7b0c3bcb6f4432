"""The simulate report's payload plot: estimated vs true tip mass over time with the confidence band (issue 25).

One panel per controller that estimates the mass (the map-driven ones, ``tip_mass_estimate_kg`` finite): the
true total tip mass of the time-domain crane (``tip_mass_kg``, which a grab or release changes), the estimate, its
band +/- 2 standard deviations (``tip_mass_std_kg``; none for the thesis's estimator) and the mass the map was
evaluated at (``tip_mass_used_kg``: the safe side of the band while the estimate is not settled).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from freqmap.report.plotting import pyplot

__all__ = ["PAYLOAD_PLOT", "write_payload_plot"]

PAYLOAD_PLOT = "payload_estimate.png"


def write_payload_plot(series: dict[str, dict[str, np.ndarray]], labels: dict[str, str], out_dir: Path, title: str,
                       stop_s: float) -> list[str]:
    """Write :data:`PAYLOAD_PLOT` to ``out_dir`` when a controller estimated the mass; returns the file names."""
    names = [n for n, s in series.items() if "tip_mass_estimate_kg" in s and np.any(np.isfinite(s["tip_mass_estimate_kg"]))]
    if not names:
        return []
    plt = pyplot()
    fig, axes = plt.subplots(len(names), 1, figsize=(8.0, 2.2 + 1.8 * len(names)), sharex=True, squeeze=False)
    for ax, name in zip(axes[:, 0], names, strict=True):
        s = series[name]
        t, est = s["time_s"], s["tip_mass_estimate_kg"]
        std = s.get("tip_mass_std_kg", np.full_like(t, np.nan))
        if "tip_mass_kg" in s:
            ax.plot(t, s["tip_mass_kg"], color="k", lw=1.4, label="true (time-domain crane)")
        if np.any(np.isfinite(std)):
            ax.fill_between(t, est - 2.0 * std, est + 2.0 * std, color="C0", alpha=0.2, lw=0, label="estimate +/- 2 std")
        ax.plot(t, est, color="C0", lw=1.0, label="estimate")
        if "tip_mass_used_kg" in s:
            ax.plot(t, s["tip_mass_used_kg"], color="C3", lw=0.9, ls="--", label="used by the map (safe side)")
        ax.axvline(stop_s, color="0.5", lw=0.8, ls="--")
        ax.set_ylabel("tip mass [kg]")
        ax.set_title(labels.get(name, name), fontsize=8)
        ax.grid(alpha=0.3)
        lo, hi = np.nanmin(s.get("tip_mass_kg", est)), np.nanmax(s.get("tip_mass_kg", est))
        pad = max(50.0, 0.3 * (hi - lo))
        ax.set_ylim(lo - pad, hi + pad)
    axes[0, 0].legend(fontsize=7, ncol=2, loc="upper right")
    axes[-1, 0].set_xlabel("time [s] (dashed: joystick released)")
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    tmp = out_dir / f".{PAYLOAD_PLOT}.tmp.png"
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    tmp.replace(out_dir / PAYLOAD_PLOT)
    return [PAYLOAD_PLOT]
