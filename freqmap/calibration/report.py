"""The calibration report: markdown tables, two plots and the full result as JSON.

:func:`write_report` writes ``report.md``, ``scatter.png`` (model vs. reference f1), ``residual_maps.png``
(residual over the stroke grid per tip mass; also for the held-out calibration) and ``calibration.json``.
"""

from __future__ import annotations

import io
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from freqmap._io import atomic_write_bytes, atomic_write_json, atomic_write_text, to_jsonable
from freqmap.calibration.least_squares import CalibrationResult
from freqmap.report.plotting import pyplot

__all__ = ["plot_residual_maps", "plot_scatter", "report_markdown", "write_report"]

#: Resolution of the report's images [dots per inch].
DPI = 110


def _save(fig: Any, path: str | Path, **kw: Any) -> Path:
    """Render ``fig`` as PNG and write it atomically."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI, **kw)
    pyplot().close(fig)
    return atomic_write_bytes(path, buf.getvalue())


def plot_scatter(result: CalibrationResult, path: str | Path, prior: np.ndarray | None = None) -> Path:
    """Predicted vs reference f1 [Hz]: unflagged, flagged, failed (and the prior model's f1 [Hz] if given)."""
    plt = pyplot()
    pts = result.points
    fig, ax = plt.subplots(figsize=(5.5, 5.2))
    lo = float(np.nanmin([pts.f1_hz.min(), np.nanmin(pts.f1_model_hz)])) * 0.9
    hi = float(np.nanmax([pts.f1_hz.max(), np.nanmax(pts.f1_model_hz)])) * 1.05
    if prior is not None:
        ax.scatter(pts.f1_hz, prior, s=10, c="0.7", label="prior model")
        hi = max(hi, float(np.nanmax(prior)) * 1.05)
    ok = ~pts.flagged & ~pts.failed
    ax.plot([lo, hi], [lo, hi], "k-", lw=0.8)
    ax.scatter(pts.f1_hz[ok & pts.fitted_on], pts.f1_model_hz[ok & pts.fitted_on], s=14, label="calibrated (fitted)")
    if (ok & ~pts.fitted_on).any():
        ax.scatter(pts.f1_hz[ok & ~pts.fitted_on], pts.f1_model_hz[ok & ~pts.fitted_on], s=18, marker="s",
                   label="calibrated (held out)")
    if pts.flagged.any():
        ax.scatter(pts.f1_hz[pts.flagged], pts.f1_model_hz[pts.flagged], s=36, marker="x", c="red",
                   label="flagged reference glitch")
    ax.set_xlim(lo, hi)
    ax.set_ylim(lo, hi)
    ax.set_xlabel(f"reference f1 ({result.reference_crane}, thesis Appendix A) [Hz]")
    ax.set_ylabel("model f1 [Hz]")
    ax.set_title(f"{result.crane}: RMS {result.metrics['fit_unflagged']['rms_hz']:.3f} Hz (unflagged)")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return _save(fig, path)


def plot_residual_maps(result: CalibrationResult, path: str | Path) -> Path:
    """Residual model - reference [Hz] over (lift stroke X [m], jib stroke Y [m]), one panel per tip mass."""
    plt = pyplot()
    pts = result.points
    masses = sorted(set(pts.tip_mass_kg))
    n = len(masses)
    fig, axes = plt.subplots(1, n, figsize=(3.1 * n + 0.8, 3.4), squeeze=False, sharey=True)
    r = pts.residual_hz.to_numpy()
    vmax = float(np.nanmax(np.abs(r[~pts.flagged.to_numpy()]))) if np.isfinite(r).any() else 0.1
    vmax = max(vmax, 1e-3)
    sc = None
    for ax, mm in zip(axes[0], masses, strict=True):
        d = pts[pts.tip_mass_kg == mm]
        sc = ax.scatter(d.lift_stroke_m, d.jib_stroke_m, c=d.residual_hz, cmap="coolwarm", vmin=-vmax, vmax=vmax,
                        s=160, marker="s", edgecolors="k", linewidths=0.3)
        for _, row in d.iterrows():
            if row.flagged:
                ax.scatter([row.lift_stroke_m], [row.jib_stroke_m], marker="x", c="k", s=70)
            if row.failed:
                ax.scatter([row.lift_stroke_m], [row.jib_stroke_m], marker="o", facecolors="none", edgecolors="k", s=90)
        held = "" if bool(d.fitted_on.iloc[0]) else " (held out)"
        ax.set_title(f"tip mass {mm:g} kg{held}", fontsize=9)
        ax.set_xlabel("lift stroke X [m]")
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("jib stroke Y [m]")
    fig.colorbar(sc, ax=axes[0].tolist(), label="model - reference f1 [Hz] (x: flagged, o: failed)")
    fig.suptitle(f"{result.crane}: f1 residual over the reference grid", fontsize=10)
    return _save(fig, path, bbox_inches="tight")


# ================================================================================================
# Markdown
# ================================================================================================
def _md_table(header: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    def f(v: Any) -> str:
        if isinstance(v, float):
            return "n/a" if not math.isfinite(v) else f"{v:.4g}"
        return str(v)

    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(f(v) for v in row) + " |" for row in rows]
    return "\n".join(out)


def _parameters_section(result: CalibrationResult) -> list[str]:
    lines = ["## Fitted parameters", "",
             _md_table(["figure", "unit", "prior", "plausible range", "scale", "fitted", "std error", "rel. std error"],
                       [(f"`{p.path}`", p.unit, p.prior, f"[{p.lo:g}, {p.hi:g}]", "log10" if p.log else "linear",
                         result.fitted[p.path], result.std_error[p.path]["std_error"],
                         f"{100 * result.std_error[p.path]['rel_std_error']:.2f} %") for p in result.parameters]), "",
             "Correlations (from the Jacobian at the solution):", "",
             _md_table(["", *[f"`{p.path}`" for p in result.parameters]],
                       [(f"`{p.path}`", *[f"{c:+.3f}" for c in row]) for p, row in zip(result.parameters,
                                                                                      result.correlation, strict=True)]),
             ""]
    if result.warnings:
        lines += ["**Warnings**", ""] + [f"- {w}" for w in result.warnings] + [""]
    return lines


def _error_section(result: CalibrationResult, prior_metrics: dict | None) -> list[str]:
    m = result.metrics
    rows = []
    if prior_metrics:
        rows.append(("prior variant, all points", prior_metrics["n"], prior_metrics["rms_hz"], prior_metrics["max_hz"]))
    rows += [("calibrated, unflagged fitted points (headline)", m["fit_unflagged"]["n"], m["fit_unflagged"]["rms_hz"],
              m["fit_unflagged"]["max_hz"]),
             ("calibrated, all fitted points", m["fit_all"]["n"], m["fit_all"]["rms_hz"], m["fit_all"]["max_hz"])]
    return ["## Error (model - reference f1)", "",
            _md_table(["set", "n", "RMS [Hz]", "max [Hz]"], rows), "",
            _md_table(["tip mass [kg]", "fitted on", "n unflagged", "RMS unflagged [Hz]", "max unflagged [Hz]",
                       "RMS all [Hz]", "max all [Hz]"],
                      [(d["tip_mass_kg"], "yes" if d["fitted_on"] else "held out", d["unflagged_n"],
                        d["unflagged_rms_hz"], d["unflagged_max_hz"], d["all_rms_hz"], d["all_max_hz"])
                       for d in m["per_mass"]]), ""]


def _holdout_section(holdout: CalibrationResult) -> list[str]:
    hm = holdout.metrics
    return ["## Held-out masses (validation)", "",
            f"Calibrated again on tip masses {holdout.fit_masses_kg} kg only; error on the held-out masses "
            f"{holdout.holdout_masses_kg} kg: RMS {hm['holdout_all']['rms_hz']:.4f} Hz, max "
            f"{hm['holdout_all']['max_hz']:.4f} Hz on all {hm['holdout_all']['n']} held-out points; RMS "
            f"{hm['holdout_unflagged']['rms_hz']:.4f} Hz, max {hm['holdout_unflagged']['max_hz']:.4f} Hz on the "
            f"{hm['holdout_unflagged']['n']} not flagged in the calibration on all masses. Fitted values there: " +
            ", ".join(f"`{p}` = {v:.4g}" for p, v in holdout.fitted.items()) + ".", ""]


def _trapped_section(trapped_table: list[dict]) -> list[str]:
    return ["## Hydraulic representation at the linearisation point (`hydraulics.trapped_chambers`)", "",
            "Each option calibrated with the same parameters; ranked by RMS on the points no option flagged.", "",
            _md_table(["option", "rank", "RMS common [Hz]", "n common", "RMS unflagged [Hz]", "max unflagged [Hz]",
                       "RMS all [Hz]", "max all [Hz]", "flagged", "fitted values"],
                      [(t["trapped_chambers"], t["rank"], t["common"]["rms_hz"], t["common"]["n"],
                        t["unflagged"]["rms_hz"], t["unflagged"]["max_hz"], t["all"]["rms_hz"], t["all"]["max_hz"],
                        t["n_flagged"], ", ".join(f"{v:.3g}" for v in t["fitted"].values()))
                       for t in sorted(trapped_table, key=lambda t: t["rank"])]), ""]


def _points_sections(result: CalibrationResult) -> list[str]:
    lines = ["## Flagged reference points (excluded from the headline)", ""]
    if result.flagged:
        lines += [_md_table(["X [m]", "Y [m]", "s_E [m]", "m [kg]", "reference f1 [Hz]", "model f1 [Hz]",
                             "residual [Hz]", "reason", "deviation [Hz]", "threshold [Hz]"],
                            [(f["lift_stroke_m"], f["jib_stroke_m"], f["extension_m"], f["tip_mass_kg"], f["f1_ref_hz"],
                              f["f1_model_hz"], f["residual_hz"], f["reason"], f["deviation_hz"], f["threshold_hz"])
                             for f in result.flagged]), "",
                  "`mass-trend`: off the line of 1/f1^2 over tip mass through the other masses at the pose "
                  "(reference data only); `model-residual`: outlier of the robust fit.", ""]
    else:
        lines += ["none", ""]
    if result.failed:
        lines += ["## Points where the model failed (excluded)", "",
                  _md_table(["X [m]", "Y [m]", "m [kg]", "error"],
                            [(f["lift_stroke_m"], f["jib_stroke_m"], f["tip_mass_kg"], f["error"][:120])
                             for f in result.failed]), ""]
    return lines


def report_markdown(result: CalibrationResult, trapped_table: list[dict] | None = None,
                    holdout: CalibrationResult | None = None, prior_metrics: dict | None = None,
                    variant_path: str | None = None, images: Sequence[str] = ()) -> str:
    """Markdown calibration report (parameters, errors, identifiability, glitches, trapped chambers, held-out).

    Parameters
    ----------
    result : CalibrationResult
    trapped_table : list of dict, optional
        From :func:`freqmap.calibration.compare_trapped_chambers`.
    holdout : CalibrationResult, optional
        From :func:`freqmap.calibration.holdout_validation`.
    prior_metrics : dict, optional
        :func:`freqmap.calibration.residual_stats` of the prior variant.
    variant_path : str, optional
        The calibrated variant file written.
    images : sequence of str
        Image files to link (by file name, beside the report).

    Returns
    -------
    str
    """
    m = result.metrics
    lines = [f"# Calibration of {result.crane} to {result.reference}", "",
             f"Date {result.date}; reference crane `{result.reference_crane}`; {m['n_points']} points, "
             f"{m['n_flagged']} flagged, {m['n_failed']} failed in the model; {result.nfev} residual evaluations "
             f"({result.n_vectors} parameter vectors), {result.time_s:.1f} s.", ""]
    if variant_path:
        lines += [f"Calibrated variant: `{variant_path}`", ""]
    if result.fixed_overrides:
        lines += ["Fixed for this calibration: " + ", ".join(f"`{k}` = {v!r}" for k, v in result.fixed_overrides.items()), ""]
    lines += _parameters_section(result)
    lines += _error_section(result, prior_metrics)
    if holdout is not None:
        lines += _holdout_section(holdout)
    if trapped_table:
        lines += _trapped_section(trapped_table)
    lines += _points_sections(result)
    for img in images:
        lines += [f"![{Path(img).stem}]({Path(img).name})", ""]
    return "\n".join(lines)


def write_report(out_dir: str | Path, result: CalibrationResult, trapped_table: list[dict] | None = None,
                 holdout: CalibrationResult | None = None, prior: np.ndarray | None = None,
                 prior_metrics: dict | None = None, variant_path: str | None = None) -> dict:
    """Write ``report.md``, ``scatter.png``, ``residual_maps.png`` and ``calibration.json`` to ``out_dir``.

    Parameters
    ----------
    out_dir : str or Path
        Report folder (created).
    result, trapped_table, holdout, prior_metrics, variant_path
        As for :func:`report_markdown`.
    prior : ndarray, optional
        The prior variant's f1 [Hz] at the reference points (grey in the scatter plot).

    Returns
    -------
    dict
        ``{"report": path, "images": [paths], "json": path}``.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    imgs = [str(plot_scatter(result, out / "scatter.png", prior)), str(plot_residual_maps(result, out / "residual_maps.png"))]
    if holdout is not None:
        imgs.append(str(plot_residual_maps(holdout, out / "holdout_residual_maps.png")))
    md = report_markdown(result, trapped_table, holdout, prior_metrics, variant_path, imgs)
    atomic_write_text(out / "report.md", md)
    doc = {"calibration": result.to_dict(), "trapped_chambers": trapped_table,
           "holdout": None if holdout is None else {k: v for k, v in holdout.to_dict().items() if k != "points"}}
    atomic_write_json(out / "calibration.json", to_jsonable(doc))
    return {"report": str(out / "report.md"), "images": imgs, "json": str(out / "calibration.json")}
