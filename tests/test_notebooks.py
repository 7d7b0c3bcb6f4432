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

A user's own input
------------------
Notebooks 01 and 02 take what they check as environment variables (``freqmap.report.notebook.notebook_inputs``:
``FREQMAP_NOTEBOOK_CRANE``, ``_EIGENDATA``, ``_COEFFS``). One test runs notebook 01 on a coefficient file that
``freqmap fit`` makes in the test; another runs notebook 02 on a crane made in the test (a renamed copy of
tj71f72, 36 reference points, the coefficient file fitted to them), where the thesis-table comparisons must be
skipped with their reason, and checks two of its printed numbers against the test's own computation.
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


def test_every_listed_notebook_is_there():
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


def _table_row(text: str, label: str) -> list[float]:
    """The numbers of the first printed table line that starts with ``label``."""
    line = next(ln for ln in text.splitlines() if ln.split()[:1] == [label] and len(ln.split()) > 2)
    return [float(v) for v in line.split()[1:] if re.fullmatch(r"[-+]?[0-9.]+(e[-+]?[0-9]+)?|nan", v)]


@pytest.mark.slow
def test_model_vs_thesis_on_a_users_crane_given_as_parameter(tmp_path, monkeypatch):
    """Notebook 02 with FREQMAP_NOTEBOOK_CRANE / _EIGENDATA / _COEFFS at a crane made in the test: 'mycrane', a
    copy of tj71f72 under another name, its reference eigendata 36 Appendix A points of tj71f72 (three masses),
    and the coefficient file `freqmap fit` makes of them. The thesis-table comparisons are skipped with the
    reason printed; section 1's RMS and section 5's map - model RMS are the ones computed here with the shipped
    tj71f72 (the same variant) to the printed 3 decimals."""
    import subprocess

    import numpy as np
    import pandas as pd

    from freqmap.fit import read_eigendata
    from freqmap.model import linearize
    from freqmap.paths import CRANES_DIR, REFERENCE_DIR
    from freqmap.runtime import FrequencyMap

    src = (CRANES_DIR / "tj71f72.toml").read_text()
    toml, n_name = re.subn(r'^name = "tj71f72"', 'name = "mycrane"', src, flags=re.M)
    assert n_name == 1, "tj71f72.toml changed its layout; update this stand-in"
    cranes = tmp_path / "cranes"
    cranes.mkdir()
    (cranes / "mycrane.toml").write_text(toml)
    t = pd.read_csv(REFERENCE_DIR / "thesis_appendix_a.csv")
    t = t[(t.crane == "tj71f72") & t.tip_mass_kg.isin([200.0, 400.0, 600.0]) & t.jib_stroke_m.isin([0.134, 0.323, 0.59])]
    assert len(t) == 36
    t = t.assign(crane="mycrane")
    eig, coeffs = tmp_path / "mycrane.csv", tmp_path / "coeffs.json"
    t.to_csv(eig, index=False)
    r = subprocess.run([str(Path(sys.executable).parent / "freqmap"), "fit", str(eig), "--crane", "mycrane",
                        "-o", str(coeffs)], capture_output=True, text=True,
                       env={**os.environ, "FREQMAP_CRANE_PATH": str(cranes)})
    assert r.returncode == 0, r.stderr
    nb, _ = execute("02_model_vs_thesis.ipynb", tmp_path, monkeypatch, {
        "FREQMAP_NOTEBOOK_CRANE": str(cranes / "mycrane.toml"), "FREQMAP_NOTEBOOK_EIGENDATA": str(eig),
        "FREQMAP_NOTEBOOK_COEFFS": str(coeffs)})
    text = _stream_text(nb)
    assert "checking ['mycrane']; coefficient file coeffs.json" in text
    assert "mycrane: the comparisons with the thesis's tables are skipped (mycrane is not one of the thesis's" in text
    assert "the thesis's poses (Figures A.1-A.3) are skipped" in text
    assert "section 5 skipped" not in text and "every figure passed the unit-label check" in text

    ref = read_eigendata(eig)
    model = np.array([linearize("tj71f72", p.lift_stroke_m, p.jib_stroke_m, p.extension_m, p.tip_mass_kg,
                                damped=False, check_workspace=False).f1_hz for p in ref.itertuples()])
    rms_ref = float(np.sqrt(np.mean((model - ref["f1_hz"].to_numpy()) ** 2)))
    summary_row = text[text.rindex("crane   variant"):]  # the summary table of the last section
    points, rms = _table_row(summary_row, "mycrane")[:2]
    assert points == 36 and rms == pytest.approx(rms_ref, abs=6e-4), (rms, rms_ref)
    fmap = FrequencyMap.load(coeffs)
    d = fmap.lowest_frequency_hz(ref["lift_stroke_m"], ref["jib_stroke_m"], ref["tip_mass_kg"], ref["extension_m"]) - model
    n, clamped, lo, hi, rms_map = _table_row(text[text.index("map - model min"):], "mycrane")
    assert (n, clamped) == (36, 0)
    assert (lo, hi, rms_map) == pytest.approx((d.min(), d.max(), float(np.sqrt(np.mean(d ** 2)))), abs=6e-4)
