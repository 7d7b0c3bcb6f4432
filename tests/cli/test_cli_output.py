"""Tables cut nothing (piped or on an 80-column terminal), single records print vertically with units, and
every error, usage errors included, is one ``error:`` line (usage errors add one ``hint:`` line), exit 2."""

from __future__ import annotations

import importlib
import io
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
import typer

from freqmap.cli._common import fmt, print_record, render_table, unit_of
from freqmap.errors import ValidationError

cli_app = importlib.import_module("freqmap.cli.main")  # the module; freqmap.cli.main is also the function's name

FREQMAP = Path(sys.executable).parent / "freqmap"
#: a worktree run with PYTHONPATH=$PWD keeps it in the console script's bare environment
_PYTHONPATH = {k: v for k, v in os.environ.items() if k == "PYTHONPATH"}
ROOT = Path(__file__).resolve().parents[2]
PATU_MAP = ROOT / "data" / "maps" / "patu655-appendix-a.json"
ANSI = re.compile(r"\x1b\[[0-9;]*m")


def _run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([str(FREQMAP), *args], capture_output=True, text=True, timeout=120,
                          env={"COLUMNS": "80", "PATH": "", **_PYTHONPATH}, cwd=ROOT)


@pytest.fixture(scope="module")
def show_tj71f72():
    r = _run("show", "--crane", "tj71f72")
    assert r.returncode == 0, r.stderr
    j = _run("show", "--crane", "tj71f72", "--json")
    assert j.returncode == 0, j.stderr
    return r.stdout, json.loads(j.stdout)["figures"]


def test_show_piped_prints_every_field_path_whole_and_once(show_tj71f72):
    text, figures = show_tj71f72
    assert "…" not in text and "..." not in text.replace(" .. ", "")
    keys = [line.split()[0] for line in text.splitlines()[3:] if line.strip()]
    assert len(keys) == len(set(keys)), "duplicate field keys"
    assert keys == [f["field"] for f in figures]
    # a long source note is on its row, whole
    longest = max(figures, key=lambda f: len(f["source"]))
    assert any(longest["field"] in line and longest["source"] in line for line in text.splitlines())


def test_show_on_an_80_column_terminal_cuts_nothing(show_tj71f72):
    _text, figures = show_tj71f72
    buf = io.StringIO()
    render_table("tj71f72", ["field", "value", "unit", "source"],
                 [(f["field"], f["value"], f["unit"], f["source"]) for f in figures], terminal=True, width=80, file=buf)
    out = ANSI.sub("", buf.getvalue())
    assert "…" not in out
    first_column = [line.split()[0] for line in out.splitlines()[3:] if line[:1].strip()]
    assert first_column == [f["field"] for f in figures]  # the key column is never folded
    assert max(len(line.rstrip()) for line in out.splitlines()) <= 80


def test_a_wide_single_row_prints_as_a_vertical_record_and_cuts_nothing():
    """What `bench runtime` printed as 15 columns of '3...'."""
    columns = [f"quantity_{i}_us" for i in range(15)]
    row = [3.14159265358979 * 10 ** i for i in range(15)]
    for terminal in (False, True):
        buf = io.StringIO()
        render_table("runtime benchmark", columns, [row], terminal=terminal, width=80, file=buf)
        out = ANSI.sub("", buf.getvalue())
        assert "…" not in out and "..." not in out
        for c, v in zip(columns, row, strict=True):
            assert re.search(rf"{c}\s+{re.escape(fmt(v))}\s*$", out, re.M), (c, out)


def test_many_numeric_columns_on_a_terminal_widen_instead_of_cutting():
    """Calibrate's parameter table printed '1.01224e+...'."""
    columns = [f"c{i} [Pa]" for i in range(12)]
    rows = [[1.0122449e7 * (k + 1) for k in range(12)] for _ in range(3)]
    buf = io.StringIO()
    render_table("fitted parameters", columns, rows, terminal=True, width=80, file=buf)
    out = ANSI.sub("", buf.getvalue())
    assert "…" not in out
    for k in range(12):
        assert fmt(1.0122449e7 * (k + 1)) in out
    assert "c11 [Pa]" in out  # units in headers survive (no rich markup)


def test_number_format_and_units():
    assert fmt(1.0122449e7) == "1.0122e+07"
    assert fmt(2.314640123) == "2.3146"
    assert fmt(0.0123456, "Hz") == "0.012346 Hz"
    assert fmt(400) == "400" and fmt(True) == "yes" and fmt(None) == "n/a" and fmt(float("nan")) == "n/a"
    assert fmt([0.192, 0.45330001]) == "[0.192, 0.4533]"
    assert unit_of("f1_hz") == "Hz" and unit_of("tip_mass_kg_range") == "kg" and unit_of("k_e_hz_per_m") == "Hz/m"
    assert unit_of("vector_n") == "" and unit_of("samples") == "" and unit_of("scalar_us_per_call") == "us"


def test_print_record_writes_units(capsys):
    print_record("t", {"lift_stroke_m": 0.2, "f1_hz": 2.3146401, "clamped": False, "crane": "patu655"})
    out = capsys.readouterr().out.splitlines()
    assert out == ["t", "lift_stroke_m  0.2 m", "f1_hz          2.3146 Hz", "clamped        no",
                   "crane          patu655"]


def test_eval_piped_is_a_vertical_record_and_json_keeps_full_precision():
    args = ["eval", str(PATU_MAP), "--lift-stroke", "0.2", "--jib-stroke", "0.39", "--mass", "200"]
    r = _run(*args)
    assert r.returncode == 0, r.stderr
    j = json.loads(_run(*args, "--json").stdout)
    lines = dict(line.split(None, 1) for line in r.stdout.splitlines()[1:])
    assert lines["f1_hz"] == f"{fmt(j['f1_hz'])} Hz" and lines["tip_mass_kg"] == "200 kg"
    assert len(repr(j["f1_hz"])) > len(fmt(j["f1_hz"]))


@pytest.mark.parametrize("args, says", [
    (["linearize"], "Missing option"),
    (["linearize", "--crane", "tj71f72", "--bogus"], "No such option: --bogus"),
    (["linearize", "--crane", "tj71f72", "--lift-stroke", "abc", "--jib-stroke", "0.3"], "--lift-stroke"),
    (["eval", str(PATU_MAP), "--lift-stroke", "0.2"], "Missing option"),
    (["nosuchcommand"], "No such command"),
    (["bench", "nosuch"], "No such command"),
    (["calibrate", "--crane", "tj71f72", "-p", "x", "--workers", "0"], "--workers"),
])
def test_usage_errors_are_one_error_line_and_one_hint(args, says):
    r = _run(*args)
    assert r.returncode == 2
    assert r.stdout == ""
    lines = r.stderr.splitlines()
    assert len(lines) == 2, r.stderr
    assert lines[0].startswith("error: ") and says in lines[0]
    command = " ".join(["freqmap", *[a for a in args[:1] if a != "nosuchcommand"]])
    assert lines[1] == f"hint: {command} --help"


def test_freqmap_alone_prints_the_help():
    r = _run()
    assert r.returncode == 2 and "Usage: freqmap" in r.stdout and "linearize" in r.stdout


def _tiny(monkeypatch, exc: BaseException) -> None:
    t = typer.Typer()

    @t.command()
    def boom() -> None:
        raise exc

    monkeypatch.setattr(cli_app, "build_cli", lambda: typer.main.get_command(t))


def test_ctrl_c_exits_130(monkeypatch, capsys):
    _tiny(monkeypatch, KeyboardInterrupt())
    with pytest.raises(SystemExit) as e:
        cli_app.app([])
    assert e.value.code == 130 and capsys.readouterr().err.startswith("interrupted:")


def test_freqmap_error_is_one_line(monkeypatch, capsys):
    _tiny(monkeypatch, ValidationError("grid.tip_mass_kg: count must be >= 1"))
    with pytest.raises(SystemExit) as e:
        cli_app.app([])
    assert e.value.code == 2 and capsys.readouterr().err == "error: grid.tip_mass_kg: count must be >= 1\n"
