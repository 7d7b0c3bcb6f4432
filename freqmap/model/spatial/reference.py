"""Analytic references for the 3D beams: a clamped geometrically exact beam with a tip mass
(:class:`SpatialCantileverModel`), and the closed forms it is checked against.

* Bending with a tip point mass m_t (Euler-Bernoulli): 1 + cos(bL) cosh(bL) + (m_t / (mu L)) bL
  (cos(bL) sinh(bL) - sin(bL) cosh(bL)) = 0, omega = b^2 sqrt(EI / mu) (:func:`cantilever_tip_mass_hz`).
* Torsion of a clamped-free shaft (the tip point mass has no rotational inertia): omega = (pi / 2L)
  sqrt(GJ / rho J) (:func:`torsion_clamped_free_hz`).
"""

from __future__ import annotations

import math

import numpy as np
import scipy.optimize as opt
from exudyn.itemInterface import MarkerNodePosition

from freqmap.model.core.beams import Beam
from freqmap.model.core.interface import SystemCache
from freqmap.model.core.quiet import quiet_exudyn
from freqmap.model.spatial.model import INPLANE_RIGID, SHEAR_FACTOR, SpatialBuilder

__all__ = ["SpatialCantileverModel", "cantilever_tip_mass_hz", "torsion_clamped_free_hz"]


def cantilever_tip_mass_hz(ei_n_m2: float, mu_kg_m: float, length_m: float, tip_mass_kg: float) -> float:
    """First bending frequency [Hz] of an Euler-Bernoulli cantilever with a tip point mass (module docstring)."""
    r = tip_mass_kg / (mu_kg_m * length_m)

    def g(b: float) -> float:
        return 1 + math.cos(b) * math.cosh(b) + r * b * (math.cos(b) * math.sinh(b) - math.sin(b) * math.cosh(b))

    b = opt.brentq(g, 1e-6, 1.8751041)  # the root lies below the massless-tip value 1.8751
    return (b / length_m) ** 2 * math.sqrt(ei_n_m2 / mu_kg_m) / (2 * math.pi)


def torsion_clamped_free_hz(gj_n_m2: float, rho_j_kg_m: float, length_m: float) -> float:
    """First torsion frequency [Hz] of a clamped-free shaft: (1 / 4L) sqrt(GJ / rho J)."""
    return math.sqrt(gj_n_m2 / rho_j_kg_m) / (4 * length_m)


class SpatialCantileverModel:
    """A horizontal beam along x, clamped at x = 0 (all six coordinates fixed), with a tip point mass.

    Parameters
    ----------
    length_m : float
        Length [m].
    ei_in_n_m2, ei_lat_n_m2, gj_n_m2, ea_n : float
        Bending stiffness in the x-y plane and out of it [N m^2], torsional [N m^2] and axial [N] stiffness.
    mu_kg_m : float
        Mass per length [kg/m].
    rho_j_kg_m : float
        Torsional rotary inertia per length [kg m].
    tip_mass_kg : float
        Point mass at the free end [kg].
    n_elements : int
        Number of elements.
    """

    def __init__(self, length_m: float = 2.0, ei_in_n_m2: float = 2.0e6, ei_lat_n_m2: float = 1.0e6,
                 gj_n_m2: float = 8.0e5, ea_n: float = 1.0e9, mu_kg_m: float = 30.0, rho_j_kg_m: float = 0.05,
                 tip_mass_kg: float = 50.0, n_elements: int = 8) -> None:
        self.point = None
        self.cache = SystemCache()
        self.beam_slopes = None
        self.tip_node = None
        self.base_spring = None
        self.n_builds = 1
        self.fd_groups: list | None = None
        self.fd_groups_hybrid: list | None = None
        self.hybrid_columns: np.ndarray | None = None
        beam = Beam("beam", np.zeros(2), np.array([1.0, 0.0]), length_m, ei_in_n_m2, ea_n, mu_kg_m, n_elements)
        beam.mesh()
        B = SpatialBuilder(0.0)
        # rotary inertias about the lateral axes: the section's own (tiny against the distributed mass)
        B.add_beam(beam, np.zeros(2), 0.0, "beam",
                   (ea_n, SHEAR_FACTOR * ea_n, SHEAR_FACTOR * ea_n, gj_n_m2, ei_lat_n_m2, ei_in_n_m2),
                   (rho_j_kg_m, mu_kg_m * ei_lat_n_m2 / ea_n, mu_kg_m * ei_in_n_m2 / ea_n))
        for k in range(6):
            B.fix(beam.nodes[0], k)
        B.add_mass("tip", beam, length_m, 0.0, tip_mass_kg, (length_m, 0.0), "beam", 1.0)
        self.tip_marker = B.mbs.AddMarker(MarkerNodePosition(nodeNumber=beam.nodes[-1]))
        self.builder, self.mbs, self.beams = B, B.mbs, {"beam": beam}
        with quiet_exudyn():
            self.mbs.Assemble()
        n = int(self.mbs.systemData.ODE2Size())
        mask = np.zeros(n, dtype=bool)
        for nd in beam.nodes:
            i0 = self.mbs.GetNodeODE2Index(nd)
            for k in INPLANE_RIGID:
                mask[i0 + k] = True
        self.inplane_mask = mask
        self.cache.coordinate_groups = {"beam": np.arange(n)}

    @property
    def springs(self) -> dict:
        """No axial springs."""
        return {}

    def coordinate_groups(self) -> dict[str, np.ndarray]:
        """All coordinates belong to the beam."""
        return self.cache.coordinate_groups

    def static_tension_estimate_n(self) -> dict[str, float]:
        """No cylinders."""
        return {}

    def tip_mass(self) -> None:
        """Exudyn assembles the mass matrix."""
        return None
