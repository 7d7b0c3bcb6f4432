"""The planar crane model (the thesis's model): build, re-pose, linearisation, analytic references.

``tension_estimate`` (rigid-body cylinder tensions, the statics' first preload), ``repose`` (a new operating
point written into an assembled system), ``build`` (:class:`CraneModel`), ``linearization``
(:func:`linearize`, :func:`linearize_model`) and ``reference_models`` (:class:`CantileverModel`,
:class:`CylinderArmModel`, analytic references for the tests).
"""

__all__: list[str] = []
