"""freqmap.cli: the command line (``freqmap.cli.main``); ``freqmap --version`` answers without loading it."""

from __future__ import annotations

import contextlib
import io
import sys
from collections.abc import Sequence
from typing import NamedTuple

import freqmap

__all__ = ["CliResult", "app", "invoke"]


def app(argv: Sequence[str] | None = None) -> None:
    """Console-script entry point (:func:`freqmap.cli.main.app`); ``--version`` alone is answered at once."""
    args = list(sys.argv[1:] if argv is None else argv)
    if args == ["--version"]:  # a fast start: no command module, typer or numpy for this one
        sys.stdout.write(f"freqmap {freqmap.__version__}\n")
        return
    from freqmap.cli.main import app as run

    run(argv)


class CliResult(NamedTuple):
    """What one command printed and returned (:func:`invoke`)."""

    returncode: int
    stdout: str
    stderr: str


def invoke(*args) -> CliResult:
    """Run ``freqmap ARGS`` in this process and capture what it prints: scripts and tests call the command line
    without a new interpreter per call (its start costs ~2 s with the offline stack). ``args`` are converted with
    ``str``; the exit code is 0 unless the command exits with another (usage and input errors: 2)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            app([str(a) for a in args])
            rc = 0
        except SystemExit as exc:
            rc = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
    return CliResult(rc, out.getvalue(), err.getvalue())
