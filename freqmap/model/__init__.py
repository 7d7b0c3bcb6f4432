"""Exudyn flexible multibody models of the cranes: three models on shared building blocks.

The only package that imports Exudyn. Its folders, in import order (each imports only those above it):

============= ========================================================================================
``core/``     building blocks: :class:`Fidelity`, :class:`OperatingPoint` (``parameters``), Exudyn quiet and
              one BLAS thread, closed-valve cylinder stiffness (``hydraulics``), beams and their mesh,
              :class:`~freqmap.model.core.assembly.SystemBuilder`, :class:`StructuralModel` (``interface``)
``analysis/`` what the planar and the 3D model share: :func:`solve_static`, M, K, D and the constraint
              nullspace, modal energy shares, damping ratios, :func:`modal_analysis`
``planar/``   the planar model (the thesis's): :class:`CraneModel`, re-pose, first preload,
              :func:`linearize`, :func:`linearize_model`, analytic reference models
``spatial/``  the 3D model: :class:`SpatialCraneModel`, slew drive, :func:`linearize_3d`,
              :func:`linearize_spatial`, an independent 3D reference frame
``dynamic/``  the time-domain model: :class:`DynamicCrane` (the planar build in time, cylinders with
              chamber pressures, valves)
============= ========================================================================================

Import from this package's top level where a name is exported here; the folders are the models' own layout.
The Exudyn behaviour this relies on is written down in docs/exudyn-notes.md.
"""

from freqmap.model.analysis.modes import lowest_eigenpairs, modal_analysis
from freqmap.model.analysis.statics import StaticInfo, solve_static
from freqmap.model.core.blas import single_thread_blas
from freqmap.model.core.hydraulics import chamber_pressures_pa, hydraulic_stiffness_n_m
from freqmap.model.core.interface import StructuralModel
from freqmap.model.core.parameters import Fidelity, OperatingPoint
from freqmap.model.core.quiet import quiet_exudyn
from freqmap.model.dynamic.crane import DynamicCrane, TimeIntegration
from freqmap.model.planar.build import CraneModel
from freqmap.model.planar.linearization import LinearizationResult, linearize, linearize_model
from freqmap.model.planar.reference_models import CantileverModel, CylinderArmModel
from freqmap.model.spatial.model import SpatialCraneModel, build_model
from freqmap.model.spatial.modes import SpatialLinearizationResult, linearize_3d, linearize_spatial
from freqmap.model.spatial.slew import slew_stiffness_n_m_rad

__all__ = [
    "CantileverModel",
    "CraneModel",
    "CylinderArmModel",
    "DynamicCrane",
    "Fidelity",
    "LinearizationResult",
    "OperatingPoint",
    "SpatialCraneModel",
    "SpatialLinearizationResult",
    "StaticInfo",
    "StructuralModel",
    "build_model",
    "TimeIntegration",
    "chamber_pressures_pa",
    "hydraulic_stiffness_n_m",
    "linearize",
    "linearize_3d",
    "linearize_model",
    "linearize_spatial",
    "lowest_eigenpairs",
    "modal_analysis",
    "quiet_exudyn",
    "single_thread_blas",
    "slew_stiffness_n_m_rad",
    "solve_static",
]

_MOVED = {"bench_model": "freqmap.bench.model"}


def __getattr__(name: str):
    """A clear error for names that moved out of this package."""
    if name in _MOVED:
        raise AttributeError(f"freqmap.model.{name} moved to {_MOVED[name]}.{name}; import it from there")
    raise AttributeError(f"module 'freqmap.model' has no attribute {name!r}")
