"""The pipeline of a spec file: sweep -> fit -> ``coeffs.json``, ``coeffs.h`` and ``report.md``.

``freqmap run pipelines/<crane>.toml`` is :func:`run_pipeline` of :func:`load_spec`. This module joins the
sweep (:mod:`freqmap.sweep`), the surface fit and coefficient files (:mod:`freqmap.fit`) and the report
(:mod:`freqmap.report`); none of those imports another.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import pandas as pd

from freqmap._io import atomic_write_text
from freqmap.errors import FreqmapError, UnknownNameError
from freqmap.fit import (
    coeffs_from_fits,
    export_c_header,
    family_table,
    fit_surface,
    get_basis,
    read_eigendata,
    save_coeffs,
    sha256_file,
    validity_rule,
)
from freqmap.paths import PIPELINES_DIR
from freqmap.report import write_report
from freqmap.sweep import (
    AXES,
    FAMILY_PREFIX,
    PipelineSpec,
    family_column,
    out_dir_lock,
    prepare_out_dir,
    run_sweep,
)
from freqmap.sweep import load_spec as _load_sweep_spec
from freqmap.sweep import parse_spec as _parse_sweep_spec
from freqmap.variants import crane_path, load_crane

__all__ = ["available_pipelines", "fit_eigendata", "load_spec", "parse_spec", "pipeline_path", "run_pipeline"]


def parse_spec(doc: Mapping[str, Any], origin: str = "<spec>", base_dir: str | Path = ".") -> PipelineSpec:
    """:func:`freqmap.sweep.parse_spec` with the ``[fit]`` basis names checked against :func:`freqmap.fit.get_basis`.

    Raises
    ------
    ValidationError
        As :func:`freqmap.sweep.parse_spec`, and for an unknown stage-1 or stage-2 basis name.
    """
    return _parse_sweep_spec(doc, origin, base_dir, check_basis=get_basis)


def available_pipelines() -> list[str]:
    """Names of the shipped pipeline specs (``freqmap run <name>`` runs one from an installed wheel)."""
    return sorted(p.stem for p in PIPELINES_DIR.glob("*.toml"))


def pipeline_path(name_or_path: str | Path) -> Path:
    """A spec file given by path, or a shipped spec by name (``'tj71f72'``).

    Raises
    ------
    UnknownNameError
        If it is neither an existing file nor a shipped name; the message lists the shipped names.
    """
    p = Path(name_or_path)
    if p.is_file() or p.suffix == ".toml" or len(p.parts) > 1:
        return p  # load_spec reports a missing file with its path
    shipped = PIPELINES_DIR / f"{p.name}.toml"
    if shipped.is_file():
        return shipped
    raise UnknownNameError(f"pipeline spec '{name_or_path}' is neither a file nor a shipped name; shipped names are "
                           f"{available_pipelines()}")


def load_spec(path: str | Path) -> PipelineSpec:
    """:func:`freqmap.sweep.load_spec` of :func:`pipeline_path` with the ``[fit]`` basis names checked
    (see :func:`parse_spec`)."""
    return _load_sweep_spec(pipeline_path(path), check_basis=get_basis)


def _fit_kwargs(fit: Mapping[str, Any]) -> dict[str, Any]:
    """The spec's optional fit options under the names of :func:`freqmap.fit.fit_surface` (None: its default)."""
    names = {"mass_offset_kg": "m_offset_kg", "extension_slope_hz_per_m": "extension_slope_hz_per_m",
             "glitch_threshold": "glitch_threshold"}
    return {arg: fit[key] for key, arg in names.items() if fit.get(key) is not None}


def _fit_family(spec: PipelineSpec, table: pd.DataFrame, crane, family: str):
    """Fit one mode family's lowest frequency (``f1_hz`` or ``f_lateral_1_hz``) with the spec's fit options.

    Returns the :class:`freqmap.fit.SurfaceFit` and the family's summary (counts, errors [Hz], k_E [Hz/m]).
    """
    status = table["status"].astype(str)
    use = status == "ok"
    n_flag_excl = 0
    flag_col = FAMILY_PREFIX[family] + "mode_flag"
    if spec.fit.get("exclude_mode_flagged"):
        flagged = table[flag_col].astype(str) != ""
        n_flag_excl = int((use & flagged).sum())
        use &= ~flagged
    col = family_column(family)
    fit_in = family_table(table, family).loc[use, ["crane", *AXES, "f1_hz", "status"]]
    rule = validity_rule(fit_in, crane)  # the same rule as `freqmap fit` with the variant
    if fit_in.empty:
        raise FreqmapError(f"no point of the sweep has status ok ({int((status == 'failed').sum())} failed, "
                           f"{int((status == 'skipped').sum())} skipped): nothing to fit")
    res = fit_surface(fit_in, crane=spec.crane_name, stage1_basis=spec.fit["stage1_basis"],
                      stage2_basis=spec.fit["stage2_basis"],
                      extension_jib_stroke_range_m=rule.extension_jib_stroke_range_m,
                      extension_range_m=rule.extension_range_m, exclude_glitches=bool(spec.fit["exclude_glitches"]),
                      **_fit_kwargs(spec.fit))
    o = res.diagnostics.overall
    summary = {"family": family, "column": col, "n_fitted": int(use.sum()), "n_failed": int((status == "failed").sum()),
               "n_skipped": int((status == "skipped").sum()), "n_mode_flagged_excluded": n_flag_excl,
               "fit_rms_hz": o.rms_hz, "fit_max_abs_hz": max(abs(o.min_hz), abs(o.max_hz)),
               "extension_rms_hz": res.diagnostics.extension.rms_hz, "k_e_hz_per_m": res.k_e_hz_per_m,
               "fitted_point_ids": table.loc[use, "point_id"].tolist(), "k_e_source": res.k_e_source,
               "extension_rule": rule.source, "per_extension": _per_extension(table, use)}
    return res, summary


def fit_eigendata(spec: PipelineSpec, eigendata_path: str | Path) -> tuple[dict, dict, pd.DataFrame]:
    """Fit the eigendata of a sweep with the spec's fit options: one map per mode family of the spec.

    Only rows with status ``ok`` enter the fit (failed and skipped rows are counted, never fitted); with
    ``fit.exclude_mode_flagged`` also the rows the family's mode tracking flagged are left out. A planar spec
    fits the vertical family (``f1_hz``); a 3D spec (``model.dimension = "3d"``) also the lateral one
    (``f_lateral_1_hz``), with the same options, into the same coefficient file.

    Returns
    -------
    coeffs : dict
        Coefficient-file dict (schema 2, validated), one map per family.
    fit_summary : dict
        The vertical family's counts of fitted and excluded rows (also per extension), overall fit error [Hz],
        k_E [Hz/m] and its source, the validity rule (:func:`freqmap.fit.validity_rule`) at the top level,
        every family's under ``"families"``, and the variant file's sha256.
    table : pandas.DataFrame
        The eigendata table.

    Raises
    ------
    FreqmapError
        If no point of the sweep has status ok, or the table lacks a family's columns.
    """
    eigendata_path = Path(eigendata_path)
    table = read_eigendata(eigendata_path)
    crane = load_crane(spec.crane_ref)
    missing = [family_column(f) for f in spec.families if family_column(f) not in table.columns]
    if missing:
        raise FreqmapError(f"{eigendata_path}: no column(s) {missing} for the spec's mode families "
                           f"{list(spec.families)} (was it swept with model.dimension = {spec.dimension!r}?)")
    fits, fams = {}, {}
    for fam in spec.families:
        fits[fam], fams[fam] = _fit_family(spec, table, crane, fam)
    model = {"dimension": spec.dimension, "slew_angle_deg": spec.slew_angle_deg if spec.dimension == "3d" else None}
    coeffs = coeffs_from_fits(fits, source_sha256=sha256_file(eigendata_path), source_name=eigendata_path.name,
                              model=model, inputs={"eigendata": eigendata_path, "variant": crane_path(spec.crane_ref),
                                                   "spec": spec.path or None})
    n_not_ok = int((table["status"].astype(str) != "ok").sum())
    for fam in spec.families:
        coeffs["maps"][fam]["fit_errors"]["excluded_status_rows"] = n_not_ok
    summary = {**fams["vertical"], "families": fams, "spec": spec.path, "evaluator": spec.evaluator,
               "dimension": spec.dimension, "variant_sha256": sha256_file(crane_path(spec.crane_ref)),
               "variant": spec.crane_ref}
    return coeffs, summary, table


def _per_extension(table: pd.DataFrame, use: pd.Series) -> list[dict]:
    """Rows per extension value [m]: fitted, and not fitted by status (the report's count table)."""
    out = []
    for s_e, g in table.groupby("extension_m"):
        st = g["status"].astype(str)
        out.append({"extension_m": float(s_e), "n_points": len(g), "n_fitted": int(use[g.index].sum()),
                    **{f"n_{k}": int((st == k).sum()) for k in ("failed", "skipped")}})
    return out


def run_pipeline(spec: PipelineSpec, *, out_dir: str | Path | None = None, report: bool = True,
                 **sweep_kw: Any) -> dict:
    """Sweep -> fit -> ``eigendata.parquet``, ``coeffs.json``, ``coeffs.h`` and ``report.md`` (+ PNGs).

    Parameters
    ----------
    spec : PipelineSpec
        Validated spec.
    out_dir : str or Path, optional
        Output directory (default ``spec.out_dir``).
    report : bool
        Write the plots and ``report.md``.
    **sweep_kw
        Passed to :func:`freqmap.sweep.run_sweep` (``workers``, ``resume``, ``restart``, ``dask``,
        ``scheduler``, ``progress``).

    Returns
    -------
    dict
        ``{"sweep": ..., "fit": ..., "files": {...}, "sweep_s": ..., "total_s": ...}`` (JSON-safe; times [s]).
    """
    out = prepare_out_dir(out_dir or spec.out_dir)
    with out_dir_lock(out):  # held from the sweep to the last report file
        return _run_locked(spec, out, report, sweep_kw)


def _run_locked(spec: PipelineSpec, out: Path, report: bool, sweep_kw: Mapping[str, Any]) -> dict:
    t0 = time.perf_counter()
    sw = run_sweep(spec, out_dir=out, **sweep_kw)
    t_sweep = time.perf_counter() - t0
    coeffs, fit_summary, table = fit_eigendata(spec, sw.eigendata_path)
    files = {"eigendata": str(sw.eigendata_path), "coeffs": str(out / "coeffs.json"), "c_header": str(out / "coeffs.h")}
    save_coeffs(coeffs, out / "coeffs.json")
    atomic_write_text(out / "coeffs.h", export_c_header(coeffs))
    if report:
        files["report"] = str(write_report(out, table, coeffs, sw.summary, fit_summary))
    fit_summary = {k: v for k, v in fit_summary.items() if k != "fitted_point_ids"}
    fit_summary["families"] = {f: {k: v for k, v in d.items() if k != "fitted_point_ids"}
                               for f, d in fit_summary["families"].items()}
    return {"sweep": sw.summary, "fit": fit_summary, "files": files, "sweep_s": t_sweep,
            "total_s": time.perf_counter() - t0}
