"""The one place freqmap imports matplotlib (an optional part of the offline side: reports and plots).

Everything that draws calls :func:`pyplot`, which selects the non-interactive Agg backend first, so plots
render on a headless machine and in worker processes; nothing on the runtime side draws.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

from freqmap._io import check_output_file
from freqmap.errors import ValidationError

__all__ = ["PLOT_SUFFIXES", "check_plot_path", "pyplot"]


def pyplot():
    """``matplotlib.pyplot`` with the Agg backend selected (files only, no window)."""
    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt  # after use(): pyplot binds the backend when first imported

    return plt


#: File types the plots of freqmap write (Agg back end), checked before the work that makes the plot starts.
PLOT_SUFFIXES = (".png", ".pdf", ".svg")


def check_plot_path(path: str | Path, option: str = "--plot") -> Path:
    """Refuse a plot path before the work starts: an unsupported file type, a missing or unwritable folder.

    Raises
    ------
    ValidationError
        Naming the option, the path and what is allowed.
    """
    path = Path(path)
    if path.suffix.lower() not in PLOT_SUFFIXES:
        raise ValidationError(f"{option} {path}: file type {path.suffix or '(none)'!r} is not supported; use one of "
                              f"{', '.join(PLOT_SUFFIXES)}")
    return check_output_file(path, option)  # a folder, a missing folder, below a file, a read-only folder
