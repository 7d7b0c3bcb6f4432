"""Old import paths of the flat layout (freqmap <= 0.1), kept working with a DeprecationWarning.

``import freqmap.controller`` or ``from freqmap.filters import AdaptiveLowPass2`` still work: the finder
below answers for the old module names and hands out the module that now holds those names, after a
DeprecationWarning that names the new path. Standard library only (the runtime side imports this package).
"""

from __future__ import annotations

import importlib
import importlib.util
import sys
import warnings

__all__ = ["MOVED", "install"]

#: old module -> where its public names live now
MOVED = {
    "freqmap.cranes": "freqmap.variants",
    "freqmap.kinematics": "freqmap.variants.kinematics",
    "freqmap.scalar_kinematics": "freqmap.runtime",
    "freqmap.filters": "freqmap.runtime",
    "freqmap.damping": "freqmap.runtime",
    "freqmap.payload": "freqmap.runtime",
    "freqmap.controller": "freqmap.runtime",
    "freqmap.linearize": "freqmap.model",
    "freqmap.coeffs": "freqmap.fit",
    "freqmap.calibrate": "freqmap.calibration",
    "freqmap.commands": "freqmap.cli",
    "freqmap.jsonable": "freqmap._io",
}


class _Alias:  # a loader by protocol: importlib.abc costs ~0.1 s of every start on a loaded host
    def __init__(self, new: str):
        self.new = new

    def create_module(self, spec):
        warnings.warn(f"{spec.name} moved to {self.new}; import from there", DeprecationWarning, stacklevel=4)
        return importlib.import_module(self.new)

    def exec_module(self, module) -> None:  # the target module is already executed
        pass


class _MovedFinder:  # a meta path finder by protocol (find_spec)
    def find_spec(self, fullname, path=None, target=None):
        new = MOVED.get(fullname)
        if new is None:
            return None
        return importlib.util.spec_from_loader(fullname, _Alias(new))


def install() -> None:
    """Put the finder for the old module names on ``sys.meta_path`` (once)."""
    if not any(isinstance(f, _MovedFinder) for f in sys.meta_path):
        sys.meta_path.append(_MovedFinder())
