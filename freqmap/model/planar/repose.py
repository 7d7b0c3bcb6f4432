"""Re-pose of an assembled crane system: a new lift stroke, jib stroke and tip mass without rebuilding.

An operating point of the same extension keeps the topology, the element lengths and the numbering; only
reference coordinates, the cylinders' spring parameters and the tip mass change. These are parameter
changes that need no ``Assemble`` (docs/exudyn-notes.md, "Re-posing without Assemble"), and every value
is computed the same way as at a build (plain floats, the same operation order), so a re-posed model gives
the numbers of a fresh build bit for bit (``tests/model/planar/test_build.py``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import exudyn as exu
import numpy as np

from freqmap.errors import ValidationError
from freqmap.model.core.assembly import SpringInfo
from freqmap.model.core.beams import Beam, frame_point_xy
from freqmap.model.core.hydraulics import hydraulic_stiffness_n_m
from freqmap.model.core.parameters import OperatingPoint
from freqmap.runtime import ScalarGeometry
from freqmap.variants import CraneVariant

__all__ = ["PoseLayout", "pose_frames", "write_cylinders", "write_reference_pose"]


def pose_frames(geometry: ScalarGeometry, point: OperatingPoint, crane_name: str) -> tuple[np.ndarray, dict]:
    """Body frames of an operating point and the position of the four-bar pin J10.

    Uses :class:`freqmap.runtime.ScalarGeometry` (the scalar twin of :func:`freqmap.variants.kinematics.pose`,
    tested against it to 1e-12).

    Returns
    -------
    j10 : ndarray
        Global position [m] of the four-bar pin J10.
    frames : dict
        Component -> (origin [m], angle [rad]) of its body frame.

    Raises
    ------
    ValidationError
        If the mechanism cannot assemble at this point.
    """
    g = geometry
    th1 = g.lift_angle_rad(point.lift_stroke_m)
    j10l, (j3x, j3y) = g.fourbar_lift_frame(point.jib_stroke_m)
    th2 = (math.atan2(j3y - g.j2y, j3x - g.j2x) - g.a23 + math.pi) % (2.0 * math.pi) - math.pi
    thj = th1 + th2
    if not (math.isfinite(th1) and math.isfinite(thj)):
        raise ValidationError(f"{crane_name}: pose undefined at lift_stroke_m={point.lift_stroke_m}, "
                              f"jib_stroke_m={point.jib_stroke_m} (mechanism cannot assemble)")
    c1, s1 = math.cos(th1), math.sin(th1)
    pj1 = np.array((g.j1x, g.j1y))
    pj2 = pj1 + np.array([c1 * g.j2x - s1 * g.j2y, s1 * g.j2x + c1 * g.j2y])
    pj10 = pj1 + np.array([c1 * j10l[0] - s1 * j10l[1], s1 * j10l[0] + c1 * j10l[1]])
    frames = {"pillar": (np.zeros(2), 0.0), "lift_boom": (pj1, th1), "jib_boom": (pj2, thj),
              "extension": (pj2, thj)}
    return pj10, frames


@dataclass
class PoseLayout:
    """Per-build node bookkeeping of :func:`write_reference_pose`.

    Attributes
    ----------
    beams : list
        (component, beam, [(node, int(node)), ...]) per beam.
    free : list
        (node, int(node), component, body-frame position [m]) per point-mass node off a beam axis.
    j10_node : int
        The four-bar pin node.
    pillar_xy : dict
        Node -> (x, y) [m] of the pillar (its frame does not depend on the pose), filled at the build.
    pillar_slope : tuple
        Unit slope (sx, sy) of the pillar.
    """

    beams: list
    free: list
    j10_node: int
    pillar_xy: dict = field(default_factory=dict)
    pillar_slope: tuple = (0.0, 1.0)

    @classmethod
    def of_build(cls, beams: dict[str, Beam], free_mass_nodes: dict, lump_owner: dict[str, str],
                 j10_node: int) -> PoseLayout:
        """Layout of a build: beams by component, free point-mass nodes (the tip's on the extension)."""
        free = []
        for name, (n, _mk, (s, t)) in free_mass_nodes.items():
            b = lump_owner.get(name, "extension")
            free.append((n, int(n), b, beams[b].local_point(float(s), float(t))))
        return cls([(b, beam, [(n, int(n)) for n in beam.nodes]) for b, beam in beams.items()], free, j10_node)


def write_reference_pose(mbs: exu.MainSystem, layout: PoseLayout, frames: dict, j10: np.ndarray,
                         first: bool) -> tuple[dict, dict]:
    """Write the reference coordinates of every node for the body ``frames`` (skipped at a build, whose
    nodes were created there) and return them.

    Returns
    -------
    xy : dict
        Node number -> reference position (x, y) [m].
    slopes : dict
        Component -> unit reference slope (sx, sy) of its beam.
    """
    xy = {}
    slopes = {}
    for b, beam, nodes in layout.beams:
        if b == "pillar" and not first:  # its frame does not depend on the pose: nothing to write
            xy.update(layout.pillar_xy)
            slopes[b] = layout.pillar_slope
            continue
        pts, (sx, sy) = beam.global_node_list(*frames[b])
        slopes[b] = (sx, sy)
        for (n, ni), (x, y) in zip(nodes, pts, strict=True):
            if not first:
                mbs.SetNodeParameter(n, "referenceCoordinates", [x, y, sx, sy])
            xy[ni] = (x, y)
        if b == "pillar":
            layout.pillar_xy = {ni: xy[ni] for _n, ni in nodes}
            layout.pillar_slope = (sx, sy)
    for n, ni, b, loc in layout.free:
        q = frame_point_xy(loc, frames[b])
        if not first:
            mbs.SetNodeParameter(n, "referenceCoordinates", q)
        xy[ni] = q
    if not first:
        mbs.SetNodeParameter(layout.j10_node, "referenceCoordinates", list(j10))
    xy[int(layout.j10_node)] = j10
    return xy, slopes


def write_cylinders(mbs: exu.MainSystem, crane: CraneVariant, springs: dict[str, SpringInfo],
                    point: OperatingPoint) -> None:
    """Cylinder springs at the commanded strokes: closed-valve stiffness [N/m], reference length = commanded
    length [m], zero preload (the statics find it; zero keeps a re-pose equal to a fresh build)."""
    hyd = crane.hydraulics
    for name, cyl, stroke in (("lift_cylinder", crane.lift_cylinder, point.lift_stroke_m),
                              ("jib_cylinder", crane.jib_cylinder, point.jib_stroke_m)):
        sp = springs[name]
        sp.reference_length_m = cyl.min_length_m + stroke
        sp.stiffness_n_m = hydraulic_stiffness_n_m(cyl, hyd, stroke)
        sp.preload_n = 0.0
        mbs.SetObjectParameter(sp.obj, "referenceLength", sp.reference_length_m)
        mbs.SetObjectParameter(sp.obj, "stiffness", sp.stiffness_n_m)
        mbs.SetObjectParameter(sp.obj, "force", sp.preload_n)
