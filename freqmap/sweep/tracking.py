"""Mode tracking along the snake path: is the lowest mode at a point the same mode as at its neighbour?

Every ok point is compared with the previous ok point in snake order (its grid neighbour unless points in
between were skipped or failed): the MAC of the two mode-1 shapes, the mode family, and the change of f1.
A flag does not remove the point; the fit can leave flagged points out (``fit.exclude_mode_flagged``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

__all__ = ["MASS_STEP_F1_RISE_MAX_RATIO", "ModeTracker", "TrackedPoint", "mac", "mode_family"]

#: More tip mass at the same pose must not raise f1 (Rayleigh quotient: added mass, same stiffness) by more than this.
MASS_STEP_F1_RISE_MAX_RATIO = 0.01


def mac(a: Sequence[float], b: Sequence[float]) -> float:
    """Modal assurance criterion ``|a.b|^2 / ((a.a)(b.b))`` [-] of two real mode-shape vectors (NaN if undefined)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    if a.size == 0 or a.shape != b.shape:
        return math.nan
    den = float(a @ a) * float(b @ b)
    return math.nan if den <= 0 else float((a @ b) ** 2 / den)


def mode_family(label: str) -> str:
    """Family of a mode label: the part before ``/`` (``'lift-cylinder/tip bounce'`` -> ``'lift-cylinder'``).

    :mod:`freqmap.model` labels modes ``'<strain part>/<moving part> <bounce|sway>'``; the moving part and the
    direction change smoothly over the grid (e.g. jib -> tip as the tip mass grows), the part holding most
    strain energy is what identifies the physical mode.
    """
    return str(label).split("/", 1)[0].strip()


@dataclass(frozen=True)
class TrackedPoint:
    """What the tracking keeps of an ok point: id, mode-1 shape, f1 [Hz], label, tip mass [kg], pose [m]."""

    point_id: int
    shape: Sequence[float]
    f1_hz: float
    label: str
    tip_mass_kg: float
    pose: tuple[float, float, float]  # lift stroke, jib stroke, extension [m]


class ModeTracker:
    """Compares each ok point with the previous ok point (state: that point).

    Parameters
    ----------
    mac_min : float
        A MAC [-] below this is flagged.
    f1_jump_max_ratio : float
        A relative f1 change [-] above this between neighbouring poses is flagged.
    """

    def __init__(self, mac_min: float, f1_jump_max_ratio: float) -> None:
        self.mac_min = mac_min
        self.f1_jump_max_ratio = f1_jump_max_ratio
        self.prev: TrackedPoint | None = None

    def step(self, cur: TrackedPoint) -> tuple[float, str]:
        """Track the next ok point; returns its MAC with the previous ok point [-] (NaN for the first) and its flag.

        The flag names a MAC below ``mac_min``, a change of the mode family (:func:`mode_family`), a relative
        f1 jump above ``f1_jump_max_ratio`` between neighbouring poses, or (between two tip masses at the same
        pose, where large drops are physical) an f1 that rises by more than :data:`MASS_STEP_F1_RISE_MAX_RATIO`
        with the added mass; ``""`` when nothing is wrong.
        """
        prev, self.prev = self.prev, cur
        if prev is None:
            return math.nan, ""
        m_prev = mac(prev.shape, cur.shape)
        why = []
        if math.isfinite(m_prev) and m_prev < self.mac_min:
            why.append(f"MAC {m_prev:.2f} < {self.mac_min:g} vs point {prev.point_id}")
        if prev.label and cur.label and mode_family(prev.label) != mode_family(cur.label):
            why.append(f"mode family {prev.label} -> {cur.label}")
        ratio = (cur.f1_hz - prev.f1_hz) / prev.f1_hz
        if cur.pose == prev.pose:  # a step in tip mass only: f1 must not rise
            if cur.tip_mass_kg > prev.tip_mass_kg and ratio > MASS_STEP_F1_RISE_MAX_RATIO:
                why.append(f"f1 rose {100 * ratio:.1f} % with tip mass vs point {prev.point_id}")
        elif abs(ratio) > self.f1_jump_max_ratio:
            why.append(f"f1 jump {100 * abs(ratio):.0f} % vs point {prev.point_id}")
        return m_prev, "; ".join(why)
