"""Polynomial frequency maps over all four inputs, the extension a fitted variable (issue 24).

A :class:`PolyBasis` is one candidate of the family the fit chooses from by k-fold cross validation
(:mod:`freqmap.fit.selection`); the thesis's two-stage form (eq. 3.14-3.23, :mod:`freqmap.fit.surface`) is the
family's ``"thesis"`` member. Generic evaluation form (what the coefficient file stores, the runtime
evaluates and the C / Structured Text exporters generate code from):

1. inputs ``v = (X, Y, m, s_E)`` = lift stroke [m], jib stroke [m], total tip mass [kg], extension [m], each
   clamped to the validity box (and ``s_E = 0`` where the workspace allows no extension);
2. the mass transformed: ``t(m) = m`` (``mass_transform = "identity"``) or ``t(m) = (m + m_offset_kg)^-1/2``
   (``"inverse_sqrt"``, the spring-mass shape ``f ~ sqrt(k / (m0 + m))``); the other inputs untransformed;
3. normalised ``u_i = (t_i(v_i) - center_i) / half_range_i`` (``u_i`` in [-1, 1] over the box);
4. ``z = sum_k c_k prod_i u_i^(e_ki)`` with integer exponents ``e_ki`` (``exponents[k]``, order X, Y, m, s_E);
5. the output ``f = z`` (``target = "f"``) or ``f = z^-1/2`` (``target = "inverse_square"``: ``1/f^2`` is
   linear in the tip mass for a spring-mass system), then floored at ``f_min_hz`` and capped at ``f_max_hz``.

Frequencies [Hz], strokes [m], masses [kg]. The fit minimises the relative error: weighted least squares with
weights ``1/f`` (target f) or ``f^2`` (target 1/f^2, whose relative error is twice f's).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from freqmap.errors import ValidationError

__all__ = ["INPUT_ORDER", "MASS_TRANSFORMS", "TARGETS", "PolyBasis", "PolyFit", "fit_poly", "poly_design"]

#: Variable order of the exponents and of the normalisation: X, Y, m, s_E (the runtime's input order).
INPUT_ORDER = ("lift_stroke_m", "jib_stroke_m", "tip_mass_kg", "extension_m")
TARGETS = ("f", "inverse_square")
MASS_TRANSFORMS = ("identity", "inverse_sqrt")


@dataclass(frozen=True)
class PolyBasis:
    """One candidate: ``target``, ``mass_transform``, per-variable degrees (X, Y, m, s_E) and a total degree."""

    name: str
    target: str
    mass_transform: str
    degrees: tuple[int, int, int, int]
    total_degree: int

    def exponents(self, extension: bool = True) -> tuple[tuple[int, int, int, int], ...]:
        """Monomial exponents (X, Y, m, s_E) with ``e_i <= degrees[i]`` and ``sum <= total_degree``, graded order;
        without ``extension`` (a box with one extension value) no s_E term."""
        deg = list(self.degrees)
        if not extension:
            deg[3] = 0
        out = [e for e in itertools.product(*(range(d + 1) for d in deg)) if sum(e) <= self.total_degree]
        return tuple(sorted(out, key=lambda e: (sum(e), tuple(-x for x in e))))


@dataclass(frozen=True)
class PolyFit:
    """A fitted polynomial map: its basis, normalisation (``center``, ``half_range`` per :data:`INPUT_ORDER`, of
    the transformed inputs), exponents, coefficients and the mass offset [kg] of the inverse-sqrt transform."""

    basis: PolyBasis
    m_offset_kg: float
    center: tuple[float, float, float, float]
    half_range: tuple[float, float, float, float]
    exponents: tuple[tuple[int, int, int, int], ...]
    coefficients: np.ndarray

    def normalised(self, x, y, m, s) -> list[np.ndarray]:
        """``u_i`` of step 3 of the module docstring (inputs [m, m, kg, m], not clamped)."""
        return _normalised(self.basis, self.m_offset_kg, self.center, self.half_range, x, y, m, s)

    def evaluate(self, x, y, m, s) -> np.ndarray:
        """f [Hz] at the inputs (no clamping, no band): steps 2-5 of the module docstring."""
        z = poly_design(self.normalised(x, y, m, s), self.exponents) @ self.coefficients
        return _output(self.basis.target, z)


def _transform_mass(mass_transform: str, m, m_offset_kg: float):
    m = np.asarray(m, dtype=float)
    return m if mass_transform == "identity" else (m + m_offset_kg) ** -0.5


def _normalised(basis: PolyBasis, m_offset_kg, center, half_range, x, y, m, s) -> list[np.ndarray]:
    v = [np.asarray(x, float), np.asarray(y, float), _transform_mass(basis.mass_transform, m, m_offset_kg),
         np.asarray(s, float)]
    return [(vi - c) / h for vi, c, h in zip(v, center, half_range, strict=True)]


def _output(target: str, z: np.ndarray) -> np.ndarray:
    if target == "f":
        return z
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(z > 0, np.abs(z) ** -0.5, np.nan)  # z <= 0: no frequency (the runtime floors NaN)


def poly_design(u: list[np.ndarray], exponents) -> np.ndarray:
    """Design matrix ``prod_i u_i^e_ki``, shape (n_points, n_terms)."""
    u = [np.ravel(np.asarray(ui, float)) for ui in u]
    dmax = max(max(e) for e in exponents) if exponents else 0
    powers = [[np.ones_like(ui)] + [ui**p for p in range(1, dmax + 1)] for ui in u]
    return np.column_stack([powers[0][e[0]] * powers[1][e[1]] * powers[2][e[2]] * powers[3][e[3]]
                            for e in exponents])


def _normalisation(basis: PolyBasis, box: dict[str, tuple[float, float]], m_offset_kg: float):
    center, half = [], []
    for name in INPUT_ORDER:
        lo, hi = box[name]
        if name == "tip_mass_kg" and basis.mass_transform == "inverse_sqrt":
            lo, hi = sorted(float(v) for v in _transform_mass("inverse_sqrt", [lo, hi], m_offset_kg))
        center.append(0.5 * (lo + hi))
        half.append(0.5 * (hi - lo) if hi > lo else 1.0)
    return tuple(center), tuple(half)


def fit_poly(basis: PolyBasis, box: dict[str, tuple[float, float]], x, y, m, s, f, *,
             m_offset_kg: float = 250.0) -> PolyFit:
    """Weighted least-squares fit of ``basis`` to f [Hz] at (x, y, m, s) [m, m, kg, m] (relative error minimised).

    Parameters
    ----------
    basis : PolyBasis
    box : dict
        The validity box ``{input: (min, max)}`` [m, kg]: the normalisation.
    x, y, m, s, f : ndarray
        Lift and jib strokes [m], total tip masses [kg], extensions [m], model f1 [Hz].
    m_offset_kg : float
        Mass offset of the inverse-sqrt transform [kg] (must keep ``m + m_offset_kg > 0`` over the box).

    Raises
    ------
    ValidationError
        Fewer points than terms, or a design matrix of lower rank than the basis has terms.
    """
    if basis.mass_transform == "inverse_sqrt" and box["tip_mass_kg"][0] + m_offset_kg <= 0:
        raise ValidationError(f"m_offset_kg = {m_offset_kg:g}: tip mass box minimum + m_offset_kg must be > 0")
    exps = basis.exponents(extension=box["extension_m"][1] > box["extension_m"][0])
    center, half = _normalisation(basis, box, m_offset_kg)
    f = np.asarray(f, float)
    a = poly_design(_normalised(basis, m_offset_kg, center, half, x, y, m, s), exps)
    if a.shape[0] < a.shape[1]:
        raise ValidationError(f"basis {basis.name!r}: {a.shape[0]} points for {a.shape[1]} terms")
    z, w = (f, 1.0 / f) if basis.target == "f" else (f**-2.0, f**2.0)
    c, _, rank, _ = np.linalg.lstsq(a * w[:, None], z * w, rcond=None)
    if rank < a.shape[1]:
        raise ValidationError(f"basis {basis.name!r}: design matrix of rank {rank} < {a.shape[1]} terms; the points "
                              "do not span the basis")
    return PolyFit(basis, float(m_offset_kg), center, half, exps, c)
