"""The one place freqmap imports matplotlib (an optional part of the offline side: reports and plots).

Everything that draws calls :func:`pyplot`, which selects the non-interactive Agg backend first, so plots
render on a headless machine and in worker processes; nothing on the runtime side draws.
"""

from __future__ import annotations

import matplotlib

__all__ = ["pyplot"]


def pyplot():
    """``matplotlib.pyplot`` with the Agg backend selected (files only, no window)."""
    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt  # after use(): pyplot binds the backend when first imported

    return plt
