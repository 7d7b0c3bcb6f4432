"""freqmap: lowest-natural-frequency maps of hydraulic log cranes and the adaptive command filter.

Kept import-free on purpose: ``freqmap.runtime.frequency_map`` and the per-sample control modules must run on a
controller with numpy and the standard library only, and importing them imports this package.
"""

__version__ = "0.1.0"
