"""One CLI vocabulary (issue 28 item 4): every command's help is walked and an option spelled two ways fails.

- ``-h`` and ``--help`` on every command and group;
- one output option, ``-o/--out``, wherever a command writes files (old spellings hidden, with a warning);
- the crane as ``--crane`` (the positional form of 0.1 hidden, with a warning);
- choices listed in ``--help`` (no ``<str>`` for an enumeration);
- no concept spelled two ways across commands: option names are compared after dropping a unit suffix
  (``--slew-angle`` / ``--slew-angle-deg``) and mapping known synonyms (``--output`` / ``--out``,
  ``--repeat`` / ``--repeats``).
"""

from __future__ import annotations

import importlib
import json
import os
import subprocess
import sys
from collections import defaultdict
from pathlib import Path

import pytest

cli_app = importlib.import_module("freqmap.cli.main")

CLI = cli_app.build_cli()
COMMANDS = list(cli_app.walk_commands(CLI))
FREQMAP = Path(sys.executable).parent / "freqmap"
ROOT = Path(__file__).resolve().parents[2]
PATU_MAP = ROOT / "data" / "maps" / "patu655-appendix-a.json"
#: unit suffixes an option name may carry; the same option without it is the same concept
UNIT_SUFFIXES = ("-hz-per-m", "-deg", "-hz", "-kg", "-pa", "-m", "-s", "-v")
#: spellings that name one concept
SYNONYMS = {"output": "out", "repeat": "repeats", "force": "overwrite"}
#: commands that write files and so take -o/--out
WRITERS = {"run", "sweep", "fit", "export", "filter", "calibrate", "simulate", "tune", "identify"}


def _visible(cmd):
    return [p for p in cmd.params if p.param_type_name == "option" and not getattr(p, "hidden", False)]


def _concept(opt: str) -> str:
    name = opt.lstrip("-")
    for suffix in UNIT_SUFFIXES:
        if name.endswith(suffix) and len(name) > len(suffix):
            name = name[: -len(suffix)]
            break
    return SYNONYMS.get(name, name)


def _help(path: tuple[str, ...], flag: str, capsys) -> str:
    rc = CLI.main(args=[*path[1:], flag], prog_name="freqmap", standalone_mode=False)
    out = capsys.readouterr()
    assert rc in (0, None), out.err
    return out.out


def _run(*args, cwd=None) -> subprocess.CompletedProcess:
    env = {**os.environ, "COLUMNS": "200"}
    return subprocess.run([str(FREQMAP), *map(str, args)], capture_output=True, text=True, timeout=300, env=env,
                          cwd=cwd)


@pytest.mark.parametrize("path", [p for p, _c in COMMANDS], ids=" ".join)
def test_dash_h_is_help_everywhere(path, capsys):
    short = _help(path, "-h", capsys)
    assert short == _help(path, "--help", capsys) and "-h, --help" in short


def test_no_option_is_spelled_two_ways():
    spellings = defaultdict(set)
    for path, cmd in COMMANDS:
        for p in _visible(cmd):
            for o in p.opts + p.secondary_opts:
                if o.startswith("--"):
                    spellings[_concept(o)].add((o, " ".join(path)))
    twice = {k: sorted(v) for k, v in spellings.items() if len({o for o, _ in v}) > 1}
    assert not twice, f"options spelled two ways: {twice}"


def test_every_writer_takes_dash_o_out_and_nothing_else_is_called_output():
    for path, cmd in COMMANDS:
        opts = {o for p in _visible(cmd) for o in p.opts}
        assert "--output" not in opts, path
        if path[-1] in WRITERS and len(path) == 2:
            out = [p for p in _visible(cmd) if "--out" in p.opts]
            assert out and set(out[0].opts) == {"-o", "--out"}, f"{path}: {[p.opts for p in _visible(cmd)]}"


def test_the_crane_is_always_the_option_crane():
    for path, cmd in COMMANDS:
        args = [p.name for p in cmd.params if p.param_type_name == "argument" and not getattr(p, "hidden", False)]
        assert "crane" not in args, f"{path}: positional crane"


@pytest.mark.parametrize("command, option, choices", [
    ("export", "--format", "c-header|st|vectors|csv|mat"), ("export", "--precision", "float64|float32"), ("export", "--family", "vertical|lateral"),
    ("export", "--shaper", "zv|mzv|zvd|ei|2hump_ei"), ("eval", "--family", "vertical|lateral"),
    ("filter", "--on-bad-sample", "refuse|hold"), ("filter", "--shaper", "zv|mzv|zvd|ei|2hump_ei"),
    ("linearize", "--model", "planar|3d"), ("calibrate", "--loss", "linear|soft_l1|huber|cauchy|arctan"),
    ("fit", "--stage1-basis", "thesis-quadratic|linear|cubic"),
])
def test_enumerations_list_their_choices_in_help(command, option, choices, capsys):
    text = _help(("freqmap", command), "--help", capsys)
    line = next(ln for ln in text.splitlines() if ln.strip().startswith(option + " "))
    assert f"<{choices}>" in line, line


def test_old_spellings_still_work_with_one_warning(tmp_path):
    r = _run("export", PATU_MAP, "--output", tmp_path / "a.h")
    assert r.returncode == 0, r.stderr
    assert "warning: --output is deprecated and will be removed in the next release; use -o/--out" in r.stderr
    assert (tmp_path / "a.h").read_text() == _run("export", PATU_MAP).stdout
    r = _run("show", "tj71f72", "--json")
    assert r.returncode == 0 and json.loads(r.stdout)["name"] == "tj71f72"
    assert r.stderr.startswith("warning: the positional crane") and "--crane tj71f72" in r.stderr
    r = _run("show", "--json")
    assert r.returncode == 2 and r.stderr.startswith("error: freqmap show: give the crane with --crane")


def test_the_same_option_given_two_ways_with_two_values_is_refused(tmp_path):
    r = _run("export", PATU_MAP, "-o", tmp_path / "a.h", "--output", tmp_path / "b.h")
    assert r.returncode == 2 and "two values for one option" in r.stderr
    assert not (tmp_path / "a.h").exists() and not (tmp_path / "b.h").exists()


def test_calibrate_dash_o_naming_a_variant_file_is_refused_with_the_new_option():
    r = _run("calibrate", "--crane", "tj71f72", "-p", "hydraulics.beta_eff_pa", "-o", "x.toml")
    assert r.returncode == 2 and "--variant-file x.toml" in r.stderr


def test_controller_names_are_read_strictly_and_listed():
    r = _run("simulate", "step_stop", "--controllers", "ramp04")
    assert r.returncode == 2
    assert r.stderr.strip() == ("error: --controllers[0] = 'ramp04': ramp time [s] '04' has a leading zero, which "
                                "is ambiguous; write ramp0.4 or ramp4")
    r = _run("controllers", "--json")
    assert r.returncode == 0
    forms = {c["form"] for c in json.loads(r.stdout)["controllers"]}
    assert {"raw", "ramp<seconds>", "af<percent>", "lp<percent>", "<shaper>"} <= forms


def test_scenarios_lists_the_shipped_ones_and_unknown_names_say_them(tmp_path):
    from freqmap.paths import SCENARIOS_DIR

    r = _run("scenarios", "--json", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    names = {s["name"] for s in json.loads(r.stdout)["scenarios"]}
    assert names == {p.stem for p in SCENARIOS_DIR.glob("*.toml")} and "step_stop" in names
    r = _run("simulate", "no_such", cwd=tmp_path)
    assert r.returncode == 2 and "shipped scenarios by name" in r.stderr and "step_stop" in r.stderr


def test_tune_reads_its_candidates_strictly_and_says_how(tmp_path):
    r = _run("tune", PATU_MAP, "--eigendata", ROOT / "data" / "reference" / "thesis_appendix_a.csv",
             "--candidates", "lp04")
    assert r.returncode == 2 and "write lp0.4 or lp4" in r.stderr


@pytest.mark.slow
def test_a_shipped_scenario_runs_by_name_from_an_empty_folder(tmp_path):
    r = _run("simulate", "step_stop", "--controllers", "ramp0.4,af25", "--duration", "3", "--no-plots", "--json",
             cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "simulate: af25 read as adaptive low-pass at 25 % of the map's f1 (eq. 3.28), no damping" in r.stderr
    doc = json.loads(r.stdout)
    assert [c["controller"] for c in doc["controllers"]] == ["ramp0.4", "af25"]
    assert (tmp_path / "out" / "tj71f72-calibrated" / "simulate" / "step_stop" / "summary.json").is_file()
