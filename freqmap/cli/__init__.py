"""freqmap.cli: the command line (``freqmap.cli.main``); ``freqmap --version`` answers without loading it."""

from __future__ import annotations

import sys
from collections.abc import Sequence

import freqmap

__all__ = ["app"]


def app(argv: Sequence[str] | None = None) -> None:
    """Console-script entry point (:func:`freqmap.cli.main.app`); ``--version`` alone is answered at once."""
    args = list(sys.argv[1:] if argv is None else argv)
    if args == ["--version"]:  # a fast start: no command module, typer or numpy for this one
        sys.stdout.write(f"freqmap {freqmap.__version__}\n")
        return
    from freqmap.cli.main import app as run

    run(argv)
