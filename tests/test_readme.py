"""README.md cannot drift from the code: every command and every Python example in it runs here.

- The README opens with exactly two commands (install + main job, tests) and ``.ci/run`` runs exactly those.
- Every other shell command in a ``bash`` block runs, in README order, in a temporary copy of ``data/`` and
  ``pipelines/`` (commands read and write relative paths). A few long commands get options that make them
  small; ``SMALLER`` lists them and why. Commands that run the test suite itself are not run from inside it.
- Every ``python`` block runs, in README order, in one fresh interpreter in the same folder.
"""

from __future__ import annotations

import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text(encoding="utf-8")
BIN = Path(sys.executable).parent

#: command prefix -> options appended when the README command runs in the test suite (and why)
SMALLER = {
    "freqmap calibrate": ["--max-nfev", "2", "--trapped", "file", "--workers", "1", "--no-progress"],  # minutes
    "freqmap bench model": ["--n-points", "3", "--repeats", "1"],   # a benchmark: figures, not a test
    "freqmap bench sweep": ["--n-points", "8", "--bare-points", "4", "--repeats", "1", "--rss-points", "0",
                            "--no-reference"],
    "freqmap bench simulate": ["--duration", "0.5", "--repeats", "1"],
    "freqmap bench runtime": ["--repeats", "1"],
    "freqmap bench startup": ["--repeats", "1"],
}
#: commands that run the test suite: they are what runs this file
RUNS_THE_TESTS = ("python -m pytest",)


def _blocks(lang: str) -> list[str]:
    return re.findall(rf"^```{lang}\n(.*?)^```", README, flags=re.S | re.M)


def _commands(block: str) -> list[str]:
    out, cur = [], ""
    for line in block.splitlines():
        if cur:
            line = cur + " " + line.strip()
            cur = ""
        if line.rstrip().endswith("\\"):
            cur = line.rstrip()[:-1].rstrip()
            continue
        line = line.strip()
        if not line or line.startswith("#"):
            continue
        out.append(re.split(r"\s{2,}#", line)[0].strip())
    return out


BASH = [c for b in _blocks("bash") for c in _commands(b)]


def test_readme_opens_with_the_two_commands_ci_runs():
    first_two = _blocks("bash")[:2]
    assert [len(_commands(b)) for b in first_two] == [1, 1], "the README opens with one install and one test command"
    install, tests = (_commands(b)[0] for b in first_two)
    assert "pip install" in install and "freqmap run pipelines/" in install
    assert "pytest" in tests
    ci = [line.strip() for line in (ROOT / ".ci" / "run").read_text().splitlines()
          if line.strip() and not line.lstrip().startswith("#")]
    assert install in ci and tests in ci, ".ci/run must run the README's two commands exactly as written"
    before = README.split("```bash", 1)[0]
    assert before.strip().startswith("# freqmap") and before.count("```") == 0


def _argv(cmd: str) -> list[str]:
    argv = shlex.split(cmd)
    if argv[0] == "freqmap":
        for prefix, extra in SMALLER.items():
            if cmd.startswith(prefix):
                argv += extra
        return [str(BIN / "freqmap"), *argv[1:]]
    if argv[0].startswith(".venv/bin/"):
        return [str(BIN / argv[0].removeprefix(".venv/bin/")), *argv[1:]]
    return argv


@pytest.fixture(scope="module")
def workdir(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("readme")
    for name in ("data", "pipelines"):
        shutil.copytree(ROOT / name, d / name, symlinks=False)
    return d


@pytest.mark.slow
def test_every_readme_command_runs(workdir):
    ran = 0
    for cmd in BASH[2:]:
        if any(r in cmd for r in RUNS_THE_TESTS):
            continue
        cwd = ROOT if cmd.startswith(".venv/bin/ruff") else workdir  # the linter checks the real tree
        r = subprocess.run(_argv(cmd), cwd=cwd, capture_output=True, text=True, timeout=600)
        assert r.returncode == 0, f"README command failed: {cmd}\nstdout:\n{r.stdout[-3000:]}\nstderr:\n{r.stderr[-3000:]}"
        ran += 1
    assert ran >= 10


@pytest.mark.slow
def test_every_readme_python_example_runs(workdir):
    blocks = _blocks("python")
    assert blocks, "the README has a Python API section"
    code = "\n\n".join(blocks)
    r = subprocess.run([sys.executable, "-c", code], cwd=workdir, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, f"README Python examples failed:\n{r.stderr[-4000:]}"


#: The README's figures of the main job: "(N operating points: K computed, S outside the workspace skipped".
_MAIN_JOB = re.compile(r"\((\d+) operating points:\s+(\d+) computed, (\d+) outside the workspace skipped")


def _readme_main_job() -> tuple[int, int, int]:
    m = _MAIN_JOB.search(README)
    assert m, "the README states the main job's operating points as '(N operating points: K computed, S ... skipped'"
    return tuple(int(g) for g in m.groups())


def test_readme_main_job_figures_are_the_grid_run_sweeps(tmp_path):
    """Issue 28: the README's counts of the main job come from the program. The sweep of the main spec's grid
    (same grid, same workspace check; the 1-DOF analytic evaluator instead of Exudyn, so it takes a second)
    prints these points and skipped points; the computed ones are the rest (all ok: checked in the slow stage
    against the real run)."""
    import tomllib

    from freqmap.sweep import parse_spec, run_sweep

    line = next(c for c in BASH[:1])
    spec_path = ROOT / line.split("freqmap run ", 1)[1].split()[0]
    doc = tomllib.loads(spec_path.read_text())
    doc["model"] = {**doc.get("model", {}), "evaluator": "analytic", "fidelity": {}}
    doc["output"] = {"out_dir": str(tmp_path / "out")}
    r = run_sweep(parse_spec(doc, str(spec_path), spec_path.parent), out_dir=tmp_path / "out", workers=1)
    n, computed, skipped = _readme_main_job()
    assert (r.summary["n_points"], r.summary["skipped"]) == (n, skipped)
    assert computed == n - skipped


@pytest.mark.slow
def test_readme_main_job_figures_are_what_run_prints(tmp_path):
    """The README's counts against the table `freqmap run` prints for the main job (the real Exudyn sweep)."""
    line = next(c for c in BASH[:1])
    spec = ROOT / line.split("freqmap run ", 1)[1].split()[0]
    r = subprocess.run([str(BIN / "freqmap"), "run", str(spec), "--out", str(tmp_path / "out"), "--json"],
                       capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stderr[-3000:]
    import json

    sw = json.loads(r.stdout)["sweep"]
    assert (sw["n_points"], sw["ok"], sw["skipped"]) == _readme_main_job()
    coeffs = json.loads((tmp_path / "out" / "coeffs.json").read_text())
    n_holdout = int(re.search(r"(\d+) held-out\s+operating points", README).group(1))
    assert coeffs["maps"]["vertical"]["validation"]["count"] == n_holdout, "the README's held-out count is the run's"
