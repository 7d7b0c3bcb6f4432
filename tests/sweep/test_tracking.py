"""Mode tracking: the MAC, and a switch of the lowest mode flagged at both of its neighbours."""

from __future__ import annotations

import numpy as np
import pytest
from _sweep_cases import small_doc, table

from freqmap.sweep import parse_spec, run_sweep
from freqmap.sweep.tracking import mac


def test_mode_tracking_flags_a_switch_of_the_lowest_mode(tmp_path):
    spec = parse_spec(small_doc(model={"fidelity": {"mode_switch_point_ids": [12]}}))
    r = run_sweep(spec, out_dir=tmp_path, workers=1)
    t = table(r.eigendata_path)
    flagged = t[t["mode_flag"] != ""]
    # the switched point differs from both neighbours: 12 (vs 11) and 13 (vs 12)
    assert set(flagged["point_id"]) == {12, 13}
    assert "MAC" in flagged["mode_flag"].iloc[0] and "mode family" in flagged["mode_flag"].iloc[0]
    assert t.loc[t["point_id"] == 12, "mac_prev"].item() < 0.8
    assert t.loc[t["point_id"] == 5, "mac_prev"].item() > 0.99
    assert r.summary["n_mode_flagged"] == 2 and {f["point_id"] for f in r.summary["mode_flagged"]} == {12, 13}


def test_mac():
    assert mac([1, 0], [2, 0]) == pytest.approx(1.0)
    assert mac([1, 0], [0, 1]) == pytest.approx(0.0)
    assert mac([1, 1], [-1, -1]) == pytest.approx(1.0)
    assert np.isnan(mac([], []))
