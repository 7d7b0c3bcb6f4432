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

from freqmap.codegen._common import Precision, two_stage_terms
from freqmap.runtime import FrequencyMap
from freqmap.runtime.frequency_map import INPUTS

__all__ = ["GRID_POINTS_PER_AXIS", "emulate_f1", "emulate_polynomial", "measured_relative_error", "random_box_points",
           "relative_error_bound", "roundings"]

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


def relative_error_bound(fmap: FrequencyMap, prec: Precision) -> float:
    """The a-priori bound of the module docstring on |f_prec - f| / f over the validity box [-] (either form)."""
    if getattr(fmap, "poly", None) is not None:
        return _polynomial_bound(fmap, prec)
    t = two_stage_terms(fmap)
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


def measured_relative_error(fmap: FrequencyMap, prec: Precision, n: int = 20000, seed: int = 0) -> float:
    """max |f_prec - f| / f at ``n`` random points of the box (numpy emulation of the C code) [-]."""
    pts = random_box_points(fmap, n, seed)
    ref = fmap.lowest_frequency_hz(*pts.T)
    if getattr(fmap, "poly", None) is not None:
        got = emulate_polynomial(fmap, pts, prec)
    else:
        got = emulate_f1(two_stage_terms(fmap), pts, prec)
    return float(np.max(np.abs(got - ref) / ref))


# ------------------------------------------------------------------ the polynomial form (schema 3)
def _poly_t(fmap: FrequencyMap, pts: np.ndarray) -> np.ndarray:
    """t = (X, Y, T(m), s_E) at points inside the box, s_E = 0 outside the extension's jib interval."""
    p = fmap.poly
    x, y, m, s = pts.T
    lo, hi = fmap.ext_y
    tm = m if p.mass_transform == "identity" else (m + p.m_offset_kg) ** -0.5
    return np.column_stack([x, y, tm, np.where((y >= lo) & (y <= hi), s, 0.0)])


def _polynomial_bound(fmap: FrequencyMap, prec: Precision) -> float:
    """The bound for the polynomial form. Each normalised input u_i = (t_i - c_i) / h_i carries an absolute error
    eps_i <= u (2 |t_i| + |c_i|) / h_i + u |u_i| (rounding of t_i, the difference and the quotient; 3 u |t_2| more
    for the inverse-square-root mass transform); a term c prod u_i^e_i then errs by at most
    |c| (prod (|u_i| + eps_i)^e_i - prod |u_i|^e_i) plus gamma_(deg + 4) of its size (its products and the
    rounding of c), and the sum by gamma_n sum|terms|. For the target z^-1/2 the relative error is half that of z,
    plus 2 u (square root and division)."""
    p = fmap.poly
    u = prec.unit_roundoff
    t = _poly_t(fmap, _grid(fmap, GRID_POINTS_PER_AXIS))
    c, h = np.array(p.center), np.array(p.half_range)
    uu = (t - c) / h
    eps = u * (2.0 * np.abs(t) + np.abs(c)) / h + u * np.abs(uu)
    if p.mass_transform == "inverse_sqrt":
        eps[:, 2] += 3.0 * u * np.abs(t[:, 2]) / h[2]
    a = np.abs(uu)
    z = np.zeros(len(t))
    err = np.zeros(len(t))
    mag = np.zeros(len(t))
    deg = max(sum(e) for e in p.exponents)
    gamma = lambda n: n * u / (1.0 - n * u)  # noqa: E731
    for coef, e in zip(p.coefficients, p.exponents, strict=True):
        exact = np.prod([uu[:, i] ** e[i] for i in range(4)], axis=0)
        size = abs(coef) * np.prod([a[:, i] ** e[i] for i in range(4)], axis=0)
        pert = abs(coef) * np.prod([(a[:, i] + eps[:, i]) ** e[i] for i in range(4)], axis=0)
        z += coef * exact
        err += (pert - size) + gamma(deg + 4) * pert
        mag += size
    err += gamma(len(p.exponents)) * mag
    if p.target == "f":
        rel = err / np.abs(z)
    else:
        rel = 0.5 * err / np.abs(z) + 2.0 * u
    return float(np.max(rel))


def emulate_polynomial(fmap: FrequencyMap, pts: np.ndarray, prec: Precision) -> np.ndarray:
    """The C header's polynomial ``<prefix>_f1_hz`` in numpy in ``prec``, operation by operation (points in the
    box; rows X, Y, m, s_E)."""
    p, dt = fmap.poly, prec.dtype
    v = pts.astype(dt)
    lo, hi = dt(fmap.ext_y[0]), dt(fmap.ext_y[1])
    v[:, 3] = np.where((v[:, 1] >= lo) & (v[:, 1] <= hi), v[:, 3], dt(0))
    if p.mass_transform == "inverse_sqrt":
        v[:, 2] = dt(1) / np.sqrt(v[:, 2] + dt(p.m_offset_kg))
    dmax = max(max(e) for e in p.exponents)
    pw = []
    for i in range(4):
        ui = (v[:, i] - dt(p.center[i])) / dt(p.half_range[i])
        row = [np.ones_like(ui)]
        for _ in range(dmax):
            row.append(row[-1] * ui)
        pw.append(row)
    z = np.zeros(len(v), dtype=dt)
    for coef, e in zip(p.coefficients, p.exponents, strict=True):
        z = z + dt(coef) * pw[0][e[0]] * pw[1][e[1]] * pw[2][e[2]] * pw[3][e[3]]
    if p.target == "f":
        f = z
    else:
        with np.errstate(divide="ignore", invalid="ignore"):
            f = np.where(z > 0, dt(1) / np.sqrt(np.abs(z)), np.nan).astype(dt)
    f = np.where(f > dt(fmap.f_min_hz), f, dt(fmap.f_min_hz))
    return np.minimum(f, dt(fmap.f_max_hz)).astype(float)
