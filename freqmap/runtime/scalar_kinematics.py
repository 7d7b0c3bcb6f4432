"""Scalar, allocation-free crane kinematics for per-sample use on a controller (standard library only).

:mod:`freqmap.variants.kinematics` is vectorised numpy and the reference; a per-sample payload estimate cannot
afford its per-call numpy overhead (hundreds of microseconds for a full pose). This module extracts the
constants of a crane variant once and evaluates the same geometry with plain ``math`` on floats.
``tests/test_scalar_kinematics.py`` checks it against :mod:`freqmap.variants.kinematics` to 1e-12 m.

Only what the payload estimate needs is here: angles and their stroke derivatives, the centres of mass,
the tip and the lift-cylinder moment arm, with velocities and accelerations (planar rigid-body motion).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["G_M_S2", "ScalarGeometry"]

#: Gravitational acceleration [m/s^2] used by the estimators (the thesis's 9.81, eq. 3.54).
G_M_S2 = 9.81


def _circle(p0x, p0y, r0, p1x, p1y, r1, branch):
    dx, dy = p1x - p0x, p1y - p0y
    d = math.hypot(dx, dy)
    a = (r0 * r0 - r1 * r1 + d * d) / (2.0 * d)
    h2 = r0 * r0 - a * a
    if h2 < 0.0:
        return math.nan, math.nan
    h = branch * math.sqrt(h2)
    ex, ey = dx / d, dy / d
    return p0x + a * ex - h * ey, p0y + a * ey + h * ex


@dataclass(frozen=True, slots=True)
class ScalarGeometry:
    """Constants of a crane variant for scalar kinematics. Build with :meth:`from_crane`."""

    j1x: float
    j1y: float
    l16: float
    l17: float
    a16: float
    a17: float
    lift_min_m: float
    j2x: float
    j2y: float
    j8x: float
    j8y: float
    j9x: float
    j9y: float
    u3x: float
    u3y: float
    l23: float
    a23: float
    link_m: float
    coupler_m: float
    link_branch: int
    coupler_branch: int
    jib_min_m: float
    u7x: float
    u7y: float
    cm1x: float
    cm1y: float
    cm2x: float
    cm2y: float
    tipx0: float  # tip in jib frame at zero extension
    tipy: float
    cm3_back_m: float
    m1_kg: float
    m2_kg: float
    m3_kg: float
    i1_kg_m2: float
    i2_kg_m2: float
    i3_kg_m2: float

    @classmethod
    def from_crane(cls, crane) -> ScalarGeometry:
        """Extract the constants from a :class:`freqmap.variants.schema.CraneVariant`."""
        p, lb, jb, ex, fb = crane.pillar, crane.lift_boom, crane.jib_boom, crane.extension, crane.four_bar
        j1x, j1y = p.lift_pin_m
        u16x, u16y = p.lift_cylinder_pin_m[0] - j1x, p.lift_cylinder_pin_m[1] - j1y
        u7x, u7y = lb.lift_cylinder_pin_m
        u3x, u3y = jb.link_pin_m
        return cls(
            j1x=j1x, j1y=j1y, l16=math.hypot(u16x, u16y), l17=math.hypot(u7x, u7y),
            a16=math.atan2(u16y, u16x), a17=math.atan2(u7y, u7x), lift_min_m=crane.lift_cylinder.min_length_m,
            j2x=lb.jib_pin_m[0], j2y=lb.jib_pin_m[1], j8x=lb.link_pin_m[0], j8y=lb.link_pin_m[1],
            j9x=lb.jib_cylinder_pin_m[0], j9y=lb.jib_cylinder_pin_m[1],
            u3x=u3x, u3y=u3y, l23=math.hypot(u3x, u3y), a23=math.atan2(u3y, u3x),
            link_m=fb.link_length_m, coupler_m=fb.coupler_length_m, link_branch=fb.link_branch,
            coupler_branch=fb.coupler_branch, jib_min_m=crane.jib_cylinder.min_length_m,
            u7x=u7x, u7y=u7y, cm1x=lb.cm_m[0], cm1y=lb.cm_m[1], cm2x=jb.cm_m[0], cm2y=jb.cm_m[1],
            tipx0=jb.extension_base_m[0] + ex.tip_offset_m, tipy=jb.extension_base_m[1] + ex.tip_y_m,
            cm3_back_m=ex.cm_from_tip_m, m1_kg=lb.mass_kg, m2_kg=jb.mass_kg, m3_kg=ex.mass_kg,
            i1_kg_m2=lb.inertia_kg_m2, i2_kg_m2=jb.inertia_kg_m2, i3_kg_m2=ex.inertia_kg_m2)

    # ---------------------------------------------------------------- angles and their derivatives
    def lift_angle_rad(self, x: float) -> float:
        """Lift angle theta_1 [rad] for lift stroke ``x`` [m] (law of cosines; NaN if it cannot close)."""
        u = self.lift_min_m + x
        c = (self.l16 * self.l16 + self.l17 * self.l17 - u * u) / (2.0 * self.l16 * self.l17)
        return self.a16 + math.acos(c) - self.a17 if -1.0 <= c <= 1.0 else math.nan

    def fourbar_lift_frame(self, y: float) -> tuple[tuple[float, float], tuple[float, float]]:
        """Four-bar pins J10 and J3 [m] in the lift-boom frame for jib stroke ``y`` [m] (NaN if it cannot assemble)."""
        j10 = _circle(self.j9x, self.j9y, self.jib_min_m + y, self.j8x, self.j8y, self.link_m, self.link_branch)
        j3 = _circle(j10[0], j10[1], self.coupler_m, self.j2x, self.j2y, self.l23, self.coupler_branch)
        return j10, j3

    def jib_angle_rad(self, y: float) -> float:
        """Jib angle theta_2 [rad] relative to the lift boom for jib stroke ``y`` [m]."""
        _, (j3x, j3y) = self.fourbar_lift_frame(y)
        return (math.atan2(j3y - self.j2y, j3x - self.j2x) - self.a23 + math.pi) % (2.0 * math.pi) - math.pi

    def lift_angle(self, x: float) -> tuple[float, float, float]:
        """Lift angle theta_1 [rad] and its first and second derivatives w.r.t. the stroke [rad/m, rad/m^2].

        Law of cosines (Appendix C); the derivatives are analytic: with u = L_67 and a = L16 L17,
        dtheta/du = u / (a sin g), d2theta/du2 = 1/(a sin g) - u^2 cos g / (a^2 sin^3 g).
        """
        u = self.lift_min_m + x
        a = self.l16 * self.l17
        c = (self.l16 * self.l16 + self.l17 * self.l17 - u * u) / (2.0 * a)
        if not -1.0 <= c <= 1.0:
            return math.nan, math.nan, math.nan
        g = math.acos(c)
        s = math.sin(g)
        return self.a16 + g - self.a17, u / (a * s), 1.0 / (a * s) - u * u * c / (a * a * s * s * s)

    def jib_angle(self, y: float) -> tuple[float, float, float]:
        """Jib angle theta_2 [rad] and its first and second stroke derivatives [rad/m, rad/m^2].

        The derivatives are analytic: differentiating the loop-closure equations
        |J10 - J9|^2 = L910^2, |J10 - J8|^2 = l_810^2, |J3 - J10|^2 = l_103^2, |J3 - J2|^2 = l_23^2
        once and twice with respect to the stroke (dL910/dY = 1) gives two 2x2 linear systems per
        order; with r = J3 - J2 of constant length, dtheta = (r x dr)/|r|^2, d2theta = (r x d2r)/|r|^2.
        """
        lcyl = self.jib_min_m + y
        j10x, j10y = _circle(self.j9x, self.j9y, lcyl, self.j8x, self.j8y, self.link_m, self.link_branch)
        j3x, j3y = _circle(j10x, j10y, self.coupler_m, self.j2x, self.j2y, self.l23, self.coupler_branch)
        ax, ay = j10x - self.j9x, j10y - self.j9y      # cylinder direction (length lcyl)
        bx, by = j10x - self.j8x, j10y - self.j8y      # link
        cx, cy = j3x - j10x, j3y - j10y                # coupler
        rx, ry = j3x - self.j2x, j3y - self.j2y        # jib lever
        det1 = ax * by - ay * bx
        det2 = cx * ry - cy * rx
        # first order: a.d10 = lcyl, b.d10 = 0;  c.(d3 - d10) = 0, r.d3 = 0
        d10x, d10y = lcyl * by / det1, -lcyl * bx / det1
        k = cx * d10x + cy * d10y
        d3x, d3y = k * ry / det2, -k * rx / det2
        # second order: a.dd10 = 1 - |d10|^2, b.dd10 = -|d10|^2;  c.dd3 = c.dd10 - |d3 - d10|^2, r.dd3 = -|d3|^2
        n10 = d10x * d10x + d10y * d10y
        e1, e2 = 1.0 - n10, -n10
        dd10x, dd10y = (e1 * by - e2 * ay) / det1, (e2 * ax - e1 * bx) / det1
        ux, uy = d3x - d10x, d3y - d10y
        f1 = cx * dd10x + cy * dd10y - (ux * ux + uy * uy)
        f2 = -(d3x * d3x + d3y * d3y)
        dd3x, dd3y = (f1 * ry - f2 * cy) / det2, (f2 * cx - f1 * rx) / det2
        r2 = rx * rx + ry * ry
        a = math.atan2(ry, rx) - self.a23
        th = (a + math.pi) % (2.0 * math.pi) - math.pi
        return th, (rx * d3y - ry * d3x) / r2, (rx * dd3y - ry * dd3x) / r2

    # ---------------------------------------------------------------- moment arm
    def lift_moment_arm_m(self, x: float) -> float:
        """Exact lift-cylinder moment arm about J1 [m] (see :func:`freqmap.variants.kinematics.lift_moment_arm_m`)."""
        th = self.lift_angle(x)[0]
        c, s = math.cos(th), math.sin(th)
        r7x, r7y = c * self.u7x - s * self.u7y, s * self.u7x + c * self.u7y  # J7 - J1
        j6x = self.j1x + self.l16 * math.cos(self.a16)
        j6y = self.j1y + self.l16 * math.sin(self.a16)
        ex, ey = self.j1x + r7x - j6x, self.j1y + r7y - j6y
        n = math.hypot(ex, ey)
        return (r7x * ey - r7y * ex) / n

    # ---------------------------------------------------------------- joint moment about J1
    def moment_terms_about_j1(self, x, y, s_e, xd=0.0, yd=0.0, sd=0.0, xdd=0.0, ydd=0.0, sdd=0.0,
                              g_m_s2: float = G_M_S2) -> tuple[float, float]:
        """Planar Newton-Euler moment balance about J1 (eq. 3.44-3.54 for a planar crane).

        Returns ``(booms_n_m, tip_lever_m_s2)``: the moment [N m] the lift cylinder must supply to move
        the lift boom, jib and extension (inertia + gravity), and the moment per kilogram of tip mass
        [N m/kg = m^2/s^2], so that ``F_c * arm = booms + m_tip * tip_lever``.

        Derivation: angular momentum of the bodies distal to J1 about the fixed pin J1; the lift-cylinder
        force is the only external force with a moment about J1 besides gravity (jib cylinder and four-bar
        forces are internal). With g = (0, -g):
        M = sum_i [I_i alpha_i + m_i (r_i - J1) x (a_i - g)] + m_tip (r_tip - J1) x (a_tip - g).
        """
        th1, d1, dd1 = self.lift_angle(x)
        th2, d2, dd2 = self.jib_angle(y)
        w1 = d1 * xd
        al1 = dd1 * xd * xd + d1 * xdd
        wa = w1 + d2 * yd
        ala = al1 + dd2 * yd * yd + d2 * ydd
        c1, s1 = math.cos(th1), math.sin(th1)
        ta = th1 + th2
        ca, sa = math.cos(ta), math.sin(ta)

        # lift boom CM relative to J1: rho = R(th1) u; a = alpha x rho - w^2 rho
        r1x, r1y = c1 * self.cm1x - s1 * self.cm1y, s1 * self.cm1x + c1 * self.cm1y
        a1x, a1y = -al1 * r1y - w1 * w1 * r1x, al1 * r1x - w1 * w1 * r1y
        # J2 relative to J1 and its acceleration
        r2x, r2y = c1 * self.j2x - s1 * self.j2y, s1 * self.j2x + c1 * self.j2y
        a2x, a2y = -al1 * r2y - w1 * w1 * r2x, al1 * r2x - w1 * w1 * r2y

        g = g_m_s2
        w2 = wa * wa
        # jib CM (rotates with the jib): rho = R(ta) u, a = a_J2 + alpha x rho - w^2 rho
        px, py = ca * self.cm2x - sa * self.cm2y, sa * self.cm2x + ca * self.cm2y
        m2 = (r2x + px) * (a2y + ala * px - w2 * py + g) - (r2y + py) * (a2x - ala * py - w2 * px)
        # extension CM and tip slide with s_E along the jib axis e = (ca, sa): add Coriolis 2 w x (ds e)
        # and the relative acceleration dds e
        cor_x, cor_y = -2.0 * wa * sd * sa + sdd * ca, 2.0 * wa * sd * ca + sdd * sa
        tipx = self.tipx0 + s_e
        ux = tipx - self.cm3_back_m
        px, py = ca * ux - sa * self.tipy, sa * ux + ca * self.tipy
        m3 = ((r2x + px) * (a2y + ala * px - w2 * py + cor_y + g)
              - (r2y + py) * (a2x - ala * py - w2 * px + cor_x))
        px, py = ca * tipx - sa * self.tipy, sa * tipx + ca * self.tipy
        lever = ((r2x + px) * (a2y + ala * px - w2 * py + cor_y + g)
                 - (r2y + py) * (a2x - ala * py - w2 * px + cor_x))
        m1 = r1x * (a1y + g) - r1y * a1x  # (r - J1) x (a - g), z component
        booms = (self.i1_kg_m2 * al1 + self.m1_kg * m1 + self.i2_kg_m2 * ala + self.m2_kg * m2
                 + self.i3_kg_m2 * ala + self.m3_kg * m3)
        return booms, lever

    def positions(self, x: float, y: float, s_e: float) -> dict[str, tuple[float, float]]:
        """Global positions [m] of cm1, cm2, cm3 and the tip j5 (for tests and diagnostics)."""
        th1 = self.lift_angle(x)[0]
        ta = th1 + self.jib_angle(y)[0]
        c1, s1, ca, sa = math.cos(th1), math.sin(th1), math.cos(ta), math.sin(ta)
        j2x = self.j1x + c1 * self.j2x - s1 * self.j2y
        j2y = self.j1y + s1 * self.j2x + c1 * self.j2y

        def jib(ux, uy):
            return j2x + ca * ux - sa * uy, j2y + sa * ux + ca * uy

        tipx = self.tipx0 + s_e
        return {"cm1": (self.j1x + c1 * self.cm1x - s1 * self.cm1y, self.j1y + s1 * self.cm1x + c1 * self.cm1y),
                "cm2": jib(self.cm2x, self.cm2y), "cm3": jib(tipx - self.cm3_back_m, self.tipy),
                "j5": jib(tipx, self.tipy)}
