"""Model updating by bounded nonlinear least squares on f1 [Hz] (the core of ``freqmap calibrate``).

The objective is the lowest natural frequency f1 [Hz] of the Exudyn model at the reference operating points:

    r_i(p) = f1_model(point_i; p) - f1_ref,i        [Hz]

minimised with :func:`scipy.optimize.least_squares` (trust-region reflective, bounds). Why that solver:
the problem is a small (2-6 parameters), smooth, bounded nonlinear least-squares problem whose residuals
are expensive but cheap to batch; TRF handles the bounds natively, exposes a robust loss and returns the
Jacobian for the covariance. A gradient-free or global method would need 10-100x more model evaluations.

Procedure (:func:`calibrate`)
-----------------------------
1. **Parameters** (:mod:`freqmap.calibration.parameters`): bounds from the plausible ranges, log10 coordinates
   for ranges of a decade or more. The Jacobian is computed by forward differences, all perturbed parameter
   vectors evaluated in one parallel batch (:class:`freqmap.calibration.evaluate.PointPool`).
2. **Failed points**: points that fail at the prior are excluded and reported; a point that fails at a trial
   parameter vector gets the residual :data:`FAILED_RESIDUAL_HZ` (the trust region then rejects the step).
3. **Glitches of the reference** (:mod:`freqmap.calibration.glitches`): a first fit with a robust loss
   (``soft_l1``, scale ``f_scale_hz``) is insensitive to them; its residual outliers are flagged (with the
   mass-trend test's finding alongside), and the fit is refined with the plain (linear) loss on the unflagged
   points. The headline RMS / max are on the unflagged points; the figures on all points are reported too.
4. **Uncertainty** (linearised, :func:`covariance`): s^2 (J^T J)^-1 of the internal coordinates at the solution,
   s^2 = SSR/(n - p) on the unflagged points; standard errors of the values (for a log10 coordinate
   sigma_value ~= value ln(10) sigma_x) and the correlation matrix; pairs with |correlation| >
   :data:`CORRELATION_WARN` are warned about as not separately identifiable, as are parameters at a bound.
"""

from __future__ import annotations

import dataclasses
import datetime
import math
import os
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from scipy.optimize import least_squares

from freqmap._stats import ErrorStats
from freqmap.calibration.evaluate import EVALUATOR, PointPool
from freqmap.calibration.glitches import mass_trend_outliers, residual_outliers
from freqmap.calibration.parameters import Parameter, apply_overrides, parameter_bounds, resolve_parameters
from freqmap.calibration.reference import REFERENCE_NAME, load_reference, reference_name_for
from freqmap.errors import FreqmapError, ValidationError
from freqmap.model import Fidelity
from freqmap.variants import CraneVariant, crane_path, crane_ref, load_crane

__all__ = [
    "CORRELATION_WARN",
    "DEFAULT_F_SCALE_HZ",
    "DEFAULT_LOSS",
    "FAILED_RESIDUAL_HZ",
    "loss_cost",
    "CalibrationResult",
    "calibrate",
    "covariance",
    "residual_stats",
]

#: Residual [Hz] given to a point that fails at a trial parameter vector (but not at the prior).
FAILED_RESIDUAL_HZ = 1.0
#: Robust loss and its scale [Hz] of the first (glitch-insensitive) fit.
DEFAULT_LOSS = "soft_l1"
DEFAULT_F_SCALE_HZ = 0.03
#: |correlation| above this: parameters not separately identifiable.
CORRELATION_WARN = 0.95
#: Parameter vectors kept by the objective's cache (the Jacobian batch re-uses the last residual's vector).
_CACHE_VECTORS = 64
_POINT_AXES = ("lift_stroke_m", "jib_stroke_m", "extension_m", "tip_mass_kg")


def residual_stats(r: np.ndarray) -> dict:
    """Statistics of the finite residuals ``r`` [Hz] as calibration files and reports write them.

    Returns
    -------
    dict
        ``n`` (count), ``rms_hz``, ``max_hz`` (largest absolute residual) and ``mean_hz`` [Hz]; NaN when empty.
    """
    s = ErrorStats.of(r, finite_only=True)
    return {"n": s.count, "rms_hz": s.rms_hz, "max_hz": s.max_abs_hz, "mean_hz": s.mean_hz}


@dataclass
class CalibrationResult:
    """Outcome of :func:`calibrate` (``to_dict`` is JSON-safe).

    ``points`` is the reference table with ``f1_model_hz``, ``residual_hz`` [Hz], ``mode_label``, ``failed``,
    ``flagged``, ``flag_reason`` and ``fitted_on``; ``metrics`` holds :func:`residual_stats` dicts
    (``fit_unflagged`` is the headline, ``fit_all``, ``per_mass``, and ``holdout_*`` when masses were held out).
    """

    crane: str
    crane_path: str
    reference: str
    reference_crane: str
    parameters: list[Parameter]
    fixed_overrides: dict
    fitted: dict
    std_error: dict
    correlation: np.ndarray
    warnings: list[str]
    points: pd.DataFrame
    metrics: dict
    flagged: list[dict]
    failed: list[dict]
    fit_masses_kg: list[float]
    holdout_masses_kg: list[float]
    nfev: int
    n_vectors: int
    time_s: float
    loss: str
    f_scale_hz: float
    optimizer_message: str
    date: str = field(default_factory=lambda: datetime.date.today().isoformat())

    def to_dict(self) -> dict:
        """Plain dict of the result (the points as a list of records)."""
        return {
            "crane": self.crane, "crane_path": self.crane_path, "reference": self.reference,
            "reference_crane": self.reference_crane, "date": self.date,
            "parameters": [{**dataclasses.asdict(p), "fitted": self.fitted[p.path],
                            "std_error": self.std_error[p.path]["std_error"],
                            "rel_std_error": self.std_error[p.path]["rel_std_error"],
                            "at_bound": self.std_error[p.path]["at_bound"]} for p in self.parameters],
            "fixed_overrides": self.fixed_overrides,
            "correlation": {"paths": [p.path for p in self.parameters], "matrix": self.correlation.tolist()},
            "warnings": self.warnings, "metrics": self.metrics, "flagged": self.flagged, "failed": self.failed,
            "fit_masses_kg": self.fit_masses_kg, "holdout_masses_kg": self.holdout_masses_kg,
            "nfev": self.nfev, "n_vectors": self.n_vectors, "time_s": self.time_s, "loss": self.loss,
            "f_scale_hz": self.f_scale_hz, "optimizer_message": self.optimizer_message,
            "points": [{k: (v.item() if isinstance(v, np.generic) else v) for k, v in row.items()}
                       for row in self.points.to_dict(orient="records")],
        }


# ================================================================================================
# Objective
# ================================================================================================
def loss_cost(r: np.ndarray, loss: str, f_scale_hz: float) -> float:
    """The cost [Hz^2] scipy.optimize.least_squares minimises: 0.5 sum f_scale^2 rho((r / f_scale)^2)."""
    z = (np.asarray(r, float) / f_scale_hz) ** 2
    rho = {"linear": lambda z: z, "soft_l1": lambda z: 2.0 * (np.sqrt(1.0 + z) - 1.0),
           "huber": lambda z: np.where(z <= 1.0, z, 2.0 * np.sqrt(z) - 1.0), "cauchy": np.log1p,
           "arctan": np.arctan}[loss](z)
    return float(0.5 * f_scale_hz**2 * np.sum(rho))


class _Objective:
    """Residuals [Hz] and batched forward-difference Jacobian [Hz per coordinate] in the internal coordinates."""

    def __init__(self, pool: PointPool, params: list[Parameter], fixed: Mapping[str, Any], f_ref: np.ndarray,
                 fit_rows: np.ndarray, progress: Callable[[dict], None] | None, loss: str = "linear",
                 f_scale_hz: float = 1.0) -> None:
        self.pool, self.params, self.fixed = pool, params, dict(fixed)
        self.loss, self.f_scale_hz = loss, float(f_scale_hz)
        self.f_ref, self.rows = f_ref, fit_rows
        self.cache: dict[bytes, dict] = {}
        self.progress = progress
        self.nfev = 0
        self.best = math.inf

    def overrides(self, x: np.ndarray) -> dict:
        ov = dict(self.fixed)
        for p, xi in zip(self.params, x, strict=True):
            ov[p.path] = p.value_of(xi)
        return ov

    def run(self, xs: Sequence[np.ndarray]) -> list[dict]:
        keys = [np.asarray(x, dtype=float).tobytes() for x in xs]
        todo = [(k, x) for k, x in zip(keys, xs, strict=True) if k not in self.cache]
        if todo:
            res = self.pool.evaluate([self.overrides(x) for _k, x in todo])
            for (k, _x), r in zip(todo, res, strict=True):
                self.cache[k] = r
        if len(self.cache) > _CACHE_VECTORS:  # keep the last evaluations only
            for k in list(self.cache)[: len(self.cache) - _CACHE_VECTORS]:
                if k not in keys:
                    del self.cache[k]
        return [self.cache[k] for k in keys]

    def residual(self, x: np.ndarray) -> np.ndarray:
        self.nfev += 1
        f = self.run([x])[0]["f1_hz"][self.rows]
        r = f - self.f_ref[self.rows]
        r = np.where(np.isfinite(r), r, FAILED_RESIDUAL_HZ)
        rms = float(np.sqrt(np.mean(r**2)))
        self.best = min(self.best, rms)
        if self.progress is not None:
            self.progress({"nfev": self.nfev, "rms_hz": rms, "best_rms_hz": self.best,
                           "cost": loss_cost(r, self.loss, self.f_scale_hz),
                           "values": {p.path: p.from_x(float(xi)) for p, xi in zip(self.params, x, strict=True)}})
        return r

    def jacobian(self, x: np.ndarray) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        xs, steps = [], []
        for j, p in enumerate(self.params):
            h = p.fd_step
            _lo, hi = p.x_bounds
            if x[j] + h > hi:
                h = -h
            xj = x.copy()
            xj[j] += h
            xs.append(xj)
            steps.append(h)
        res = self.run([x, *xs])
        f0 = res[0]["f1_hz"][self.rows]
        J = np.zeros((len(self.rows), len(self.params)))
        for j, (r, h) in enumerate(zip(res[1:], steps, strict=True)):
            d = (r["f1_hz"][self.rows] - f0) / h
            J[:, j] = np.where(np.isfinite(d), d, 0.0)
        return J


# ================================================================================================
# Uncertainty
# ================================================================================================
def _scaled_normal_matrix(J: np.ndarray, params: list[Parameter]) -> tuple[np.ndarray, np.ndarray]:
    # scale each column to a natural unit of its coordinate (a decade, or the plausible range) before the
    # pseudo-inverse: raw columns per Pa and per decade differ by 1e9 and pinv's cutoff would drop directions
    scale = np.array([1.0 if q.log else (q.hi - q.lo) for q in params])
    return J * scale, scale


def _parameter_errors(params: list[Parameter], x: np.ndarray, fitted: Mapping[str, float], sd_x: np.ndarray,
                      dead: np.ndarray, corr: np.ndarray, warnings: list[str]) -> dict:
    out = {}
    for j, par in enumerate(params):
        v = fitted[par.path]
        sd = v * math.log(10.0) * sd_x[j] if par.log else sd_x[j]
        if dead[j]:
            warnings.append(f"{par.path} has no effect on f1 at these points (e.g. a chamber that this "
                            "trapped_chambers option does not trap): left at its start value, no standard error")
            out[par.path] = {"std_error": math.nan, "rel_std_error": math.nan, "at_bound": False, "no_effect": True}
            corr[j, :] = corr[:, j] = 0.0
            corr[j, j] = 1.0
            continue
        lo, hi = par.x_bounds
        at_bound = bool(min(abs(x[j] - lo), abs(hi - x[j])) < 1e-3 * abs(hi - lo))
        out[par.path] = {"std_error": float(sd), "rel_std_error": float(sd / abs(v)) if v else math.nan,
                         "at_bound": at_bound, "no_effect": False}
        if at_bound:
            warnings.append(f"{par.path} = {v:.4g} {par.unit} sits at a bound of its plausible range "
                            f"[{par.lo:g}, {par.hi:g}]: the standard error is not meaningful and the data "
                            "want a value beyond the stated range")
    return out


def covariance(J: np.ndarray, r: np.ndarray, params: list[Parameter], x: np.ndarray,
               fitted: Mapping[str, float]) -> tuple[dict, np.ndarray, list[str]]:
    """Linearised standard errors and correlations of the fitted parameters.

    Parameters
    ----------
    J : ndarray, shape (n, p)
        Jacobian of the residuals [Hz per internal coordinate] at the solution.
    r : ndarray, shape (n,)
        Residuals [Hz] of the points the fit used.
    params : list of Parameter
    x : ndarray, shape (p,)
        Solution in the internal coordinates.
    fitted : mapping
        ``path -> fitted value`` [unit].

    Returns
    -------
    std_error : dict
        ``path -> {"std_error" [unit], "rel_std_error" [-], "at_bound", "no_effect"}``.
    correlation : ndarray, shape (p, p)
    warnings : list of str
        Rank deficiency, parameters without effect, at a bound, or not separately identifiable.
    """
    n, p = J.shape
    warnings: list[str] = []
    s2 = float(np.sum(r**2)) / max(n - p, 1)
    Js, scale = _scaled_normal_matrix(J, params)
    JtJ = Js.T @ Js
    cov = s2 * np.linalg.pinv(JtJ) * np.outer(scale, scale)
    sd_x = np.sqrt(np.maximum(np.diag(cov), 0.0))
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov / np.outer(sd_x, sd_x)
    corr = np.where(np.isfinite(corr), corr, 0.0)
    np.fill_diagonal(corr, 1.0)
    col = np.linalg.norm(Js, axis=0)
    dead = col <= 1e-9 * max(float(col.max()), 1e-300)
    if np.linalg.matrix_rank(JtJ[np.ix_(~dead, ~dead)]) < int((~dead).sum()):
        warnings.append("the Jacobian is rank deficient: some parameter combinations have no effect on f1 here")
    out = _parameter_errors(params, x, fitted, sd_x, dead, corr, warnings)
    for a in range(p):
        for b in range(a + 1, p):
            if not (dead[a] or dead[b]) and abs(corr[a, b]) > CORRELATION_WARN:
                warnings.append(f"{params[a].path} and {params[b].path} are not separately identifiable from "
                                f"these data (correlation {corr[a, b]:+.3f}): only a combination is determined")
    return out, corr, warnings


# ================================================================================================
# calibrate(): problem set-up, the two fit stages, the result
# ================================================================================================
@dataclass
class _Problem:
    """What one calibration fits: the variant, the reference rows and which of them are fitted."""

    variant: CraneVariant
    crane_ref: str
    ref_key: str
    fixed: dict
    params: list[Parameter]
    ref: pd.DataFrame
    f_ref: np.ndarray
    masses: list[float]
    fit_m: list[float]
    hold_m: list[float]
    in_fit: np.ndarray


@dataclass
class _Fit:
    """State of the fit as the stages advance it."""

    x_start: np.ndarray
    x: np.ndarray
    failed_mask: np.ndarray
    failed: list[dict]
    usable: np.ndarray
    rows: np.ndarray
    flag_info: dict = field(default_factory=dict)
    nfev: int = 0
    robust: bool = False
    message: str = ""
    J: np.ndarray | None = None
    f_fin: dict | None = None
    n_vectors: int = 0


def _check_fidelity(fidelity: Mapping[str, Any] | None) -> None:
    """Refuse a bad fidelity here, not in every worker after the pool has started."""
    try:
        Fidelity(**dict(fidelity or {}))
    except TypeError as exc:
        raise ValidationError(f"calibrate: fidelity {dict(fidelity or {})!r}: {exc}") from None


def _setup(crane: str | CraneVariant, parameters: Sequence[str] | Sequence[Parameter], reference: Any,
           reference_path: str | Path | None, reference_crane: str | None, fit_masses_kg: Sequence[float] | None,
           fixed: Mapping[str, Any] | None, bounds: Mapping[str, tuple[float, float]] | None) -> _Problem:
    variant = crane if isinstance(crane, CraneVariant) else load_crane(crane)
    ref_key = reference_crane or reference_name_for(variant)
    if isinstance(crane, CraneVariant) and not Path(variant.path).is_file():
        raise ValidationError("calibrate: a CraneVariant must come from a file (workers reload it); pass its path")
    ref_of_crane = crane_ref(variant.path if isinstance(crane, CraneVariant) else crane)
    fixed = dict(fixed or {})
    base = apply_overrides(variant, fixed)
    params = [p if isinstance(p, Parameter) else None for p in parameters]
    if any(p is None for p in params):
        params = resolve_parameters(base, [str(p) for p in parameters], bounds=bounds)
    ref = (reference if reference is not None else load_reference(ref_key, reference_path)).reset_index(drop=True)
    masses = sorted(set(float(m) for m in ref["tip_mass_kg"]))
    if fit_masses_kg is None:
        fit_m = masses
    else:
        fit_m = sorted(float(m) for m in fit_masses_kg)
        bad = [m for m in fit_m if m not in masses]
        if bad:
            raise ValidationError(f"calibrate: fit mass(es) {bad} kg not in the reference; it has {masses} kg")
    return _Problem(variant=variant, crane_ref=ref_of_crane, ref_key=ref_key, fixed=fixed, params=list(params),
                    ref=ref, f_ref=ref["f1_hz"].to_numpy(dtype=float), masses=masses, fit_m=fit_m,
                    hold_m=[m for m in masses if m not in fit_m], in_fit=ref["tip_mass_kg"].isin(fit_m).to_numpy())


def _point_record(ref: pd.DataFrame, f_ref: np.ndarray, i: int) -> dict:
    """The operating point [m, m, m, kg] and the reference f1 [Hz] of reference row ``i``."""
    return {**{a: float(ref.at[i, a]) for a in _POINT_AXES}, "f1_ref_hz": float(f_ref[i])}


def _start(pb: _Problem, pool: PointPool, x0: Mapping[str, float] | None) -> _Fit:
    """Evaluate the start vector; points failing there are excluded from the fit."""
    lo, hi = parameter_bounds(pb.params)
    x_start = np.clip(np.array([p.to_x(float((x0 or {}).get(p.path, p.prior))) for p in pb.params]), lo, hi)
    prior_eval = pool.evaluate([{**pb.fixed, **{p.path: p.from_x(x) for p, x in zip(pb.params, x_start,
                                                                                     strict=True)}}])[0]
    failed_mask = ~np.isfinite(prior_eval["f1_hz"])
    failed = [{**_point_record(pb.ref, pb.f_ref, i), "error": str(prior_eval["error"][i])}
              for i in np.flatnonzero(failed_mask)]
    usable = pb.in_fit & ~failed_mask
    if usable.sum() <= len(pb.params):
        raise FreqmapError(f"calibrate: only {int(usable.sum())} usable reference points for {len(pb.params)} "
                           f"parameters (failed at the prior: {len(failed)})")
    return _Fit(x_start=x_start, x=x_start, failed_mask=failed_mask, failed=failed, usable=usable,
                rows=np.flatnonzero(usable))


def _robust_stage(pb: _Problem, fit: _Fit, pool: PointPool, loss: str, f_scale_hz: float, max_nfev: int,
                  progress: Callable[[dict], None]) -> None:
    """Robust-loss fit on the usable points; its residual outliers become flagged glitches."""
    suspects = mass_trend_outliers(pb.ref)
    lo, hi = parameter_bounds(pb.params)
    obj = _Objective(pool, pb.params, pb.fixed, pb.f_ref, fit.rows, progress, loss, f_scale_hz)
    sol = least_squares(obj.residual, fit.x, jac=obj.jacobian, bounds=(lo, hi), loss=loss, f_scale=f_scale_hz,
                        x_scale="jac", max_nfev=max_nfev, xtol=1e-6, ftol=1e-8, gtol=1e-8)
    fit.x, fit.nfev = sol.x, fit.nfev + obj.nfev
    r_all = obj.run([fit.x])[0]["f1_hz"] - pb.f_ref
    res_flags, thr = residual_outliers(np.where(np.isfinite(r_all), r_all, 0.0), fit.usable)
    for i in np.flatnonzero(res_flags):
        i = int(i)
        fit.flag_info[i] = {"reason": "model-residual" + (" + mass-trend" if i in suspects else ""),
                            "deviation_hz": float(r_all[i]), "threshold_hz": thr,
                            "mass_trend_deviation_hz": float(suspects[i]["deviation_hz"]) if i in suspects
                            else math.nan}
    fit.rows = np.flatnonzero(fit.usable & ~np.isin(np.arange(len(pb.ref)), list(fit.flag_info)))


def _refine_stage(pb: _Problem, fit: _Fit, pool: PointPool, max_nfev: int,
                  progress: Callable[[dict], None]) -> None:
    """Linear-loss fit on the unflagged points; the Jacobian and f1 at the solution for the result."""
    lo, hi = parameter_bounds(pb.params)
    obj = _Objective(pool, pb.params, pb.fixed, pb.f_ref, fit.rows, progress)
    sol = least_squares(obj.residual, fit.x, jac=obj.jacobian, bounds=(lo, hi), loss="linear", x_scale="jac",
                        max_nfev=max_nfev, xtol=1e-8, ftol=1e-10, gtol=1e-10)
    fit.x, fit.nfev = sol.x, fit.nfev + obj.nfev
    fit.message = str(sol.message)
    fit.J = obj.jacobian(fit.x)
    fit.f_fin = obj.run([fit.x])[0]
    fit.n_vectors = pool.n_vectors


def _points_table(pb: _Problem, fit: _Fit, r_fin: np.ndarray) -> pd.DataFrame:
    """The reference points with model f1, residual [Hz] and the flags of this calibration."""
    pts = pb.ref.copy()
    pts["f1_model_hz"] = fit.f_fin["f1_hz"]
    pts["residual_hz"] = r_fin
    pts["mode_label"] = fit.f_fin["mode_label"]
    pts["failed"] = fit.failed_mask | ~np.isfinite(r_fin)
    pts["flagged"] = np.isin(np.arange(len(pb.ref)), list(fit.flag_info))
    pts["flag_reason"] = [fit.flag_info.get(i, {}).get("reason", "") for i in range(len(pb.ref))]
    pts["fitted_on"] = pb.in_fit
    return pts


def _metrics(pb: _Problem, pts: pd.DataFrame, r_fin: np.ndarray, known_flags: np.ndarray | None) -> dict:
    """Error statistics [Hz]: fitted points (unflagged and all), per tip mass, held-out masses."""
    flagged_mask = pts["flagged"].to_numpy()
    good = ~pts["failed"].to_numpy()
    unfl = good & ~flagged_mask
    in_fit = pb.in_fit
    metrics = {
        "fit_unflagged": residual_stats(r_fin[in_fit & unfl]), "fit_all": residual_stats(r_fin[in_fit & good]),
        "n_points": int(len(pb.ref)), "n_fit_points": int(in_fit.sum()), "n_flagged": int(flagged_mask.sum()),
        "n_failed": int((~good).sum()),
        "per_mass": [{"tip_mass_kg": m, "fitted_on": m in pb.fit_m,
                      **{f"unflagged_{k}": v
                         for k, v in residual_stats(r_fin[(pts.tip_mass_kg == m).to_numpy() & unfl]).items()},
                      **{f"all_{k}": v
                         for k, v in residual_stats(r_fin[(pts.tip_mass_kg == m).to_numpy() & good]).items()}}
                     for m in pb.masses],
    }
    if pb.hold_m:
        h = ~in_fit
        metrics["holdout_all"] = residual_stats(r_fin[h & good])
        known = np.zeros(len(pb.ref), dtype=bool) if known_flags is None else np.asarray(known_flags, dtype=bool)
        metrics["holdout_unflagged"] = residual_stats(r_fin[h & unfl & ~known])
    return metrics


def _point_lists(pb: _Problem, fit: _Fit, r_fin: np.ndarray) -> tuple[list[dict], list[dict]]:
    """Flagged points (with reason and deviation) and failed points (at the prior or at the fitted values)."""
    f_model = fit.f_fin["f1_hz"]
    flagged = [{**_point_record(pb.ref, pb.f_ref, i), "f1_model_hz": float(f_model[i]),
                "residual_hz": float(r_fin[i]), **dict(fit.flag_info[i])} for i in sorted(fit.flag_info)]
    failed = list(fit.failed)
    for i in np.flatnonzero(~fit.failed_mask & ~np.isfinite(r_fin)):  # failed only at the fitted values
        failed.append({**_point_record(pb.ref, pb.f_ref, i),
                       "error": "at the fitted values: " + str(fit.f_fin["error"][i])})
    return flagged, failed


def _result(pb: _Problem, fit: _Fit, *, known_flags: np.ndarray | None, reference_label: str, loss: str,
            f_scale_hz: float, t0: float) -> CalibrationResult:
    fitted = {p.path: p.value_of(xi) for p, xi in zip(pb.params, fit.x, strict=True)}
    r_fin = fit.f_fin["f1_hz"] - pb.f_ref
    std, corr, warns = covariance(fit.J, r_fin[fit.rows], pb.params, fit.x, fitted)
    for j, p in enumerate(pb.params):  # no effect on f1: report the start value, not where FD noise pushed it
        if std[p.path].get("no_effect"):
            fitted[p.path] = p.value_of(fit.x_start[j])
    pts = _points_table(pb, fit, r_fin)
    flagged, failed = _point_lists(pb, fit, r_fin)
    if failed:
        warns.append(f"{len(failed)} reference point(s) failed in the model and are excluded: " +
                     "; ".join(f"X {d['lift_stroke_m']:g} m, Y {d['jib_stroke_m']:g} m, m {d['tip_mass_kg']:g} kg"
                               for d in failed))
    return CalibrationResult(
        crane=pb.variant.name, crane_path=str(crane_path(pb.crane_ref)), reference=reference_label,
        reference_crane=pb.ref_key, parameters=list(pb.params), fixed_overrides=pb.fixed, fitted=fitted,
        std_error=std, correlation=corr, warnings=warns, points=pts, metrics=_metrics(pb, pts, r_fin, known_flags),
        flagged=flagged, failed=failed, fit_masses_kg=pb.fit_m, holdout_masses_kg=pb.hold_m, nfev=fit.nfev,
        n_vectors=fit.n_vectors, time_s=time.perf_counter() - t0, loss=loss if fit.robust else "linear",
        f_scale_hz=f_scale_hz, optimizer_message=fit.message)


def _default_label(reference: pd.DataFrame | None, reference_path: str | Path | None) -> str:
    """Name of the reference in results and files: the shipped one's, else the file name or ``'<DataFrame>'``."""
    if reference is None and reference_path is None:
        return REFERENCE_NAME
    return str(reference_path or "<DataFrame>")


def _fit(pb: _Problem, pool: PointPool, *, loss: str, f_scale_hz: float, x0: Mapping[str, float] | None,
         max_nfev: int, progress: Callable[[dict], None] | None, detect_glitches: bool) -> _Fit:
    stage = {"name": "prior"}

    def prog(d: dict) -> None:
        if progress is not None:
            progress({"stage": stage["name"], **d})

    fit = _start(pb, pool, x0)
    fit.robust = detect_glitches and loss != "linear"
    if fit.robust:
        stage["name"] = "robust fit"
        _robust_stage(pb, fit, pool, loss, f_scale_hz, max_nfev, prog)
    stage["name"] = "refine (linear loss, unflagged points)"
    _refine_stage(pb, fit, pool, max_nfev, prog)
    return fit


def calibrate(crane: str | CraneVariant, parameters: Sequence[str] | Sequence[Parameter], *,
              reference: pd.DataFrame | None = None, reference_path: str | Path | None = None,
              reference_crane: str | None = None, fit_masses_kg: Sequence[float] | None = None,
              fixed: Mapping[str, Any] | None = None, bounds: Mapping[str, tuple[float, float]] | None = None,
              loss: str = DEFAULT_LOSS, f_scale_hz: float = DEFAULT_F_SCALE_HZ, workers: int | None = None,
              fidelity: Mapping[str, Any] | None = None, pool: PointPool | None = None,
              x0: Mapping[str, float] | None = None, max_nfev: int = 40,
              progress: Callable[[dict], None] | None = None, detect_glitches: bool = True,
              evaluator: str = EVALUATOR, known_flags: np.ndarray | None = None,
              reference_label: str | None = None) -> CalibrationResult:
    """Fit variant figures to reference f1 data [Hz] (see the module docstring for the procedure).

    Parameters
    ----------
    crane : str or CraneVariant
        Registered name or TOML path (a ``CraneVariant`` must have been loaded from a file: workers reload it).
    parameters : sequence of str or Parameter
        Dotted figure paths (bounds from the plausible ranges) or prepared :class:`Parameter` objects.
    reference : DataFrame, optional
        Reference points (``lift_stroke_m, jib_stroke_m, extension_m, tip_mass_kg, f1_hz`` [m, m, m, kg, Hz]);
        default the rows of :func:`freqmap.calibration.load_reference` for ``reference_crane``.
    reference_path, reference_crane : str or Path, str, optional
        Reference file (default :data:`freqmap.calibration.REFERENCE_CSV`) and the crane key in it (default the
        variant name without ``-calibrated``).
    fit_masses_kg : sequence of float, optional
        Fit only on these tip masses [kg]; the others are held out and reported (validation).
    fixed, bounds : mapping, optional
        Figures set (not fitted) for this calibration, e.g. ``{'hydraulics.trapped_chambers': 'piston'}``;
        ``path -> (lo, hi)`` overriding plausible ranges [unit of the figure].
    loss, f_scale_hz : str, float
        Robust loss of the first fit and its scale [Hz] (``'linear'`` disables it).
    workers : int, optional
        Worker processes (default ``min(2, cpu_count)``); ignored when ``pool`` is given.
    fidelity : mapping, optional
        :class:`freqmap.model.Fidelity` fields.
    pool : PointPool, optional
        Re-use a pool over the same points (it must cover the reference rows in the same order).
    x0 : mapping, optional
        Start values ``path -> value`` (default the priors).
    max_nfev : int
        Residual evaluations per optimisation stage.
    progress : callable, optional
        Called with ``{"stage", "nfev", "rms_hz", "best_rms_hz", "cost", "values"}`` after every residual
        evaluation (``cost`` [Hz^2]: the stage's loss, :func:`loss_cost`).
    detect_glitches : bool
        Flag and exclude reference glitches (else every point is fitted with the plain loss).
    evaluator : str
        Sweep-protocol evaluator factory (``'module:factory'``) of a pool made here.
    known_flags : ndarray of bool, optional
        Reference points known to be glitches (e.g. flagged by a calibration on all masses); excluded from
        ``metrics['holdout_unflagged']`` (the held-out points are never checked by this fit).
    reference_label : str, optional
        Name of the reference written into results and files (default :data:`REFERENCE_NAME` for the shipped
        file, else the file name or ``'<DataFrame>'``).

    Returns
    -------
    CalibrationResult

    Raises
    ------
    ValidationError
        Bad parameters, reference data or masses.
    FreqmapError
        If too few reference points are usable at the prior.
    """
    t0 = time.perf_counter()
    _check_fidelity(fidelity)
    pb = _setup(crane, parameters, reference, reference_path, reference_crane, fit_masses_kg, fixed, bounds)
    if own_pool := pool is None:
        pool = PointPool(pb.crane_ref, pb.ref, workers=workers or min(2, os.cpu_count() or 1), fidelity=fidelity,
                         evaluator=evaluator)
    try:
        fit = _fit(pb, pool, loss=loss, f_scale_hz=f_scale_hz, x0=x0, max_nfev=max_nfev, progress=progress,
                   detect_glitches=detect_glitches)
    finally:
        if own_pool:
            pool.close()
    label = reference_label or _default_label(reference, reference_path)
    return _result(pb, fit, known_flags=known_flags, reference_label=label, loss=loss, f_scale_hz=f_scale_hz, t0=t0)
