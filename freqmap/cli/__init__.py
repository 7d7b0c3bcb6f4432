"""freqmap.cli."""
from freqmap.cli.app import app

__all__ = ["app"]
