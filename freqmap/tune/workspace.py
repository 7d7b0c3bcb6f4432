"""Every candidate over every operating point and map error: residual %, delay, smoothing, recommendation.

The map error at an operating point i (X, Y, s_E, m) of the eigendata, where the model's f1 is ``f_i`` and
the mode's damping ratio ``zeta_i``, is the difference between the f1 the filter is scheduled on and the
f1 that rings. Two sources:

``model`` (default)
    ``f_design = F_i + z sigma_i``: ``F_i`` the map at the point (its fit residual ``F_i - f_i`` is the
    bias), ``sigma_i^2 = sigma_cal^2 + (dF/dm sigma_m)^2`` with ``sigma_cal`` the calibration RMS of the
    variant against its reference [Hz] (how far the model itself may be from the crane) and ``sigma_m``
    the payload-estimate error [kg] carried through the map's slope dF/dm at the point (default 70 kg:
    the static load error the thesis reports before its correction, section 4.3, Figure 4.14). ``z`` runs
    over ``n`` equal-probability standard-normal quantiles ``Phi^-1((j + 1/2) / n)`` (41: |z| <= 2.25).
    With the map at hand the payload error goes through the map itself at ``clip(m + z_m sigma_m)``
    (the controller clamps the estimate to the map's mass range), on a grid of z_m x z_cal quantiles.
``log``
    ``f_design = f_i (1 + e_k)`` for the relative errors ``e_k = (F - f_measured) / f_measured`` that
    :mod:`freqmap.tune.identify` measured at each stop of a controller log: the map is as wrong everywhere
    as it was in the log.

Each (point, error) case is scored by :func:`freqmap.tune.residual`; the table is over all cases, each
point weighted equally. A candidate *fails* at a point when the 95th percentile of its residual over that
point's error distribution exceeds the limit (default 5 %, the tolerance the EI shapers are designed for).

Recommendation rule: among the candidates whose 95th-percentile residual over the workspace is within the
limit, the one with the shortest delay at the lowest f1 (the slowest pose, where delay hurts most); ties
by smoothing. If none is within the limit, the one with the lowest 95th-percentile residual.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from statistics import NormalDist

import numpy as np
import pandas as pd

from freqmap.errors import ValidationError
from freqmap.runtime import FrequencyMap
from freqmap.runtime.shapers import DEFAULT_SHAPER_ZETA, EI_VIBRATION_TOLERANCE, SHAPERS
from freqmap.tune.candidates import Candidate, candidate, delay_s, residual, transition_time_s

__all__ = ["DEFAULT_LIMIT_PCT", "DEFAULT_PAYLOAD_SIGMA_KG", "SHIPPED_DEFAULTS", "ErrorModel", "TuneResult",
           "defaults_check", "design_frequencies", "prepare_points", "recommend", "score_workspace"]

#: Residual-vibration limit [%]: the EI designs' tolerance (Singhose et al.).
DEFAULT_LIMIT_PCT = 5.0
#: Payload-estimate error (1 sigma) [kg]: the +70 kg static load error of section 4.3 (Figure 4.14).
DEFAULT_PAYLOAD_SIGMA_KG = 70.0
#: Step of the central difference dF/dm [kg].
_DM_KG = 25.0


@dataclass(frozen=True)
class ErrorModel:
    """Map-error distribution (module docstring)."""

    calibration_rms_hz: float = 0.0
    payload_sigma_kg: float = DEFAULT_PAYLOAD_SIGMA_KG
    n_quantiles: int = 41
    log_relative_errors: tuple[float, ...] = ()
    source: str = "model"

    def describe(self) -> str:
        """One line for the report."""
        if self.log_relative_errors:
            e = np.asarray(self.log_relative_errors)
            what = f"measured in a log ({e.size} stops)" if self.source == "log" else (
                f"held-out map error ({e.size} model points off the grid, map - model)")
            return (f"{what}: relative map error mean {100 * e.mean():+.2f} %, "
                    f"RMS {100 * math.sqrt(np.mean(e * e)):.2f} %, applied at every point")
        return (f"model-based: fit residual at each point + normal error of sigma^2 = calibration RMS "
                f"{self.calibration_rms_hz:.4g} Hz^2 + (dF/dm x {self.payload_sigma_kg:g} kg)^2, "
                f"{self.n_quantiles} quantiles")


@dataclass
class TuneResult:
    """Scores of every candidate (arrays indexed [candidate, point, error sample])."""

    points: pd.DataFrame
    candidates: list[Candidate]
    residual: np.ndarray
    nominal: np.ndarray
    table: pd.DataFrame
    limit_pct: float
    error_model: ErrorModel
    design_zeta: float
    recommendation: dict = field(default_factory=dict)


def prepare_points(table: pd.DataFrame, fmap: FrequencyMap, mode_zeta: float | None = None) -> pd.DataFrame:
    """The ok rows of an eigendata table with the map's F, its fit residual and slope dF/dm.

    ``mode_zeta`` replaces the table's ``damping_ratio_1`` (needed when the table has none, e.g. the
    thesis's Appendix A: then 0, the undamped case, unless given).
    """
    need = ["lift_stroke_m", "jib_stroke_m", "tip_mass_kg", "f1_hz"]
    miss = [c for c in need if c not in table.columns]
    if miss:
        raise ValidationError(f"eigendata: missing column(s) {miss}")
    t = table
    if "status" in t.columns:
        t = t[t["status"].astype(str) == "ok"]
    t = t[np.isfinite(t["f1_hz"].to_numpy(float)) & (t["f1_hz"].to_numpy(float) > 0)]
    if t.empty:
        raise ValidationError("eigendata: no row with status ok and a positive f1_hz")
    p = pd.DataFrame({c: t[c].to_numpy(float) for c in need})
    p["extension_m"] = t["extension_m"].to_numpy(float) if "extension_m" in t.columns else 0.0
    if mode_zeta is not None:
        p["zeta"] = float(mode_zeta)
    elif "damping_ratio_1" in t.columns and np.all(np.isfinite(t["damping_ratio_1"].to_numpy(float))):
        p["zeta"] = t["damping_ratio_1"].to_numpy(float)
    else:
        p["zeta"] = 0.0
    if not np.all((p["zeta"] >= 0) & (p["zeta"] < 0.5)):
        raise ValidationError(f"mode damping ratios outside [0, 0.5): {p['zeta'].min():.3g} .. {p['zeta'].max():.3g}")
    x, y, m, s = (p[c].to_numpy() for c in ("lift_stroke_m", "jib_stroke_m", "tip_mass_kg", "extension_m"))
    p["f_map_hz"] = fmap.lowest_frequency_hz(x, y, m, s)
    p["fit_residual_hz"] = p["f_map_hz"] - p["f1_hz"]
    m_lo, m_hi = fmap.box["tip_mass_kg"]
    mp, mm = np.minimum(m + _DM_KG, m_hi), np.maximum(m - _DM_KG, m_lo)
    p["df1_dm_hz_per_kg"] = (fmap.lowest_frequency_hz(x, y, mp, s) - fmap.lowest_frequency_hz(x, y, mm, s)) / (mp - mm)
    return p


def design_frequencies(points: pd.DataFrame, em: ErrorModel, fmap: FrequencyMap | None = None) -> np.ndarray:
    """f1 the filter is scheduled on [Hz], shape (points, error samples) (module docstring).

    With ``fmap`` the payload error is carried through the map itself, ``F(X, Y, clip(m + z_m sigma_m))``
    (the controller clamps the estimate to the map's mass range, so at an empty gripper the error is
    one-sided), on a grid of ``n`` quantiles of z_m times ``n // 4 + 1`` of the calibration error; without,
    through the slope, ``F + z sigma_i``.
    """
    if em.log_relative_errors:
        e = np.asarray(em.log_relative_errors, dtype=float)
        return points["f1_hz"].to_numpy()[:, None] * (1.0 + e[None, :])
    f_floor = 0.05 * points["f1_hz"].to_numpy()[:, None]  # a map error cannot make f1 vanish
    if fmap is None:
        z = _quantiles(em.n_quantiles)
        sigma = np.hypot(em.calibration_rms_hz, points["df1_dm_hz_per_kg"].to_numpy() * em.payload_sigma_kg)
        return np.maximum(points["f_map_hz"].to_numpy()[:, None] + sigma[:, None] * z[None, :], f_floor)
    zm, zc = _quantiles(em.n_quantiles), _quantiles(em.n_quantiles // 4 + 1)
    x, y, m, s = (points[c].to_numpy()[:, None] for c in ("lift_stroke_m", "jib_stroke_m", "tip_mass_kg", "extension_m"))
    lo, hi = fmap.box["tip_mass_kg"]
    fm = fmap.lowest_frequency_hz(x, y, np.clip(m + em.payload_sigma_kg * zm[None, :], lo, hi), s)
    f = fm[:, :, None] + em.calibration_rms_hz * zc[None, None, :]
    return np.maximum(f.reshape(len(points), -1), f_floor)


def _quantiles(n: int) -> np.ndarray:
    nd = NormalDist()
    return np.array([nd.inv_cdf((j + 0.5) / n) for j in range(n)]) if n > 1 else np.zeros(1)


def score_workspace(points: pd.DataFrame, candidates: list[Candidate], em: ErrorModel, design_zeta: float,
                    limit_pct: float = DEFAULT_LIMIT_PCT, sample_time_s: float = 1e-3,
                    fmap: FrequencyMap | None = None) -> TuneResult:
    """Residual of every candidate at every (point, map error), the summary table and the recommendation.

    ``fmap`` carries the payload error through the map (see :func:`design_frequencies`).
    """
    fd = design_frequencies(points, em, fmap)
    ft = points["f1_hz"].to_numpy()[:, None]
    zt = points["zeta"].to_numpy()[:, None]
    res = np.stack([residual(c, fd, ft, zt, design_zeta) for c in candidates])
    nom_fd = (points["f1_hz"] if em.log_relative_errors else points["f_map_hz"]).to_numpy()
    nominal = np.stack([residual(c, nom_fd, ft[:, 0], zt[:, 0], design_zeta) for c in candidates])
    f_lo, f_hi = float(points["f_map_hz"].min()), float(points["f_map_hz"].max())
    rows = []
    for c, r, nom in zip(candidates, res, nominal, strict=True):
        per_point_p95 = np.percentile(r, 95, axis=1)
        fails = per_point_p95 > limit_pct / 100.0
        rows.append({"candidate": c.name, "label": c.label, "worst_pct": 100 * float(r.max()),
                     "p95_pct": 100 * float(np.percentile(r, 95)), "nominal_worst_pct": 100 * float(nom.max()),
                     "failing_points": int(fails.sum()), "points": int(len(points)),
                     "delay_at_f1_min_s": delay_s(c, f_lo, design_zeta), "delay_at_f1_max_s": delay_s(c, f_hi, design_zeta),
                     "smoothing_at_f1_min_s": transition_time_s(c, f_lo, sample_time_s, design_zeta),
                     "smoothing_at_f1_max_s": transition_time_s(c, f_hi, sample_time_s, design_zeta)})
    table = pd.DataFrame(rows)
    out = TuneResult(points, list(candidates), res, nominal, table, limit_pct, em, design_zeta)
    out.recommendation = recommend(table, limit_pct, f_lo)
    return out


def recommend(table: pd.DataFrame, limit_pct: float, f1_min_hz: float) -> dict:
    """Apply the recommendation rule (module docstring); returns name, label, rule and reason."""
    rule = (f"among the candidates whose 95th-percentile residual over the workspace and its map-error "
            f"distribution is <= {limit_pct:g} %, the one with the shortest delay at the lowest f1 "
            f"({f1_min_hz:.3g} Hz); if none is, the lowest 95th-percentile residual")
    ok = table[table["p95_pct"] <= limit_pct]
    if len(ok):
        best = ok.sort_values(["delay_at_f1_min_s", "smoothing_at_f1_min_s"]).iloc[0]
        others = table[(table["p95_pct"] > limit_pct) & (table["delay_at_f1_min_s"] < best["delay_at_f1_min_s"])]
        faster = ", ".join(f"{r.label} ({r.p95_pct:.1f} %)" for r in others.itertuples())
        reason = (f"{best['label']}: 95 % of the (operating point, map error) cases stay at or below "
                  f"{best['p95_pct']:.2f} % residual vibration (limit {limit_pct:g} %; worst {best['worst_pct']:.1f} %, "
                  f"failing at {best['failing_points']} of {best['points']} points) with a mean delay of "
                  f"{best['delay_at_f1_min_s']:.3f} s at the lowest f1, the shortest of the candidates within the limit"
                  + (f"; the faster {faster} exceed it" if faster else ""))
    else:
        best = table.sort_values("p95_pct").iloc[0]
        reason = (f"no candidate keeps 95 % of the cases within {limit_pct:g} %; {best['label']} has the lowest "
                  f"95th-percentile residual, {best['p95_pct']:.2f} % (worst {best['worst_pct']:.1f} %)")
    return {"candidate": str(best["candidate"]), "label": str(best["label"]), "rule": rule, "reason": reason,
            "within_limit": bool(len(ok))}


#: The command filters freqmap ships as defaults: the runtime Controller's low-pass (25 % of f1, section 4.5.1)
#: and its input shapers as the runtime designs them (DEFAULT_SHAPER_ZETA, EI at EI_VIBRATION_TOLERANCE).
SHIPPED_DEFAULTS = ("lp25", *SHAPERS)


def defaults_check(points: pd.DataFrame, em: ErrorModel, limit_pct: float, sample_time_s: float = 1e-3,
                   fmap: FrequencyMap | None = None) -> list[dict]:
    """Each shipped default (:data:`SHIPPED_DEFAULTS`, as the runtime runs it) against tune's limit: whether its
    95th-percentile residual over the workspace and map error is within ``limit_pct`` [%], and if not by how
    many points it misses, with the per-point failures and the worst case."""
    cands = [candidate(n) for n in SHIPPED_DEFAULTS]
    r = score_workspace(points, cands, em, DEFAULT_SHAPER_ZETA, limit_pct, sample_time_s, fmap)
    out = []
    for i, row in enumerate(r.table.to_dict(orient="records")):
        ok = row["p95_pct"] <= limit_pct
        nominal_best = 100.0 * float(np.min(r.nominal[i]))
        what = ("runtime default low-pass (Controller tuning 0.25)" if row["candidate"] == "lp25" else
                f"runtime shaper (design zeta {DEFAULT_SHAPER_ZETA:g}"
                + (f", V {100 * EI_VIBRATION_TOLERANCE:g} %)" if row["candidate"] in ("ei", "2hump_ei") else ")"))
        verdict = (f"passes: p95 {row['p95_pct']:.2f} % <= limit {limit_pct:g} %" if ok else
                   f"fails the residual limit: p95 {row['p95_pct']:.2f} % > {limit_pct:g} % by "
                   f"{row['p95_pct'] - limit_pct:.2f} points")
        verdict += (f"; per-point p95 above the limit at {row['failing_points']} of {row['points']} points; "
                    f"worst {row['worst_pct']:.1f} %")
        if not ok and nominal_best > limit_pct:
            verdict += (f"; above the limit even with the map's own f1 at every point (no random map error): "
                        f"{nominal_best:.2f} % at best, by design")
        out.append({"candidate": row["candidate"], "label": row["label"], "what": what, "passes": bool(ok),
                    "p95_pct": row["p95_pct"], "limit_pct": limit_pct, "miss_points": max(0.0, row["p95_pct"] - limit_pct),
                    "failing_points": row["failing_points"], "points": row["points"], "worst_pct": row["worst_pct"],
                    "verdict": verdict})
    return out
