"""Benchmarks behind `freqmap bench ...`: they print figures, tests never time anything."""

__all__: list[str] = []
