"""Reference eigendata: the tidy table of measured or published f1 [Hz] a variant is calibrated to.

The shipped reference is the thesis's Appendix A (ADAMS/Linear f1 of three cranes over their stroke grids and
tip masses), as ``data/reference/thesis_appendix_a.csv`` with one row per point.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from freqmap.errors import ValidationError
from freqmap.paths import REFERENCE_DIR
from freqmap.variants import CraneVariant

__all__ = ["CALIBRATED_SUFFIX", "REFERENCE_COLUMNS", "REFERENCE_CSV", "REFERENCE_NAME", "load_reference", "reference_name_for"]

#: Reference eigendata shipped with freqmap (thesis Appendix A, tidy format).
REFERENCE_CSV = REFERENCE_DIR / "thesis_appendix_a.csv"
REFERENCE_NAME = "thesis Appendix A (Kovanen 2003, ADAMS/Linear f1)"
#: Columns of a reference table [m, m, m, kg, Hz].
REFERENCE_COLUMNS = ["lift_stroke_m", "jib_stroke_m", "extension_m", "tip_mass_kg", "f1_hz"]
#: Name suffix of a calibrated variant (its reference rows are those of the prior variant).
CALIBRATED_SUFFIX = "-calibrated"


def reference_name_for(crane: CraneVariant | str) -> str:
    """Reference crane key of a variant (or a variant name): the name without a ``-calibrated`` suffix."""
    name = crane if isinstance(crane, str) else crane.name
    return name.removesuffix(CALIBRATED_SUFFIX)


def load_reference(crane: str, path: str | Path | None = None) -> pd.DataFrame:
    """Reference eigendata rows of one crane (status ``ok``) as a pandas DataFrame.

    Parameters
    ----------
    crane : str
        Value of the ``crane`` column (``'tj71f72'``, ``'patu655'``, ``'tj71f100'`` in the shipped file).
    path : str or Path, optional
        Tidy eigendata CSV or Parquet with ``lift_stroke_m, jib_stroke_m, extension_m, tip_mass_kg, f1_hz``
        [m, m, m, kg, Hz] (default :data:`REFERENCE_CSV`).

    Returns
    -------
    DataFrame
        The columns :data:`REFERENCE_COLUMNS` as floats, index 0..n-1.

    Raises
    ------
    ValidationError
        Missing file or columns, no rows for ``crane``, non-finite values or f1 <= 0.
    """
    path = Path(path or REFERENCE_CSV)
    if not path.is_file():
        raise ValidationError(f"reference file {path} does not exist")
    df = pd.read_parquet(path) if path.suffix == ".parquet" else pd.read_csv(path)
    need = REFERENCE_COLUMNS
    missing = [c for c in need if c not in df.columns]
    if missing:
        raise ValidationError(f"reference file {path}: missing column(s) {missing}; needs {need}")
    if "crane" in df.columns:
        names = sorted(set(df["crane"]))
        df = df[df["crane"] == crane]
        if df.empty:
            raise ValidationError(f"reference file {path}: no rows for crane '{crane}'; it holds {names}")
    if "status" in df.columns:
        df = df[df["status"] == "ok"]
    df = df[need].astype(float).reset_index(drop=True)
    if not np.all(np.isfinite(df.to_numpy())) or np.any(df["f1_hz"] <= 0):
        raise ValidationError(f"reference file {path}: non-finite values or f1_hz <= 0 for crane '{crane}'")
    return df
