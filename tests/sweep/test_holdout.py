"""Point lists through the sweep (held-out set, refinement batches) and the [holdout] / [refine] spec tables."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from freqmap.errors import ValidationError
from freqmap.sweep import parse_spec, run_sweep
from freqmap.sweep.grid import PointList, grid_points
from freqmap.sweep.holdout import holdout_spec, sobol_workspace_points
from freqmap.sweep.refine import batch_spec, candidate_pool, refine_budget


def _doc(**extra):
    return {"crane": "tj71f72", "model": {"evaluator": "analytic", "n_modes": 2},
            "grid": {"extension_m": [0.0, 1.25]}, **extra}


def test_point_list_ids_and_values():
    pl = PointList((0.2, 0.3, 0.4), (0.2, 0.5, 0.6), (0.0, 1.0, 0.0), (10.0, 20.0, 30.0))
    pts = grid_points(pl, 1, 10)
    assert pts["point_id"].tolist() == [1, 2] and pts["jib_stroke_m"].tolist() == [0.5, 0.6]
    assert pl.n_points == 3 and pl.to_dict()["kind"] == "points"
    with pytest.raises(ValueError, match="differ in length"):
        PointList((0.2,), (0.2, 0.3), (0.0,), (1.0,))


def test_heldout_sweep_is_resumable_and_identical(tmp_path):
    spec = parse_spec(_doc(holdout={"points": 40, "seed": 3}))
    hs = holdout_spec(spec, tmp_path)
    assert hs.grid.n_points == 40 and hs.out_dir == str(tmp_path / "holdout")
    full = run_sweep(hs, out_dir=hs.out_dir, workers=1)
    part = hs.replace(out_dir=str(tmp_path / "b"))
    run_sweep(part, out_dir=part.out_dir, workers=1, max_chunks=1)
    resumed = run_sweep(part, out_dir=part.out_dir, workers=1, resume=True)
    assert resumed.summary["resumed_chunks"] == 1
    a, b = (pd.read_parquet(r.eigendata_path).drop(columns="elapsed_s") for r in (full, resumed))
    pd.testing.assert_frame_equal(a, b)
    assert (a["status"] == "ok").all() and a["mode_flag"].eq("").all()  # no neighbour tracking on a point list
    again = run_sweep(hs, out_dir=hs.out_dir, workers=1, resume=True)
    assert again.summary["note"] == "already complete; nothing to do"


def test_sobol_points_are_seeded_and_the_seeds_differ():
    spec = parse_spec(_doc())
    a, b = sobol_workspace_points(spec, 64, 24), sobol_workspace_points(spec, 64, 24)
    assert a == b and a != sobol_workspace_points(spec, 64, 25)
    pool = candidate_pool(spec.replace(refine={**spec.refine, "seed": 25}))
    assert not set(np.round(pool[:, 0], 12)) & set(np.round(a.lift_stroke_m, 12))


def test_refine_budget_and_batches(tmp_path):
    spec = parse_spec(_doc(holdout={"points": 100}))
    assert refine_budget(spec, 260) == 160
    assert refine_budget(spec.replace(refine={**spec.refine, "max_model_runs": 20}), 260) == 20
    bs = batch_spec(spec, tmp_path, 2, np.array([[0.3, 0.4, 100.0, 0.0], [0.5, 0.2, 300.0, 0.7]]))
    assert bs.out_dir.endswith("refine/batch-002") and bs.grid.tip_mass_kg == (100.0, 300.0)
    assert bs.grid.extension_m == (0.0, 0.7)


@pytest.mark.parametrize("section, value, field", [
    ("holdout", {"points": -1}, "holdout.points"),
    ("holdout", {"seed": 1.5}, "holdout.seed"),
    ("holdout", {"size": 3}, "holdout.size"),
    ("refine", {"enabled": "yes"}, "refine.enabled"),
    ("refine", {"target_rms_pct": 0.0}, "refine.target_rms_pct"),
    ("refine", {"batch_points": 0}, "refine.batch_points"),
])
def test_bad_tables_name_the_field(section, value, field):
    with pytest.raises(ValidationError, match=field.replace(".", r"\.")):
        parse_spec(_doc(**{section: value}))
