"""Run report: PNG plots (matplotlib Agg) and a short ``report.md`` for one crane's sweep and fit.

Plots (axis labels with units):

* ``f1_surfaces.png`` - one panel per tip mass: f1 over the lift stroke X, one colour per jib stroke Y,
  simulated points (markers) and the fitted map (lines) overlaid (the thesis's Figure 3.7 in 2-D);
* ``parity.png`` - map f1 over model f1 for every fitted row (1:1 line, +-5 % band);
* ``residuals.png`` - residual map (fitted - simulated [Hz]) over (X, Y) for each tip mass;
* ``extension.png`` - f1 over the extension stroke s_E (only when the data contain s_E > 0).

A 3D run (two mode families) adds the same four plots of the lateral map, ``lateral_*.png``, and a
"Lateral map" section. Every plot function takes ``quantity`` (the axis name, default ``"f1"``) and reads
the family's frequency from the table's ``f1_hz`` column (:func:`freqmap.fit.family_table` puts it there).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from freqmap._io import atomic_write_figure, atomic_write_text
from freqmap.fit import FAMILY_COLUMNS, family_table
from freqmap.provenance import markdown_block
from freqmap.provenance import record as provenance_record
from freqmap.report.heldout import heldout_lines, plot_heldout, selection_lines, training_note
from freqmap.report.markdown import provenance_lines, residual_lines, validity_lines
from freqmap.report.plotting import pyplot
from freqmap.runtime import FrequencyMap
from freqmap.runtime.coeffs_format import families as map_families
from freqmap.runtime.coeffs_format import map_section

__all__ = ["error_table_md", "plot_extension", "plot_parity", "plot_residuals",
           "plot_surfaces", "write_report"]


def _ok_base(table):
    """The status-ok rows, and those of them at zero extension."""
    t = table[table["status"].astype(str) == "ok"]
    return t, t[t["extension_m"] == 0]


def plot_surfaces(table, fmap, path: str | Path, crane: str, quantity: str = "f1") -> Path:
    """Simulated and fitted f1 overlaid, one panel per tip mass (s_E = 0; thesis Figure 3.7 as 2-D lines).

    Each panel shows f1 [Hz] over the lift stroke X [m], one colour per jib stroke Y [m]: the simulated points
    as markers, the fitted surface as a line of the same colour, so their distance is the fit error.

    Parameters
    ----------
    table : pandas.DataFrame
        Eigendata (status ok rows with extension 0 are plotted).
    fmap : freqmap.runtime.FrequencyMap
        The fitted map.
    path : str or Path
        PNG to write.
    crane : str
        Crane name for the title.
    """
    plt = pyplot()
    _, base = _ok_base(table)
    masses = sorted(base["tip_mass_kg"].unique())
    n = max(1, len(masses))
    cols = min(n, 3)
    rows = math.ceil(n / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.6 * cols, 3.7 * rows), squeeze=False, sharey=True,
                             constrained_layout=True)
    ys = sorted(base["jib_stroke_m"].unique())
    colours = plt.get_cmap("viridis")(np.linspace(0.0, 0.9, max(len(ys), 1)))
    xl, xh = fmap.box["lift_stroke_m"]
    xf = np.linspace(xl, xh, 60)
    for k, m in enumerate(masses):
        ax = axes[k // cols][k % cols]
        sub = base[base["tip_mass_kg"] == m]
        for y, c in zip(ys, colours, strict=True):
            g = sub[sub["jib_stroke_m"] == y].sort_values("lift_stroke_m")
            if g.empty:
                continue
            ax.plot(xf, fmap.lowest_frequency_hz(xf, np.full_like(xf, y), np.full_like(xf, m)), "-", color=c,
                    lw=1.4, label=f"Y = {y:.3g} m")
            ax.plot(g["lift_stroke_m"], g["f1_hz"], "o", color=c, ms=5, mec="k", mew=0.5)
        ax.set_title(f"tip mass {m:g} kg")
        ax.set_xlabel("lift stroke X [m]")
        ax.set_ylabel(f"{quantity} [Hz]")
        ax.grid(alpha=0.3)
    for k in range(n, rows * cols):
        axes[k // cols][k % cols].axis("off")
    handles, labels = axes[0][0].get_legend_handles_labels()
    spare = axes[-1][-1] if n < rows * cols else axes[0][0]
    spare.legend(handles, labels, fontsize=8 if spare is not axes[0][0] else 7, title="jib stroke (lines fitted, "
                 "markers simulated)", title_fontsize=8, loc="center" if spare is not axes[0][0] else "best")
    fig.suptitle(f"{crane}: {quantity} at s_E = 0, simulated (markers) and fitted map (lines)")
    atomic_write_figure(fig, path, dpi=100)
    plt.close(fig)
    return Path(path)


def plot_parity(table, fmap, path: str | Path, crane: str, quantity: str = "f1") -> Path:
    """Parity plot: map f1 over model f1 [Hz] for every fitted row, coloured by extension, with the 1:1 line
    and a +-5 % band (points above the line: the map reads high, the unsafe side for the filter)."""
    plt = pyplot()
    ok, _ = _ok_base(table)
    sim = ok["f1_hz"].to_numpy(float)
    fit = fmap.lowest_frequency_hz(ok["lift_stroke_m"].to_numpy(float), ok["jib_stroke_m"].to_numpy(float),
                                   ok["tip_mass_kg"].to_numpy(float), ok["extension_m"].to_numpy(float))
    fig, ax = plt.subplots(figsize=(6.2, 5.6), constrained_layout=True)
    lo, hi = (float(min(sim.min(), fit.min())), float(max(sim.max(), fit.max()))) if sim.size else (0.0, 1.0)
    pad = 0.05 * (hi - lo or 1.0)
    line = np.array([lo - pad, hi + pad])
    ax.fill_between(line, 0.95 * line, 1.05 * line, color="0.85", label="+-5 %")
    ax.plot(line, line, "k-", lw=1, label="map = model")
    exts = sorted(ok["extension_m"].unique())
    for s_e, c in zip(exts, plt.get_cmap("plasma")(np.linspace(0.0, 0.8, max(len(exts), 1))), strict=True):
        sel = (ok["extension_m"] == s_e).to_numpy()
        ax.plot(sim[sel], fit[sel], "o", color=c, ms=4, mec="k", mew=0.3, label=f"s_E = {s_e:g} m")
    ax.set_xlim(line)
    ax.set_ylim(line)
    ax.set_aspect("equal")
    ax.set_xlabel(f"model {quantity} [Hz] (eigendata)")
    ax.set_ylabel(f"map {quantity} [Hz] (coefficient file)")
    ax.set_title(f"{crane}: parity of map and model ({len(sim)} fitted rows)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    atomic_write_figure(fig, path, dpi=100)
    plt.close(fig)
    return Path(path)


def plot_residuals(table, fmap, path: str | Path, crane: str, quantity: str = "f1") -> Path:
    """Residual map (fitted - simulated [Hz]) over (X, Y) for each tip mass (extension 0)."""
    plt = pyplot()
    _, base = _ok_base(table)
    masses = sorted(base["tip_mass_kg"].unique())
    n = max(1, len(masses))
    cols = min(n, 3)
    rows = math.ceil(n / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.4 * cols + 1.0, 3.6 * rows), squeeze=False,
                             constrained_layout=True)
    r_all = fmap.lowest_frequency_hz(base["lift_stroke_m"].to_numpy(), base["jib_stroke_m"].to_numpy(),
                                     base["tip_mass_kg"].to_numpy()) - base["f1_hz"].to_numpy()
    lim = float(np.max(np.abs(r_all))) if r_all.size else 1.0
    lim = lim if lim > 0 else 1e-12
    sc = None
    for k, m in enumerate(masses):
        ax = axes[k // cols][k % cols]
        sel = (base["tip_mass_kg"] == m).to_numpy()
        sc = ax.scatter(base["lift_stroke_m"][sel], base["jib_stroke_m"][sel], c=r_all[sel], cmap="coolwarm",
                        vmin=-lim, vmax=lim, s=60, edgecolor="k")
        ax.set_xlabel("lift stroke X [m]")
        ax.set_ylabel("jib stroke Y [m]")
        ax.set_title(f"tip mass {m:g} kg")
    for k in range(n, rows * cols):
        axes[k // cols][k % cols].axis("off")
    if sc is not None:
        fig.colorbar(sc, ax=axes.ravel().tolist(), label="residual fitted - simulated [Hz]")
    fig.suptitle(f"{crane}: {quantity} fit residuals")
    atomic_write_figure(fig, path, dpi=90)
    plt.close(fig)
    return Path(path)


def plot_extension(table, fmap, path: str | Path, crane: str, quantity: str = "f1") -> Path | None:
    """f1 over the extension stroke [m] at each pose with s_E > 0 data: simulated (dots) and fitted (lines)."""
    ok, _ = _ok_base(table)
    if not (ok["extension_m"] > 0).any():
        return None
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(9.0, 5.0), constrained_layout=True)
    masses = sorted(ok["tip_mass_kg"].unique())
    mid = ok[ok["tip_mass_kg"] == masses[len(masses) // 2]]
    for (x, y), g in mid.groupby(["lift_stroke_m", "jib_stroke_m"]):
        g = g.sort_values("extension_m")
        if len(g) < 2:
            continue
        line = ax.plot(g["extension_m"], g["f1_hz"], "o")[0]
        ax.plot(g["extension_m"], fmap.lowest_frequency_hz(x, y, g["tip_mass_kg"].to_numpy(), g["extension_m"].to_numpy()),
                "-", color=line.get_color(), label=f"X={x:.3g} m, Y={y:.3g} m")
    ax.set_xlabel("extension stroke s_E [m]")
    ax.set_ylabel(f"{quantity} [Hz]")
    ax.set_title(f"{crane}: {quantity} over extension, tip mass {mid['tip_mass_kg'].iloc[0]:g} kg\n"
                 "dots simulated, lines fitted (eq. 3.23, one k_E)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    atomic_write_figure(fig, path, dpi=100)
    plt.close(fig)
    return Path(path)


def _fmt(v: Any) -> str:
    if v is None:
        return "n/a"
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def error_table_md(coeffs: Mapping[str, Any]) -> str:
    """Markdown fit-error table (per mass and overall) from a coefficient-file dict."""
    e = coeffs["fit_errors"]
    lines = ["| tip mass [kg] | n | min [Hz] | max [Hz] | RMS [Hz] | CV RMS [Hz] |", "|---|---|---|---|---|---|"]
    for p in e.get("per_mass") or []:
        lines.append(f"| {p['tip_mass_kg']:g} | {p['count']} | {_fmt(p['min_hz'])} | {_fmt(p['max_hz'])} | "
                     f"{_fmt(p['rms_hz'])} | {_fmt(p['cv_rms_hz'])} |")
    o = e["overall"]
    lines.append(f"| all | {o['count']} | {_fmt(o['min_hz'])} | {_fmt(o['max_hz'])} | {_fmt(o['rms_hz'])} | "
                 f"{_fmt(e['cv_rms_hz'])} |")
    x = e.get("extension") or {}
    if x.get("count"):
        lines.append(f"| extension rows (s_E > 0) | {x['count']} | {_fmt(x['min_hz'])} | {_fmt(x['max_hz'])} | "
                     f"{_fmt(x['rms_hz'])} | |")
    return "\n".join(lines)


#: Per family: plot-file prefix, axis name and section title of the report.
_FAMILY_REPORT = {"vertical": ("", "f1", None), "lateral": ("lateral_", "f_lateral", "Lateral map")}


def _family_section(out: Path, table, coeffs: Mapping[str, Any], fit_summary: Mapping[str, Any], family: str,
                    crane: str) -> list[str]:
    """Plots and report lines of one family's map (the vertical family's are the report's main sections)."""
    pre, qty, title = _FAMILY_REPORT[family]
    sec = map_section(coeffs, family)
    fs = (fit_summary.get("families") or {}).get(family, fit_summary)
    fmap = FrequencyMap.from_dict(coeffs, family=family)
    rows = family_table(table, family)
    fit_rows = rows[rows["point_id"].isin(fs.get("fitted_point_ids", rows["point_id"]))]
    grid_rows = fit_rows[fit_rows["grid"].astype(bool)] if "grid" in fit_rows.columns else fit_rows
    plot_surfaces(grid_rows, fmap, out / f"{pre or 'f1_'}surfaces.png", crane, qty)
    plot_parity(fit_rows, fmap, out / f"{pre}parity.png", crane, qty)
    plot_residuals(fit_rows, fmap, out / f"{pre}residuals.png", crane, qty)
    ext = plot_extension(grid_rows, fmap, out / f"{pre}extension.png", crane, qty)
    lines = [] if title is None else [f"# {title}", "", f"The {family} family's lowest frequency "
                                      f"`{FAMILY_COLUMNS[family]}` [Hz], fitted as the vertical one is.", ""]
    ho_plot = None
    ho = fit_summary.get("holdout_table")
    if ho is not None and sec.get("validation"):
        ho_plot = plot_heldout(ho, fmap, out / f"{pre}heldout_error.png", crane, FAMILY_COLUMNS[family], qty)
    lines += heldout_lines(sec, fs, qty, None if ho_plot is None else ho_plot.name)
    lines += selection_lines(sec, fit_summary.get("refine") if family == "vertical" else None)
    lines += validity_lines(sec, fs, qty) + _fit_lines(sec, fs) + residual_lines(fit_rows, fmap, qty)
    return lines + _plot_lines(ext is not None, pre, qty)


def write_report(out_dir: str | Path, table, coeffs: Mapping[str, Any], sweep_summary: Mapping[str, Any],
                 fit_summary: Mapping[str, Any]) -> Path:
    """Write the PNG plots and ``report.md`` into ``out_dir``.

    Parameters
    ----------
    out_dir : str or Path
        Output directory of the run.
    table : pandas.DataFrame
        The eigendata table of the run (all statuses).
    coeffs : mapping
        The coefficient-file dict (:func:`freqmap.fit.coefficient_file.coeffs_from_fits`); one report part
        per map it holds.
    sweep_summary, fit_summary : mapping
        Summaries of the sweep (:func:`freqmap.sweep.run.run_sweep`) and of the fit step
        (:func:`freqmap.pipeline.fit_eigendata`: counts per extension, k_E source, variant sha256; per
        family under ``"families"``).

    Returns
    -------
    Path
        ``report.md``.
    """
    out = Path(out_dir)
    crane = coeffs["crane"]
    fams = map_families(coeffs)
    lines = [f"# freqmap run: {crane}", "", f"Spec `{fit_summary.get('spec', '')}`, evaluator "
             f"`{fit_summary.get('evaluator', '')}`, model {fit_summary.get('dimension', 'planar')}; maps: "
             f"{', '.join(fams)}.", ""]
    k = (coeffs.get("model") or {}).get("slew_stiffness_n_m_rad")
    if k:
        lines += [f"Slew drive: k_slew = {k:.4g} N m/rad at slew angle {coeffs['model']['slew_angle_deg']:g} deg, "
                  "computed by the model from the variant's [slew] and [hydraulics] "
                  "(`freqmap.model.slew_stiffness_n_m_rad`, the one source of the figure).", ""]
    lines += _sweep_lines(sweep_summary) + _family_section(out, table, coeffs, fit_summary, "vertical", crane)
    for fam in fams[1:]:
        lines += _family_section(out, table, coeffs, fit_summary, fam, crane)
    lines += provenance_lines(coeffs, fit_summary) + _point_tables(sweep_summary)
    inputs = dict(coeffs.get("provenance", {}).get("inputs", {}))
    rec = provenance_record({k: e["path"] for k, e in inputs.items() if isinstance(e, dict) and e.get("path")})
    return atomic_write_text(out / "report.md", "\n".join(lines) + markdown_block(rec))


def _sweep_lines(s: Mapping[str, Any]) -> list[str]:
    """The report's "Sweep" section: point counts, mode-tracking flags, time and executor."""
    return [
        "## Sweep",
        "",
        f"- points: {s.get('n_points')} (ok {s.get('ok')}, failed {s.get('failed')}, skipped {s.get('skipped')} "
        "outside the workspace)",
        f"- mode tracking: {s.get('n_mode_flagged', 0)} point(s) flagged (lowest mode switched family or f1 jumped)",
        f"- time: {_fmt(s.get('elapsed_s'))} s, {_fmt(s.get('points_per_s'))} points/s, executor "
        f"{s.get('executor', 'n/a')} with {s.get('workers', 'n/a')} worker(s)",
        "",
    ]


def _fit_lines(coeffs: Mapping[str, Any], fit_summary: Mapping[str, Any]) -> list[str]:
    """The report's "Fit" section: rows used, bases, k_E (eq. 3.23), glitches and the training-error table."""
    if coeffs.get("form") == "polynomial":
        p = coeffs["polynomial"]
        basis = (f"- polynomial `{p['name']}`: {len(p['exponents'])} terms, target {p['target']}, mass transform "
                 f"{p['mass_transform']}" + (f" (m_offset {p['m_offset_kg']:g} kg)"
                                              if p["mass_transform"] == "inverse_sqrt" else ""))
    else:
        basis = (f"- stage 1 `{coeffs['stage1_basis']['name']}`, stage 2 `{coeffs['stage2_basis']['name']}`, "
                 f"m_offset {coeffs['m_offset_kg']:g} kg")
    return [
        "## Fit",
        "",
        f"- rows fitted: {fit_summary.get('n_fitted')}; excluded: {fit_summary.get('n_failed')} failed, "
        f"{fit_summary.get('n_skipped')} skipped, {fit_summary.get('n_mode_flagged_excluded', 0)} mode-flagged, "
        f"{coeffs['fit_errors'].get('excluded_glitch_points', 0)} glitch point(s)",
        basis,
        f"- rows: {fit_summary.get('n_grid_rows', fit_summary.get('n_fitted'))} grid, "
        f"{fit_summary.get('n_refine_rows', 0)} refinement",
        f"- glitches flagged: {len(coeffs.get('glitches', []))}",
        "",
        training_note(),
        "",
        error_table_md(coeffs),
        "",
    ]


def _plot_lines(with_extension: bool, prefix: str = "", quantity: str = "f1") -> list[str]:
    """The "Plots" section of a family's map (the extension plot only when the data have s_E > 0)."""
    surf = f"{prefix or 'f1_'}surfaces.png"
    lines = [
        "## Plots" if not prefix else f"## Plots ({quantity})",
        "",
        f"Simulated (markers) and fitted (lines) {quantity} per tip mass, s_E = 0 (thesis Figure 3.7):",
        "",
        f"![{quantity} surfaces]({surf})",
        "",
        "Parity of map and model, every fitted row:",
        "",
        f"![parity]({prefix}parity.png)",
        "",
        "Residuals:",
        "",
        f"![residuals]({prefix}residuals.png)",
        "",
    ]
    if with_extension:
        lines += ["Extension:", "", f"![extension]({prefix}extension.png)", ""]
    return lines


def _point_tables(s: Mapping[str, Any]) -> list[str]:
    """Tables of the mode-flagged and of the failed points (the first 50 of each), when there are any."""
    lines: list[str] = []
    flagged = s.get("mode_flagged") or []
    if flagged:
        lateral = any("lateral_mode_flag" in f for f in flagged) or "lateral" in (s.get("families") or [])
        head = "| point | X [m] | Y [m] | s_E [m] | m [kg] | f1 [Hz] | flag |" + (
            " f_lateral [Hz] | lateral flag |" if lateral else "")
        lines += ["## Mode-tracking flags", "", head, "|---" * (9 if lateral else 7) + "|"]
        for f in flagged[:50]:
            row = (f"| {f['point_id']} | {f['lift_stroke_m']:g} | {f['jib_stroke_m']:g} | {f['extension_m']:g} | "
                   f"{f['tip_mass_kg']:g} | {_fmt(f.get('f1_hz'))} | {f.get('mode_flag', '')} |")
            if lateral:
                row += f" {_fmt(f.get('f_lateral_1_hz'))} | {f.get('lateral_mode_flag', '')} |"
            lines.append(row)
        lines.append("")
    failed = s.get("failed_points") or []
    if failed:
        lines += ["## Failed points", "", "| point | X [m] | Y [m] | s_E [m] | m [kg] | error |", "|---|---|---|---|---|---|"]
        lines += [f"| {f['point_id']} | {f['lift_stroke_m']:g} | {f['jib_stroke_m']:g} | {f['extension_m']:g} | "
                  f"{f['tip_mass_kg']:g} | {f['error'][:120]} |" for f in failed[:50]]
        lines.append("")
    return lines
