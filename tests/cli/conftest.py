"""Fixtures shared by the CLI tests."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from freqmap.paths import REFERENCE_DIR

FREQMAP = Path(sys.executable).parent / "freqmap"


@pytest.fixture(scope="module")
def coeffs(tmp_path_factory) -> Path:
    """A TJ71F72 coefficient file made by ``freqmap fit`` from the thesis's Appendix A (a module may define its
    own)."""
    p = tmp_path_factory.mktemp("c") / "tj71f72.json"
    r = subprocess.run([str(FREQMAP), "fit", str(REFERENCE_DIR / "thesis_appendix_a.csv"), "--crane", "tj71f72",
                        "-o", str(p)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return p
