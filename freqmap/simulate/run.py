"""``freqmap simulate`` as a function: the controllers of a scenario in parallel, metrics, outputs.

Outputs in ``out/<crane>/simulate/<scenario>/`` (or ``out_dir``): ``timeseries.parquet`` (long format, one
row per controller and sample, a ``controller`` column), ``summary.json``, ``summary.md`` and the plots of
:mod:`freqmap.simulate.plots`. The summary holds no clock time, elapsed time or output path: a run is bit-reproducible.

Parallel runs: one controller per task on a :class:`concurrent.futures.ProcessPoolExecutor` with the sweep's
worker conventions (one BLAS thread, :data:`freqmap.sweep.WORKER_ENV`; Ctrl-C ignored in the workers and
handled by the parent, which terminates them; a worker ends with its parent; fork on Linux). Interrupted work: each finished controller's
series is kept in ``<out>/.runs/<controller>-<key>.npz`` (``key``: sha256 of the scenario and the map), so a
run started again after Ctrl-C or SIGKILL only simulates what is missing, with the same bits.
"""

from __future__ import annotations

import ctypes
import hashlib
import io
import json
import multiprocessing as mp
import os
import signal
import sys
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import replace
from pathlib import Path

import numpy as np
import pyarrow as pa

import freqmap
from freqmap._io import (
    atomic_write_bytes,
    atomic_write_json,
    atomic_write_table,
    atomic_write_text,
    to_jsonable,
)
from freqmap.errors import ValidationError
from freqmap.model import CraneModel, OperatingPoint, linearize_model, single_thread_blas
from freqmap.provenance import PARQUET_KEY
from freqmap.provenance import record as provenance_record
from freqmap.simulate.controllers import ControllerSpec
from freqmap.simulate.cycle import cycle_metrics
from freqmap.simulate.loop import RECORD_FIELDS, resolve_map, simulate_controller
from freqmap.simulate.metrics import command_stop_s, run_metrics
from freqmap.simulate.payload_plot import write_payload_plot
from freqmap.simulate.plots import write_cycle_plot, write_plots
from freqmap.simulate.scenario import Scenario
from freqmap.simulate.summary import controller_rows, render_markdown, thesis_comparison
from freqmap.sweep import WORKER_ENV, out_dir_lock, prepare_out_dir, safe_path_name
from freqmap.variants import crane_path

__all__ = ["MAX_STEPS_DEFAULT", "check_step_budget", "cycle_f1_hz", "cycle_verdict", "default_out_dir", "run_key",
           "run_scenario", "simulate_all"]

Progress = Callable[[str, int, int], None]


def default_out_dir(scn: Scenario) -> Path:
    """``out/<crane>/simulate/<scenario>`` below the current directory."""
    return Path("out") / safe_path_name(scn.crane_name) / "simulate" / safe_path_name(scn.name)


def run_key(scn: Scenario, coeffs: dict | None) -> str:
    """sha256 (16 hex digits) of what a controller's series depends on: the scenario and the map."""
    text = repr(replace(scn, path="", controllers=(), name="")) + json.dumps(coeffs, sort_keys=True) + freqmap.__version__
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:16]


def _worker_init() -> None:  # pragma: no cover - runs in worker processes
    """Ctrl-C is the parent's; the worker ends with its parent (Linux: PR_SET_PDEATHSIG, as the sweep's workers);
    one BLAS thread per worker (the environment acts on a fresh BLAS load)."""
    if sys.platform.startswith("linux"):
        try:
            ctypes.CDLL(None, use_errno=True).prctl(1, int(signal.SIGTERM), 0, 0, 0)  # 1 = PR_SET_PDEATHSIG
        except (OSError, AttributeError):  # no prctl: the pool's broken pipe still ends the worker
            pass
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    for k, v in WORKER_ENV.items():
        os.environ.setdefault(k, v)
    single_thread_blas().__enter__()  # never left: the worker's lifetime


def _task(scn: Scenario, spec: ControllerSpec, coeffs: dict | None) -> dict[str, np.ndarray]:
    return simulate_controller(scn, spec, coeffs)


def _cache_path(cache: Path | None, spec: ControllerSpec, key: str) -> Path | None:
    return None if cache is None else cache / f"{safe_path_name(spec.name)}-{key}.npz"


def _save(path: Path | None, cols: dict[str, np.ndarray]) -> None:
    if path is not None:
        buf = io.BytesIO()
        np.savez(buf, **cols)
        atomic_write_bytes(path, buf.getvalue())


def _load(path: Path | None, scn: Scenario | None = None) -> dict[str, np.ndarray] | None:
    """A cached controller's series, or None when there is none or it is torn, poisoned or of another run.

    Checked, not trusted: every record field present as a 1-D float array of the run's length (duration /
    sample time + 1 samples), time on the run's sample grid; anything else is simulated again.
    """
    if path is None or not path.is_file():
        return None
    try:
        with np.load(path, allow_pickle=False) as z:
            cols = {k: z[k] for k in z.files}
    except Exception:  # noqa: BLE001 - truncated zip, bad CRC, pickled objects, foreign bytes: simulate again
        return None
    if scn is not None and not _plausible(cols, scn):
        return None
    return cols


def _plausible(cols: dict[str, np.ndarray], scn: Scenario) -> bool:
    n = int(round(scn.duration_s / scn.sample_time_s)) + 1
    if not set(RECORD_FIELDS) <= set(cols) or "f1_model_hz" not in cols:
        return False
    if any(cols[f].ndim != 1 or cols[f].dtype.kind != "f" or len(cols[f]) != n for f in RECORD_FIELDS):
        return False
    t = cols["time_s"]
    return bool(np.allclose(t, np.arange(n) * scn.sample_time_s, rtol=0.0, atol=1e-9)
                and cols["f1_model_hz"].shape == (1,) and np.isfinite(cols["f1_model_hz"]).all())


def _start_method() -> str:
    return "fork" if sys.platform.startswith("linux") and "fork" in mp.get_all_start_methods() else "spawn"


def simulate_all(scn: Scenario, coeffs: dict | None, workers: int = 1, cache: Path | None = None,
                 progress: Progress | None = None) -> dict[str, dict[str, np.ndarray]]:
    """Every controller of ``scn`` (``workers`` processes; cached series reused); name -> series."""
    key = run_key(scn, coeffs)
    if cache is not None:
        cache.mkdir(parents=True, exist_ok=True)
    out: dict[str, dict[str, np.ndarray]] = {}
    todo = []
    for spec in scn.controllers:
        path = _cache_path(cache, spec, key)
        got = _load(path, scn)
        if got is not None:
            out[spec.name] = got
        else:
            if path is not None and path.is_file():  # torn or poisoned: rebuilt, and said so
                path.unlink(missing_ok=True)
                if progress:
                    progress(f"cache {path.name} was torn or foreign; simulating {spec.name} again", len(out),
                             len(scn.controllers))
            todo.append(spec)
    n_total, done = len(scn.controllers), len(out)
    if progress and out:
        progress(f"reused {len(out)} finished controllers from {cache}", done, n_total)
    if workers <= 1 or len(todo) <= 1:
        for spec in todo:
            out[spec.name] = cols = _task(scn, spec, coeffs)
            _save(_cache_path(cache, spec, key), cols)
            done += 1
            if progress:
                progress(spec.name, done, n_total)
    else:
        pool = ProcessPoolExecutor(max_workers=min(workers, len(todo)), mp_context=mp.get_context(_start_method()),
                                   initializer=_worker_init)
        try:
            pending = {pool.submit(_task, scn, spec, coeffs): spec for spec in todo}
            while pending:
                fin, _ = wait(pending, return_when=FIRST_COMPLETED)
                for fut in fin:
                    spec = pending.pop(fut)
                    out[spec.name] = cols = fut.result()
                    _save(_cache_path(cache, spec, key), cols)
                    done += 1
                    if progress:
                        progress(spec.name, done, n_total)
        except BaseException:
            # Ctrl-C or a failed controller: the workers ignore SIGINT and would finish their runs first
            for p in list(getattr(pool, "_processes", {}).values()):
                p.terminate()
            pool.shutdown(wait=True, cancel_futures=True)
            raise
        pool.shutdown(wait=True)
    return {spec.name: out[spec.name] for spec in scn.controllers}


def _timeseries_table(series: dict[str, dict[str, np.ndarray]]) -> pa.Table:
    names = list(series)
    n = [len(series[c]["time_s"]) for c in names]
    cols = {"controller": pa.array(np.repeat(np.array(names, dtype=object), n).tolist(), pa.string())}
    for f in RECORD_FIELDS:
        cols[f] = pa.array(np.concatenate([series[c][f] for c in names]))
    return pa.table(cols)


def _scenario_doc(scn: Scenario, h_int: float) -> dict:
    p = scn.point
    return {"name": scn.name, "path": scn.path, "crane": scn.crane_name,
            "pose": {"lift_stroke_m": p.lift_stroke_m, "jib_stroke_m": p.jib_stroke_m, "extension_m": p.extension_m,
                     "tip_mass_kg": p.tip_mass_kg},
            "command": scn.command.source, "duration_s": scn.duration_s, "sample_time_s": scn.sample_time_s,
            "integration_step_s": h_int, "spectral_radius": scn.integration.spectral_radius,
            "controller_settings": dict(vars(scn.settings)), "controllers": [s.name for s in scn.controllers]}


#: Most integration steps one ``simulate`` run takes, over all its controllers, unless asked for more
#: (``max_steps``, ``freqmap simulate --max-steps``). The time-domain crane runs about 1.1e4 steps per CPU-second
#: (issue 28: 5 controllers x 600 s at 1e-4 s = 3e7 steps, about 45 CPU-minutes), so 1e6 steps is about 1.5
#: CPU-minutes; the shipped scenarios take 1.5e4 to 2e5.
MAX_STEPS_DEFAULT = 1_000_000


def check_step_budget(scn: Scenario, max_steps: int = MAX_STEPS_DEFAULT) -> int:
    """The number of integration steps ``scn`` takes; ValidationError above ``max_steps``, before any work."""
    per = int(round(scn.duration_s / scn.integration.step_s))
    n = per * len(scn.controllers)
    if n > max_steps:
        raise ValidationError(
            f"{scn.name}: {n} integration steps ({len(scn.controllers)} controller(s) x {scn.duration_s:g} s / "
            f"{scn.integration.step_s:g} s) exceed the budget of {max_steps} steps (about {n / 1.1e4 / 60:.0f} "
            f"CPU-minutes at ~1.1e4 steps/s); ask for it with --max-steps {n}, or shorten --duration, use fewer "
            "controllers or a longer integration.step_s")
    return n


def cycle_f1_hz(scn: Scenario) -> dict:
    """f1 [Hz] of the linearised model at the start and at every waypoint of a cycle (the tip mass there)."""
    crane, c, p = scn.crane(), scn.cycle, scn.point
    masses = c.masses_kg(p.tip_mass_kg)
    pts = [("start", p.lift_stroke_m, p.jib_stroke_m, p.tip_mass_kg)]
    pts += [(w.name, w.lift_stroke_m, w.jib_stroke_m, m) for w, m in zip(c.waypoints, masses, strict=True)]
    f1 = []
    for name, x, y, m in pts:
        pt = OperatingPoint(x, y, p.extension_m, m)
        f1.append({"waypoint": name, "lift_stroke_m": x, "jib_stroke_m": y, "tip_mass_kg": m,
                   "f1_hz": float(linearize_model(CraneModel(crane, point=pt), n_modes=1).f1_hz)})
    return {"waypoints": [vars(w) for w in c.waypoints], "f1_along_cycle": f1,
            "f1_min_hz": min(r["f1_hz"] for r in f1),
            "end_criterion": f"grapple within {c.position_tolerance_m:g} m of the last waypoint and its sway (half "
                             f"peak-to-peak over {c.sway_window_s:g} s) below {c.sway_threshold_m:g} m"}


def cycle_verdict(rows: list[dict], baseline: str) -> dict:
    """Cycle time and sway of each controller against the baseline's, and the fastest one with no more sway."""
    by = {r["controller"]: r for r in rows}
    base = by.get(baseline)
    out: dict = {"baseline": baseline}
    if base is None or not base["cycle_done"]:
        out["fastest_without_more_sway"] = None
        return out
    for r in rows:
        r["cycle_time_ratio"] = r["cycle_time_s"] / base["cycle_time_s"] if r["cycle_done"] else float("nan")
        r["sway_rms_ratio"] = r["sway_rms_m"] / base["sway_rms_m"] if base["sway_rms_m"] > 0 else float("nan")
    ok = [r for r in rows if r["cycle_done"] and r["sway_rms_m"] <= base["sway_rms_m"]]
    best = min(ok, key=lambda r: r["cycle_time_s"]) if ok else None
    out["fastest_without_more_sway"] = None if best is None else {
        "controller": best["controller"], "cycle_time_s": best["cycle_time_s"],
        "cycle_time_ratio": best["cycle_time_ratio"], "sway_rms_ratio": best["sway_rms_ratio"]}
    return out


def run_scenario(scn: Scenario, out_dir: str | Path | None = None, workers: int = 1,
                 progress: Progress | None = None, plots: bool = True, max_steps: int = MAX_STEPS_DEFAULT) -> dict:
    """Simulate every controller of ``scn``, write the outputs, return the summary document.

    The step budget (:func:`check_step_budget`) is checked, the output folder created and checked, and the map
    resolved, before any simulation starts.
    """
    check_step_budget(scn, max_steps)
    crane = scn.crane()
    coeffs, map_info = resolve_map(scn, crane)
    out = prepare_out_dir(out_dir if out_dir is not None else default_out_dir(scn))
    with out_dir_lock(out):
        series = simulate_all(scn, coeffs, workers, out / ".runs", progress)
        full_scale = float(crane.valves.command_range_v[1])
        metrics = {n: run_metrics(s, full_scale, float(s["f1_model_hz"][0])) for n, s in series.items()}
        cycle_doc = None
        if scn.cycle is not None:
            cycle_doc = cycle_f1_hz(scn)
            for n, s in series.items():
                metrics[n].update(cycle_metrics(s, cycle_doc["f1_min_hz"]))
        rows = controller_rows(scn.controllers, metrics, scn.baseline)
        for r in rows:
            r["f1_model_at_stop_hz"] = float(series[r["controller"]]["f1_model_hz"][0])
        if cycle_doc is not None:
            cycle_doc.update(cycle_verdict(rows, scn.baseline))
        first = next(iter(series.values()))
        _start, stop = command_stop_s(first["time_s"], first["joystick_lift_v"], first["joystick_jib_v"])
        # the provenance (with the time and command line) in provenance.json and the Parquet metadata: summary.json
        # stays a function of the inputs, bit for bit
        prov = provenance_record({"scenario": scn.path or None, "variant": crane_path(scn.crane_ref),
                                  "map": map_info.get("path")})
        doc = {"freqmap_version": freqmap.__version__, "scenario": _scenario_doc(scn, scn.integration.step_s),
               "map": map_info, "baseline": scn.baseline,
               "f1_model_start_hz": float(linearize_model(CraneModel(crane, point=scn.point), n_modes=1).f1_hz),
               "window_after_stop_s": float(first["time_s"][-1] - stop),
               "controllers": rows, "thesis": thesis_comparison(rows)}
        if cycle_doc is not None:
            doc["cycle"] = cycle_doc
        labels = {s.name: s.label for s in scn.controllers}
        doc["plots"] = (write_plots(series, labels, out, f"{scn.crane_name}: {scn.name}", stop) if plots else [])
        if plots and cycle_doc is not None:
            doc["plots"].append(write_cycle_plot(series, labels, out, f"{scn.crane_name}: {scn.name}",
                                                 cycle_doc["f1_min_hz"]))
        if plots:
            doc["plots"] += write_payload_plot(series, labels, out, f"{scn.crane_name}: {scn.name}", stop)
        doc = to_jsonable(doc)
        atomic_write_table(_timeseries_table(series), out / "timeseries.parquet",
                           {"freqmap_version": freqmap.__version__, "scenario": scn.name, "crane": scn.crane_name,
                            PARQUET_KEY: json.dumps(prov)})
        atomic_write_json(out / "provenance.json", {"provenance": prov})
        atomic_write_json(out / "summary.json", doc)
        atomic_write_text(out / "summary.md", render_markdown(doc))
    doc["out_dir"] = str(out.absolute())  # not in summary.json: the file is the same wherever the run writes it
    return doc
