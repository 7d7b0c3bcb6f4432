"""The pipeline of a spec file: sweep -> fit -> ``coeffs.json``, ``coeffs.h`` and ``report.md``.

``freqmap run pipelines/<crane>.toml`` is :func:`run_pipeline` of :func:`load_spec`. This module joins the
sweep (:mod:`freqmap.sweep`), the surface fit and coefficient files (:mod:`freqmap.fit`) and the report
(:mod:`freqmap.report`); none of those imports another.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from freqmap._io import atomic_write_text
from freqmap.errors import FreqmapError, UnknownNameError
from freqmap.fit import (
    check_map_basis,
    coeffs_from_fits,
    export_c_header,
    family_table,
    fit_map,
    get_basis,
    heldout_validation,
    read_eigendata,
    save_coeffs,
    sha256_file,
    validate_coeffs,
    validity_rule,
)
from freqmap.fit.poly import INPUT_ORDER
from freqmap.fit.refine import propose_points
from freqmap.fit.surface import DEFAULT_MASS_OFFSET_KG
from freqmap.model import single_thread_blas, slew_stiffness_n_m_rad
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
from freqmap.sweep.holdout import holdout_spec
from freqmap.sweep.refine import CV_MARGIN, batch_spec, candidate_pool, refine_budget
from freqmap.variants import crane_path, load_crane

__all__ = ["available_pipelines", "fit_eigendata", "load_spec", "parse_spec", "pipeline_path", "run_pipeline"]


def _check_basis(stage: int, name: str) -> object:
    """``[fit]`` basis names: stage 0 the map's basis (:func:`freqmap.fit.check_map_basis`), 1 and 2 the thesis's."""
    return check_map_basis(name) if stage == 0 else get_basis(stage, name)


def parse_spec(doc: Mapping[str, Any], origin: str = "<spec>", base_dir: str | Path = ".") -> PipelineSpec:
    """:func:`freqmap.sweep.parse_spec` with the ``[fit]`` basis names checked against :func:`freqmap.fit`'s.

    Raises
    ------
    ValidationError
        As :func:`freqmap.sweep.parse_spec`, and for an unknown stage-1 or stage-2 basis name.
    """
    return _parse_sweep_spec(doc, origin, base_dir, check_basis=_check_basis)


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
    return _load_sweep_spec(pipeline_path(path), check_basis=_check_basis)


def _fit_family(spec: PipelineSpec, table: pd.DataFrame, crane, family: str):
    """Fit one mode family's lowest frequency (``f1_hz`` or ``f_lateral_1_hz``) with the spec's fit options.

    ``table`` holds the grid rows and the refinement rows (column ``grid``: True for the grid). Returns the fit,
    the CV selection (None for ``basis = "thesis"``) and the family's summary (counts, errors [Hz], k_E [Hz/m]).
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
    fit_in["grid"] = table.loc[use, "grid"].to_numpy(bool)
    rule = validity_rule(fit_in[fit_in["grid"]], crane)  # the same rule as `freqmap fit` with the variant
    if fit_in.empty:
        raise FreqmapError(f"no point of the sweep has status ok ({int((status == 'failed').sum())} failed, "
                           f"{int((status == 'skipped').sum())} skipped): nothing to fit")
    with single_thread_blas():  # ~40 small least-squares fits: multi-threaded BLAS on shared cores is 20x slower
        res, sel = fit_map(fit_in, crane=spec.crane_name, basis=spec.fit.get("basis", "auto"),
                           stage1_basis=spec.fit["stage1_basis"], stage2_basis=spec.fit["stage2_basis"],
                           extension_jib_stroke_range_m=rule.extension_jib_stroke_range_m,
                           extension_range_m=rule.extension_range_m,
                           exclude_glitches=bool(spec.fit["exclude_glitches"]), **_fit_kwargs(spec.fit))
    poly = hasattr(res, "poly")
    o = res.overall if poly else res.diagnostics.overall
    grid = table["grid"].to_numpy(bool)
    summary = {"family": family, "column": col, "n_fitted": int(use.sum()), "n_failed": int((status == "failed").sum()),
               "n_skipped": int((status == "skipped").sum()), "n_mode_flagged_excluded": n_flag_excl,
               "n_grid_rows": int((use & grid).sum()), "n_refine_rows": int((use & ~grid).sum()),
               "basis": res.poly.basis.name if poly else "thesis",
               "fit_rms_hz": o.rms_hz, "fit_max_abs_hz": max(abs(o.min_hz), abs(o.max_hz)),
               "extension_rms_hz": (res.extension if poly else res.diagnostics.extension).rms_hz,
               "k_e_hz_per_m": None if poly else res.k_e_hz_per_m,
               "fitted_point_ids": table.loc[use, "point_id"].tolist(),
               "k_e_source": "fitted variable" if poly else res.k_e_source,
               "extension_rule": rule.source, "per_extension": _per_extension(table[grid], use[grid])}
    if sel is not None:
        summary["basis_selection"] = sel.to_dict()
    return res, sel, summary


def _fit_kwargs(fit: Mapping[str, Any]) -> dict[str, Any]:
    """The spec's optional fit options under the names of :func:`freqmap.fit.fit_map` (None: its default)."""
    names = {"mass_offset_kg": "m_offset_kg", "extension_slope_hz_per_m": "extension_slope_hz_per_m",
             "glitch_threshold": "glitch_threshold"}
    return {arg: fit[key] for key, arg in names.items() if fit.get(key) is not None}


def _read_tables(eigendata_path: Path, extra_paths) -> pd.DataFrame:
    """The grid's eigendata and the refinement batches' in one table (column ``grid``; point ids renumbered after
    the grid's so they stay unique)."""
    table = read_eigendata(eigendata_path)
    table["grid"] = True
    parts = [table]
    next_id = int(table["point_id"].max()) + 1 if len(table) else 0
    for p in extra_paths:
        t = read_eigendata(p)
        t["grid"] = False
        t["point_id"] = t["point_id"] + next_id
        next_id += len(t)
        parts.append(t)
    return pd.concat(parts, ignore_index=True) if len(parts) > 1 else table


def fit_eigendata(spec: PipelineSpec, eigendata_path: str | Path, *, extra_paths=(),
                  holdout_path: str | Path | None = None) -> tuple[dict, dict, pd.DataFrame]:
    """Fit the eigendata of a sweep with the spec's fit options: one map per mode family of the spec.

    Only rows with status ``ok`` enter the fit (failed and skipped rows are counted, never fitted); with
    ``fit.exclude_mode_flagged`` also the rows the family's mode tracking flagged are left out. A planar spec
    fits the vertical family (``f1_hz``); a 3D spec (``model.dimension = "3d"``) also the lateral one
    (``f_lateral_1_hz``), with the same options, into the same coefficient file. ``[fit] basis`` chooses the form
    (:func:`freqmap.fit.fit_map`: ``"auto"`` by k-fold cross validation, ``"thesis"`` eq. 3.14-3.23).

    Parameters
    ----------
    spec : PipelineSpec
    eigendata_path : str or Path
        The grid's eigendata.
    extra_paths : sequence of paths
        Eigendata of refinement batches (fitted with the grid; the thesis form uses the grid only).
    holdout_path : str or Path, optional
        Eigendata of the held-out set: every map's ``validation`` block (:func:`freqmap.fit.heldout_validation`).

    Returns
    -------
    coeffs : dict
        Coefficient-file dict (schema 3, validated), one map per family.
    fit_summary : dict
        The vertical family's counts of fitted and excluded rows (also per extension), training error [Hz],
        basis, k_E [Hz/m] (None for a polynomial map), the held-out errors (``"holdout"``), the validity rule
        at the top level, every family's under ``"families"``, and the variant file's sha256.
    table : pandas.DataFrame
        The eigendata table (grid and refinement rows, column ``grid``).

    Raises
    ------
    FreqmapError
        If no point of the sweep has status ok, or the table lacks a family's columns.
    """
    eigendata_path = Path(eigendata_path)
    table = _read_tables(eigendata_path, extra_paths)
    crane = load_crane(spec.crane_ref)
    missing = [family_column(f) for f in spec.families if family_column(f) not in table.columns]
    if missing:
        raise FreqmapError(f"{eigendata_path}: no column(s) {missing} for the spec's mode families "
                           f"{list(spec.families)} (was it swept with model.dimension = {spec.dimension!r}?)")
    fits, sels, fams = {}, {}, {}
    for fam in spec.families:
        fits[fam], sels[fam], fams[fam] = _fit_family(spec, table, crane, fam)
    model = {"dimension": spec.dimension, "slew_angle_deg": spec.slew_angle_deg if spec.dimension == "3d" else None}
    if spec.dimension == "3d":  # the one source of k_slew: the model's own function of [slew] and [hydraulics]
        model["slew_stiffness_n_m_rad"] = float(slew_stiffness_n_m_rad(crane.slew, crane.hydraulics,
                                                                         math.radians(spec.slew_angle_deg)))
    coeffs = coeffs_from_fits(fits, source_sha256=sha256_file(eigendata_path), source_name=eigendata_path.name,
                              model=model, inputs={"eigendata": eigendata_path, "variant": crane_path(spec.crane_ref),
                                                   "spec": spec.path or None})
    n_not_ok = int((table["status"].astype(str) != "ok").sum())
    ho = read_eigendata(holdout_path) if holdout_path is not None else None
    for fam in spec.families:
        body = coeffs["maps"][fam]
        body["fit_errors"]["excluded_status_rows"] = n_not_ok
        body["basis_selection"] = None if sels[fam] is None else sels[fam].to_dict()
        body["validation"] = None
        if ho is not None:
            body["validation"] = heldout_validation(coeffs, ho, fam, column=family_column(fam),
                                                    seed=int(spec.holdout["seed"]))
            fams[fam]["holdout"] = body["validation"]["errors"]
    validate_coeffs(coeffs)
    summary = {**fams["vertical"], "families": fams, "spec": spec.path, "evaluator": spec.evaluator,
               "dimension": spec.dimension, "slew_stiffness_n_m_rad": model.get("slew_stiffness_n_m_rad"),
               "slew_angle_deg": model["slew_angle_deg"], "variant_sha256": sha256_file(crane_path(spec.crane_ref)),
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
                 refine: bool | None = None, **sweep_kw: Any) -> dict:
    """Sweep -> held-out sweep -> (refinement) -> fit -> ``coeffs.json``, ``coeffs.h`` and ``report.md`` (+ PNGs).

    Parameters
    ----------
    spec : PipelineSpec
        Validated spec.
    out_dir : str or Path, optional
        Output directory (default ``spec.out_dir``).
    report : bool
        Write the plots and ``report.md``.
    refine : bool, optional
        Adaptive sampling (:mod:`freqmap.sweep.refine`); None: the spec's ``[refine] enabled``.
    **sweep_kw
        Passed to :func:`freqmap.sweep.run_sweep` for the grid, the held-out set and every refinement batch
        (``workers``, ``resume``, ``restart``, ``dask``, ``scheduler``, ``progress``).

    Returns
    -------
    dict
        ``{"sweep": ..., "holdout_sweep": ..., "refine": ..., "model_runs": ..., "fit": ..., "files": {...},
        "sweep_s": ..., "total_s": ...}`` (JSON-safe; times [s]). ``model_runs`` counts the points the model
        was evaluated at (ok or failed; skipped points cost nothing) per part and in total.
    """
    out = prepare_out_dir(out_dir or spec.out_dir)
    do_refine = bool(spec.refine.get("enabled")) if refine is None else bool(refine)
    with out_dir_lock(out):  # held from the sweep to the last report file
        return _run_locked(spec, out, report, sweep_kw, do_refine)


def _runs(summary: Mapping[str, Any] | None) -> int:
    """Model runs of a sweep summary: the points evaluated (ok or failed)."""
    return 0 if summary is None else int(summary.get("ok", 0)) + int(summary.get("failed", 0))


def _refine_loop(spec: PipelineSpec, out: Path, grid_path: Path, grid_runs: int,
                 sweep_kw: Mapping[str, Any]) -> tuple[list[Path], dict]:
    """Refinement batches until the CV error of every family's map is within CV_MARGIN of the targets or the budget
    is spent; each batch samples where the map furthest from its targets is least certain."""
    budget = refine_budget(spec, grid_runs)
    log: dict[str, Any] = {"budget_model_runs": budget, "model_runs": 0, "batches": [], "stopped": ""}
    if spec.fit.get("basis", "auto") == "thesis":
        log["stopped"] = "basis = 'thesis' is fitted to the grid only: no refinement"
        return [], log
    pool = candidate_pool(spec)
    free = np.ones(len(pool), bool)
    crane = load_crane(spec.crane_ref)
    paths: list[Path] = []
    while True:
        table = _read_tables(grid_path, paths)
        sels = {fam: _fit_family(spec, table, crane, fam)[1] for fam in spec.families}
        fam = max(sels, key=lambda f: sels[f].ranking[0].score)  # sample for the family furthest from its targets
        sel = sels[fam]
        best = sel.ranking[0]
        entry = {"rows": sel.n_rows, "family": fam, "chosen": sel.chosen, "cv_rms_pct": best.rms_pct,
                 "cv_p95_pct": best.p95_pct, "cv_max_pct": best.max_pct, "cv_score": best.score}
        log["batches"].append(entry)
        left = budget - log["model_runs"]
        if best.score <= CV_MARGIN:
            log["stopped"] = f"CV error within {CV_MARGIN:g} of every target"
            break
        if left <= 0 or not free.any():
            log["stopped"] = "budget of model runs spent"
            break
        box, cols = _refine_inputs(spec, table, crane, fam)
        with single_thread_blas():
            idx = np.flatnonzero(free)[propose_points(sel, box, cols, pool[free], min(left, int(
                spec.refine["batch_points"])), float(spec.fit.get("mass_offset_kg") or DEFAULT_MASS_OFFSET_KG))]
        free[idx] = False
        bs = batch_spec(spec, out, len(paths), pool[idx])
        sw = run_sweep(bs, out_dir=bs.out_dir, **sweep_kw)
        paths.append(sw.eigendata_path)
        entry["added_model_runs"] = _runs(sw.summary)
        log["model_runs"] += _runs(sw.summary)
    return paths, log


def _refine_inputs(spec: PipelineSpec, table: pd.DataFrame, crane, family: str = "vertical") -> tuple[dict, tuple]:
    """A family's box and rows ``(x, y, m, s, f)`` as the fit sees them (s_E = 0 outside its interval)."""
    ok = family_table(table, family)
    ok = ok[ok["status"].astype(str) == "ok"]
    rule = validity_rule(ok[ok["grid"]], crane)
    lo, hi = rule.extension_jib_stroke_range_m or (-np.inf, np.inf)
    x, y, m, s, f = (ok[k].to_numpy(float) for k in ("lift_stroke_m", "jib_stroke_m", "tip_mass_kg", "extension_m",
                                                      "f1_hz"))
    s = np.where((y >= lo) & (y <= hi), s, 0.0)
    box = {k: (float(v.min()), float(v.max())) for k, v in zip(INPUT_ORDER, (x, y, m, s), strict=True)}
    return box, (x, y, m, s, f)


def _run_locked(spec: PipelineSpec, out: Path, report: bool, sweep_kw: Mapping[str, Any], do_refine: bool) -> dict:
    t0 = time.perf_counter()
    sw = run_sweep(spec, out_dir=out, **sweep_kw)
    t_sweep = time.perf_counter() - t0
    hs = holdout_spec(spec, out)
    ho = None if hs is None else run_sweep(hs, out_dir=hs.out_dir, **sweep_kw)
    paths, rlog = _refine_loop(spec, out, sw.eigendata_path, _runs(sw.summary), sweep_kw) if do_refine else ([], None)
    coeffs, fit_summary, table = fit_eigendata(spec, sw.eigendata_path, extra_paths=paths,
                                               holdout_path=None if ho is None else ho.eigendata_path)
    runs = {"grid": _runs(sw.summary), "holdout": _runs(None if ho is None else ho.summary),
            "refine": 0 if rlog is None else rlog["model_runs"]}
    runs["total"] = sum(runs.values())
    fit_summary["model_runs"] = runs
    files = {"eigendata": str(sw.eigendata_path), "coeffs": str(out / "coeffs.json"), "c_header": str(out / "coeffs.h")}
    if ho is not None:
        files["holdout_eigendata"] = str(ho.eigendata_path)
    save_coeffs(coeffs, out / "coeffs.json")
    atomic_write_text(out / "coeffs.h", export_c_header(coeffs, coeffs_sha256=sha256_file(out / "coeffs.json")))
    if report:
        ho_table = None if ho is None else read_eigendata(ho.eigendata_path)
        files["report"] = str(write_report(out, table, coeffs, sw.summary,
                                           {**fit_summary, "refine": rlog, "holdout_table": ho_table}))
    fit_summary = {k: v for k, v in fit_summary.items() if k != "fitted_point_ids"}
    fit_summary["families"] = {f: {k: v for k, v in d.items() if k != "fitted_point_ids"}
                               for f, d in fit_summary["families"].items()}
    return {"sweep": sw.summary, "holdout_sweep": None if ho is None else ho.summary, "refine": rlog,
            "model_runs": runs, "fit": fit_summary, "files": files, "sweep_s": t_sweep,
            "total_s": time.perf_counter() - t0}
