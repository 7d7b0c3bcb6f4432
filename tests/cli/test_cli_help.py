"""Every ``--help`` of every command reads as written in the code: units in brackets, no ``<bool>``.

The help is rendered from the same click tree the console script runs (``freqmap.cli.main.build_cli``), at
80 columns and at 200, in process (stdout captured, i.e. not a terminal), and once through the installed
console script with a pipe.
"""

from __future__ import annotations

import importlib
import os
import re
import subprocess
import sys
import typing
from pathlib import Path

import pytest

cli_app = importlib.import_module("freqmap.cli.main")  # the module; freqmap.cli.main is also the function's name

CLI = cli_app.build_cli()
COMMANDS = [path for path, _cmd in cli_app.walk_commands(CLI)]
FREQMAP = Path(sys.executable).parent / "freqmap"
#: a worktree run with PYTHONPATH=$PWD keeps it in the console script's bare environment
_PYTHONPATH = {k: v for k, v in os.environ.items() if k == "PYTHONPATH"}
UNIT = re.compile(r"\[[^\]\s]+\]")  # "[m]", "[kg]", "[Hz/m]", "[-]"


def _command(path: tuple[str, ...]):
    cmd = CLI
    for name in path[1:]:
        cmd = cmd.commands[name]
    return cmd


def _options(path):
    """The visible options (a hidden one is a deprecated spelling, kept for one release)."""
    return [p for p in _command(path).params if p.param_type_name == "option" and not getattr(p, "hidden", False)]


def _norm(text: str) -> str:
    """One line, single spaces; a hyphen that the wrapper broke a word at is rejoined."""
    return " ".join(text.split()).replace("- ", "-")


def _help(path, capsys, monkeypatch, columns: int) -> str:
    monkeypatch.setenv("COLUMNS", str(columns))
    rc = CLI.main(args=[*path[1:], "--help"], prog_name="freqmap", standalone_mode=False)
    out = capsys.readouterr()
    assert rc in (0, None), out.err
    return out.out


def _id(path) -> str:
    return " ".join(path)


@pytest.mark.parametrize("columns", [80, 200])
@pytest.mark.parametrize("path", COMMANDS, ids=_id)
def test_help_shows_every_help_text_with_its_units(path, columns, capsys, monkeypatch):
    text = _help(path, capsys, monkeypatch, columns)
    flat = _norm(text)
    cmd = _command(path)
    first = _norm(cmd.help.split("\n\n")[0]) if cmd.help else ""
    assert first in flat, f"{_id(path)}: command help changed in rendering:\n{text}"
    for p in cmd.params:
        if p.help and not getattr(p, "hidden", False):
            # the whole help text, its bracketed units included (rich markup used to eat "[m]", "[kg]")
            assert _norm(p.help) in flat, f"{_id(path)} {p.opts or p.name}: help not shown as written:\n{text}"
    assert "<bool>" not in text and "<list[" not in text
    assert not re.search(r"<[a-z]+(,[a-z]+)+>", text), f"{_id(path)}: pair metavar written as a comma list"
    assert "…" not in text


@pytest.mark.parametrize("path", COMMANDS, ids=_id)
def test_every_option_has_help_and_every_number_its_unit(path):
    for p in _options(path):
        if p.name == "help":
            continue
        assert p.help, f"{_id(path)} {p.opts}: option without help"
        annotation = p.type_descriptor.annotation
        kinds = typing.get_args(annotation) or (annotation,)
        if float in kinds:
            assert UNIT.search(p.help), f"{_id(path)} {p.opts}: a number without its unit in brackets: {p.help!r}"
        if p.multiple:
            assert "repeat" in p.help, f"{_id(path)} {p.opts}: say that the option can be repeated"


@pytest.mark.parametrize("path", COMMANDS, ids=_id)
def test_flags_show_no_value_and_lists_show_their_element(path, capsys, monkeypatch):
    text = _help(path, capsys, monkeypatch, 80)
    lines = [ln.strip() for ln in text.splitlines()]
    for p in _options(path):
        decl = ", ".join(sorted(p.opts, key=lambda o: len(o) - len(o.lstrip("-"))))  # click: "-o, --out"
        rest = next((ln[len(decl):] for ln in lines if ln.startswith(decl + " ") or ln == decl), None)
        assert rest is not None, f"{_id(path)} {decl} missing from the help:\n{text}"
        if p.is_flag:
            assert rest == "" or rest.startswith("  "), f"{_id(path)}: flag {decl} shows a value: {rest!r}"
        if p.multiple:
            element = typing.get_args(p.type_descriptor.annotation)[0].__name__.lower()
            assert rest.startswith(f" <{element}>"), f"{_id(path)}: {decl}{rest}"


def test_linearize_help_piped_through_the_console_script():
    r = subprocess.run([str(FREQMAP), "linearize", "--help"], capture_output=True, text=True, timeout=60,
                       env={"COLUMNS": "80", "PATH": "", **_PYTHONPATH})
    assert r.returncode == 0, r.stderr
    flat = _norm(r.stdout)
    for needle in ("Lift cylinder stroke X [m].", "Jib cylinder stroke Y [m].", "Extension s_E [m].",
                   "payload [kg]", "eigenfrequencies [Hz]"):
        assert needle in flat
    assert "<bool>" not in r.stdout and "╭" not in r.stdout
    assert max(len(line) for line in r.stdout.splitlines()) <= 80
