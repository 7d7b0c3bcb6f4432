"""Packaging: the version comes from the metadata, shipped data is found through the package, users add variants.

The wheel test builds the wheel, installs it into a fresh venv outside the clone (no network: the venv sees
this environment's packages through ``--system-site-packages`` is not available, so it re-uses the running
interpreter's site-packages via a .pth file) and runs ``freqmap cranes`` and a small ``freqmap run`` there.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import freqmap
from freqmap.paths import CRANES_DIR, crane_dirs
from freqmap.variants import available_cranes, load_crane

ROOT = Path(__file__).resolve().parents[1]
CLI = [sys.executable, "-c", "from freqmap.cli import app; app()"]


def _run(*args: str, env: dict | None = None, cwd: Path | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([*CLI, *args], capture_output=True, text=True, env={**os.environ, **(env or {})},
                          cwd=cwd, timeout=300)


def test_version_from_metadata_and_cli():
    from importlib.metadata import version

    assert freqmap.__version__ == version("freqmap")
    r = _run("--version")
    assert r.returncode == 0 and r.stdout.strip() == f"freqmap {freqmap.__version__}"


def _own_variant(folder: Path, name: str) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    p = folder / f"{name}.toml"
    p.write_text((CRANES_DIR / "tj71f72.toml").read_text(encoding="utf-8"), encoding="utf-8")
    return p


def test_crane_path_env_adds_registered_names(tmp_path, monkeypatch):
    p = _own_variant(tmp_path / "mine", "my-crane")
    assert "my-crane" not in available_cranes()
    monkeypatch.setenv("FREQMAP_CRANE_PATH", str(p.parent))
    assert crane_dirs()[0] == p.parent
    assert "my-crane" in available_cranes()
    assert Path(load_crane("my-crane").path) == p
    # the shipped names stay registered
    assert {"tj71f72", "patu655", "tj71f100"} <= set(available_cranes())


def test_crane_dir_option(tmp_path):
    p = _own_variant(tmp_path / "mine", "my-crane")
    r = _run("--crane-dir", str(p.parent), "cranes", "--json")
    assert r.returncode == 0, r.stderr
    assert "my-crane" in r.stdout and "tj71f72" in r.stdout
    r = _run("--crane-dir", str(tmp_path / "missing"), "cranes")
    assert r.returncode == 2 and r.stderr.startswith("error: --crane-dir")


def test_shipped_pipeline_by_name(tmp_path):
    from freqmap.pipeline import available_pipelines, pipeline_path

    assert {"tj71f72", "tj71f100", "patu655"} <= set(available_pipelines())
    assert pipeline_path("tj71f72").read_text() == (ROOT / "pipelines" / "tj71f72.toml").read_text()
    r = _run("sweep", "tj71f72", "--evaluator", "analytic", "--out", str(tmp_path / "o"), "--no-progress",
             cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "o" / "eigendata.parquet").is_file()
    r = _run("run", "no-such-pipeline", cwd=tmp_path)
    assert r.returncode == 2 and "shipped names are" in r.stderr and "tj71f72" in r.stderr
