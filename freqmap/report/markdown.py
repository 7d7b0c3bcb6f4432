"""The report's sections that state what the map is: validity box, k_E and where it came from, rows per
extension, the largest residuals and the provenance (variant file hash, freqmap and Exudyn versions)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

__all__ = ["BOX_LABELS", "MAX_RESIDUAL_ROWS", "k_e_line", "provenance_lines", "residual_lines", "validity_lines"]

#: Report labels of the validity-box inputs, in the coefficient file's order.
BOX_LABELS = {"lift_stroke_m": "lift stroke X [m]", "jib_stroke_m": "jib stroke Y [m]",
              "tip_mass_kg": "tip mass m [kg]", "extension_m": "extension s_E [m]"}
#: Rows of the largest-residuals table.
MAX_RESIDUAL_ROWS = 15


def _g(v: Any) -> str:
    return "n/a" if v is None else f"{v:.4g}" if isinstance(v, float) else str(v)


def k_e_line(coeffs: Mapping[str, Any], fit_summary: Mapping[str, Any]) -> str:
    """k_E (eq. 3.23), its source and the jib-stroke interval where it applies, in one sentence."""
    ext = coeffs["extension"]
    e_lo, e_hi = coeffs["validity_box"]["extension_m"]
    y_lo, y_hi = ext["jib_stroke_range_m"]
    rule = fit_summary.get("extension_rule")
    if coeffs.get("form") == "polynomial":
        return (f"extension s_E is a variable of the polynomial map in [{e_lo:g}, {e_hi:g}] m, for jib strokes in "
                f"[{y_lo:.4g}, {y_hi:.4g}] m" + (f" ({rule})" if rule else "") + "; elsewhere s_E = 0 (flagged)")
    n_ext = (coeffs["fit_errors"].get("extension") or {}).get("count") or 0
    if ext["source"] == "fitted":
        src = f"fitted from {n_ext} row(s) with s_E > 0 by least squares on the zero-extension residuals"
    else:
        src = "default value, no row with s_E > 0 inside the interval"
    used = (f"applied for s_E in [{e_lo:g}, {e_hi:g}] m" if e_hi > e_lo
            else "not used: the box has no extension (s_E is clamped to 0 and flagged)")
    return (f"k_E = {ext['k_e_hz_per_m']:.4g} Hz/m ({src}); {used}, jib stroke in [{y_lo:.4g}, {y_hi:.4g}] m"
            + (f" ({rule})" if rule else ""))


def validity_lines(coeffs: Mapping[str, Any], fit_summary: Mapping[str, Any], quantity: str = "f1") -> list[str]:
    """The "Validity box" section: the box per input, and the rows per extension value."""
    box = coeffs["validity_box"]
    lines = ["## Validity box", "", "The map is fitted inside this box; `eval` and the runtime clamp inputs into it "
             "and report `clamped`.", "", "| input | min | max |", "|---|---|---|"]
    lines += [f"| {BOX_LABELS.get(k, k)} | {lo:g} | {hi:g} |" for k, (lo, hi) in box.items()]
    lines += ["", f"- {k_e_line(coeffs, fit_summary)}",
              f"- {quantity} floor f_min = {coeffs['f_min_hz']:.4g} Hz", ""]
    per = fit_summary.get("per_extension") or []
    if per:
        lines += ["## Rows per extension", "", "| s_E [m] | points | fitted | failed | skipped (workspace) |",
                  "|---|---|---|---|---|"]
        lines += [f"| {p['extension_m']:g} | {p['n_points']} | {p['n_fitted']} | {p['n_failed']} | "
                  f"{p['n_skipped']} |" for p in per]
        lines.append("")
    return lines


def residual_lines(fit_rows, fmap, quantity: str = "f1") -> list[str]:
    """The "Largest residuals" section: the fitted rows with the largest |map - model| [Hz], any extension."""
    ok = fit_rows[fit_rows["status"].astype(str) == "ok"]
    if ok.empty:
        return []
    cols = [ok[c].to_numpy(float) for c in ("lift_stroke_m", "jib_stroke_m", "tip_mass_kg", "extension_m")]
    fit = np.asarray(fmap.lowest_frequency_hz(*cols), dtype=float)
    sim = ok["f1_hz"].to_numpy(float)
    r = fit - sim
    order = np.argsort(-np.abs(r))[:MAX_RESIDUAL_ROWS]
    lines = ["## Largest residuals", "", f"The {len(order)} fitted rows with the largest |map - model| of "
             f"{len(ok)} (residual = map - model; positive: the map reads high, the unsafe side for the filter):",
             "", f"| X [m] | Y [m] | m [kg] | s_E [m] | model {quantity} [Hz] | map {quantity} [Hz] | residual [Hz] "
             "| residual [%] |",
             "|---|---|---|---|---|---|---|---|"]
    for i in order:
        lines.append(f"| {cols[0][i]:g} | {cols[1][i]:g} | {cols[2][i]:g} | {cols[3][i]:g} | {sim[i]:.4f} | "
                     f"{fit[i]:.4f} | {r[i]:+.4f} | {100 * r[i] / sim[i]:+.1f} |")
    lines.append("")
    return lines


def provenance_lines(coeffs: Mapping[str, Any], fit_summary: Mapping[str, Any]) -> list[str]:
    """The "Provenance" section: variant file and its sha256, eigendata hash, freqmap and Exudyn versions."""
    p = coeffs.get("provenance", {})
    return ["## Provenance", "",
            f"- crane variant: `{fit_summary.get('variant', coeffs['crane'])}`, file sha256 "
            f"`{fit_summary.get('variant_sha256', 'n/a')}`",
            f"- eigendata: `{p.get('source_name', 'n/a')}`, sha256 `{p.get('source_sha256', 'n/a')}`",
            f"- freqmap {_g(p.get('freqmap_version'))}, Exudyn {_g(p.get('exudyn_version'))}; created "
            f"{_g(p.get('created_utc'))}",
            f"- spec `{fit_summary.get('spec', '')}`, evaluator `{fit_summary.get('evaluator', '')}`", ""]
