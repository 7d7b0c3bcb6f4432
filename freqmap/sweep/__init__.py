"""freqmap.sweep."""
