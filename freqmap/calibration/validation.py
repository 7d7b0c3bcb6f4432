"""Checks around a calibration: the trapped-chamber options compared, held-out masses, a variant vs. reference.

:func:`compare_trapped_chambers` repeats the calibration for each ``hydraulics.trapped_chambers`` option;
:func:`holdout_validation` calibrates on a subset of the tip masses and reports the error on the held-out ones;
:func:`check_against_reference` evaluates a (calibrated) variant once at its reference points.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from freqmap.calibration.evaluate import PointPool
from freqmap.calibration.least_squares import CalibrationResult, calibrate, residual_stats
from freqmap.calibration.parameters import TRAPPED_PATH
from freqmap.calibration.reference import load_reference, reference_name_for
from freqmap.errors import ValidationError
from freqmap.variants import TRAPPED_CHOICES, CraneVariant, load_crane

__all__ = ["check_against_reference", "compare_trapped_chambers", "holdout_validation"]

#: Digits to which flagged points of a variant file are matched to reference rows [m, m, m, kg].
_MATCH_DIGITS = 6


def compare_trapped_chambers(crane: str, parameters: Sequence[str], choices: Sequence[str] = TRAPPED_CHOICES,
                             **kw: Any) -> tuple[CalibrationResult, list[dict], list[CalibrationResult]]:
    """Calibrate once per ``hydraulics.trapped_chambers`` option and pick the best.

    The options are ranked by the RMS [Hz] on the points that none of the calibrations flagged (a common
    set, so a variant cannot win by flagging more), then by the number flagged.

    Parameters
    ----------
    crane, parameters
        As for :func:`freqmap.calibration.calibrate`.
    choices : sequence of str
        Options to compare (of :data:`freqmap.variants.TRAPPED_CHOICES`).
    **kw
        Passed on to :func:`freqmap.calibration.calibrate` (``fixed`` gets the option added).

    Returns
    -------
    best : CalibrationResult
    table : list of dict
        Per option: RMS / max [Hz] on its own unflagged points and on all points, on the common set, n flagged,
        fitted values, time [s] and rank.
    results : list of CalibrationResult
        In the order of ``choices``.
    """
    bad = [c for c in choices if c not in TRAPPED_CHOICES]
    if bad:
        raise ValidationError(f"calibrate: trapped-chamber option(s) {bad}; allowed: {list(TRAPPED_CHOICES)}")
    fixed = dict(kw.pop("fixed", None) or {})
    progress = kw.pop("progress", None)

    def tagged(c: str):  # progress lines say which option is being fitted
        return None if progress is None else (lambda d: progress({**d, "stage": f"{c}: {d.get('stage', '')}"}))

    results = [calibrate(crane, parameters, fixed={**fixed, TRAPPED_PATH: c}, progress=tagged(c), **kw)
               for c in choices]
    common = np.ones(len(results[0].points), dtype=bool)
    for r in results:
        common &= ~r.points["flagged"].to_numpy() & ~r.points["failed"].to_numpy() & r.points["fitted_on"].to_numpy()
    table = []
    for c, r in zip(choices, results, strict=True):
        table.append({"trapped_chambers": c, "common": residual_stats(r.points["residual_hz"].to_numpy()[common]),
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

    Raises
    ------
    ValidationError
        A held-out mass not in the reference, or nothing left to fit.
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


def _point_key(x: float, y: float, s: float, m: float) -> tuple[float, float, float, float]:
    return tuple(round(v, _MATCH_DIGITS) for v in (x, y, s, m))


def check_against_reference(crane: str | CraneVariant, reference: pd.DataFrame | None = None,
                            reference_path: str | Path | None = None, workers: int = 1) -> dict:
    """Evaluate ``crane`` at its reference points once; RMS / max [Hz] on all points and without the flagged ones.

    The flagged points are those listed in the variant's ``[calibration].flagged`` (matched by X, Y, s_E, m).

    Returns
    -------
    dict
        ``{"all": stats, "unflagged": stats, "n_flagged", "n_failed", "points": DataFrame}`` (stats as
        :func:`freqmap.calibration.residual_stats`).
    """
    variant = crane if isinstance(crane, CraneVariant) else load_crane(crane)
    ref = reference if reference is not None else load_reference(reference_name_for(variant), reference_path)
    ref = ref.reset_index(drop=True)
    with PointPool(variant.path, ref, workers=workers) as pool:
        f = pool.evaluate([{}])[0]["f1_hz"]
    r = f - ref["f1_hz"].to_numpy()
    keys = {_point_key(d["lift_stroke_m"], d["jib_stroke_m"], d.get("extension_m", 0.0), d["tip_mass_kg"])
            for d in variant.calibration.get("flagged", [])}
    flagged = np.array([_point_key(a, b, c, d) in keys for a, b, c, d in
                        ref[["lift_stroke_m", "jib_stroke_m", "extension_m", "tip_mass_kg"]].to_numpy()])
    ok = np.isfinite(r)
    pts = ref.copy()
    pts["f1_model_hz"], pts["residual_hz"], pts["flagged"] = f, r, flagged
    return {"all": residual_stats(r[ok]), "unflagged": residual_stats(r[ok & ~flagged]),
            "n_flagged": int(flagged.sum()), "n_failed": int((~ok).sum()), "points": pts}
