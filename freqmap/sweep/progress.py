"""Progress of a sweep on stderr: a rich bar on a terminal, plain lines in a batch job or a log file.

When stderr is not a terminal a bar cannot redraw (it would print nothing until the end, or one line per
update), so :class:`PlainProgress` prints one line about every ``interval_s`` seconds::

    sweep tj71f72: 120/300 points (40 %), 12.3 points/s, ETA 15 s; ok 118 failed 0 skipped 2

The rate counts the points done by this run only (a resumed run does not count the chunks it kept), and a
line is printed only once a rate exists, so no ``nan`` is ever shown.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Mapping
from typing import TextIO

from rich.console import Console
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TaskProgressColumn,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)
from rich.text import Text

__all__ = ["DEFAULT_PROGRESS_INTERVAL_S", "PlainProgress", "RichProgress", "SweepProgress", "make_progress"]

#: Seconds between two plain progress lines.
DEFAULT_PROGRESS_INTERVAL_S = 10.0


def _counts_text(counts: Mapping[str, int]) -> str:
    return " ".join(f"{k} {v}" for k, v in counts.items())


class SweepProgress:
    """No progress at all (the base of the two displays): ``advance`` and ``close`` do nothing."""

    def advance(self, n: int, counts: Mapping[str, int]) -> None:
        """``n`` more points done; ``counts`` per status so far."""

    def close(self) -> None:
        """The sweep ended (also after an error)."""


class PlainProgress(SweepProgress):
    """Plain progress lines every ``interval_s`` seconds (points done of total, rate [points/s], ETA [s]).

    Parameters
    ----------
    label : str
        Start of every line, e.g. ``"sweep tj71f72"``.
    total : int
        Points this run computes.
    interval_s : float
        Seconds between lines.
    clock : callable
        Monotonic clock [s] (a fake one in tests).
    stream : file
        Where the lines go (stderr).
    """

    def __init__(self, label: str, total: int, interval_s: float = DEFAULT_PROGRESS_INTERVAL_S,
                 clock: Callable[[], float] = time.monotonic, stream: TextIO | None = None) -> None:
        self.label, self.total, self.interval_s, self.clock = label, total, float(interval_s), clock
        self.stream = stream if stream is not None else sys.stderr
        self.t0 = self.last = clock()
        self.done = 0
        self.counts: Mapping[str, int] = {}
        self.printed_done = -1

    def line(self) -> str:
        """The current progress line."""
        elapsed = self.clock() - self.t0
        pct = 100.0 * self.done / self.total if self.total else 100.0
        text = f"{self.label}: {self.done}/{self.total} points ({pct:.0f} %)"
        if self.done > 0 and elapsed > 0:
            rate = self.done / elapsed
            text += f", {rate:.3g} points/s, ETA {(self.total - self.done) / rate:.0f} s"
        return text + (f"; {_counts_text(self.counts)}" if self.counts else "")

    def _print(self) -> None:
        print(self.line(), file=self.stream, flush=True)
        self.printed_done = self.done

    def advance(self, n: int, counts: Mapping[str, int]) -> None:
        """Count ``n`` points; print a line when ``interval_s`` has passed since the last one."""
        self.done += n
        self.counts = dict(counts)
        now = self.clock()
        if now - self.last >= self.interval_s:
            self.last = now
            self._print()

    def close(self) -> None:
        """A last line, unless the last printed line already says the same."""
        if self.done != self.printed_done and self.total:
            self._print()


class _Rate(TextColumn):
    """Progress column: points per second."""

    def render(self, task) -> Text:
        s = task.finished_speed or task.speed
        return Text(f"{s:.1f} pt/s" if s else "- pt/s")


class RichProgress(SweepProgress):
    """A rich progress bar on stderr (rate, ETA)."""

    def __init__(self, label: str, total: int) -> None:
        self.label = label
        self.bar = Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TaskProgressColumn(),
                            _Rate(""), TimeElapsedColumn(), TextColumn("ETA"), TimeRemainingColumn(),
                            console=Console(stderr=True), transient=False)
        self.bar.start()
        self.task = self.bar.add_task(label, total=total)

    def advance(self, n: int, counts: Mapping[str, int]) -> None:
        """Move the bar by ``n`` points."""
        self.bar.update(self.task, advance=n, description=f"{self.label}: {_counts_text(counts)}")

    def close(self) -> None:
        """Stop the bar."""
        self.bar.stop()


def make_progress(enabled: bool, label: str, total: int, *, interval_s: float = DEFAULT_PROGRESS_INTERVAL_S,
                  stream: TextIO | None = None, clock: Callable[[], float] = time.monotonic) -> SweepProgress:
    """The progress display of a sweep: none, a rich bar (stderr is a terminal) or plain lines (it is not)."""
    if not enabled:
        return SweepProgress()
    stream = stream if stream is not None else sys.stderr
    isatty = getattr(stream, "isatty", None)
    if stream is sys.stderr and isatty is not None and isatty():
        return RichProgress(label, total)
    return PlainProgress(label, total, interval_s, clock, stream)
