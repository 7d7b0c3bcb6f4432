"""freqmap.report.notebook.notebook_inputs: what the notebooks check, from environment variables (issue 14)."""

from __future__ import annotations

import pytest

from freqmap.errors import ValidationError
from freqmap.paths import CRANES_DIR
from freqmap.report.notebook import COEFFS_ENV, CRANE_ENV, EIGENDATA_ENV, THESIS_EIGENDATA, notebook_inputs


def test_default_is_the_thesis_data_and_no_crane():
    i = notebook_inputs({})
    assert i.eigendata == THESIS_EIGENDATA and i.is_thesis_data
    assert i.coeffs is None and i.coeffs_path is None and i.crane is None


def test_a_crane_by_name_is_passed_on_and_a_variant_file_is_checked(tmp_path):
    assert notebook_inputs({CRANE_ENV: "tj71f72"}).crane == "tj71f72"  # load_crane checks the name later
    toml = CRANES_DIR / "tj71f72.toml"
    assert notebook_inputs({CRANE_ENV: str(toml)}).crane == str(toml)
    with pytest.raises(ValidationError, match=f"{CRANE_ENV}=.*no such file"):
        notebook_inputs({CRANE_ENV: str(tmp_path / "mine.toml")})
    (tmp_path / "mine.json").write_text("{}")
    with pytest.raises(ValidationError, match=f"{CRANE_ENV}=.*file type '.json' is not one of .toml"):
        notebook_inputs({CRANE_ENV: str(tmp_path / "mine.json")})


def test_missing_eigendata_and_coefficient_files_are_refused(tmp_path):
    with pytest.raises(ValidationError, match=f"{EIGENDATA_ENV}=.*no such file"):
        notebook_inputs({EIGENDATA_ENV: str(tmp_path / "e.csv")})
    with pytest.raises(ValidationError, match=f"{COEFFS_ENV}=.*no such file"):
        notebook_inputs({COEFFS_ENV: str(tmp_path / "c.json")})
    (tmp_path / "e.txt").write_text("")
    with pytest.raises(ValidationError, match="file type '.txt'"):
        notebook_inputs({EIGENDATA_ENV: str(tmp_path / "e.txt")})
