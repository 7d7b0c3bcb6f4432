"""freqmap.calibration."""
