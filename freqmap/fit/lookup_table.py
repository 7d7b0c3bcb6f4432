"""The map sampled on a regular grid over its validity box: a lookup table for MATLAB/Simulink.

``freqmap export --format csv|mat``. The grid has ``points_per_axis`` values per input, evenly spaced from
the box minimum to its maximum (an input whose box is a single value, e.g. ``extension_m = [0, 0]``, gets
one). f1 is :meth:`freqmap.runtime.FrequencyMap.lowest_frequency_hz` at each grid point (eq. 3.22-3.23,
inside the band ``[f_min_hz, f_max_hz]``) of the map of one mode family (``--family``: vertical, the default,
or lateral).

- CSV: one row per grid point, columns ``lift_stroke_m, jib_stroke_m, tip_mass_kg, extension_m, f1_hz``
  (``f_lateral_hz`` for the lateral map; the unit is the name's suffix), numbers with 17 significant digits, so they read back exactly.
- MAT (``scipy.io.savemat``, MATLAB 5 format): the breakpoint vectors ``lift_stroke_m``, ``jib_stroke_m``,
  ``tip_mass_kg``, ``extension_m`` and the table ``f1_hz`` (``f_lateral_hz``) of shape (n_X, n_Y, n_m, n_sE) in ``ndgrid``
  order, as the n-D Lookup Table block and ``interpn`` take them; ``f_min_hz``, ``f_max_hz``, ``crane``,
  ``family`` and ``units`` (a struct: variable -> unit). Set the block's extrapolation to "Clip": outside the box the
  map itself clamps the inputs.
"""

from __future__ import annotations

import io
from pathlib import Path
from typing import Any

import numpy as np

from freqmap._io import atomic_write_bytes, atomic_write_text
from freqmap.errors import ValidationError
from freqmap.fit.validation import validate_coeffs
from freqmap.runtime import FrequencyMap
from freqmap.runtime.frequency_map import INPUTS

__all__ = ["DEFAULT_POINTS_PER_AXIS", "MAX_TABLE_POINTS", "UNITS", "VALUE_NAMES", "lookup_table", "table_csv", "write_csv",
           "write_mat"]

#: Grid values per input by default: 11 x 11 x 11 x 11 = 14,641 points, steps of 1/10 of the box.
DEFAULT_POINTS_PER_AXIS = 11
#: Largest table (grid points): 1e6 doubles are 8 MB, more than a controller's lookup table should hold.
MAX_TABLE_POINTS = 1_000_000
#: Unit of every variable in the table.
UNITS = {"lift_stroke_m": "m", "jib_stroke_m": "m", "tip_mass_kg": "kg", "extension_m": "m", "f1_hz": "Hz",
         "f_lateral_hz": "Hz"}
#: Name of the table's frequency column / variable per mode family [Hz].
VALUE_NAMES = {"vertical": "f1_hz", "lateral": "f_lateral_hz"}


def lookup_table(d: dict[str, Any], points_per_axis: int = DEFAULT_POINTS_PER_AXIS,
                 family: str = "vertical") -> dict[str, Any]:
    """Breakpoints and frequency table of one map of a (validated) coefficient dictionary.

    Parameters
    ----------
    d : dict
        Coefficient dictionary (schema 1.x or 2.x).
    points_per_axis : int, default 11
        Grid values per input [-] (an input whose box is one value gets one).
    family : {"vertical", "lateral"}, default "vertical"
        Which map; UnknownNameError naming the file's families if it has none of that family.

    Returns
    -------
    dict
        ``{input: breakpoints (1-D), name: array (n_X, n_Y, n_m, n_sE), "value_name": name, "crane", "family",
        "f_min_hz", "f_max_hz"}``, ``name`` = :data:`VALUE_NAMES` of the family (``"f1_hz"`` for the vertical
        map as before, ``"f_lateral_hz"``) [Hz].
    """
    if isinstance(points_per_axis, bool) or not isinstance(points_per_axis, int) or points_per_axis < 2:
        raise ValidationError(f"points per axis must be an integer >= 2, got {points_per_axis!r}")
    validate_coeffs(d)
    fm = FrequencyMap.from_dict(d, family)
    sizes = [1 if lo == hi else points_per_axis for lo, hi in (fm.box[k] for k in INPUTS)]
    total = int(np.prod(sizes, dtype=object))
    if total > MAX_TABLE_POINTS:
        raise ValidationError(f"points per axis = {points_per_axis}: the table would have {total:,} points "
                              f"({8 * total / 1e6:.3g} MB); at most {MAX_TABLE_POINTS:,}")
    axes = {k: np.linspace(*fm.box[k], n) for k, n in zip(INPUTS, sizes, strict=True)}
    grid = np.meshgrid(*axes.values(), indexing="ij")
    name = VALUE_NAMES[family]
    return {**axes, name: fm.lowest_frequency_hz(*grid), "value_name": name, "crane": fm.crane, "family": fm.family,
            "f_min_hz": fm.f_min_hz, "f_max_hz": fm.f_max_hz}


def table_csv(table: dict[str, Any]) -> str:
    """The table as CSV text: one row per grid point (ndgrid order, the first input varying slowest)."""
    grid = np.meshgrid(*(table[k] for k in INPUTS), indexing="ij")
    name = table.get("value_name", "f1_hz")
    cols = [g.ravel() for g in grid] + [np.asarray(table[name]).ravel()]
    lines = [",".join((*INPUTS, name))]
    lines += [",".join(f"{v:.17g}" for v in row) for row in zip(*cols, strict=True)]
    return "\n".join(lines) + "\n"


def write_csv(table: dict[str, Any], path: str | Path) -> Path:
    """Write :func:`table_csv` atomically."""
    return atomic_write_text(Path(path), table_csv(table))


def write_mat(table: dict[str, Any], path: str | Path) -> Path:
    """Write the table as a MATLAB 5 MAT-file (``scipy.io.savemat``) atomically; see the module docstring."""
    path = Path(path)
    name = table.get("value_name", "f1_hz")
    doc = {k: np.asarray(table[k], dtype=float) for k in (*INPUTS, name)}
    units = {k: UNITS[k] for k in (*INPUTS, name)} | {"f_min_hz": "Hz", "f_max_hz": "Hz"}
    doc |= {"crane": table["crane"], "family": table.get("family", "vertical"), "f_min_hz": float(table["f_min_hz"]),
            "f_max_hz": float(table["f_max_hz"]), "units": units}
    try:
        import scipy.io  # offline side: csv and the C header need only numpy
    except ImportError:
        raise ValidationError("--format mat needs SciPy, which the runtime-only install leaves out: "
                              "pip install 'freqmap[offline]' (or use --format csv)") from None
    buf = io.BytesIO()
    scipy.io.savemat(buf, doc, do_compression=True, oned_as="row")
    return atomic_write_bytes(path, buf.getvalue())
