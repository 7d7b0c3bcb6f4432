"""What the statics, linearisation and modal analysis need of a model (:class:`StructuralModel`), and the
per-build values they derive from its Exudyn system once (:class:`SystemCache`).

:class:`~freqmap.model.planar.build.CraneModel` and the analytic references of
:mod:`freqmap.model.planar.reference_models` satisfy the protocol. The cache belongs to one Exudyn system: a model
creates a new one whenever it builds a new system (a re-pose keeps the numbering, the constraint
Jacobian and the mass matrix of everything but the tip, so it keeps the cache).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import exudyn as exu
import numpy as np

from freqmap.model.core.assembly import SpringInfo, SystemBuilder
from freqmap.model.core.beams import Beam
from freqmap.model.core.parameters import OperatingPoint

__all__ = ["StructuralModel", "SystemCache"]


@dataclass
class SystemCache:
    """Values computed once per Exudyn system by the analysis functions.

    Attributes
    ----------
    static_solver, linear_solver : exudyn.MainSolverStatic
        One solver object each for the static solves and the linearisation, reused (Exudyn re-initialises
        a solver from the system at every call: docs/exudyn-notes.md, "Solver objects").
    zeros : ndarray or None
        ODE2-sized zero vector [m or -] for resetting the initial state.
    absolute_tolerance_n : float or None
        Newton's absolute tolerance [N] (:func:`freqmap.model.analysis.statics.static_absolute_tolerance_n`).
    nullspace : tuple or None
        (constraint Jacobian C, nullspace basis N (rows), N as CSR) while C is unchanged.
    mass_base : ndarray or None
        Mass matrix with the tip mass set to zero [kg, kg m, ...] (:mod:`freqmap.model.analysis.linear_system`).
    coordinate_groups : dict or None
        Component -> ODE2 coordinate indices (read-only arrays).
    beam_operators, cylinder_layout, share_layout : tuple or None
        Strain operators, cylinder marker layout and energy-share constants of :mod:`freqmap.model.analysis.energy`.
    """

    static_solver: exu.MainSolverStatic = field(default_factory=exu.MainSolverStatic)
    linear_solver: exu.MainSolverStatic = field(default_factory=exu.MainSolverStatic)
    zeros: np.ndarray | None = None
    absolute_tolerance_n: float | None = None
    nullspace: tuple | None = None
    mass_base: np.ndarray | None = None
    coordinate_groups: dict | None = None
    beam_operators: tuple | None = None
    cylinder_layout: tuple | None = None
    share_layout: tuple | None = None


class StructuralModel(Protocol):
    """A model the functions of :mod:`~freqmap.model.analysis.statics`, :mod:`~freqmap.model.analysis.linear_system`,
    :mod:`~freqmap.model.analysis.energy` and :mod:`~freqmap.model.analysis.modes` work on.

    Attributes
    ----------
    mbs : exudyn.MainSystem
        The assembled system.
    builder : SystemBuilder
        Its builder (gravity loads, point masses, component node groups).
    beams : dict of str to Beam
        The ANCF beams by component.
    cache : SystemCache
        Per-system values of the analysis functions.
    point : OperatingPoint or None
        The operating point (None for a model without one; used in error messages).
    beam_slopes : dict or None
        Unit reference slope (sx, sy) of each beam in the current pose; None: read the nodes.
    tip_node : tuple or None
        (beam node, tip mass [kg]) when the tip mass sits on a beam node without a node of its own.
    base_spring : tuple or None
        (node, coordinate, stiffness [N m/rad]) of the base rotation spring.
    """

    mbs: exu.MainSystem
    builder: SystemBuilder
    beams: dict[str, Beam]
    cache: SystemCache
    point: OperatingPoint | None
    beam_slopes: dict[str, tuple[float, float]] | None
    tip_node: tuple[int, float] | None
    base_spring: tuple[int, int, float] | None

    @property
    def springs(self) -> dict[str, SpringInfo]:
        """Axial springs by name."""

    def coordinate_groups(self) -> dict[str, np.ndarray]:
        """ODE2 coordinate indices [-] per component."""

    def static_tension_estimate_n(self) -> dict[str, float]:
        """First cylinder preloads [N, tension positive] of the static solve (empty: start from zero)."""

    def tip_mass(self) -> tuple[int, tuple[int, int], float] | None:
        """(mass object, ODE2 indices of its x and y, mass [kg]) of the one mass that changes between
        operating points; None: the mass matrix is assembled by Exudyn every time."""

    def set_preload(self, name: str, tension_n: float) -> None:
        """Set the preload [N, tension positive] of spring ``name``."""

    def spring_length_m(self, name: str, configuration=None) -> float:
        """Pin-to-pin length [m] of spring ``name``."""

    def spring_tension_n(self, name: str) -> float:
        """Current force [N, tension positive] of spring ``name``."""
