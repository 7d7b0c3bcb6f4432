"""freqmap.cli: the command line (``freqmap.cli.app``); ``freqmap --version`` answers without loading it."""

from __future__ import annotations

import sys
from collections.abc import Sequence

import freqmap

__all__ = ["app"]


def app(argv: Sequence[str] | None = None) -> None:
    """Console-script entry point (:func:`freqmap.cli.app.app`); ``--version`` alone is answered at once."""
    args = list(sys.argv[1:] if argv is None else argv)
    if args == ["--version"]:  # a fast start: no command module, typer or numpy for this one
        sys.stdout.write(f"freqmap {freqmap.__version__}\n")
        return
    from freqmap.cli.app import app as run

    # importing the submodule freqmap.cli.app bound the package's name `app` to it: keep the entry point there
    globals()["app"] = _ENTRY
    run(argv)


_ENTRY = app
