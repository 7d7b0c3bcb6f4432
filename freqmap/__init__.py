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
    # one source of truth: the git tag vX.Y.Z (setuptools-scm at build time), through the installed metadata;
    # every file freqmap writes that records a version takes this one
    __version__ = version("freqmap")
except PackageNotFoundError:  # pragma: no cover - running from a source tree that was never installed
    __version__ = "0+unknown"  # setuptools-scm's fallback_version (pyproject.toml) for a tree without git metadata

_compat.install()
