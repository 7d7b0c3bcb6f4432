"""Mass bookkeeping of every variant: the Exudyn system's masses against the variant file (issue 13 item 8).

The model side is read from the assembled Exudyn system itself (element ``massPerLength`` x ``length`` at the
reference node positions, every ``MassPoint2D``), the file side is computed here from the variant's figures
with the parallel-axis theorem, so neither depends on :mod:`freqmap.model.core.beams`' own report.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from freqmap.model import CraneModel, OperatingPoint
from freqmap.model.core.beams import J10_MIN_MASS_KG, OFFSET_TIP_NODE_MASS_KG, frame_point_xy
from freqmap.model.planar.repose import pose_frames
from freqmap.runtime import ScalarGeometry
from freqmap.variants import available_cranes, load_crane, replace_figure

BOOMS = ("lift_boom", "jib_boom", "extension")


def _node_xy(mbs, node: int) -> np.ndarray:
    return np.asarray(mbs.GetNode(node)["referenceCoordinates"], float)[:2]


def _system_masses(model: CraneModel) -> tuple[float, dict]:
    """Total mass [kg] of the Exudyn system, and per boom the (mass [kg], position [m], own Izz [kg m^2])
    items: one per ANCF element (uniform straight element) and one per lump."""
    mbs = model.mbs
    total = 0.0
    for i in range(mbs.systemData.NumberOfObjects()):
        o = mbs.GetObject(i)
        if o["objectType"] == "ANCFCable2D":
            total += o["massPerLength"] * o["physicsLength" if "physicsLength" in o else "length"]
        elif o["objectType"] == "MassPoint2D":
            total += o["mass"]
    items = {b: [] for b in BOOMS}
    for b in BOOMS:
        beam = model.beams[b]
        for e, (n0, n1) in zip(beam.elements, zip(beam.nodes[:-1], beam.nodes[1:], strict=True), strict=True):
            o = mbs.GetObject(e)
            le = o["length"]
            p0, p1 = _node_xy(mbs, n0), _node_xy(mbs, n1)
            assert math.dist(p0, p1) == pytest.approx(le, rel=1e-12)
            m = o["massPerLength"] * le
            items[b].append((m, 0.5 * (p0 + p1), m * le * le / 12))
        for name, obj in model.builder.mass_points.items():
            if name.startswith(f"{b}_lump"):
                o = mbs.GetObject(obj)
                items[b].append((o["mass"], _node_xy(mbs, o["nodeNumber"]), 0.0))
    return total, items


def _body(items: list) -> tuple[float, np.ndarray, float]:
    m = sum(i[0] for i in items)
    c = sum(i[0] * i[1] for i in items) / m
    return m, c, sum(i[2] + i[0] * float(np.sum((i[1] - c) ** 2)) for i in items)


def _file_bodies(crane, point: OperatingPoint) -> dict:
    """Per boom (mass [kg], global CM [m], Izz [kg m^2]) from the variant file: the body, plus half the link
    at J8 / half the coupler at J3, minus the J10 node's minimum share (lift boom) and the off-axis tip
    node's share (extension)."""
    _j10, frames = pose_frames(ScalarGeometry.from_crane(crane), point, crane.name)
    lb, jb, ex, fb = crane.lift_boom, crane.jib_boom, crane.extension, crane.four_bar
    half = 0.5 * (fb.link_mass_kg + fb.coupler_mass_kg)
    j5 = np.array([jb.extension_base_m[0] + ex.tip_offset_m + point.extension_m,
                   jb.extension_base_m[1] + ex.tip_y_m])
    tip_share = OFFSET_TIP_NODE_MASS_KG if abs(ex.tip_y_m) > 0 else 0.0
    parts = {
        "lift_boom": [(lb.mass_kg - max(J10_MIN_MASS_KG - half, 0.0), np.array(lb.cm_m), lb.inertia_kg_m2),
                      (0.5 * fb.link_mass_kg, np.array(lb.link_pin_m), 0.0)],
        "jib_boom": [(jb.mass_kg, np.array(jb.cm_m), jb.inertia_kg_m2),
                     (0.5 * fb.coupler_mass_kg, np.array(jb.link_pin_m), 0.0)],
        "extension": [(ex.mass_kg, j5 - np.array([ex.cm_from_tip_m, 0.0]), ex.inertia_kg_m2), (-tip_share, j5, 0.0)],
    }
    return {b: _body([(m, np.array(frame_point_xy(tuple(p), frames[b])), i) for m, p, i in parts[b]])
            for b in BOOMS}


def _points(crane) -> list[OperatingPoint]:
    (lx, hx), (ly, hy) = crane.lift_cylinder.stroke_range_m, crane.jib_cylinder.stroke_range_m
    le, he = crane.extension.extension_range_m
    return [OperatingPoint(0.5 * (lx + hx), 0.5 * (ly + hy), le, 0.0),
            OperatingPoint(lx + 0.3 * (hx - lx), ly + 0.7 * (hy - ly), he, 250.0)]


@pytest.mark.parametrize("name", available_cranes())
def test_model_mass_cm_and_izz_equal_the_file(name):
    """Total mass to 1e-9 (tip mass included, also at zero payload); per boom mass, CM and Izz about the CM
    as the file says (or the deviation the model records)."""
    crane = load_crane(name)
    fb = crane.four_bar
    file_total = (crane.pillar.mass_kg + crane.lift_boom.mass_kg + crane.jib_boom.mass_kg + crane.extension.mass_kg
                  + fb.link_mass_kg + fb.coupler_mass_kg)
    for p in _points(crane):
        model = CraneModel(crane, point=p)
        total, items = _system_masses(model)
        assert total == pytest.approx(file_total + p.tip_mass_kg, rel=1e-9, abs=0), p
        assert model.total_mass_kg() == pytest.approx(total, rel=1e-12)
        want = _file_bodies(crane, p)
        rep = model.mass_report()
        for b in BOOMS:
            m, c, izz = _body(items[b])
            wm, wc, wizz = want[b]
            assert m == pytest.approx(wm, rel=1e-9), (b, p)
            assert np.allclose(c, wc, rtol=0, atol=1e-9), (b, c, wc)
            assert izz == pytest.approx(wizz, rel=1e-9), (b, izz, wizz)
            assert rep[b]["izz_model_kg_m2"] == pytest.approx(izz, rel=1e-9)
            assert rep[b]["exact"], rep[b]["note"]


def test_a_lowered_mass_per_length_is_recorded():
    """Where the uniform beam alone has more Izz than the file's (TJ71F72 extension: 66 kg over 2.2 m), the
    distributed mass is lowered, exactly as far as needed, and the model says so."""
    crane = load_crane("tj71f72")
    model = CraneModel(crane)
    r = model.mass_report()["extension"]
    assert r["mu_model_kg_m"] < r["mu_file_kg_m"] == crane.extension.section.mass_per_length_kg_m
    assert any("extension: mass per length lowered" in n for n in model.mass_notes())
    # the lift boom and the jib have room: the file's mass per length is kept and nothing is noted
    assert all(model.mass_report()[b]["mu_model_kg_m"] == model.mass_report()[b]["mu_file_kg_m"]
               for b in ("lift_boom", "jib_boom"))
    assert not any(n.startswith(("lift_boom", "jib_boom")) for n in model.mass_notes())


def test_an_impossible_izz_is_kept_off_and_recorded():
    """An Izz that no split over the span reaches (1e4 kg m^2 for a 352 kg, 3.55 m boom: radius of gyration
    5.3 m) keeps the file's mass per length, reports exact False with the model's Izz and a note."""
    crane = replace_figure(load_crane("tj71f72"), "lift_boom.inertia_kg_m2", 1.0e4)
    model = CraneModel(crane)
    r = model.mass_report()["lift_boom"]
    assert not r["exact"]
    assert r["izz_model_kg_m2"] < 1.0e4 and r["izz_deviation_kg_m2"] < 0
    assert any(n.startswith("lift_boom: ") for n in model.mass_notes())
    _total, items = _system_masses(model)
    assert _body(items["lift_boom"])[2] == pytest.approx(r["izz_model_kg_m2"], rel=1e-9)
