"""Helpers shared by the CLI commands: JSON vs. rich-table output, one-line errors."""

from __future__ import annotations

import json
import sys
from collections.abc import Callable, Iterable, Sequence
from typing import Any

import numpy as np

from freqmap.jsonable import to_jsonable  # noqa: F401  (re-exported for the commands)

JsonOption = "--json"


def print_json(data: Any) -> None:
    """Print one JSON document to stdout."""
    sys.stdout.write(json.dumps(to_jsonable(data), indent=2) + "\n")


def print_table(title: str, columns: Sequence[str], rows: Iterable[Sequence[Any]]) -> None:
    """Print a rich table to stdout."""
    from rich.console import Console
    from rich.table import Table

    table = Table(title=title)
    for col in columns:
        table.add_column(col)
    for row in rows:
        table.add_row(*[fmt(v) for v in row])
    Console().print(table)


def fmt(v: Any) -> str:
    """Format a value for a table cell."""
    if isinstance(v, (float, np.floating)):
        return f"{v:.6g}"
    return str(v)


def emit(data: Any, as_json: bool, human: Callable[[], None]) -> None:
    """Print ``data`` as JSON when ``as_json`` else call ``human()`` to print tables."""
    if as_json:
        print_json(data)
    else:
        human()
