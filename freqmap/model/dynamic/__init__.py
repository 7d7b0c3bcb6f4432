"""The time-domain crane model: the planar build in time with chamber pressures and valves.

``crane`` (:class:`DynamicCrane`, :class:`TimeIntegration`).
"""

__all__: list[str] = []
