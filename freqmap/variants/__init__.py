"""freqmap.variants."""
