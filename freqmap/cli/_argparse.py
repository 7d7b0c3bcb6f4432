"""A small stand-in for typer on argparse: the runtime-only install (``pip install freqmap``, numpy only).

It reads the same declarations the commands make for typer (``typer.Option`` / ``typer.Argument``, in
``Annotated`` metadata or as defaults; ``Literal`` choices, ``X | None``, ``list[X]`` repeated, ``tuple[X, Y]``
pairs, ``bool`` flags, ``min``/``max``, ``hidden``), so a command is declared once. With ``freqmap[offline]``
typer itself runs the commands and this module is not imported (:mod:`freqmap.cli._typer`).
"""

from __future__ import annotations

import argparse
import inspect
import sys
import typing
from collections.abc import Callable, Sequence
from pathlib import Path
from types import NoneType, UnionType
from typing import Any, Literal

__all__ = ["Abort", "Argument", "ClickException", "Exit", "NoArgsIsHelpError", "Option", "Typer", "UsageError",
           "echo", "get_command"]


class Exit(Exception):  # noqa: N818 - typer's name
    """End the command with ``code`` (typer.Exit)."""

    def __init__(self, code: int = 0) -> None:
        super().__init__(code)
        self.exit_code = code


class Abort(Exception):  # noqa: N818 - typer's name
    """Aborted by the user (typer.Abort)."""


class _Ctx:
    def __init__(self, command_path: str) -> None:
        self.command_path = command_path


class ClickException(Exception):
    """A usage-level error with an exit code (click.ClickException)."""

    exit_code = 2

    def format_message(self) -> str:
        return str(self.args[0]) if self.args else ""


class UsageError(ClickException):
    """Bad usage: one ``error:`` line and a ``hint:`` naming the command's help."""

    def __init__(self, message: str, command_path: str = "freqmap") -> None:
        super().__init__(message)
        self.ctx = _Ctx(command_path)


class NoArgsIsHelpError(UsageError):
    """A group called without a command: its help, as a usage error."""


class _Info:
    def __init__(self, kind: str, args: tuple, kw: dict) -> None:
        decls = [a for a in args if isinstance(a, str) and a.startswith("-")]
        rest = [a for a in args if not (isinstance(a, str) and a.startswith("-"))]
        self.kind, self.decls, self.kw = kind, decls, kw
        self.default = rest[0] if rest else kw.get("default", inspect.Parameter.empty)


def Option(*args: Any, **kw: Any) -> _Info:  # noqa: N802 - typer's name
    """An option declaration (typer.Option): ``"--name"``/``"-n"`` strings, an optional default, keywords."""
    return _Info("option", args, kw)


def Argument(*args: Any, **kw: Any) -> _Info:  # noqa: N802 - typer's name
    """A positional argument declaration (typer.Argument)."""
    return _Info("argument", args, kw)


def echo(message: Any = "", err: bool = False, nl: bool = True) -> None:
    """Print to stdout, or stderr with ``err`` (typer.echo)."""
    stream = sys.stderr if err else sys.stdout
    stream.write(f"{message}{chr(10) if nl else ''}")


class Typer:
    """Commands and sub-groups registered by decorator (the part of typer.Typer freqmap uses)."""

    def __init__(self, name: str | None = None, help: str | None = None, **_ignored: Any) -> None:  # noqa: A002
        self.name, self.help = name, help
        self.commands: dict[str, Callable] = {}
        self.groups: dict[str, Typer] = {}
        self.main_callback: Callable | None = None

    def command(self, name: str | None = None, **_ignored: Any) -> Callable[[Callable], Callable]:
        def register(f: Callable) -> Callable:
            self.commands[name or f.__name__.replace("_", "-")] = f
            return f
        return register

    def callback(self, **_ignored: Any) -> Callable[[Callable], Callable]:
        def register(f: Callable) -> Callable:
            self.main_callback = f
            return f
        return register

    def add_typer(self, app: Typer, name: str | None = None, **_ignored: Any) -> None:
        self.groups[name or app.name or "group"] = app


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> typing.NoReturn:
        raise UsageError(message[:1].upper() + message[1:] + ".", self.prog)


def _unwrap(annotation: Any) -> tuple[Any, _Info | None]:
    if typing.get_origin(annotation) is typing.Annotated:
        base, *meta = typing.get_args(annotation)
        return base, next((m for m in meta if isinstance(m, _Info)), None)
    return annotation, None


def _spec(name: str, annotation: Any, default: Any) -> tuple[_Info, dict[str, Any], Any]:
    """(declaration, argparse keywords, default) of one parameter."""
    base, info = _unwrap(annotation)
    if info is None:
        info, default = default, default.default
    if isinstance(base, UnionType) or typing.get_origin(base) is typing.Union:
        base = next(a for a in typing.get_args(base) if a is not NoneType)
    text = (info.kw.get("help") or "").replace("%", "%%")  # argparse formats help with %
    kw: dict[str, Any] = {"help": argparse.SUPPRESS if info.kw.get("hidden") else text}
    origin, args = typing.get_origin(base), typing.get_args(base)
    if origin is Literal:
        kw |= {"choices": list(args), "metavar": "<" + "|".join(map(str, args)) + ">"}
    elif origin is list:
        kw |= {"type": args[0], "action": "append"} if info.kind == "option" else {"type": args[0], "nargs": "*"}
    elif origin is tuple:
        kw |= {"type": args[0], "nargs": len(args)}
    elif base is bool:
        kw |= {"action": "store_true"}
    else:
        kw |= {"type": base if base in (int, float, str, Path) else str}
    if "metavar" not in kw and "type" in kw and not info.kw.get("metavar"):
        kw["metavar"] = f"<{kw['type'].__name__.lower()}>"  # as typer prints it
    if info.kw.get("metavar") is not None and "metavar" not in kw:
        kw["metavar"] = info.kw["metavar"] or None
    required = default is ... or default is inspect.Parameter.empty
    if info.kind == "option":
        kw["required"] = required
    elif not required and "nargs" not in kw:
        kw["nargs"] = "?"
    return info, kw, None if required else default


def _add(parser: argparse.ArgumentParser, f: Callable) -> list[tuple[str, _Info, Any]]:
    hints = typing.get_type_hints(f, include_extras=True)
    params = []
    for name, p in inspect.signature(f).parameters.items():
        info, kw, default = _spec(name, hints.get(name, str), p.default)
        if info.kind == "option":
            parser.add_argument(*(info.decls or ["--" + name.replace("_", "-")]), dest=name, default=default, **kw)
        else:
            kw.pop("metavar", None) if kw.get("metavar") is None else None
            parser.add_argument(name, default=default, **kw)
        params.append((name, info, default))
    return params


def _check_bounds(params, values: dict[str, Any], prog: str) -> None:
    for name, info, _default in params:
        v, lo, hi = values.get(name), info.kw.get("min"), info.kw.get("max")
        for x in (v if isinstance(v, list) else [v]):
            if x is not None and ((lo is not None and x < lo) or (hi is not None and x > hi)):
                opt = (info.decls or ["--" + name.replace("_", "-")])[-1]
                raise UsageError(f"Invalid value for '{opt}': {x} is not in the range "
                                 f"{'x>=' + str(lo) if hi is None else f'{lo}<=x<=' + str(hi)}.", prog)


class Command:
    """The parser of a :class:`Typer` tree; :meth:`main` runs argv like click's ``Command.main``."""

    def __init__(self, app: Typer) -> None:
        self.app = app

    def _build(self, app: Typer, parser: argparse.ArgumentParser, table: dict) -> None:
        subs = parser.add_subparsers(dest=f"_command_{id(app)}", metavar="COMMAND", parser_class=_Parser)
        for name, f in app.commands.items():
            doc = inspect.getdoc(f) or ""
            doc = doc.replace("%", "%%")
            sp = subs.add_parser(name, help=doc.split("\n\n")[0], description=doc,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
            table[id(sp)] = (f, _add(sp, f), sp)
            sp.set_defaults(_leaf=id(sp))
        for name, group in app.groups.items():
            gp = subs.add_parser(name, help=group.help, description=group.help)
            gp.set_defaults(_group=gp)
            self._build(group, gp, table)

    def main(self, args: Sequence[str] | None = None, prog_name: str = "freqmap", standalone_mode: bool = False):
        argv = list(sys.argv[1:] if args is None else args)
        root = _Parser(prog=prog_name, description=self.app.help)
        table: dict = {}
        main_params = _add(root, self.app.main_callback) if self.app.main_callback else []
        self._build(self.app, root, table)
        head = argv[: next((i for i, a in enumerate(argv) if not a.startswith("-")), len(argv))]
        for _n, info, _d in main_params:  # eager options (--version) act before the command is parsed
            if info.kw.get("is_eager") and info.kw.get("callback") and set(info.decls) & set(head):
                info.kw["callback"](True)
        ns = vars(root.parse_args(argv))
        if "_leaf" not in ns:  # `freqmap` or `freqmap bench` alone: the help, as a usage error
            raise NoArgsIsHelpError((ns.get("_group") or root).format_help().rstrip("\n"), prog_name)
        f, params, sp = table[ns["_leaf"]]
        _check_bounds(params, ns, sp.prog)
        if self.app.main_callback:
            self.app.main_callback(**{n: ns.get(n) for n, _i, _d in main_params})
        return f(**{n: ns.get(n) for n, _i, _d in params})


def get_command(app: Typer) -> Command:
    """The runnable command tree of ``app`` (typer.main.get_command)."""
    return Command(app)
