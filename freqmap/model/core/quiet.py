"""Exudyn's console output switched off around solver calls (:class:`quiet_exudyn`)."""

from __future__ import annotations

import exudyn as exu

__all__ = ["quiet_exudyn"]


class quiet_exudyn:
    """Context manager: Exudyn's console output (solver banners, warnings) off, restored on exit.

    Exudyn prints through its own stream (``exu.Print``, C++ ``pout``), switched by
    ``exu.config.printToConsole`` (formerly ``exu.SetWriteToConsole``); see docs/exudyn-notes.md, "Console
    output". Nested use is fine: only the outermost level saves and restores the switch. Failures still
    arrive as exceptions / return values; ``freqmap linearize --json`` and the sweep workers rely on a clean
    stdout. Used around every Exudyn call of the model package.
    """

    _depth = 0
    _saved = True

    def __enter__(self) -> quiet_exudyn:
        if quiet_exudyn._depth == 0:
            quiet_exudyn._saved = bool(exu.config.printToConsole)
            exu.config.printToConsole = False
        quiet_exudyn._depth += 1
        return self

    def __exit__(self, *exc) -> bool:
        quiet_exudyn._depth -= 1
        if quiet_exudyn._depth == 0:
            exu.config.printToConsole = quiet_exudyn._saved
        return False
