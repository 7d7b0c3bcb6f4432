"""`freqmap tune` and `freqmap identify` as functions: resolve the inputs, score, write the report."""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import pandas as pd

from freqmap._checks import check_crane_name
from freqmap.errors import ValidationError
from freqmap.fit import heldout_distribution, load_coeffs, read_eigendata
from freqmap.provenance import record as provenance_record
from freqmap.runtime import FrequencyMap, same_crane
from freqmap.runtime.shapers import DEFAULT_SHAPER_ZETA
from freqmap.sweep import load_spec
from freqmap.tune.candidates import DEFAULT_CANDIDATES, EI_SHAPERS, candidate
from freqmap.tune.identify import IdentifyOptions, identify_log, write_identify_report
from freqmap.tune.report import write_simulated_report, write_tune_report
from freqmap.tune.scored import SimulateScoring, recommend_simulated, score_simulated
from freqmap.tune.workspace import (
    DEFAULT_LIMIT_PCT,
    DEFAULT_PAYLOAD_SIGMA_KG,
    ErrorModel,
    defaults_check,
    prepare_points,
    score_workspace,
)
from freqmap.variants import load_crane

__all__ = ["EI_DESIGN_FRACTION", "SCORES", "TuneInputs", "resolve_inputs", "run_identify", "run_tune"]

#: The EI shapers are designed for a vibration tolerance of this fraction of the residual limit (at the
#: limit itself an EI sits on it at its design frequency and fails any map error: rejected by construction).
EI_DESIGN_FRACTION = 0.5
#: How candidates are scored: ``analytic`` (|G(p)| over the workspace) or ``simulate`` (also in time).
SCORES = ("analytic", "simulate")


@dataclass
class TuneInputs:
    """What `freqmap tune` works on."""

    coeffs_path: Path
    fmap: FrequencyMap
    crane: object
    eigendata_path: Path | None
    out_dir: Path


def resolve_inputs(target: Path, eigendata: Path | None = None, out: Path | None = None,
                   crane: str | None = None) -> TuneInputs:
    """A pipeline spec (its out_dir's coeffs.json and eigendata.parquet) or a coefficient file (+ --eigendata)."""
    target = Path(target)
    if not target.is_file():
        raise ValidationError(f"{target}: no such file (a pipeline spec .toml or a coefficient file .json)")
    if target.suffix.lower() == ".toml":
        spec = load_spec(target)
        base = Path(spec.out_dir)
        coeffs = base / "coeffs.json"
        if not coeffs.is_file():
            raise ValidationError(f"{coeffs}: not there; run `freqmap run {target}` first (or give a coefficient file)")
        eig = eigendata or base / "eigendata.parquet"
        crane_ref = crane or spec.crane_ref
        out_dir = out or base / "tune"
    else:
        coeffs = target
        d = load_coeffs(coeffs)
        crane_ref = crane or d["crane"]
        eig = eigendata
        out_dir = out or Path("out") / check_crane_name(d["crane"]) / "tune"
    fmap = FrequencyMap.load(coeffs)
    return TuneInputs(coeffs, fmap, load_crane(crane_ref), None if eig is None else Path(eig), Path(out_dir))


def _crane_rows(table: pd.DataFrame, crane) -> pd.DataFrame:
    """Rows of the crane: its own name, else the reference crane it was calibrated to (thesis Appendix A)."""
    if "crane" not in table.columns:
        return table
    names = set(table["crane"].astype(str))
    for n in (crane.name, crane.calibration.get("reference_crane"), crane.name.removesuffix("-calibrated")):
        if n in names:
            return table[table["crane"].astype(str) == n]
    if len(names) == 1:
        return table
    raise ValidationError(f"eigendata holds cranes {sorted(names)}, none of them {crane.name!r}")


def _heldout(coeffs_path):
    """The held-out error distribution of the coefficient file's vertical map, None without one."""
    return None if coeffs_path is None else heldout_distribution(coeffs_path)


def run_tune(inputs: TuneInputs, candidates: list[str] | None = None, limit_pct: float = DEFAULT_LIMIT_PCT,
             payload_sigma_kg: float = DEFAULT_PAYLOAD_SIGMA_KG, calibration_rms_hz: float | None = None,
             design_zeta: float | None = None, mode_zeta: float | None = None, log: Path | None = None,
             sample_time_s: float = 1e-3, score: str = "analytic", scoring: SimulateScoring | None = None,
             progress=None) -> dict:
    """Score every candidate over the eigendata's workspace and write ``inputs.out_dir``; returns tune.json.

    ``score = "simulate"`` also runs every candidate in time (:mod:`freqmap.tune.scored`, ``scoring``) and
    recommends by the simulated scores; the analytic recommendation is kept beside it."""
    if score not in SCORES:
        raise ValidationError(f"--score = {score!r}: expected one of {list(SCORES)}")
    if inputs.eigendata_path is None:
        raise ValidationError("a coefficient file needs --eigendata (the operating points and their true f1)")
    if not 0.0 < limit_pct <= 100.0:
        raise ValidationError(f"--limit = {limit_pct!r} %: expected 0 < limit <= 100")
    if not 0.0 <= payload_sigma_kg <= 2000.0:
        raise ValidationError(f"--payload-error = {payload_sigma_kg!r} kg: expected 0 .. 2000 kg")
    cands = [candidate(n) for n in (candidates or DEFAULT_CANDIDATES)]
    ei_v = EI_DESIGN_FRACTION * limit_pct / 100.0
    cands = [replace(c, vibration_tolerance=ei_v) if c.name in EI_SHAPERS else c for c in cands]
    table = _crane_rows(read_eigendata(inputs.eigendata_path), inputs.crane)
    pts = prepare_points(table, inputs.fmap, mode_zeta)
    cal = inputs.crane.calibration.get("rms_hz", 0.0) if calibration_rms_hz is None else calibration_rms_hz
    if not 0.0 <= cal <= 2.0:
        raise ValidationError(f"--calibration-rms = {cal!r} Hz: expected 0 .. 2 Hz")
    ident = None
    if log is not None:
        ident = identify_log(inputs.fmap, inputs.crane, log, IdentifyOptions())
        errs = tuple(s["relative_error"] for s in ident["stops"] if s["ok"])
        if not errs:
            raise ValidationError(f"{log}: no stop gave a usable ringing estimate; cannot use it as the map error")
        em = ErrorModel(log_relative_errors=errs, source="log")
    elif (held := _heldout(inputs.coeffs_path)) is not None:  # the map's error off the grid (issue 24)
        em = ErrorModel(log_relative_errors=tuple(held.errors_pct / 100.0), source="held-out")
    else:
        em = ErrorModel(calibration_rms_hz=float(cal), payload_sigma_kg=payload_sigma_kg)
    dz = float(np.median(pts["zeta"])) if design_zeta is None else float(design_zeta)
    res = score_workspace(pts, cands, em, dz, limit_pct, sample_time_s, fmap=inputs.fmap)
    meta = {"crane": inputs.crane.name, "coeffs": str(inputs.coeffs_path), "eigendata": str(inputs.eigendata_path),
            "out_dir": str(inputs.out_dir), "log": None if log is None else str(log), "score": score,
            "ei_design_tolerance_pct": 100.0 * ei_v,
            "provenance": provenance_record({"coeffs": inputs.coeffs_path, "eigendata": inputs.eigendata_path,
                                             "log": log, "variant": inputs.crane.path or None})}
    meta["defaults"] = defaults_check(pts, em, limit_pct, sample_time_s, inputs.fmap)
    doc = write_tune_report(res, inputs.out_dir, meta)
    if score == "simulate":
        scoring = scoring or SimulateScoring()
        sim = score_simulated(cands, inputs.fmap, load_coeffs(inputs.coeffs_path), inputs.coeffs_path,
                              inputs.out_dir, scoring, float(np.median(pts["zeta"])), DEFAULT_SHAPER_ZETA, progress)
        rec = recommend_simulated(sim, cands, limit_pct, float(pts["f_map_hz"].min()), DEFAULT_SHAPER_ZETA)
        doc = write_simulated_report(doc, sim, rec, inputs.out_dir)
    return doc


def run_identify(coeffs: Path, log: Path, out: Path | None = None, crane: str | None = None,
                 options: IdentifyOptions | None = None) -> dict:
    """`freqmap identify`: ringing after each stop vs the map's f1; writes identify.md/json/png."""
    d = load_coeffs(coeffs)
    variant = load_crane(crane or d["crane"])
    if not same_crane(d["crane"], variant.name):
        raise ValidationError(f"--crane {crane}: the coefficient file {coeffs} is for crane '{d['crane']}', not "
                              f"'{variant.name}'; use that crane's map")
    fmap = FrequencyMap.load(coeffs)
    res = identify_log(fmap, variant, log, options or IdentifyOptions())
    # the crane name comes from the file: checked before it becomes a path component (a name '..' is refused)
    out_dir = Path(out) if out is not None else Path("out") / check_crane_name(d["crane"]) / "identify"
    res["provenance"] = provenance_record({"coeffs": coeffs, "log": log, "variant": variant.path or None})
    return write_identify_report(res, out_dir)
