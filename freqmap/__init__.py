"""freqmap: lowest-natural-frequency maps of hydraulic log cranes and the adaptive command filter.

Two sides with one-way imports. The offline side (``variants`` -> ``model`` -> ``sweep`` / ``fit`` ->
``calibration``, ``pipeline``, ``report``, ``bench``, ``cli``) builds Exudyn models and fits coefficient
files; the runtime side (``freqmap.runtime``) evaluates a coefficient file and filters the operator's command
on a controller with numpy and the standard library only. Importing this package therefore imports nothing
but the standard library (``tests/test_architecture.py`` checks it).
"""

from freqmap import _compat

__version__ = "0.1.0"

_compat.install()
