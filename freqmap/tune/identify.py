"""Measure the map against a controller log: ringing frequency and damping after each stop (offline).

A *stop* is a sample where the lift command returns to neutral (``|u| <= neutral_v``) after having been
outside it for at least ``min_active_s``. The command is the log's ``lift_valve_v`` when it has one (the
output of ``freqmap filter`` or ``freqmap simulate``), else ``joystick_lift_v``. After ``skip_s`` (the
valve closing), up to ``window_s`` of the piston-side lift pressure (until the command leaves neutral
again) is fitted with a damped sinusoid on a linear trend,

    p(t) = c + d t + e^{-sigma t} (a cos(w_d t) + b sin(w_d t)),

started from a matrix-pencil estimate (Hua & Sarkar 1990) of the decimated, detrended signal and refined
by nonlinear least squares on every sample (``scipy.optimize.least_squares``). The ringing's natural
frequency and damping ratio are ``f = sqrt(sigma^2 + w_d^2) / 2 pi`` and ``zeta = sigma / sqrt(sigma^2 +
w_d^2)``; their standard errors come from the Jacobian (residuals taken as white noise) by the delta
method. The map's f1 is evaluated at the window's mean pose (X, Y, s_E) and tip mass (the log's
``tip_mass_kg``, else the runtime payload estimate run over the log: the Controller's default estimator,
:class:`freqmap.runtime.MotionPayloadEstimator`, its ``mode_hz`` from the map as the Controller sets it; its
median over the window). The map error of a stop is ``F - f`` [Hz] and ``(F - f) / f``. Each stop names the segment it used
(``window_s``, ``rows``). Without a ``tip_mass_kg`` column the mass is ``--mass`` (``IdentifyOptions.mass_kg``)
or, failing that, the payload estimate, and then each stop says how sure it is (``tip_mass_std_kg``) and what
the map error is over that (``relative_error_range``); identify never assumes a mass silently.

A stop is used (``ok``) when its window holds at least 2 periods, the fit explains at least half of the
detrended signal's variance, and the relative standard error of f is below 5 %.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
from scipy.optimize import least_squares

from freqmap._checks import check_file_size
from freqmap._io import atomic_write_figure, atomic_write_text, to_jsonable
from freqmap.errors import ValidationError
from freqmap.quantities import check_box, check_log_columns, check_value, convert_units, crane_ranges
from freqmap.report.plotting import pyplot
from freqmap.runtime import FrequencyMap, MotionPayloadEstimator

__all__ = ["IdentifyOptions", "RingingFit", "find_stops", "fit_ringing", "identify_log", "matrix_pencil",
           "read_controller_log", "write_identify_report"]

_NUMERIC = ("time_s", "joystick_lift_v", "joystick_jib_v", "lift_stroke_m", "jib_stroke_m", "extension_m",
            "lift_pressure_a_pa", "lift_pressure_b_pa", "tip_mass_kg", "lift_valve_v")


@dataclass(frozen=True)
class IdentifyOptions:
    """Stop detection and fit window (module docstring) [V], [s]."""

    neutral_v: float = 0.2
    min_active_s: float = 0.2
    skip_s: float = 0.1
    window_s: float = 4.0
    max_rel_std: float = 0.05
    #: known total tip mass [kg] for a log without a tip_mass_kg column (None: the payload estimate, said so)
    mass_kg: float | None = None
    #: units of the log's pressure and mass columns (freqmap.quantities.UNITS), and --clamp
    pressure_unit: str = "Pa"
    mass_unit: str = "kg"
    clamp: bool = False


@dataclass(frozen=True)
class RingingFit:
    """A damped-sinusoid fit: natural frequency [Hz], damping ratio [-], their standard errors, quality."""

    f_hz: float
    f_std_hz: float
    zeta: float
    zeta_std: float
    amplitude: float
    r2: float
    periods: float


def read_controller_log(path: Path) -> tuple[pd.DataFrame, float]:
    """Read a controller log (README, 'Controller log format') with a lift pressure; returns it and h [s]."""
    check_file_size(path, "log")
    try:
        df = pd.read_csv(path)
    except FileNotFoundError:
        raise ValidationError(f"log file '{path}' does not exist") from None
    except Exception as exc:  # noqa: BLE001 - any parser failure is bad input
        raise ValidationError(f"{path}: not a readable CSV: {exc}") from None
    need = ("time_s", "joystick_lift_v", "lift_stroke_m", "jib_stroke_m", "lift_pressure_a_pa")
    miss = [c for c in need if c not in df.columns]
    if miss:
        raise ValidationError(f"{path}: missing column(s) {miss}; identify needs {list(need)}")
    for c in _NUMERIC:
        if c in df.columns:
            col = pd.to_numeric(df[c], errors="coerce").to_numpy(dtype=float)
            bad = ~np.isfinite(col)
            if bad.any():
                i = int(np.argmax(bad))
                raise ValidationError(f"{path}: column '{c}' row {i + 2} = {df[c].iloc[i]!r}: expected a finite number")
            df[c] = col
    t = df["time_s"].to_numpy()
    if len(t) < 10:
        raise ValidationError(f"{path}: needs at least 10 samples, got {len(t)}")
    dt = np.diff(t)
    h = float(np.median(dt))
    if np.any(dt <= 0) or np.max(np.abs(dt - h)) > 0.01 * h:
        raise ValidationError(f"{path}: column 'time_s' is not increasing at a uniform sample time")
    return df, h


def find_stops(cmd: np.ndarray, h: float, opt: IdentifyOptions) -> list[tuple[int, int]]:
    """(stop index, end of its neutral stretch) for each return of the command to neutral (module docstring)."""
    active = np.abs(cmd) > opt.neutral_v
    n_min = max(1, int(round(opt.min_active_s / h)))
    out = []
    k = 1
    n = len(cmd)
    while k < n:
        if active[k - 1] and not active[k]:
            j = k - 1
            while j >= 0 and active[j]:
                j -= 1
            end = k
            while end < n and not active[end]:
                end += 1
            if k - 1 - j >= n_min:
                out.append((k, end))
            k = end
        k += 1
    return out


def matrix_pencil(y: np.ndarray, h: float, n_modes: int = 2) -> np.ndarray:
    """Continuous-time poles [1/s] of the ``n_modes`` strongest components of ``y`` (Hua & Sarkar 1990)."""
    n = len(y)
    L = n // 3
    Y = np.lib.stride_tricks.sliding_window_view(y, L + 1)  # Hankel matrix, rows of L + 1 samples
    _u, s, vt = np.linalg.svd(Y, full_matrices=False)
    v = vt[:n_modes].conj().T
    z = np.linalg.eigvals(np.linalg.pinv(v[:-1]) @ v[1:])
    return np.log(z.astype(complex)) / h


def _model(th, t):
    c, d, a, b, sig, wd = th[:6]
    e = np.exp(-sig * t)
    out = c + d * t + e * (a * np.cos(wd * t) + b * np.sin(wd * t))
    if len(th) == 8:  # a decaying transient beside the ringing (the valve closing, the pose settling)
        out = out + th[6] * np.exp(-abs(th[7]) * t)
    return out


#: Band [Hz] a ringing's frequency is looked for in: below all log-crane f1 (about 1 Hz) and above them
#: (4.7 Hz), with room for other machines; the upper end is also capped at a quarter of the sample rate.
RINGING_BAND_HZ = (0.2, 20.0)


def _pick_poles(rd: np.ndarray, hd: float) -> tuple[complex | None, float | None]:
    """The strongest oscillating pole in :data:`RINGING_BAND_HZ` and the slowest decaying real pole's rate
    [1/s] (None when there is none) of the decimated residual ``rd`` at step ``hd`` [s].

    The matrix pencil is asked for 8 components: the ringing need not be the strongest one (a transient after
    the stop can be larger, the old shipped example said "no oscillation" for that reason); the oscillating
    components are ranked by their amplitude, from a least-squares fit of all poles to the signal.
    """
    poles = matrix_pencil(rd, hd, min(8, max(2, len(rd) // 4)))
    poles = poles[np.isfinite(poles)]
    if not poles.size:
        return None, None
    k = np.arange(len(rd))
    z = np.exp(np.outer(k * hd, poles))
    amp = np.abs(np.linalg.lstsq(z, rd.astype(complex), rcond=None)[0])
    lo, hi = RINGING_BAND_HZ[0], min(RINGING_BAND_HZ[1], 0.25 / hd)
    f = np.abs(poles.imag) / (2 * math.pi)
    osc = (poles.imag > 0) & (f >= lo) & (f <= hi) & (-poles.real < 2 * math.pi * f)  # zeta < ~0.7
    real = (np.abs(poles.imag) < 1e-9) & (poles.real < 0)
    p_osc = poles[osc][np.argmax(amp[osc])] if osc.any() else None
    rho = float(-poles[real][np.argmax(amp[real])].real) if real.any() else None
    return p_osc, rho


def fit_ringing(t: np.ndarray, y: np.ndarray) -> RingingFit | None:
    """Damped-sinusoid fit of one window (module docstring); None when no oscillation is found."""
    t = t - t[0]
    h = float(t[1] - t[0])
    trend = np.polyfit(t, y, 1)
    r = y - np.polyval(trend, t)
    dec = max(1, len(r) // 300)
    rd = r[: len(r) // dec * dec].reshape(-1, dec).mean(axis=1)
    p0, rho = _pick_poles(rd, h * dec)
    if p0 is None:
        return None
    sig0, wd0 = max(-p0.real, 0.0), float(p0.imag)
    cols = [np.exp(-sig0 * t) * np.cos(wd0 * t), np.exp(-sig0 * t) * np.sin(wd0 * t)]
    if rho is not None:
        cols.append(np.exp(-rho * t))
    coef, *_ = np.linalg.lstsq(np.column_stack(cols), r, rcond=None)
    th0 = np.array([trend[1], trend[0], coef[0], coef[1], sig0, wd0]
                   + ([coef[2], rho] if rho is not None else []))
    sol = least_squares(lambda th: _model(th, t) - y, th0, method="lm", x_scale="jac")
    res = sol.fun
    dof = max(1, len(y) - len(th0))
    s2 = float(res @ res) / dof
    cov = np.linalg.pinv(sol.jac.T @ sol.jac) * s2  # pinv: a vanishing transient term leaves J rank-deficient
    if not np.all(np.isfinite(cov[4:6, 4:6])):
        return None
    sig, wd = float(sol.x[4]), abs(float(sol.x[5]))
    wn = math.hypot(sig, wd)
    # delta method: f = wn / 2 pi, zeta = sig / wn
    g_f = np.array([sig / wn, wd / wn]) / (2 * math.pi)
    g_z = np.array([wd * wd / wn ** 3, -sig * wd / wn ** 3])
    c2 = cov[4:6, 4:6]
    var_r = float(np.var(r))
    return RingingFit(f_hz=wn / (2 * math.pi), f_std_hz=float(math.sqrt(max(g_f @ c2 @ g_f, 0.0))),
                      zeta=sig / wn, zeta_std=float(math.sqrt(max(g_z @ c2 @ g_z, 0.0))),
                      amplitude=float(math.hypot(sol.x[2], sol.x[3])),
                      r2=1.0 - (s2 * dof / len(y)) / var_r if var_r > 0 else 0.0,
                      periods=float(t[-1] * wd / (2 * math.pi)))


def _masses(df: pd.DataFrame, crane, h: float, opt: IdentifyOptions,
            fmap: FrequencyMap) -> tuple[np.ndarray, np.ndarray | None, str]:
    """The tip mass per sample [kg], its standard deviation [kg] (the estimate's; None for a known mass) and where
    it comes from: the log's column, ``opt.mass_kg``, or the Controller's default payload estimator run over the
    log (then every stop also says how sure it is, :func:`_mass_spread`)."""
    if "tip_mass_kg" in df.columns:
        if opt.mass_kg is not None:
            raise ValidationError("--mass: the log has a tip_mass_kg column; give one or the other")
        return df["tip_mass_kg"].to_numpy(), None, "log tip_mass_kg"
    if opt.mass_kg is not None:
        check_value(crane_ranges(crane)["tip_mass_kg"], opt.mass_kg, origin="--mass: ")
        return np.full(len(df), float(opt.mass_kg)), None, "--mass"
    if "lift_pressure_b_pa" not in df.columns:
        raise ValidationError("the log needs a tip_mass_kg column, --mass (the known tip mass [kg]) or both lift "
                              "pressures (for the payload estimate); identify does not guess a mass")
    est = MotionPayloadEstimator(crane, h)
    cols = [df[c].to_numpy() for c in ("lift_stroke_m", "jib_stroke_m", "lift_pressure_a_pa", "lift_pressure_b_pa")]
    s = df["extension_m"].to_numpy() if "extension_m" in df.columns else np.zeros(len(df))
    m_lo, m_hi = fmap.box["tip_mass_kg"]
    out = np.empty((len(df), 2))
    for k, (x, y, e, pa, pb) in enumerate(zip(cols[0], cols[1], s, cols[2], cols[3], strict=True)):
        # the noise model's f1: the map's at the safe side of the last estimate (the Controller's mode_hz)
        mf = min(max(est.mass_kg + 2.0 * est.std_kg, m_lo), m_hi)
        est.mode_hz = fmap.lowest_frequency_hz_scalar(float(x), float(y), mf, float(e))
        out[k] = est.step(float(x), float(y), float(e), float(pa), float(pb)), est.std_kg
    return out[:, 0], out[:, 1], ESTIMATE_SOURCE


#: ``tip_mass_source`` of a log without tip_mass_kg and without --mass.
ESTIMATE_SOURCE = "payload estimate (freqmap.runtime.MotionPayloadEstimator)"


def _mass_spread(m: np.ndarray, std: np.ndarray, start: int, i0: int, i1: int) -> tuple[float, float]:
    """The estimate used for a stop [kg] (median over its fit window ``i0:i1``) and how sure it is [kg]: the
    largest of its spread over the window (1 sigma), the estimator's own std (median over the window) and half
    its change from the rest before the stop's motion (sample ``start``); the estimator's bias shows there."""
    w = m[i0:i1]
    med = float(np.median(w))
    before = float(m[max(start - 1, 0)])
    return med, max(float(np.std(w)), float(np.median(std[i0:i1])), 0.5 * abs(med - before))


def _stop_record(fmap: FrequencyMap, df: pd.DataFrame, t_all, masses, m_src: str, start: int, k: int, end: int,
                 h: float, opt: IdentifyOptions) -> dict:
    """One stop: its fit window (the segment used), the pose, the mass, the ringing fit and the map error."""
    i0 = k + int(round(opt.skip_s / h))
    i1 = min(end, i0 + int(round(opt.window_s / h)))
    rec = {"stop_time_s": float(t_all[k]), "window_s": [float(t_all[min(i0, len(df) - 1)]),
                                                         float(t_all[max(i1 - 1, 0)])],
           "rows": [min(i0, len(df) - 1) + 2, max(i1 - 1, 0) + 2], "ok": False}
    if i1 - i0 < 20:
        return rec | {"reason": "window shorter than 20 samples"}
    w = df.iloc[i0:i1]
    fit = fit_ringing(w["time_s"].to_numpy(), w["lift_pressure_a_pa"].to_numpy())
    pose = {c: float(w[c].mean()) if c in w.columns else 0.0 for c in ("lift_stroke_m", "jib_stroke_m", "extension_m")}
    x, y, s_e = pose["lift_stroke_m"], pose["jib_stroke_m"], pose["extension_m"]
    if m_src == ESTIMATE_SOURCE:
        m, m_std = _mass_spread(masses[0], masses[1], start, i0, i1)
        f_lo, f_hi = sorted((fmap.lowest_frequency_hz(x, y, m + m_std, s_e), fmap.lowest_frequency_hz(x, y,
                                                                                                         max(m - m_std, 0.0), s_e)))
        rec |= {"tip_mass_std_kg": m_std, "f_map_range_hz": [float(f_lo), float(f_hi)]}
    else:
        m = float(np.median(masses[0][i0:i1]))
    f_map = fmap.lowest_frequency_hz(x, y, m, s_e)
    rec |= pose | {"tip_mass_kg": m, "f_map_hz": float(f_map), "clamped": bool(fmap.last_clamped)}
    if fit is None:
        return rec | {"reason": "no oscillation found"}
    rec |= {"f_hz": fit.f_hz, "f_std_hz": fit.f_std_hz, "zeta": fit.zeta, "zeta_std": fit.zeta_std,
            "amplitude_pa": fit.amplitude, "r2": fit.r2, "periods": fit.periods,
            "error_hz": float(f_map) - fit.f_hz, "relative_error": (float(f_map) - fit.f_hz) / fit.f_hz}
    if "f_map_range_hz" in rec:
        rec["relative_error_range"] = [(f - fit.f_hz) / fit.f_hz for f in rec["f_map_range_hz"]]
    why = ("fewer than 2 periods in the window" if fit.periods < 2 else
           "the fit explains less than half the variance" if fit.r2 < 0.5 else
           f"relative standard error of f above {100 * opt.max_rel_std:g} %"
           if fit.f_std_hz > opt.max_rel_std * fit.f_hz else "")
    return rec | {"ok": not why, "reason": why}


def _active_start(cmd: np.ndarray, k: int, neutral_v: float) -> int:
    """First sample of the command's active stretch that ends at the stop ``k``."""
    j = k - 1
    while j >= 0 and abs(cmd[j]) > neutral_v:
        j -= 1
    return j + 1


def identify_log(fmap: FrequencyMap, crane, log: Path, opt: IdentifyOptions) -> dict:
    """Every stop of a log: measured ringing vs the map's f1 (module docstring); returns a JSON-ready dict.

    The log's physical columns are converted from ``opt.pressure_unit`` / ``opt.mass_unit`` and checked against
    the crane's plausible ranges (:mod:`freqmap.quantities`: a log in bar or t is refused, naming the unit).
    Without a tip_mass_kg column and without ``opt.mass_kg`` the map is evaluated at the payload estimate, and
    each stop says how sure that is (``tip_mass_std_kg``, the map's f1 and error over it).
    """
    df, h = read_controller_log(Path(log))
    check_box(fmap.box, crane_ranges(crane), "coefficient file: ")
    cols = convert_units({c: df[c].to_numpy() for c in df.columns if c.endswith(("_pa", "_kg"))},
                         pressure_unit=opt.pressure_unit, mass_unit=opt.mass_unit)
    cols, _n = check_log_columns({**cols, **{c: df[c].to_numpy() for c in df.columns if c.endswith("_m")}}, crane,
                                 origin=f"{log}: ", clamp=opt.clamp)
    for c, v in cols.items():
        df[c] = v
    cmd_col = "lift_valve_v" if "lift_valve_v" in df.columns else "joystick_lift_v"
    m_arr, m_std, m_src = _masses(df, crane, h, opt, fmap)
    masses = (m_arr, m_std)
    t_all = df["time_s"].to_numpy()
    cmd = df[cmd_col].to_numpy()
    stops = [_stop_record(fmap, df, t_all, masses, m_src, _active_start(cmd, k, opt.neutral_v), k, end, h, opt)
             for k, end in find_stops(cmd, h, opt)]
    ok = [s for s in stops if s["ok"]]
    e = np.array([s["error_hz"] for s in ok])
    er = np.array([s["relative_error"] for s in ok])
    summary = {"stops": len(stops), "used": len(ok), "sample_time_s": h, "command_column": cmd_col,
               "tip_mass_source": m_src, "segments_s": [s["window_s"] for s in ok]}
    if ok:
        summary |= {"error_mean_hz": float(e.mean()), "error_rms_hz": float(np.sqrt(np.mean(e * e))),
                    "error_min_hz": float(e.min()), "error_max_hz": float(e.max()),
                    "relative_error_mean": float(er.mean()), "relative_error_rms": float(np.sqrt(np.mean(er * er))),
                    "zeta_median": float(np.median([s["zeta"] for s in ok]))}
        if m_src == ESTIMATE_SOURCE:
            summary["tip_mass_note"] = _mass_note(ok)
    return to_jsonable({"crane": crane.name, "log": str(log), "summary": summary, "stops": stops})


def _mass_note(ok: list[dict]) -> str:
    """What the estimated mass means for the result, in one sentence."""
    m = [s["tip_mass_kg"] for s in ok]
    sd = max(s["tip_mass_std_kg"] for s in ok)
    lo = min(s["relative_error_range"][0] for s in ok)
    hi = max(s["relative_error_range"][1] for s in ok)
    lo, hi = min(lo, hi), max(lo, hi)
    return (f"no tip_mass_kg column and no --mass: the map was evaluated at the payload estimate "
            f"{min(m):.0f}..{max(m):.0f} kg, sure to about +/- {sd:.0f} kg, over which the map error ranges "
            f"{100 * lo:+.1f} .. {100 * hi:+.1f} %; give --mass (the known tip mass [kg]) for a firm figure")


def write_identify_report(res: dict, out_dir: Path) -> dict:
    """identify.json, identify.md and identify.png (measured vs map f1) in ``out_dir``."""
    out_dir.mkdir(parents=True, exist_ok=True)
    ok = [s for s in res["stops"] if s["ok"]]
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(5.5, 5))
    if ok:
        fm = np.array([s["f_map_hz"] for s in ok])
        fz = np.array([s["f_hz"] for s in ok])
        ax.errorbar(fz, fm, xerr=2 * np.array([s["f_std_hz"] for s in ok]), fmt="o", ms=4, label="stops (2 sigma)")
        lo, hi = 0.9 * min(fm.min(), fz.min()), 1.1 * max(fm.max(), fz.max())
        ax.plot([lo, hi], [lo, hi], "k:", lw=0.8, label="map = measured")
        ax.legend(fontsize=8)
    ax.set_xlabel("measured ringing f1 [Hz]")
    ax.set_ylabel("map f1 at the logged pose and mass [Hz]")
    ax.set_title(f"{res['crane']}: map vs log ({len(ok)} stops)", fontsize=10)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    atomic_write_figure(fig, out_dir / "identify.png", dpi=110)
    plt.close(fig)
    rows = [f"| {s['stop_time_s']:.2f} | {s.get('lift_stroke_m', 0):.3f} | {s.get('jib_stroke_m', 0):.3f} | "
            f"{s.get('tip_mass_kg', 0):.0f} | " + (f"{s['f_hz']:.4f} +/- {s['f_std_hz']:.4f} | {s['zeta']:.4f} +/- "
            f"{s['zeta_std']:.4f} | {s['f_map_hz']:.4f} | {100 * s['relative_error']:+.2f}"
            if "f_hz" in s else " | | | ") + f" | {'yes' if s['ok'] else s.get('reason', 'no')} |"
            for s in res["stops"]]
    sm = res["summary"]
    text = (f"# Map vs log: {res['crane']}\n\nLog `{res['log']}`: {sm['stops']} stops, {sm['used']} used; tip mass "
            f"from {sm['tip_mass_source']}.\n\n" + (
                f"Map error F - f: mean {sm['error_mean_hz']:+.4f} Hz, RMS {sm['error_rms_hz']:.4f} Hz "
                f"({100 * sm['relative_error_rms']:.2f} %), range {sm['error_min_hz']:+.4f} .. "
                f"{sm['error_max_hz']:+.4f} Hz; median ringing damping ratio {sm['zeta_median']:.4f}.\n\n"
                if sm["used"] else "No usable stop.\n\n")
            + "| stop [s] | X [m] | Y [m] | m [kg] | measured f1 [Hz] | zeta [-] | map f1 [Hz] | map error [%] | used |\n"
            + "|---:|---:|---:|---:|---:|---:|---:|---:|---|\n" + "\n".join(rows) + "\n\n![measured vs map](identify.png)\n")
    atomic_write_text(out_dir / "identify.md", text)
    doc = res | {"out_dir": str(out_dir)}
    atomic_write_text(out_dir / "identify.json", json.dumps(doc, indent=2) + "\n")
    return doc
