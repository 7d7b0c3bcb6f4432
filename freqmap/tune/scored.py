"""`freqmap tune --score simulate`: the candidates scored in time, by the virtual test drive itself.

Every candidate runs as a controller of :mod:`freqmap.simulate` (the time-domain crane with hydraulics, the
runtime filter in the loop, the payload estimate) on the chosen scenarios, over a few *cases* of each:

* a step scenario (``step_stop``): the scenario's own pose and tip mass first, then other workspace poses
  (a low lift with the jib folded, the lowest f1 of the workspace) and a heavier tip mass (90 % of the
  variant's range), ``poses`` x ``masses`` cases (the added ones 3 s longer, so that the slowest filter
  leaves two periods of ringing to fit). The **simulated residual** of a candidate is the amplitude of the
  lift-pressure ringing at the stop (``residual_ringing_pa``, :func:`freqmap.simulate.ringing_amplitude`) as %
  of the raw command's in the same case: the ringing left after a step, as the analytic |G(p)| (where the fit
  has too little ringing, the RMS of the pressure vibration after the stop stands in; ``residual_metric``);
* a loading cycle (``loading_cycle``): the scenario's payload and a heavier one (``masses`` cases): the
  **cycle time** and the **sway** (:func:`freqmap.simulate.cycle.cycle_metrics`).

All runs use the coefficient file being tuned. Parallel and resumable: each case is one
:func:`freqmap.simulate.simulate_all` call (the candidates on worker processes with the sweep's worker
conventions) whose finished series are kept in ``<out>/simulate/<scenario>/<case>/.runs``: a run stopped by
Ctrl-C or SIGKILL simulates only what is missing when started again, with the same bits.

Recommendation by the simulated scores: among the candidates whose 95th-percentile simulated residual over
the step cases is within the limit (and that finish every cycle), the one with the shortest mean cycle time
(the shortest delay at the lowest f1 without a cycle scenario); the trade against the faster candidates that
exceed the limit is stated. Where the analytic residual (|G(p)| at the f1 of the stop pose, the map's f1
at the true mass) differs from the simulated one by more than :data:`DISAGREE_POINTS` percentage points,
the case is listed. The analytic residual is taken at the frequency the raw command's stop rings at in
time (``ringing_hz``), which can differ from the linearised f1 (``f1_model_at_stop_hz``): where it does, the map
schedules the filter off the crane in time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from freqmap.errors import ValidationError
from freqmap.model import OperatingPoint
from freqmap.runtime import FrequencyMap, same_crane
from freqmap.simulate import ControllerSpec, MapSource, Scenario, load_scenario, parse_controller, run_metrics
from freqmap.simulate.cycle import cycle_metrics
from freqmap.simulate.run import cycle_f1_hz, simulate_all
from freqmap.sweep import out_dir_lock, safe_path_name
from freqmap.tune.candidates import Candidate, delay_s, residual

__all__ = ["DEFAULT_SCENARIOS", "DISAGREE_POINTS", "SimulateScoring", "candidate_spec", "cases",
           "recommend_simulated", "score_simulated"]

#: Scenarios scored by default (shipped, by name).
DEFAULT_SCENARIOS = ("step_stop", "loading_cycle")
#: Analytic and simulated residual disagree beyond this many percentage points.
DISAGREE_POINTS = 2.0
#: Reference controller of the simulated residual (100 %).
REFERENCE = "raw"


@dataclass(frozen=True)
class SimulateScoring:
    """What ``--score simulate`` runs: scenario names or files, cases per scenario, worker processes."""

    scenarios: tuple[str, ...] = DEFAULT_SCENARIOS
    poses: int = 2
    masses: int = 2
    workers: int = 1

    def __post_init__(self) -> None:
        if not 1 <= self.poses <= 3 or not 1 <= self.masses <= 3:
            raise ValidationError(f"--sim-poses = {self.poses}, --sim-masses = {self.masses}: expected 1 .. 3 each "
                                  "(more cases: write scenario files for them)")
        if not self.scenarios:
            raise ValidationError("--scenarios: give at least one scenario")


def candidate_spec(c: Candidate) -> ControllerSpec:
    """The simulate controller of a tune candidate: ``lp<P>`` the adaptive low-pass (``af<P>``), a shaper
    (with the candidate's EI tolerance), a ramp."""
    if c.family == "lowpass":
        return ControllerSpec(c.name, "adaptive", 100.0 * c.value)
    if c.family == "ramp":
        return ControllerSpec(c.name, "ramp", c.value)
    return ControllerSpec(c.name, "shaper", 0.0, 0.0, c.name, shaper_tolerance=c.vibration_tolerance)


def _step_poses(scn: Scenario, n: int) -> list[tuple[str, float, float]]:
    crane = scn.crane()
    (xl, _xh), (yl, yh) = crane.lift_cylinder.stroke_range_m, crane.jib_cylinder.stroke_range_m
    p = scn.point
    extra = [("low-folded", xl, yl + 0.75 * (yh - yl)), ("low-reach", xl, yl + 0.25 * (yh - yl))]
    return [("pose0", p.lift_stroke_m, p.jib_stroke_m), *extra][:n]


def cases(scn: Scenario, poses: int, masses: int) -> list[tuple[str, Scenario]]:
    """(case name, scenario copy) of a scenario (module docstring); the first is the scenario itself."""
    crane = scn.crane()
    m_hi = 0.9 * crane.tip.tip_mass_range_kg[1]
    out = []
    if scn.cycle is None:
        for pname, x, y in _step_poses(scn, poses):
            for j, m in enumerate([scn.point.tip_mass_kg, m_hi][:masses]):
                pt = OperatingPoint(x, y, scn.point.extension_m, m)
                if j == 0 and pname == "pose0":
                    out.append(("scenario", scn))  # as `freqmap simulate` runs it
                else:
                    out.append((f"{pname}-m{m:g}", replace(scn, point=pt, duration_s=scn.duration_s + 3.0)))
        return out
    loaded = scn.cycle.masses_kg(scn.point.tip_mass_kg)
    peak = max(loaded + [scn.cycle.final_mass_kg(scn.point.tip_mass_kg)])
    payload = peak - scn.point.tip_mass_kg
    for j in range(masses):
        if j == 0:
            out.append(("scenario", scn))
            continue
        if payload <= 0.0:
            break
        scale = (m_hi - scn.point.tip_mass_kg) / payload
        wps = tuple(replace(w, payload_kg=w.payload_kg * scale) for w in scn.cycle.waypoints)
        out.append((f"payload{scale * payload:.0f}", replace(scn, cycle=replace(scn.cycle, waypoints=wps))))
    return out


def _analytic(c: Candidate, series: dict, fmap: FrequencyMap, scn: Scenario, zeta_mode: float,
              zeta_design: float, f_ring_hz: float) -> float:
    """|G(p)| [%] at the stop pose: the mode rings at ``f_ring_hz`` (the raw command's measured ringing, else
    the linearised model's f1 there), the map's f1 at the true mass is what the filter is scheduled on."""
    f_true = f_ring_hz if math.isfinite(f_ring_hz) else float(series["f1_model_hz"][0])
    x, y = float(series["lift_stroke_m"][-1]), float(series["jib_stroke_m"][-1])
    f_map = float(fmap.lowest_frequency_hz(x, y, float(series["tip_mass_kg"][-1]), scn.point.extension_m))
    return 100.0 * float(residual(c, f_map, f_true, zeta_mode, zeta_design))


def _run_case(scn: Scenario, specs: tuple[ControllerSpec, ...], coeffs: dict, cache: Path, workers: int,
              progress) -> dict[str, dict[str, np.ndarray]]:
    return simulate_all(replace(scn, controllers=specs), coeffs, workers, cache, progress)


def score_simulated(cands: list[Candidate], fmap: FrequencyMap, coeffs: dict, coeffs_path: Path, out_dir: Path,
                    scoring: SimulateScoring, zeta_mode: float, zeta_design: float, progress=None) -> dict:
    """Simulate every candidate (and the raw command) on every case of every scenario; the per-case rows,
    the summary per candidate and the analytic disagreements (module docstring)."""
    scns = [load_scenario(s) for s in scoring.scenarios]
    specs = (parse_controller(REFERENCE), *(candidate_spec(c) for c in cands))
    for scn in scns:
        if not same_crane(fmap.crane, scn.crane_name):
            raise ValidationError(f"scenario {scn.name}: crane {scn.crane_name}, the map is for {fmap.crane}")
    base = out_dir / "simulate"
    base.mkdir(parents=True, exist_ok=True)
    rows: list[dict] = []
    with out_dir_lock(base):
        for scn in scns:
            scn = replace(scn, map_source=MapSource("coefficient_file", str(coeffs_path)), baseline=REFERENCE)
            cyc_f1 = cycle_f1_hz(scn)["f1_min_hz"] if scn.cycle is not None else None
            for case, sc in cases(scn, scoring.poses, scoring.masses):
                cache = base / safe_path_name(scn.name) / safe_path_name(case) / ".runs"
                say = (lambda n, d, t, w=f"{scn.name}/{case}": progress(f"{w}: {n}", d, t)) if progress else None
                series = _run_case(sc, specs, coeffs, cache, scoring.workers, say)
                rows += _case_rows(cands, series, sc, case, fmap, cyc_f1, zeta_mode, zeta_design)
    return {"scenarios": [s.name for s in scns], "cases": rows, "reference": REFERENCE,
            "summary": _summary(cands, rows), "disagreements": _disagreements(rows)}


def _case_rows(cands: list[Candidate], series: dict, scn: Scenario, case: str, fmap: FrequencyMap,
               cyc_f1: float | None, zeta_mode: float, zeta_design: float) -> list[dict]:
    full = float(scn.crane().valves.command_range_v[1])
    ref = run_metrics(series[REFERENCE], full, float(series[REFERENCE]["f1_model_hz"][0]))
    out = []
    for c in cands:
        s = series[c.name]
        m = run_metrics(s, full, float(s["f1_model_hz"][0]))
        row = {"scenario": scn.name, "case": case, "candidate": c.name, "label": c.label,
               "lift_stroke_m": scn.point.lift_stroke_m, "jib_stroke_m": scn.point.jib_stroke_m,
               "tip_mass_kg": scn.point.tip_mass_kg, "f1_model_at_stop_hz": float(s["f1_model_hz"][0])}
        if scn.cycle is None:
            ring, ring_ref = m["residual_ringing_pa"], ref["residual_ringing_pa"]
            if math.isfinite(ring) and math.isfinite(ring_ref) and ring_ref > 0.0:
                row["simulated_residual_pct"], row["residual_metric"] = 100.0 * ring / ring_ref, "ringing"
            else:
                row["simulated_residual_pct"] = 100.0 * m["lift_pressure_vibration_rms_pa"] / ref[
                    "lift_pressure_vibration_rms_pa"]
                row["residual_metric"] = "vibration rms"
            row["analytic_residual_pct"] = _analytic(c, s, fmap, scn, zeta_mode, zeta_design, ref["ringing_hz"])
            row["ringing_hz"] = ref["ringing_hz"]
            row["time_to_95pct_stroke_s"] = m["time_to_95pct_stroke_s"]
        else:
            cm = cycle_metrics(s, cyc_f1)
            row.update({k: cm[k] for k in ("cycle_done", "cycle_time_s", "sway_rms_m", "residual_sway_pp_m",
                                           "peak_chamber_pressure_pa", "hydraulic_energy_j")})
        out.append(row)
    return out


def _summary(cands: list[Candidate], rows: list[dict]) -> list[dict]:
    out = []
    for c in cands:
        step = [r for r in rows if r["candidate"] == c.name and "simulated_residual_pct" in r]
        cyc = [r for r in rows if r["candidate"] == c.name and "cycle_time_s" in r]
        sim = np.array([r["simulated_residual_pct"] for r in step])
        ana = np.array([r["analytic_residual_pct"] for r in step])
        ct = np.array([r["cycle_time_s"] for r in cyc])
        out.append({
            "candidate": c.name, "label": c.label,
            "simulated_residual_p95_pct": float(np.percentile(sim, 95)) if sim.size else math.nan,
            "simulated_residual_max_pct": float(sim.max()) if sim.size else math.nan,
            "simulated_residual_at_scenario_pct": next((r["simulated_residual_pct"] for r in step
                                                         if r["case"] == "scenario"), math.nan),
            "analytic_residual_p95_pct": float(np.percentile(ana, 95)) if ana.size else math.nan,
            "cycles_done": int(sum(bool(r["cycle_done"]) for r in cyc)), "cycles": len(cyc),
            "cycle_time_mean_s": float(np.mean(ct)) if ct.size and np.all(np.isfinite(ct)) else math.nan,
            "sway_rms_mean_m": float(np.mean([r["sway_rms_m"] for r in cyc])) if cyc else math.nan})
    return out


def _disagreements(rows: list[dict]) -> list[dict]:
    out = []
    for r in rows:
        if "simulated_residual_pct" not in r:
            continue
        d = r["simulated_residual_pct"] - r["analytic_residual_pct"]
        if abs(d) > DISAGREE_POINTS:
            out.append({k: r[k] for k in ("scenario", "case", "candidate", "tip_mass_kg", "simulated_residual_pct",
                                          "analytic_residual_pct", "ringing_hz", "f1_model_at_stop_hz")}
                       | {"difference_points": d})
    return out


def recommend_simulated(sim: dict, cands: list[Candidate], limit_pct: float, f1_min_hz: float,
                        zeta_design: float) -> dict:
    """The simulated recommendation (module docstring) with the trade it makes."""
    summ = {r["candidate"]: r for r in sim["summary"]}
    label = {c.name: c.label for c in cands}
    delay = {c.name: float(delay_s(c, f1_min_hz, zeta_design)) for c in cands}
    has_cycle = any(r["cycles"] for r in summ.values())
    ok = [n for n, r in summ.items() if r["simulated_residual_p95_pct"] <= limit_pct
          and (not has_cycle or r["cycles_done"] == r["cycles"])]
    key = (lambda n: summ[n]["cycle_time_mean_s"]) if has_cycle else (lambda n: delay[n])
    rule = (f"among the candidates whose 95th-percentile simulated residual over the step cases is <= {limit_pct:g} %"
            + (" and that finish every cycle, the shortest mean cycle time" if has_cycle
               else ", the shortest delay at the lowest f1") + "; if none is, the lowest simulated residual")
    within = bool(ok)
    if ok:
        best = min(ok, key=key)
    else:
        best = min(summ, key=lambda n: summ[n]["simulated_residual_p95_pct"])
    b = summ[best]
    faster = [n for n in summ if n != best and has_cycle and summ[n]["cycles_done"] == summ[n]["cycles"]
              and summ[n]["cycle_time_mean_s"] < b["cycle_time_mean_s"]]
    trade = (f"{label[best]}: simulated residual {b['simulated_residual_p95_pct']:.2f} % (p95 over the step cases; "
             f"{b['simulated_residual_at_scenario_pct']:.2f} % at the scenario's own pose)")
    if has_cycle:
        trade += (f", mean cycle time {b['cycle_time_mean_s']:.2f} s, sway RMS {1e3 * b['sway_rms_mean_m']:.1f} mm")
    if faster:
        trade += "; faster: " + ", ".join(
            f"{label[n]} ({summ[n]['cycle_time_mean_s']:.2f} s at {summ[n]['simulated_residual_p95_pct']:.1f} % "
            "residual)" for n in sorted(faster, key=lambda n: summ[n]["cycle_time_mean_s"]))
        trade += f", {'over the limit' if within else 'none within it either'}"
    if not within:
        trade = f"no candidate keeps the simulated residual within {limit_pct:g} %; " + trade
    return {"candidate": best, "label": label[best], "rule": rule, "reason": trade, "within_limit": within,
            "simulated_residual_p95_pct": b["simulated_residual_p95_pct"],
            "simulated_residual_at_scenario_pct": b["simulated_residual_at_scenario_pct"],
            "cycle_time_mean_s": b["cycle_time_mean_s"]}
