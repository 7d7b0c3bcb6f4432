"""Building blocks shared by the three crane models (planar, 3D, time-domain).

``parameters`` (:class:`Fidelity`, :class:`OperatingPoint`), ``quiet`` and ``blas`` (Exudyn's console output off,
one BLAS thread), ``hydraulics`` (closed-valve cylinder stiffness, static chamber pressures), ``beams`` (beam
axes through the pins, stations, mesh, mass split), ``assembly`` (one Exudyn system from beams, masses, springs
and joints) and ``interface`` (what the analysis needs of a model, and its per-build cache).
"""

__all__: list[str] = []
