"""Exudyn flexible multibody models of the cranes: build, re-pose, statics, linearisation, modes.

The only package that imports Exudyn. Modules, in import order (each imports only those above it):

==================== ===================================================================================
``parameters``       :class:`Fidelity`, :class:`OperatingPoint`
``quiet``, ``blas``  Exudyn's console output off; one BLAS thread for the small dense solves
``hydraulics``       closed-valve cylinder stiffness, static chamber pressures
``beams``            beam axes through the pins, stations, mesh, mass split (pure geometry)
``assembly``         :class:`~freqmap.model.assembly.SystemBuilder`: one Exudyn system from beams, masses,
                     springs and joints
``interface``        :class:`~freqmap.model.interface.StructuralModel` (what the analysis needs of a
                     model) and its per-build :class:`~freqmap.model.interface.SystemCache`
``repose``           a new operating point written into an assembled system
``tension_estimate`` rigid-body cylinder tensions (the statics' first preload)
``build``            :class:`CraneModel`
``reference_models`` :class:`CantileverModel`, :class:`CylinderArmModel` (analytic references)
``statics``          :func:`solve_static`
``linear_system``    M, K, D and the constraint nullspace
``energy``           modal energy shares per component
``modes``            :func:`modal_analysis`: eigen solve, damping ratios, classification, labels
``linearization``    :func:`linearize`, :func:`linearize_model`, :class:`LinearizationResult`
``dynamics``         :class:`DynamicCrane`: the same build in time, cylinders with chamber pressures, valves
==================== ===================================================================================

The Exudyn behaviour this relies on is written down in docs/exudyn-notes.md.
"""

from freqmap.model.blas import single_thread_blas
from freqmap.model.build import CraneModel
from freqmap.model.dynamics import DynamicCrane, TimeIntegration
from freqmap.model.hydraulics import chamber_pressures_pa, hydraulic_stiffness_n_m
from freqmap.model.interface import StructuralModel
from freqmap.model.linearization import LinearizationResult, linearize, linearize_model
from freqmap.model.modes import lowest_eigenpairs, modal_analysis
from freqmap.model.parameters import Fidelity, OperatingPoint
from freqmap.model.quiet import quiet_exudyn
from freqmap.model.reference_models import CantileverModel, CylinderArmModel
from freqmap.model.slew import slew_stiffness_n_m_rad
from freqmap.model.spatial import SpatialCraneModel, build_model
from freqmap.model.spatial_modes import SpatialLinearizationResult, linearize_3d, linearize_spatial
from freqmap.model.statics import StaticInfo, solve_static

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
