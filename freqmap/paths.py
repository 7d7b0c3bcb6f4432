"""Where freqmap finds its shipped data (standard library only).

``FREQMAP_DATA_DIR`` moves the data folder (crane variants, reference eigendata), e.g. to a copy in a test.
"""

import os
from pathlib import Path

__all__ = ["CRANES_DIR", "DATA_DIR", "PACKAGE_DIR", "REFERENCE_DIR", "REPO_DIR", "SCHEMAS_DIR"]

PACKAGE_DIR = Path(__file__).resolve().parent
REPO_DIR = PACKAGE_DIR.parent
#: Crane variants and reference data; override with FREQMAP_DATA_DIR.
DATA_DIR = Path(os.environ.get("FREQMAP_DATA_DIR", REPO_DIR / "data"))
CRANES_DIR = DATA_DIR / "cranes"
REFERENCE_DIR = DATA_DIR / "reference"
SCHEMAS_DIR = PACKAGE_DIR / "schemas"
