"""Tables on a terminal: rich tables whose columns are sized here, so that rich never has to cut a cell.

Imported by :mod:`freqmap.cli._common` only when a table goes to a terminal: a piped command (and
``freqmap --help``) never loads rich.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TextIO

from rich import box
from rich.console import Console
from rich.table import Table
from rich.text import Text

__all__ = ["fit_widths", "rich_table"]

#: a word longer than this may be folded across lines in a text column other than the first (never cut)
_FOLD_AT = 16


def fit_widths(natural: list[int], least: list[int], room: int) -> list[int]:
    """Column widths within ``room``: the widest columns give way first, none below its ``least``.

    Water filling: the largest cap ``c`` with ``sum(min(natural, max(least, c))) <= room``; when even the
    ``least`` widths do not fit they are returned (the caller widens the console instead of cutting).
    """
    if sum(natural) <= room:
        return natural
    lo, hi = 0, max(natural)
    while lo < hi:  # bisection on the integer cap
        mid = (lo + hi + 1) // 2
        if sum(min(n, max(m, mid)) for n, m in zip(natural, least, strict=True)) <= room:
            lo = mid
        else:
            hi = mid - 1
    return [min(n, max(m, lo)) for n, m in zip(natural, least, strict=True)]


def rich_table(title: str, columns: Sequence[str], cells: list[list[str]], numeric: list[bool], header: bool,
          width: int | None, file: TextIO) -> None:
    """A rich table whose columns are sized here, so that rich never has to cut a cell to fit."""
    rows = ([list(columns)] if header else []) + cells
    natural = [max(len(r[i]) for r in rows) for i in range(len(columns))]
    # a number keeps its width; the first column (the key a reader looks for) wraps between words only;
    # other text wraps between words and folds a word longer than _FOLD_AT characters
    words = [max([len(w) for r in rows for w in r[i].split()] or [1]) for i in range(len(columns))]
    least = [n if num else (w if i == 0 else min(w, _FOLD_AT))
             for i, (n, w, num) in enumerate(zip(natural, words, numeric, strict=True))]
    console = Console(file=file, width=width, force_terminal=True, highlight=False)
    frame = 3 * len(columns) - 3  # one separator and two padding spaces between columns, none at the edges
    widths = fit_widths(natural, least, console.width - frame)
    if sum(widths) + frame > console.width:
        console = Console(file=file, width=sum(widths) + frame, force_terminal=True, highlight=False)
    table = Table(show_header=header,
                  box=box.SIMPLE_HEAD, show_edge=False, pad_edge=False)
    for col, num, w in zip(columns, numeric, widths, strict=True):
        # Text, not markup: a header "x [m]" would lose its unit to rich's [style] tags
        table.add_column(Text(col), justify="right" if num else "left", width=w, no_wrap=num, overflow="fold")
    for row in cells:
        table.add_row(*[Text(c) for c in row])
    if title:  # above the table, not as its title: a title is wrapped to the table's width
        console.print(Text(title, style="bold"))
    console.print(table)


