"""``freqmap bench payload``: the payload estimate against the time-domain crane's true tip mass (issue 25).

The table: poses (the middle of the workspace and its edges) x total tip masses (empty gripper to full scale)
x motions (a lift step and a jib step of 3 V held 1.5 s, three 0.3 s lift pulses, sine sweeps 0.2 -> 1.5 Hz of
the lift, the jib and both, and a loading cycle: grab, lift, jib, release). Each case is one run of
:class:`freqmap.model.DynamicCrane` with the raw command on the valves (no filter: the hardest case for the
estimator, the booms vibrate freely), its sensors read every ``sample_time_s`` with realistic errors (pressure
transducers: white noise of 0.25 % of 40 MPa, 1 sigma; strokes quantised to 0.1 mm) and fed to the estimator
offline, sample by sample, exactly as a machine controller would.

Figures, per case and over the table (:func:`summarise`):

* ``p95``, ``max``: |estimate - true| in % of full scale (the variant's tip-mass range) over the samples *in
  motion*: from 1 s after the motion's onset to the end, without the first second after each load change;
* ``reading``: |error| in % of the true mass, for true masses above 30 % of full scale (p95 and max);
* ``standstill``: max |error| [% FS] over the 0.5 s before the onset (the estimator has had 1 s at rest);
* ``settle``: time [s] from each load change until the estimate's ``settled`` flag is up with the estimate within
  5 % FS of the true mass (the worst of the case's changes; the flag alone is up before a change is seen), and
  ``within_5pct_s``: until the error stays within 5 % FS (flag or not) up to the next change. Both are counted
  from the **start** of the change (the first sample of the grab's ``GRAB_S`` ramp, of the release's
  ``RELEASE_S`` ramp), not from its end;
* ``certain``: as ``settle`` with the estimator's ``certain`` flag (std <= its ``settle_std_kg``, 3 % FS) in
  place of ``settled`` (not an issue target: the Controller stays on the safe side until then);
* ``std_score_rms``, ``std_score_beyond_2_pct``: the std's calibration, error / std over the samples flagged
  settled (without those between a load change's start and its detection), rms and share beyond 2 (a standard
  deviation of the error: 1 and 4.6 %).

Loading cycle: the crane starts empty (the gripper and rotator) at rest; the grab adds the load's mass at the
tip over ``GRAB_S`` (:meth:`DynamicCrane.set_tip_mass_kg` every sample: the log lifted off the pile), the lift and
the jib move it, the release takes it off over ``RELEASE_S`` and the crane rings at rest.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from freqmap._io import sha256_file
from freqmap.errors import ValidationError
from freqmap.fit import coeffs_from_fit, fit_surface, read_eigendata
from freqmap.model import DynamicCrane, OperatingPoint
from freqmap.paths import REFERENCE_DIR
from freqmap.runtime import FrequencyMap
from freqmap.runtime.controller import same_crane
from freqmap.runtime.payload import PayloadEstimator
from freqmap.runtime.payload_motion import (
    DEFAULT_PRESSURE_NOISE_PA,
    DEFAULT_STROKE_RESOLUTION_M,
    MotionPayloadEstimator,
)
from freqmap.variants import CraneVariant, load_crane

__all__ = ["MOTIONS", "Case", "bench_payload", "cases", "evaluate", "grouped", "run_case", "simulate_case",
           "summarise", "target_rows"]

APPENDIX_A = REFERENCE_DIR / "thesis_appendix_a.csv"
#: Onset of every motion [s]: 1 s at rest to settle, then 0.5 s for the standstill figure.
ONSET_S = 1.5
#: A load change is settled when the flag is up and the error is within this fraction of full scale (the max target).
SETTLED_FS = 0.05
#: Figures are counted from this long after an onset or a load change [s] (issue 25).
SKIP_AFTER_S = 1.0
MOTIONS = ("lift_step", "jib_step", "lift_pulses", "lift_sweep", "jib_sweep", "both_sweep", "loading_cycle")
_STEP_V, _SWEEP_V, _PULSE_V = 3.0, 4.0, 5.0
#: Loading cycle: time over which the log's weight comes onto the grapple, and leaves it [s] (assumption: a
#: 0.2 s grab, a log dropped into the grapple, rings TJ71F72 at 5 m/s^2 rms for seconds; lifting a log off a
#: pile takes the lift cylinder's pressure build-up, about half a second; released logs slide out faster).
GRAB_S, RELEASE_S = 0.6, 0.3


@dataclass(frozen=True)
class Case:
    """One bench case: pose [m], total tip mass [kg] (the loaded mass for the loading cycle), motion, signs
    [+1/-1] that send the lift and jib towards the middle of their ranges, duration [s]."""

    lift_stroke_m: float
    jib_stroke_m: float
    extension_m: float
    tip_mass_kg: float
    motion: str
    lift_sign: float
    jib_sign: float
    duration_s: float
    load_kg: float = 0.0  # loading cycle: the load grabbed and released [kg]

    @property
    def label(self) -> str:
        return (f"X {self.lift_stroke_m:.3g} Y {self.jib_stroke_m:.3g} sE {self.extension_m:.3g} "
                f"m {self.tip_mass_kg:.0f} {self.motion}")


def _poses(crane: CraneVariant, quick: bool) -> list[tuple[float, float, float]]:
    (x0, x1), (y0, y1) = crane.lift_cylinder.stroke_range_m, crane.jib_cylinder.stroke_range_m
    xm, ym = 0.5 * (x0 + x1), 0.5 * (y0 + y1)
    if quick:
        return [(xm, ym, 0.0)]
    e1 = crane.extension.extension_range_m[1]
    y_fold = y0 + 0.77 * (y1 - y0)  # tip close over J1 at the lowest lift: the smallest lever of the range
    return [(xm, ym, 0.0), (x0, y0, 0.0), (x1, y1, 0.0), (x0, y_fold, 0.0), (x1, y0, 0.0), (xm, y0 + 0.3 * (y1 - y0), e1)]


def cases(crane: CraneVariant, quick: bool = False) -> list[Case]:
    """The bench's cases for ``crane`` (``quick``: one pose, two masses, three motions, for the tests)."""
    lo, hi = crane.tip.tip_mass_range_kg
    empty = float(crane.tip.gripper_rotator_mass_kg)
    masses = [empty, hi] if quick else [empty, 0.5 * (empty + hi), hi]
    motions = ("lift_step", "both_sweep", "loading_cycle") if quick else MOTIONS
    (x0, x1), (y0, y1) = crane.lift_cylinder.stroke_range_m, crane.jib_cylinder.stroke_range_m
    out = []
    for x, y, s in _poses(crane, quick):
        sx = 1.0 if x < 0.5 * (x0 + x1) + 1e-9 else -1.0
        sy = 1.0 if y < 0.5 * (y0 + y1) - 1e-9 else -1.0
        for motion in motions:
            if motion == "loading_cycle":
                out.append(Case(x, y, s, hi, motion, sx, sy, ONSET_S + 7.0, load_kg=hi - empty))
                continue
            for m in masses:
                out.append(Case(x, y, s, m, motion, sx, sy, ONSET_S + (3.5 if motion.endswith("sweep") else 3.0)))
    return out


def _sweep(t: np.ndarray, t0: float, t1: float, f0: float = 0.2, f1: float = 1.5) -> np.ndarray:
    tau = np.clip(t - t0, 0.0, t1 - t0)
    phase = 2.0 * np.pi * (f0 * tau + 0.5 * (f1 - f0) / (t1 - t0) * tau**2)
    return np.where((t >= t0) & (t < t1), np.sin(phase), 0.0)


def commands(case: Case, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Lift and jib valve commands [V] and the load's tip force factor [-] (0 empty .. 1 loaded) at times ``t``."""
    z = np.zeros_like(t)
    on = ONSET_S
    load = np.ones_like(t)
    if case.motion == "lift_step":
        return case.lift_sign * _STEP_V * ((t >= on) & (t < on + 1.5)), z, load
    if case.motion == "jib_step":
        return z, case.jib_sign * _STEP_V * ((t >= on) & (t < on + 1.5)), load
    if case.motion == "lift_pulses":
        p = sum(((t >= on + k * 0.8) & (t < on + k * 0.8 + 0.3)).astype(float) for k in range(3))
        return case.lift_sign * _PULSE_V * p, z, load
    sw = _sweep(t, on, on + 3.0)
    if case.motion == "lift_sweep":
        return case.lift_sign * _SWEEP_V * sw, z, load
    if case.motion == "jib_sweep":
        return z, case.jib_sign * _SWEEP_V * sw, load
    if case.motion == "both_sweep":
        return case.lift_sign * _SWEEP_V * sw, case.jib_sign * _SWEEP_V * _sweep(t, on, on + 3.0, 0.3, 1.2), load
    if case.motion == "loading_cycle":
        # empty at rest, the grab at the onset (the log's weight comes onto the grapple over GRAB_S as the boom
        # lifts it off the pile), lift 1-2.5 s after it, jib 3-4 s, release at 5 s (the logs slide out over
        # RELEASE_S), at rest to the end
        load = np.clip((t - on) / GRAB_S, 0.0, 1.0) - np.clip((t - on - 5.0) / RELEASE_S, 0.0, 1.0)
        lift = case.lift_sign * _STEP_V * ((t >= on + 1.0) & (t < on + 2.5))
        jib = case.jib_sign * _STEP_V * ((t >= on + 3.0) & (t < on + 4.0))
        return lift, jib, load
    raise ValidationError(f"motion {case.motion!r}: allowed values are {list(MOTIONS)}")


def events_s(case: Case) -> tuple[list[float], list[float]]:
    """(motion onsets, load changes) [s] of a case."""
    if case.motion == "loading_cycle":
        return [ONSET_S + 1.0, ONSET_S + 3.0], [ONSET_S, ONSET_S + 5.0]
    return [ONSET_S], []


def simulate_case(crane: CraneVariant, case: Case, sample_time_s: float = 0.01) -> dict[str, np.ndarray]:
    """Run ``case`` on :class:`DynamicCrane`; the true sensor signals and the true total tip mass per sample."""
    h = sample_time_s
    n = int(round(case.duration_s / h))
    t = np.arange(n + 1) * h
    lift, jib, load = commands(case, t)
    mass = case.tip_mass_kg - case.load_kg * (1.0 - load)  # true total tip mass per sample [kg]
    dyn = DynamicCrane(crane, OperatingPoint(case.lift_stroke_m, case.jib_stroke_m, case.extension_m,
                                             float(mass[0])))
    rec = np.empty((n + 1, 4))
    for k in range(n + 1):
        s = dyn.sample()
        rec[k] = s[1:5]
        if k < n:
            if case.load_kg:
                dyn.set_tip_mass_kg(float(mass[k + 1]))  # from the next step on: the mass of sample k + 1
            dyn.set_valve_commands_v(float(lift[k]), float(jib[k]))
            dyn.advance(h)
    return {"time_s": t, "lift_stroke_m": rec[:, 0], "jib_stroke_m": rec[:, 1], "lift_pressure_a_pa": rec[:, 2],
            "lift_pressure_b_pa": rec[:, 3], "true_mass_kg": mass}


def add_sensor_errors(sig: dict[str, np.ndarray], seed: int, pressure_noise_pa: float = DEFAULT_PRESSURE_NOISE_PA,
                      stroke_resolution_m: float = DEFAULT_STROKE_RESOLUTION_M) -> dict[str, np.ndarray]:
    """The signals as the transducers give them: white pressure noise [Pa, 1 sigma], quantised strokes [m]."""
    rng = np.random.default_rng(seed)
    out = dict(sig)
    for k in ("lift_pressure_a_pa", "lift_pressure_b_pa"):
        out[k] = sig[k] + rng.normal(0.0, pressure_noise_pa, sig[k].shape)
    for k in ("lift_stroke_m", "jib_stroke_m"):
        out[k] = np.round(sig[k] / stroke_resolution_m) * stroke_resolution_m
    return out


def frequency_map_of(crane: CraneVariant) -> FrequencyMap | None:
    """The f1 map the bench gives the motion estimator (as the Controller does from its coefficient file): the
    thesis's Appendix A fitted with the default options for a crane it has (the data the ``-calibrated``
    variants are calibrated to; for tj71f72-calibrated its f1 is the time-domain crane's ringing within 3 %),
    else None (the estimator's default ``lowest_mode_hz``)."""
    table = read_eigendata(APPENDIX_A)
    name = next((n for n in sorted(set(table["crane"])) if same_crane(n, crane.name)), None)
    if name is None:
        return None
    res = fit_surface(table, crane=name)
    return FrequencyMap.from_dict(coeffs_from_fit(res, source_sha256=sha256_file(APPENDIX_A),
                                                  source_name=APPENDIX_A.name))


def run_estimator(est, sig: dict[str, np.ndarray], extension_m: float,
                  fmap: FrequencyMap | None = None) -> dict[str, np.ndarray]:
    """Feed the signals to an estimator sample by sample: estimate [kg], std [kg] and settled flag per sample.

    With ``fmap`` the motion estimator's ``mode_hz`` is set before each sample to the map's f1 at the pose and
    the mass estimate + 2 std of the sample before (inside the map's mass box: the heavier side, the lower f1),
    as :class:`freqmap.runtime.Controller` does with its safe-side mass."""
    n = len(sig["time_s"])
    m, sd, ok, sure = np.empty(n), np.full(n, np.nan), np.zeros(n, bool), np.zeros(n, bool)
    cols = zip(sig["lift_stroke_m"].tolist(), sig["jib_stroke_m"].tolist(), sig["lift_pressure_a_pa"].tolist(),
               sig["lift_pressure_b_pa"].tolist(), strict=True)
    tune = fmap is not None and hasattr(est, "mode_hz")
    m_lo, m_hi = fmap.box["tip_mass_kg"] if tune else (0.0, 0.0)
    for k, (x, y, pa, pb) in enumerate(cols):
        if tune:
            mf = est.mass_kg + 2.0 * est.std_kg
            est.mode_hz = fmap.lowest_frequency_hz_scalar(x, y, m_lo if mf < m_lo else (m_hi if mf > m_hi else mf),
                                                          extension_m)
        m[k] = est.step(x, y, extension_m, pa, pb)
        sd[k] = getattr(est, "std_kg", math.nan)
        ok[k] = getattr(est, "settled", True)
        sure[k] = getattr(est, "certain", ok[k])
    return {"mass_kg": m, "std_kg": sd, "settled": ok, "certain": sure}


def evaluate(case: Case, sig: dict[str, np.ndarray], est: dict[str, np.ndarray], full_scale_kg: float) -> dict:
    """The figures of one case (module docstring)."""
    t, m_true = sig["time_s"], sig["true_mass_kg"]
    err = est["mass_kg"] - m_true
    onsets, changes = events_s(case)
    counted = t >= onsets[0] + SKIP_AFTER_S
    for c in changes:
        counted &= ~((t >= c) & (t < c + SKIP_AFTER_S))
    still = (t >= ONSET_S - 0.5) & (t < min(onsets + changes))
    big = counted & (m_true > 0.3 * full_scale_kg)
    a = np.abs(err[counted]) / full_scale_kg * 100.0
    rd = np.abs(err[big]) / m_true[big] * 100.0
    settle, within, certain = [], [], []
    for c in changes:
        nxt = min([e for e in changes if e > c + 1e-9] + [t[-1] + 1.0])
        win = (t >= c) & (t < nxt)
        # the flag up and the estimate within the max target (the flag alone is up before the change is seen);
        # counted from c, the start of the change's ramp
        near = (np.abs(err[win]) <= SETTLED_FS * full_scale_kg) & (t[win] > c + 0.05)
        for flag, out in ((est["settled"], settle), (est.get("certain", est["settled"]), certain)):
            idx = np.nonzero(flag[win] & near)[0]
            out.append(float(t[win][idx[0]] - c) if idx.size else math.inf)
        tw, bad = t[win], np.nonzero(np.abs(err[win]) > SETTLED_FS * full_scale_kg)[0]  # within 5 % FS from then on
        within.append(0.0 if bad.size == 0 else (math.inf if bad[-1] == tw.size - 1 else float(tw[bad[-1] + 1] - c)))
    return {"case": case.label, "motion": case.motion, "tip_mass_kg": case.tip_mass_kg, "_z": _std_scores(t, err, est, changes),
            "p95_fs_pct": float(np.percentile(a, 95)) if a.size else math.nan,
            "max_fs_pct": float(a.max()) if a.size else math.nan,
            "p95_reading_pct": float(np.percentile(rd, 95)) if rd.size else math.nan,
            "max_reading_pct": float(rd.max()) if rd.size else math.nan,
            "standstill_fs_pct": float(np.abs(err[still]).max() / full_scale_kg * 100.0),
            "settle_s": max(settle) if settle else math.nan,
            "within_5pct_s": max(within) if within else math.nan,
            "certain_s": max(certain) if certain else math.nan, "n_counted": int(counted.sum()),
            "_abs_fs": a, "_reading": rd}


def _std_scores(t: np.ndarray, err: np.ndarray, est: dict, changes: list[float]) -> np.ndarray:
    """error / std [-] over the samples flagged settled from 0.5 s on, without those between a load change's start
    and its detection (the first unsettled sample: the flag is still the old mass's); a std that is a standard
    deviation of the error gives rms 1 and 4.6 % beyond 2."""
    use = est["settled"] & (t >= 0.5) & np.isfinite(est["std_kg"]) & (est["std_kg"] > 0)
    for c in changes:
        k0 = int(np.searchsorted(t, c))
        use[k0:k0 + int(np.argmax(~est["settled"][k0:]))] = False
    return err[use] / est["std_kg"][use]


def make_estimator(crane: CraneVariant, name: str, sample_time_s: float):
    """The estimator called ``name``: 'motion' (the default, :class:`MotionPayloadEstimator`) or 'thesis'."""
    if name == "motion":
        return MotionPayloadEstimator(crane, sample_time_s)
    if name == "thesis":
        return PayloadEstimator(crane, sample_time_s)
    raise ValidationError(f"--estimator {name!r}: allowed values are ['motion', 'thesis']")


def run_case(crane: CraneVariant, case: Case, estimator: str = "motion", sample_time_s: float = 0.01, seed: int = 0,
             signals: dict | None = None, fmap: FrequencyMap | None = None) -> tuple[dict, dict, dict]:
    """Simulate (or take ``signals``), add the sensor errors, estimate (f1 from ``fmap``, see
    :func:`run_estimator`), evaluate: (figures, signals, estimate)."""
    sig = signals if signals is not None else simulate_case(crane, case, sample_time_s)
    meas = add_sensor_errors(sig, seed)
    est = run_estimator(make_estimator(crane, estimator, sample_time_s), meas, case.extension_m, fmap)
    lo, hi = crane.tip.tip_mass_range_kg
    return evaluate(case, sig, est, float(hi - lo)), sig, est


def grouped(rows: list[dict], key: str) -> list[dict]:
    """Rows merged by ``key`` ('motion' or 'tip_mass_kg'): the worst p95 and max of the group's cases."""
    out: dict = {}
    for r in rows:
        g = out.setdefault(r[key], {key: r[key], "n_cases": 0, "p95_fs_pct": 0.0, "max_fs_pct": 0.0,
                                    "max_reading_pct": math.nan, "standstill_fs_pct": 0.0, "settle_s": math.nan})
        g["n_cases"] += 1
        for k in ("p95_fs_pct", "max_fs_pct", "standstill_fs_pct", "max_reading_pct", "settle_s"):
            v = r[k]
            if not math.isnan(v) and (math.isnan(g[k]) or v > g[k]):
                g[k] = v
    return list(out.values())


def target_rows(summary: dict) -> list[tuple[str, float, str, str]]:
    """(figure, measured, target, met / missed by) for the issue's targets."""
    t = summary["targets"]
    out = []
    for name, k, lim in (("in motion p95 [% FS]", "p95_fs_pct", t["p95_fs_pct"]),
                         ("in motion max [% FS]", "max_fs_pct", t["max_fs_pct"]),
                         ("loads > 30 % FS, p95 [% of reading]", "p95_reading_pct", t["reading_pct"]),
                         ("loads > 30 % FS, max [% of reading]", "max_reading_pct", t["reading_pct"]),
                         ("settled after a load change (from its start) [s]", "settle_s", t["settle_s"]),
                         ("error within 5 % FS after a load change [s]", "within_5pct_s", t["settle_s"]),
                         ("standstill max [% FS]", "standstill_fs_pct", t["standstill_fs_pct"])):
        v = summary[k]
        verdict = ("met" if v <= lim else f"missed by {v - lim:.3g}" if math.isfinite(v)
                   else "missed: not reached before the next change or the end")
        out.append((name, v, f"<= {lim:g}", verdict))
    if "certain_s" in summary:  # the std's own figure: not an issue target (module docstring)
        out.append(("std <= 3 % FS after a load change [s]", summary["certain_s"], "-", "not a target"))
    if "std_score_rms" in summary:  # the std's calibration: error / std over the settled samples
        out.append(("error / std when settled, rms [-]", summary["std_score_rms"], "1 (honest)", "not a target"))
        out.append(("error / std when settled, beyond 2 [%]", summary["std_score_beyond_2_pct"], "4.6 (Gauss)",
                    "not a target"))
    return out


def summarise(rows: list[dict]) -> dict:
    """Figures over the whole table (p95 and max over all counted samples, the worst settle time)."""
    a = np.concatenate([r["_abs_fs"] for r in rows]) if rows else np.zeros(0)
    rd = np.concatenate([r["_reading"] for r in rows]) if rows else np.zeros(0)
    settle = [r["settle_s"] for r in rows if not math.isnan(r["settle_s"])]
    within = [r["within_5pct_s"] for r in rows if not math.isnan(r["within_5pct_s"])]
    certain = [r["certain_s"] for r in rows if not math.isnan(r.get("certain_s", math.nan))]
    z = np.concatenate([r["_z"] for r in rows if "_z" in r] or [np.zeros(0)])
    return {"p95_fs_pct": float(np.percentile(a, 95)), "max_fs_pct": float(a.max()),
            "p95_reading_pct": float(np.percentile(rd, 95)) if rd.size else math.nan,
            "max_reading_pct": float(rd.max()) if rd.size else math.nan,
            "standstill_fs_pct": max(r["standstill_fs_pct"] for r in rows),
            "settle_s": max(settle) if settle else math.nan,
            "within_5pct_s": max(within) if within else math.nan,
            "certain_s": max(certain) if certain else math.nan, "n_cases": len(rows), "n_samples": int(a.size),
            "std_score_rms": float(np.sqrt(np.mean(z * z))) if z.size else math.nan,
            "std_score_beyond_2_pct": float(np.mean(np.abs(z) > 2.0) * 100.0) if z.size else math.nan,
            "targets": {"p95_fs_pct": 1.5, "max_fs_pct": 5.0, "reading_pct": 2.0, "settle_s": 1.0,
                        "standstill_fs_pct": 1.0}}


def bench_payload(crane: str | CraneVariant = "tj71f72-calibrated", estimator: str = "motion", quick: bool = False,
                  sample_time_s: float = 0.01, progress: Callable[[str, int, int], None] | None = None) -> dict:
    """The whole bench: one row per case (private arrays dropped) and the summary."""
    c = load_crane(crane) if isinstance(crane, str) else crane
    if c.valves is None:
        raise ValidationError(f"--crane {c.name}: the variant has no [valves] section; the bench runs the "
                              "time-domain crane, which needs it (e.g. tj71f72-calibrated)")
    make_estimator(c, estimator, sample_time_s)  # a bad name fails before any simulation
    todo = cases(c, quick)
    fmap = frequency_map_of(c)
    rows, t0 = [], time.perf_counter()
    for i, case in enumerate(todo):
        rows.append(run_case(c, case, estimator, sample_time_s, seed=i, fmap=fmap)[0])
        if progress:
            progress(case.label, i + 1, len(todo))
    out = {"crane": c.name, "estimator": estimator, "quick": quick, "sample_time_s": sample_time_s,
           "f1_source": "thesis Appendix A map" if fmap is not None else "estimator default lowest_mode_hz",
           "pressure_noise_pa": DEFAULT_PRESSURE_NOISE_PA, "stroke_resolution_m": DEFAULT_STROKE_RESOLUTION_M,
           "full_scale_kg": float(c.tip.tip_mass_range_kg[1] - c.tip.tip_mass_range_kg[0]),
           "summary": summarise(rows), "elapsed_s": time.perf_counter() - t0}
    out["rows"] = [{k: v for k, v in r.items() if not k.startswith("_")} for r in rows]
    return out
