"""Variant registry: shipped names, user files by path, crane references for workers, the ``cranes``/``show`` CLI."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from freqmap.errors import UnknownNameError
from freqmap.paths import CRANES_DIR
from freqmap.variants import available_cranes, crane_path, crane_ref, load_crane

SHIPPED = ["patu655", "patu655-calibrated", "tj71f100", "tj71f100-calibrated", "tj71f72", "tj71f72-calibrated"]


def test_registry_lists_the_three_variants():
    assert available_cranes() == SHIPPED


def test_unknown_name_lists_valid_names():
    with pytest.raises(UnknownNameError) as ei:
        load_crane("tj99")
    msg = str(ei.value)
    for n in SHIPPED:
        assert n in msg


def test_user_file_by_path(tmp_path):
    src = Path(load_crane("tj71f72").path).read_text()
    p = tmp_path / "my_crane.toml"
    p.write_text(src.replace('name = "tj71f72"', 'name = "my_crane"'))
    assert load_crane(str(p)).name == "my_crane"
    with pytest.raises(UnknownNameError, match="does not exist"):
        load_crane(str(tmp_path / "missing.toml"))


def test_crane_ref_keeps_names_and_makes_paths_absolute(tmp_path, monkeypatch):
    assert crane_ref("tj71f72") == "tj71f72"
    assert crane_path("tj71f72") == CRANES_DIR / "tj71f72.toml"
    (tmp_path / "sub").mkdir()
    p = tmp_path / "sub" / "mine.toml"
    p.write_text((CRANES_DIR / "tj71f72.toml").read_text())
    monkeypatch.chdir(tmp_path)
    assert crane_ref("sub/mine.toml") == str(p.resolve())
    assert crane_ref("mine.toml", base_dir=tmp_path / "sub") == str(p.resolve())
    with pytest.raises(UnknownNameError, match="valid names are"):
        crane_ref("nosuch")


def _cli(*args):
    return subprocess.run([sys.executable, "-c", "from freqmap.cli.main import app; app()", *args],
                          capture_output=True, text=True, timeout=120)


def test_cli_cranes_json_and_show():
    r = _cli("cranes", "--json")
    assert r.returncode == 0, r.stderr
    assert [c["name"] for c in json.loads(r.stdout)["cranes"]] == SHIPPED
    r = _cli("show", "--crane", "tj71f72", "--json")
    assert r.returncode == 0, r.stderr
    figs = {f["field"]: f for f in json.loads(r.stdout)["figures"]}
    assert figs["pillar.lift_cylinder_pin_m"]["printed"] == [0.192, 0.6]
    assert figs["lift_boom.mass_kg"]["unit"] == "kg"


def test_cli_bad_input_one_line_error_exit_2():
    r = _cli("show", "--crane", "nosuch")
    assert r.returncode == 2
    assert r.stderr.strip().count("\n") == 0 and r.stderr.startswith("error: unknown crane 'nosuch'")
    assert "Traceback" not in r.stderr


def test_cli_usage_errors_print_usage_not_a_traceback():
    r = _cli()
    assert "Usage:" in r.stdout + r.stderr and "Traceback" not in r.stderr
    r = _cli("show", "--crane", "tj71f72", "--bogus")
    assert r.returncode == 2 and "No such option" in r.stderr and "Traceback" not in r.stderr
