"""How far a map evaluated in a lower precision can be from the double map: an a-priori bound and a measurement.

The generated code evaluates the two-stage map (eq. 3.22-3.23) in the order of the C header's ``<prefix>_f1_hz``:
stage-1 monomials ``p_j = X^ix_j Y^iy_j`` by repeated multiplication, ``s_k = sum_j a_kj p_j``,
``F = sum_k pow(m_e, e_k) s_k``, then ``- k_E s_E`` (eq. 3.23). In a precision with unit round-off u, every
rounded operation multiplies its result by (1 + delta), |delta| <= u, and so does the rounding of each input and
coefficient to that precision. Each term of the flat sum ``F = sum_kj a_kj m_e^e_k X^ix_j Y^iy_j - k_E s_E``
then carries at most N such factors, so (Higham, *Accuracy and Stability of Numerical Algorithms*, 2nd ed.,
lemma 3.1 and section 3.1)::

    |F_float - F| <= gamma_N * sum |terms|,   gamma_N = N u / (1 - N u)

with N counting the roundings on the longest path: coefficient (1), inputs X, Y, m and the sum m + m_offset (each
raised to its power: ``ix + iy`` and ``|e_k| + 1``), the ``ix + iy - 1`` and product multiplications, ``a * p``
(1), the stage-1 sum (``n_1 - 1``), ``pow`` (2: glibc's powf and pow are within 1 ulp, counted twice), the
product with ``s_k`` (1), the stage-2 sum (``n_2 - 1``) and the extension term (3), plus the floor and cap, which
only move F towards the band and cost nothing. The relative bound ``gamma_N sum|terms| / F`` is taken as its
maximum over a grid of the validity box (9 values per input and the corners); it is smooth there (F > 0 and no
cancellation beyond what sum|terms| / F shows).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from freqmap.codegen._common import Precision
from freqmap.runtime import FrequencyMap
from freqmap.runtime.frequency_map import INPUTS

__all__ = ["GRID_POINTS_PER_AXIS", "emulate_f1", "measured_relative_error", "random_box_points", "relative_error_bound",
           "roundings"]

#: Grid values per input over which the a-priori relative bound is maximised.
GRID_POINTS_PER_AXIS = 9


def _grid(fmap: FrequencyMap, n: int) -> np.ndarray:
    axes = [np.linspace(*fmap.box[k], n if fmap.box[k][0] < fmap.box[k][1] else 1) for k in INPUTS]
    return np.stack([g.ravel() for g in np.meshgrid(*axes, indexing="ij")], axis=1)


def roundings(t: dict[str, Any]) -> int:
    """N of the module docstring: roundings on the longest path of the two-stage evaluation."""
    deg = max(i + j for i, j in zip(t["ix"], t["iy"], strict=True))
    e_max = max(abs(e) for e in t["e2"])
    n1, n2 = len(t["ix"]), len(t["e2"])
    return int(1 + 2 * deg + 1 + int(np.ceil(e_max + 1.0)) + 1 + (n1 - 1) + 2 + 1 + (n2 - 1) + 3)


def _abs_terms(t: dict[str, Any], pts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(F before floor and cap, sum of |terms|) at points (rows X, Y, m, s_E), inside the box."""
    x, y, m, s = pts.T
    me = m + t["m_offset_kg"]
    f = np.zeros(len(pts))
    mag = np.zeros(len(pts))
    for k, e in enumerate(t["e2"]):
        mk = me ** e
        for j, (ix, iy) in enumerate(zip(t["ix"], t["iy"], strict=True)):
            term = t["a"][k][j] * mk * x ** ix * y ** iy
            f += term
            mag += np.abs(term)
    lo, hi = t["ext_y"]
    ext = np.where((y >= lo) & (y <= hi), t["k_e_hz_per_m"] * s, 0.0)
    return f - ext, mag + np.abs(ext)


def relative_error_bound(t: dict[str, Any], fmap: FrequencyMap, prec: Precision) -> float:
    """The a-priori bound of the module docstring on |f_prec - f| / f over the validity box [-]."""
    n = roundings(t)
    u = prec.unit_roundoff
    gamma = n * u / (1.0 - n * u)
    f, mag = _abs_terms(t, _grid(fmap, GRID_POINTS_PER_AXIS))
    f_clip = np.clip(f, fmap.f_min_hz, fmap.f_max_hz)
    # floor and cap: |clip(a) - clip(b)| <= |a - b|, divided by the clipped value the user sees
    return float(np.max(gamma * mag / f_clip))


def emulate_f1(t: dict[str, Any], pts: np.ndarray, prec: Precision) -> np.ndarray:
    """The C header's ``<prefix>_f1_hz`` evaluated in numpy in ``prec``, operation by operation (points inside
    the box; rows X, Y, m, s_E)."""
    dt = prec.dtype
    v = pts.astype(dt)
    x, y, m, s = v.T
    me = m + dt(t["m_offset_kg"])
    p = []
    for ix, iy in zip(t["ix"], t["iy"], strict=True):
        px = np.ones_like(x)
        for _ in range(ix):
            px = px * x
        py = np.ones_like(y)
        for _ in range(iy):
            py = py * y
        p.append(px * py)
    f = np.zeros_like(x)
    for k, e in enumerate(t["e2"]):
        sk = np.zeros_like(x)
        for j in range(len(p)):
            sk = sk + dt(t["a"][k][j]) * p[j]
        f = f + np.power(me, dt(e)) * sk
    lo, hi = dt(t["ext_y"][0]), dt(t["ext_y"][1])
    f = np.where((y >= lo) & (y <= hi), f - dt(t["k_e_hz_per_m"]) * s, f)
    f = np.where(f > dt(t["f_min_hz"]), f, dt(t["f_min_hz"]))
    return np.minimum(f, dt(t["f_max_hz"])).astype(float)


def random_box_points(fmap: FrequencyMap, n: int, seed: int = 0) -> np.ndarray:
    """``n`` points uniform over the validity box (rows X, Y, m, s_E), reproducible by ``seed``."""
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(*fmap.box[k], n) for k in INPUTS])


def measured_relative_error(t: dict[str, Any], fmap: FrequencyMap, prec: Precision, n: int = 20000,
                            seed: int = 0) -> float:
    """max |f_prec - f| / f at ``n`` random points of the box (numpy emulation of the C code) [-]."""
    pts = random_box_points(fmap, n, seed)
    ref = fmap.lowest_frequency_hz(*pts.T)
    return float(np.max(np.abs(emulate_f1(t, pts, prec) - ref) / ref))
