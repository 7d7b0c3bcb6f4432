"""Fixtures shared by the controller tests: the TJ71F72 map fitted to the thesis's Appendix A and the variant."""

from __future__ import annotations

import pytest

from freqmap.fit import coeffs_from_fit, fit_surface, read_eigendata
from freqmap.paths import REFERENCE_DIR
from freqmap.runtime import FrequencyMap
from freqmap.variants import load_crane


@pytest.fixture(scope="module")
def fmap() -> FrequencyMap:
    """The TJ71F72 frequency map fitted to ``thesis_appendix_a.csv`` (a module may define its own)."""
    res = fit_surface(read_eigendata(REFERENCE_DIR / "thesis_appendix_a.csv"), crane="tj71f72")
    return FrequencyMap.from_dict(coeffs_from_fit(res, source_sha256="0" * 64))


@pytest.fixture(scope="module")
def crane():
    """The TJ71F72 variant."""
    return load_crane("tj71f72")
