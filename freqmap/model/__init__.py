"""freqmap.model."""
