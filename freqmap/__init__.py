"""freqmap: lowest-natural-frequency maps of hydraulic log cranes and the adaptive command filter.

Two sides with one-way imports. The offline side (``variants`` -> ``model`` -> ``sweep`` / ``fit`` ->
``calibration``, ``pipeline``, ``report``, ``bench``, ``cli``) builds Exudyn models and fits coefficient
files; the runtime side (``freqmap.runtime``) evaluates a coefficient file and filters the operator's command
on a controller with numpy and the standard library only. Importing this package therefore imports nothing
but the standard library (``tests/test_architecture.py`` checks it).
"""

from importlib.metadata import PackageNotFoundError, version

from freqmap import _compat

try:
    __version__ = version("freqmap")  # one source of truth: pyproject.toml, through the installed metadata
except PackageNotFoundError:  # pragma: no cover - running from a source tree that was never installed
    __version__ = "0+unknown"

_compat.install()
