"""Run report: PNG plots (matplotlib Agg) and a short ``report.md`` for one crane's sweep and fit.

Plots (axis labels with units):

* ``f1_surfaces.png`` - for each tip mass, the simulated f1 over (X, Y) next to the fitted surface, as in the
  thesis's Figure 3.7 (simulated points as a surface over the grid, fitted surface on a fine grid);
* ``residuals.png`` - residual map (fitted - simulated [Hz]) over (X, Y) for each tip mass;
* ``extension.png`` - f1 over the extension stroke s_E (only when the data contain s_E > 0).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from freqmap._io import atomic_write_text
from freqmap.report.plotting import pyplot
from freqmap.runtime import FrequencyMap

__all__ = ["plot_surfaces", "plot_residuals", "plot_extension", "error_table_md", "write_report"]


def _ok_base(table):
    """The status-ok rows, and those of them at zero extension."""
    t = table[table["status"].astype(str) == "ok"]
    return t, t[t["extension_m"] == 0]


def plot_surfaces(table, fmap, path: str | Path, crane: str) -> Path:
    """Simulated vs fitted f1 surfaces over (X, Y) per tip mass (thesis Figure 3.7).

    Parameters
    ----------
    table : pandas.DataFrame
        Eigendata (status ok rows with extension 0 are plotted).
    fmap : freqmap.runtime.frequency_map.FrequencyMap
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
    fig = plt.figure(figsize=(10, 3.6 * n))
    (xl, xh), (yl, yh) = fmap.box["lift_stroke_m"], fmap.box["jib_stroke_m"]
    xg, yg = np.meshgrid(np.linspace(xl, xh, 30), np.linspace(yl, yh, 30))
    for i, m in enumerate(masses):
        sub = base[base["tip_mass_kg"] == m]
        piv = sub.pivot_table(index="jib_stroke_m", columns="lift_stroke_m", values="f1_hz")
        fx, fy = np.meshgrid(piv.columns.to_numpy(float), piv.index.to_numpy(float))
        zf = fmap.lowest_frequency_hz(xg, yg, np.full_like(xg, m))
        zlim = (min(np.nanmin(piv.to_numpy()), zf.min()), max(np.nanmax(piv.to_numpy()), zf.max()))
        for j, (title, X, Y, Z) in enumerate((("simulated", fx, fy, piv.to_numpy(float)),
                                              ("fitted", xg, yg, zf))):
            ax = fig.add_subplot(n, 2, 2 * i + j + 1, projection="3d")
            if Z.shape[0] >= 2 and Z.shape[1] >= 2:
                ax.plot_surface(X, Y, Z, cmap="viridis", vmin=zlim[0], vmax=zlim[1], edgecolor="k", linewidth=0.2)
            if j == 0:
                ax.scatter(sub["lift_stroke_m"], sub["jib_stroke_m"], sub["f1_hz"], color="k", s=6)
            ax.set_zlim(*zlim)
            ax.set_xlabel("lift stroke X [m]")
            ax.set_ylabel("jib stroke Y [m]")
            ax.set_zlabel("f1 [Hz]")
            ax.set_title(f"{crane}: {title}, tip mass {m:g} kg")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return Path(path)


def plot_residuals(table, fmap, path: str | Path, crane: str) -> Path:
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
    fig.suptitle(f"{crane}: fit residuals")
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return Path(path)


def plot_extension(table, fmap, path: str | Path, crane: str) -> Path | None:
    """f1 over the extension stroke [m] at each pose with s_E > 0 data: simulated (dots) and fitted (lines)."""
    ok, _ = _ok_base(table)
    if not (ok["extension_m"] > 0).any():
        return None
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.5, 4.2))
    mid = ok[ok["tip_mass_kg"] == sorted(ok["tip_mass_kg"].unique())[len(ok["tip_mass_kg"].unique()) // 2]]
    for (x, y), g in mid.groupby(["lift_stroke_m", "jib_stroke_m"]):
        g = g.sort_values("extension_m")
        if len(g) < 2:
            continue
        line = ax.plot(g["extension_m"], g["f1_hz"], "o")[0]
        ax.plot(g["extension_m"], fmap.lowest_frequency_hz(x, y, g["tip_mass_kg"].to_numpy(), g["extension_m"].to_numpy()),
                "-", color=line.get_color(), label=f"X={x:.3g} m, Y={y:.3g} m")
    ax.set_xlabel("extension stroke s_E [m]")
    ax.set_ylabel("f1 [Hz]")
    ax.set_title(f"{crane}: f1 over extension, tip mass {mid['tip_mass_kg'].iloc[0]:g} kg (dots simulated, lines fitted)")
    ax.legend(fontsize=6, ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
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
    for p in e["per_mass"]:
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
        The coefficient-file dict (:func:`freqmap.fit.coefficient_file.coeffs_from_fit`).
    sweep_summary, fit_summary : mapping
        Summaries of the sweep (:func:`freqmap.sweep.run.run_sweep`) and of the fit step.

    Returns
    -------
    Path
        ``report.md``.
    """
    out = Path(out_dir)
    crane = coeffs["crane"]
    fmap = FrequencyMap.from_dict(coeffs)
    fit_rows = table[table["point_id"].isin(fit_summary.get("fitted_point_ids", table["point_id"]))]
    plot_surfaces(fit_rows, fmap, out / "f1_surfaces.png", crane)
    plot_residuals(fit_rows, fmap, out / "residuals.png", crane)
    ext = plot_extension(fit_rows, fmap, out / "extension.png", crane)
    lines = [f"# freqmap run: {crane}", "", f"Spec `{fit_summary.get('spec', '')}`, evaluator "
             f"`{fit_summary.get('evaluator', '')}`.", ""]
    lines += _sweep_lines(sweep_summary) + _fit_lines(coeffs, fit_summary) + _plot_lines(ext is not None)
    lines += _point_tables(sweep_summary)
    return atomic_write_text(out / "report.md", "\n".join(lines))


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
    """The report's "Fit" section: rows used, bases, k_E (eq. 3.23), glitches and the error table."""
    ext_d = coeffs["extension"]
    return [
        "## Fit",
        "",
        f"- rows fitted: {fit_summary.get('n_fitted')}; excluded: {fit_summary.get('n_failed')} failed, "
        f"{fit_summary.get('n_skipped')} skipped, {fit_summary.get('n_mode_flagged_excluded', 0)} mode-flagged, "
        f"{coeffs['fit_errors'].get('excluded_glitch_points', 0)} glitch point(s)",
        f"- stage 1 `{coeffs['stage1_basis']['name']}`, stage 2 `{coeffs['stage2_basis']['name']}`, "
        f"m_offset {coeffs['m_offset_kg']:g} kg",
        f"- k_E = {ext_d['k_e_hz_per_m']:.4g} Hz/m ({ext_d['source']}), applied for jib stroke in "
        f"[{ext_d['jib_stroke_range_m'][0]:.4g}, {ext_d['jib_stroke_range_m'][1]:.4g}] m",
        f"- glitches flagged: {len(coeffs.get('glitches', []))}",
        "",
        "Fit error, residual = fitted - simulated [Hz]:",
        "",
        error_table_md(coeffs),
        "",
    ]


def _plot_lines(with_extension: bool) -> list[str]:
    """The report's "Plots" section (the extension plot only when the data have s_E > 0)."""
    lines = [
        "## Plots",
        "",
        "Simulated vs fitted f1 (thesis Figure 3.7):",
        "",
        "![f1 surfaces](f1_surfaces.png)",
        "",
        "Residuals:",
        "",
        "![residuals](residuals.png)",
        "",
    ]
    if with_extension:
        lines += ["Extension:", "", "![extension](extension.png)", ""]
    return lines


def _point_tables(s: Mapping[str, Any]) -> list[str]:
    """Tables of the mode-flagged and of the failed points (the first 50 of each), when there are any."""
    lines: list[str] = []
    flagged = s.get("mode_flagged") or []
    if flagged:
        lines += ["## Mode-tracking flags", "", "| point | X [m] | Y [m] | s_E [m] | m [kg] | f1 [Hz] | flag |",
                  "|---|---|---|---|---|---|---|"]
        lines += [f"| {f['point_id']} | {f['lift_stroke_m']:g} | {f['jib_stroke_m']:g} | {f['extension_m']:g} | "
                  f"{f['tip_mass_kg']:g} | {f['f1_hz']:.4g} | {f['mode_flag']} |" for f in flagged[:50]]
        lines.append("")
    failed = s.get("failed_points") or []
    if failed:
        lines += ["## Failed points", "", "| point | X [m] | Y [m] | s_E [m] | m [kg] | error |", "|---|---|---|---|---|---|"]
        lines += [f"| {f['point_id']} | {f['lift_stroke_m']:g} | {f['jib_stroke_m']:g} | {f['extension_m']:g} | "
                  f"{f['tip_mass_kg']:g} | {f['error'][:120]} |" for f in failed[:50]]
        lines.append("")
    return lines
