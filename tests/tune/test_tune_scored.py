"""`freqmap tune --score simulate` (freqmap.tune.scored, issue 26): candidates as simulate controllers, the
cases of a scenario, the simulated recommendation and its trade, and (slow) the residual against an independent
`freqmap simulate` run of the same controller, resumability."""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

import pytest

from freqmap.errors import ValidationError
from freqmap.fit import load_coeffs
from freqmap.runtime import FrequencyMap
from freqmap.simulate import MapSource, load_scenario, run_scenario
from freqmap.simulate.loop import resolve_map
from freqmap.tune import candidate
from freqmap.tune.run import EI_DESIGN_FRACTION, SCORES
from freqmap.tune.scored import SimulateScoring, candidate_spec, cases, recommend_simulated, score_simulated


def test_candidates_become_the_simulate_controllers():
    assert candidate_spec(candidate("lp25")).kind == "adaptive" and candidate_spec(candidate("lp25")).value == 25.0
    assert candidate_spec(candidate("ramp0.4")).value == 0.4
    ei = replace(candidate("ei"), vibration_tolerance=0.025)
    spec = candidate_spec(ei)
    assert spec.shaper == "ei" and spec.shaper_tolerance == 0.025
    assert "V 2.5 %" in ei.label
    assert EI_DESIGN_FRACTION < 1.0 and SCORES == ("analytic", "simulate")


def test_cases_start_with_the_scenario_itself():
    step = load_scenario("step_stop")
    cs = cases(step, 2, 2)
    assert [n for n, _ in cs][0] == "scenario" and cs[0][1] == step and len(cs) == 4
    assert {round(c.point.tip_mass_kg) for _, c in cs} == {425, 720}
    cyc = load_scenario("loading_cycle")
    cc = cases(cyc, 2, 2)
    assert len(cc) == 2 and max(cc[1][1].cycle.masses_kg(225.0)) == pytest.approx(720.0)
    with pytest.raises(ValidationError, match="1 .. 3"):
        SimulateScoring(poses=5)


def _summary(name, res, done=1, t=10.0):
    return {"candidate": name, "label": name, "simulated_residual_p95_pct": res, "simulated_residual_max_pct": res,
            "simulated_residual_at_scenario_pct": res, "analytic_residual_p95_pct": res, "cycles_done": done,
            "cycles": 1, "cycle_time_mean_s": t, "sway_rms_mean_m": 0.01}


def test_recommendation_states_the_trade():
    cands = [candidate(n) for n in ("zvd", "lp30", "lp20")]
    sim = {"summary": [_summary("zvd", 9.0, t=13.0), _summary("lp30", 4.0, t=16.0), _summary("lp20", 1.0, t=20.0)]}
    rec = recommend_simulated(sim, cands, 5.0, 0.7, 0.015)
    assert rec["candidate"] == "lp30" and rec["within_limit"]
    assert "faster: ZVD (13.00 s at 9.0 % residual), over the limit" in rec["reason"]
    sim["summary"][1] = _summary("lp30", 4.0, done=0, t=math.nan)  # did not finish the cycle: out
    assert recommend_simulated(sim, cands, 5.0, 0.7, 0.015)["candidate"] == "lp20"


@pytest.mark.slow
def test_scored_residual_agrees_with_simulate_and_resumes(tmp_path: Path):
    """lp30 and zvd on step_stop at its own pose: tune's simulated residual (ringing amplitude relative to the
    raw command's) equals an independent run_scenario of the same controllers on the same map within 5 %
    (measured: identical), and a second scoring reuses every finished series."""
    scn = load_scenario("step_stop")
    coeffs, _ = resolve_map(scn, scn.crane())
    cpath = tmp_path / "coeffs.json"
    coeffs["provenance"]["created_utc"] = "2026-12-25T00:00:00Z"  # the in-memory fit has no clock
    cpath.write_text(json.dumps(coeffs))
    fmap = FrequencyMap.from_dict(load_coeffs(cpath))
    cands = [candidate("lp30"), candidate("zvd")]
    msgs = []
    sim = score_simulated(cands, fmap, load_coeffs(cpath), cpath, tmp_path / "tune", SimulateScoring(("step_stop",),
                          1, 1, 1), 0.016, 0.015, lambda n, d, t: msgs.append(n))
    own = replace(scn, map_source=MapSource("coefficient_file", str(cpath))).with_controllers(["raw", "af30", "zvd"])
    doc = run_scenario(own, tmp_path / "sim", plots=False)
    by = {r["controller"]: r for r in doc["controllers"]}
    for name, ctrl in (("lp30", "af30"), ("zvd", "zvd")):
        ours = next(r["simulated_residual_pct"] for r in sim["cases"] if r["candidate"] == name)
        theirs = 100.0 * by[ctrl]["residual_ringing_pa"] / by["raw"]["residual_ringing_pa"]
        assert ours == pytest.approx(theirs, rel=0.05)
    msgs.clear()
    score_simulated(cands, fmap, load_coeffs(cpath), cpath, tmp_path / "tune", SimulateScoring(("step_stop",), 1, 1, 1),
                    0.016, 0.015, lambda n, d, t: msgs.append(n))
    assert any("reused 3" in m for m in msgs)
