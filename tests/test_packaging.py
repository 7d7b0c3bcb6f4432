"""Packaging: the version comes from the metadata, shipped data is found through the package, users add variants.

The wheel test builds the wheel, installs it into a fresh venv outside the clone (no network: the venv reaches
this environment's dependencies through a .pth line) and runs ``freqmap cranes`` and a small ``freqmap run``.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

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


@pytest.mark.slow
def test_crane_dir_option(tmp_path):
    p = _own_variant(tmp_path / "mine", "my-crane")
    r = _run("--crane-dir", str(p.parent), "cranes", "--json")
    assert r.returncode == 0, r.stderr
    assert "my-crane" in r.stdout and "tj71f72" in r.stdout
    r = _run("--crane-dir", str(tmp_path / "missing"), "cranes")
    assert r.returncode == 2 and r.stderr.startswith("error: --crane-dir")


@pytest.mark.slow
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


SMALL_SPEC = """\
spec_version = "1.0"
crane = "tj71f72-calibrated"
[grid]
lift_stroke_m = [0.185, 0.33, 0.49, 0.61]
jib_stroke_m = [0.134, 0.323, 0.59, 0.73]
extension_m = [0.0]
tip_mass_kg = [0, 400, 800]
[model]
evaluator = "exudyn"
[output]
out_dir = "out/small"
"""


def _copy_sources(dst: Path) -> None:
    """The clone's tracked and new (not ignored) files, symlinks kept: what a fresh clone would hold."""
    listed = subprocess.run(["git", "ls-files", "-co", "--exclude-standard", "-z"], cwd=ROOT, capture_output=True,
                            check=True).stdout.decode().split("\0")
    for rel in filter(None, listed):
        src = ROOT / rel
        if not src.exists() and not src.is_symlink():
            continue  # deleted in the work tree
        target = dst / rel
        target.parent.mkdir(parents=True, exist_ok=True)
        if src.is_symlink():
            target.symlink_to(os.readlink(src))
        else:
            shutil.copy2(src, target)


@pytest.mark.slow
def test_wheel_installs_and_runs_outside_the_clone(tmp_path):
    """Build the wheel, install it into a fresh venv outside the clone, run `freqmap cranes`, `--version` and a
    small `freqmap run` there. The venv gets the dependencies through a .pth line to this environment's
    site-packages (no network); that folder's own .pth files (the editable install of the clone) are not run."""
    src, dist, venv, work = (tmp_path / n for n in ("src", "dist", "venv", "work"))
    _copy_sources(src)
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w", str(dist),
                    str(src)], check=True, capture_output=True, timeout=600)
    wheel = next(dist.glob("freqmap-*.whl"))
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, timeout=300)
    vpy = venv / "bin" / "python"
    subprocess.run([str(vpy), "-m", "pip", "install", "-q", "--no-deps", "--no-index", str(wheel)], check=True,
                   capture_output=True, timeout=300)
    site = subprocess.run([str(vpy), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                          capture_output=True, text=True, check=True).stdout.strip()
    deps = subprocess.run([sys.executable, "-c", "import numpy, os; print(os.path.dirname(os.path.dirname("
                           "numpy.__file__)))"], capture_output=True, text=True, check=True).stdout.strip()
    Path(site, "_freqmap_test_deps.pth").write_text(deps + "\n")
    work.mkdir()
    env = {k: v for k, v in os.environ.items() if not k.startswith("FREQMAP_")}
    cli = str(venv / "bin" / "freqmap")

    def run(*args):
        r = subprocess.run([cli, *args], cwd=work, capture_output=True, text=True, env=env, timeout=600)
        assert r.returncode == 0, f"{args}: {r.stderr}"
        return r.stdout

    where = subprocess.run([str(vpy), "-c", "import freqmap; print(freqmap.__file__)"], cwd=work, env=env,
                           capture_output=True, text=True, check=True).stdout
    assert where.startswith(site), where
    assert run("--version").strip() == f"freqmap {freqmap.__version__}"
    import json

    names = {c["name"] for c in json.loads(run("cranes", "--json"))["cranes"]}
    assert names == set(available_cranes()) and len(names) == 6
    (work / "small.toml").write_text(SMALL_SPEC)
    run("run", "small.toml", "--workers", "2", "--no-progress")
    coeffs = json.loads((work / "out" / "small" / "coeffs.json").read_text())
    assert coeffs["crane"] == "tj71f72-calibrated"
    assert (work / "out" / "small" / "report.md").is_file()
