"""Bases of the two-stage surface fit as data (Kovanen 2003, eq. 3.16 and 3.18-3.19).

A :class:`Basis` is a list of monomials ``prod(variable ** exponent)``. The coefficient file stores it as
data (:meth:`Basis.to_dict`), so the runtime evaluates any registered basis without knowing its name.
Stage 1 (over the strokes X, Y [m]): graded 2-D polynomials, ``thesis-quadratic`` being eq. 3.16's
``[1, X, Y, X^2, XY, Y^2]``. Stage 2 (over the effective mass m_e [kg]): powers of m_e, ``thesis`` being
eq. 3.18's ``[1, 1/m_e, m_e^2]``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from freqmap.errors import UnknownNameError

__all__ = ["Basis", "STAGE1_BASES", "STAGE2_BASES", "get_basis"]


@dataclass(frozen=True)
class Basis:
    """A basis described as data: each term is a product of ``variable ** exponent``.

    Parameters
    ----------
    name : str
        Registry name.
    variables : tuple of str
        Variable names, e.g. ``("lift_stroke_m", "jib_stroke_m")`` or ``("effective_mass_kg",)``.
    terms : tuple of (str, tuple of float)
        Term name and one exponent per variable.
    """

    name: str
    variables: tuple[str, ...]
    terms: tuple[tuple[str, tuple[float, ...]], ...]

    @property
    def size(self) -> int:
        """Number of terms."""
        return len(self.terms)

    @property
    def exponents(self) -> np.ndarray:
        """Exponent matrix, shape (n_terms, n_variables)."""
        return np.array([e for _, e in self.terms], dtype=float).reshape(self.size, len(self.variables))

    def design(self, *values: np.ndarray) -> np.ndarray:
        """Design matrix, shape (n_points, n_terms), for 1-D arrays of the variables."""
        cols = [np.asarray(v, dtype=float) for v in values]
        out = np.ones((cols[0].size, self.size))
        for j, (_, exps) in enumerate(self.terms):
            for col, e in zip(cols, exps, strict=True):
                if e != 0:
                    out[:, j] *= col**e
        return out

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready description ``{name, variables, terms: [{name, exponents}]}``."""
        return {
            "name": self.name,
            "variables": list(self.variables),
            "terms": [{"name": n, "exponents": [float(x) for x in e]} for n, e in self.terms],
        }

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> Basis:
        """Inverse of :meth:`to_dict`."""
        return cls(
            name=str(d["name"]),
            variables=tuple(d["variables"]),
            terms=tuple((str(t["name"]), tuple(float(x) for x in t["exponents"])) for t in d["terms"]),
        )


_XY = ("lift_stroke_m", "jib_stroke_m")
_ME = ("effective_mass_kg",)


def _poly2d(name: str, degree: int) -> Basis:
    terms = []
    for total in range(degree + 1):  # graded order: 1, X, Y, X^2, XY, Y^2, ... as eq. 3.16
        for ey in range(total + 1):
            ex = total - ey
            label = "*".join(s for s in (_mono("X", ex), _mono("Y", ey)) if s) or "1"
            terms.append((label, (float(ex), float(ey))))
    return Basis(name, _XY, tuple(terms))


def _mono(sym: str, e: float) -> str:
    return "" if e == 0 else sym if e == 1 else f"{sym}^{e:g}"


def _mass_basis(name: str, exps: Sequence[float]) -> Basis:
    return Basis(name, _ME, tuple((_mono("m_e", e) or "1", (float(e),)) for e in exps))


STAGE1_BASES: dict[str, Basis] = {
    "thesis-quadratic": _poly2d("thesis-quadratic", 2),  # eq. 3.14/3.16
    "linear": _poly2d("linear", 1),
    "cubic": _poly2d("cubic", 3),
}
STAGE2_BASES: dict[str, Basis] = {
    "thesis": _mass_basis("thesis", (0, -1, 2)),  # eq. 3.18
    "inverse-sqrt": _mass_basis("inverse-sqrt", (0, -0.5, -1)),  # f ~ (m0 + m)^-1/2 physics
    "inverse": _mass_basis("inverse", (0, -1)),
    "quadratic": _mass_basis("quadratic", (0, 1, 2)),
}


def get_basis(stage: int, name: str) -> Basis:
    """Look up a named basis for stage 1 or 2; unknown names raise UnknownNameError listing valid ones."""
    reg = STAGE1_BASES if stage == 1 else STAGE2_BASES
    if name not in reg:
        raise UnknownNameError(f"unknown stage-{stage} basis {name!r}; valid: {', '.join(sorted(reg))}")
    return reg[name]

