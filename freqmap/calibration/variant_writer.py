"""The calibrated variant file: a :class:`CalibrationResult` turned into ``<name>-calibrated.toml``.

The prior variant's document is copied; each fitted figure gets its fitted value, a source that says
"calibrated to ..." with its standard error, and a note that keeps the prior value and the prior source; the
``[calibration]`` table at the end holds the reference, the method, the error figures, standard errors,
correlations and the flagged reference points (the format is :mod:`freqmap.variants.writing`'s).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from freqmap._io import atomic_write_text
from freqmap.calibration.least_squares import CalibrationResult
from freqmap.calibration.parameters import TRAPPED_PATH
from freqmap.calibration.reference import CALIBRATED_SUFFIX, reference_name_for
from freqmap.variants import calibrated_document, read_document, render_variant

__all__ = ["calibration_table", "calibrated_variant_document", "write_calibrated_variant"]

#: How the calibration is described in the file.
METHOD = ("scipy.optimize.least_squares (trf, bounds = plausible ranges, log10 where a range spans a "
          "decade); robust {loss} loss (f_scale {f_scale_hz:g} Hz) then linear loss on the "
          "unflagged points; glitches: mass trend (1/f1^2 linear in tip mass per pose) and robust-fit "
          "residual outliers; standard errors and correlations from the Jacobian (linearised)")


def _fmt_val(v: float, unit: str) -> str:
    return f"{v:.4g} {unit}".strip()


def _tag(result: CalibrationResult) -> str:
    m = result.metrics
    return (f"calibrated to {result.reference} ({result.reference_crane}, {m['fit_unflagged']['n']} of "
            f"{m['n_points']} points, freqmap calibrate {result.date})")


def _fitted_figures(result: CalibrationResult, source: dict,
                    trapped_table: list[dict] | None) -> tuple[dict, dict, list[str]]:
    """Entry updates of the fitted and the fixed figures, the ``parameters`` table, and the no-effect paths."""
    tag = _tag(result)
    figures: dict[str, dict[str, Any]] = {}
    params_tbl: dict[str, dict] = {}
    no_effect = []
    for p in result.parameters:
        e = source
        for part in p.path.split("."):
            e = e[part]
        v = result.fitted[p.path]
        se = result.std_error[p.path]
        if se.get("no_effect"):
            no_effect.append(p.path)  # not determined by the data: the figure keeps its prior value and source
            continue
        old_src, old_note = e.get("source", ""), e.get("note", "")
        figures[p.path] = {
            "value": float(v),
            "source": f"{tag}; std error {se['std_error']:.2g} {p.unit} ({100 * se['rel_std_error']:.1f} %)",
            "note": f"prior {_fmt_val(p.prior, p.unit)} ({old_src})" + (f". {old_note}" if old_note else ""),
            "printed": None}
        params_tbl[p.path] = {"prior": float(p.prior), "fitted": float(v), "unit": p.unit,
                              "lo": float(p.lo), "hi": float(p.hi), "log_scale": bool(p.log),
                              "std_error": float(se["std_error"]), "rel_std_error": float(se["rel_std_error"]),
                              "at_bound": bool(se["at_bound"]), "prior_source": old_src}
    for path, v in result.fixed_overrides.items():
        e = source
        for part in path.split("."):
            e = e[part]
        keys: dict[str, Any] = {}
        if v != e["value"]:
            keys["note"] = f"prior {e['value']!r} ({e.get('source', '')})"
        if path == TRAPPED_PATH and trapped_table:
            rows = "; ".join(f"{t['trapped_chambers']}: RMS {t['common']['rms_hz']:.3f} Hz" for t in
                             sorted(trapped_table, key=lambda t: t["rank"]))
            keys["source"] = (f"{tag}: the options were each calibrated and compared on the points none flagged "
                              f"({rows}); '{v}' fits best")
        else:
            keys["source"] = f"{tag} (set for this calibration)"
        keys["value"] = v
        figures[path] = keys
    return figures, params_tbl, no_effect


def _rounded(records: list[dict]) -> list[dict]:
    return [{k: (round(v, 5) if isinstance(v, float) else v) for k, v in f.items()} for f in records]


def calibration_table(result: CalibrationResult, params_tbl: dict, no_effect: list[str],
                      trapped_table: list[dict] | None = None, holdout: CalibrationResult | None = None) -> dict:
    """The ``[calibration]`` table of the calibrated variant (errors in Hz, masses in kg)."""
    m = result.metrics
    cal: dict[str, Any] = {
        "reference": result.reference, "reference_crane": result.reference_crane, "date": result.date,
        "method": METHOD.format(loss=result.loss, f_scale_hz=result.f_scale_hz),
        "prior_variant": Path(result.crane_path).name,
        "fit_masses_kg": [float(x) for x in result.fit_masses_kg],
        "n_points": m["n_points"], "n_flagged": m["n_flagged"], "n_failed": m["n_failed"],
        "rms_hz": m["fit_unflagged"]["rms_hz"], "max_hz": m["fit_unflagged"]["max_hz"],
        "rms_all_hz": m["fit_all"]["rms_hz"], "max_all_hz": m["fit_all"]["max_hz"],
        "warnings": list(result.warnings),
        "no_effect": no_effect,
        "correlation_paths": [p.path for p in result.parameters],
        "correlation": [[round(float(c), 4) for c in row] for row in result.correlation],
        "flagged": _rounded(result.flagged),
        "failed": _rounded(result.failed),
    }
    if holdout is not None:
        hm = holdout.metrics
        cal["holdout"] = {"fit_masses_kg": [float(x) for x in holdout.fit_masses_kg],
                          "holdout_masses_kg": [float(x) for x in holdout.holdout_masses_kg],
                          "rms_hz": hm["holdout_all"]["rms_hz"], "max_hz": hm["holdout_all"]["max_hz"],
                          "rms_unflagged_hz": hm["holdout_unflagged"]["rms_hz"],
                          "max_unflagged_hz": hm["holdout_unflagged"]["max_hz"]}
    if trapped_table:
        cal["trapped_chambers"] = [{"option": t["trapped_chambers"], "rank": t["rank"],
                                    "rms_common_hz": t["common"]["rms_hz"], "rms_unflagged_hz": t["unflagged"]["rms_hz"],
                                    "max_unflagged_hz": t["unflagged"]["max_hz"], "rms_all_hz": t["all"]["rms_hz"],
                                    "n_flagged": t["n_flagged"]} for t in trapped_table]
    cal["parameters"] = params_tbl
    return cal


def calibrated_variant_document(result: CalibrationResult, trapped_table: list[dict] | None = None,
                                holdout: CalibrationResult | None = None, name: str | None = None) -> dict:
    """The TOML document of the calibrated variant (source file + fitted figures + ``[calibration]``).

    Parameters
    ----------
    result : CalibrationResult
    trapped_table : list of dict, optional
        The comparison of :func:`freqmap.calibration.compare_trapped_chambers`.
    holdout : CalibrationResult, optional
        The held-out-mass calibration of :func:`freqmap.calibration.holdout_validation`.
    name : str, optional
        ``meta.name`` (default the prior variant's reference name + ``-calibrated``).

    Returns
    -------
    dict
    """
    source = read_document(result.crane_path)
    m = result.metrics
    figures, params_tbl, no_effect = _fitted_figures(result, source, trapped_table)
    desc = (f"{source['meta']['description']} Calibrated on {result.date} to {result.reference} "
            f"({result.reference_crane}, {m['n_fit_points']} points): RMS {m['fit_unflagged']['rms_hz']:.4f} Hz, "
            f"max {m['fit_unflagged']['max_hz']:.4f} Hz on the {m['fit_unflagged']['n']} unflagged points.")
    return calibrated_document(source, name=name or f"{reference_name_for(result.crane)}{CALIBRATED_SUFFIX}",
                               description=desc, figures=figures,
                               calibration=calibration_table(result, params_tbl, no_effect, trapped_table, holdout))


def write_calibrated_variant(result: CalibrationResult, path: str | Path, trapped_table: list[dict] | None = None,
                             holdout: CalibrationResult | None = None) -> Path:
    """Write the calibrated variant TOML to ``path`` (named after the file; validated first; written atomically).

    Returns
    -------
    Path
    """
    path = Path(path)
    doc = calibrated_variant_document(result, trapped_table, holdout, name=path.stem)
    header = (f"{doc['meta']['title']}: generated by `freqmap calibrate` on {result.date} from "
              f"{Path(result.crane_path).name}.\nThe fitted figures say 'calibrated to ...' in their source and keep "
              "the prior in their note; [calibration] at the end\nholds the reference, fit figures, standard errors, "
              "correlations and the flagged reference points.")
    text = render_variant(doc, origin=str(path), header=header)  # fails before anything invalid is written
    path.parent.mkdir(parents=True, exist_ok=True)
    return atomic_write_text(path, text)

