"""freqmap.report."""
