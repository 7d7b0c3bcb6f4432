"""Packaging: the version comes from the metadata, shipped data is found through the package, users add variants.

The wheel tests build the wheel once and install it into fresh venvs outside the clone (no network): one reaches
this environment's dependencies through a .pth line and runs ``freqmap cranes`` and a small ``freqmap run``; the
other gets numpy only (the runtime-only install, issue 27) and runs ``eval``, ``filter`` and ``export``.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import freqmap
from freqmap.paths import CRANES_DIR, DATA_DIR, MAPS_DIR, crane_dirs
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


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    """The wheel of this clone's sources, built once (offline: no build isolation)."""
    tmp = tmp_path_factory.mktemp("wheel")
    src, dist = tmp / "src", tmp / "dist"
    _copy_sources(src)
    # the copy has no git metadata: build it as the version this test compares with
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w", str(dist),
                    str(src)], check=True, capture_output=True, timeout=600,
                   env={**os.environ, "SETUPTOOLS_SCM_PRETEND_VERSION": freqmap.__version__})
    return next(dist.glob("freqmap-*.whl"))


def _venv(venv: Path, wheel: Path) -> tuple[Path, str]:
    """A fresh venv (no system site-packages) with the wheel installed without dependencies; its python and
    site-packages folder."""
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True, timeout=300)
    vpy = venv / "bin" / "python"
    subprocess.run([sys.executable, "-m", "pip", "--python", str(vpy), "install", "-q", "--no-deps", "--no-index",
                    str(wheel)], check=True, capture_output=True, timeout=300)
    site = subprocess.run([str(vpy), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                          capture_output=True, text=True, check=True).stdout.strip()
    return vpy, site


@pytest.mark.slow
def test_wheel_installs_and_runs_outside_the_clone(tmp_path, wheel):
    """Install the wheel into a fresh venv outside the clone, run `freqmap cranes`, `--version` and a
    small `freqmap run` there. The venv gets the dependencies through a .pth line to this environment's
    site-packages (no network); that folder's own .pth files (the editable install of the clone) are not run."""
    venv, work = tmp_path / "venv", tmp_path / "work"
    vpy, site = _venv(venv, wheel)
    deps = subprocess.run([sys.executable, "-c", "import numpy, os; print(os.path.dirname(os.path.dirname("
                           "numpy.__file__)))"], capture_output=True, text=True, check=True).stdout.strip()
    Path(site, "_freqmap_test_deps.pth").write_text(deps + "\n")
    work.mkdir()
    env = {k: v for k, v in os.environ.items() if not k.startswith(("FREQMAP_", "PYTHONPATH"))}
    cli = str(venv / "bin" / "freqmap")

    def run(*args):
        r = subprocess.run([cli, *args], cwd=work, capture_output=True, text=True, env=env, timeout=600)
        assert r.returncode == 0, f"{args}: {r.stderr}"
        return r.stdout

    where = subprocess.run([str(vpy), "-c", "import freqmap; print(freqmap.__file__)"], cwd=work, env=env,
                           capture_output=True, text=True, check=True).stdout
    assert where.startswith(site), where
    assert run("--version").strip() == f"freqmap {freqmap.__version__}"
    names = {c["name"] for c in json.loads(run("cranes", "--json"))["cranes"]}
    assert names == set(available_cranes()) and len(names) == 6
    (work / "small.toml").write_text(SMALL_SPEC)
    run("run", "small.toml", "--workers", "2", "--no-progress")
    coeffs = json.loads((work / "out" / "small" / "coeffs.json").read_text())
    assert coeffs["crane"] == "tj71f72-calibrated"
    assert (work / "out" / "small" / "report.md").is_file()


def _wheel_requirements(wheel: Path) -> list[str]:
    import zipfile

    with zipfile.ZipFile(wheel) as z:
        meta = next(n for n in z.namelist() if n.endswith(".dist-info/METADATA"))
        return [ln.split(":", 1)[1].strip() for ln in z.read(meta).decode().splitlines()
                if ln.startswith("Requires-Dist:")]


@pytest.mark.slow
def test_runtime_only_install_runs_eval_filter_and_export(tmp_path, wheel):
    """`pip install freqmap` brings numpy only: the wheel's one unconditional requirement is numpy, and in a fresh
    venv holding just numpy (linked from this environment: no network) eval, filter and export run and give the
    same numbers as the full install; an offline command says which extra to install."""
    required = [r for r in _wheel_requirements(wheel) if "extra ==" not in r]
    assert len(required) == 1 and required[0].startswith("numpy"), required
    assert any("offline" in r and r.startswith("scipy") for r in _wheel_requirements(wheel))
    vpy, site = _venv(tmp_path / "venv", wheel)
    np_dir = Path(subprocess.run([sys.executable, "-c", "import numpy, os; print(os.path.dirname(numpy.__file__))"],
                                 capture_output=True, text=True, check=True).stdout.strip())
    for d in np_dir.parent.glob("numpy*"):  # numpy, numpy.libs, numpy-<v>.dist-info
        (Path(site) / d.name).symlink_to(d)
    env = {k: v for k, v in os.environ.items() if not k.startswith(("FREQMAP_", "PYTHON"))}
    work = tmp_path / "work"
    work.mkdir()
    probe = subprocess.run([str(vpy), "-c", "import importlib.util as u; print([m for m in ('scipy', 'pandas', "
                            "'exudyn', 'typer', 'rich', 'matplotlib', 'pyarrow', 'jsonschema') if u.find_spec(m)])"],
                           capture_output=True, text=True, env=env, cwd=work, check=True)
    assert probe.stdout.strip() == "[]", probe.stdout  # truly numpy only
    cli, full = str(tmp_path / "venv" / "bin" / "freqmap"), [sys.executable, "-c", "from freqmap.cli import app; app()"]

    def both(*args):
        a = subprocess.run([cli, *map(str, args)], cwd=work, capture_output=True, text=True, env=env, timeout=300)
        b = subprocess.run([*full, *map(str, args)], cwd=work, capture_output=True, text=True, timeout=300)
        assert a.returncode == 0, f"{args}: {a.stderr}"
        assert b.returncode == 0, f"{args}: {b.stderr}"
        return a.stdout, b.stdout

    patu = MAPS_DIR / "patu655-appendix-a.json"
    lean, rich = both("eval", patu, "--lift-stroke", "0.2", "--jib-stroke", "0.39", "--mass", "200", "--json")
    assert json.loads(lean) == json.loads(rich)
    lean, rich = both("export", patu)
    assert lean == rich and "patu655" in lean
    lean, rich = both("export", patu, "--format", "csv")
    assert lean == rich
    log = DATA_DIR / "examples" / "tj71f72_step_log.csv"
    tj = work / "tj71f72.json"  # the example log's crane: its map fitted by the full install
    subprocess.run([*full, "fit", str(DATA_DIR / "reference" / "thesis_appendix_a.csv"), "--crane", "tj71f72", "-o",
                    str(tj)], check=True, capture_output=True, timeout=300)
    for exe, name in (((cli,), "lean.csv"), (tuple(full), "full.csv")):
        r = subprocess.run([*exe, "filter", str(tj), str(log), "-o", str(work / name), "--damping"], cwd=work,
                           capture_output=True, text=True, env=env if exe == (cli,) else None, timeout=300)
        assert r.returncode == 0, r.stderr
    assert (work / "lean.csv").read_text() == (work / "full.csv").read_text()
    r = subprocess.run([cli, "run", "tj71f72"], cwd=work, capture_output=True, text=True, env=env, timeout=300)
    assert r.returncode == 2 and r.stderr.startswith("error: freqmap run needs ")
    assert "pip install 'freqmap[offline]'" in r.stderr and "Traceback" not in r.stderr
    r = subprocess.run([cli, "export", patu, "--format", "mat", "-o", work / "m.mat"], cwd=work, capture_output=True,
                       text=True, env=env, timeout=300)
    assert r.returncode == 2 and "freqmap[offline]" in r.stderr and not (work / "m.mat").exists()


# ------------------------------------------------------------------ versions from git tags (setuptools-scm)
def _git_repo_copy(dst: Path) -> Path:
    """The clone's files (tracked and new) in a fresh git repository: what setuptools-scm's file finder lists."""
    _copy_sources(dst)
    git = ["git", "-c", "user.email=test@freqmap", "-c", "user.name=test"]
    for args in (["init", "-q"], ["add", "-A"], ["commit", "-q", "-m", "copy"]):
        subprocess.run([*git, *args], cwd=dst, check=True, capture_output=True, timeout=120)
    return dst


def _build(kind: str, src: Path, out: Path, env: dict | None = None) -> Path:
    code = f"from setuptools import build_meta as b; print(b.build_{kind}({str(out)!r}))"
    r = subprocess.run([sys.executable, "-c", code], cwd=src, capture_output=True, text=True, timeout=600,
                       env={**os.environ, **(env or {})})
    assert r.returncode == 0, r.stderr[-3000:]
    return out / r.stdout.strip().splitlines()[-1]


@pytest.mark.slow  # two builds of the package (~10 s)
def test_sdist_holds_what_a_build_from_it_needs(tmp_path):
    """An sdist built from the tracked files builds, unpacked and without git, the same wheel (same files, same
    version from its PKG-INFO) as the source tree does."""
    import tarfile
    import zipfile

    src = _git_repo_copy(tmp_path / "src")
    pretend = {"SETUPTOOLS_SCM_PRETEND_VERSION": "0.1.1.dev7"}
    sdist = _build("sdist", src, tmp_path / "sdist", pretend)
    assert sdist.name == "freqmap-0.1.1.dev7.tar.gz"
    with tarfile.open(sdist) as t:
        t.extractall(tmp_path / "unpacked", filter="data")
    unpacked = tmp_path / "unpacked" / "freqmap-0.1.1.dev7"
    assert not (unpacked / ".git").exists() and (unpacked / "PKG-INFO").is_file()
    from_sdist = _build("wheel", unpacked, tmp_path / "w1")  # no pretend version: PKG-INFO's
    from_tree = _build("wheel", src, tmp_path / "w2", pretend)
    assert from_sdist.name == from_tree.name == "freqmap-0.1.1.dev7-py3-none-any.whl"
    files = [set(zipfile.ZipFile(w).namelist()) for w in (from_sdist, from_tree)]
    assert files[0] == files[1]
    assert {"freqmap/schemas/coeffs-2.schema.json", "freqmap/data/cranes/tj71f72.toml", "freqmap/codegen/vectors.py",
            "freqmap/pipelines/tj71f72.toml", "freqmap/py.typed"} <= files[0]


def test_version_comes_from_the_git_tag():
    """setuptools-scm reads the version from the tags (v0.1.0 and later); without git metadata the fallback."""
    import tomllib

    cfg = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert cfg["project"]["dynamic"] == ["version"] and "version" not in cfg["project"]
    assert any(r.startswith("setuptools-scm") for r in cfg["build-system"]["requires"])
    assert cfg["tool"]["setuptools_scm"]["fallback_version"] == "0+unknown"
    r = subprocess.run([sys.executable, "-m", "setuptools_scm"], cwd=ROOT, capture_output=True, text=True, timeout=60)
    tags = subprocess.run(["git", "tag", "-l", "v*"], cwd=ROOT, capture_output=True, text=True).stdout.split()
    if r.returncode == 0 and tags:  # a clone with its tags
        newest = max(tags, key=lambda t: tuple(int(x) for x in t[1:].split(".")))
        assert r.stdout.strip().startswith(newest[1:].rsplit(".", 1)[0]), (r.stdout, newest)


def test_changelog_has_a_section_per_release():
    text = (ROOT / "CHANGELOG.md").read_text()
    heads = re.findall(r"^## (\S+)(?: - (\d{4}-\d{2}-\d{2}))?$", text, flags=re.M)
    assert heads[0] == ("Unreleased", "")
    released = {v for v, date in heads[1:] if date}
    assert "0.1.0" in released and len(released) == len(heads) - 1  # every release section has its date
    tags = subprocess.run(["git", "tag", "-l", "v*"], cwd=ROOT, capture_output=True, text=True).stdout.split()
    missing = [t for t in tags if t[1:] not in released]
    assert not missing, f"tags without a CHANGELOG section: {missing}"
