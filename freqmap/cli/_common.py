"""Helpers shared by the CLI commands: one JSON document or tables on stdout, one way to write numbers.

Tables never cut a cell. On a terminal they are rich tables whose text columns wrap and whose number
columns keep their width (the console grows past the terminal rather than ellipsise); piped to a file or
another program they are plain aligned text, one line per row, so ``grep`` and ``awk`` see whole values.
A table of one row prints as a vertical key/value record. Numbers carry 5 significant digits here and
full precision in ``--json``.
"""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import Annotated, Any, TextIO

import numpy as np

from freqmap._io import to_jsonable
from freqmap.cli._typer import typer
from freqmap.errors import ValidationError

__all__ = ["JSON_HELP", "OUT_NAME", "OverwriteFlag", "SIGNIFICANT_DIGITS", "JsonFlag", "aliased", "crane_arg", "deprecated", "emit",
           "fmt", "print_json", "print_record", "print_table", "render_table", "to_jsonable", "unit_of"]

JSON_HELP = "Print one JSON document (full precision) instead of tables."
#: the ``--json`` flag every command takes
JsonFlag = Annotated[bool, typer.Option("--json", help=JSON_HELP)]

#: the one output option of every command that writes files (``-o`` is its short form)
OUT_NAME = "-o/--out"


def deprecated(old: str, new: str) -> None:
    """One ``warning:`` line on stderr: option ``old`` is an old spelling of ``new``, kept for one release."""
    sys.stderr.write(f"warning: {old} is deprecated and will be removed in the next release; use {new}\n")


def aliased(value: Any, old_value: Any, old: str, new: str = OUT_NAME, default: Any = None) -> Any:
    """The value of option ``new``, or of its deprecated spelling ``old`` (with a :func:`deprecated` warning).

    Raises
    ------
    ValidationError
        Both spellings given with different values.
    """
    if old_value is None or old_value is False:
        return value
    deprecated(old, new)
    if value not in (None, default) and value != old_value:
        raise ValidationError(f"{new} {value} and {old} {old_value}: two values for one option; give {new} only")
    return old_value


def crane_arg(crane: str | None, positional: str | None, command: str) -> str:
    """``--crane``, or the deprecated positional crane of ``command`` (one release, with a warning).

    Raises
    ------
    ValidationError
        Neither given, or both with different names.
    """
    if positional is not None:
        deprecated(f"the positional crane ('freqmap {command} {positional}')",
                   f"--crane ('freqmap {command} --crane {positional}')")
        if crane is not None and crane != positional:
            raise ValidationError(f"--crane {crane} and the positional crane {positional}: give --crane only")
        return positional
    if crane is None:
        raise ValidationError(f"freqmap {command}: give the crane with --crane NAME (a registered name, see "
                              "`freqmap cranes`, or a variant .toml file)")
    return crane


#: ``--overwrite``: the one way to write into a folder that holds an earlier run's results
OverwriteFlag = Annotated[bool, typer.Option("--overwrite", help="Replace the results of an earlier run in the "
                                                                 "output folder (refused otherwise, before any "
                                                                 "work).")]

#: digits shown in tables: resolves 0.1 mHz at 1 Hz and 1 Pa at 10 kPa; --json keeps every digit
SIGNIFICANT_DIGITS = 5

#: key suffix -> unit, longest first (``f1_hz_range`` is in Hz, ``k_e_hz_per_m`` in Hz/m)
_UNIT_SUFFIXES = (
    ("_hz_per_m", "Hz/m"), ("_n_per_m", "N/m"), ("_n_m", "N/m"), ("_rad_s", "rad/s"), ("_evals_per_s", "1/s"),
    ("_per_s", "1/s"), ("_us_per_call", "us"), ("_ms_per_point", "ms"), ("_us", "us"), ("_ms", "ms"),
    ("_hz", "Hz"), ("_kg", "kg"), ("_pa", "Pa"), ("_deg", "deg"), ("_m3", "m^3"), ("_m2", "m^2"), ("_m", "m"),
    ("_s", "s"), ("_v", "V"),
)


def unit_of(key: str) -> str:
    """The unit a snake_case key names by its suffix (``lift_stroke_m`` -> ``m``); ``""`` when it names none.

    Counts such as ``vector_n`` or ``samples`` have no unit; a trailing ``_range`` is skipped.
    """
    k = key.removesuffix("_range")
    for suffix, unit in _UNIT_SUFFIXES:
        if k.endswith(suffix):
            return unit
    return ""


def print_json(data: Any) -> None:
    """Print one JSON document to stdout (full float precision; non-finite numbers as null)."""
    sys.stdout.write(json.dumps(to_jsonable(data), indent=2) + "\n")


def fmt(v: Any, unit: str = "") -> str:
    """Format a value for a table cell: numbers to :data:`SIGNIFICANT_DIGITS`, ``unit`` appended to numbers."""
    if v is None:
        return "n/a"
    if isinstance(v, (bool, np.bool_)):
        return "yes" if v else "no"
    if isinstance(v, (list, tuple, np.ndarray)):
        text = "[" + ", ".join(fmt(x) for x in v) + "]"
    elif isinstance(v, (int, np.integer)):
        text = str(int(v))
    elif isinstance(v, (float, np.floating)):
        text = f"{float(v):.{SIGNIFICANT_DIGITS}g}" if math.isfinite(v) else ("n/a" if math.isnan(v) else str(v))
    else:
        return str(v)
    return f"{text} {unit}" if unit and text != "n/a" else text


def _is_number(v: Any) -> bool:
    return v is None or (isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, (bool, np.bool_)))


def _plain(title: str, columns: Sequence[str], cells: list[list[str]], numeric: list[bool], header: bool) -> str:
    """Aligned text, one line per row, nothing wrapped or cut (lines are as long as their cells)."""
    head = [list(columns)] if header else []
    widths = [max(len(r[i]) for r in head + cells) if head + cells else 0 for i in range(len(columns))]

    def line(row: Sequence[str]) -> str:
        parts = [c.rjust(w) if num else c.ljust(w) for c, w, num in zip(row, widths, numeric, strict=True)]
        return "  ".join(parts).rstrip()

    out = [title] if title else []
    if header:
        # the rule under a long last text column stops with its header, not with its longest cell
        rule = [w if i < len(widths) - 1 or numeric[-1] else len(columns[-1]) for i, w in enumerate(widths)]
        out += [line(columns), "  ".join("-" * w for w in rule)]
    out += [line(r) for r in cells]
    return "\n".join(out) + "\n"


def render_table(title: str, columns: Sequence[str], rows: Iterable[Sequence[Any]], *, terminal: bool,
                 width: int | None = None, file: TextIO | None = None, vertical: bool | None = None) -> None:
    """Write a table to ``file`` (default stdout): rich for a terminal, plain text otherwise.

    ``vertical`` (default: when there is exactly one row of more than two columns) prints the row as
    ``column  value`` lines without a header.
    """
    rows = [list(r) for r in rows]
    if vertical is None:
        vertical = len(rows) == 1 and len(columns) > 2
    if vertical:
        rows = [[c, v] for r in rows for c, v in zip(columns, r, strict=True)]
        columns = ["field", "value"]
    _render(title, columns, rows, header=not vertical, terminal=terminal, width=width, file=file)


def _render(title: str, columns: Sequence[str], rows: list[list[Any]], *, header: bool, terminal: bool,
            width: int | None, file: TextIO | None) -> None:
    file = sys.stdout if file is None else file
    numeric = [bool(rows) and all(_is_number(r[i]) for r in rows) for i in range(len(columns))]
    cells = [[fmt(v) for v in r] for r in rows]
    if terminal:  # rich is imported only when a table goes to a terminal (a fast start otherwise)
        try:
            from freqmap.cli._terminal import rich_table
        except ImportError:  # the runtime-only install has no rich: plain text on the terminal too
            file.write(_plain(title, columns, cells, numeric, header))
            return
        rich_table(title, columns, cells, numeric, header, width, file)
    else:
        file.write(_plain(title, columns, cells, numeric, header))


def print_table(title: str, columns: Sequence[str], rows: Iterable[Sequence[Any]], *,
                vertical: bool | None = None) -> None:
    """Print a table to stdout (see :func:`render_table`); one row of more than two columns prints vertically."""
    render_table(title, columns, rows, terminal=sys.stdout.isatty(), vertical=vertical)


def print_record(title: str, record: Mapping[str, Any] | Iterable[tuple[str, Any, str]], *,
                 terminal: bool | None = None, width: int | None = None, file: TextIO | None = None) -> None:
    """Print one record as ``field  value unit`` lines (no header).

    ``record`` is a mapping (the unit is read from each key's suffix, see :func:`unit_of`) or
    ``(label, value, unit)`` triples.
    """
    items = [(k, v, unit_of(k)) for k, v in record.items()] if isinstance(record, Mapping) else list(record)
    rows = [[label, fmt(v, unit)] for label, v, unit in items]
    _render(title, ["field", "value"], rows, header=False,
            terminal=sys.stdout.isatty() if terminal is None else terminal, width=width, file=file)


def emit(data: Any, as_json: bool, human: Callable[[], None]) -> None:
    """Print ``data`` as JSON when ``as_json`` else call ``human()`` to print tables."""
    if as_json:
        print_json(data)
    else:
        human()
