"""Rigid-body estimate of the static cylinder tensions in the reference pose (the statics' first preload).

Moment balance of the whole boom about J1 gives the lift cylinder; the jib (with extension and tip) about
J2 gives the coupler force, and the force balance of the four-bar node J10 (coupler, link, jib cylinder,
J10's mass) the jib cylinder. Masses: beams at their element midpoints, point masses at their nodes.
Elastic deflection is ignored (error ~0.1 %). With it the locked-cylinder static solve of
:func:`freqmap.model.analysis.statics.solve_static` usually needs no preload iteration.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import exudyn as exu
import numpy as np

from freqmap.model.core.assembly import SystemBuilder
from freqmap.model.core.beams import Beam

__all__ = ["TensionEstimateLayout", "rigid_body_tensions_n", "tension_estimate_layout"]

#: Components whose masses the jib cylinder carries (through the coupler about J2).
_JIB_SIDE = ("jib_boom", "extension")


@dataclass(frozen=True)
class TensionEstimateLayout:
    """Per-build constants of :func:`rigid_body_tensions_n`.

    Attributes
    ----------
    beams : list
        (on the jib side, node numbers, midpoint-rule weights [kg] per node, beam mass [kg]) per moving boom.
    points : list
        (mass [kg] or None for the tip mass, node number, on the jib side) per point mass.
    j1_node, j2_node : int
        Nodes of the pins J1 (lift boom start) and J2 (on the lift boom).
    markers : tuple of int
        Markers of J6, J7 (lift cylinder), J9, J10 (jib cylinder), J8 (link) and J3 (coupler).
    """

    beams: list
    points: list
    j1_node: int
    j2_node: int
    markers: tuple


def tension_estimate_layout(builder: SystemBuilder, beams: dict[str, Beam], lump_owner: dict[str, str],
                            j2_axis_m: float) -> TensionEstimateLayout:
    """The masses and pins of one build for :func:`rigid_body_tensions_n`.

    Parameters
    ----------
    builder : SystemBuilder
        The build (point masses and springs).
    beams : dict of str to Beam
        The beams, with their Exudyn nodes.
    lump_owner : dict of str to str
        Lumped point mass name -> the component it belongs to.
    j2_axis_m : float
        Axis coordinate [m] of J2 on the lift boom.
    """
    mbs = builder.mbs
    bl = []
    for b in ("lift_boom", "jib_boom", "extension"):
        beam = beams[b]
        nodes = [int(n) for n in beam.nodes]
        me = (beam.mu * np.diff(beam.s_nodes)).tolist()
        # sum m x over the elements = sum_k w_k x_k with w_k = (m_{k-1} + m_k) / 2 (midpoint rule)
        w = [0.5 * (a + c) for a, c in zip([0.0] + me, me + [0.0], strict=True)]
        bl.append((b != "lift_boom", nodes, w, float(sum(me))))
    pts = []
    for name, obj in builder.mass_points.items():  # masses are fixed per build, except the tip's (None)
        owner = lump_owner[name] if name in lump_owner else ("extension" if name == "tip" else "")
        m = None if name == "tip" else float(mbs.GetObjectParameter(obj, "mass"))
        pts.append((m, int(mbs.GetObjectParameter(obj, "nodeNumber")), owner in _JIB_SIDE))
    lift = beams["lift_boom"]
    j2_node = int(lift.nodes[lift.node_at(j2_axis_m)])
    sp = builder.springs
    markers = (*sp["lift_cylinder"].markers, *sp["jib_cylinder"].markers, sp["link"].markers[0],
               sp["coupler"].markers[1])
    return TensionEstimateLayout(bl, pts, int(lift.nodes[0]), j2_node, markers)


def _unit(a, b) -> tuple[float, float]:
    dx, dy = b[0] - a[0], b[1] - a[1]
    d = math.hypot(dx, dy)
    return dx / d, dy / d


def rigid_body_tensions_n(mbs: exu.MainSystem, layout: TensionEstimateLayout, xy: dict, m_tip_kg: float,
                          j10_node: int, gravity_m_s2: float) -> dict[str, float]:
    """Rigid-body static tensions [N] (tension positive) of 'lift_cylinder' and 'jib_cylinder'.

    Parameters
    ----------
    mbs : exudyn.MainSystem
        The system in its reference pose (pin positions of the springs' markers).
    layout : TensionEstimateLayout
    xy : dict
        Node number -> reference position (x, y) [m] of every node.
    m_tip_kg : float
        Tip mass [kg].
    j10_node : int
        Node of the four-bar pin J10.
    gravity_m_s2 : float
        Gravity [m/s^2].
    """
    g = float(gravity_m_s2)
    ml = mxl = mj = mxj = 0.0  # mass and first moment (x) beyond J1 / of the jib side
    for on_jib, nodes, w, m_b in layout.beams:
        mx = sum(wk * xy[n][0] for wk, n in zip(w, nodes, strict=True))
        ml += m_b
        mxl += mx
        if on_jib:
            mj += m_b
            mxj += mx
    m10 = 0.0
    for m, node, on_jib in layout.points:
        if m is None:
            m = m_tip_kg
        mx = m * xy[node][0]
        ml += m
        mxl += mx
        if on_jib:
            mj += m
            mxj += mx
        if node == int(j10_node):
            m10 = m
    ref = exu.ConfigurationType.Reference
    j6, j7, j9, j10, j8, j3 = (mbs.GetMarkerOutput(mk, exu.OutputVariableType.Position, ref)
                               for mk in layout.markers)
    j1x, j1y = xy[layout.j1_node][0], xy[layout.j1_node][1]
    j2x, j2y = xy[layout.j2_node][0], xy[layout.j2_node][1]
    ex, ey = _unit(j6, j7)
    push_lift = g * (mxl - ml * j1x) / ((j7[0] - j1x) * ey - (j7[1] - j1y) * ex)
    ux, uy = _unit(j10, j3)
    push_c = g * (mxj - mj * j2x) / ((j3[0] - j2x) * uy - (j3[1] - j2y) * ux)
    (lx, ly), (cx, cy) = _unit(j8, j10), _unit(j9, j10)
    rx, ry = push_c * ux, push_c * uy + m10 * g
    det = lx * cy - ly * cx  # [u_link u_cyl] [f_link, f_cyl]^T = rhs (Cramer)
    push_jib = (lx * ry - ly * rx) / det
    return {"lift_cylinder": -float(push_lift), "jib_cylinder": -float(push_jib)}
