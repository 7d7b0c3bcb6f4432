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

import math
import warnings

from freqmap.errors import ValidationError

__all__ = [
    "TUNING_RECOMMENDED",
    "TUNING_ALLOWED_OPEN",
    "ZETA_RECOMMENDED",
    "check_finite",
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

_isfinite = math.isfinite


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
