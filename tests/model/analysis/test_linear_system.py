"""Linearised system (freqmap.model.analysis.linear_system): the per-build mass matrix."""

from __future__ import annotations

import numpy as np

from freqmap.model import CraneModel, OperatingPoint, solve_static
from freqmap.variants import load_crane


def test_mass_matrix_update_equals_exudyn_assembly():
    """The per-build mass matrix plus the tip mass equals Exudyn's own assembly bit for bit, across re-poses
    with other tip masses and a rebuild for another extension."""
    from freqmap.model.analysis import linear_system as lin

    c = load_crane("tj71f100")
    model = CraneModel(c, point=OperatingPoint(0.3, 0.4, 0.0, 500.0))
    for p in (OperatingPoint(0.3, 0.4, 0.0, 500.0), OperatingPoint(0.35, 0.45, 0.0, 0.0),
              OperatingPoint(0.25, 0.3, 1.0, 1200.0), OperatingPoint(0.3, 0.35, 1.0, 80.0)):
        model.set_point(p)
        solve_static(model)
        M, *_ = lin.linear_system(model, damped=False)
        s, sim = model.cache.linear_solver, lin._sim_linear()
        s.InitializeSolver(model.mbs, sim)
        ref = lin._exudyn_mass_matrix(model.mbs, s, M.shape[0])
        s.FinalizeSolver(model.mbs, sim)
        assert np.array_equal(M, ref), p
    assert model.n_builds == 2
