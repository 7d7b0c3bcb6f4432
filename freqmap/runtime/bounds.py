"""Plausibility bounds of a coefficient file, checked when :class:`freqmap.runtime.FrequencyMap` loads one.

A coefficient file is data from outside the controller: finite but absurd numbers (a 1e200 term, a
stage-1 exponent of 1e8, a box of 1e6 m) must be refused at load, not turned into a 1e200 Hz filter
frequency. Each bound below states its reason. The bounds are wide: every map ``freqmap fit`` writes for
the thesis's cranes sits one to two orders of magnitude inside them (figures in the comments, measured on
the fits of ``data/reference/thesis_appendix_a.csv`` and the shipped ``data/maps``).

The result band ``[f_min_hz, f_max_hz]`` is the promise of the runtime: whatever the inputs,
:meth:`FrequencyMap.lowest_frequency_hz` returns a finite frequency inside it. ``f_max_hz`` is stored in
files from schema 1.1 on; version-1.0 files get `F_MAX_HZ_DEFAULT`.

Standard library only (no numpy): the checks run once per load, the numbers are few.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from freqmap.errors import ValidationError

__all__ = [
    "BOX_LIMITS",
    "F_MAX_HZ_DEFAULT",
    "F_MAX_HZ_LIMIT",
    "F_MIN_HZ_RANGE",
    "K_E_HZ_PER_M_LIMIT",
    "M_OFFSET_KG_RANGE",
    "STAGE1_EXPONENT_MAX",
    "STAGE2_EXPONENT_RANGE",
    "TERM_MAX_HZ",
    "JIB_STROKE_LIMIT_M",
    "check_box_limits",
    "check_stage1_exponents",
    "check_stage2_exponents",
    "check_term_bounds",
    "check_band",
    "term_sup",
]

#: Physical ceiling of the validity box per input, [lo, hi] in the input's unit. Forwarder and
#: middleweight log cranes have lift and jib strokes of 0.4-0.7 m and extensions up to 1.5 m (thesis
#: Appendix A, Table 3.1); tip masses up to 1 t (Appendix A: 0-1000 kg). A few metres and 10 t are
#: beyond any log crane, so a box outside them is a corrupt file, not a large crane. Strokes and the
#: mass cannot be negative (a stroke is measured from the retracted cylinder; m = 0 is the bare crane).
BOX_LIMITS = {
    "lift_stroke_m": (0.0, 5.0),
    "jib_stroke_m": (0.0, 5.0),
    "tip_mass_kg": (0.0, 10_000.0),
    "extension_m": (0.0, 5.0),
}
#: Largest stage-1 exponent of X or Y (non-negative integers). The registered bases go up to 3 (cubic);
#: a degree above 6 over the 5-10 stroke values per axis of a sweep grid is not identifiable, and a
#: huge exponent (1e8) overflows to inf or spins the C header's integer-power loop 1e8 times.
STAGE1_EXPONENT_MAX = 6
#: Range of the stage-2 exponents of m_e (real). The registered bases use -1, -0.5, 0, 1, 2
#: (thesis: 0, -1, 2, eq. 3.18); |e| > 3 puts m_e^e at 1e12 for m_e = 1e4 kg and its coefficient at 1e-12,
#: far outside a well-scaled least-squares problem.
STAGE2_EXPONENT_RANGE = (-3.0, 3.0)
#: Largest magnitude any single term a_kj p_j(X, Y) M_k(m_e) may reach in the validity box [Hz].
#: Measured on the fits of thesis Appendix A (f1 of 0.8-4.7 Hz), every crane and every registered basis
#: pair: the thesis bases reach 4.4 Hz, the worst pair (cubic x inverse-sqrt) 103 Hz; 1e4 Hz leaves two
#: orders of magnitude. With every term bounded, |F| <= n_terms * 1e4 Hz for every input in the box
#: (triangle inequality), so the sum is finite and loses at most ~1e-10 Hz to cancellation.
TERM_MAX_HZ = 10_000.0
#: Allowed ``f_min_hz`` [Hz]. The fit writes half the lowest fitted f1 (0.40-0.73 Hz for the shipped
#: maps). Below 0.05 Hz a 25 % filter would have a time constant over 12 s; above 5 Hz the floor would
#: lie above the highest f1 of the thesis's cranes (4.7 Hz) and pin the filter.
F_MIN_HZ_RANGE = (0.05, 5.0)
#: Upper end of the result band for files without ``f_max_hz`` (schema 1.0) [Hz]: the thesis's cranes
#: have f1 of 1-4.7 Hz (Figure 4.16, Appendix A), the models of this project 0.8-5 Hz; 10 Hz is twice
#: the highest, so a sound map never reaches it and a wild corner of a fit cannot give a fast filter.
F_MAX_HZ_DEFAULT = 10.0
#: Largest ``f_max_hz`` a file may state [Hz]: above 50 Hz a "lowest natural frequency" is no boom
#: bending mode of a log crane, and a 25 % filter at 12.5 Hz would pass the operator's jerks unfiltered.
F_MAX_HZ_LIMIT = 50.0
#: Allowed |k_E| [Hz/m] (eq. 3.23). The thesis gives 0.15 Hz/m (TJ71F100); 10 Hz/m over a 1 m
#: extension would already sweep the whole result band.
K_E_HZ_PER_M_LIMIT = 10.0
#: Allowed ``m_offset_kg`` [kg]: >= 0 keeps 1/m_e finite at m = 0; above 10 t it would dwarf any tip mass.
M_OFFSET_KG_RANGE = (0.0, 10_000.0)
#: Allowed |jib stroke| [m] of the eq. 3.23 interval: it is compared with the jib stroke only, and may
#: extend slightly below 0 (the -90 deg jib angle of PATU 655 lies at -0.009 m), but not by metres.
JIB_STROKE_LIMIT_M = 5.0


def check_box_limits(box: dict[str, tuple[float, float]]) -> None:
    """Every validity-box interval inside `BOX_LIMITS`; ValidationError naming the field otherwise."""
    for k, (lo, hi) in box.items():
        plo, phi = BOX_LIMITS[k]
        if not (plo <= lo and hi <= phi):
            raise ValidationError(f"validity_box.{k} = [{lo!r}, {hi!r}] is outside the physical range "
                                  f"[{plo:g}, {phi:g}] of a log crane")


def check_stage1_exponents(path: str, exps: Sequence[float]) -> None:
    """Stage-1 exponents: integers in [0, `STAGE1_EXPONENT_MAX`]."""
    for k, e in enumerate(exps):
        if not (0 <= e <= STAGE1_EXPONENT_MAX and e == int(e)):
            raise ValidationError(f"{path}[{k}] = {e!r}: stage-1 exponents must be integers in "
                                  f"[0, {STAGE1_EXPONENT_MAX}]")


def check_stage2_exponents(path: str, exps: Sequence[float]) -> None:
    """Stage-2 exponents: reals in `STAGE2_EXPONENT_RANGE`."""
    lo, hi = STAGE2_EXPONENT_RANGE
    for k, e in enumerate(exps):
        if not lo <= e <= hi:
            raise ValidationError(f"{path}[{k}] = {e!r}: stage-2 exponents must be in [{lo:g}, {hi:g}]")


def _sup_power(lo: float, hi: float, e: float) -> float:
    """sup |v|^e over v in [lo, hi] (for e < 0 the interval must exclude 0: m_e > 0 is checked first)."""
    if e == 0:
        return 1.0
    if e > 0:
        return max(abs(lo), abs(hi)) ** e
    return max(lo**e, hi**e)  # lo > 0


def term_sup(box, m_offset_kg: float, e1, e2) -> list[list[float]]:
    """sup over the validity box of |p_j(X, Y) M_k(m_e)| for every (k, j), shape (n_stage2, n_stage1)."""
    (xl, xh), (yl, yh), (ml, mh) = box["lift_stroke_m"], box["jib_stroke_m"], box["tip_mass_kg"]
    px = [_sup_power(xl, xh, ex) * _sup_power(yl, yh, ey) for ex, ey in e1]
    mk = [_sup_power(ml + m_offset_kg, mh + m_offset_kg, e) for e in e2]
    return [[m * p for p in px] for m in mk]


def check_term_bounds(a, sup) -> None:
    """|a_kj| sup|p_j M_k| <= `TERM_MAX_HZ` for every coefficient (see there); names the coefficient."""
    for k, (row, srow) in enumerate(zip(a, sup, strict=True)):
        for j, (v, s) in enumerate(zip(row, srow, strict=True)):
            if abs(v) * s > TERM_MAX_HZ:
                allowed = TERM_MAX_HZ / s if s > 0 else math.inf
                raise ValidationError(
                    f"coefficients[{k}][{j}] = {v!r}: allowed |a| <= {allowed:.6g} (its term could reach "
                    f"{abs(v) * s:.6g} Hz in the validity box; every term must stay within {TERM_MAX_HZ:g} Hz)")


def check_band(f_min_hz: float, f_max_hz: float) -> None:
    """``f_min_hz`` in `F_MIN_HZ_RANGE`, ``f_max_hz`` in (f_min_hz, `F_MAX_HZ_LIMIT`]."""
    lo, hi = F_MIN_HZ_RANGE
    if not lo <= f_min_hz <= hi:
        raise ValidationError(f"f_min_hz = {f_min_hz!r} Hz is outside the allowed range [{lo:g}, {hi:g}] Hz")
    if not f_min_hz < f_max_hz <= F_MAX_HZ_LIMIT:
        raise ValidationError(f"f_max_hz = {f_max_hz!r} Hz is outside the allowed range (f_min_hz = {f_min_hz:g}, "
                              f"{F_MAX_HZ_LIMIT:g}] Hz")
