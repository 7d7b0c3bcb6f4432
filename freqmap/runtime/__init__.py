"""freqmap.runtime."""
