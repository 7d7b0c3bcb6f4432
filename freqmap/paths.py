"""Where freqmap finds its shipped data (standard library only).

The crane variants, reference data, example maps and logs, JSON schemas and example pipelines ship inside
the package (``freqmap/data``, ``freqmap/schemas``, ``freqmap/pipelines``), found with
:mod:`importlib.resources`, so a wheel installed anywhere has them; in a clone, the top-level ``data/`` and
``pipelines/`` folders are links to the same files. Two environment variables move or extend them:

``FREQMAP_DATA_DIR``
    A folder used instead of the shipped data (``cranes/``, ``reference/``, ...), e.g. a copy in a test.
``FREQMAP_CRANE_PATH``
    Extra folders of crane variant files (``os.pathsep``-separated, like ``PATH``), searched before the shipped
    ones: a user's own variants become registered names (``freqmap cranes`` lists them). The CLI's
    ``--crane-dir`` option adds to it.
"""

from __future__ import annotations

import os
from importlib.resources import files
from pathlib import Path

__all__ = [
    "CRANES_DIR",
    "DATA_DIR",
    "EXAMPLES_DIR",
    "MAPS_DIR",
    "PACKAGE_DIR",
    "PIPELINES_DIR",
    "REFERENCE_DIR",
    "SCENARIOS_DIR",
    "SCHEMAS_DIR",
    "crane_dirs",
]

#: the installed package folder (importlib.resources gives a real folder for every non-zipped install)
PACKAGE_DIR = Path(str(files("freqmap")))
#: crane variants, reference data, example maps and logs; override with FREQMAP_DATA_DIR
DATA_DIR = Path(os.environ.get("FREQMAP_DATA_DIR", PACKAGE_DIR / "data"))
CRANES_DIR = DATA_DIR / "cranes"
REFERENCE_DIR = DATA_DIR / "reference"
MAPS_DIR = DATA_DIR / "maps"
EXAMPLES_DIR = DATA_DIR / "examples"
SCHEMAS_DIR = PACKAGE_DIR / "schemas"
PIPELINES_DIR = PACKAGE_DIR / "pipelines"
#: the shipped scenarios of ``freqmap simulate`` (``freqmap scenarios`` lists them; they run by name)
SCENARIOS_DIR = PIPELINES_DIR / "scenarios"


def crane_dirs() -> list[Path]:
    """Folders searched for registered crane names: ``FREQMAP_CRANE_PATH`` entries first, then the shipped ones.

    Read at each call, so that ``--crane-dir`` (which extends the variable) and tests can change it.
    """
    extra = [Path(p) for p in os.environ.get("FREQMAP_CRANE_PATH", "").split(os.pathsep) if p.strip()]
    return [*extra, CRANES_DIR]
