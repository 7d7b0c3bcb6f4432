"""Progress of a calibration on stderr: one line per iteration on a terminal, one about every 10 s otherwise.

A calibration runs for minutes (two fit stages per trapped-chamber option and a held-out fit, each a few
dozen residual evaluations of ~100 model points). Each line says where it is::

    calibrate tj71f72 [trapped chambers piston] robust fit: iteration 7, cost 0.01234 Hz^2, RMS 0.0412 Hz
    (best 0.0398 Hz), 2100 model points, elapsed 45 s

On a terminal every residual evaluation prints its line; when stderr is not a terminal (a batch job, a log
file) a line is printed only when ``interval_s`` has passed since the last one, plus one at every stage
change and at the first iteration of every fit stage, so a log stays short but never silent for long.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from typing import TextIO

__all__ = ["CalibrationProgress", "DEFAULT_INTERVAL_S"]

#: Seconds between two progress lines when stderr is not a terminal.
DEFAULT_INTERVAL_S = 10.0


class CalibrationProgress:
    """Progress lines of one calibration (see the module docstring).

    Parameters
    ----------
    label : str
        Start of every line, e.g. ``"calibrate tj71f72"``.
    enabled : bool
        False: print nothing.
    stream : file, optional
        Where the lines go (default ``sys.stderr``).
    interval_s : float
        Seconds between lines when ``stream`` is not a terminal.
    every_step : bool, optional
        Print every iteration (default: when ``stream`` is a terminal).
    clock : callable
        Monotonic clock [s] (a fake one in tests).
    """

    def __init__(self, label: str, enabled: bool = True, stream: TextIO | None = None,
                 interval_s: float = DEFAULT_INTERVAL_S, every_step: bool | None = None,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.label, self.enabled = label, enabled
        self.stream = stream if stream is not None else sys.stderr
        isatty = getattr(self.stream, "isatty", None)
        self.every_step = bool(isatty and isatty()) if every_step is None else every_step
        self.interval_s, self.clock = float(interval_s), clock
        self.t0 = clock()
        self.last = -float("inf")
        self.points = 0
        self.stage_text = ""
        self.n_lines = 0
        self._step_stage: str | None = None

    def __enter__(self) -> CalibrationProgress:
        return self

    def __exit__(self, *exc) -> bool:
        return False

    def _emit(self, text: str) -> None:
        if not self.enabled:
            return
        self.stream.write(f"{self.label}{' ' + self.stage_text if self.stage_text else ''}: {text}, "
                          f"elapsed {self.clock() - self.t0:.0f} s\n")
        self.stream.flush()
        self.last = self.clock()
        self.n_lines += 1

    def stage(self, text: str) -> None:
        """A new stage (e.g. ``"[trapped chambers piston]"``): always one line."""
        self.stage_text = text
        self._emit(f"started ({self.points} model points so far)")

    def on_points(self, n: int) -> None:
        """``n`` more model points evaluated."""
        self.points += n

    def on_step(self, d: dict) -> None:
        """One residual evaluation: ``d`` has 'stage', 'nfev', 'rms_hz', 'best_rms_hz' and 'cost' [Hz^2]."""
        stage = d.get("stage", "")
        first = stage != self._step_stage  # the first iteration of each fit stage always shows
        self._step_stage = stage
        if not (self.every_step or first or self.clock() - self.last >= self.interval_s):
            return
        cost = d.get("cost")
        self._emit(f"{stage}: iteration {d['nfev']}, "
                   + (f"cost {cost:.5g} Hz^2, " if cost is not None else "")
                   + f"RMS {d['rms_hz']:.4f} Hz (best {d['best_rms_hz']:.4f} Hz), {self.points} model points")
