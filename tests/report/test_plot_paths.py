"""A plot path that cannot be written is refused before the work (it failed after computing)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from freqmap.errors import ValidationError
from freqmap.report import check_plot_path

FREQMAP = str(Path(sys.executable).parent / "freqmap")


@pytest.mark.parametrize("name, needle", [("x.xyz", "'.xyz' is not supported"), ("x", "(none)"),
                                          ("nope/x.png", "does not exist")])
def test_bad_plot_paths_are_refused(tmp_path, name, needle):
    with pytest.raises(ValidationError, match=needle):
        check_plot_path(tmp_path / name)
    assert check_plot_path(tmp_path / "ok.PNG") == tmp_path / "ok.PNG"


def test_linearize_refuses_plot_xyz_in_one_line_before_building_the_model(tmp_path):
    r = subprocess.run([FREQMAP, "linearize", "--crane", "tj71f72", "--lift-stroke", "0.33", "--jib-stroke", "0.323",
                        "--plot", str(tmp_path / "x.xyz")], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and r.stderr.startswith("error: ") and r.stderr.count("\n") == 1, r.stderr
    assert ".xyz" in r.stderr and r.stdout == ""
