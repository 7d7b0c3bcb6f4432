"""Exception types shared by every freqmap module (standard library only)."""


class FreqmapError(Exception):
    """Base class for errors caused by bad input; the CLI prints them as one line, no traceback."""


class ValidationError(FreqmapError, ValueError):
    """An input file or argument is malformed: the message names the field, the value and what is allowed."""


class UnknownNameError(FreqmapError, KeyError):
    """A registry lookup failed: the message lists the valid names."""

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0]) if self.args else ""


class SolverError(FreqmapError, RuntimeError):
    """A numerical procedure (static equilibrium, eigen solve) did not converge."""


def where(origin: str, field: str) -> str:
    """Location prefix of an error message: ``"<origin>: field '<field>'"`` (origin = file or argument)."""
    return f"{origin}: field '{field}'"


__all__ = ["FreqmapError", "ValidationError", "UnknownNameError", "SolverError", "where"]
