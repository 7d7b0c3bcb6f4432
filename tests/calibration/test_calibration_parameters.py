"""Calibration parameters: bounds from the plausible ranges, log10 coordinates, errors naming the figure."""

import pytest

from freqmap import calibration as cal
from freqmap.errors import ValidationError
from freqmap.variants import load_crane


def test_resolve_parameters_bounds_log_scale_and_errors():
    c = load_crane("tj71f72")
    ps = cal.resolve_parameters(c, ["hydraulics.beta_eff_pa", "lift_cylinder.dead_volume_piston_m3",
                                    "lift_cylinder.bore_diameter_m"])
    assert [p.log for p in ps] == [False, True, False]  # 3x range linear, 100x range in log10
    assert (ps[1].lo, ps[1].hi) == (1e-4, 1e-2)
    assert ps[1].from_x(ps[1].to_x(6e-4)) == pytest.approx(6e-4, rel=1e-12)
    with pytest.raises(ValidationError, match="no plausible range"):
        cal.resolve_parameters(c, ["lift_boom.mass_kg"])
    with pytest.raises(ValidationError, match="not a scalar"):
        cal.resolve_parameters(c, ["lift_boom.jib_pin_m"], bounds={"lift_boom.jib_pin_m": (0, 1)})
    with pytest.raises(ValidationError, match="outside its bounds"):
        cal.resolve_parameters(c, ["hydraulics.beta_eff_pa"], bounds={"hydraulics.beta_eff_pa": (1e9, 2e9)})
    with pytest.raises(ValidationError, match="is a choice"):
        cal.resolve_parameters(c, ["hydraulics.trapped_chambers"])
