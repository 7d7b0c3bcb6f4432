"""Planar crane kinematics: strokes <-> angles, joint and CM positions, lift-cylinder moment arm.

Pure functions, vectorised over numpy arrays (any broadcastable shapes); points are returned with a
trailing axis of length 2 (x, y) in the global frame of :mod:`freqmap.variants.schema` (origin at the pillar
base, x towards the boom, y up). Angles are in radians in every function; ``*_deg`` helpers exist only
for printing.

Conventions
-----------
* ``lift_angle`` theta_1: angle of the lift-boom frame x axis above the horizontal (Appendix B, T_12).
  Appendix A calls it "the angle between pillar and the lift boom" and lists -25, 0, 25, 45 deg.
* ``jib_angle`` theta_2: angle of the jib frame x axis relative to the lift-boom frame x axis, negative
  when the jib folds down (Appendix A: "angle between the lift and jib boom", -15 ... -120 deg).
  Appendix B writes the same rotation as -theta_2 with theta_2 > 0.
* Lift angle from lift stroke by the law of cosines in triangle J1-J6-J7 (Appendix C, alpha_L); jib
  angle through the four-bar J9-J10 (cylinder), J8-J10 (link), J10-J3 (coupler), J3-J2 (jib lever),
  solved as two circle intersections (the same mechanism as Appendix C's epsilon_3..epsilon_9 chain,
  but without its misprinted epsilon_7, whose law of cosines mixes the cylinder length L_910 into the
  triangle J10-J8-J2 where the link length L_810 belongs).
* Joint chain (Appendix B, eq. 3.31-3.43) written the usual way, each translation expressed in the frame
  of the body it belongs to: J2 = J1 + R(theta_1) u_12, J3 = J2 + R(theta_1 + theta_2) u_23,
  J4 = J3 + R(...) u_34, J5 = J4 + R(...) [tip_offset + s_E, tip_y]. As printed, Appendix B puts each
  body's rotation into the *next* matrix (T_12 carries theta_1 but its translation 1-2 is not rotated),
  which would leave J2 fixed while the boom turns; the printed numbers are kept, the order is fixed.

Interpretation of the printed TJ71F72 geometry (tested in ``tests/variants/test_kinematics.py``)
-----------------------------------------------------------------------------------------------
Appendix A's stroke grids were evidently generated from target angles with the author's kinematics,
so they are the strongest evidence of the geometry behind the eigendata:

* Lift: with Table 3.2 as printed, J7 = (0.365, -0.085) below the boom axis and J6 = (0.192, 0.6), the
  Appendix A strokes X = [0.185, 0.33, 0.49, 0.61] give lift angles 25-31 deg above the listed -25, 0,
  25, 45 deg. Reading 1-7_y as +0.085 (which Appendix C's alpha_L formula does implicitly when its
  epsilon_2 is taken with sign) brings them within 4.8 deg, but one parameter then cannot fit all four.
  Moving the pillar-side pin J6 down to y = 0.4533 m (|J1 J6| = 1.374 m instead of the printed
  1.233 m; 0-6_y printed 0.6) with everything else as printed reproduces all four angles within
  0.35 deg. We take that reading: one corrected figure, exact agreement, geometric sign kept.
* Jib: the printed four-bar gives -23.3, -53.0, -68.6, -101.5, -136.3 deg at the Appendix A strokes
  (listed: -15, -45, -60, -90, -120), 8-16 deg too far down, and -91.2 deg at Y = 0.54 m, which
  agrees with section 4.3 ("passes 90 deg at 0.54 m"). Appendix A and section 4.3 contradict each
  other (the Appendix A list puts -90 deg at 0.59 m, and -81 deg at 0.54 m by interpolation). We follow
  Appendix A, whose poses the eigendata belong to: a jib-cylinder zero-stroke length of 1.0787 m
  instead of Table 3.3's 1.134 m (i.e. Appendix A's jib strokes read 55 mm longer than the pin-to-pin
  definition, as from a transducer zero or cushion offset) brings all five within 1.3 deg. Section 4.3's
  statement is then off by about 9 deg; it is a remark on a field drive read off a plot.

The variant file keeps the printed values, the values used and these reasons (``printed``/``note``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from freqmap.errors import ValidationError
from freqmap.variants.schema import CraneVariant

__all__ = [
    "EXTENSION_ANGLE_TOL_DEG",
    "Pose",
    "circle_intersection",
    "extension_jib_stroke_range_m",
    "fourbar_lift_frame",
    "jib_angle_rad",
    "jib_stroke_from_angle_m",
    "jib_stroke_interval_for_angles_m",
    "lift_angle_rad",
    "lift_moment_arm_m",
    "lift_stroke_from_angle_m",
    "lift_transmission_angle_rad",
    "pose",
    "pose_from_angles",
    "require_in_workspace",
    "rot",
    "workspace_check",
]

ArrayLike = float | np.ndarray


# --------------------------------------------------------------------------------------------------
# Small vector helpers (trailing axis = (x, y))
# --------------------------------------------------------------------------------------------------
def rot(angle_rad: ArrayLike, v: np.ndarray) -> np.ndarray:
    """Rotate planar vector(s) ``v`` [m] by ``angle_rad`` [rad] (counter-clockwise)."""
    a = np.asarray(angle_rad, dtype=float)[..., None]
    v = np.asarray(v, dtype=float)
    c, s = np.cos(a), np.sin(a)
    return np.concatenate([c * v[..., :1] - s * v[..., 1:], s * v[..., :1] + c * v[..., 1:]], axis=-1)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def _norm(a: np.ndarray) -> np.ndarray:
    return np.hypot(a[..., 0], a[..., 1])


def _angle(v: np.ndarray) -> np.ndarray:
    return np.arctan2(v[..., 1], v[..., 0])


def circle_intersection(p0: np.ndarray, r0: ArrayLike, p1: np.ndarray, r1: ArrayLike,
                        branch: int) -> np.ndarray:
    """Intersection of circles (p0, r0) and (p1, r1) on side ``branch`` of the line p0 -> p1.

    ``branch = +1`` returns the point to the left of the directed line p0 -> p1. Where the circles do
    not meet (mechanism cannot assemble) the result is NaN.
    """
    p0 = np.asarray(p0, dtype=float)
    p1 = np.asarray(p1, dtype=float)
    r0 = np.asarray(r0, dtype=float)
    r1 = np.asarray(r1, dtype=float)
    d_vec = p1 - p0
    d = _norm(d_vec)
    a = (r0**2 - r1**2 + d**2) / (2.0 * d)
    h2 = r0**2 - a**2
    with np.errstate(invalid="ignore"):
        h = np.where(h2 >= 0.0, np.sqrt(np.maximum(h2, 0.0)), np.nan)
    e = d_vec / d[..., None]
    n = np.stack([-e[..., 1], e[..., 0]], axis=-1)
    return p0 + a[..., None] * e + (branch * h)[..., None] * n


# --------------------------------------------------------------------------------------------------
# Lift: stroke <-> angle (law of cosines, Appendix C)
# --------------------------------------------------------------------------------------------------
def _lift_consts(c: CraneVariant) -> tuple[float, float, float, float]:
    j1 = np.array(c.pillar.lift_pin_m)
    u16 = np.array(c.pillar.lift_cylinder_pin_m) - j1
    u17 = np.array(c.lift_boom.lift_cylinder_pin_m)
    return float(_norm(u16)), float(_norm(u17)), float(_angle(u16)), float(_angle(u17))


def lift_angle_rad(crane: CraneVariant, lift_stroke_m: ArrayLike) -> np.ndarray:
    """Lift angle theta_1 [rad] from the lift-cylinder stroke [m] (Appendix C, alpha_L).

    L_67 = min_length + stroke; the angle at J1 of triangle J1-J6-J7 follows from the law of cosines.
    NaN where the triangle cannot close.
    """
    l16, l17, a16, a17 = _lift_consts(crane)
    l67 = crane.lift_cylinder.min_length_m + np.asarray(lift_stroke_m, dtype=float)
    cosg = (l16**2 + l17**2 - l67**2) / (2.0 * l16 * l17)
    with np.errstate(invalid="ignore"):
        gamma = np.where(np.abs(cosg) <= 1.0, np.arccos(np.clip(cosg, -1.0, 1.0)), np.nan)
    # J7 lies counter-clockwise of J6 seen from J1 (the cylinder pushes the boom up)
    return a16 + gamma - a17


def lift_stroke_from_angle_m(crane: CraneVariant, lift_angle: ArrayLike) -> np.ndarray:
    """Inverse of :func:`lift_angle_rad`: lift stroke [m] for lift angle theta_1 [rad]."""
    j1 = np.array(crane.pillar.lift_pin_m)
    j6 = np.array(crane.pillar.lift_cylinder_pin_m)
    j7 = j1 + rot(lift_angle, np.array(crane.lift_boom.lift_cylinder_pin_m))
    return _norm(j7 - j6) - crane.lift_cylinder.min_length_m


# --------------------------------------------------------------------------------------------------
# Jib: stroke <-> angle through the four-bar (Appendix C)
# --------------------------------------------------------------------------------------------------
def _fourbar_points(c: CraneVariant) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    lb = c.lift_boom
    return (np.array(lb.jib_pin_m), np.array(lb.link_pin_m), np.array(lb.jib_cylinder_pin_m),
            np.array(c.jib_boom.link_pin_m))


def fourbar_lift_frame(crane: CraneVariant, jib_stroke_m: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """Four-bar pins J10 and J3 [m] in the lift-boom frame for a jib stroke [m]."""
    j2, j8, j9, u23 = _fourbar_points(crane)
    fb = crane.four_bar
    l910 = crane.jib_cylinder.min_length_m + np.asarray(jib_stroke_m, dtype=float)
    shape = l910.shape
    j10 = circle_intersection(np.broadcast_to(j9, shape + (2,)), l910, np.broadcast_to(j8, shape + (2,)),
                              fb.link_length_m, fb.link_branch)
    j3 = circle_intersection(j10, fb.coupler_length_m, np.broadcast_to(j2, shape + (2,)), float(_norm(u23)),
                             fb.coupler_branch)
    return j10, j3


def jib_angle_rad(crane: CraneVariant, jib_stroke_m: ArrayLike) -> np.ndarray:
    """Jib angle theta_2 [rad] relative to the lift boom from the jib-cylinder stroke [m].

    NaN where the four-bar cannot assemble.
    """
    j2, _, _, u23 = _fourbar_points(crane)
    _, j3 = fourbar_lift_frame(crane, jib_stroke_m)
    return _wrap(_angle(j3 - j2) - _angle(u23))


def jib_stroke_from_angle_m(crane: CraneVariant, jib_angle: ArrayLike) -> np.ndarray:
    """Inverse of :func:`jib_angle_rad`: jib stroke [m] for jib angle theta_2 [rad]."""
    j2, j8, j9, u23 = _fourbar_points(crane)
    fb = crane.four_bar
    th = np.asarray(jib_angle, dtype=float)
    j3 = j2 + rot(th, u23)
    shape = th.shape
    cands = [circle_intersection(np.broadcast_to(j8, shape + (2,)), fb.link_length_m, j3,
                                 fb.coupler_length_m, b) for b in (1, -1)]
    # keep the candidate on the configured assembly branches (same as the forward solution)
    ok = []
    for j10 in cands:
        side_link = np.sign(_cross(j8 - j9, j10 - j9))
        side_coupler = np.sign(_cross(j2 - j10, j3 - j10))
        ok.append((side_link == fb.link_branch) & (side_coupler == fb.coupler_branch))
    j10 = np.where(ok[0][..., None], cands[0], np.where(ok[1][..., None], cands[1], np.nan))
    return _norm(j10 - j9) - crane.jib_cylinder.min_length_m


def _wrap(a: np.ndarray) -> np.ndarray:
    return (np.asarray(a) + np.pi) % (2.0 * np.pi) - np.pi


# --------------------------------------------------------------------------------------------------
# Full pose (Appendix B chain, eq. 3.31-3.43)
# --------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Pose:
    """Global positions [m] (trailing axis x, y) and angles [rad] of a crane pose.

    Joint names follow the thesis's Figure 3.9: J1 lift pin, J2 jib pin, J3 coupler pin on the jib,
    J4 extension base (front slide bearing), J5 tip, J6/J7 lift-cylinder pins, J8 link pivot, J9 jib-
    cylinder base, J10 link/coupler/cylinder pin. ``cm1..cm3`` are the lift boom, jib and extension
    centres of mass; ``rear_bearing`` is the extension's inner slide pad.
    """

    lift_angle_rad: np.ndarray
    jib_angle_rad: np.ndarray
    extension_m: np.ndarray
    j1: np.ndarray
    j2: np.ndarray
    j3: np.ndarray
    j4: np.ndarray
    j5: np.ndarray
    j6: np.ndarray
    j7: np.ndarray
    j8: np.ndarray
    j9: np.ndarray
    j10: np.ndarray
    cm1: np.ndarray
    cm2: np.ndarray
    cm3: np.ndarray
    rear_bearing: np.ndarray

    @property
    def jib_absolute_angle_rad(self) -> np.ndarray:
        """Jib frame x axis above the horizontal, theta_1 + theta_2 [rad]."""
        return self.lift_angle_rad + self.jib_angle_rad

    def points(self) -> dict[str, np.ndarray]:
        """All named points as a dict."""
        return {k: getattr(self, k) for k in ("j1", "j2", "j3", "j4", "j5", "j6", "j7", "j8", "j9", "j10",
                                              "cm1", "cm2", "cm3", "rear_bearing")}


def pose_from_angles(crane: CraneVariant, lift_angle: ArrayLike, jib_angle: ArrayLike,
                     extension_m: ArrayLike = 0.0) -> Pose:
    """Global pose from lift angle theta_1 [rad], jib angle theta_2 [rad] and extension s_E [m].

    The four-bar pin J10 is found from the jib angle (inverse four-bar), so this is exact for any
    assemblable angle pair.
    """
    th1, th2, s_e = np.broadcast_arrays(np.asarray(lift_angle, float), np.asarray(jib_angle, float),
                                        np.asarray(extension_m, float))
    lb, jb, ex = crane.lift_boom, crane.jib_boom, crane.extension
    j1 = np.broadcast_to(np.array(crane.pillar.lift_pin_m), th1.shape + (2,))
    j6 = np.broadcast_to(np.array(crane.pillar.lift_cylinder_pin_m), th1.shape + (2,))
    th_j = th1 + th2

    def on_lift(u):  # eq. 3.31 for a point of the lift boom
        return j1 + rot(th1, np.array(u))

    j2 = on_lift(lb.jib_pin_m)
    def on_jib(u):
        return j2 + rot(th_j, np.array(u))

    j3 = on_jib(jb.link_pin_m)                                       # eq. 3.37
    j4 = on_jib(jb.extension_base_m)                                 # eq. 3.38
    tip_local = np.stack([jb.extension_base_m[0] + ex.tip_offset_m + s_e,
                          np.full_like(s_e, jb.extension_base_m[1] + ex.tip_y_m)], axis=-1)
    j5 = j2 + rot(th_j, tip_local)                                   # eq. 3.42
    cm3_local = tip_local - np.array([ex.cm_from_tip_m, 0.0])
    rear_local = tip_local - np.array([ex.rear_bearing_from_tip_m, 0.0])
    # J10 from the inverse four-bar in the lift frame
    stroke = jib_stroke_from_angle_m(crane, th2)
    j10_l, _ = fourbar_lift_frame(crane, stroke)
    return Pose(lift_angle_rad=th1, jib_angle_rad=th2, extension_m=s_e,
                j1=j1, j2=j2, j3=j3, j4=j4, j5=j5, j6=j6,
                j7=on_lift(lb.lift_cylinder_pin_m),                    # eq. 3.43
                j8=on_lift(lb.link_pin_m), j9=on_lift(lb.jib_cylinder_pin_m),
                j10=j1 + rot(th1, j10_l),
                cm1=on_lift(lb.cm_m),                                  # eq. 3.39
                cm2=on_jib(jb.cm_m),                                   # eq. 3.40
                cm3=j2 + rot(th_j, cm3_local),                         # eq. 3.41
                rear_bearing=j2 + rot(th_j, rear_local))


def pose(crane: CraneVariant, lift_stroke_m: ArrayLike, jib_stroke_m: ArrayLike,
         extension_m: ArrayLike = 0.0) -> Pose:
    """Global pose from lift stroke X [m], jib stroke Y [m] and extension s_E [m]."""
    return pose_from_angles(crane, lift_angle_rad(crane, lift_stroke_m), jib_angle_rad(crane, jib_stroke_m),
                            extension_m)


# --------------------------------------------------------------------------------------------------
# Lift cylinder moment arm and force transmission angle (Figure 3.10, eq. 3.53)
# --------------------------------------------------------------------------------------------------
def lift_transmission_angle_rad(crane: CraneVariant, lift_stroke_m: ArrayLike) -> np.ndarray:
    """Force transmission angle beta [rad] between the lift cylinder axis J6->J7 and the lever J1->J7."""
    p = pose_from_angles(crane, lift_angle_rad(crane, lift_stroke_m), 0.0)
    a = p.j7 - p.j6
    b = p.j7 - p.j1
    return np.arccos(np.clip(np.sum(a * b, axis=-1) / (_norm(a) * _norm(b)), -1.0, 1.0))


def lift_moment_arm_m(crane: CraneVariant, lift_stroke_m: ArrayLike) -> np.ndarray:
    """Exact moment arm [m] of the lift-cylinder force about J1: |J1 J7| sin(beta).

    A cylinder force F [N] (positive pushing) gives the moment F * arm [N m] lifting the boom; by virtual work
    the arm also equals d(cylinder length)/d(theta_1) [m/rad].
    The thesis's eq. 3.53 uses F sin(beta) (J7_x - J1_x) instead, an approximation of the same.
    """
    p = pose_from_angles(crane, lift_angle_rad(crane, lift_stroke_m), 0.0)
    e = (p.j7 - p.j6) / _norm(p.j7 - p.j6)[..., None]
    return _cross(p.j7 - p.j1, e)


# --------------------------------------------------------------------------------------------------
# Workspace check (strokes in range, extension only for jib angles 0 .. -90 deg, section 3.2.2)
# --------------------------------------------------------------------------------------------------
def jib_stroke_interval_for_angles_m(crane: CraneVariant, jib_angle_range_rad: tuple[float, float]) -> tuple[float, float]:
    """Jib-stroke interval [m] whose jib angles lie in ``jib_angle_range_rad`` (monotone four-bar)."""
    s = np.sort(jib_stroke_from_angle_m(crane, np.asarray(jib_angle_range_rad, dtype=float)))
    return float(s[0]), float(s[1])


#: Tolerance [deg] on the extension jib-angle range: the printed geometry is reconstructed to about 1 deg
#: (Appendix A labels Y = 0.59 m as -90 deg; the kinematics give -90.19 deg).
EXTENSION_ANGLE_TOL_DEG = 0.5


def extension_jib_stroke_range_m(crane: CraneVariant) -> tuple[float, float]:
    """Jib-stroke interval [m] in which extension is allowed (the variant's jib-angle range, with
    :data:`EXTENSION_ANGLE_TOL_DEG`)."""
    lo, hi = np.radians(np.asarray(crane.workspace.extension_jib_angle_range_deg)
                        + np.array([-EXTENSION_ANGLE_TOL_DEG, EXTENSION_ANGLE_TOL_DEG]))
    return jib_stroke_interval_for_angles_m(crane, (lo, hi))


def workspace_check(crane: CraneVariant, lift_stroke_m: ArrayLike, jib_stroke_m: ArrayLike,
                    extension_m: ArrayLike = 0.0, tip_mass_kg: ArrayLike | None = None,
                    tol_m: float = 1e-9) -> tuple[np.ndarray, np.ndarray]:
    """Check operating points against the variant's workspace.

    Returns
    -------
    ok : ndarray of bool
    reason : ndarray of str
        ``""`` where ok, else the first violated rule with values and the allowed range.
    """
    x, y, s, m = np.broadcast_arrays(np.asarray(lift_stroke_m, float), np.asarray(jib_stroke_m, float),
                                     np.asarray(extension_m, float),
                                     np.asarray(0.0 if tip_mass_kg is None else tip_mass_kg, float))
    out_shape = x.shape
    x, y, s, m = (np.atleast_1d(a) for a in (x, y, s, m))
    reason = np.full(x.shape, "", dtype=object)

    def flag(bad: np.ndarray, text) -> None:
        for idx in zip(*np.nonzero(bad & (reason == "")), strict=True):
            reason[idx] = text(idx)

    lx, hx = crane.lift_cylinder.stroke_range_m
    ly, hy = crane.jib_cylinder.stroke_range_m
    le, he = crane.extension.extension_range_m
    lm, hm = crane.tip.tip_mass_range_kg
    finite = np.isfinite(x) & np.isfinite(y) & np.isfinite(s) & np.isfinite(m)
    flag(~finite, lambda i: "non-finite input")
    flag((x < lx - tol_m) | (x > hx + tol_m), lambda i: f"lift_stroke_m={x[i]:.4g} outside [{lx:g}, {hx:g}] m")
    flag((y < ly - tol_m) | (y > hy + tol_m), lambda i: f"jib_stroke_m={y[i]:.4g} outside [{ly:g}, {hy:g}] m")
    flag((s < le - tol_m) | (s > he + tol_m), lambda i: f"extension_m={s[i]:.4g} outside [{le:g}, {he:g}] m")
    flag((m < lm) | (m > hm), lambda i: f"tip_mass_kg={m[i]:.4g} outside [{lm:g}, {hm:g}] kg")
    th2 = np.degrees(jib_angle_rad(crane, np.where(finite, y, ly)))
    a_lo, a_hi = crane.workspace.extension_jib_angle_range_deg
    flag(np.isnan(th2), lambda i: f"four-bar cannot assemble at jib_stroke_m={y[i]:.4g}")
    tol = EXTENSION_ANGLE_TOL_DEG
    flag((s > tol_m) & ((th2 < a_lo - tol) | (th2 > a_hi + tol)),
         lambda i: f"extension_m={s[i]:.4g} > 0 needs a jib angle in [{a_lo:g}, {a_hi:g}] deg, "
                   f"got {th2[i]:.1f} deg (section 3.2.2)")
    return (reason == "").reshape(out_shape), reason.reshape(out_shape)


def require_in_workspace(crane: CraneVariant, lift_stroke_m: float, jib_stroke_m: float,
                         extension_m: float = 0.0, tip_mass_kg: float | None = None) -> None:
    """Raise :class:`ValidationError` if a single operating point fails :func:`workspace_check`."""
    ok, reason = workspace_check(crane, lift_stroke_m, jib_stroke_m, extension_m, tip_mass_kg)
    if not bool(ok):
        raise ValidationError(f"operating point outside the workspace of '{crane.name}': {reason.item()}")
