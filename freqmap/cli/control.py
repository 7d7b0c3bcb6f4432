"""`freqmap filter`: run the per-sample controller over a logged CSV and write the filtered commands.

Checks before any sample is run: the coefficient file (plausibility bounds), the crane (the file's
``crane`` must be the variant's, see :func:`freqmap.runtime.same_crane`; ``--allow-crane-mismatch``
overrides), the log's columns, its sample time (:data:`freqmap._checks.SAMPLE_TIME_RANGE_S`; with the
payload estimator at most `ESTIMATOR_MAX_SAMPLE_TIME_S`), the output folder and the plot's file type.

Bad samples (:mod:`freqmap.runtime.controller`): by default the first one stops the run with an error that
names its row and column; ``--on-bad-sample hold`` runs on, the controller holds its last output for the
sample and the output CSV flags it in ``bad_sample``.

Command filter: the adaptive low-pass at ``--tuning`` x f1 (default), or with ``--shaper KIND`` an input
shaper designed at f1 for the damping ratio ``--shaper-zeta`` (:class:`freqmap.runtime.InputShaper`; ``freqmap
tune`` recommends one). The output CSV's ``filter`` column names the filter that ran, e.g. ``shaper zvd`` or
``low-pass 25 %`` (the same text as the summary's ``filter``), and ``omega_rad_s`` is the frequency it ran at
(tuning 2 pi f1 for the low-pass, 2 pi f1 for a shaper).

Slew channel: a log with a ``joystick_slew_v`` column needs a coefficient file with a lateral map (schema 2,
3D crane model; refused before the run otherwise, naming the file's families). The slew command is then
filtered on the lateral frequency (:class:`freqmap.runtime.Controller`, *Slew channel*) and the output CSV
gains ``slew_valve_v``, ``f_lateral_hz``, ``omega_lateral_rad_s`` and the flag ``lateral_clamped``; a log
without that column runs and writes exactly as before.
"""

from __future__ import annotations

import csv
import io
from pathlib import Path
from typing import Annotated, Literal

import numpy as np

from freqmap._checks import SAMPLE_TIME_RANGE_S, check_file_size, check_range
from freqmap._io import atomic_write_figure, atomic_write_text, check_output_file
from freqmap.cli._common import OUT_NAME, JsonFlag, aliased, deprecated, emit, print_record
from freqmap.cli._typer import typer
from freqmap.cli._units import (
    ClampFlag,
    MassUnit,
    PressureUnit,
    check_log,
    check_map_box,
    warn_changed_variant,
)
from freqmap.errors import ValidationError
from freqmap.runtime import (
    DEFAULT_EFFICIENCY,
    DEFAULT_SHAPER_ZETA,
    FULL_SCALE_V,
    SHAPER_ZETA_RANGE,
    SHAPERS,
    VALVE_LIMIT_V,
    Controller,
    FrequencyMap,
    same_crane,
)
from freqmap.runtime.coeffs_format import families
from freqmap.runtime.payload_motion import DERIVATIVE_CUTOFF_HZ, estimator_max_sample_time_s

__all__ = ["BAD_SAMPLE_MODES", "ESTIMATOR_MAX_SAMPLE_TIME_S", "OPTIONAL", "PLOT_SUFFIXES", "REQUIRED", "SHADED_FLAGS",
           "flag_spans", "plot_log", "read_log", "register", "run_log"]

#: Columns of a controller log. ``tip_mass_kg`` may replace the two pressures (bypasses the estimator).
REQUIRED = ("time_s", "joystick_lift_v", "lift_stroke_m", "jib_stroke_m")
OPTIONAL = ("joystick_jib_v", "joystick_slew_v", "extension_m", "lift_pressure_a_pa", "lift_pressure_b_pa",
            "tip_mass_kg")
#: What ``--on-bad-sample`` accepts.
BAD_SAMPLE_MODES = ("refuse", "hold")
#: Longest sample time the thesis's payload estimator runs at [s]: its stroke differentiators (5 Hz, critically
#: damped, trapezoidal) need 2 pi 5 Hz h <= 0.5, i.e. h <= 15.9 ms (>= 63 Hz); the motion estimator's (2 Hz)
#: run up to 39.8 ms (:func:`freqmap.runtime.payload_motion.estimator_max_sample_time_s`, which the check uses).
#: A log with ``tip_mass_kg`` bypasses the estimator and may be as slow as SAMPLE_TIME_RANGE_S allows (50 ms).
ESTIMATOR_MAX_SAMPLE_TIME_S = estimator_max_sample_time_s("thesis")
#: File types ``--plot`` writes (checked before the run).
PLOT_SUFFIXES = (".png", ".pdf", ".svg")
_OUT_COLUMNS = ("lift_valve_v", "jib_valve_v", "tip_mass_estimate_kg", "tip_mass_std_kg", "tip_mass_kg", "f1_hz",
                "omega_rad_s", "damping_v")
_FLAGS = ("clamped", "holding", "valve_saturated", "bad_sample")
# with a joystick_slew_v column (the slew channel on the lateral map)
_SLEW_COLUMNS = ("slew_valve_v", "f_lateral_hz", "omega_lateral_rad_s")
_SLEW_FLAGS = ("lateral_clamped",)


class Log(dict):
    """A log's columns (name -> 1-D array), in file order; ``columns`` lists them (numpy only: the
    runtime-only install has no pandas)."""

    @property
    def columns(self) -> list[str]:
        return list(self)

    def copy(self) -> Log:
        return Log(self)


def _read_csv(path: Path) -> tuple[list[str], list[list[str]]]:
    """Header and rows of a CSV file, as text (numbers are read by :func:`_cell`)."""
    check_file_size(path, "log")
    try:
        with open(path, newline="", encoding="utf-8") as fh:
            rows = list(csv.reader(fh))
    except FileNotFoundError:
        raise ValidationError(f"log file '{path}' does not exist") from None
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise ValidationError(f"{path}: not a readable CSV: {exc}") from None
    rows = [r for r in rows if r]  # blank lines, as pandas skips them
    if not rows:
        raise ValidationError(f"{path}: not a readable CSV: the file is empty")
    head = [h.strip() for h in rows[0]]
    for i, r in enumerate(rows[1:]):
        if len(r) != len(head):
            raise ValidationError(f"{path}: not a readable CSV: row {i + 2} has {len(r)} fields, the header "
                                  f"{len(head)}")
    return head, rows[1:]


def _cell(text: str):
    """A cell as a float, or the text itself when it is not a number (an empty cell is NaN, as in pandas)."""
    t = text.strip()
    if not t:
        return float("nan")
    try:
        return float(t)
    except ValueError:
        return t


def read_log(path: Path, on_bad_sample: str = "refuse"):
    """Read and validate a controller log CSV (see README, 'Controller log format').

    ``time_s`` must be finite, strictly increasing and uniform to 1 %, with a sample time in
    :data:`freqmap._checks.SAMPLE_TIME_RANGE_S`. Other cells that are not finite numbers are an error
    naming the column and row, or with ``on_bad_sample="hold"`` are kept as NaN for the controller to reject.

    Returns
    -------
    pandas.DataFrame, float
        The log and its sample time [s].
    """
    head, rows = _read_csv(path)
    raw = {c: [_cell(r[j]) for r in rows] for j, c in enumerate(head) if c in (*REQUIRED, *OPTIONAL)}
    df = Log({c: raw[c] for c in head if c in raw})
    missing = [c for c in REQUIRED if c not in df.columns]
    if missing:
        raise ValidationError(f"{path}: missing column(s) {missing}; required {list(REQUIRED)}, optional "
                              f"{list(OPTIONAL)}")
    has_p = {"lift_pressure_a_pa", "lift_pressure_b_pa"} <= set(df.columns)
    if not has_p and "tip_mass_kg" not in df.columns:
        raise ValidationError(f"{path}: needs lift_pressure_a_pa and lift_pressure_b_pa (for the payload "
                              "estimate) or tip_mass_kg")
    for c in [c for c in (*REQUIRED, *OPTIONAL) if c in df.columns]:
        col = np.array([v if isinstance(v, float) else np.nan for v in raw[c]], dtype=float)
        bad = ~np.isfinite(col)
        if bad.any() and (c == "time_s" or on_bad_sample == "refuse"):
            i = int(np.argmax(bad))
            hint = "" if c == "time_s" else " (--on-bad-sample hold holds the last output for such rows)"
            v = raw[c][i]
            raise ValidationError(f"{path}: column '{c}' row {i + 2} = {v!r}: expected a finite number{hint}")
        df[c] = col
    t = df["time_s"]
    if len(t) < 2:
        raise ValidationError(f"{path}: needs at least 2 samples, got {len(t)}")
    dt = np.diff(t)
    if np.any(dt <= 0):
        i = int(np.argmax(dt <= 0))
        raise ValidationError(f"{path}: column 'time_s' is not increasing at row {i + 3} "
                              f"({t[i]!r} -> {t[i + 1]!r} s)")
    h = float(np.median(dt))
    if np.max(np.abs(dt - h)) > 0.01 * h:
        raise ValidationError(f"{path}: column 'time_s' is not uniformly sampled (steps {dt.min():.6g} .. "
                              f"{dt.max():.6g} s); the controller runs at a fixed sample time")
    lo, hi = SAMPLE_TIME_RANGE_S
    if not lo <= h <= hi:
        raise ValidationError(
            f"{path}: sample time {h:.6g} s is outside the allowed range [{lo:g}, {hi:g}] s (1e-4 s: the estimator's "
            f"window buffers hold window/h samples and the damper's high-pass loses its accuracy; 0.05 s: at least "
            f"4 samples per period of a 4.7 Hz mode)")
    return df, h


def run_log(df, h: float, fmap: FrequencyMap, crane, *, log: Path | str = "log", tuning: float = 0.25,
            zeta: float = 0.95, damping: bool = False, damping_gain: float = 1.0,
            damping_full_scale_v: float = FULL_SCALE_V, efficiency: float = DEFAULT_EFFICIENCY,
            valve_limit_v: float = VALVE_LIMIT_V, on_bad_sample: str = "refuse",
            allow_crane_mismatch: bool = False, shaper: str | None = None,
            shaper_zeta: float = DEFAULT_SHAPER_ZETA, lateral_map: FrequencyMap | None = None,
            estimator: str = "motion"):
    """Run :class:`freqmap.runtime.controller.Controller` over a validated log; returns the output DataFrame.

    A log with ``tip_mass_kg`` bypasses the payload estimator (which then is not built). A bad sample
    raises ValidationError naming ``log``, the row and the column, or with ``on_bad_sample="hold"`` is held
    and flagged. ``shaper`` (one of :data:`freqmap.runtime.SHAPERS`) replaces the low-pass by an input
    shaper; the output's last column ``filter`` names the filter (``Controller.filter_label``). A log with
    ``joystick_slew_v`` needs ``lateral_map`` (family "lateral"; ValidationError otherwise) and gets the
    slew channel's columns (module docstring).
    """
    if on_bad_sample not in BAD_SAMPLE_MODES:
        raise ValidationError(f"--on-bad-sample must be one of {', '.join(BAD_SAMPLE_MODES)}, got {on_bad_sample!r}")
    estimate = "tip_mass_kg" not in df.columns
    h_max = estimator_max_sample_time_s(estimator)
    if estimate and h > h_max:
        raise ValidationError(
            f"{log}: sample time {h:.6g} s ({1 / h:.4g} Hz) is too slow for the {estimator} payload estimate: its "
            f"{DERIVATIVE_CUTOFF_HZ[estimator]:g} Hz stroke differentiators need h <= {h_max:.4g} s (>= "
            f"{1 / h_max:.3g} Hz); give a tip_mass_kg column to bypass the estimator")
    slew = "joystick_slew_v" in df.columns
    if slew and lateral_map is None:
        raise ValidationError(f"{log}: column 'joystick_slew_v' needs a coefficient file with a lateral map (the slew "
                              "channel is filtered on f_lateral); this one has only the vertical map")
    ctl = Controller(fmap, crane, h, tuning=tuning, zeta=zeta, damping=damping, damping_gain=damping_gain,
                     damping_full_scale_v=damping_full_scale_v, efficiency=efficiency, valve_limit_v=valve_limit_v,
                     estimate_mass=estimate, allow_crane_mismatch=allow_crane_mismatch, shaper=shaper,
                     shaper_zeta=shaper_zeta, lateral_map=lateral_map if slew else None, estimator=estimator)
    n = len(df["time_s"])
    cols, flags = (*_OUT_COLUMNS, *(_SLEW_COLUMNS if slew else ())), (*_FLAGS, *(_SLEW_FLAGS if slew else ()))
    res = {c: np.empty(n) for c in cols} | {c: np.zeros(n, dtype=bool) for c in flags}
    get = lambda c, d: np.asarray(df[c], dtype=float) if c in df.columns else np.full(n, d)  # noqa: E731
    jl, jj, js = get("joystick_lift_v", 0.0), get("joystick_jib_v", 0.0), get("joystick_slew_v", 0.0)
    x, y, s = get("lift_stroke_m", 0.0), get("jib_stroke_m", 0.0), get("extension_m", 0.0)
    pa, pb = get("lift_pressure_a_pa", np.nan), get("lift_pressure_b_pa", np.nan)
    mk = None if estimate else np.asarray(df["tip_mass_kg"], dtype=float)
    for i in range(n):
        o = ctl.step(jl[i], jj[i], x[i], y[i], s[i], pa[i], pb[i], None if mk is None else mk[i], joystick_slew_v=js[i])
        if o.bad_sample and on_bad_sample == "refuse":
            lo, hi = ctl.allowed_range(o.bad_field)
            v = float(df[o.bad_field][i]) if o.bad_field in df.columns else None
            raise ValidationError(
                f"{log}: row {i + 2}, column '{o.bad_field}' = {v!r}: not a plausible reading (allowed a finite number "
                f"in [{lo:.6g}, {hi:.6g}]); --on-bad-sample hold holds the last output for such rows and flags them")
        for c in cols:
            res[c][i] = getattr(o, c)
        for c in flags:
            res[c][i] = getattr(o, c)
    out = Log(time_s=np.asarray(df["time_s"], dtype=float))
    for c in (*cols, *flags):
        out["tip_mass_used_kg" if c == "tip_mass_kg" else c] = res[c]  # the mass the map was evaluated at
    out["filter"] = np.full(n, ctl.filter_label, dtype=object)
    return out


def log_csv(out: Log) -> str:
    """The output log as CSV text: floats as Python writes them (full precision, as pandas does), flags as
    True/False, NaN as an empty cell."""
    def text(a: np.ndarray) -> list[str]:
        if a.dtype == bool:
            return ["True" if v else "False" for v in a.tolist()]
        if a.dtype.kind == "f":
            return ["" if v != v else repr(v) for v in a.tolist()]
        return [str(v) for v in a.tolist()]

    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(out.columns)
    w.writerows(zip(*(text(np.asarray(a)) for a in out.values()), strict=True))
    return buf.getvalue()


#: Flag columns :func:`plot_log` shades, with the legend text and colour of each.
SHADED_FLAGS = {"clamped": ("clamped: input outside the validity box", "tab:orange"),
                "holding": ("held: payload estimate holds (vibration)", "tab:purple"),
                "bad_sample": ("bad sample: output held", "tab:red")}


def flag_spans(out) -> dict[str, list[tuple[float, float]]]:
    """Time spans [s] of the runs of flagged samples, per column of :data:`SHADED_FLAGS`.

    A run of samples ``i..j`` covers ``t_i - h/2 .. t_j + h/2`` (``h``: the median sample time), so a single
    flagged sample shows as a band one sample wide. Columns missing from ``out`` give no spans.
    """
    t = np.asarray(out["time_s"], dtype=float)
    h = float(np.median(np.diff(t))) if len(t) > 1 else 0.0
    spans = {}
    for col in SHADED_FLAGS:
        f = np.asarray(out[col], dtype=bool) if col in out.columns else np.zeros(len(t), dtype=bool)
        edges = np.diff(np.concatenate(([0], f.astype(np.int8), [0])))
        starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1
        spans[col] = [(float(t[a] - h / 2), float(t[b] + h / 2)) for a, b in zip(starts, ends, strict=True)]
    return spans


def _shade(axes, spans) -> int:
    """Shade ``spans`` in every panel, labelled once in the last one; returns the number of flags shaded."""
    shaded = 0
    lo, hi = axes[-1].get_xlim()
    w = 0.004 * (hi - lo)  # a lone flagged sample (h wide) would be invisible; show it at least this wide
    for col, runs in spans.items():
        text, colour = SHADED_FLAGS[col]
        for a in axes:
            for k, (t0, t1) in enumerate(runs):
                label = f"{text} ({len(runs)} span{'s' if len(runs) > 1 else ''})" if a is axes[-1] and k == 0 else None
                c, d = max(0.5 * (t1 - t0), 0.5 * w), 0.5 * (t0 + t1)
                a.axvspan(d - c, d + c, color=colour, alpha=0.2, lw=0, label=label)
        shaded += bool(runs)
    return shaded


def plot_log(df, out, path: Path) -> None:
    """Joystick vs. valve commands, f1 and filter frequency, tip mass: three panels over time.

    Samples flagged ``clamped``, ``holding`` or ``bad_sample`` are shaded in all panels
    (:func:`flag_spans`); the bottom panel's legend names the shadings, or says that none occurred.
    """
    from freqmap.report.plotting import pyplot  # matplotlib: freqmap[offline]

    plt = pyplot()
    t = np.asarray(df["time_s"], dtype=float)
    fig, ax = plt.subplots(3, 1, figsize=(9, 8), sharex=True)
    ax[0].plot(t, df["joystick_lift_v"], label="joystick lift")
    ax[0].plot(t, out["lift_valve_v"], label="lift valve (filtered + damping)")
    if "joystick_jib_v" in df.columns:
        ax[0].plot(t, df["joystick_jib_v"], "--", label="joystick jib")
        ax[0].plot(t, out["jib_valve_v"], label="jib valve (filtered)")
    if "slew_valve_v" in out.columns:
        ax[0].plot(t, df["joystick_slew_v"], ":", label="joystick slew")
        ax[0].plot(t, out["slew_valve_v"], label="slew valve (filtered on f_lateral)")
    ax[0].set_ylabel("command [V]")
    ax[0].legend(loc="best", fontsize=8)
    ax[1].plot(t, out["f1_hz"], label="f1 from the map")
    if "f_lateral_hz" in out.columns:
        ax[1].plot(t, out["f_lateral_hz"], label="f_lateral from the lateral map")
    name = str(out["filter"][0]) if "filter" in out.columns else "filter"
    ax[1].plot(t, out["omega_rad_s"] / (2 * np.pi), label=f"{name}: frequency it ran at")
    ax[1].set_ylabel("frequency [Hz]")
    ax[1].legend(loc="best", fontsize=8)
    ax[2].plot(t, out["tip_mass_estimate_kg"], label="tip mass estimate")
    ax[2].plot(t, out["tip_mass_used_kg"], ":", label="tip mass used (safe side)")
    if "tip_mass_kg" in df.columns:
        ax[2].plot(t, df["tip_mass_kg"], "--", label="tip mass in log")
    ax[2].set_ylabel("tip mass [kg]")
    ax[2].set_xlabel("time [s]")
    ax[2].set_xlim(t[0], t[-1])
    if not _shade(ax, flag_spans(out)):
        ax[2].plot([], [], " ", label="no clamped, held or bad samples")
    ax[2].legend(loc="best", fontsize=8)
    fig.tight_layout()
    atomic_write_figure(fig, path, dpi=110)
    plt.close(fig)


def _check_outputs(output: Path, plot: Path | None) -> None:
    """Refuse before the run what would fail after it: a missing folder, a folder as file, a plot type."""
    for p, what in ((output, OUT_NAME), (plot, "--plot")):
        if p is not None:
            check_output_file(p, what)
    if plot is not None and plot.suffix.lower() not in PLOT_SUFFIXES:
        raise ValidationError(f"--plot {plot}: file type {plot.suffix or '(none)'!r} not supported; use one of "
                              f"{', '.join(PLOT_SUFFIXES)}")


def _check_filter(shaper: str | None, shaper_zeta: float, tuning: float, zeta: float) -> None:
    """Refuse a filter choice that cannot be meant: an unknown shaper, low-pass settings with a shaper,
    a shaper damping without a shaper, a shaper damping out of range."""
    if shaper is None:
        if shaper_zeta != DEFAULT_SHAPER_ZETA:
            raise ValidationError("--shaper-zeta is the design damping of a shaper: give --shaper too")
        return
    if shaper not in SHAPERS:
        raise ValidationError(f"--shaper {shaper!r}: not one of {', '.join(SHAPERS)}")
    if tuning != 0.25 or zeta != 0.95:
        raise ValidationError(f"--shaper {shaper} is designed at f1 itself: --tuning and --zeta set the low-pass, "
                              "which it replaces; drop them")
    check_range("--shaper-zeta", shaper_zeta, *SHAPER_ZETA_RANGE, why="design damping ratio of the shaped mode")


def _variant(d: dict, crane: str | None, coeffs: Path, allow_mismatch: bool):
    from freqmap.variants import load_crane

    variant = load_crane(crane or d["crane"])
    if not allow_mismatch and not same_crane(d["crane"], variant.name):
        raise ValidationError(f"--crane {crane}: the coefficient file {coeffs} is for crane '{d['crane']}', not "
                              f"'{variant.name}'; use that crane's map (or --allow-crane-mismatch)")
    return variant


def _lateral_map(d: dict, df, coeffs: Path, log: Path) -> FrequencyMap | None:
    """The lateral map for a log with ``joystick_slew_v`` (None without that column); refused, naming the
    file's families, when the coefficient file has none."""
    if "joystick_slew_v" not in df.columns:
        return None
    have = families(d)
    if "lateral" not in have:
        raise ValidationError(f"{log}: column 'joystick_slew_v' needs a lateral map to filter the slew command on; "
                              f"{coeffs} has: {', '.join(have)} (a 3D model's coefficient file has vertical, lateral)")
    return FrequencyMap.from_dict(d, "lateral")


def _no_damping(damping: bool) -> None:
    if damping:
        raise ValidationError("--damping and --no-damping: give one of them")
    deprecated("--no-damping", "nothing (damping is off unless --damping)")


# filter's longer options (kept here so that register stays short)
MismatchOpt = Annotated[bool, typer.Option("--allow-crane-mismatch", help="Accept a coefficient file of another "
                                           "crane than --crane.")]
DampingOpt = Annotated[bool, typer.Option("--damping", help="Semi-active damping on the lift valve (eq. 3.58-3.61); "
                                          "off unless asked, as in Controller and simulate.")]
ShaperZetaOpt = Annotated[float, typer.Option("--shaper-zeta", help="Damping ratio of the lowest mode the shaper is "
                                              "designed for [-], 0 .. 0.3 (default: the TJ71F72 sweep's median, see "
                                              "freqmap.runtime.DEFAULT_SHAPER_ZETA).")]
EfficiencyOpt = Annotated[float, typer.Option("--efficiency", help="Lift-cylinder efficiency eta of the thesis's "
                                              "payload estimate, eq. 3.55-3.57 [-], in (0, 1] (with --estimator "
                                              "thesis).")]
EstimatorOpt = Annotated[Literal["motion", "thesis"], typer.Option("--estimator", help="Payload estimator: motion "
                                                                   "(holds in motion, issue 25) or thesis (eq. 3.54, "
                                                                   "Figure 4.9, eq. 4.1-4.2).")]
FullScaleOpt = Annotated[float, typer.Option("--damping-full-scale-v", help="Volts per unit of eq. 3.61's "
                                             "dimensionless damp signal [V] (the valve's full scale, 10 V; 1 reads "
                                             "it as volts).")]
BadSampleOpt = Annotated[Literal[BAD_SAMPLE_MODES], typer.Option("--on-bad-sample", help="refuse: stop at the first "
                                                                  "bad sample (naming row and column); hold: hold "
                                                                  "the last output and flag the row in "
                                                                  "bad_sample.")]


def register(app: typer.Typer) -> None:
    """Add `freqmap filter` to ``app``."""

    @app.command("filter")
    def filter_cmd(
        coeffs: Annotated[Path, typer.Argument(help="Coefficient file (freqmap fit / freqmap run).")],
        log: Annotated[Path, typer.Argument(help="Controller log CSV (format: README).")],
        output: Annotated[Path | None, typer.Option("-o", "--out", help="CSV to write (required).")] = None,
        crane: Annotated[str | None, typer.Option("--crane", help="Variant name or TOML; default: the "
                                                  "coefficient file's crane (must be the file's crane).")] = None,
        tuning: Annotated[float, typer.Option("--tuning", help="Low-pass frequency as a fraction of f1 [-] "
                                              "(not with --shaper).")] = 0.25,
        zeta: Annotated[float, typer.Option("--zeta", help="Low-pass damping ratio [-] (not with --shaper).")] = 0.95,
        shaper: Annotated[Literal[SHAPERS] | None, typer.Option(
            "--shaper", help="Input shaper instead of the low-pass, designed at f1 (freqmap tune recommends one). "
                             "The output's 'filter' column names the filter that ran ('shaper zvd', "
                             "'low-pass 25 %').")] = None,
        shaper_zeta: ShaperZetaOpt = DEFAULT_SHAPER_ZETA,
        damping: DampingOpt = False,
        damping_gain: Annotated[float, typer.Option("--damping-gain", help="Semi-active damping gain, eq. 3.61 "
                                                    "[-] (test drives: 1 and 2).")] = 1.0,
        damping_full_scale_v: FullScaleOpt = FULL_SCALE_V,
        efficiency: EfficiencyOpt = DEFAULT_EFFICIENCY,
        estimator: EstimatorOpt = "motion",
        valve_limit_v: Annotated[float, typer.Option("--valve-limit-v", help="Valve command range +/- [V]; "
                                                     "commands are clipped to it.")] = VALVE_LIMIT_V,
        on_bad_sample: BadSampleOpt = "refuse",
        allow_crane_mismatch: MismatchOpt = False,
        plot: Annotated[Path | None, typer.Option("--plot", help="PNG (or PDF, SVG) with commands, f1 and "
                                                  "mass.")] = None,
        pressure_unit: PressureUnit = "Pa",
        mass_unit: MassUnit = "kg",
        clamp: ClampFlag = False,
        as_json: JsonFlag = False,
        old_output: Annotated[Path | None, typer.Option("--output", hidden=True, help="Deprecated: -o/--out.")] = None,
        no_damping: Annotated[bool, typer.Option("--no-damping", hidden=True, help="Deprecated: damping is off "
                                                 "unless --damping.")] = False,
    ) -> None:
        """Run the command filter (low-pass or --shaper, payload estimate, --damping) over a log; write the commands."""
        output = aliased(output, old_output, "--output")
        if no_damping:  # the old spelling of the default
            _no_damping(damping)
        if output is None:
            raise ValidationError(f"freqmap filter: give the CSV to write with {OUT_NAME} FILE")
        if on_bad_sample not in BAD_SAMPLE_MODES:
            raise ValidationError(f"--on-bad-sample must be one of {', '.join(BAD_SAMPLE_MODES)}, got {on_bad_sample!r}")
        _check_filter(shaper, shaper_zeta, tuning, zeta)
        from freqmap.fit import load_coeffs

        d = load_coeffs(coeffs)
        warn_changed_variant(d, coeffs)
        variant = _variant(d, crane, coeffs, allow_crane_mismatch)
        if not allow_crane_mismatch:
            check_map_box(d, variant)
        _check_outputs(output, plot)
        df, h = read_log(log, on_bad_sample)
        df = check_log(df, variant, str(log), pressure_unit=pressure_unit, mass_unit=mass_unit, clamp=clamp)
        lateral = _lateral_map(d, df, coeffs, log)
        out = run_log(df, h, FrequencyMap.from_dict(d), variant, log=log, tuning=tuning, zeta=zeta,
                      damping=damping, damping_gain=damping_gain, damping_full_scale_v=damping_full_scale_v,
                      efficiency=efficiency, valve_limit_v=valve_limit_v, on_bad_sample=on_bad_sample,
                      allow_crane_mismatch=allow_crane_mismatch, shaper=shaper, shaper_zeta=shaper_zeta,
                      lateral_map=lateral, estimator=estimator)
        atomic_write_text(output, log_csv(out))
        if plot is not None:
            plot_log(df, out, plot)
        summary = {"output_path": str(output), "plot_path": None if plot is None else str(plot),
                   "samples": len(out["time_s"]), "sample_time_s": h, "crane": variant.name,
                   "filter": str(out["filter"][0]),
                   "f1_hz_range": [float(out["f1_hz"].min()), float(out["f1_hz"].max())],
                   "tip_mass_kg_range": [float(out["tip_mass_estimate_kg"].min()),
                                         float(out["tip_mass_estimate_kg"].max())],
                   **{f"{c}_samples": int(out[c].sum()) for c in _FLAGS}}
        if lateral is not None:
            summary |= {"f_lateral_hz_range": [float(out["f_lateral_hz"].min()), float(out["f_lateral_hz"].max())],
                        "lateral_clamped_samples": int(out["lateral_clamped"].sum())}
        emit(summary, as_json, lambda: print_record(f"freqmap filter: {log} -> {output}", summary))
