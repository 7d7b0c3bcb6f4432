"""Where freqmap finds its shipped data (standard library only)."""

import os
from pathlib import Path

PACKAGE_DIR = Path(__file__).resolve().parent
REPO_DIR = PACKAGE_DIR.parent
#: Crane variants and reference data; override with FREQMAP_DATA_DIR.
DATA_DIR = Path(os.environ.get("FREQMAP_DATA_DIR", REPO_DIR / "data"))
CRANES_DIR = DATA_DIR / "cranes"
REFERENCE_DIR = DATA_DIR / "reference"
SCHEMAS_DIR = PACKAGE_DIR / "schemas"
