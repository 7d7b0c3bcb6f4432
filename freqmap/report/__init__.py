"""Reports and plots of the pipeline's results."""

from freqmap.report.surfaces import (
    write_report,
)

__all__ = [
    "write_report",
]
