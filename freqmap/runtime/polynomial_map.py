"""The polynomial form of a map (coefficient-file schema 3, ``form = "polynomial"``): numpy and the standard library.

Evaluation (the generic form the C and Structured Text exporters generate code from; inputs already clamped to
the validity box by :class:`freqmap.runtime.FrequencyMap`, and ``s_E = 0`` where the workspace rule allows no
extension):

1. ``t = (X, Y, T(m), s_E)`` with ``T(m) = m`` (``mass_transform = "identity"``) or
   ``T(m) = (m + m_offset_kg)^-1/2`` (``"inverse_sqrt"``) [m, m, kg or kg^-1/2, m];
2. ``u_i = (t_i - center_i) / half_range_i``;
3. ``z = sum_k coefficients[k] * prod_i u_i^exponents[k][i]`` (integer exponents, order X, Y, m, s_E);
4. ``f = z`` (``target = "f"``) or ``f = z^-1/2`` (``target = "inverse_square"``; ``z <= 0`` gives NaN, which
   the caller floors at ``f_min_hz``) [Hz].

The scalar path evaluates step 3 in nested Horner form (:func:`horner_expression`: one multiplication and
one addition per term, no powers), compiled once at load into a plain Python function. The compiled source is
generated from the file's validated numbers only (``repr`` of finite floats) and four fixed names, never from
the file's text; exporters (C, Structured Text) can emit the same expression.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from freqmap.errors import ValidationError
from freqmap.runtime import bounds as B

__all__ = ["POLY_MASS_TRANSFORMS", "POLY_MAX_TERMS", "POLY_TARGETS", "PolynomialSurface", "horner_expression"]

POLY_TARGETS = ("f", "inverse_square")
POLY_MASS_TRANSFORMS = ("identity", "inverse_sqrt")
#: Most terms of a polynomial map (the family's largest has 70; 200 bounds the per-sample work and the file).
POLY_MAX_TERMS = 200
_VARS = ("lift_stroke_m", "jib_stroke_m", "tip_mass_kg", "extension_m")


def _num(path: str, v: Any) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ValidationError(f"{path}: expected a finite number, got {v!r}")
    return float(v)


def _vector(path: str, v: Any, n: int) -> tuple[float, ...]:
    if not isinstance(v, list) or len(v) != n:
        raise ValidationError(f"{path}: expected a list of {n} numbers")
    return tuple(_num(f"{path}[{i}]", x) for i, x in enumerate(v))


def horner_expression(exponents, coefficients, names=("ux", "uy", "um", "us")) -> str:
    """``sum_k c_k prod_i u_i^e_ki`` as a nested Horner expression in the variables ``names`` (an arithmetic
    expression with ``+``, ``*``, parentheses, the names and float literals ``repr(c)``: valid Python and C).

    The terms are grouped by the power of the first variable, each group's factor recursively by the next one:
    ``P = P_0 + u_0 * (P_1 + u_0 * (P_2 + ...))``, so every term costs one multiplication and one addition.
    """
    def expr(terms: list[tuple[tuple[int, ...], float]], k: int) -> str:
        if k == len(names):
            return f"({sum(c for _, c in terms)!r})"
        by_power: dict[int, list] = {}
        for e, c in terms:
            by_power.setdefault(int(e[k]), []).append((e, c))
        h = ""
        for p in range(max(by_power), -1, -1):
            part = expr(by_power[p], k + 1) if p in by_power else ""
            if not h:
                h = part
            elif part:
                h = f"({part} + {names[k]} * {h})"
            else:
                h = f"{names[k]} * {h}"
        return h

    return expr([(tuple(e), float(c)) for e, c in zip(exponents, coefficients, strict=True)], 0)


class PolynomialSurface:
    """The parsed ``polynomial`` block of a map; :meth:`evaluate` (arrays) and :meth:`scalar` (floats)."""

    def __init__(self, p: Any, box: Mapping[str, tuple[float, float]]):
        if not isinstance(p, Mapping):
            raise ValidationError("polynomial: expected an object")
        try:
            self.name = str(p["name"])
            self.target, self.mass_transform = p["target"], p["mass_transform"]
            variables, exps, coefs = p["variables"], p["exponents"], p["coefficients"]
            self.m_offset_kg = _num("polynomial.m_offset_kg", p["m_offset_kg"])
            self.center = _vector("polynomial.center", p["center"], 4)
            self.half_range = _vector("polynomial.half_range", p["half_range"], 4)
        except KeyError as exc:
            raise ValidationError(f"polynomial.{exc.args[0]}: missing") from exc
        if self.target not in POLY_TARGETS:
            raise ValidationError(f"polynomial.target = {self.target!r}: allowed {', '.join(POLY_TARGETS)}")
        if self.mass_transform not in POLY_MASS_TRANSFORMS:
            raise ValidationError(f"polynomial.mass_transform = {self.mass_transform!r}: allowed "
                                  f"{', '.join(POLY_MASS_TRANSFORMS)}")
        if list(variables) != list(_VARS):
            raise ValidationError(f"polynomial.variables: expected {list(_VARS)}")
        if not isinstance(exps, list) or not 1 <= len(exps) <= POLY_MAX_TERMS:
            raise ValidationError(f"polynomial.exponents: expected a list of 1 to {POLY_MAX_TERMS} terms")
        self.exponents = tuple(self._exponents(i, e) for i, e in enumerate(exps))
        self.coefficients = _vector("polynomial.coefficients", coefs, len(self.exponents))
        lo, hi = B.M_OFFSET_KG_RANGE
        if not lo <= self.m_offset_kg <= hi or box["tip_mass_kg"][0] + self.m_offset_kg <= 0:
            raise ValidationError(f"polynomial.m_offset_kg = {self.m_offset_kg!r}: allowed [{lo:g}, {hi:g}] kg with "
                                  "tip mass box minimum + m_offset_kg > 0")
        for i, h in enumerate(self.half_range):
            if not h > 0:
                raise ValidationError(f"polynomial.half_range[{i}] = {h!r}: must be > 0")
        self._check_normalisation(box)
        for k, c in enumerate(self.coefficients):  # |u| <= 1 over the box: every term is bounded by |c|
            if abs(c) > B.TERM_MAX_HZ:
                raise ValidationError(f"polynomial.coefficients[{k}] = {c!r}: allowed |c| <= {B.TERM_MAX_HZ:g}")
        self._prepare()

    @staticmethod
    def _exponents(i: int, e: Any) -> tuple[int, int, int, int]:
        if not isinstance(e, list) or len(e) != 4:
            raise ValidationError(f"polynomial.exponents[{i}]: expected 4 integers (X, Y, m, s_E)")
        B.check_stage1_exponents(f"polynomial.exponents[{i}]", [_num(f"polynomial.exponents[{i}]", v) for v in e])
        return tuple(int(v) for v in e)  # type: ignore[return-value]

    def _check_normalisation(self, box: Mapping[str, tuple[float, float]]) -> None:
        """The box maps into |u| <= 1 + 1e-9 (so every term is bounded by its coefficient over the box)."""
        for i, name in enumerate(_VARS):
            lo, hi = box[name]
            ends = self._t(i, lo), self._t(i, hi)
            for v in ends:
                if abs((v - self.center[i]) / self.half_range[i]) > 1.0 + 1e-9:
                    raise ValidationError(f"polynomial.center[{i}], half_range[{i}]: the validity box of {name} "
                                          f"[{lo:g}, {hi:g}] must map into [-1, 1]")

    def _t(self, i: int, v: float) -> float:
        return (v + self.m_offset_kg) ** -0.5 if i == 2 and self.mass_transform == "inverse_sqrt" else v

    def _prepare(self) -> None:
        self._dx = max(e[0] for e in self.exponents)
        self._dy = max(e[1] for e in self.exponents)
        self._dm = max(e[2] for e in self.exponents)
        self._ds = max(e[3] for e in self.exponents)
        src = f"def z(ux, uy, um, us):\n    return {horner_expression(self.exponents, self.coefficients)}\n"
        ns: dict[str, Any] = {}
        exec(compile(src, f"<freqmap polynomial map {self.name[:40]!r}>", "exec"), {"__builtins__": {}}, ns)  # noqa: S102
        self._z = ns["z"]

    @property
    def n_terms(self) -> int:
        """Number of terms."""
        return len(self.exponents)

    def evaluate(self, x: np.ndarray, y: np.ndarray, m: np.ndarray, s: np.ndarray) -> np.ndarray:
        """f [Hz] on 1-D arrays (inputs in the box; NaN where ``z <= 0`` for the inverse-square target)."""
        me = m if self.mass_transform == "identity" else (m + self.m_offset_kg) ** -0.5
        u = [(v - c) / h for v, c, h in zip((x, y, me, s), self.center, self.half_range, strict=True)]
        z = np.zeros_like(u[0])
        pw = [[np.ones_like(ui)] for ui in u]
        for i, d in enumerate((self._dx, self._dy, self._dm, self._ds)):
            for _ in range(d):
                pw[i].append(pw[i][-1] * u[i])
        for e, c in zip(self.exponents, self.coefficients, strict=True):
            z += c * (pw[0][e[0]] * pw[1][e[1]] * pw[2][e[2]] * pw[3][e[3]])
        if self.target == "f":
            return z
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(z > 0, np.abs(z) ** -0.5, np.nan)

    def scalar(self, x: float, y: float, m: float, s: float) -> float:
        """f [Hz] at one point (plain floats; NaN where ``z <= 0`` for the inverse-square target)."""
        c0, c1, c2, c3 = self.center
        h0, h1, h2, h3 = self.half_range
        mt = m if self.mass_transform == "identity" else (m + self.m_offset_kg) ** -0.5
        z = self._z((x - c0) / h0, (y - c1) / h1, (mt - c2) / h2, (s - c3) / h3)
        if self.target == "f":
            return z
        return z**-0.5 if z > 0.0 else math.nan
