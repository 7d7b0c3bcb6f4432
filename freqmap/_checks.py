"""Argument validators shared by the runtime's per-sample classes (numpy-free: standard library only).

In the spirit of scipy.signal's private ``_arraytools``: small functions, no state, one job each. The
``check_*`` functions convert and return the value or raise :class:`freqmap.errors.ValidationError` with
a message that names the field, the value and the allowed range. The ``bad_*`` functions only *build*
the error: a per-sample ``step()`` tests its input inline (a float comparison costs nothing) and calls
them on the failure path only, so the fast path has no extra call.

The allowed and recommended ranges of the command filter live here because the validators enforce them;
:mod:`freqmap.runtime.lowpass` re-exports them.
"""

from __future__ import annotations

import json
import math
import os
import re
import warnings
from collections.abc import Iterable

from freqmap.errors import ValidationError, where

__all__ = [
    "TUNING_RECOMMENDED",
    "TUNING_ALLOWED_OPEN",
    "ZETA_RECOMMENDED",
    "SAMPLE_TIME_RANGE_S",
    "JSON_MAX_DEPTH",
    "CRANE_NAME_PATTERN",
    "FILE_SIZE_LIMITS",
    "INT_MAX_DIGITS",
    "check_file_size",
    "check_finite",
    "check_finite_tree",
    "check_known_keys",
    "check_controller_sample_time",
    "check_crane_name",
    "check_range",
    "parse_json_text",
    "parse_name_number",
    "check_positive",
    "check_sample_time",
    "check_zeta",
    "check_tuning",
    "check_max_omega_h",
    "bad_input",
    "bad_omega",
    "bad_f1",
]

#: Recommended filter tuning (fraction of f1), section 4.5.1: 20 % too slow, 30 % vibrates at stops.
TUNING_RECOMMENDED = (0.2, 0.3)
#: Open interval of accepted tunings. Near 50 % is the half-critical sub-harmonic (section 3.2.3).
TUNING_ALLOWED_OPEN = (0.0, 0.5)
#: Recommended damping factor of the second-order filter, section 3.2.1 ("critical", 0.9 ... 1.0).
ZETA_RECOMMENDED = (0.9, 1.0)

#: Sample times [s] a :class:`freqmap.runtime.Controller` (and ``freqmap filter``) accepts.
#: Lower bound 1e-4 s (10 kHz, ten times a 1 ms dSPACE loop of section 4.1.2): the payload estimate's
#: running average and vibration hold keep window / h samples (0.5 s and 1 s windows: 5,000 and 10,000
#: at 1e-4 s; at 1e-9 s they would be 1e9 floats, 8 GB each, allocated before the first sample), and the
#: damper's direct-form high-pass loses relative accuracy as eps / (omega h)^2 (6e-9 at 1e-4 s and the
#: 0.3 Hz corner; over 60, i.e. nothing but round-off, at 1e-9 s). Upper bound 0.05 s (20 Hz): at least 4 samples per period of the
#: highest f1 of the thesis's cranes (4.7 Hz, Figure 4.16), and the filter's Nyquist guard
#: omega h <= 0.5 stays inactive for tunings up to 30 % of f1 <= 5.3 Hz.
SAMPLE_TIME_RANGE_S = (1e-4, 0.05)
#: Deepest JSON nesting a coefficient file may have. The format needs 5 levels
#: (``fit_errors.before_glitch_exclusion.per_mass[i].<stat>``); 32 leaves room for ``options`` and
#: keeps Python's recursive parser far from its recursion limit (a file nested 100,000 deep raised
#: RecursionError).
JSON_MAX_DEPTH = 32
#: Allowed crane names in a coefficient file: they end up in C comments and identifiers, file names and
#: messages, so letters, digits, ``_ . -`` only, 1-64 characters (``*/`` cannot close a C comment), starting
#: with a letter or digit (``..`` or ``.hidden`` would be a path component that leaves or hides the folder).
CRANE_NAME_PATTERN = r"[A-Za-z0-9][A-Za-z0-9_.\-]{0,63}"

#: Largest file of each kind freqmap reads [bytes], checked before a byte is read (a 100 MB coefficient file was
#: read whole and ended in MemoryError). Each limit is about 100 times the largest file the project writes of
#: that kind: a coefficient file is 10-60 kB (3D, two maps), a variant or spec 5-20 kB; a log of a 1 kHz
#: controller with 10 columns takes ~120 bytes a row, so 512 MB is 70 minutes of it.
FILE_SIZE_LIMITS = {
    "coefficient file": 8 * 2**20,
    "pipeline spec": 2**20,
    "scenario": 2**20,
    "crane variant": 2**20,
    "log": 512 * 2**20,
}
#: Most digits an integer in an input file may have: every integer freqmap reads (counts, exponents, seeds,
#: sizes) fits in 15 digits; an integer hundreds of digits long ended in OverflowError in eval, export, filter.
INT_MAX_DIGITS = 15

_isfinite = math.isfinite
_STRING = re.compile(r'"(?:[^"\\]|\\.)*"')
_BRACKETS = re.compile(r"[\[\]{}]")
_CRANE_NAME = re.compile(CRANE_NAME_PATTERN)


def check_finite(name: str, value: float) -> float:
    """``float(value)``, or ValidationError if it is not a finite number.

    Parameters
    ----------
    name : str
        Field name used in the message.
    value : float
        Value to check [any unit].

    Returns
    -------
    float
        The value as a float [same unit].
    """
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValidationError(f"{name} must be a finite number, got {value!r}") from None
    if not _isfinite(v):
        raise ValidationError(f"{name} must be a finite number, got {value!r}")
    return v


def check_positive(name: str, value: float, unit: str = "") -> float:
    """``float(value)`` if finite and > 0, else ValidationError (``unit`` is printed after the bound)."""
    v = check_finite(name, value)
    if v <= 0.0:
        raise ValidationError(f"{name} must be > 0{(' ' + unit) if unit else ''}, got {value!r}")
    return v


def check_sample_time(sample_time_s: float) -> float:
    """Controller sample time h [s], finite and > 0."""
    return check_positive("sample_time_s", sample_time_s, "s")


def check_range(name: str, value: float, lo: float, hi: float, unit: str = "", why: str = "") -> float:
    """``float(value)`` if finite and in [lo, hi], else ValidationError naming the field, value and range.

    ``why`` (the reason for the bound) is appended to the message in parentheses.
    """
    v = check_finite(name, value)
    if not lo <= v <= hi:
        u = f" {unit}" if unit else ""
        raise ValidationError(f"{name} = {value!r}{u} is outside the allowed range [{lo:g}, {hi:g}]{u}"
                              + (f" ({why})" if why else ""))
    return v


def check_file_size(path, kind: str) -> None:
    """ValidationError when the file at ``path`` is larger than :data:`FILE_SIZE_LIMITS` ``[kind]`` (checked with
    ``stat``, before anything is read); a missing file is left to the reader's own message."""
    limit = FILE_SIZE_LIMITS[kind]
    try:
        size = os.stat(path).st_size
    except OSError:
        return
    if size > limit:
        raise ValidationError(f"{path}: {size} bytes is more than a {kind} may have ({limit} bytes; refused "
                              "before reading it)")


def check_finite_tree(doc, origin: str) -> None:
    """ValidationError for the first non-finite float (nan, inf) or over-long integer (more than
    :data:`INT_MAX_DIGITS` digits) anywhere in a parsed document (TOML or JSON), naming its dotted field.

    Iterative (no recursion), so a deeply nested document cannot exhaust the stack.
    """
    stack = [("", doc)]
    while stack:
        path, v = stack.pop()
        if isinstance(v, bool):
            continue
        if isinstance(v, float) and not _isfinite(v):
            raise ValidationError(f"{where(origin, path)} = {v!r}: expected a finite number")
        if isinstance(v, int) and abs(v) >= 10**INT_MAX_DIGITS:
            raise ValidationError(f"{where(origin, path)}: an integer of {len(str(abs(v)))} digits; numbers in this "
                                  f"file have at most {INT_MAX_DIGITS} digits")
        if isinstance(v, dict):
            # a key that is not printable (a line separator) is shown escaped: the message stays one line
            keys = [(str(k) if str(k).isprintable() else repr(str(k))[1:-1], x) for k, x in v.items()]
            stack.extend((f"{path}.{k}" if path else k, x) for k, x in reversed(keys))
        elif isinstance(v, list):
            stack.extend((f"{path}[{i}]", x) for i, x in reversed(list(enumerate(v))))


def check_known_keys(table: Iterable[str], allowed: Iterable[str], origin: str, prefix: str = "") -> None:
    """ValidationError for the first key of ``table`` not in ``allowed`` (the message names the key as
    ``where(origin, prefix + key)`` and lists the allowed keys); input files refuse unknown keys so a typo is
    never silently ignored."""
    allowed = list(allowed)
    for key in table:
        if key not in allowed:
            raise ValidationError(f"{where(origin, prefix + key)}: unknown key; allowed keys are {allowed}")


def check_controller_sample_time(sample_time_s: float) -> float:
    """Controller sample time h [s] in `SAMPLE_TIME_RANGE_S` (see there for the reasons)."""
    lo, hi = SAMPLE_TIME_RANGE_S
    return check_range("sample_time_s", sample_time_s, lo, hi, "s",
                       "1e-4 s: window buffers of window/h samples and the high-pass's round-off; "
                       "0.05 s: at least 4 samples per period of a 4.7 Hz mode")


def check_crane_name(name: str, field: str = "crane") -> str:
    """A crane name of `CRANE_NAME_PATTERN` (safe in C comments and identifiers, paths, messages)."""
    if not isinstance(name, str) or not _CRANE_NAME.fullmatch(name):
        raise ValidationError(f"{field}: {name!r} is not an allowed crane name (1-64 characters of "
                              "A-Z a-z 0-9 _ . -, starting with a letter or digit; the name goes into C headers and "
                              "file names)")
    return name


#: the number in a controller or candidate name (``ramp0.4``, ``af25``, ``sa1``): digits with an optional decimal part
NAME_NUMBER = r"\d+(?:\.\d+)?"
_NAME_NUMBER = re.compile(NAME_NUMBER)


def parse_name_number(text: str, name: str, at: str, what: str) -> float:
    """The number ``text`` of a controller or candidate name ``name``, read strictly.

    Digits with an optional decimal part (no sign, exponent or ``inf``), and no leading zero before another
    digit: ``ramp04`` is refused with the two readings it could mean (``ramp0.4`` or ``ramp4``) instead of
    being taken as a 4 s ramp. ``what`` names the quantity in the message (``"ramp time [s]"``).

    Raises
    ------
    ValidationError
        Naming ``at``, the name, the number and the likely meant names.
    """
    if not _NAME_NUMBER.fullmatch(text):
        raise ValidationError(f"{at} = {name!r}: {what} {text!r} is not a plain decimal number (e.g. 0.4 or 25)")
    if len(text) > 1 and text[0] == "0" and text[1] != ".":
        head = name[: name.index(text)]
        tail = name[name.index(text) + len(text):]
        digits = text.lstrip("0") or "0"
        raise ValidationError(f"{at} = {name!r}: {what} {text!r} has a leading zero, which is ambiguous; write "
                              f"{head}0.{text[1:]}{tail} or {head}{digits}{tail}")
    return float(text)


def parse_json_text(text: str, origin: str, max_depth: int = JSON_MAX_DEPTH):
    """``json.loads(text)`` after checking the nesting depth <= ``max_depth`` without recursion.

    Raises ValidationError (``origin`` starts the message) for too deep nesting or invalid JSON, so a
    hostile file gives one line instead of a RecursionError. NaN, Infinity and integers of more than
    :data:`INT_MAX_DIGITS` digits parse: the reader's validation names their field (:func:`check_finite_tree`).
    """
    depth = deepest = 0
    for m in _BRACKETS.finditer(_STRING.sub("", text)):
        if m.group() in "[{":
            depth += 1
            if depth > deepest:
                deepest = depth
                if deepest > max_depth:
                    raise ValidationError(f"{origin}: JSON nested deeper than {max_depth} levels; a coefficient "
                                          f"file needs at most {max_depth}")
        else:
            depth -= 1
    try:
        # NaN, Infinity and over-long integers parse; the readers' validators refuse them naming the field
        # (freqmap.fit.validate_coeffs, FrequencyMap); an integer over Python's 4300 digits is "not valid JSON"
        return json.loads(text)
    except ValidationError:
        raise
    except RecursionError:  # not reached after the depth check; kept as a last line of defence
        raise ValidationError(f"{origin}: JSON nested too deep") from None
    except ValueError as exc:
        raise ValidationError(f"{origin} is not valid JSON: {exc}") from None


def check_zeta(zeta: float, *, recommended: tuple[float, float] | None = ZETA_RECOMMENDED) -> float:
    """Damping factor zeta [-] in (0, 2]; warns outside ``recommended`` (None: no warning).

    ``stacklevel=3`` points the warning at the caller of the constructor that called this function.
    """
    z = check_finite("zeta", zeta)
    if not 0.0 < z <= 2.0:
        raise ValidationError(f"zeta must be in (0, 2], got {zeta!r}")
    if recommended is not None and not recommended[0] <= z <= recommended[1]:
        warnings.warn(
            f"zeta={z} is outside the recommended {recommended[0]}-{recommended[1]} (section 3.2.1)",
            stacklevel=3,
        )
    return z


def check_tuning(tuning: float, *, warn: bool = True) -> float:
    """Filter tuning (fraction of f1) [-] in `TUNING_ALLOWED_OPEN`; warns outside `TUNING_RECOMMENDED`."""
    t = check_finite("tuning", tuning)
    lo, hi = TUNING_ALLOWED_OPEN
    if not lo < t < hi:
        raise ValidationError(
            f"tuning must be in ({lo}, {hi}) (fraction of f1; tunings near 50 % excite the half-critical "
            f"sub-harmonic, section 3.2.3), got {tuning!r}"
        )
    if warn and not TUNING_RECOMMENDED[0] <= t <= TUNING_RECOMMENDED[1]:
        warnings.warn(
            f"tuning={t} is outside the recommended {TUNING_RECOMMENDED[0]}-{TUNING_RECOMMENDED[1]} "
            "(section 4.5.1: 20 % reacts too slowly, 30 % vibrates at stops)",
            stacklevel=3,
        )
    return t


def check_max_omega_h(max_omega_h: float) -> float:
    """Nyquist guard omega*h [-] in (0, 1] (Nyquist is pi; Tustin's warping stays small below 1)."""
    v = check_finite("max_omega_h", max_omega_h)
    if not 0.0 < v <= 1.0:
        raise ValidationError(f"max_omega_h must be in (0, 1] (omega*h; Nyquist is pi), got {max_omega_h!r}")
    return v


def bad_input(name: str, value: float) -> ValidationError:
    """The error for a non-finite per-sample input ``name`` (to be raised by the caller)."""
    return ValidationError(f"{name} must be finite, got {value!r}")


def bad_omega(value: float) -> ValidationError:
    """The error for a non-finite or non-positive filter frequency [rad/s] (to be raised by the caller)."""
    return ValidationError(f"omega_rad_s must be finite and > 0, got {value!r}")


def bad_f1(value: float) -> ValidationError:
    """The error for a non-finite or non-positive lowest natural frequency [Hz] (to be raised by the caller)."""
    return ValidationError(f"f1_hz must be finite and > 0, got {value!r}")
