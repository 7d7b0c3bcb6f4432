"""A fast start and a runtime-only CLI (issue 27 items 4-5).

- Importing the CLI (every command module, for ``freqmap --help``) loads none of SciPy, pandas, Exudyn,
  matplotlib, pyarrow or rich: the offline side is imported only where a command uses it.
- ``freqmap --version`` loads neither the command modules nor typer nor numpy.
- With the offline stack blocked (as in the runtime-only install, numpy only), ``eval``, ``export`` and ``filter``
  run on the argparse stand-in (freqmap.cli._argparse) and give the typer CLI's output; an offline command says
  which extra to install. (tests/test_packaging.py does the same from a real numpy-only venv, marked slow.)
"""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap

from freqmap.paths import DATA_DIR, MAPS_DIR

HEAVY = ("scipy", "pandas", "exudyn", "matplotlib", "pyarrow", "rich", "jsonschema")
BLOCKED = (*HEAVY, "typer", "click", "dask")
PATU = MAPS_DIR / "patu655-appendix-a.json"
FULL = [sys.executable, "-c", "from freqmap.cli import app; app()"]
BLOCKER = textwrap.dedent(f"""
    import sys
    class Block:
        def find_spec(self, name, path=None, target=None):
            if name.split(".")[0] in {BLOCKED!r}:
                raise ModuleNotFoundError(f"No module named {{name!r}}", name=name)
    sys.meta_path.insert(0, Block())
    from freqmap.cli import app
    app()
""")


def _loaded(code: str) -> list[str]:
    r = subprocess.run([sys.executable, "-c", code + "\nimport sys; print(sorted({m.split('.')[0] for m in "
                        "sys.modules}))"], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    return eval(r.stdout.strip().splitlines()[-1])  # noqa: S307 - our own printed list


def test_the_command_modules_import_no_offline_package():
    mods = _loaded("import freqmap.cli.main as a; a.build_cli()")
    assert not [m for m in HEAVY if m in mods], mods


def test_version_loads_no_command_module():
    mods = _loaded("import sys; sys.argv = ['freqmap', '--version']\nfrom freqmap.cli import app; app()")
    assert not [m for m in (*HEAVY, "typer", "numpy") if m in mods], mods


def test_the_help_names_match_the_fit_registry():
    from freqmap.cli import fitting
    from freqmap.fit import DEFAULT_POINTS_PER_AXIS, STAGE1_BASES, STAGE2_BASES

    assert set(fitting.STAGE1_NAMES) == set(STAGE1_BASES) and set(fitting.STAGE2_NAMES) == set(STAGE2_BASES)
    assert fitting.DEFAULT_POINTS_PER_AXIS == DEFAULT_POINTS_PER_AXIS


def _both(*args, cwd):
    lean = subprocess.run([sys.executable, "-c", BLOCKER, *map(str, args)], capture_output=True, text=True,
                          timeout=120, cwd=cwd)
    full = subprocess.run([*FULL, *map(str, args)], capture_output=True, text=True, timeout=120, cwd=cwd)
    return lean, full


def test_eval_and_export_run_without_the_offline_stack(tmp_path):
    lean, full = _both("eval", PATU, "--lift-stroke", "0.2", "--jib-stroke", "0.39", "--mass", "200", "--json",
                       cwd=tmp_path)
    assert lean.returncode == 0 and full.returncode == 0, lean.stderr + full.stderr
    assert json.loads(lean.stdout) == json.loads(full.stdout)
    for fmt in ("c-header", "csv"):
        lean, full = _both("export", PATU, "--format", fmt, cwd=tmp_path)
        assert lean.returncode == 0 and lean.stdout == full.stdout, lean.stderr


def test_filter_runs_without_the_offline_stack(tmp_path, coeffs):
    log = DATA_DIR / "examples" / "tj71f72_step_log.csv"
    for name, run in (("lean.csv", [sys.executable, "-c", BLOCKER]), ("full.csv", FULL)):
        r = subprocess.run([*run, "filter", str(coeffs), str(log), "-o", str(tmp_path / name), "--damping"],
                           capture_output=True, text=True, timeout=120)
        assert r.returncode == 0, r.stderr
    assert (tmp_path / "lean.csv").read_bytes() == (tmp_path / "full.csv").read_bytes()


def test_usage_errors_and_offline_commands_in_the_runtime_only_cli(tmp_path):
    lean, _ = _both("eval", PATU, "--lift-stroke", "0.2", cwd=tmp_path)
    assert lean.returncode == 2 and lean.stderr.splitlines()[-1] == "hint: freqmap eval --help"
    assert lean.stderr.startswith("error: ") and "--jib-stroke" in lean.stderr
    lean, _ = _both("eval", PATU, "--lift-stroke", "0.2", "--jib-stroke", "0.39", "--mass", "200", "--family", "x",
                    cwd=tmp_path)
    assert lean.returncode == 2 and "'x'" in lean.stderr and "vertical" in lean.stderr
    lean, _ = _both("run", "tj71f72", cwd=tmp_path)
    assert lean.returncode == 2 and "pip install 'freqmap[offline]'" in lean.stderr and "Traceback" not in lean.stderr
    lean, _ = _both("--version", cwd=tmp_path)
    assert lean.returncode == 0 and lean.stdout.startswith("freqmap ")
    lean, _ = _both("export", "-h", cwd=tmp_path)
    assert lean.returncode == 0 and "<c-header|st|vectors|csv|mat>" in lean.stdout and "-o" in lean.stdout
