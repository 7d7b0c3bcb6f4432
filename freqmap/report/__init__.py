"""Reports and plots of the pipeline's results."""

from freqmap.report.plotting import (
    PLOT_SUFFIXES,
    check_plot_path,
)
from freqmap.report.surfaces import (
    write_report,
)

__all__ = [
    "PLOT_SUFFIXES",
    "check_plot_path",
    "write_report",
]
