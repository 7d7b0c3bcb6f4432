"""Modal energy shares (freqmap.model.analysis.energy): the closed-form cylinder length rates."""

from __future__ import annotations

import numpy as np
import pytest

from freqmap.model import CraneModel, OperatingPoint, solve_static
from freqmap.variants import load_crane


@pytest.mark.parametrize("name", ["tj71f72", "tj71f100", "patu655"])
def test_cylinder_length_rates_match_a_central_difference(name):
    """The closed-form cylinder length change used by the energy shares (offset lugs on ANCF elements
    included) equals a central difference of Exudyn's own spring length, after a re-pose too
    (the re-pose rewrites the node reference coordinates)."""
    import exudyn as exu

    from freqmap.model.analysis import energy as lin

    c = load_crane(name)
    (lx, hx), (ly, hy) = c.lift_cylinder.stroke_range_m, c.jib_cylinder.stroke_range_m
    model = CraneModel(c, point=OperatingPoint(lx, ly, 0.0, 0.0))
    cur = exu.ConfigurationType.Current
    for p in (OperatingPoint(lx, ly, 0.0, 0.0), OperatingPoint(0.3 * lx + 0.7 * hx, 0.6 * ly + 0.4 * hy, 0.0, 500.0)):
        model.set_point(p)
        solve_static(model)
        sd = model.mbs.systemData
        q = np.array(sd.GetODE2Coordinates(configuration=cur))
        phis = np.random.default_rng(3).standard_normal((q.size, 3))
        rates = lin._cylinder_length_rates(model, phis, q)
        h = 1e-5
        for j in range(phis.shape[1]):
            sd.SetODE2Coordinates(q + h * phis[:, j], configuration=cur)
            lp = {n: model.spring_length_m(n) for n in rates}
            sd.SetODE2Coordinates(q - h * phis[:, j], configuration=cur)
            lm = {n: model.spring_length_m(n) for n in rates}
            sd.SetODE2Coordinates(q, configuration=cur)
            for n in ("lift_cylinder", "jib_cylinder"):
                fd = (lp[n] - lm[n]) / (2 * h)  # truncation ~h^2, round-off ~1e-16/h
                np.testing.assert_allclose(rates[n][j], fd, rtol=1e-8, atol=1e-9, err_msg=f"{name} {p} {n}")
