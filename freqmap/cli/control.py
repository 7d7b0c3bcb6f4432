"""`freqmap filter`: run the per-sample controller over a logged CSV and write the filtered commands."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import numpy as np
import typer

from freqmap.cli._common import JsonFlag, emit, print_record
from freqmap.errors import ValidationError

__all__ = ["OPTIONAL", "REQUIRED", "plot_log", "read_log", "register", "run_log"]

#: Columns of a controller log. ``tip_mass_kg`` may replace the two pressures (bypasses the estimator).
REQUIRED = ("time_s", "joystick_lift_v", "lift_stroke_m", "jib_stroke_m")
OPTIONAL = ("joystick_jib_v", "extension_m", "lift_pressure_a_pa", "lift_pressure_b_pa", "tip_mass_kg")


def read_log(path: Path):
    """Read and validate a controller log CSV (see README, 'Controller log format').

    Returns
    -------
    pandas.DataFrame, float
        The log and its sample time [s].
    """
    import pandas as pd

    try:
        df = pd.read_csv(path)
    except FileNotFoundError:
        raise ValidationError(f"log file '{path}' does not exist") from None
    except Exception as exc:  # pandas parser errors
        raise ValidationError(f"{path}: not a readable CSV: {exc}") from None
    missing = [c for c in REQUIRED if c not in df.columns]
    if missing:
        raise ValidationError(f"{path}: missing column(s) {missing}; required {list(REQUIRED)}, optional "
                              f"{list(OPTIONAL)}")
    has_p = {"lift_pressure_a_pa", "lift_pressure_b_pa"} <= set(df.columns)
    if not has_p and "tip_mass_kg" not in df.columns:
        raise ValidationError(f"{path}: needs lift_pressure_a_pa and lift_pressure_b_pa (for the payload "
                              "estimate) or tip_mass_kg")
    used = [c for c in (*REQUIRED, *OPTIONAL) if c in df.columns]
    for c in used:
        col = pd.to_numeric(df[c], errors="coerce").to_numpy(dtype=float)
        bad = ~np.isfinite(col)
        if bad.any():
            i = int(np.argmax(bad))
            raise ValidationError(f"{path}: column '{c}' row {i + 2} = {df[c].iloc[i]!r}: expected a finite number")
        df[c] = col
    t = df["time_s"].to_numpy()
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
    return df, h


def run_log(df, h: float, coeffs: Path, crane, tuning: float, zeta: float, damping: bool,
            damping_gain: float):
    """Run :class:`freqmap.runtime.controller.Controller` over a validated log; returns the output DataFrame."""
    import pandas as pd

    from freqmap.runtime import Controller

    ctl = Controller(coeffs, crane, h, tuning=tuning, zeta=zeta, damping=damping, damping_gain=damping_gain)
    n = len(df)
    cols = ("lift_valve_v", "jib_valve_v", "tip_mass_kg", "f1_hz", "omega_rad_s", "damping_v")
    res = {c: np.empty(n) for c in cols}
    res["clamped"] = np.zeros(n, dtype=bool)
    res["holding"] = np.zeros(n, dtype=bool)
    get = lambda c, d: df[c].to_numpy() if c in df.columns else np.full(n, d)  # noqa: E731
    jl, jj = get("joystick_lift_v", 0.0), get("joystick_jib_v", 0.0)
    x, y, s = get("lift_stroke_m", 0.0), get("jib_stroke_m", 0.0), get("extension_m", 0.0)
    pa, pb = get("lift_pressure_a_pa", np.nan), get("lift_pressure_b_pa", np.nan)
    mk = df["tip_mass_kg"].to_numpy() if "tip_mass_kg" in df.columns else None
    for i in range(n):
        o = ctl.step(jl[i], jj[i], x[i], y[i], s[i], pa[i], pb[i], None if mk is None else mk[i])
        for c in cols:
            res[c][i] = getattr(o, c)
        res["clamped"][i] = o.clamped
        res["holding"][i] = o.holding
    out = pd.DataFrame({"time_s": df["time_s"].to_numpy()})
    for c in cols:
        out["tip_mass_estimate_kg" if c == "tip_mass_kg" else c] = res[c]
    out["clamped"] = res["clamped"]
    out["holding"] = res["holding"]
    return out


def plot_log(df, out, path: Path) -> None:
    """Joystick vs. valve commands, f1 and filter frequency, tip mass: three panels over time."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = df["time_s"].to_numpy()
    fig, ax = plt.subplots(3, 1, figsize=(9, 8), sharex=True)
    ax[0].plot(t, df["joystick_lift_v"], label="joystick lift")
    ax[0].plot(t, out["lift_valve_v"], label="lift valve (filtered + damping)")
    if "joystick_jib_v" in df.columns:
        ax[0].plot(t, df["joystick_jib_v"], "--", label="joystick jib")
        ax[0].plot(t, out["jib_valve_v"], label="jib valve (filtered)")
    ax[0].set_ylabel("command [V]")
    ax[0].legend(loc="best", fontsize=8)
    ax[1].plot(t, out["f1_hz"], label="f1 from the map")
    ax[1].plot(t, out["omega_rad_s"] / (2 * np.pi), label="filter frequency")
    ax[1].set_ylabel("frequency [Hz]")
    ax[1].legend(loc="best", fontsize=8)
    ax[2].plot(t, out["tip_mass_estimate_kg"], label="tip mass used")
    if "tip_mass_kg" in df.columns:
        ax[2].plot(t, df["tip_mass_kg"], "--", label="tip mass in log")
    ax[2].set_ylabel("tip mass [kg]")
    ax[2].set_xlabel("time [s]")
    ax[2].legend(loc="best", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def register(app: typer.Typer) -> None:
    """Add `freqmap filter` to ``app``."""

    @app.command("filter")
    def filter_cmd(
        coeffs: Annotated[Path, typer.Argument(help="Coefficient file (freqmap fit / freqmap run).")],
        log: Annotated[Path, typer.Argument(help="Controller log CSV (format: README).")],
        output: Annotated[Path, typer.Option("-o", "--output", help="CSV to write.")],
        crane: Annotated[str | None, typer.Option("--crane", help="Variant name or TOML; default: the "
                                                  "coefficient file's crane.")] = None,
        tuning: Annotated[float, typer.Option("--tuning", help="Filter frequency as a fraction of f1 [-].")] = 0.25,
        zeta: Annotated[float, typer.Option("--zeta", help="Filter damping ratio [-].")] = 0.95,
        no_damping: Annotated[bool, typer.Option("--no-damping", help="Disable semi-active damping.")] = False,
        damping_gain: Annotated[float, typer.Option("--damping-gain", help="Semi-active damping gain, eq. 3.61 "
                                                    "[-] (test drives: 1 and 2).")] = 1.0,
        plot: Annotated[Path | None, typer.Option("--plot", help="PNG with commands, f1 and mass.")] = None,
        as_json: JsonFlag = False,
    ) -> None:
        """Run the adaptive filter (with payload estimate and damping) over a log; write the commands."""
        from freqmap.fit import load_coeffs
        from freqmap.variants import load_crane

        d = load_coeffs(coeffs)
        variant = load_crane(crane or d["crane"])
        df, h = read_log(log)
        out = run_log(df, h, coeffs, variant, tuning, zeta, not no_damping, damping_gain)
        out.to_csv(output, index=False)
        if plot is not None:
            plot_log(df, out, plot)
        summary = {"output_path": str(output), "plot_path": None if plot is None else str(plot),
                   "samples": len(out), "sample_time_s": h, "crane": variant.name,
                   "f1_hz_range": [float(out["f1_hz"].min()), float(out["f1_hz"].max())],
                   "tip_mass_kg_range": [float(out["tip_mass_estimate_kg"].min()),
                                         float(out["tip_mass_estimate_kg"].max())],
                   "clamped_samples": int(out["clamped"].sum()), "holding_samples": int(out["holding"].sum())}
        emit(summary, as_json, lambda: print_record(f"freqmap filter: {log} -> {output}", summary))
