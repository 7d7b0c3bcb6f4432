"""``freqmap bench payload`` and the payload estimate against the time-domain crane's true tip mass (issue 25).

One short :class:`freqmap.model.DynamicCrane` run (a 3 V lift step at 500 kg, sensors with the bench's noise and
quantisation) is shared by the tests of this module.
"""

from __future__ import annotations

import dataclasses
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from freqmap.bench import payload as bp
from freqmap.errors import ValidationError
from freqmap.runtime.payload_motion import MotionPayloadEstimator
from freqmap.variants import load_crane

CRANE = "tj71f72-calibrated"
CASE = bp.Case(0.33, 0.30, 0.0, 500.0, "lift_step", 1.0, 1.0, bp.ONSET_S + 2.5)


@pytest.fixture(scope="module")
def crane():
    return load_crane(CRANE)


@pytest.fixture(scope="module")
def run(crane):
    """The DynamicCrane lift step: true signals and the noisy ones the estimator sees."""
    sig = bp.simulate_case(crane, CASE)
    return sig, bp.add_sensor_errors(sig, seed=3)


def test_estimate_holds_the_true_mass_in_motion(crane, run):
    """From 1 s after the onset of a raw 3 V lift step (the booms ring) within 0.5 % FS on average and 1.5 % FS at
    every sample, with the transducers' noise; at standstill within 1 % FS."""
    sig, meas = run
    est = bp.run_estimator(MotionPayloadEstimator(crane, 0.01), meas, CASE.extension_m)
    fig = bp.evaluate(CASE, sig, est, 800.0)
    err = est["mass_kg"] - sig["true_mass_kg"]
    moving = sig["time_s"] >= bp.ONSET_S + bp.SKIP_AFTER_S
    assert abs(np.mean(err[moving])) < 4.0 and fig["max_fs_pct"] < 1.5, fig
    assert fig["standstill_fs_pct"] < 1.0, fig
    # the thesis's estimator on the same samples is far off in motion (issue 25: 37 % FS on its table)
    thesis = bp.run_estimator(bp.make_estimator(crane, "thesis", 0.01), meas, CASE.extension_m)
    assert bp.evaluate(CASE, sig, thesis, 800.0)["max_fs_pct"] > 3 * fig["max_fs_pct"]


@pytest.mark.parametrize("body", ["lift_boom", "jib_boom", "extension"])
def test_a_body_mass_10_percent_off_fails_the_time_domain_check(crane, run, body):
    """With one body's mass 10 % high in the estimator the same check fails: the estimate reads 6-17 kg light
    (the body's extra moment over the tip's lever) where the true masses read within 1.5 kg (noise-free signals)."""
    sig, _ = run
    moving = sig["time_s"] >= bp.ONSET_S + bp.SKIP_AFTER_S
    good = bp.run_estimator(MotionPayloadEstimator(crane, 0.01), sig, 0.0)["mass_kg"] - sig["true_mass_kg"]
    part = getattr(crane, body)
    wrong = dataclasses.replace(crane, **{body: dataclasses.replace(part, mass_kg=1.1 * part.mass_kg)})
    bad = bp.run_estimator(MotionPayloadEstimator(wrong, 0.01), sig, 0.0)["mass_kg"] - sig["true_mass_kg"]
    assert np.max(np.abs(good[moving])) < 2.0
    assert np.mean(bad[moving]) < -5.0, (body, np.mean(bad[moving]))


def test_evaluate_figures_of_a_known_error(crane):
    """An estimate 8 kg heavy everywhere: 1 % FS p95 and max, 8/500 of reading, settle n/a."""
    t = np.arange(0.0, 4.0, 0.01)
    sig = {"time_s": t, "true_mass_kg": np.full_like(t, 500.0)}
    est = {"mass_kg": np.full_like(t, 508.0), "std_kg": np.ones_like(t), "settled": np.ones_like(t, bool)}
    fig = bp.evaluate(CASE, sig, est, 800.0)
    assert fig["p95_fs_pct"] == pytest.approx(1.0) and fig["max_fs_pct"] == pytest.approx(1.0)
    assert fig["max_reading_pct"] == pytest.approx(1.6) and math.isnan(fig["settle_s"])
    assert fig["n_counted"] == int(np.sum(t >= bp.ONSET_S + bp.SKIP_AFTER_S))


def test_cases_cover_the_table(crane):
    full = bp.cases(crane)
    assert {c.motion for c in full} == set(bp.MOTIONS)
    assert {c.tip_mass_kg for c in full if c.motion != "loading_cycle"} == {225.0, 512.5, 800.0}
    (x0, x1), (y0, y1) = crane.lift_cylinder.stroke_range_m, crane.jib_cylinder.stroke_range_m
    poses = {(c.lift_stroke_m, c.jib_stroke_m, c.extension_m) for c in full}
    assert {(x0, y0, 0.0), (x1, y1, 0.0), (x1, y0, 0.0)} <= poses and any(p[2] > 0 for p in poses)
    assert len(bp.cases(crane, quick=True)) == 5
    with pytest.raises(ValidationError, match="--estimator 'kalman'"):
        bp.make_estimator(crane, "kalman", 0.01)


def test_cli_lists_the_payload_bench():
    r = subprocess.run([str(Path(sys.executable).parent / "freqmap"), "bench", "payload", "--help"],
                       capture_output=True, text=True, check=False)
    assert r.returncode == 0 and "--quick" in r.stdout and "--estimator" in r.stdout, r.stderr


def test_the_bench_gives_the_estimator_the_appendix_a_map(crane):
    """tj71f72-calibrated: the Appendix A map, whose f1 at the loading cycle's mid pose is the time-domain crane's
    linearised f1 within 3 % at 225 and 800 kg (the ringing the noise model assumes); a crane the table does not
    have: None (the estimator's default)."""
    from freqmap.model import linearize

    fmap = bp.frequency_map_of(crane)
    (x0, x1), (y0, y1) = crane.lift_cylinder.stroke_range_m, crane.jib_cylinder.stroke_range_m
    x, y = 0.5 * (x0 + x1), 0.5 * (y0 + y1)
    for m in (225.0, 800.0):
        f_lin = linearize(crane, x, y, 0.0, m).f1_hz
        assert fmap.lowest_frequency_hz_scalar(x, y, m, 0.0) == pytest.approx(f_lin, rel=0.03)
    assert bp.frequency_map_of(dataclasses.replace(crane, name="no-such-crane")) is None


def _case(crane, label_start, motion, mass_kg):
    return next(c for c in bp.cases(crane) if c.label.startswith(label_start) and c.motion == motion
                and c.tip_mass_kg == mass_kg)


def test_the_worst_grab_pose_settles_within_a_second_with_an_honest_std(crane):
    """The loading cycle at X 0.185 / Y 0.593 (round two's worst grab: 1.18 s): settled with the error within
    5 % FS <= 1 s after the start of the grab's and the release's ramps (measured 0.91 s); the std there is a
    standard deviation of the error: rms error/std over the settled samples (without those before a change is
    detected) between 0.4 and 1.5 (measured ~0.7)."""
    case = _case(crane, "X 0.185 Y 0.593", "loading_cycle", 800.0)
    fig, sig, est = bp.run_case(crane, case, seed=7, fmap=bp.frequency_map_of(crane))
    assert fig["settle_s"] <= 1.0 and fig["within_5pct_s"] <= 1.0, fig
    assert fig["certain_s"] >= fig["settle_s"]
    z = fig["_z"]
    assert z.size > 300 and 0.4 < float(np.sqrt(np.mean(z * z))) < 1.5, float(np.sqrt(np.mean(z * z)))


def test_a_lever_through_zero_in_a_sweep_is_no_load_change(crane):
    """X 0.61 / Y 0.134, both cylinders swept at 512 kg, noise seed 1092: the dynamic lever passes near zero and
    the fast mass and the window's newer half both read ~135 kg light; round two restarted there (17 % FS for
    0.3 s). The test waits while phi/z < 0.5 and a restart needs a well-conditioned window: no load change, max
    within 5 % FS."""
    case = _case(crane, "X 0.61 Y 0.134", "both_sweep", 512.5)
    sig = bp.simulate_case(crane, case)
    meas = bp.add_sensor_errors(sig, 1092)
    est = MotionPayloadEstimator(crane, 0.01)
    out = bp.run_estimator(est, meas, case.extension_m, bp.frequency_map_of(crane))
    fig = bp.evaluate(case, sig, out, 800.0)
    assert est.n_changes == 0 and fig["max_fs_pct"] < 5.0, (est.n_changes, fig["max_fs_pct"])
