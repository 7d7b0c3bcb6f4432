"""`freqmap tune` output: report.md, tune.json and the plots (residual curves, workspace heatmaps, failures)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd

from freqmap._io import atomic_write_figure, atomic_write_text, to_jsonable
from freqmap.report.plotting import pyplot
from freqmap.tune.candidates import Candidate, residual
from freqmap.tune.workspace import TuneResult

__all__ = ["TABLE_COLUMNS", "per_point_p95_pct", "plot_heatmaps", "plot_residual_curves", "plot_tradeoff",
           "tune_json", "write_simulated_report", "write_tune_report"]

#: table columns: key, header
TABLE_COLUMNS = (("label", "candidate"), ("worst_pct", "worst [%]"), ("p95_pct", "p95 [%]"),
                 ("nominal_worst_pct", "worst, no random error [%]"), ("failing_points", "failing points"),
                 ("delay_at_f1_min_s", "delay at f1 min [s]"), ("delay_at_f1_max_s", "delay at f1 max [s]"),
                 ("smoothing_at_f1_min_s", "smoothing at f1 min [s]"),
                 ("smoothing_at_f1_max_s", "smoothing at f1 max [s]"))


def per_point_p95_pct(r: TuneResult, name: str) -> np.ndarray:
    """95th percentile over each point's map-error distribution of candidate ``name`` [%]."""
    i = [c.name for c in r.candidates].index(name)
    return 100.0 * np.percentile(r.residual[i], 95, axis=1)


def plot_residual_curves(candidates: list[Candidate], path: Path, f_hz: float = 1.5, zeta_true: float = 0.0,
                         zeta_design: float = 0.0, limit_pct: float = 5.0, title: str = "") -> None:
    """Residual vibration [%] vs frequency error (f_map / f_true - 1) [%] of every candidate."""
    plt = pyplot()
    err = np.linspace(-0.5, 0.5, 1001)
    fig, ax = plt.subplots(figsize=(9, 5.5))
    for c in candidates:
        v = residual(c, f_hz * (1.0 + err), f_hz, zeta_true, zeta_design)
        ax.plot(100 * err, 100 * v, label=c.label, ls="-" if c.family == "shaper" else "--")
    ax.axhline(limit_pct, color="k", lw=0.8, ls=":")
    ax.set_ylim(0, 40)
    ax.set_xlabel("map error (f1 scheduled / f1 true - 1) [%]")
    ax.set_ylabel("residual vibration after a step [%]")
    ax.set_title(title or f"f1 = {f_hz:.3g} Hz, mode damping {zeta_true:.3g}, shaper design damping {zeta_design:.3g} "
                          "(off scale: ramps below their notches)", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, ncol=2)
    fig.tight_layout()
    atomic_write_figure(fig, path, dpi=110)
    plt.close(fig)


def _grid_panel(ax, pts: pd.DataFrame, values: np.ndarray, vmax: float, y_labels: bool = True):
    xs, ys = np.unique(pts["lift_stroke_m"]), np.unique(pts["jib_stroke_m"])
    z = np.full((len(ys), len(xs)), np.nan)
    for xv, yv, v in zip(pts["lift_stroke_m"], pts["jib_stroke_m"], values, strict=True):
        i, j = np.searchsorted(ys, yv), np.searchsorted(xs, xv)
        z[i, j] = v if np.isnan(z[i, j]) else max(z[i, j], v)  # worst over the extension strokes
    im = ax.imshow(z, origin="lower", cmap="viridis", vmin=0, vmax=vmax, aspect="auto")
    for i in range(len(ys)):
        for j in range(len(xs)):
            if np.isfinite(z[i, j]):
                ax.text(j, i, f"{z[i, j]:.1f}", ha="center", va="center", fontsize=7,
                        color="w" if z[i, j] < 0.6 * vmax else "k")
    ax.set_xticks(range(len(xs)), [f"{x:.3g}" for x in xs], fontsize=7)
    ax.set_yticks(range(len(ys)), [f"{y:.3g}" for y in ys] if y_labels else [], fontsize=7)
    return im


def plot_heatmaps(r: TuneResult, names: list[str], path: Path) -> None:
    """Per-point 95th-percentile residual [%] over (X, Y), one row per candidate, one column per tip mass."""
    plt = pyplot()
    pts = r.points
    masses = np.unique(pts["tip_mass_kg"])
    vals = {n: per_point_p95_pct(r, n) for n in names}
    vmax = max(2.0 * r.limit_pct, max(float(np.nanmax(v)) for v in vals.values()))
    vmax = min(vmax, 4.0 * r.limit_pct)
    fig, axes = plt.subplots(len(names), len(masses), figsize=(2.6 * len(masses) + 1, 2.6 * len(names) + 0.6),
                             squeeze=False)
    im = None
    label = {c.name: c.label for c in r.candidates}
    for a, n in enumerate(names):
        for b, m in enumerate(masses):
            sel = (pts["tip_mass_kg"] == m).to_numpy()
            im = _grid_panel(axes[a, b], pts[sel], vals[n][sel], vmax, y_labels=b == 0)
            axes[a, b].set_title(f"{label[n]}, m = {m:g} kg", fontsize=8)
            if b == 0:
                axes[a, b].set_ylabel("jib stroke Y [m]", fontsize=8)
            if a == len(names) - 1:
                axes[a, b].set_xlabel("lift stroke X [m]", fontsize=8)
    fig.colorbar(im, ax=axes, shrink=0.8, label="residual vibration, p95 over map error [%]")
    fig.suptitle(f"residual vibration over the workspace (limit {r.limit_pct:g} %; worst over s_E)", fontsize=10)
    atomic_write_figure(fig, path, dpi=100)
    plt.close(fig)


def _failures(r: TuneResult) -> list[dict]:
    out = []
    for c in r.candidates:
        p95 = per_point_p95_pct(r, c.name)
        bad = p95 > r.limit_pct
        pts = r.points[bad]
        where = ""
        if bad.any():
            by_m = pts.groupby("tip_mass_kg").size()
            where = ", ".join(f"{n} at {m:g} kg" for m, n in by_m.items())
        worst = int(np.argmax(p95))
        out.append({"candidate": c.name, "label": c.label, "failing_points": int(bad.sum()), "where": where,
                    "worst_point": {k: float(r.points.iloc[worst][k]) for k in
                                    ("lift_stroke_m", "jib_stroke_m", "extension_m", "tip_mass_kg", "f1_hz",
                                     "f_map_hz")} | {"p95_pct": float(p95[worst])}})
    return out


def tune_json(r: TuneResult, meta: dict) -> dict:
    """The tune result as a JSON-ready dict."""
    return to_jsonable({**meta, "limit_pct": r.limit_pct, "design_zeta": r.design_zeta,
                        "error_model": r.error_model.describe(), "recommendation": r.recommendation,
                        "table": r.table.to_dict(orient="records"), "failures": _failures(r),
                        "f1_range_hz": [float(r.points["f_map_hz"].min()), float(r.points["f_map_hz"].max())],
                        "points": int(len(r.points)), "error_samples_per_point": int(r.residual.shape[2])})


def _md_table(table: pd.DataFrame) -> str:
    head = "| " + " | ".join(h for _k, h in TABLE_COLUMNS) + " |"
    sep = "|" + "|".join("---" if k == "label" else "---:" for k, _h in TABLE_COLUMNS) + "|"
    rows = []
    for rec in table.to_dict(orient="records"):
        cells = []
        for k, _h in TABLE_COLUMNS:
            v = rec[k]
            cells.append(v if isinstance(v, str) else (f"{v}/{rec['points']}" if k == "failing_points" else f"{v:.3g}"))
        rows.append("| " + " | ".join(cells) + " |")
    return "\n".join([head, sep, *rows])


def write_tune_report(r: TuneResult, out_dir: Path, meta: dict) -> dict:
    """Write report.md, tune.json, residual_curves.png and heatmaps.png to ``out_dir``; returns the JSON dict."""
    out_dir.mkdir(parents=True, exist_ok=True)
    rec = r.recommendation["candidate"]
    names = [rec] + (["lp25"] if rec != "lp25" and "lp25" in [c.name for c in r.candidates] else [])
    f_mid = float(np.median(r.points["f1_hz"]))
    z_mid = float(np.median(r.points["zeta"]))
    plot_residual_curves(r.candidates, out_dir / "residual_curves.png", f_mid, z_mid, r.design_zeta, r.limit_pct)
    plot_heatmaps(r, names, out_dir / "heatmaps.png")
    doc = tune_json(r, {**meta, "plots": ["residual_curves.png", "heatmaps.png"]})
    fails = "\n".join(f"- **{f['label']}**: fails at {f['failing_points']} of {len(r.points)} points"
                      + (f" ({f['where']})" if f["where"] else "") for f in doc["failures"])
    defaults = "\n".join(f"- **{d['label']}** ({d['what']}): {d['verdict']}" for d in meta.get("defaults", [])) or "-"
    text = f"""# Command-filter tuning: {meta.get('crane', '')}

Coefficients `{meta.get('coeffs', '')}`, eigendata `{meta.get('eigendata', '')}` ({len(r.points)} operating points,
f1 {doc['f1_range_hz'][0]:.3g} .. {doc['f1_range_hz'][1]:.3g} Hz from the map).

Map error: {r.error_model.describe()}. Shapers designed for damping ratio {r.design_zeta:.4g} (the median of the
mode's); each point's own damping ratio rings. Residual vibration: |G(p)| at the mode's pole, as % of an
unfiltered step (see `freqmap.tune.candidates`); delay: mean delay of the step response; smoothing: its 5-95 %
transition time. Ramps are scored for a full-scale step (their best case).

## Recommendation

**{r.recommendation['label']}**. {r.recommendation['reason']}.

Rule: {r.recommendation['rule']}.

## Candidates

{_md_table(r.table)}

p95 and worst: over every (operating point, map-error sample), {r.residual.shape[2]} samples per point.
A candidate fails at a point when the 95th percentile over that point's map error exceeds {r.limit_pct:g} %.

## Where each candidate fails

{fails}

## The shipped defaults against the limit

{defaults}

## Plots

- `residual_curves.png`: residual vs map error at f1 = {f_mid:.3g} Hz, mode damping {z_mid:.3g}.
- `heatmaps.png`: per-point p95 residual over (X, Y) per tip mass for {', '.join(names)}.
"""
    atomic_write_text(out_dir / "report.md", text)
    atomic_write_text(out_dir / "tune.json", json.dumps(doc, indent=2) + "\n")
    return doc


def plot_tradeoff(sim: dict, path: Path, limit_pct: float) -> None:
    """Cycle time against sway for every candidate and cycle case; simulated against analytic residual."""
    plt = pyplot()
    fig, (a0, a1) = plt.subplots(1, 2, figsize=(12, 5.2))
    cyc = [r for r in sim["cases"] if "cycle_time_s" in r]
    for k, case in enumerate(dict.fromkeys((r["scenario"], r["case"]) for r in cyc)):
        rs = [r for r in cyc if (r["scenario"], r["case"]) == case]
        a0.scatter([1e3 * r["sway_rms_m"] for r in rs], [r["cycle_time_s"] for r in rs], marker="os^"[k % 3],
                   label=f"{case[0]} / {case[1]}")
        for r in rs:
            a0.annotate(r["label"], (1e3 * r["sway_rms_m"], r["cycle_time_s"]), fontsize=7, xytext=(3, 2),
                        textcoords="offset points")
    a0.set_xlabel("sway RMS at the grapple over the cycle [mm]")
    a0.set_ylabel("cycle time [s] (not finished: not shown)")
    a0.set_title("loading cycle: time against sway (lower left is better)", fontsize=9)
    a0.grid(alpha=0.3)
    if cyc:
        a0.legend(fontsize=7)
    summ = sim["summary"]
    floor = 0.05  # [%]: log axes; a residual below it is drawn at it
    x = [max(r["analytic_residual_p95_pct"], floor) for r in summ]
    y = [max(r["simulated_residual_p95_pct"], floor) for r in summ]
    a1.scatter(x, y)
    for r, xi, yi in zip(summ, x, y, strict=True):
        a1.annotate(r["label"], (xi, yi), fontsize=7, xytext=(3, 2), textcoords="offset points")
    finite = [v for v in x + y if np.isfinite(v)]
    top = max(finite + [2 * limit_pct]) if finite else 2 * limit_pct
    a1.plot([floor, top], [floor, top], color="0.5", lw=0.8, ls="--")
    a1.axhline(limit_pct, color="k", lw=0.8, ls=":")
    a1.set_xscale("log")
    a1.set_yscale("log")
    a1.set_xlabel("analytic residual, p95 over the step cases [%]")
    a1.set_ylabel("simulated residual, p95 over the step cases [%]")
    a1.set_title("step: simulated against analytic (dashed: equal; dotted: limit)", fontsize=9)
    a1.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _fmt(v, scale: float = 1.0, nd: int = 3) -> str:
    return "-" if v is None or (isinstance(v, float) and not np.isfinite(v)) else f"{v * scale:.{nd}g}"


def write_simulated_report(doc: dict, sim: dict, rec: dict, out_dir: Path) -> dict:
    """Add the scores in time (:mod:`freqmap.tune.scored`) to tune.json and report.md, and tradeoff.png."""
    plot_tradeoff(sim, out_dir / "tradeoff.png", doc["limit_pct"])
    doc = {**doc, "analytic_recommendation": doc["recommendation"], "recommendation": rec,
           "simulate": sim, "plots": [*doc["plots"], "tradeoff.png"]}
    head = ("| candidate | simulated residual p95 [%] | at the scenario's pose [%] | analytic p95 [%] | "
            "cycles done | mean cycle time [s] | mean sway RMS [mm] |")
    body = [f"| {r['label']} | {_fmt(r['simulated_residual_p95_pct'])} | {_fmt(r['simulated_residual_at_scenario_pct'])} "
            f"| {_fmt(r['analytic_residual_p95_pct'])} | {r['cycles_done']}/{r['cycles']} | "
            f"{_fmt(r['cycle_time_mean_s'], 1, 4)} | {_fmt(r['sway_rms_mean_m'], 1e3)} |" for r in sim["summary"]]
    dis = sim["disagreements"]
    dis_text = ("\n".join(f"- {d['candidate']} on {d['scenario']} / {d['case']} ({d['tip_mass_kg']:g} kg): simulated "
                          f"{d['simulated_residual_pct']:.2f} %, analytic {d['analytic_residual_pct']:.2f} % "
                          f"({d['difference_points']:+.1f} points)" for d in dis)
                if dis else "- none beyond the threshold")
    a = doc["analytic_recommendation"]
    text = f"""

## Scored in time (`--score simulate`)

Every candidate ran as a controller of `freqmap simulate` (the time-domain crane, the runtime filter in the loop,
the payload estimate) on {', '.join(sim['scenarios'])}: {len(dict.fromkeys((r['scenario'], r['case']) for r in sim['cases']))} cases
(poses and tip masses; `freqmap.tune.scored`), the coefficient file above. Simulated residual: RMS of the lift-
pressure vibration after the stop as % of the raw command's in the same case.

**Recommendation by the simulated scores: {rec['label']}.** {rec['reason']}.

Rule: {rec['rule']}. The analytic recommendation was {a['label']}.

{head}
|---|---:|---:|---:|---:|---:|---:|
{chr(10).join(body)}

Where the analytic score disagrees with the simulated one by more than 2 percentage points:

{dis_text}

Plot: `tradeoff.png` (cycle time against sway for every candidate; simulated against analytic residual).
To reproduce a case with `freqmap simulate`, run the scenario with this coefficient file as its map
(`[map] coefficient_file = "{doc.get('coeffs', '')}"`, or `from_pipeline = true`) and the candidate's controller
(`lp<P>` is `af<P>`); the residual is its `residual_ringing_pa` over the raw command's.
"""
    with open(out_dir / "report.md", encoding="utf-8") as f:
        old = f.read()
    atomic_write_text(out_dir / "report.md", old + text)
    doc = to_jsonable(doc)
    atomic_write_text(out_dir / "tune.json", json.dumps(doc, indent=2) + "\n")
    return doc
