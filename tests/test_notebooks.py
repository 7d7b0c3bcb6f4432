"""The notebooks in ``notebooks/`` run from a clean clone, and are committed without outputs.

How they are run
----------------
Each notebook is executed top to bottom with ``nbclient`` in a fresh temporary working directory, so a
notebook cannot depend on files left by an earlier run or on the current directory (they find their data
through ``freqmap.paths``). A cell error fails the test with the cell's traceback.

The kernel is the Python running pytest, ``sys.executable``, always. nbclient's default would look the
kernel name ``python3`` up in the Jupyter kernelspec directories, and a ``python3`` spec in the user's
``~/.local/share/jupyter/kernels`` or in a system directory (conda, another venv) wins over the one of
this venv, which would run the notebooks with an interpreter that may not even have freqmap. So the test
writes a one-off kernelspec (``argv = [sys.executable, "-m", "ipykernel_launcher", ...]``) into a
temporary directory and hands nbclient a ``KernelManager`` whose ``KernelSpecManager`` sees only that
directory. Nothing is installed or registered; ipykernel comes from the ``dev`` extra. The kernel
inherits the environment of the test with ``MPLBACKEND=Agg`` (no display; the notebooks' ``show()`` still
renders every figure, so a broken plot fails the test) and ``PYTHONPATH`` extended by the repository root
so that it imports the same ``freqmap`` as the test.

This is plain pytest: ``.venv/bin/python -m pytest`` (the README's test command) runs it, no nbmake flag
needed. All three notebooks plus the calibrated-variant run of notebook 02 take about a minute on two cores
(limit: 3 minutes in total); the durations are printed with ``-s``.

The calibrated branch of notebook 02
------------------------------------
Notebook 02 compares the model with the thesis before and after calibration, using
``data/cranes/<name>-calibrated.toml`` when it exists. ``test_model_vs_thesis_with_a_calibrated_variant``
runs it once more on a copy of ``data/`` (``FREQMAP_DATA_DIR``) in which a stand-in ``tj71f72-calibrated``
exists and no other calibrated variant does, so both branches are exercised whatever ``data/cranes`` holds.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import sys
import time
from pathlib import Path

import pytest

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")
pytest.importorskip("ipykernel")

REPO = Path(__file__).resolve().parent.parent
NOTEBOOK_DIR = REPO / "notebooks"
NOTEBOOKS = ["01_fit_errors.ipynb", "02_model_vs_thesis.ipynb", "03_adaptive_filter.ipynb",
             "04_virtual_test_drive.ipynb", "05_command_filters.ipynb",
             "06_lateral_modes.ipynb"]
CELL_TIMEOUT_S = 300
KERNEL_NAME = "freqmap-test-python"


def _kernel_manager(spec_dir: Path):
    """A KernelManager that starts ipykernel on sys.executable, whatever kernelspecs are installed."""
    from jupyter_client.kernelspec import KernelSpecManager
    from jupyter_client.manager import KernelManager

    d = spec_dir / KERNEL_NAME
    d.mkdir(parents=True, exist_ok=True)
    (d / "kernel.json").write_text(json.dumps({
        "argv": [sys.executable, "-m", "ipykernel_launcher", "-f", "{connection_file}"],
        "display_name": f"freqmap tests ({sys.executable})",
        "language": "python",
    }))
    ksm = KernelSpecManager(kernel_dirs=[str(spec_dir)], ensure_native_kernel=False)
    return KernelManager(kernel_name=KERNEL_NAME, kernel_spec_manager=ksm)


def _stream_text(nb) -> str:
    out = []
    for cell in nb.cells:
        for o in cell.get("outputs", []):
            if o.get("output_type") == "stream":
                out.append(o.get("text", ""))
            elif "data" in o and "text/plain" in o["data"]:
                out.append(o["data"]["text/plain"])
    return "".join(out)


def execute(name: str, tmp_path: Path, monkeypatch, extra_env: dict | None = None):
    """Execute notebook ``name`` in ``tmp_path``; return (executed notebook, seconds)."""
    nb = nbformat.read(NOTEBOOK_DIR / name, as_version=4)
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.setenv("MPLBACKEND", "Agg")
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join(p for p in (str(REPO), os.environ.get("PYTHONPATH")) if p))
    monkeypatch.setenv("JUPYTER_PLATFORM_DIRS", "1")  # silence jupyter_core's path-migration warning
    for k, v in (extra_env or {}).items():
        monkeypatch.setenv(k, v)
    km = _kernel_manager(tmp_path / "kernels")
    client = nbclient.NotebookClient(nb, km=km, timeout=CELL_TIMEOUT_S, allow_errors=False,
                                     resources={"metadata": {"path": str(work)}})
    t0 = time.perf_counter()
    client.execute()
    dt = time.perf_counter() - t0
    print(f"\n{name}: executed in {dt:.1f} s")
    return nb, dt


def test_the_three_notebooks_are_there():
    present = sorted(p.name for p in NOTEBOOK_DIR.glob("*.ipynb"))
    assert set(NOTEBOOKS) <= set(present), present


@pytest.mark.parametrize("path", sorted(NOTEBOOK_DIR.glob("*.ipynb")), ids=lambda p: p.name)
def test_committed_notebook_has_no_outputs(path):
    """Outputs are stripped before commit: no outputs, no execution counts, a valid nbformat-4 file."""
    nb = nbformat.read(path, as_version=4)
    nbformat.validate(nb)
    dirty = [i for i, c in enumerate(nb.cells) if c.cell_type == "code" and (c.outputs or c.execution_count is not None)]
    assert not dirty, f"{path.name}: cells {dirty} have outputs or execution counts; strip them before committing"
    assert nb.metadata.get("kernelspec", {}).get("language") == "python"


@pytest.mark.slow
@pytest.mark.parametrize("name", NOTEBOOKS)
def test_notebook_runs(name, tmp_path, monkeypatch):
    nb, _ = execute(name, tmp_path, monkeypatch)
    text = _stream_text(nb)
    assert "every figure passed the unit-label check" in text  # the last cell ran and no figure bypassed show()


@pytest.mark.slow
def test_model_vs_thesis_with_a_calibrated_variant(tmp_path, monkeypatch):
    """Notebook 02 with a stand-in tj71f72-calibrated (softer oil) and no other calibrated variant."""
    from freqmap.paths import DATA_DIR

    data = tmp_path / "data"
    shutil.copytree(DATA_DIR, data)
    for p in (data / "cranes").glob("*-calibrated.toml"):
        p.unlink()
    src = (data / "cranes" / "tj71f72.toml").read_text()
    cal, n_name = re.subn(r'^name = "tj71f72"', 'name = "tj71f72-calibrated"', src, flags=re.M)
    line = re.search(r"^beta_eff_pa = \{ value = ([0-9.eE+-]+)(?:, plausible = \[([0-9.eE+-]+),)?", cal, flags=re.M)
    assert n_name == 1 and line, "tj71f72.toml changed its layout; update this stand-in"
    value, lo = float(line[1]), float(line[2] or 0.0)
    softer = max(0.75 * value, 0.5 * (lo + value))  # inside a stated plausible range
    cal = cal[:line.start(1)] + f"{softer:.4g}" + cal[line.end(1):]
    (data / "cranes" / "tj71f72-calibrated.toml").write_text(cal)
    nb, _ = execute("02_model_vs_thesis.ipynb", tmp_path, monkeypatch, {"FREQMAP_DATA_DIR": str(data)})
    text = _stream_text(nb)
    assert "tj71f72-calibrated" in text
    assert "tj71f100-calibrated.toml does not exist yet" in text
    assert "every figure passed the unit-label check" in text


@pytest.mark.slow
def test_fit_errors_validates_a_coefficient_file_given_as_parameter(tmp_path, monkeypatch):
    """Notebook 01 with FREQMAP_NOTEBOOK_COEFFS at a file `freqmap fit` made: it checks that crane only and
    the file evaluates to the notebook's refit (same data, default options) to 1e-9 Hz."""
    import subprocess

    from freqmap.paths import REFERENCE_DIR

    coeffs = tmp_path / "coeffs.json"
    r = subprocess.run([str(Path(sys.executable).parent / "freqmap"), "fit", str(REFERENCE_DIR / "thesis_appendix_a.csv"),
                        "--crane", "tj71f72", "-o", str(coeffs)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    nb, _ = execute("01_fit_errors.ipynb", tmp_path, monkeypatch, {"FREQMAP_NOTEBOOK_COEFFS": str(coeffs)})
    text = _stream_text(nb)
    assert "checking ['tj71f72']" in text and "coefficient file coeffs.json (crane tj71f72)" in text
    assert "the file matches the notebook's refit" in text
    assert "every figure passed the unit-label check" in text
