"""The tidy eigendata table the fit reads: one row per operating point (CSV or Parquet).

Required columns ``lift_stroke_m, jib_stroke_m, tip_mass_kg, f1_hz, status``; optional ``crane`` and
``extension_m`` (0 when absent). Rows with a status other than ``ok`` are excluded and counted.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow.parquet as pq

from freqmap.errors import UnknownNameError, ValidationError

__all__ = ["PLAUSIBLE_RANGES", "REQUIRED_COLUMNS", "NUMERIC_COLUMNS", "read_eigendata", "select_crane",
           "eigendata_columns", "eigendata_manifest", "FAMILY_COLUMNS", "family_table"]

#: Columns every eigendata table must have.
REQUIRED_COLUMNS = ("lift_stroke_m", "jib_stroke_m", "tip_mass_kg", "f1_hz", "status")
#: Numeric columns the fit uses, in the order :func:`eigendata_columns` returns them.
NUMERIC_COLUMNS = ("lift_stroke_m", "jib_stroke_m", "tip_mass_kg", "extension_m", "f1_hz")
#: Physically plausible values of the fitted columns: (lo, hi, unit, why). A value outside is a broken
#: eigendata row (a solver blow-up, a unit mix-up, a typo), refused with its row rather than fitted: one row
#: with f1 = 1e300 Hz made a fit with 1e303 coefficients and an RMS that was not a number.
PLAUSIBLE_RANGES: dict[str, tuple[float, float, str, str]] = {
    "f1_hz": (0.05, 50.0, "Hz", "the lowest natural frequency of a hydraulic crane (about 0.5-5 Hz for log cranes; "
              "below 0.05 Hz or above 50 Hz no boom structure is meant)"),
    "lift_stroke_m": (0.0, 10.0, "m", "a cylinder stroke"),
    "jib_stroke_m": (0.0, 10.0, "m", "a cylinder stroke"),
    "extension_m": (0.0, 20.0, "m", "an extension stroke"),
    "tip_mass_kg": (0.0, 100_000.0, "kg", "a total tip mass (gripper + rotator + payload)"),
}


#: The eigendata column of each mode family's lowest frequency [Hz] (a 3D sweep writes both; planar: vertical).
FAMILY_COLUMNS = {"vertical": "f1_hz", "lateral": "f_lateral_1_hz"}


def family_table(table: pd.DataFrame, family: str) -> pd.DataFrame:
    """The table with ``family``'s lowest frequency [Hz] in ``f1_hz`` and its mode flag in ``mode_flag`` (what
    the fit, the report and the plots read); the vertical family's table is the table itself.

    Raises
    ------
    ValidationError
        For an unknown family or a table without the family's column.
    """
    if family not in FAMILY_COLUMNS:
        raise ValidationError(f"mode family {family!r}: allowed values are {sorted(FAMILY_COLUMNS)}")
    col = FAMILY_COLUMNS[family]
    if col not in table.columns:
        raise ValidationError(f"eigendata table has no column {col} for the {family} family")
    if family == "vertical":
        return table
    t = table.drop(columns=["f1_hz", "mode_flag"], errors="ignore").rename(columns={col: "f1_hz"})
    return t.rename(columns={f"{family}_mode_flag": "mode_flag"})


def read_eigendata(path: str | Path) -> pd.DataFrame:
    """Read a tidy eigendata table into a pandas DataFrame.

    Parameters
    ----------
    path : str or Path
        ``.parquet`` / ``.pq`` files are read as Parquet, anything else as CSV.

    Returns
    -------
    pandas.DataFrame
        The table as stored (no column checks; :func:`eigendata_columns` does those).
    """
    path = Path(path)
    if not path.is_file():
        raise ValidationError(f"eigendata file not found: {path}")
    try:
        if path.suffix.lower() in (".parquet", ".pq"):
            return pd.read_parquet(path)
        return pd.read_csv(path)
    except Exception as exc:  # noqa: BLE001 - any parser failure is bad input
        raise ValidationError(f"cannot read eigendata table {path}: {exc}") from exc


def select_crane(table: pd.DataFrame, crane: str | None) -> tuple[pd.DataFrame, str]:
    """Rows of one crane.

    Parameters
    ----------
    table : pandas.DataFrame
        Eigendata, with or without a ``crane`` column.
    crane : str or None
        Crane to select; None is allowed only for a single-crane table (or one without ``crane``).

    Returns
    -------
    rows : pandas.DataFrame
        The crane's rows.
    crane : str
        Its name (``"unnamed"`` for a table without a ``crane`` column and no name given).
    """
    if "crane" not in table.columns:
        return table, crane or "unnamed"
    names = sorted(str(c) for c in table["crane"].unique())
    if crane is None:
        if len(names) != 1:
            raise ValidationError(f"the table holds several cranes; select one with --crane (crane=): {', '.join(names)}")
        crane = names[0]
    if crane not in names:
        raise UnknownNameError(f"crane {crane!r} not in the table; valid: {', '.join(names)}")
    return table[table["crane"].astype(str) == crane], crane


def eigendata_columns(table: pd.DataFrame) -> dict[str, np.ndarray]:
    """The numeric columns of the ``status == "ok"`` rows as float arrays, checked finite.

    Returns
    -------
    dict
        One array per name in :data:`NUMERIC_COLUMNS` (``extension_m`` zeros when the column is absent;
        strokes [m], tip mass [kg], f1 [Hz]) and ``n_excluded_status``, the number of rows not ok.
    """
    missing = [c for c in REQUIRED_COLUMNS if c not in table.columns]
    if missing:
        raise ValidationError(
            f"eigendata table lacks column(s) {', '.join(missing)}; required: {', '.join(REQUIRED_COLUMNS)}"
        )
    ok = np.asarray(table["status"].astype(str) == "ok")
    cols: dict[str, np.ndarray] = {}
    for name in NUMERIC_COLUMNS:
        if name not in table.columns:
            cols[name] = np.zeros(int(ok.sum()))
            continue
        try:
            v = np.asarray(table[name], dtype=float)[ok]
        except (TypeError, ValueError) as exc:
            raise ValidationError(f"column {name} is not numeric: {exc}") from exc
        bad = ~np.isfinite(v)
        if bad.any():
            raise ValidationError(f"column {name} has {int(bad.sum())} non-finite value(s) in rows with status ok")
        _check_plausible(name, v, table.index[ok])
        cols[name] = v
    cols["n_excluded_status"] = np.array(int((~ok).sum()))
    return cols


def _check_plausible(name: str, v: np.ndarray, rows: pd.Index) -> None:
    """Refuse values of ``name`` outside :data:`PLAUSIBLE_RANGES`, naming the first row, the value and why."""
    lo, hi, unit, why = PLAUSIBLE_RANGES[name]
    bad = np.flatnonzero((v < lo) | (v > hi))
    if bad.size:
        i = bad[0]
        raise ValidationError(
            f"eigendata row {rows[i]}: {name} = {v[i]:.6g} {unit} is outside the plausible range [{lo:g}, {hi:g}] "
            f"{unit} of {why} ({bad.size} row(s) outside); fix or drop the row(s) before fitting")


def eigendata_manifest(path: str | Path) -> dict:
    """The sweep manifest a ``freqmap sweep`` wrote into an ``eigendata.parquet``'s metadata (grid, model,
    ``dimension``, ``slew_angle_deg`` [deg], ...); ``{}`` for a CSV or a Parquet file without one."""
    try:
        meta = pq.read_schema(path).metadata or {}
        man = json.loads(meta.get(b"freqmap_manifest", b"{}"))
    except Exception:  # noqa: BLE001 - not Parquet, or another tool's metadata: no manifest
        return {}
    return man if isinstance(man, dict) else {}
