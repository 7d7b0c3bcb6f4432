"""Payload estimate from the chamber pressures of the Exudyn static equilibrium (issue 6 verification).

At 24 static poses of TJ71F72 (and a few of TJ71F100), the Exudyn model is brought to static equilibrium
with a known tip mass; its lift-cylinder chamber pressures go through the cylinder-force model
(eq. 3.55, at rest) and the static estimate (eq. 3.30) and the per-sample PayloadEstimator. The estimate
must recover the tip mass within 3 % (the booms deflect under load in the model and the estimator
uses the rigid kinematics, so it cannot be exact).
"""

import numpy as np
import pytest

from freqmap.model import CraneModel, Fidelity, OperatingPoint, linearize_model
from freqmap.runtime import ScalarGeometry
from freqmap.runtime.payload import PayloadEstimator, cylinder_force_n, static_tip_mass_kg
from freqmap.variants import load_crane


def _poses(crane, n_x, n_y, masses):
    xs = np.linspace(*crane.lift_cylinder.stroke_range_m, n_x)
    ys = np.linspace(crane.jib_cylinder.stroke_range_m[0], 0.5, n_y)  # tip well outboard of J1
    return [(float(x), float(y), float(m)) for x in xs for y in ys for m in masses]


@pytest.mark.parametrize("name, n_x, n_y, masses", [
    ("tj71f72", 3, 4, (225.0, 600.0)),   # 24 poses
    ("tj71f100", 2, 2, (300.0, 900.0)),
])
def test_static_estimate_recovers_tip_mass_from_exudyn_pressures(name, n_x, n_y, masses):
    crane = load_crane(name)
    geom = ScalarGeometry.from_crane(crane)
    cyl = crane.lift_cylinder
    model = None
    errors = []
    for x, y, m in _poses(crane, n_x, n_y, masses):
        point = OperatingPoint(x, y, 0.0, m)
        if model is None:
            model = CraneModel(crane, Fidelity(), point)
        model.set_point(point)
        res = linearize_model(model, n_modes=2, damped=False)
        p = res.static_pressures_pa
        force = cylinder_force_n(p["lift_cylinder_p1_pa"], p["lift_cylinder_p2_pa"], cyl.piston_area_m2,
                                 cyl.rod_side_area_m2, 0.0, 1.0)
        assert force == pytest.approx(res.static_cylinder_forces_n["lift_cylinder"], rel=1e-9)
        m_est = static_tip_mass_kg(geom, x, y, 0.0, force)
        errors.append((m_est - m) / m)
        # the per-sample estimator converges to the same value at rest
        if len(errors) <= 2:
            est = PayloadEstimator(crane, 0.01, average_s=0.1, efficiency=1.0)
            for _ in range(30):
                m_run = est.step(x, y, 0.0, p["lift_cylinder_p1_pa"], p["lift_cylinder_p2_pa"])
            assert m_run == pytest.approx(m_est, rel=1e-9)
    errors = np.array(errors)
    print(f"\n{name}: {len(errors)} poses, tip-mass error {100 * errors.min():+.2f} .. {100 * errors.max():+.2f} %")
    assert np.all(np.abs(errors) < 0.03)
