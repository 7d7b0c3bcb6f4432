"""`freqmap linearize --model 3d --plot`: the 3D model's static pose with the lowest vertical mode in a side view
(x-y) and the lowest lateral mode in a top view (x-z) (issue 18). The drawn lines are read back from the figure
and checked against independent computations: the planar model's static tip, Exudyn's own node output along
the mode shape, and the kinematics' cylinder pins."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import exudyn as exu
import numpy as np
import pytest

from freqmap.cli._spatial import lowest_mode_column, spatial_drawing
from freqmap.model import (
    CraneModel,
    Fidelity,
    OperatingPoint,
    SpatialCraneModel,
    linearize_model,
    linearize_spatial,
)
from freqmap.report.spatial_plot import CYLINDER_JOINTS, LINK_JOINTS, MODE_SHAPE_FRACTION, plot_spatial_modes
from freqmap.variants import kinematics, load_crane

FREQMAP = Path(sys.executable).parent / "freqmap"
POINT = OperatingPoint(0.45, 0.35, 0.0, 300.0)  # TJ71F72, lateral slew mode 1.12 Hz below the vertical 2.65 Hz


@pytest.fixture(scope="module")
def drawn(tmp_path_factory):
    """(model, result, drawing, drawn lines, png path) at POINT."""
    c = load_crane("tj71f72")
    model = SpatialCraneModel(c, None, POINT, 0.0)
    r = linearize_spatial(model, n_modes=4)
    d = spatial_drawing(model, r)
    png = tmp_path_factory.mktemp("spatial_plot") / "modes.png"
    return model, r, d, plot_spatial_modes(d, png), png


def _exudyn_positions(model, q) -> dict[str, np.ndarray]:
    """Node positions [m] (n, 3) per boom from Exudyn's own output at coordinates q."""
    sd = model.mbs.systemData
    q0 = np.asarray(sd.GetODE2Coordinates())
    sd.SetODE2Coordinates(q)
    out = {b: np.array([model.mbs.GetNodeOutput(n, exu.OutputVariableType.Position) for n in beam.nodes])
           for b, beam in model.beams.items()}
    sd.SetODE2Coordinates(q0)
    return out


def test_the_file_is_written_and_the_static_tip_is_the_planar_models(drawn):
    """The drawn static tip (side view) is the planar model's static tip at the same point within 1 mm
    (measured 0.07 mm: the same statics on other beam elements); the static state is planar (z = 0)."""
    _model, _r, _d, lines, png = drawn
    assert png.stat().st_size > 10_000
    planar = CraneModel(load_crane("tj71f72"), Fidelity(), POINT)
    linearize_model(planar, n_modes=1)
    tip_planar = planar.node_positions()["extension"][-1]
    tip_drawn = lines["side"]["static"]["extension"][-1]
    assert np.abs(tip_drawn - tip_planar).max() <= 1e-3, (tip_drawn, tip_planar)
    # the static sag: the drawn tip is below the unloaded kinematics' J5 (eq. 3.31-3.43) by millimetres
    j5 = kinematics.pose(load_crane("tj71f72"), 0.45, 0.35, 0.0).j5
    assert 1e-3 < j5[1] - tip_drawn[1] < 0.05 and abs(j5[0] - tip_drawn[0]) < 0.01
    for pts in lines["top"]["static"].values():
        assert np.abs(pts[:, 1]).max() <= 1e-12


def test_static_pose_is_exudyns_node_output(drawn):
    """Reference + displacement coordinates (what spatial_drawing reads) = Exudyn's position output, 1e-12 m."""
    model, _r, _d, lines, _png = drawn
    ex = _exudyn_positions(model, np.asarray(model.mbs.systemData.GetODE2Coordinates()))
    for b, pts in ex.items():
        assert np.abs(lines["side"]["static"][b] - pts[:, [0, 1]]).max() <= 1e-12, b
        assert np.abs(lines["top"]["static"][b] - pts[:, [0, 2]]).max() <= 1e-12, b


@pytest.mark.parametrize("view, family, axis", [("side", "vertical", 1), ("top", "lateral", 2)])
def test_drawn_mode_is_the_mode_shape_along_exudyns_output(drawn, view, family, axis):
    """The drawn displacement / the stated scale is the mode shape's node translation, from Exudyn's position
    output at q + eps phi (a finite difference, eps = 1e-6 / max|phi|): same sign and ratio at every node within
    1e-6 of the largest; the mode drawn is the family's lowest structural mode."""
    model, r, d, lines, _png = drawn
    j = lowest_mode_column(r, family)
    assert r.modes[j]["family"] == family and r.modes[j]["kind"] == "structural"
    assert getattr(d, family).f_hz == (r.f_vertical_hz if family == "vertical" else r.f_lateral_hz)
    phi = np.asarray(r.mode_shapes)[:, j]
    q = np.asarray(model.mbs.systemData.GetODE2Coordinates())
    eps = 1e-6 / np.abs(phi).max()
    p0, p1 = _exudyn_positions(model, q), _exudyn_positions(model, q + eps * phi)
    v = lines[view]
    largest = max(np.abs((p1[b] - p0[b]) / eps).max() for b in p0)
    for b in p0:
        fd = (p1[b] - p0[b]) / eps  # the mode's node translations (n, 3)
        got = (v["mode"][b] - v["static"][b]) / v["scale"]
        assert np.abs(got[:, 1] - fd[:, axis]).max() <= 1e-6 * largest, (b, got[:, 1], fd[:, axis])
        assert np.abs(got[:, 0] - fd[:, 0]).max() <= 1e-6 * largest, b
    if family == "lateral":  # the slew sway: every node right of the slew axis moves to the same side
        dz = np.concatenate([(v["mode"][b] - v["static"][b])[:, 1] for b in ("lift_boom", "jib_boom", "extension")])
        assert np.all(dz > 0) or np.all(dz < 0)


@pytest.mark.parametrize("view", ["side", "top"])
def test_scale_is_stated_and_the_cylinders_are_the_kinematics_pins(drawn, view):
    """The largest drawn node translation is MODE_SHAPE_FRACTION of the extent (1e-9); the legend states the
    drawn tip displacement ('mode shape x <d> m at the tip', 2 decimals); the cylinders and links are drawn
    pin to pin at freqmap.variants.kinematics.pose (1e-9 m; z = 0 in the top view)."""
    model, _r, d, lines, _png = drawn
    v = lines[view]
    side = lines["side"]["static"]
    extent = max(np.ptp(np.vstack(list(side.values()))[:, i]) for i in (0, 1))
    mode = d.vertical if view == "side" else d.lateral
    largest = max(np.linalg.norm(t, axis=1).max() for t in mode.translation.values())
    assert v["scale"] * largest == pytest.approx(MODE_SHAPE_FRACTION * extent, rel=1e-9)
    stated = [float(m[1]) for t in v["legend"] if (m := re.search(r"mode shape x ([0-9.]+) m at the tip", t))]
    assert stated == [pytest.approx(v["tip_displacement_m"], abs=0.005)]
    assert 0.0 < v["tip_displacement_m"] <= MODE_SHAPE_FRACTION * extent + 1e-12
    p = kinematics.pose(model.crane, 0.45, 0.35, 0.0)
    for joints, key in ((CYLINDER_JOINTS, "cylinders"), (LINK_JOINTS, "links")):
        assert set(v[key]) == set(joints)
        for name, (a, b) in joints.items():
            ends = np.array([getattr(p, a), getattr(p, b)])
            if view == "top":
                ends = np.column_stack([ends[:, 0], np.zeros(2)])
            assert np.abs(v[key][name] - ends).max() <= 1e-9, name


@pytest.mark.slow
def test_cli_writes_the_plot_and_checks_the_path_first(tmp_path):
    out = tmp_path / "modes.png"
    r = subprocess.run([str(FREQMAP), "linearize", "--crane", "tj71f72", "--lift-stroke", "0.45", "--jib-stroke", "0.35",
                        "--mass", "300", "--model", "3d", "--plot", str(out), "--json"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert out.stat().st_size > 10_000
    # a bad --plot path is refused before the crane is even loaded (an unknown crane would be the next error)
    r = subprocess.run([str(FREQMAP), "linearize", "--crane", "no-such-crane", "--lift-stroke", "0.45", "--jib-stroke", "0.35",
                        "--model", "3d", "--plot", str(tmp_path / "modes.txt")], capture_output=True, text=True)
    assert r.returncode == 2 and r.stderr.startswith("error:") and "--plot" in r.stderr.splitlines()[0], r.stderr
