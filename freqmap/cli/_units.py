"""The unit and range options of the commands that read physical numbers (``filter``, ``identify``, ``eval``), and
their warning about a coefficient file whose variant file changed since.

The rules are :mod:`freqmap.quantities`; this module only declares the options (one spelling for every command:
``--pressure-unit``, ``--mass-unit``, ``--clamp``) and applies them to a log read into a DataFrame.
"""

from __future__ import annotations

from typing import Annotated, Any

import numpy as np

from freqmap.cli._typer import typer
from freqmap.errors import UnknownNameError
from freqmap.provenance import variant_warning
from freqmap.quantities import UNITS, check_box, check_log_columns, check_value, convert_units, crane_ranges
from freqmap.runtime.coeffs_format import map_section
from freqmap.variants import load_crane

__all__ = ["ClampFlag", "MassUnit", "PressureUnit", "check_log", "check_point", "check_map_box", "eval_ranges", "warn_changed_variant"]

PressureUnit = Annotated[str, typer.Option(
    "--pressure-unit", help=f"Unit of the log's pressure columns: {', '.join(UNITS['pressure'])} (converted to Pa).")]
MassUnit = Annotated[str, typer.Option(
    "--mass-unit", help=f"Unit of the log's tip-mass column: {', '.join(UNITS['mass'])} (converted to kg).")]
ClampFlag = Annotated[bool, typer.Option(
    "--clamp", help="Accept numbers outside the crane's plausible ranges: the map clamps them into its validity "
                    "box and flags them clamped (without it they are refused, naming the likely unit mistake).")]


def check_log(df, crane, origin: str, *, pressure_unit: str = "Pa", mass_unit: str = "kg", clamp: bool = False):
    """``df`` with its pressure and mass columns converted to SI and every boundary quantity checked.

    Raises ValidationError (one line: field, value, unit, range, likely mistake) for a column in another unit
    than the one named or with the wrong sign; with ``clamp`` writes one warning line per column with values
    out of range to stderr instead.
    """
    arrays = {c: np.asarray(df[c]) for c in df.columns if c.endswith(("_pa", "_kg", "_m"))}
    cols = {c: a.astype(float) for c, a in arrays.items() if np.issubdtype(a.dtype, np.number)}
    cols = convert_units(cols, pressure_unit=pressure_unit, mass_unit=mass_unit)
    cols, out_of_range = check_log_columns(cols, crane, origin=f"{origin}: ", clamp=clamp)
    df = df.copy()
    for c, v in cols.items():
        df[c] = v
    ranges = crane_ranges(crane)
    for c, n in out_of_range.items():
        if clamp:
            q = ranges[c]
            typer.echo(f"warning: {origin}: {n} value(s) of '{c}' outside the plausible range [{q.lo:.6g}, "
                       f"{q.hi:.6g}] {q.unit} passed on to be clamped by the map (--clamp)", err=True)
    return df


def eval_ranges(d: dict) -> dict:
    """Plausible ranges for a coefficient file's map: its crane's when registered, else its validity box's."""
    try:
        crane = load_crane(d["crane"])
    except (UnknownNameError, KeyError):
        return crane_ranges(box=map_section(d)["validity_box"])
    ranges = crane_ranges(crane)
    check_box(map_section(d)["validity_box"], ranges, "coefficient file: ")
    return ranges


def check_point(ranges: dict, values: dict[str, tuple[str, Any]], clamp: bool) -> None:
    """Each CLI number ``{field: (option, value)}`` checked against its plausible range (:func:`check_value`)."""
    for field, (option, v) in values.items():
        if field in ranges:
            check_value(ranges[field], v, origin=f"{option}: ", clamp=clamp,
                        hint=f"give {ranges[field].unit}, or --clamp to have the map clamp it")


def warn_changed_variant(d: dict, coeffs) -> None:
    """One ``warning:`` line on stderr when the variant file named in the coefficient file changed since it was made
    (:func:`freqmap.provenance.variant_warning`)."""
    msg = variant_warning(d, str(coeffs))
    if msg:
        typer.echo(msg, err=True)


def check_map_box(d: dict, crane) -> None:
    """The coefficient file's validity box inside ``crane``'s plausible ranges (:func:`freqmap.quantities.check_box`)."""
    check_box(map_section(d)["validity_box"], crane_ranges(crane), "coefficient file: ")
