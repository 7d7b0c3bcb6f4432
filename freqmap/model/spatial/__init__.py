"""The 3D crane model: the planar layout on 3D beams with the slew drive, vertical and lateral mode families.

``slew`` (slew-drive stiffness), ``builder`` (3D element bookkeeping), ``model`` (:class:`SpatialCraneModel`,
:func:`build_model`), ``modes`` (:func:`linearize_spatial`, :func:`linearize_3d`, the hybrid tangent) and
``reference`` (an independent 3D frame for the tests).
"""

__all__: list[str] = []
