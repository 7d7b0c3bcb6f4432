"""simulate's cache of finished controllers (<out>/.runs) is checked, not trusted: a truncated, poisoned or
foreign file is simulated again (and said so) instead of ending in a traceback (issue 28 item 5)."""

from __future__ import annotations

import io

import numpy as np
import pytest

from freqmap.simulate import parse_scenario, simulate_all
from freqmap.simulate.run import run_key

DOC = {"crane": "tj71f72-calibrated", "duration_s": 1.0, "controllers": ["raw"],
       "pose": {"lift_stroke_m": 0.25, "jib_stroke_m": 0.40, "tip_mass_kg": 425.0},
       "command": {"profile": "step", "level_v": 4.0, "start_s": 0.1, "hold_s": 0.3}}


@pytest.fixture(scope="module")
def scn():
    return parse_scenario(DOC, origin="<test>", default_name="tiny")


@pytest.fixture(scope="module")
def reference(scn, tmp_path_factory):
    cache = tmp_path_factory.mktemp("runs")
    return simulate_all(scn, None, workers=1, cache=cache)["raw"], cache


def _npz(**cols) -> bytes:
    buf = io.BytesIO()
    np.savez(buf, **cols)
    return buf.getvalue()


def _poisons(good: dict[str, np.ndarray]) -> dict[str, bytes]:
    short = {k: v[:-1] if k != "f1_model_hz" else v for k, v in good.items()}
    shifted = dict(good, time_s=good["time_s"] + 0.5)
    return {"truncated": _npz(**good)[:300], "not a zip": b"\x00" * 64, "a field missing": _npz(time_s=good["time_s"]),
            "one sample short": _npz(**short), "another time grid": _npz(**shifted),
            "pickled objects": _npz(**dict(good, time_s=np.array([object()] * len(good["time_s"]), dtype=object)))}


def test_a_finished_controller_is_reused_with_the_same_bits(scn, reference):
    ref, cache = reference
    said = []
    again = simulate_all(scn, None, workers=1, cache=cache, progress=lambda m, d, n: said.append(m))["raw"]
    assert said and said[0].startswith("reused 1 finished controllers")
    assert set(again) == set(ref) and all(np.array_equal(again[k], ref[k], equal_nan=True) for k in ref)


@pytest.mark.parametrize("kind", ["truncated", "not a zip", "a field missing", "one sample short",
                                  "another time grid", "pickled objects"])
def test_a_torn_or_poisoned_cache_file_is_simulated_again(scn, reference, tmp_path, kind):
    ref, _cache = reference
    path = tmp_path / f"raw-{run_key(scn, None)}.npz"
    path.write_bytes(_poisons(ref)[kind])
    said = []
    got = simulate_all(scn, None, workers=1, cache=tmp_path, progress=lambda m, d, n: said.append(m))["raw"]
    assert any("was torn or foreign; simulating raw again" in m for m in said), said
    assert all(np.array_equal(got[k], ref[k], equal_nan=True) for k in ref)  # rebuilt: the same bits
    with np.load(path) as z:  # and the cache holds the good series again
        assert np.array_equal(z["time_s"], ref["time_s"])
