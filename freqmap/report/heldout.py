"""The report's headline: the map's error on held-out model points, the basis choice, the refinement and the plot
of the held-out error over the (X, Y) plane per extension and mass band.

Convention everywhere: error = map - model, relative in % of the model; positive = the map reads high, the
**unsafe** side (the filter's cutoff is then too high and passes more sway).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from freqmap.report.plotting import pyplot

__all__ = ["heldout_lines", "plot_heldout", "selection_lines", "training_note"]

_AXES = ("lift_stroke_m", "jib_stroke_m", "tip_mass_kg", "extension_m")


def _f(v: Any, spec: str = ".3g") -> str:
    return "n/a" if v is None else format(v, spec)


def heldout_lines(sec: Mapping[str, Any], fit_summary: Mapping[str, Any], quantity: str = "f1",
                  plot_name: str | None = None) -> list[str]:
    """The "Held-out validation" section of one map (or a note that the run had no validation set)."""
    v = sec.get("validation")
    lines = [f"## Held-out validation ({quantity})", ""]
    if not v or not v.get("count"):
        return lines + ["No held-out set in this run (`[holdout] points = 0`): the only error figures are the "
                        "training errors below, measured on the points the map was fitted to.", ""]
    e = v["errors"]
    lines += [f"The map against the model at **{v['count']} held-out operating points** the fit never saw "
              f"({v['kind']}, seed {v.get('seed')}); error = map - model:", "",
              "| | RMS | p95 of abs | max abs | most negative | most positive (unsafe) |", "|---|---|---|---|---|---|",
              f"| relative [%] | {_f(e['rms_pct'])} | {_f(e['p95_abs_pct'])} | {_f(e['max_abs_pct'])} | "
              f"{_f(e['min_pct'], '+.3g')} | {_f(e['max_pct'], '+.3g')} |",
              f"| absolute [Hz] | {_f(e['rms_hz'], '.4f')} | {_f(e['p95_abs_hz'], '.4f')} | "
              f"{_f(e['max_abs_hz'], '.4f')} | {_f(e['min_hz'], '+.4f')} | {_f(e['max_hz'], '+.4f')} |", "",
              f"- unsafe side ({v.get('unsafe_side', 'map above model')}): "
              f"{100 * (e.get('unsafe_fraction') or 0):.0f} % of the points, at most {_f(e['max_pct'], '+.3g')} %",
              "- safety margin for the filter's tuning: the map may read up to the held-out p95 of the signed "
              f"error, {_f(v['quantiles_pct'][19] if v.get('quantiles_pct') else None, '+.3g')} %, "
              "above the model (`freqmap tune` uses this distribution)"]
    runs = fit_summary.get("model_runs")
    if runs:
        lines.append(f"- model runs: {runs['total']} in all (grid {runs['grid']}, held-out {runs['holdout']}, "
                     f"refinement {runs['refine']})")
    lines.append("")
    if plot_name:
        lines += ["Held-out error over the (X, Y) plane per extension and mass band (red: map high, unsafe):", "",
                  f"![held-out error]({plot_name})", ""]
    return lines


def selection_lines(sec: Mapping[str, Any], refine: Mapping[str, Any] | None = None) -> list[str]:
    """The "Basis" section: the choice by k-fold cross validation, its CV error, the runners-up, the refinement."""
    sel = sec.get("basis_selection")
    lines = ["## Basis", ""]
    if not sel:
        lines += ["Basis named in the spec (`[fit] basis = \"thesis\"`): the thesis's two-stage form, eq. 3.14-3.23.",
                  ""]
    else:
        c = sel["chosen"]
        lines += [f"Chosen by {sel['method']}: **`{c['name']}`** ({c['n_terms']} terms), CV error RMS "
                  f"{_f(c.get('cv_rms_pct'))} %, p95 {_f(c.get('cv_p95_pct'))} %, max {_f(c.get('cv_max_pct'))} %.", "",
                  "| candidate | terms | CV RMS [%] | CV p95 [%] | CV max [%] | score |", "|---|---|---|---|---|---|"]
        for r in [c, *sel.get("runners_up", [])]:
            lines.append(f"| `{r['name']}` | {r['n_terms']} | {_f(r.get('cv_rms_pct'))} | {_f(r.get('cv_p95_pct'))} | "
                         f"{_f(r.get('cv_max_pct'))} | {_f(r.get('score'))} |")
        lines.append("")
    if refine:
        lines += [f"Refinement: {refine['model_runs']} model run(s) added of a budget of {refine['budget_model_runs']} "
                  f"({refine['stopped']}).", "", "| rows | chosen | CV RMS [%] | CV p95 [%] | CV max [%] | added |",
                  "|---|---|---|---|---|---|"]
        lines += [f"| {b['rows']} | `{b['chosen']}` | {b['cv_rms_pct']:.3g} | {b['cv_p95_pct']:.3g} | "
                  f"{b['cv_max_pct']:.3g} | {b.get('added_model_runs', 0)} |" for b in refine["batches"]]
        lines.append("")
    return lines


def training_note() -> str:
    """The label of the fit-error table."""
    return ("Training error (residual = fitted - simulated [Hz]) on the rows the map was fitted to; the held-out "
            "error above is the figure to judge the map by:")


def plot_heldout(holdout_table, fmap, path: str | Path, crane: str, column: str = "f1_hz",
                 quantity: str = "f1") -> Path | None:
    """Held-out relative error [%] over the (X, Y) plane: rows = extension bands, columns = mass bands.

    Bands: extension 0 and the two halves of (0, max]; the tip-mass range in three equal parts. Colour: signed
    error (red = the map reads high, the unsafe side); marker size grows with |error|.
    """
    ok = holdout_table[holdout_table["status"].astype(str) == "ok"]
    if ok.empty:
        return None
    x, y, m, s = (ok[a].to_numpy(float) for a in _AXES)
    f = ok[column].to_numpy(float)
    e = 100.0 * (np.asarray(fmap.lowest_frequency_hz(x, y, m, s), float) - f) / f
    s_max = float(s.max())
    s_bands = [("s_E = 0", s == 0)] + ([(f"0 < s_E <= {s_max / 2:.3g} m", (s > 0) & (s <= s_max / 2)),
                                        (f"s_E > {s_max / 2:.3g} m", s > s_max / 2)] if s_max > 0 else [])
    edges = np.linspace(m.min(), m.max(), 4)
    m_bands = [(f"m {edges[i]:.0f}-{edges[i + 1]:.0f} kg", (m >= edges[i]) & (m <= edges[i + 1])) for i in range(3)]
    lim = max(float(np.max(np.abs(e))), 1e-6)
    plt = pyplot()
    fig, axes = plt.subplots(len(s_bands), 3, figsize=(11, 3.2 * len(s_bands)), squeeze=False, sharex=True,
                             sharey=True)
    sc = None
    for i, (s_lab, s_sel) in enumerate(s_bands):
        for j, (m_lab, m_sel) in enumerate(m_bands):
            ax, sel = axes[i][j], s_sel & m_sel
            sc = ax.scatter(x[sel], y[sel], c=e[sel], cmap="coolwarm", vmin=-lim, vmax=lim,
                            s=12 + 60 * np.abs(e[sel]) / lim, edgecolors="k", linewidths=0.3)
            ax.set_title(f"{s_lab}, {m_lab} ({int(sel.sum())})", fontsize=8)
            if i == len(s_bands) - 1:
                ax.set_xlabel("lift stroke X [m]")
            if j == 0:
                ax.set_ylabel("jib stroke Y [m]")
    fig.colorbar(sc, ax=axes, label=f"held-out error of {quantity}, map - model [%] (red: unsafe)")
    fig.suptitle(f"{crane}: held-out error of the {quantity} map ({len(e)} points)")
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)
