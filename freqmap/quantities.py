"""Physical quantities at the boundary: their SI units, plausible ranges for the crane at hand, unit mistakes.

Every number that enters freqmap from outside (a log column, a CLI number, a variant figure, a coefficient
file) is checked here, so that one rule holds everywhere and the messages read the same: one line naming the
field, the value, the unit the program expected, the allowed range and the likely mistake::

    lift_stroke_m = 330 m is outside the plausible range [-0.0612, 0.856] m (the lift cylinder's stroke
    range 0.185 .. 0.61 m with a margin); it looks like mm (330 mm = 0.33 m): give the value in m

The ranges come from the crane variant (:func:`crane_ranges`): strokes from the cylinders' stroke ranges
(the same margin the runtime controller uses to call a sample a glitch: 25 % of the travel, at least
0.05 m), pressures from the hydraulic supply pressure (the pump's rating: a reading above
:data:`PRESSURE_RATING_FACTOR` times it is no lift-cylinder pressure), the tip mass from the variant's
tip-mass range (up to :data:`TIP_MASS_PLAUSIBLE_FACTOR` times its top). Two rules catch a unit that
fits inside a range by accident: a nonzero tip mass below :data:`TIP_MASS_MIN_NONZERO_KG` (a gripper
alone weighs hundreds of kg: that is a mass in t) and a pressure log whose piston side never reaches
:data:`PRESSURE_LOG_MIN_PEAK_PA` (that cylinder holds no boom: bar or MPa).

A user asks for anything else explicitly: ``--pressure-unit bar`` / ``--mass-unit t`` convert a log's
columns (:data:`UNITS`); ``--clamp`` passes values outside the plausible range on to the map, which clamps them
into its validity box and sets its ``clamped`` flag.

Standard library and numpy only (the runtime side may import it); the crane is duck-typed (any object with
the attributes of :class:`freqmap.variants.CraneVariant` used here).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from freqmap.errors import ValidationError

__all__ = [
    "PRESSURE_FLOOR_PA",
    "PRESSURE_LOG_MIN_PEAK_PA",
    "PRESSURE_RATING_FACTOR",
    "STROKE_MARGIN_FRACTION",
    "STROKE_MARGIN_MIN_M",
    "TIP_MASS_MIN_NONZERO_KG",
    "TIP_MASS_PLAUSIBLE_FACTOR",
    "UNITS",
    "Quantity",
    "check_box",
    "check_column",
    "check_log_columns",
    "check_value",
    "convert_units",
    "crane_ranges",
    "likely_mistake",
    "unit_factor",
]

#: Units a user may name for a quantity kind, and their factor to the SI unit (value_si = value * factor).
#: The order is the order in which :func:`likely_mistake` tries them (the most common mistake first).
UNITS: dict[str, dict[str, float]] = {
    "pressure": {"Pa": 1.0, "bar": 1e5, "MPa": 1e6, "kPa": 1e3, "psi": 6894.757293168361},
    "mass": {"kg": 1.0, "t": 1000.0},
    "length": {"m": 1.0, "mm": 1e-3, "cm": 1e-2},
}
_SI = {"pressure": "Pa", "mass": "kg", "length": "m"}
#: Margin of a stroke's plausible range beyond the crane's stroke range: this fraction of the travel...
STROKE_MARGIN_FRACTION = 0.25
#: ... and at least this much [m] (the runtime controller's glitch rule, freqmap.runtime.controller).
STROKE_MARGIN_MIN_M = 0.05
#: Highest plausible cylinder pressure as a multiple of the variant's supply pressure [-]: the relief valve
#: sits near the supply pressure; a stop's pressure peak on a trapped chamber stays below twice it.
PRESSURE_RATING_FACTOR = 2.0
#: Lowest plausible pressure reading [Pa] (gauge sensors read slightly negative at tank pressure).
PRESSURE_FLOOR_PA = -1e5
#: A piston-side lift pressure log must reach this somewhere [Pa] (1 bar): the piston side holds the booms'
#: weight (6 MPa on TJ71F72 empty); a log that stays below 1 bar throughout is in bar or MPa.
PRESSURE_LOG_MIN_PEAK_PA = 1e5
#: Highest plausible tip mass as a multiple of the top of the variant's tip-mass range [-] (an overload of
#: the map's range is clamped by the map, a mass in g would be 1000 times too large).
TIP_MASS_PLAUSIBLE_FACTOR = 3.0
#: Smallest plausible nonzero tip mass [kg]: 0 is the bare crane of the thesis's Appendix A; a gripper and
#: rotator alone weigh 100-300 kg, so 0 < m < 10 kg is a mass in tonnes.
TIP_MASS_MIN_NONZERO_KG = 10.0


@dataclass(frozen=True)
class Quantity:
    """A physical quantity crossing the boundary: name (with its SI unit as suffix), kind, range, reason."""

    name: str
    kind: str  # "length", "pressure", "mass"
    lo: float
    hi: float
    why: str

    @property
    def unit(self) -> str:
        """The SI unit of the quantity."""
        return _SI[self.kind]


def _stroke(name: str, lo: float, hi: float, what: str) -> Quantity:
    m = max(STROKE_MARGIN_FRACTION * (hi - lo), STROKE_MARGIN_MIN_M)
    return Quantity(name, "length", lo - m, hi + m, f"{what} {lo:g} .. {hi:g} m with a margin")


def crane_ranges(crane: Any = None, box: Mapping[str, Any] | None = None) -> dict[str, Quantity]:
    """Plausible ranges of the boundary quantities for ``crane`` (a variant), else for a map's validity ``box``.

    Parameters
    ----------
    crane : CraneVariant, optional
        The crane at hand (duck-typed: ``lift_cylinder.stroke_range_m``, ``jib_cylinder.stroke_range_m``,
        ``extension.extension_range_m``, ``hydraulics.supply_pressure_pa``, ``tip.tip_mass_range_kg``).
    box : Mapping, optional
        A coefficient file's ``validity_box`` (``{"lift_stroke_m": [lo, hi], ...}``), used when no crane is
        known (a coefficient file of an unregistered crane).

    Returns
    -------
    dict[str, Quantity]
        Keyed by field name: ``lift_stroke_m``, ``jib_stroke_m``, ``extension_m`` [m], ``tip_mass_kg`` [kg]
        and, with a crane, ``lift_pressure_a_pa``, ``lift_pressure_b_pa`` [Pa].
    """
    if crane is not None:
        strokes = {"lift_stroke_m": (tuple(crane.lift_cylinder.stroke_range_m), "the lift cylinder's stroke range"),
                   "jib_stroke_m": (tuple(crane.jib_cylinder.stroke_range_m), "the jib cylinder's stroke range"),
                   "extension_m": (tuple(crane.extension.extension_range_m), "the extension's range")}
        m_hi = float(crane.tip.tip_mass_range_kg[1])
        src = f"crane {crane.name}"
    elif box is not None:
        strokes = {k: (tuple(box[k]), "the map's validity box") for k in ("lift_stroke_m", "jib_stroke_m",
                                                                            "extension_m") if k in box}
        m_hi = float(box["tip_mass_kg"][1]) if "tip_mass_kg" in box else 1e4 / TIP_MASS_PLAUSIBLE_FACTOR
        src = "the map's validity box"
    else:
        raise ValueError("crane_ranges needs a crane or a validity box")
    out = {k: _stroke(k, float(lo), float(hi), what) for k, ((lo, hi), what) in strokes.items()}
    out["tip_mass_kg"] = Quantity("tip_mass_kg", "mass", 0.0, TIP_MASS_PLAUSIBLE_FACTOR * m_hi,
                                  f"{src}: tip mass up to {TIP_MASS_PLAUSIBLE_FACTOR:g} x {m_hi:g} kg")
    if crane is not None:
        p_hi = PRESSURE_RATING_FACTOR * float(crane.hydraulics.supply_pressure_pa)
        for k in ("lift_pressure_a_pa", "lift_pressure_b_pa"):
            out[k] = Quantity(k, "pressure", PRESSURE_FLOOR_PA, p_hi,
                              f"{src}: up to {PRESSURE_RATING_FACTOR:g} x the {crane.hydraulics.supply_pressure_pa:g} "
                              "Pa supply pressure")
    return out


def unit_factor(kind: str, unit: str, option: str) -> float:
    """Factor of ``unit`` to the SI unit of ``kind`` (``unit_factor("pressure", "bar", ...) = 1e5``).

    Raises ValidationError naming ``option`` and the units allowed.
    """
    units = UNITS[kind]
    for u, f in units.items():
        if u.lower() == str(unit).lower():
            return f
    raise ValidationError(f"{option} {unit!r}: unknown {kind} unit; allowed: {', '.join(units)}")


def likely_mistake(kind: str, value: float, lo: float, hi: float) -> str:
    """The likely mistake behind an out-of-range ``value`` [SI unit of ``kind``] as a phrase, or ``""``.

    A wrong sign (``-value`` in range) or another unit of :data:`UNITS` (``value * factor`` in range).
    """
    if not math.isfinite(value):
        return ""
    if value < lo and lo <= -value <= hi and value != 0:
        return "it looks like the wrong sign"
    si = _SI[kind]
    for u, f in UNITS[kind].items():
        v = value * f
        if kind == "mass" and 0.0 < abs(v) < TIP_MASS_MIN_NONZERO_KG:
            continue
        if u != si and lo <= v <= hi and v != 0.0:
            return f"it looks like {u} ({value:.6g} {u} = {value * f:.6g} {si})"
    return ""


def _message(origin: str, q: Quantity, value: float, what: str = "", hint: str = "", label: str = "") -> str:
    mistake = likely_mistake(q.kind, value, q.lo, q.hi)
    fix = hint or f"give the value in {q.unit}"
    return (f"{origin}{label or q.name}{what} = {value:.6g} {q.unit} is outside the plausible range [{q.lo:.6g}, {q.hi:.6g}] "
            f"{q.unit} ({q.why})" + (f"; {mistake}" if mistake else "") + f": {fix}")


def check_value(q: Quantity, value: float, *, origin: str = "", clamp: bool = False, hint: str = "") -> float:
    """``value`` [SI] if finite and inside ``q``'s range (any finite value with ``clamp``: the map clamps it
    into its validity box and flags it); else ValidationError.

    A nonzero tip mass below :data:`TIP_MASS_MIN_NONZERO_KG` is refused as a mass in t (also with ``clamp``:
    clipping cannot mend a wrong unit). ``origin`` starts the message (e.g. ``"--lift-stroke: "``); ``hint``
    replaces the default advice at its end.
    """
    v = float(value)
    if not math.isfinite(v):
        raise ValidationError(f"{origin}{q.name} = {value!r} is non-finite: expected a finite number in {q.unit}")
    if q.kind == "mass" and 0.0 < v < TIP_MASS_MIN_NONZERO_KG:
        raise ValidationError(f"{origin}{q.name} = {v:.6g} kg is below the smallest plausible nonzero tip mass "
                              f"{TIP_MASS_MIN_NONZERO_KG:g} kg (a gripper alone weighs more); it looks like t "
                              f"({v:.6g} t = {v * 1000:.6g} kg): give the mass in kg")
    if clamp or q.lo <= v <= q.hi:
        return v
    raise ValidationError(_message(origin, q, v, hint=hint))


def check_column(q: Quantity, values: np.ndarray, *, origin: str = "", clamp: bool = False,
                 hint: str = "", unit_hint: str = "") -> tuple[np.ndarray, int]:
    """A log column [SI] checked against ``q``: returns it (unchanged) and the number of values out of range.

    A column whose values lie mostly (more than half of the finite ones) outside the range is refused: that is
    a unit or sign mistake, and the message names the median, the likely unit and the first row out (rows
    count the CSV header as row 1). Fewer values out of range are returned as they are, for the consumer's
    per-sample rule (the controller's bad samples). With ``clamp`` nothing out of range is refused: the
    values go on to the map, which clamps them into its validity box and flags them. Non-finite cells are
    left alone. A tip-mass column whose nonzero values all lie below :data:`TIP_MASS_MIN_NONZERO_KG`, and a
    piston-side pressure column that never reaches :data:`PRESSURE_LOG_MIN_PEAK_PA`, are refused as a
    wrong unit even with ``clamp`` (clamping cannot mend a unit; their message ends with ``unit_hint``).
    """
    x = np.asarray(values, dtype=float)
    fin = np.isfinite(x)
    if not fin.any():
        return x, 0
    if q.kind == "mass":
        nz = np.abs(x[fin]) > 0
        if nz.any() and np.max(np.abs(x[fin][nz])) < TIP_MASS_MIN_NONZERO_KG:
            top = float(np.max(x[fin]))
            raise ValidationError(f"{origin}column '{q.name}' stays below {TIP_MASS_MIN_NONZERO_KG:g} kg (largest "
                                  f"{top:.6g} kg; a gripper alone weighs more); it looks like t ({top:.6g} t = "
                                  f"{top * 1000:.6g} kg): {unit_hint or 'give the column in kg'}")
    if q.name == "lift_pressure_a_pa":
        top = float(np.max(x[fin]))
        if top < PRESSURE_LOG_MIN_PEAK_PA:
            mistake = likely_mistake("pressure", top, PRESSURE_LOG_MIN_PEAK_PA, q.hi)
            raise ValidationError(f"{origin}column '{q.name}' never reaches {PRESSURE_LOG_MIN_PEAK_PA:g} Pa (largest "
                                  f"{top:.6g} Pa; the piston side holds the booms' weight, several MPa)"
                                  + (f"; {mistake}" if mistake else "") + f": {unit_hint or 'give the column in Pa'}")
    out = ((x < q.lo) | (x > q.hi)) & fin
    n = int(np.count_nonzero(out))
    if not n or clamp or 2 * n <= np.count_nonzero(fin):
        # isolated readings out of range are sensor glitches: the per-sample rule of the consumer names their
        # rows (the controller's bad samples); a column mostly out of range is a unit or sign mistake
        return x, n
    med = float(np.median(x[fin]))
    i = int(np.argmax(out))
    raise ValidationError(_message(origin, q, med, what=f" (median; {n} of {int(np.count_nonzero(fin))} rows out of "
                                   f"range, the first at row {i + 2})", hint=hint, label=f"column '{q.name}'"))


def convert_units(columns: Mapping[str, np.ndarray], *, pressure_unit: str = "Pa",
                  mass_unit: str = "kg") -> dict[str, np.ndarray]:
    """Log columns converted to SI: ``*_pa`` columns from ``pressure_unit``, ``*_kg`` from ``mass_unit``."""
    fp = unit_factor("pressure", pressure_unit, "--pressure-unit")
    fm = unit_factor("mass", mass_unit, "--mass-unit")
    out = {}
    for k, v in columns.items():
        f = fp if k.endswith("_pa") else fm if k.endswith("_kg") else 1.0
        out[k] = np.asarray(v, dtype=float) * f if f != 1.0 else v
    return out


def check_log_columns(columns: Mapping[str, np.ndarray], crane: Any, *, origin: str = "", clamp: bool = False,
                      units_hint: bool = True) -> tuple[dict[str, np.ndarray], dict[str, int]]:
    """Every column of a log that carries a boundary quantity of ``crane`` checked (:func:`check_column`).

    Returns the columns (unchanged) and the number of values out of range per column (only columns with any;
    with ``clamp`` they are passed on to be clamped by the map). The messages end with the options that ask for something else (``--pressure-unit bar``,
    ``--mass-unit t``, ``--clamp``) when ``units_hint``.
    """
    ranges = crane_ranges(crane)
    out, clipped = dict(columns), {}
    for k, q in ranges.items():
        if k not in columns:
            continue
        hint = unit_hint = ""
        if units_hint:
            opt = {"pressure": "--pressure-unit bar", "mass": "--mass-unit t"}.get(q.kind)
            unit_hint = f"give {q.unit}" + (f", or say the unit ({opt})" if opt else "")
            hint = unit_hint + ", or --clamp to pass the values on to be clamped by the map"
        out[k], n = check_column(q, columns[k], origin=origin, clamp=clamp, hint=hint, unit_hint=unit_hint)
        if n:
            clipped[k] = n
    return out, clipped


def check_box(box: Mapping[str, Any], ranges: Mapping[str, Quantity], origin: str = "") -> None:
    """A coefficient file's validity box checked against the crane's plausible ranges: ValidationError when a
    bound of an input lies outside (a map made in mm, or for another crane), naming the likely mistake."""
    for k, q in ranges.items():
        if k not in box:
            continue
        lo, hi = (float(v) for v in box[k])
        for v in (lo, hi):
            if not q.lo <= v <= q.hi:
                mistake = likely_mistake(q.kind, v, q.lo, q.hi)
                raise ValidationError(
                    f"{origin}validity_box.{k} = [{lo:.6g}, {hi:.6g}] {q.unit} lies outside the crane's plausible "
                    f"range [{q.lo:.6g}, {q.hi:.6g}] {q.unit} ({q.why})" + (f"; {mistake}" if mistake else "")
                    + ": a map of another crane, or in another unit")
