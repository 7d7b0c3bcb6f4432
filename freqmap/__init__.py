"""freqmap: lowest-natural-frequency maps of hydraulic log cranes and the adaptive command filter.

Two sides with one-way imports. The offline side (``variants`` -> ``model`` -> ``sweep`` / ``fit`` ->
``calibration``, ``pipeline``, ``report``, ``bench``, ``cli``) builds Exudyn models and fits coefficient
files; the runtime side (``freqmap.runtime``) evaluates a coefficient file and filters the operator's command
on a controller with numpy and the standard library only. Importing this package therefore imports nothing
but the standard library (``tests/test_architecture.py`` checks it).
"""

import os
import sys

from freqmap import _compat

_compat.install()


def _installed_version() -> str:
    """The version in the installed metadata, read when first asked for. One source of truth: the git tag vX.Y.Z
    (setuptools-scm at build time); every file freqmap writes that records a version takes this one.

    The ``freqmap-<version>.dist-info`` folder is found on ``sys.path`` in the order importlib.metadata searches
    it; importing importlib.metadata itself costs more than numpy's own import on a loaded host, so it is the
    fallback (a fast ``freqmap --version``, issue 27).
    """
    for entry in sys.path:
        try:
            names = os.listdir(entry or ".")
        except OSError:
            continue
        for name in names:
            if name.startswith("freqmap-") and name.endswith(".dist-info"):
                try:
                    with open(os.path.join(entry, name, "METADATA"), encoding="utf-8") as fh:
                        for line in fh:
                            if line.startswith("Version:"):
                                return line.split(":", 1)[1].strip()
                            if not line.strip():
                                break
                except OSError:
                    pass
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("freqmap")
    except PackageNotFoundError:  # pragma: no cover - a source tree that was never installed
        return "0+unknown"  # setuptools-scm's fallback_version (pyproject.toml) for a tree without git metadata


def __getattr__(name: str):
    if name == "__version__":
        globals()["__version__"] = v = _installed_version()
        return v
    raise AttributeError(f"module 'freqmap' has no attribute {name!r}")
