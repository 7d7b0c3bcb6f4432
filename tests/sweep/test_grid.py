"""Sweep grid: snake order is a neighbour path, points by index equal the full grid."""

from __future__ import annotations

import numpy as np
import pytest

from freqmap.sweep.grid import AXES, Grid, grid_points, snake_indices


@pytest.mark.parametrize("shape", [(1, 1, 1, 1), (2, 3, 4, 5), (3, 1, 4, 2), (5, 2, 1, 7)])
def test_snake_order_is_a_neighbour_path_over_the_whole_grid(shape):
    n = int(np.prod(shape))
    idx = np.stack(snake_indices(np.arange(n), shape), axis=1)
    assert len({tuple(r) for r in idx}) == n  # a permutation of the cartesian product
    assert np.all(idx >= 0) and np.all(idx < np.array(shape))
    steps = np.abs(np.diff(idx, axis=0))
    assert np.all(steps.sum(axis=1) == 1)  # consecutive points: one axis, one step


def test_grid_points_by_index_matches_the_full_grid():
    g = Grid(lift_stroke_m=(0.2, 0.3, 0.4), jib_stroke_m=(0.1, 0.5), extension_m=(0.0, 1.0), tip_mass_kg=(0.0, 200.0))
    full = grid_points(g, 0, g.n_points)
    parts = [grid_points(g, s, s + 5) for s in range(0, g.n_points, 5)]
    for a in ("point_id", *AXES):
        assert np.array_equal(full[a], np.concatenate([p[a] for p in parts]))
    combos = set(zip(*(full[a].tolist() for a in AXES), strict=True))
    assert len(combos) == g.n_points == 24
