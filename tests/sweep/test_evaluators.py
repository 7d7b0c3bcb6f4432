"""Evaluators: failed points kept with their error, configuration errors abort, the Exudyn evaluator's
options and reset, and the evaluator strings (registry names, old ``module:factory`` paths)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from _sweep_cases import VOLATILE, small_doc, table

import freqmap.calibration
from freqmap.errors import ValidationError
from freqmap.sweep import parse_spec, run_sweep
from freqmap.sweep.evaluators import (
    EVALUATORS,
    MOVED_EVALUATORS,
    make_analytic_evaluator,
    make_exudyn_evaluator,
    resolve_factory,
)
from freqmap.sweep.store import grid_hash


def test_failed_points_are_kept_with_their_error(tmp_path):
    spec = parse_spec(small_doc(model={"fidelity": {"fail_point_ids": [3, 17, 40], "fail_above_lift_stroke_m": 0.6}}))
    r = run_sweep(spec, out_dir=tmp_path, workers=1)
    t = table(r.eigendata_path)
    failed = t[t["status"] == "failed"]
    expect = set(t.index[(t["lift_stroke_m"] > 0.6)]) | {3, 17, 40}
    assert set(failed["point_id"]) == expect
    assert failed["error"].str.contains("forced failure").all()
    assert failed["f1_hz"].isna().all()
    assert r.summary["failed"] == len(expect)
    assert {f["point_id"] for f in r.summary["failed_points"]} == expect
    # the point after a failure in the same chunk is still evaluated (and identical to a clean run)
    clean = table(run_sweep(parse_spec(small_doc()), out_dir=tmp_path / "clean", workers=1).eigendata_path)
    ok = t["status"] == "ok"
    assert np.array_equal(t.loc[ok, "f1_hz"].to_numpy(), clean.loc[ok, "f1_hz"].to_numpy())


def test_evaluator_that_cannot_be_built_aborts_with_a_clear_error(tmp_path):
    spec = parse_spec(small_doc(model={"fidelity": {"no_such_option": 1}}))
    with pytest.raises(ValidationError, match="no_such_option"):
        run_sweep(spec, out_dir=tmp_path, workers=1)


def test_exudyn_evaluator_undamped_option_and_reset_equal_fresh_model():
    """fidelity.damped = false skips the damping ratios (zeros) and nothing else; a reset model gives the
    numbers of a new evaluator exactly; unknown keys still name the allowed ones."""
    pts = [{"point_id": i, "lift_stroke_m": x, "jib_stroke_m": y, "extension_m": 0.0, "tip_mass_kg": m}
           for i, (x, y, m) in enumerate([(0.33, 0.417, 400.0), (0.49, 0.59, 0.0), (0.185, 0.134, 800.0)])]
    ev = make_exudyn_evaluator("tj71f72", {}, 4)
    ev_u = make_exudyn_evaluator("tj71f72", {"damped": False}, 4)
    first = [ev(p, i == 0) for i, p in enumerate(pts)]
    again = ev(pts[0], True)  # reset at a chunk start: same as the very first evaluation
    assert again == first[0]
    fresh = make_exudyn_evaluator("tj71f72", {}, 4)(pts[2], True)
    assert fresh == first[2]
    for p, r in zip(pts, first, strict=True):
        u = ev_u(p, False)
        assert u["frequencies_hz"] == r["frequencies_hz"] and u["mode_label"] == r["mode_label"]
        assert all(z == 0.0 for z in u["damping_ratios"]) and any(z > 0 for z in r["damping_ratios"])
    with pytest.raises(ValidationError, match="damped"):
        make_exudyn_evaluator("tj71f72", {"dampd": True}, 4)
    with pytest.raises(ValidationError, match="true or false"):
        make_exudyn_evaluator("tj71f72", {"damped": "yes"}, 4)


def test_registry_strings_are_the_package_paths():
    assert EVALUATORS == {"analytic": "freqmap.sweep:make_analytic_evaluator",
                          "exudyn": "freqmap.sweep:make_exudyn_evaluator"}
    assert resolve_factory("analytic") is resolve_factory(EVALUATORS["analytic"]) is make_analytic_evaluator
    assert resolve_factory("exudyn") is make_exudyn_evaluator


@pytest.mark.parametrize("old", sorted(MOVED_EVALUATORS))
def test_old_evaluator_strings_resolve_to_the_moved_factories(old):
    mod, _, name = MOVED_EVALUATORS[old].partition(":")
    new = {"freqmap.sweep": {"make_analytic_evaluator": make_analytic_evaluator,
                             "make_exudyn_evaluator": make_exudyn_evaluator},
           "freqmap.calibration": {"make_calibration_evaluator": getattr(freqmap.calibration,
                                                                         "make_calibration_evaluator", None)}}
    assert new[mod][name] is not None, f"{mod} does not export {name}"
    assert resolve_factory(old) is new[mod][name]


def test_an_old_evaluator_string_in_a_spec_sweeps_like_the_registry_name(tmp_path):
    """Same table; the grid hash covers the string as written, so a run started with the old string resumes
    with it (and is not mixed with chunks of the registry name)."""
    old = parse_spec(small_doc(model={"evaluator": "freqmap.sweep.run:make_analytic_evaluator"}))
    new = parse_spec(small_doc())
    a = table(run_sweep(old, out_dir=tmp_path / "old", workers=1).eigendata_path)
    b = table(run_sweep(new, out_dir=tmp_path / "new", workers=1).eigendata_path)
    pd.testing.assert_frame_equal(a.drop(columns=VOLATILE), b.drop(columns=VOLATILE))
    assert grid_hash(old) != grid_hash(new)


def test_an_evaluator_string_that_does_not_import_names_the_allowed_values():
    with pytest.raises(ValidationError, match=r"freqmap\.nowhere:factory.*analytic.*exudyn"):
        resolve_factory("freqmap.nowhere:factory")
    with pytest.raises(ValidationError, match="no_such_factory"):
        resolve_factory("freqmap.sweep:no_such_factory")
