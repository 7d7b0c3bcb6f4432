"""The command-line framework: typer when installed (``freqmap[offline]``), else a small argparse stand-in.

``from freqmap.cli._typer import typer`` in every CLI module: with the runtime-only install
(``pip install freqmap``: numpy only) the commands that work there (``eval``, ``filter``, ``export``) run on
:mod:`freqmap.cli._argparse`, which reads the same ``typer.Option`` / ``typer.Argument`` declarations.
"""

from __future__ import annotations

try:
    import typer

    HAVE_TYPER = True
except ImportError:  # the runtime-only install
    from freqmap.cli import _argparse as typer

    HAVE_TYPER = False

__all__ = ["HAVE_TYPER", "typer"]
