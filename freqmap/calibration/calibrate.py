"""Model updating: calibrate crane-variant figures to reference eigendata (thesis Appendix A).

The user names the figures to fit (dotted paths into the variant file, e.g. ``hydraulics.beta_eff_pa``);
their bounds are the figures' stated ``plausible`` ranges (see :mod:`freqmap.variants.schema`). The objective is the
lowest natural frequency f1 [Hz] of the Exudyn model at the reference operating points:

    r_i(p) = f1_model(point_i; p) - f1_ref,i        [Hz]

minimised with :func:`scipy.optimize.least_squares` (trust-region reflective, bounds). Why that solver:
the problem is a small (2-6 parameters), smooth, bounded nonlinear least-squares problem whose residuals
are expensive but cheap to batch; TRF handles the bounds natively, exposes a robust loss and returns the
Jacobian for the covariance. A gradient-free or global method would need 10-100x more model evaluations.

Procedure (:func:`calibrate`)
-----------------------------
1. **Parameters** (:func:`resolve_parameters`): internal coordinate log10(value) where the plausible range
   spans a decade or more (hi/lo >= :data:`LOG_SPAN_RATIO`), else the value itself. The Jacobian is
   computed by forward differences (:data:`FD_STEP_LOG10` decades, or :data:`FD_STEP_LINEAR` of the
   range), with all perturbed parameter vectors evaluated in one parallel batch.
2. **Evaluation** (:class:`PointPool`): the reference points form a grid (X, Y, s_E, m); it is evaluated
   with the sweep engine's worker machinery (:class:`freqmap.sweep.run.ChunkTask`, :func:`freqmap.sweep.run.run_chunk`)
   in a persistent pool of spawned processes. The evaluator (:func:`make_calibration_evaluator`) builds the
   Exudyn model *inside the worker* (a ``MainSystem`` is not picklable) from the crane reference plus the
   parameter overrides, one model per worker, re-posed point by point in snake order (the same chunking every
   evaluation, so the residual is a deterministic function of the parameters). Points that fail at the prior
   are excluded and reported; a point that fails at a trial parameter vector gets the residual
   :data:`FAILED_RESIDUAL_HZ` (the step is then rejected by the trust region).
3. **Glitches of the reference** (the thesis, section 3.2.1, reports failed ADAMS static analyses):

   * *mass trend* (:func:`mass_trend_outliers`, reference data only): at each pose 1/f1^2 is close to linear
     in the tip mass (spring-mass). Each interior-mass point is predicted from a line through the other
     masses at its pose; the worst point of a pose is flagged when its deviation exceeds
     ``max(MASS_TREND_FLOOR_HZ, MASS_TREND_REL x f1)``. Needs >= 4 masses per pose (with 3 the line through
     the other two cannot tell which point is wrong).
   * *model residual*: a first fit with a robust loss (``soft_l1``, scale ``f_scale_hz``) is insensitive
     to the glitches; points whose residual then exceeds ``max(RESIDUAL_FLOOR_HZ, RESIDUAL_K x 1.4826 x
     MAD)`` are flagged.

   Flagged points are listed with the reason, the fit is refined with the plain (linear) loss on the
   unflagged points, and the headline RMS / max are on the unflagged points; the figures on all points are
   reported too.
4. **Uncertainty** (linearised): covariance s^2 (J^T J)^-1 of the internal coordinates at the solution,
   s^2 = SSR/(n - p) on the unflagged points; standard errors of the values (for a log10 coordinate
   sigma_value ~= value ln(10) sigma_x) and the correlation matrix; pairs with |correlation| >
   :data:`CORRELATION_WARN` are warned about as not separately identifiable, as are parameters at a bound.

:func:`compare_trapped_chambers` repeats the calibration for each ``hydraulics.trapped_chambers`` option;
:func:`holdout_validation` calibrates on a subset of the masses and reports the error on the held-out ones.
:func:`write_calibrated_variant` writes ``<name>-calibrated.toml``; :func:`write_report` the markdown + PNG.
"""

from __future__ import annotations

import dataclasses
import datetime
import json
import math
import os
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from freqmap.errors import FreqmapError, ValidationError
from freqmap.paths import REFERENCE_DIR
from freqmap.variants import CraneVariant, crane_path, figure_value, load_crane, replace_figure

#: Reference eigendata shipped with freqmap (thesis Appendix A, tidy format).
REFERENCE_CSV = REFERENCE_DIR / "thesis_appendix_a.csv"
REFERENCE_NAME = "thesis Appendix A (Kovanen 2003, ADAMS/Linear f1)"
#: A plausible range spanning at least this ratio hi/lo is fitted in log10.
LOG_SPAN_RATIO = 10.0
#: Forward-difference steps of the Jacobian: decades for log10 coordinates, fraction of the range otherwise.
FD_STEP_LOG10 = 1.0e-3
FD_STEP_LINEAR = 1.0e-3
#: Residual [Hz] given to a point that fails at a trial parameter vector (but not at the prior).
FAILED_RESIDUAL_HZ = 1.0
#: Robust loss and its scale [Hz] of the first (glitch-insensitive) fit.
DEFAULT_LOSS = "soft_l1"
DEFAULT_F_SCALE_HZ = 0.03
#: Model-residual glitch threshold: max(RESIDUAL_FLOOR_HZ, RESIDUAL_K x robust sigma).
RESIDUAL_K = 4.0
RESIDUAL_FLOOR_HZ = 0.06
#: Mass-trend glitch threshold: max(MASS_TREND_FLOOR_HZ, MASS_TREND_REL x f_ref).
MASS_TREND_REL = 0.12
MASS_TREND_FLOOR_HZ = 0.1
#: |correlation| above this: parameters not separately identifiable.
CORRELATION_WARN = 0.95
#: Points per worker chunk (model rebuilt at each chunk start).
DEFAULT_CHUNK_POINTS = 13
EVALUATOR = "freqmap.calibration.calibrate:make_calibration_evaluator"
TRAPPED_PATH = "hydraulics.trapped_chambers"


# ================================================================================================
# Reference data
# ================================================================================================
def reference_name_for(crane: CraneVariant) -> str:
    """Reference crane key of a variant: its name without a ``-calibrated`` suffix."""
    return crane.name.removesuffix("-calibrated")


def load_reference(crane: str, path: str | Path | None = None):
    """Reference eigendata rows of one crane (status ``ok``) as a pandas DataFrame.

    Parameters
    ----------
    crane : str
        Value of the ``crane`` column (``'tj71f72'``, ``'patu655'``, ``'tj71f100'`` in the shipped file).
    path : str or Path, optional
        Tidy eigendata CSV or Parquet with ``lift_stroke_m, jib_stroke_m, extension_m, tip_mass_kg, f1_hz``
        [m, m, m, kg, Hz] (default :data:`REFERENCE_CSV`).

    Raises
    ------
    ValidationError
        Missing columns or no rows for ``crane``.
    """
    import pandas as pd

    path = Path(path or REFERENCE_CSV)
    if not path.is_file():
        raise ValidationError(f"reference file {path} does not exist")
    df = pd.read_parquet(path) if path.suffix == ".parquet" else pd.read_csv(path)
    need = ["lift_stroke_m", "jib_stroke_m", "extension_m", "tip_mass_kg", "f1_hz"]
    missing = [c for c in need if c not in df.columns]
    if missing:
        raise ValidationError(f"reference file {path}: missing column(s) {missing}; needs {need}")
    if "crane" in df.columns:
        names = sorted(set(df["crane"]))
        df = df[df["crane"] == crane]
        if df.empty:
            raise ValidationError(f"reference file {path}: no rows for crane '{crane}'; it holds {names}")
    if "status" in df.columns:
        df = df[df["status"] == "ok"]
    df = df[need].astype(float).reset_index(drop=True)
    if not np.all(np.isfinite(df.to_numpy())) or np.any(df["f1_hz"] <= 0):
        raise ValidationError(f"reference file {path}: non-finite values or f1_hz <= 0 for crane '{crane}'")
    return df


# ================================================================================================
# Parameters
# ================================================================================================
@dataclass(frozen=True)
class Parameter:
    """One fitted figure.

    Attributes
    ----------
    path : str
        Dotted figure path.
    prior : float
        Value in the variant file [unit].
    lo, hi : float
        Bounds [unit] (the figure's plausible range unless given).
    log : bool
        Fit log10(value) (range spans a decade or more).
    unit : str
    """

    path: str
    prior: float
    lo: float
    hi: float
    log: bool
    unit: str = ""

    def to_x(self, value: float) -> float:
        """Internal coordinate of a value."""
        return math.log10(value) if self.log else float(value)

    def from_x(self, x: float) -> float:
        """Value of an internal coordinate."""
        return float(10.0 ** x) if self.log else float(x)

    @property
    def x_bounds(self) -> tuple[float, float]:
        return self.to_x(self.lo), self.to_x(self.hi)

    @property
    def fd_step(self) -> float:
        return FD_STEP_LOG10 if self.log else FD_STEP_LINEAR * (self.hi - self.lo)


def _unit(crane: CraneVariant, path: str) -> str:
    for p, _v, unit, _f in crane.iter_figures():
        if p == path:
            return unit
    return ""


def resolve_parameters(crane: CraneVariant, paths: Sequence[str],
                       bounds: Mapping[str, tuple[float, float]] | None = None,
                       log: Mapping[str, bool] | None = None) -> list[Parameter]:
    """Build the fitted parameters from dotted figure paths.

    Parameters
    ----------
    crane : CraneVariant
    paths : sequence of str
        Dotted paths of scalar figures, e.g. ``['hydraulics.beta_eff_pa', 'lift_cylinder.bore_diameter_m']``.
    bounds : mapping, optional
        ``path -> (lo, hi)`` overriding the plausible range (same unit as the figure).
    log : mapping, optional
        ``path -> bool`` forcing the log10 coordinate on or off.

    Raises
    ------
    ValidationError
        Unknown or non-scalar field, a figure without plausible range and without explicit bounds, a prior
        outside the bounds, a duplicate, or log scale for a range that includes 0.
    """
    if not paths:
        raise ValidationError("calibrate: name at least one parameter (dotted figure path, e.g. "
                              "'hydraulics.beta_eff_pa')")
    if len(set(paths)) != len(paths):
        raise ValidationError(f"calibrate: duplicate parameter(s) in {list(paths)}")
    bounds = dict(bounds or {})
    log = dict(log or {})
    out = []
    for path in paths:
        if path == TRAPPED_PATH:
            raise ValidationError(f"calibrate: '{TRAPPED_PATH}' is a choice, not a number; compare the options "
                                  "with --trapped (compare_trapped_chambers)")
        value = figure_value(crane, path)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ValidationError(f"calibrate: field '{path}' = {value!r} is not a scalar number")
        fig = crane.figures.get(path)
        if path in bounds:
            lo, hi = (float(v) for v in bounds[path])
        elif fig is not None and fig.plausible is not None:
            lo, hi = fig.plausible
        else:
            raise ValidationError(f"calibrate: field '{path}' of {crane.path or crane.name} has no plausible range; "
                                  "add plausible = [lo, hi] (with a note giving the reason) to the figure or pass "
                                  "explicit bounds")
        if not lo < hi:
            raise ValidationError(f"calibrate: bounds of '{path}' = [{lo:g}, {hi:g}]: lo must be below hi")
        if not lo <= value <= hi:
            raise ValidationError(f"calibrate: prior of '{path}' = {value:g} lies outside its bounds "
                                  f"[{lo:g}, {hi:g}]")
        use_log = log.get(path, lo > 0 and hi / lo >= LOG_SPAN_RATIO)
        if use_log and lo <= 0:
            raise ValidationError(f"calibrate: '{path}' cannot be fitted in log scale over [{lo:g}, {hi:g}] "
                                  "(the range must be positive)")
        out.append(Parameter(path, float(value), float(lo), float(hi), bool(use_log), _unit(crane, path)))
    return out


def apply_overrides(crane: CraneVariant, overrides: Mapping[str, Any]) -> CraneVariant:
    """Copy of ``crane`` with figures replaced (``path -> value``; validated by :func:`replace_figure`)."""
    for path, value in overrides.items():
        crane = replace_figure(crane, path, value)
    return crane


# ================================================================================================
# Evaluator (runs inside sweep workers)
# ================================================================================================
def make_calibration_evaluator(crane_ref: str, fidelity: Mapping[str, Any], n_modes: int) -> Callable:
    """Sweep-engine evaluator factory (see :mod:`freqmap.sweep.run`) for f1 of a variant with overrides.

    Parameters
    ----------
    crane_ref : str
        Registered name or absolute path of the variant.
    fidelity : mapping
        ``{"overrides": {path: value}, "fidelity": {Fidelity fields}}``.
    n_modes : int
        Ignored (only f1 is computed).

    Returns
    -------
    callable
        ``evaluate(point, reset) -> {"frequencies_hz": [f1], "mode_label", "solver_path"}``; the model is
        built here, in the worker, and rebuilt at ``reset`` (first point of a chunk).
    """
    from freqmap.model import (
        CraneModel,
        Fidelity,
        OperatingPoint,
        modal_analysis,
        single_thread_blas,
        solve_static,
    )

    unknown = set(fidelity) - {"overrides", "fidelity"}
    if unknown:
        raise ValidationError(f"calibration evaluator: unknown key(s) {sorted(unknown)}; allowed: overrides, fidelity")
    crane = apply_overrides(load_crane(crane_ref), dict(fidelity.get("overrides") or {}))
    fid = Fidelity(**dict(fidelity.get("fidelity") or {}))
    state: dict[str, Any] = {"model": None}

    def evaluate(point: Mapping[str, Any], reset: bool = False) -> dict:
        if reset or state["model"] is None:
            state["model"] = CraneModel(crane, fid)
        model = state["model"]
        try:
            model.set_point(OperatingPoint(float(point["lift_stroke_m"]), float(point["jib_stroke_m"]),
                                           float(point["extension_m"]), float(point["tip_mass_kg"])))
            with single_thread_blas():
                st = solve_static(model)
                ma = modal_analysis(model, n_modes=6, damped=False, all_shares=False)
        except Exception:
            state["model"] = None  # a failed solve leaves an unknown state: rebuild for the next point
            raise
        return {"frequencies_hz": [float(ma["f1_hz"])], "mode_label": ma["label"], "solver_path": st.path}

    return evaluate


# ================================================================================================
# Parallel evaluation of many parameter vectors
# ================================================================================================
def _pool_init() -> None:  # pragma: no cover - runs in workers
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")


class PointPool:
    """Evaluate f1 [Hz] at fixed operating points for many override sets, in parallel.

    Parameters
    ----------
    crane_ref : str
        Registered name or path of the variant (workers load it themselves).
    points : DataFrame
        Columns ``lift_stroke_m, jib_stroke_m, extension_m, tip_mass_kg`` [m, m, m, kg].
    workers : int
        Worker processes (1: in this process).
    fidelity : mapping, optional
        :class:`freqmap.model.build.Fidelity` fields.
    chunk_points : int
        Points per chunk (the model is rebuilt at every chunk start).
    evaluator : str
        Evaluator factory (``'module:function'``, sweep protocol); default :func:`make_calibration_evaluator`.
    on_points : callable, optional
        Called with the number of points just evaluated (progress).

    Notes
    -----
    The points are placed on the grid spanned by their unique axis values (the reference data of Appendix A
    are full grids); chunks that hold no requested point are not evaluated.
    """

    def __init__(self, crane_ref: str, points, workers: int = 2, fidelity: Mapping[str, Any] | None = None,
                 chunk_points: int = DEFAULT_CHUNK_POINTS, evaluator: str = EVALUATOR,
                 on_points: Callable[[int], None] | None = None) -> None:
        from freqmap.sweep import AXES, Grid, grid_points

        self.crane_ref = str(crane_ref)
        self.fidelity = dict(fidelity or {})
        self.evaluator = evaluator
        self.on_points = on_points
        self.workers = max(1, int(workers))
        axes = {a: tuple(sorted(set(float(v) for v in points[a]))) for a in AXES}
        self.grid = Grid(**axes)
        gp = grid_points(self.grid, 0, self.grid.n_points)
        index = {tuple(float(gp[a][i]) for a in AXES): int(gp["point_id"][i]) for i in range(self.grid.n_points)}
        self.point_ids = np.array([index[tuple(float(points[a].iloc[j]) for a in AXES)] for j in range(len(points))])
        cp = max(1, int(chunk_points))
        needed = sorted(set(int(i) // cp for i in self.point_ids))
        self.chunks = [(k, k * cp, min((k + 1) * cp, self.grid.n_points)) for k in needed]
        self.n_evaluated_points = sum(b - a for _k, a, b in self.chunks)
        self.n_vectors = 0
        self._pool = None
        if self.workers > 1:
            import multiprocessing as mp
            from concurrent.futures import ProcessPoolExecutor

            self._pool = ProcessPoolExecutor(max_workers=self.workers, mp_context=mp.get_context("spawn"),
                                             initializer=_pool_init)

    def __enter__(self) -> PointPool:
        return self

    def __exit__(self, *exc) -> bool:
        self.close()
        return False

    def close(self) -> None:
        """Shut the worker processes down."""
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None

    def evaluate(self, override_sets: Sequence[Mapping[str, Any]]) -> list[dict]:
        """f1 at every point for each override set.

        Returns
        -------
        list of dict
            Per override set: ``f1_hz`` (ndarray, NaN where failed or skipped), ``status``, ``error``,
            ``mode_label`` (lists, in the order of ``points``).
        """
        from freqmap.sweep import ChunkTask, run_chunk

        tasks = []
        for j, ov in enumerate(override_sets):
            fid = {"overrides": {k: (v if isinstance(v, str) else float(v)) for k, v in ov.items()},
                   "fidelity": self.fidelity}
            for k, a, b in self.chunks:
                tasks.append((j, ChunkTask(k, a, b, self.crane_ref, self.grid, self.evaluator, fid, 1)))
        rows: list[dict[int, tuple]] = [{} for _ in override_sets]

        def take(j: int, cols: Mapping[str, list]) -> None:
            for i, pid in enumerate(cols["point_id"]):
                rows[j][int(pid)] = (cols["status"][i], cols["f1_hz"][i], cols["error"][i], cols["mode_label"][i])
            if self.on_points is not None:
                self.on_points(len(cols["point_id"]))

        if self._pool is None:
            for j, t in tasks:
                take(j, run_chunk(t))
        else:
            futs = {self._pool.submit(run_chunk, t): j for j, t in tasks}
            from concurrent.futures import as_completed

            for fut in as_completed(futs):
                take(futs[fut], fut.result())
        self.n_vectors += len(override_sets)
        out = []
        for j in range(len(override_sets)):
            r = [rows[j].get(int(pid), ("failed", math.nan, "not evaluated", "")) for pid in self.point_ids]
            f = np.array([x[1] if x[0] == "ok" else math.nan for x in r], dtype=float)
            out.append({"f1_hz": f, "status": [x[0] for x in r], "error": [x[2] for x in r],
                        "mode_label": [x[3] for x in r]})
        return out


# ================================================================================================
# Glitch detection
# ================================================================================================
def mass_trend_outliers(ref, rel: float = MASS_TREND_REL, floor_hz: float = MASS_TREND_FLOOR_HZ) -> dict[int, dict]:
    """Reference points off the smooth mass trend (reference data only, no model).

    At each pose (X, Y, s_E) with >= 4 masses, 1/f1^2 is fitted as a line in the tip mass through all the other
    masses (spring-mass: 1/f1^2 = 4 pi^2 (m_eff + m)/k); the deviation of the left-out point is expressed in Hz
    (f_ref - f_line). Only *interior* masses are tested: at the lightest and heaviest mass the line would be
    extrapolated, and at 0 kg ("without gripper and rotator") another mode can be the lowest, which bends the
    trend physically. The worst point of a pose is flagged when ``|deviation| > max(floor_hz, rel x f_ref)``;
    the pose is then checked again without it (while >= 4 masses remain). With 3 masses per pose the line
    through the other two cannot tell which point is wrong: nothing is flagged (the model-residual test remains).

    Returns
    -------
    dict
        ``row index -> {"reason": "mass-trend", "deviation_hz": float, "threshold_hz": float}``.
    """
    poses: dict[tuple, list[int]] = {}
    for i, row in ref.iterrows():
        poses.setdefault((row.lift_stroke_m, row.jib_stroke_m, row.extension_m), []).append(int(i))
    flagged: dict[int, dict] = {}
    for idx in poses.values():
        cur = list(idx)
        while len(cur) >= 4:
            m = ref.loc[cur, "tip_mass_kg"].to_numpy()
            f = ref.loc[cur, "f1_hz"].to_numpy()
            u = 1.0 / f**2
            dev, thr = {}, {}
            for j, i in enumerate(cur):
                if m[j] in (m.min(), m.max()):
                    continue
                o = np.arange(len(cur)) != j
                a, b = np.polyfit(m[o], u[o], 1)
                pred = a * m[j] + b
                dev[i] = float(f[j] - (1.0 / math.sqrt(pred) if pred > 0 else math.inf))
                thr[i] = max(floor_hz, rel * float(f[j]))
            if not dev:
                break
            worst = max(dev, key=lambda i: abs(dev[i]) / thr[i])
            if abs(dev[worst]) <= thr[worst]:
                break
            flagged[worst] = {"reason": "mass-trend", "deviation_hz": dev[worst], "threshold_hz": thr[worst]}
            cur.remove(worst)
    return flagged


def residual_outliers(residual_hz: np.ndarray, use: np.ndarray, k: float = RESIDUAL_K,
                      floor_hz: float = RESIDUAL_FLOOR_HZ) -> tuple[np.ndarray, float]:
    """Points whose (robust-fit) residual exceeds ``max(floor_hz, k x 1.4826 x MAD)``.

    Parameters
    ----------
    residual_hz : ndarray
        Model - reference [Hz].
    use : ndarray of bool
        Points that take part (the others are never flagged).

    Returns
    -------
    flags : ndarray of bool
    threshold_hz : float
    """
    r = residual_hz[use]
    med = float(np.median(r))
    sigma = 1.4826 * float(np.median(np.abs(r - med)))
    thr = max(floor_hz, k * sigma)
    flags = np.zeros(len(residual_hz), dtype=bool)
    flags[use] = np.abs(r - med) > thr
    return flags, thr


# ================================================================================================
# Calibration
# ================================================================================================
@dataclass
class CalibrationResult:
    """Outcome of :func:`calibrate` (``to_dict`` is JSON-safe)."""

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
    points: Any  # DataFrame: the reference points with f1_model_hz, residual_hz, flags, use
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
        pts = self.points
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
            "points": [{k: (v.item() if hasattr(v, "item") else v) for k, v in row.items()}
                       for row in pts.to_dict(orient="records")],
        }


def _stats(r: np.ndarray) -> dict:
    r = np.asarray(r, dtype=float)
    r = r[np.isfinite(r)]
    if not len(r):
        return {"n": 0, "rms_hz": math.nan, "max_hz": math.nan, "mean_hz": math.nan}
    return {"n": int(len(r)), "rms_hz": float(np.sqrt(np.mean(r**2))), "max_hz": float(np.max(np.abs(r))),
            "mean_hz": float(np.mean(r))}


class _Objective:
    """Residuals and batched forward-difference Jacobian in the internal coordinates."""

    def __init__(self, pool: PointPool, params: list[Parameter], fixed: Mapping[str, Any], f_ref: np.ndarray,
                 fit_rows: np.ndarray, progress: Callable[[dict], None] | None) -> None:
        self.pool, self.params, self.fixed = pool, params, dict(fixed)
        self.f_ref, self.rows = f_ref, fit_rows
        self.cache: dict[bytes, dict] = {}
        self.progress = progress
        self.nfev = 0
        self.best = math.inf

    def overrides(self, x: np.ndarray) -> dict:
        ov = dict(self.fixed)
        for p, xi in zip(self.params, x, strict=True):
            ov[p.path] = min(max(p.from_x(float(xi)), p.lo), p.hi)
        return ov

    def run(self, xs: Sequence[np.ndarray]) -> list[dict]:
        keys = [np.asarray(x, dtype=float).tobytes() for x in xs]
        todo = [(k, x) for k, x in zip(keys, xs, strict=True) if k not in self.cache]
        if todo:
            res = self.pool.evaluate([self.overrides(x) for _k, x in todo])
            for (k, _x), r in zip(todo, res, strict=True):
                self.cache[k] = r
        if len(self.cache) > 64:  # keep the last evaluations only
            for k in list(self.cache)[: len(self.cache) - 64]:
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
                           "values": {p.path: p.from_x(float(xi)) for p, xi in zip(self.params, x, strict=True)}})
        return r

    def jacobian(self, x: np.ndarray) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        xs, steps = [], []
        for j, p in enumerate(self.params):
            h = p.fd_step
            lo, hi = p.x_bounds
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


def _covariance(J: np.ndarray, r: np.ndarray, params: list[Parameter], x: np.ndarray,
                fitted: Mapping[str, float]) -> tuple[dict, np.ndarray, list[str]]:
    n, p = J.shape
    warnings = []
    dof = max(n - p, 1)
    s2 = float(np.sum(r**2)) / dof
    # scale each column to a natural unit of its coordinate (a decade, or the plausible range) before the
    # pseudo-inverse: raw columns per Pa and per decade differ by 1e9 and pinv's cutoff would drop directions
    scale = np.array([1.0 if q.log else (q.hi - q.lo) for q in params])
    Js = J * scale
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
    for a in range(p):
        for b in range(a + 1, p):
            if not (dead[a] or dead[b]) and abs(corr[a, b]) > CORRELATION_WARN:
                warnings.append(f"{params[a].path} and {params[b].path} are not separately identifiable from "
                                f"these data (correlation {corr[a, b]:+.3f}): only a combination is determined")
    return out, corr, warnings


def calibrate(crane: str | CraneVariant, parameters: Sequence[str] | Sequence[Parameter], *,
              reference=None, reference_path: str | Path | None = None, reference_crane: str | None = None,
              fit_masses_kg: Sequence[float] | None = None, fixed: Mapping[str, Any] | None = None,
              bounds: Mapping[str, tuple[float, float]] | None = None, loss: str = DEFAULT_LOSS,
              f_scale_hz: float = DEFAULT_F_SCALE_HZ, workers: int | None = None,
              fidelity: Mapping[str, Any] | None = None, pool: PointPool | None = None,
              x0: Mapping[str, float] | None = None, max_nfev: int = 40,
              progress: Callable[[dict], None] | None = None, detect_glitches: bool = True,
              evaluator: str = EVALUATOR, known_flags: np.ndarray | None = None,
              reference_label: str | None = None) -> CalibrationResult:
    """Fit variant figures to reference f1 data (see the module docstring for the procedure).

    Parameters
    ----------
    crane : str or CraneVariant
        Registered name or TOML path (a ``CraneVariant`` must have been loaded from a file: workers reload it).
    parameters : sequence of str or Parameter
        Dotted figure paths (bounds from the plausible ranges) or prepared :class:`Parameter` objects.
    reference : DataFrame, optional
        Reference points (``lift_stroke_m, jib_stroke_m, extension_m, tip_mass_kg, f1_hz``); default the rows
        of :func:`load_reference` for ``reference_crane``.
    reference_path : str or Path, optional
        Reference file (default :data:`REFERENCE_CSV`).
    reference_crane : str, optional
        Key in the reference file (default the variant name without ``-calibrated``).
    fit_masses_kg : sequence of float, optional
        Fit only on these tip masses [kg]; the others are held out and reported (validation).
    fixed : mapping, optional
        Figures set (not fitted) for this calibration, e.g. ``{'hydraulics.trapped_chambers': 'piston'}``.
    bounds : mapping, optional
        ``path -> (lo, hi)`` overriding plausible ranges.
    loss, f_scale_hz : str, float
        Robust loss of the first fit and its scale [Hz] (``'linear'`` disables it).
    workers : int, optional
        Worker processes (default ``min(2, cpu_count)``); ignored when ``pool`` is given.
    fidelity : mapping, optional
        :class:`freqmap.model.build.Fidelity` fields.
    pool : PointPool, optional
        Re-use a pool over the same points (it must cover the reference rows in the same order).
    x0 : mapping, optional
        Start values ``path -> value`` (default the priors).
    max_nfev : int
        Residual evaluations per optimisation stage.
    progress : callable, optional
        Called with ``{"stage", "nfev", "rms_hz", "best_rms_hz", "values"}`` after every residual evaluation.
    detect_glitches : bool
        Flag and exclude reference glitches (else every point is fitted with the plain loss).
    reference_label : str, optional
        Name of the reference written into results and files (default :data:`REFERENCE_NAME` for the shipped
        file, else the file name or ``'<DataFrame>'``).
    known_flags : ndarray of bool, optional
        Reference points known to be glitches (e.g. flagged by a calibration on all masses); excluded from
        ``metrics['holdout_unflagged']`` (the held-out points are never checked by this fit).

    Returns
    -------
    CalibrationResult

    Raises
    ------
    ValidationError
        Bad parameters, reference data or masses.
    FreqmapError
        If the model fails at every point.
    """
    from scipy.optimize import least_squares

    t0 = time.perf_counter()
    variant = crane if isinstance(crane, CraneVariant) else load_crane(crane)
    ref_key = reference_crane or reference_name_for(variant)
    crane_ref = variant.path if isinstance(crane, CraneVariant) else str(crane)
    if isinstance(crane, CraneVariant) and not Path(crane_ref).is_file():
        raise ValidationError("calibrate: a CraneVariant must come from a file (workers reload it); pass its path")
    if not isinstance(crane, CraneVariant) and Path(str(crane)).suffix == ".toml":
        crane_ref = str(Path(crane).resolve())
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
    hold_m = [m for m in masses if m not in fit_m]
    in_fit = ref["tip_mass_kg"].isin(fit_m).to_numpy()
    f_ref = ref["f1_hz"].to_numpy(dtype=float)

    own_pool = pool is None
    if own_pool:
        pool = PointPool(crane_ref, ref, workers=workers or min(2, os.cpu_count() or 1), fidelity=fidelity,
                         evaluator=evaluator)
    stage = {"name": "prior"}

    def prog(d: dict) -> None:
        if progress is not None:
            progress({"stage": stage["name"], **d})

    try:
        x_start = np.array([p.to_x(float((x0 or {}).get(p.path, p.prior))) for p in params])
        lo = np.array([p.x_bounds[0] for p in params])
        hi = np.array([p.x_bounds[1] for p in params])
        x_start = np.clip(x_start, lo, hi)
        prior_eval = pool.evaluate([{**fixed, **{p.path: p.from_x(x) for p, x in zip(params, x_start, strict=True)}}])[0]
        failed_mask = ~np.isfinite(prior_eval["f1_hz"])
        failed = [{"lift_stroke_m": float(ref.at[i, "lift_stroke_m"]), "jib_stroke_m": float(ref.at[i, "jib_stroke_m"]),
                   "extension_m": float(ref.at[i, "extension_m"]), "tip_mass_kg": float(ref.at[i, "tip_mass_kg"]),
                   "f1_ref_hz": float(f_ref[i]), "error": str(prior_eval["error"][i])}
                  for i in np.flatnonzero(failed_mask)]
        usable = in_fit & ~failed_mask
        if usable.sum() <= len(params):
            raise FreqmapError(f"calibrate: only {int(usable.sum())} usable reference points for {len(params)} "
                               f"parameters (failed at the prior: {len(failed)})")
        flag_info: dict[int, dict] = {}
        suspects = mass_trend_outliers(ref) if detect_glitches else {}
        rows = np.flatnonzero(usable)
        nfev = 0
        x = x_start
        msg = ""
        robust = detect_glitches and loss != "linear"
        if robust:
            stage["name"] = "robust fit"
            obj = _Objective(pool, params, fixed, f_ref, rows, prog)
            sol = least_squares(obj.residual, x, jac=obj.jacobian, bounds=(lo, hi), loss=loss, f_scale=f_scale_hz,
                                x_scale="jac", max_nfev=max_nfev, xtol=1e-6, ftol=1e-8, gtol=1e-8)
            x, nfev = sol.x, nfev + obj.nfev
            f_now = obj.run([x])[0]["f1_hz"]
            r_all = f_now - f_ref
            res_flags, thr = residual_outliers(np.where(np.isfinite(r_all), r_all, 0.0), usable)
            for i in np.flatnonzero(res_flags):
                i = int(i)
                flag_info[i] = {"reason": "model-residual" + (" + mass-trend" if i in suspects else ""),
                                "deviation_hz": float(r_all[i]), "threshold_hz": thr,
                                "mass_trend_deviation_hz": float(suspects[i]["deviation_hz"]) if i in suspects
                                else math.nan}
            rows = np.flatnonzero(usable & ~np.isin(np.arange(len(ref)), list(flag_info)))
        stage["name"] = "refine (linear loss, unflagged points)"
        obj = _Objective(pool, params, fixed, f_ref, rows, prog)
        sol = least_squares(obj.residual, x, jac=obj.jacobian, bounds=(lo, hi), loss="linear", x_scale="jac",
                            max_nfev=max_nfev, xtol=1e-8, ftol=1e-10, gtol=1e-10)
        x, nfev = sol.x, nfev + obj.nfev
        msg = str(sol.message)
        J = obj.jacobian(x)
        f_fin = obj.run([x])[0]
        n_vectors = pool.n_vectors
    finally:
        if own_pool:
            pool.close()
    fitted = {p.path: min(max(p.from_x(float(xi)), p.lo), p.hi) for p, xi in zip(params, x, strict=True)}
    r_fin = f_fin["f1_hz"] - f_ref
    std, corr, warns = _covariance(J, r_fin[rows], params, x, fitted)
    for j, p in enumerate(params):  # no effect on f1: report the start value, not where FD noise pushed it
        if std[p.path].get("no_effect"):
            fitted[p.path] = min(max(p.from_x(float(x_start[j])), p.lo), p.hi)
    flagged_mask = np.isin(np.arange(len(ref)), list(flag_info))
    pts = ref.copy()
    pts["f1_model_hz"] = f_fin["f1_hz"]
    pts["residual_hz"] = r_fin
    pts["mode_label"] = f_fin["mode_label"]
    pts["failed"] = failed_mask | ~np.isfinite(r_fin)
    pts["flagged"] = flagged_mask
    pts["flag_reason"] = [flag_info.get(i, {}).get("reason", "") for i in range(len(ref))]
    pts["fitted_on"] = in_fit
    good = ~pts["failed"].to_numpy()
    unfl = good & ~flagged_mask
    metrics = {
        "fit_unflagged": _stats(r_fin[in_fit & unfl]), "fit_all": _stats(r_fin[in_fit & good]),
        "n_points": int(len(ref)), "n_fit_points": int(in_fit.sum()), "n_flagged": int(flagged_mask.sum()),
        "n_failed": int((~good).sum()),
        "per_mass": [{"tip_mass_kg": m, "fitted_on": m in fit_m,
                      **{f"unflagged_{k}": v for k, v in _stats(r_fin[(pts.tip_mass_kg == m).to_numpy() & unfl]).items()},
                      **{f"all_{k}": v for k, v in _stats(r_fin[(pts.tip_mass_kg == m).to_numpy() & good]).items()}}
                     for m in masses],
    }
    if hold_m:
        h = ~in_fit
        metrics["holdout_all"] = _stats(r_fin[h & good])
        known = np.zeros(len(ref), dtype=bool) if known_flags is None else np.asarray(known_flags, dtype=bool)
        metrics["holdout_unflagged"] = _stats(r_fin[h & unfl & ~known])
    flagged = [{"lift_stroke_m": float(ref.at[i, "lift_stroke_m"]), "jib_stroke_m": float(ref.at[i, "jib_stroke_m"]),
                "extension_m": float(ref.at[i, "extension_m"]), "tip_mass_kg": float(ref.at[i, "tip_mass_kg"]),
                "f1_ref_hz": float(f_ref[i]), "f1_model_hz": float(f_fin["f1_hz"][i]),
                "residual_hz": float(r_fin[i]), **{k: v for k, v in flag_info[i].items()}}
               for i in sorted(flag_info)]
    for i in np.flatnonzero(~failed_mask & ~np.isfinite(r_fin)):  # failed only at the fitted values
        failed.append({"lift_stroke_m": float(ref.at[i, "lift_stroke_m"]), "jib_stroke_m": float(ref.at[i, "jib_stroke_m"]),
                       "extension_m": float(ref.at[i, "extension_m"]), "tip_mass_kg": float(ref.at[i, "tip_mass_kg"]),
                       "f1_ref_hz": float(f_ref[i]), "error": "at the fitted values: " + str(f_fin["error"][i])})
    if failed:
        warns.append(f"{len(failed)} reference point(s) failed in the model and are excluded: " +
                     "; ".join(f"X {d['lift_stroke_m']:g} m, Y {d['jib_stroke_m']:g} m, m {d['tip_mass_kg']:g} kg"
                               for d in failed))
    return CalibrationResult(
        crane=variant.name, crane_path=str(crane_path(crane_ref)),
        reference=reference_label or (REFERENCE_NAME if reference is None and reference_path is None
                                      else str(reference_path or "<DataFrame>")), reference_crane=ref_key,
        parameters=list(params), fixed_overrides=fixed, fitted=fitted, std_error=std, correlation=corr,
        warnings=warns, points=pts, metrics=metrics, flagged=flagged, failed=failed,
        fit_masses_kg=fit_m, holdout_masses_kg=hold_m, nfev=nfev, n_vectors=n_vectors,
        time_s=time.perf_counter() - t0, loss=loss if robust else "linear", f_scale_hz=f_scale_hz,
        optimizer_message=msg)


def compare_trapped_chambers(crane: str, parameters: Sequence[str], choices: Sequence[str] = ("both", "piston", "rod"),
                             **kw: Any) -> tuple[CalibrationResult, list[dict], list[CalibrationResult]]:
    """Calibrate once per ``hydraulics.trapped_chambers`` option and pick the best.

    The options are ranked by the RMS [Hz] on the points that none of the calibrations flagged (a common
    set, so a variant cannot win by flagging more), then by the number flagged.

    Returns
    -------
    best : CalibrationResult
    table : list of dict
        Per option: RMS / max on its own unflagged points and on all points, on the common set, n flagged.
    results : list of CalibrationResult
    """
    from freqmap.variants import TRAPPED_CHOICES

    bad = [c for c in choices if c not in TRAPPED_CHOICES]
    if bad:
        raise ValidationError(f"calibrate: trapped-chamber option(s) {bad}; allowed: {list(TRAPPED_CHOICES)}")
    fixed = dict(kw.pop("fixed", None) or {})
    results = []
    for c in choices:
        results.append(calibrate(crane, parameters, fixed={**fixed, TRAPPED_PATH: c}, **kw))
    common = np.ones(len(results[0].points), dtype=bool)
    for r in results:
        common &= ~r.points["flagged"].to_numpy() & ~r.points["failed"].to_numpy() & r.points["fitted_on"].to_numpy()
    table = []
    for c, r in zip(choices, results, strict=True):
        table.append({"trapped_chambers": c, "common": _stats(r.points["residual_hz"].to_numpy()[common]),
                      "unflagged": r.metrics["fit_unflagged"], "all": r.metrics["fit_all"],
                      "n_flagged": r.metrics["n_flagged"], "fitted": dict(r.fitted), "time_s": r.time_s})
    order = sorted(range(len(results)), key=lambda i: (table[i]["common"]["rms_hz"], table[i]["n_flagged"]))
    for rank, i in enumerate(order):
        table[i]["rank"] = rank + 1
    return results[order[0]], table, results


def holdout_validation(crane: str, parameters: Sequence[str], holdout_masses_kg: Sequence[float],
                       **kw: Any) -> CalibrationResult:
    """Calibrate without the tip masses ``holdout_masses_kg`` [kg]; the result's metrics hold the held-out error.

    ``metrics['holdout_all']`` covers every held-out point, ``metrics['holdout_unflagged']`` those not in
    ``known_flags`` (pass the flags of a calibration on all masses; the held-out points are not checked here).
    """
    ref = kw.get("reference")
    if ref is None:
        variant = load_crane(crane)
        ref = load_reference(kw.get("reference_crane") or reference_name_for(variant), kw.get("reference_path"))
        kw["reference"] = ref
    masses = sorted(set(float(m) for m in ref["tip_mass_kg"]))
    hold = [float(m) for m in holdout_masses_kg]
    bad = [m for m in hold if m not in masses]
    if bad or not hold:
        raise ValidationError(f"calibrate: held-out mass(es) {hold} kg must be among the reference masses {masses} kg")
    fit = [m for m in masses if m not in hold]
    if not fit:
        raise ValidationError("calibrate: holding out every mass leaves nothing to fit")
    return calibrate(crane, parameters, fit_masses_kg=fit, **kw)


# ================================================================================================
# Output: calibrated variant file
# ================================================================================================
def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            return '"nan"' if math.isnan(v) else ('"inf"' if v > 0 else '"-inf"')
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, Mapping):
        return "{ " + ", ".join(f"{_key(k)} = {_toml_value(x)}" for k, x in v.items()) + " }"
    if isinstance(v, np.generic):
        return _toml_value(v.item())
    raise TypeError(f"cannot write {type(v).__name__} to TOML")  # pragma: no cover


def _key(k: str) -> str:
    return k if k.replace("_", "").replace("-", "").isalnum() else json.dumps(k)


def _emit_table(lines: list[str], name: str, table: Mapping[str, Any], inline_figures: bool) -> None:
    scalars = {k: v for k, v in table.items()
               if not isinstance(v, Mapping) or (inline_figures and "value" in v)}
    subs = {k: v for k, v in table.items() if k not in scalars}
    if name:
        lines.append("")
        lines.append(f"[{name}]")
    for k, v in scalars.items():
        lines.append(f"{_key(k)} = {_toml_value(v)}")
    for k, v in subs.items():
        _emit_table(lines, f"{name}.{_key(k)}" if name else _key(k), v, inline_figures)


def dump_variant(doc: Mapping[str, Any], header: str = "") -> str:
    """Serialise a variant document (as parsed by ``tomllib``) to TOML, figures as inline tables."""
    lines = [f"# {h}" if h else "#" for h in header.splitlines()] if header else []
    top = {k: v for k, v in doc.items() if not isinstance(v, Mapping)}
    for k, v in top.items():
        lines.append(f"{_key(k)} = {_toml_value(v)}")
    for k, v in doc.items():
        if isinstance(v, Mapping):
            _emit_table(lines, _key(k), v, inline_figures=(k != "calibration"))
    return "\n".join(lines) + "\n"


def _fmt_val(v: float, unit: str) -> str:
    return f"{v:.4g} {unit}".strip()


def calibrated_document(result: CalibrationResult, trapped_table: list[dict] | None = None,
                        holdout: CalibrationResult | None = None, name: str | None = None) -> dict:
    """The TOML document of the calibrated variant (source file + fitted figures + ``[calibration]``)."""
    import tomllib

    with open(result.crane_path, "rb") as fh:
        doc = tomllib.load(fh)
    doc.pop("calibration", None)
    date = result.date
    m = result.metrics
    base_name = reference_name_for(load_crane(result.crane_path))
    new_name = name or f"{base_name}-calibrated"
    doc["meta"]["name"] = new_name
    doc["meta"]["title"] = doc["meta"]["title"].removesuffix(" (calibrated)") + " (calibrated)"
    desc = (f"{doc['meta']['description']} Calibrated on {date} to {result.reference} ({result.reference_crane}, "
            f"{m['n_fit_points']} points): RMS {m['fit_unflagged']['rms_hz']:.4f} Hz, max "
            f"{m['fit_unflagged']['max_hz']:.4f} Hz on the {m['fit_unflagged']['n']} unflagged points.")
    doc["meta"]["description"] = desc
    tag = (f"calibrated to {result.reference} ({result.reference_crane}, {m['fit_unflagged']['n']} of "
           f"{m['n_points']} points, freqmap calibrate {date})")

    def entry(path: str) -> dict:
        d = doc
        for part in path.split("."):
            d = d[part]
        return d

    params_tbl = {}
    no_effect = []
    for p in result.parameters:
        e = entry(p.path)
        v = result.fitted[p.path]
        se = result.std_error[p.path]
        if se.get("no_effect"):
            no_effect.append(p.path)  # not determined by the data: the figure keeps its prior value and source
            continue
        old_src, old_note = e.get("source", ""), e.get("note", "")
        e["value"] = float(v)
        e["source"] = f"{tag}; std error {se['std_error']:.2g} {p.unit} ({100 * se['rel_std_error']:.1f} %)"
        e["note"] = (f"prior {_fmt_val(p.prior, p.unit)} ({old_src})" + (f". {old_note}" if old_note else ""))
        e.pop("printed", None)
        params_tbl[p.path] = {"prior": float(p.prior), "fitted": float(v), "unit": p.unit,
                              "lo": float(p.lo), "hi": float(p.hi), "log_scale": bool(p.log),
                              "std_error": float(se["std_error"]), "rel_std_error": float(se["rel_std_error"]),
                              "at_bound": bool(se["at_bound"]), "prior_source": old_src}
    for path, v in result.fixed_overrides.items():
        e = entry(path)
        old = e["value"]
        if v != old:
            e["note"] = f"prior {old!r} ({e.get('source', '')})"
        if path == TRAPPED_PATH and trapped_table:
            rows = "; ".join(f"{t['trapped_chambers']}: RMS {t['common']['rms_hz']:.3f} Hz" for t in
                             sorted(trapped_table, key=lambda t: t["rank"]))
            e["source"] = (f"{tag}: the options were each calibrated and compared on the points none flagged "
                           f"({rows}); '{v}' fits best")
        else:
            e["source"] = f"{tag} (set for this calibration)"
        e["value"] = v
    cal: dict[str, Any] = {
        "reference": result.reference, "reference_crane": result.reference_crane, "date": date,
        "method": (f"scipy.optimize.least_squares (trf, bounds = plausible ranges, log10 where a range spans a "
                   f"decade); robust {result.loss} loss (f_scale {result.f_scale_hz:g} Hz) then linear loss on the "
                   "unflagged points; glitches: mass trend (1/f1^2 linear in tip mass per pose) and robust-fit "
                   "residual outliers; standard errors and correlations from the Jacobian (linearised)"),
        "prior_variant": Path(result.crane_path).name,
        "fit_masses_kg": [float(x) for x in result.fit_masses_kg],
        "n_points": m["n_points"], "n_flagged": m["n_flagged"], "n_failed": m["n_failed"],
        "rms_hz": m["fit_unflagged"]["rms_hz"], "max_hz": m["fit_unflagged"]["max_hz"],
        "rms_all_hz": m["fit_all"]["rms_hz"], "max_all_hz": m["fit_all"]["max_hz"],
        "warnings": list(result.warnings),
        "no_effect": no_effect,
        "correlation_paths": [p.path for p in result.parameters],
        "correlation": [[round(float(c), 4) for c in row] for row in result.correlation],
        "flagged": [{k: (round(v, 5) if isinstance(v, float) else v) for k, v in f.items()} for f in result.flagged],
        "failed": [{k: (round(v, 5) if isinstance(v, float) else v) for k, v in f.items()} for f in result.failed],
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
    doc["calibration"] = cal
    return doc


def write_calibrated_variant(result: CalibrationResult, path: str | Path, trapped_table: list[dict] | None = None,
                             holdout: CalibrationResult | None = None) -> Path:
    """Write the calibrated variant TOML to ``path`` (validated by loading it back).

    Returns
    -------
    Path
    """
    from freqmap.variants import parse_crane

    path = Path(path)
    name = path.stem
    doc = calibrated_document(result, trapped_table, holdout, name=name)
    header = (f"{doc['meta']['title']}: generated by `freqmap calibrate` on {result.date} from "
              f"{Path(result.crane_path).name}.\nThe fitted figures say 'calibrated to ...' in their source and keep "
              "the prior in their note; [calibration] at the end\nholds the reference, fit figures, standard errors, "
              "correlations and the flagged reference points.")
    text = dump_variant(doc, header)
    import tomllib

    parse_crane(tomllib.loads(text), origin=str(path))  # fail before writing anything invalid
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".toml.tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)
    return path


# ================================================================================================
# Check of a (calibrated) variant against the reference
# ================================================================================================
def check_against_reference(crane: str | CraneVariant, reference=None, reference_path: str | Path | None = None,
                            workers: int = 1) -> dict:
    """Evaluate ``crane`` at its reference points once; RMS / max [Hz] on all points and without the flagged ones.

    The flagged points are those listed in the variant's ``[calibration].flagged`` (matched by X, Y, s_E, m).

    Returns
    -------
    dict
        ``{"all": stats, "unflagged": stats, "n_flagged", "n_failed", "points": DataFrame}``.
    """
    variant = crane if isinstance(crane, CraneVariant) else load_crane(crane)
    ref = reference if reference is not None else load_reference(reference_name_for(variant), reference_path)
    ref = ref.reset_index(drop=True)
    with PointPool(variant.path, ref, workers=workers) as pool:
        f = pool.evaluate([{}])[0]["f1_hz"]
    r = f - ref["f1_hz"].to_numpy()
    keys = {(round(d["lift_stroke_m"], 6), round(d["jib_stroke_m"], 6), round(d.get("extension_m", 0.0), 6),
             round(d["tip_mass_kg"], 6)) for d in variant.calibration.get("flagged", [])}
    flagged = np.array([(round(a, 6), round(b, 6), round(c, 6), round(d, 6)) in keys for a, b, c, d in
                        ref[["lift_stroke_m", "jib_stroke_m", "extension_m", "tip_mass_kg"]].to_numpy()])
    ok = np.isfinite(r)
    pts = ref.copy()
    pts["f1_model_hz"], pts["residual_hz"], pts["flagged"] = f, r, flagged
    return {"all": _stats(r[ok]), "unflagged": _stats(r[ok & ~flagged]), "n_flagged": int(flagged.sum()),
            "n_failed": int((~ok).sum()), "points": pts}


# ================================================================================================
# Report
# ================================================================================================
def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_scatter(result: CalibrationResult, path: str | Path, prior=None) -> Path:
    """Predicted vs reference f1 [Hz]: unflagged, flagged, failed (and the prior model if given)."""
    plt = _plt()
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
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)


def plot_residual_maps(result: CalibrationResult, path: str | Path) -> Path:
    """Residual model - reference [Hz] over (lift stroke X, jib stroke Y), one panel per tip mass."""
    plt = _plt()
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
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return Path(path)


def _md_table(header: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    def f(v: Any) -> str:
        if isinstance(v, float):
            return "n/a" if not math.isfinite(v) else f"{v:.4g}"
        return str(v)

    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(f(v) for v in row) + " |" for row in rows]
    return "\n".join(out)


def report_markdown(result: CalibrationResult, trapped_table: list[dict] | None = None,
                    holdout: CalibrationResult | None = None, prior_metrics: dict | None = None,
                    variant_path: str | None = None, images: Sequence[str] = ()) -> str:
    """Markdown calibration report (parameters, errors, identifiability, glitches, trapped chambers, held-out)."""
    m = result.metrics
    lines = [f"# Calibration of {result.crane} to {result.reference}", "",
             f"Date {result.date}; reference crane `{result.reference_crane}`; {m['n_points']} points, "
             f"{m['n_flagged']} flagged, {m['n_failed']} failed in the model; {result.nfev} residual evaluations "
             f"({result.n_vectors} parameter vectors), {result.time_s:.1f} s.", ""]
    if variant_path:
        lines += [f"Calibrated variant: `{variant_path}`", ""]
    if result.fixed_overrides:
        lines += ["Fixed for this calibration: " + ", ".join(f"`{k}` = {v!r}" for k, v in result.fixed_overrides.items()), ""]
    lines += ["## Fitted parameters", "",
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
    lines += ["## Error (model - reference f1)", ""]
    rows = []
    if prior_metrics:
        rows.append(("prior variant, all points", prior_metrics["n"], prior_metrics["rms_hz"], prior_metrics["max_hz"]))
    rows += [("calibrated, unflagged fitted points (headline)", m["fit_unflagged"]["n"], m["fit_unflagged"]["rms_hz"],
              m["fit_unflagged"]["max_hz"]),
             ("calibrated, all fitted points", m["fit_all"]["n"], m["fit_all"]["rms_hz"], m["fit_all"]["max_hz"])]
    lines += [_md_table(["set", "n", "RMS [Hz]", "max [Hz]"], rows), ""]
    lines += [_md_table(["tip mass [kg]", "fitted on", "n unflagged", "RMS unflagged [Hz]", "max unflagged [Hz]",
                         "RMS all [Hz]", "max all [Hz]"],
                        [(d["tip_mass_kg"], "yes" if d["fitted_on"] else "held out", d["unflagged_n"],
                          d["unflagged_rms_hz"], d["unflagged_max_hz"], d["all_rms_hz"], d["all_max_hz"])
                         for d in m["per_mass"]]), ""]
    if holdout is not None:
        hm = holdout.metrics
        lines += ["## Held-out masses (validation)", "",
                  f"Calibrated again on tip masses {holdout.fit_masses_kg} kg only; error on the held-out masses "
                  f"{holdout.holdout_masses_kg} kg: RMS {hm['holdout_all']['rms_hz']:.4f} Hz, max "
                  f"{hm['holdout_all']['max_hz']:.4f} Hz on all {hm['holdout_all']['n']} held-out points; RMS "
                  f"{hm['holdout_unflagged']['rms_hz']:.4f} Hz, max {hm['holdout_unflagged']['max_hz']:.4f} Hz on the "
                  f"{hm['holdout_unflagged']['n']} not flagged in the calibration on all masses. Fitted values there: " +
                  ", ".join(f"`{p}` = {v:.4g}" for p, v in holdout.fitted.items()) + ".", ""]
    if trapped_table:
        lines += ["## Hydraulic representation at the linearisation point (`hydraulics.trapped_chambers`)", "",
                  "Each option calibrated with the same parameters; ranked by RMS on the points no option flagged.", "",
                  _md_table(["option", "rank", "RMS common [Hz]", "n common", "RMS unflagged [Hz]", "max unflagged [Hz]",
                             "RMS all [Hz]", "max all [Hz]", "flagged", "fitted values"],
                            [(t["trapped_chambers"], t["rank"], t["common"]["rms_hz"], t["common"]["n"],
                              t["unflagged"]["rms_hz"], t["unflagged"]["max_hz"], t["all"]["rms_hz"], t["all"]["max_hz"],
                              t["n_flagged"], ", ".join(f"{v:.3g}" for v in t["fitted"].values()))
                             for t in sorted(trapped_table, key=lambda t: t["rank"])]), ""]
    lines += ["## Flagged reference points (excluded from the headline)", ""]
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
    for img in images:
        lines += [f"![{Path(img).stem}]({Path(img).name})", ""]
    return "\n".join(lines)


def write_report(out_dir: str | Path, result: CalibrationResult, trapped_table: list[dict] | None = None,
                 holdout: CalibrationResult | None = None, prior=None, prior_metrics: dict | None = None,
                 variant_path: str | None = None) -> dict:
    """Write ``report.md``, ``scatter.png``, ``residual_maps.png`` and ``calibration.json`` to ``out_dir``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    imgs = [str(plot_scatter(result, out / "scatter.png", prior)), str(plot_residual_maps(result, out / "residual_maps.png"))]
    if holdout is not None:
        imgs.append(str(plot_residual_maps(holdout, out / "holdout_residual_maps.png")))
    md = report_markdown(result, trapped_table, holdout, prior_metrics, variant_path, imgs)
    (out / "report.md").write_text(md, encoding="utf-8")
    from freqmap.jsonable import to_jsonable

    doc = {"calibration": result.to_dict(), "trapped_chambers": trapped_table,
           "holdout": None if holdout is None else {k: v for k, v in holdout.to_dict().items() if k != "points"}}
    (out / "calibration.json").write_text(json.dumps(to_jsonable(doc), indent=2), encoding="utf-8")
    return {"report": str(out / "report.md"), "images": imgs, "json": str(out / "calibration.json")}
