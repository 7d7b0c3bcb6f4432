"""A variant file with invalid UTF-8 or an unsafe crane name gives one clear ValidationError (issue 13)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from freqmap.errors import ValidationError
from freqmap.variants import available_cranes, crane_path, load_crane
from freqmap.variants.loading import check_variant_name

FREQMAP = Path(sys.executable).parent / "freqmap"


def _copy_with(tmp_path: Path, old: bytes, new: bytes, name: str = "v.toml") -> Path:
    data = crane_path("tj71f72").read_bytes()
    assert old in data
    p = tmp_path / name
    p.write_bytes(data.replace(old, new, 1))
    return p


def test_invalid_utf8_is_one_validation_error(tmp_path):
    p = _copy_with(tmp_path, b'title = "', b'title = "\xff\xfe')
    with pytest.raises(ValidationError, match=r"not valid TOML: invalid UTF-8 at byte \d+ \(line 8\)"):
        load_crane(str(p))
    r = subprocess.run([str(FREQMAP), "show", "--crane", str(p)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: ") and "UTF-8" in lines[0], r.stderr


@pytest.mark.parametrize("bad", ["../../x", "..", ".hidden", "a/b", "x*/ int main(){return 0;} /*", "Tj71",
                                 "a b", "", "x" * 65, "kran\u00e4"])
def test_unsafe_names_are_refused(tmp_path, bad):
    p = _copy_with(tmp_path, b'name = "tj71f72"', f'name = "{bad}"'.encode())
    with pytest.raises(ValidationError, match="meta.name"):
        load_crane(str(p))


def test_shipped_names_pass():
    for name in available_cranes():
        assert check_variant_name(load_crane(name).name) == name
    assert check_variant_name("a" * 64)
