"""Benchmarks behind `freqmap bench ...`: they print figures, tests never time anything."""
