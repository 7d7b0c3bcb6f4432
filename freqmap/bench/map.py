"""``freqmap bench map``: per crane, the model runs a map needs to reach the issue-24 targets off the grid.

For each shipped planar pipeline: the grid sweep, the held-out set, then refinement batches (the pipeline's
own: committee spread, :func:`freqmap.fit.refine.propose_points`) one by one; after the grid and after every
batch the map is fitted (basis chosen by CV) and checked on the held-out set. Printed: the model runs of the
grid, of the held-out set and of the refinement until the held-out error met RMS <= 1 %, p95 <= 2 % and
max <= 4 % (or the budget, twice the grid's runs in all, ran out), and the error reached. The held-out set
decides only when the benchmark stops counting, never what the pipeline samples.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np

from freqmap import pipeline as P
from freqmap.fit import read_eigendata
from freqmap.fit.heldout import heldout_validation
from freqmap.sweep import run_sweep
from freqmap.sweep.holdout import holdout_spec
from freqmap.sweep.refine import batch_spec, candidate_pool
from freqmap.variants import load_crane

__all__ = ["TARGETS_PCT", "bench_map"]

#: The vertical map's targets off the grid [%] (issue 24).
TARGETS_PCT = {"rms_pct": 1.0, "p95_abs_pct": 2.0, "max_abs_pct": 4.0}


def _met(errors: dict) -> bool:
    return all(errors[k] <= v for k, v in TARGETS_PCT.items())


def bench_map(pipelines: list[str], workers: int = 2, batch_points: int = 32) -> list[dict]:
    """One row per pipeline: model runs (grid, held-out, refinement needed, total, limit) and the error reached.

    Parameters
    ----------
    pipelines : list of str
        Shipped pipeline names or spec paths (planar).
    workers : int
        Sweep workers.
    batch_points : int
        Points per refinement batch.
    """
    rows = []
    for name in pipelines:
        spec = P.load_spec(name)
        t0 = time.perf_counter()
        with tempfile.TemporaryDirectory(prefix="freqmap-bench-map-") as tmp:
            out = Path(tmp)
            sw = run_sweep(spec, out_dir=out, workers=workers)
            hs = holdout_spec(spec, out)
            ho = run_sweep(hs, out_dir=hs.out_dir, workers=workers)
            ho_table = read_eigendata(ho.eigendata_path)
            grid_runs, ho_runs = P._runs(sw.summary), P._runs(ho.summary)
            budget = max(0, grid_runs - ho_runs)
            crane = load_crane(spec.crane_ref)
            pool, paths, spent = candidate_pool(spec), [], 0
            free = np.ones(len(pool), bool)
            while True:
                coeffs, _, table = P.fit_eigendata(spec, sw.eigendata_path, extra_paths=paths)
                err = heldout_validation(coeffs, ho_table)["errors"]
                if _met(err) or spent >= budget:
                    break
                _, sel, _ = P._fit_family(spec, table, crane, "vertical")
                box, cols = P._refine_inputs(spec, table, crane)
                idx = np.flatnonzero(free)[P.propose_points(sel, box, cols, pool[free], min(batch_points, budget - spent),
                                                            float(spec.fit.get("mass_offset_kg") or 250.0))]
                free[idx] = False
                bs = batch_spec(spec, out, len(paths), pool[idx])
                r = run_sweep(bs, out_dir=bs.out_dir, workers=workers)
                paths.append(r.eigendata_path)
                spent += P._runs(r.summary)
        rows.append({"pipeline": name, "crane": spec.crane_name, "grid_runs": grid_runs, "holdout_runs": ho_runs,
                     "refine_runs_needed": spent, "total_runs": grid_runs + ho_runs + spent,
                     "limit_runs": 2 * grid_runs, "met": _met(err), "basis": coeffs["maps"]["vertical"].get(
                         "polynomial", {}).get("name", "thesis"),
                     "heldout_rms_pct": err["rms_pct"], "heldout_p95_pct": err["p95_abs_pct"],
                     "heldout_max_pct": err["max_abs_pct"], "elapsed_s": time.perf_counter() - t0})
    return rows
