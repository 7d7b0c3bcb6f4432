"""The analysis shared by the planar and the 3D model: static equilibrium, linear system, modes.

``statics`` (:func:`solve_static`), ``linear_system`` (M, K, D and the constraint nullspace), ``energy`` (modal
energy shares per component), ``damping`` (damping ratios of the lightly damped modes) and ``modes``
(:func:`modal_analysis`: eigen solve, damping ratios, classification, labels).
"""

__all__: list[str] = []
