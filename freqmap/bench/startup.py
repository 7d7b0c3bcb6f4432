"""``freqmap bench startup``: how long ``freqmap --version`` and ``freqmap --help`` take next to a bare
``python -c "import numpy"`` (issue 27: within 0.3 s of it).

Each command runs ``repeats`` times in a fresh process, interleaved (numpy, --version, --help, numpy, ...) so
that a loaded host slows all three alike; the median wall time of each is reported with the differences to
numpy's and their ratios.
"""

from __future__ import annotations

import statistics
import subprocess
import sys
import time
from pathlib import Path

__all__ = ["TARGET_S", "bench_startup", "freqmap_command"]

#: issue 27: ``freqmap --version`` / ``--help`` within this much of a bare numpy import [s]
TARGET_S = 0.3


def freqmap_command() -> list[str]:
    """The console script beside this interpreter (what a user runs), else the same entry point through it."""
    script = Path(sys.executable).parent / "freqmap"
    return [str(script)] if script.is_file() else [sys.executable, "-c", "from freqmap.cli import app; app()"]


def _wall_s(argv: list[str]) -> float:
    t0 = time.perf_counter()
    subprocess.run(argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=True, timeout=120)
    return time.perf_counter() - t0


def bench_startup(repeats: int = 7) -> dict:
    """Median wall times [s] of ``import numpy``, ``freqmap --version`` and ``freqmap --help`` (fresh processes).

    Returns the medians, ``*_over_numpy_s`` (the difference [s]), ``*_ratio`` and whether each is within
    :data:`TARGET_S`.
    """
    runs: dict[str, list[float]] = {"numpy": [], "version": [], "help": []}
    cli = freqmap_command()
    argv = {"numpy": [sys.executable, "-c", "import numpy"], "version": [*cli, "--version"], "help": [*cli, "--help"]}
    for _ in range(repeats):
        for name, a in argv.items():
            runs[name].append(_wall_s(a))
    med = {k: statistics.median(v) for k, v in runs.items()}
    out = {"repeats": repeats, "numpy_import_s": med["numpy"], "target_s": TARGET_S}
    for k in ("version", "help"):
        out[f"{k}_s"] = med[k]
        out[f"{k}_over_numpy_s"] = med[k] - med["numpy"]
        out[f"{k}_ratio"] = med[k] / med["numpy"]
        out[f"{k}_within_target"] = med[k] - med["numpy"] <= TARGET_S
    return out
