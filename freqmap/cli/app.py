"""freqmap command line. Thin: every command lives in ``freqmap.cli.<area>``.

Conventions for every command: human-readable rich tables by default, ``--json`` for one JSON document
on stdout; exit code 0 on success, 2 with a one-line ``error: ...`` on stderr for bad input.
"""

from __future__ import annotations

import importlib
import sys

import typer

from freqmap.errors import FreqmapError

_app = typer.Typer(
    name="freqmap",
    help="Lowest-natural-frequency maps of hydraulic log cranes and the adaptive command filter.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)

# One module per area; each defines register(app). Add a line here for a new area.
COMMAND_MODULES = [
    "freqmap.cli.cranes",
    "freqmap.cli.fitting",
    "freqmap.cli.bench",
    "freqmap.cli.run",
    "freqmap.cli.control",
    "freqmap.cli.model",
    "freqmap.cli.calibrate",
]

for _name in COMMAND_MODULES:
    importlib.import_module(_name).register(_app)


def app() -> None:
    """Console-script entry point: run the typer app, turning FreqmapError into a one-line error."""
    try:
        rc = _app(standalone_mode=False)  # returns the code of typer.Exit / Ctrl-C (130) instead of exiting
    except FreqmapError as exc:
        sys.stderr.write(f"error: {exc}\n")
        sys.exit(2)
    except (typer.Exit, SystemExit) as exc:  # pragma: no cover - normal exits
        code = getattr(exc, "exit_code", getattr(exc, "code", 0))
        sys.exit(code or 0)
    except Exception as exc:
        # usage errors of the (vendored) click inside typer: print usage/help and exit with their code
        show, code = getattr(exc, "show", None), getattr(exc, "exit_code", None)
        if callable(show) and isinstance(code, int):
            show()
            sys.exit(code)
        if type(exc).__name__ == "Abort":
            sys.stderr.write("aborted\n")
            sys.exit(130)
        raise
    if isinstance(rc, int) and not isinstance(rc, bool) and rc != 0:
        if rc == 130:
            sys.stderr.write("interrupted: the work finished so far is on disk; `freqmap run` and `freqmap sweep` "
                             "continue it with --resume\n")
        sys.exit(rc)
