"""freqmap.fit."""
