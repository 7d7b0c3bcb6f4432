"""The documentation site builds with warnings as errors (``mkdocs build --strict``): getting started, the
thesis's equations beside the code, the file formats with their schemas, one page per command (generated from the
command tree at build time by docs/_hooks.py and linked from commands/index.md)."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from freqmap.cli.main import build_cli

ROOT = Path(__file__).resolve().parents[1]
CONFIG = yaml.safe_load((ROOT / "mkdocs.yml").read_text())


def _nav_pages(nav) -> list[str]:
    out = []
    for item in nav:
        if isinstance(item, str):
            out.append(item)
        else:
            for v in item.values():
                out += _nav_pages(v) if isinstance(v, list) else [v]
    return out


def test_nav_pages_exist_and_the_build_is_strict():
    pages = _nav_pages(CONFIG["nav"])
    assert "commands/index.md" in pages  # the generated command pages are linked from it
    assert CONFIG["strict"] is True and CONFIG["validation"]["nav"]["omitted_files"] == "warn"
    for page in pages:
        assert page.startswith("commands/") or (ROOT / "docs" / page).is_file(), page


@pytest.mark.slow  # one site build: ~5 s of CPU
def test_mkdocs_build_strict(tmp_path):
    site = tmp_path / "site"
    r = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "-q", "-d", str(site)], cwd=ROOT,
                       capture_output=True, text=True, timeout=300,
                       env={**os.environ, "NO_MKDOCS_2_WARNING": "1", "PYTHONPATH": str(ROOT)})
    assert r.returncode == 0, r.stderr[-4000:]
    index = (site / "commands" / "index.html").read_text()
    for name in build_cli().commands:  # one page per command, linked from the index
        page = (site / "commands" / name / "index.html").read_text()
        assert f"freqmap {name}" in page and f'href="{name}/"' in index
    export = (site / "commands" / "export" / "index.html").read_text()
    assert "--precision" in export and "vectors" in export
    eqs = re.sub(r"<[^>]+>", "", (site / "equations" / "index.html").read_text())
    for eq in ("3.12", "3.16", "3.17", "3.20", "3.22", "3.23", "3.27", "3.28", "3.30", "3.57", "3.61", "4.1", "4.2"):
        assert f"({eq})" in eqs, eq
    assert "Nyquist guard" in eqs and "def step_omega" in eqs  # the implementing source, rendered beside them
    formats = (site / "formats" / "index.html").read_text()
    assert "<summary>coeffs-2.schema.json</summary>" in formats and "json-schema.org" in formats  # embedded
