"""3D sweeps (``model.dimension = "3d"``): both mode families in the eigendata, each tracked on its own, resume,
the spec's checks, and the Exudyn 3D evaluator against ``linearize_3d`` and the planar model."""

from __future__ import annotations

import math

import numpy as np
import pytest
from _sweep_cases import VOLATILE, small_doc, table

from freqmap.errors import ValidationError
from freqmap.model import linearize, linearize_3d
from freqmap.sweep import grid_hash, parse_spec, run_sweep
from freqmap.sweep.spatial_evaluator import SpatialEvaluator
from freqmap.variants import load_crane


def doc_3d(**over):
    return small_doc(model={"dimension": "3d", **over.pop("model", {})}, **over)


def test_planar_spec_hash_is_unchanged_by_the_new_keys():
    """A planar spec that spells out the defaults hashes as one that does not (running sweeps keep resuming)."""
    a = parse_spec(small_doc())
    b = parse_spec(small_doc(model={"dimension": "planar", "slew_angle_deg": 0.0}))
    assert a.families == ("vertical",) and a.evaluator_options == a.fidelity
    assert grid_hash(a) == grid_hash(b)
    c = parse_spec(doc_3d())
    assert c.families == ("vertical", "lateral") and grid_hash(c) != grid_hash(a)
    assert grid_hash(parse_spec(doc_3d(model={"slew_angle_deg": 30.0}))) != grid_hash(c)


@pytest.mark.parametrize("model, match", [
    ({"dimension": "2d"}, r"model.dimension' = '2d': allowed values are \['3d', 'planar'\]"),
    ({"slew_angle_deg": 10.0}, "the planar model has no slew"),
    ({"dimension": "3d", "slew_angle_deg": 95.0}, r"outside tj71f72's slew range \[-80, 80\] deg"),
    ({"dimension": "3d", "slew_angle_deg": "x"}, "expected a finite number"),
    ({"fidelity": {"dimension": "3d"}}, "set it as model.dimension"),
])
def test_spec_refuses_bad_dimension_settings(model, match):
    with pytest.raises(ValidationError, match=match):
        parse_spec(small_doc(model=model))


def _lateral_hz(x, y, s, m, xr, yr, psi_deg=0.0, k_slew=9.5e5):
    """The analytic evaluator's rigid-boom slew mode written out again: sqrt(k / (J0 + (M + m) r^2)) / 2 pi."""
    r = 3.0 + 2.0 * (x - xr[0]) / (xr[1] - xr[0]) + 1.5 * (y - yr[0]) / (yr[1] - yr[0]) + s
    k = k_slew * (1.0 + 0.5 * (psi_deg / 80.0) ** 2)
    return math.sqrt(k / (2.0e4 + (215.0 + m) * r * r)) / (2.0 * math.pi)


def test_3d_sweep_writes_both_families(tmp_path):
    spec = parse_spec(doc_3d(model={"slew_angle_deg": 40.0, "fidelity": {"k_slew_n_m_rad": 3.0e6}}))
    r = run_sweep(spec, out_dir=tmp_path, workers=1)
    t = table(r.eigendata_path)
    ok = t[t["status"] == "ok"]
    crane = load_crane("tj71f72")
    xr, yr = crane.lift_cylinder.stroke_range_m, crane.jib_cylinder.stroke_range_m
    want = [_lateral_hz(a.lift_stroke_m, a.jib_stroke_m, a.extension_m, a.tip_mass_kg, xr, yr, 40.0, 3.0e6)
            for a in ok.itertuples()]
    np.testing.assert_allclose(ok["f_lateral_1_hz"], want, rtol=1e-12)
    # one name per quantity: the lowest family is named, its frequency is in its own column (no f_lowest_hz)
    assert "f_lowest_hz" not in ok.columns
    lateral = ok["f_lateral_1_hz"] < ok["f1_hz"]
    assert (ok["lowest_family"] == np.where(lateral, "lateral", "vertical")).all()
    low = np.where(ok["f1_hz"] <= ok["f_lateral_1_hz"], "vertical", "lateral")
    assert (ok["lowest_family"] == low).all() and set(low) == {"vertical", "lateral"}  # both occur on this grid
    for c in ("f_lateral_6_hz", "lateral_mode_label", "lateral_mode_shape", "lateral_slew_share",
              "lateral_mac_prev", "lateral_mode_flag", "mac_prev", "mode_flag"):
        assert c in t.columns, c
    assert r.summary["families"] == ["vertical", "lateral"] and r.summary["dimension"] == "3d"


def test_each_family_is_tracked_on_its_own(tmp_path):
    """A lateral mode switch flags the lateral column only; a vertical switch the vertical one only."""
    spec = parse_spec(doc_3d(model={"fidelity": {"lateral_mode_switch_point_ids": [5], "mode_switch_point_ids": [9]}}))
    t = table(run_sweep(spec, out_dir=tmp_path, workers=1).eigendata_path)
    lat = t.loc[t["lateral_mode_flag"] != "", "point_id"].tolist()
    vert = t.loc[t["mode_flag"] != "", "point_id"].tolist()
    assert lat == [5, 6] and vert == [9, 10]  # the switched point and the one after it (MAC with the switched shape)
    assert t.loc[5, "lateral_mac_prev"] < 0.8 <= t.loc[4, "lateral_mac_prev"]


def test_3d_sweep_resumes_to_the_same_table(tmp_path):
    spec = parse_spec(doc_3d())
    whole = table(run_sweep(spec, out_dir=tmp_path / "a", workers=1).eigendata_path)
    part = run_sweep(spec, out_dir=tmp_path / "b", workers=1, max_chunks=2)
    assert part.summary["partial"]
    done = table(run_sweep(spec, out_dir=tmp_path / "b", workers=2, resume=True).eigendata_path)
    cols = [c for c in whole.columns if c not in VOLATILE]
    assert whole[cols].equals(done[cols])


def test_a_planar_evaluator_in_a_3d_sweep_is_a_configuration_error(tmp_path):
    spec = parse_spec(doc_3d(model={"evaluator": "_sweep_cases:factory_without_lateral"}))
    with pytest.raises(ValidationError, match="no 'lateral' family"):
        run_sweep(spec, out_dir=tmp_path, workers=1)


@pytest.mark.parametrize("crane, point", [("tj71f72-calibrated", (0.33, 0.417, 0.0, 400.0)),
                                          ("tj71f100-calibrated", (0.49, 0.323, 1.1, 600.0))])
def test_exudyn_3d_evaluator_is_linearize_3d(crane, point):
    """The evaluator's numbers are linearize_3d's at the same point (bit for bit) and its vertical f1 is the
    planar model's within the issue's 0.5 %."""
    x, y, s, m = point
    ev = SpatialEvaluator(crane, {"dimension": "3d", "slew_angle_deg": 0.0}, 6)
    res = ev({"point_id": 0, "lift_stroke_m": x, "jib_stroke_m": y, "extension_m": s, "tip_mass_kg": m}, True)
    r3 = linearize_3d(crane, x, y, s, m)
    assert res["frequencies_hz"][0] == r3.f_vertical_hz
    assert res["lateral"]["frequencies_hz"][0] == r3.f_lateral_hz
    assert res["mode_label"] == r3.vertical_label and res["lateral"]["mode_label"] == r3.lateral_label
    assert all(math.isnan(v) for v in res["damping_ratios"])  # not computed in 3D: NaN, never 0
    assert len(res["mode_shape"]) == 6 and len(res["lateral"]["mode_shape"]) == 3
    f_planar = linearize(crane, x, y, s, m).f1_hz
    assert abs(res["frequencies_hz"][0] / f_planar - 1.0) < 5e-3


def test_exudyn_3d_evaluator_refuses_damped():
    with pytest.raises(ValidationError, match="computes no damping ratios"):
        SpatialEvaluator("tj71f72", {"dimension": "3d", "damped": True}, 6)
