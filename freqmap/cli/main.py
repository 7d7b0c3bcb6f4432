"""freqmap command line. Thin: every command lives in ``freqmap.cli.<area>``.

Conventions for every command: tables by default (plain text when stdout is not a terminal), ``--json`` for
one JSON document on stdout; exit code 0 on success, 2 with a one-line ``error: ...`` on stderr for bad input
and bad usage alike (usage errors add one ``hint:`` line), 130 on Ctrl-C.
"""

from __future__ import annotations

import importlib
import inspect
import os
import sys
import typing
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Annotated

import freqmap
from freqmap.cli._typer import HAVE_TYPER, typer
from freqmap.errors import FreqmapError, ValidationError

if HAVE_TYPER:
    from typer.core import TyperGroup

    try:  # typer >= 0.26 carries its own copy of click
        from typer._click.exceptions import ClickException, NoArgsIsHelpError, UsageError
    except ImportError:  # pragma: no cover - older typer runs on click itself
        from click.exceptions import ClickException, NoArgsIsHelpError, UsageError
else:  # the runtime-only install: the same commands on argparse (freqmap.cli._argparse)
    from freqmap.cli._argparse import ClickException, NoArgsIsHelpError, UsageError

    TyperGroup = type(None)

__all__ = ["COMMAND_MODULES", "app", "build_cli", "walk_commands"]

_app = typer.Typer(
    name="freqmap",
    help="Lowest-natural-frequency maps of hydraulic log cranes and the adaptive command filter.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    # -h and --help on every command (sub-commands inherit the root context's names)
    context_settings={"help_option_names": ["-h", "--help"]},
    # plain help: rich markup would read the units in brackets ("[m]", "[kg]") as style tags and drop them
    rich_markup_mode=None,
)



def _print_version(value: bool) -> None:
    if value:
        typer.echo(f"freqmap {freqmap.__version__}")
        raise typer.Exit()


@_app.callback()
def _main(
    version: Annotated[bool, typer.Option("--version", is_eager=True, callback=_print_version,
                                          help="Print the freqmap version and exit.")] = False,
    crane_dir: Annotated[list[Path] | None, typer.Option(
        "--crane-dir", help="Folder of your own crane variant files; their names become registered crane names, "
                            "searched before the shipped ones (repeat; adds to FREQMAP_CRANE_PATH).")] = None,
) -> None:
    """Lowest-natural-frequency maps of hydraulic log cranes and the adaptive command filter."""
    for d in reversed(crane_dir or []):
        if not d.is_dir():
            raise ValidationError(f"--crane-dir {d}: not a folder")
        os.environ["FREQMAP_CRANE_PATH"] = os.pathsep.join(
            [str(d.resolve()), *filter(None, os.environ.get("FREQMAP_CRANE_PATH", "").split(os.pathsep))])


# One module per area; each defines register(app). Add a line here for a new area.
COMMAND_MODULES = [
    "freqmap.cli.cranes",
    "freqmap.cli.fitting",
    "freqmap.cli.bench",
    "freqmap.cli.run",
    "freqmap.cli.control",
    "freqmap.cli.model",
    "freqmap.cli.calibrate",
    "freqmap.cli.tune",
    "freqmap.cli.simulate",
    "freqmap.cli.info",
]

for _name in COMMAND_MODULES:
    importlib.import_module(_name).register(_app)

#: what ``freqmap[offline]`` adds to the runtime-only install (numpy); a command that needs one says so
OFFLINE_PACKAGES = ("exudyn", "scipy", "pandas", "pyarrow", "matplotlib", "jsonschema", "typer", "rich", "dask")

INTERRUPTED = ("interrupted: the work finished so far is on disk; `freqmap run`, `sweep` and `simulate` continue "
               "it with --resume")


def walk_commands(cmd, path: tuple[str, ...] = ("freqmap",)) -> Iterator[tuple[tuple[str, ...], object]]:
    """Every command and group below ``cmd`` (itself first) with its command path, e.g. ``("freqmap", "bench")``."""
    yield path, cmd
    if isinstance(cmd, TyperGroup):
        for name, sub in cmd.commands.items():
            yield from walk_commands(sub, (*path, name))


def _element_metavar(param) -> str | None:
    """``<str>`` for a repeatable option and ``<float> <float>`` for a pair, instead of typer's ``<list[str]>``
    and ``<float,float>`` (which read as one value written as a Python list or a comma list)."""
    desc = getattr(param, "type_descriptor", None)  # typer >= 0.26; older typer prints click's TEXT, FLOAT
    if desc is None or param.param_type_name != "option" or param.metavar is not None:
        return None
    args = typing.get_args(desc.annotation)
    if getattr(param, "multiple", False) and len(args) == 1:
        return f"<{_type_name(args[0])}>"
    if param.nargs > 1 and len(args) == param.nargs:
        return " ".join(f"<{_type_name(a)}>" for a in args)
    return None


def _type_name(annotation) -> str:
    return annotation.__name__.lower() if isinstance(annotation, type) else str(annotation)


def build_cli():
    """The click command tree of the freqmap app, with plain help and value-only metavars on every command
    (the argparse stand-in's tree with the runtime-only install)."""
    if not HAVE_TYPER:
        return typer.get_command(_app)
    cli = typer.main.get_command(_app)
    for _path, cmd in walk_commands(cli):
        # sub-apps (bench) are separate typer.Typer objects with their own markup mode
        cmd.rich_markup_mode = None
        if cmd.help and not cmd.short_help:
            # the whole first sentence in command lists (click cuts it at the width with "...")
            cmd.short_help = _first_sentence(cmd.help)
        for param in cmd.params:
            if param.param_type_name == "argument" and getattr(param, "hidden", False):
                # a deprecated positional form (linearize's crane): accepted, not advertised in the usage line
                param.get_usage_pieces = lambda ctx: []
            metavar = _element_metavar(param)
            if metavar is not None:
                param.metavar = metavar
    return cli


def _first_sentence(text: str) -> str:
    paragraph = " ".join(inspect.cleandoc(text).split("\n\n")[0].split())
    head, dot, _rest = paragraph.partition(". ")
    return head + dot.strip()


def _usage_error(exc: UsageError) -> int:
    """One ``error:`` line and one ``hint:`` line on stderr (click prints Usage / Try / Error)."""
    # typer's Literal choices say "Value error, 'x' is not one of ..."; the first two words add nothing
    message = " ".join(exc.format_message().split()).replace("Value error, ", "")
    path = exc.ctx.command_path if exc.ctx is not None else "freqmap"
    sys.stderr.write(f"error: {message}\nhint: {path} --help\n")
    return exc.exit_code


def app(argv: Sequence[str] | None = None) -> None:
    """Console-script entry point: run the commands; errors of every kind end as one ``error:`` line."""
    try:
        rc = build_cli().main(args=argv, prog_name="freqmap", standalone_mode=False)
    except FreqmapError as exc:
        sys.stderr.write(f"error: {exc}\n")
        sys.exit(2)
    except NoArgsIsHelpError as exc:  # `freqmap` or `freqmap bench` alone: the help, as a usage error
        sys.stdout.write(exc.format_message() + "\n")
        sys.exit(exc.exit_code)
    except UsageError as exc:
        sys.exit(_usage_error(exc))
    except ClickException as exc:
        sys.stderr.write(f"error: {' '.join(exc.format_message().split())}\n")
        sys.exit(exc.exit_code)
    except (typer.Exit, SystemExit) as exc:  # pragma: no cover - normal exits
        code = getattr(exc, "exit_code", getattr(exc, "code", 0))
        sys.exit(code or 0)
    except typer.Abort:
        sys.stderr.write("aborted\n")
        sys.exit(130)
    except ImportError as exc:  # an offline command with the runtime-only install: say which extra
        top = (exc.name or "").split(".")[0]
        if top not in OFFLINE_PACKAGES:
            raise
        command = next((a for a in (sys.argv[1:] if argv is None else argv) if not a.startswith("-")), "")
        sys.stderr.write(f"error: freqmap {command} needs {top}, which the runtime-only install (numpy only) leaves "
                         f"out: pip install 'freqmap[offline]' (eval, filter and export run without it)\n")
        sys.exit(2)
    except OSError as exc:  # a full disk or a read-only folder at any stage: one line, the work so far kept
        from freqmap._io import DISK_ERRORS, write_failure

        msg = write_failure(exc) if exc.errno in DISK_ERRORS else " ".join(str(exc).split())
        sys.stderr.write(f"error: {msg}\n")
        sys.exit(2)
    if isinstance(rc, int) and not isinstance(rc, bool) and rc != 0:
        if rc == 130:
            sys.stderr.write(INTERRUPTED + "\n")
        sys.exit(rc)
