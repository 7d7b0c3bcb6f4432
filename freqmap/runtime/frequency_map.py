"""Controller-side evaluation of a fitted frequency map: numpy and the standard library only.

Loads one map of a coefficient file (schema ``coeffs-2``, or a version-1 file through the upgrade of
:mod:`freqmap.runtime.coeffs_format`; written by ``freqmap.fit.coefficient_file``) with light validation (no
jsonschema): the ``family`` "vertical" (the thesis's f1, luffing plane; the default) or "lateral" (slew sway of
the 3D model, made at one slew angle). A map is in one of two forms (schema 3 ``form``): the thesis's
two-stage surface ``F(X, Y, m) = p(X, Y) . (M(m_e) a)`` (eq. 3.22) minus ``k_E s_E`` (eq. 3.23), with the bases read
from the file as data (every map of schemas 1 and 2), or the polynomial over the normalised inputs X, Y, T(m), s_E
(:mod:`freqmap.runtime.polynomial_map`, where its evaluation is written out for code generators). Inputs are clamped to the validity box (or rejected), and the result is
floored at ``f_min_hz`` and capped at ``f_max_hz``, so that it is always a finite frequency inside that
band [Hz]. The file's numbers are checked against the plausibility bounds of :mod:`freqmap.runtime.bounds`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from operator import mul
from pathlib import Path
from typing import Any

import numpy as np

from freqmap._checks import INT_MAX_DIGITS, check_crane_name, parse_json_text
from freqmap.errors import ValidationError
from freqmap.runtime import bounds as B
from freqmap.runtime.coeffs_format import (
    FAMILIES,
    MAP_FORMS,
    OUTPUT_NAMES,
    SCHEMA_MAJORS,
    check_model,
    field_prefix,
    map_section,
    schema_major,
)
from freqmap.runtime.coeffs_format import families as _families
from freqmap.runtime.coeffs_limits import check_coeffs_file, check_v2_keys
from freqmap.runtime.polynomial_map import PolynomialSurface

__all__ = ["FAMILIES", "FrequencyMap", "SCHEMA_MAJOR", "SCHEMA_MAJORS", "INPUTS"]

#: Newest major version of the coefficient-file schema this module reads (it reads every one of
#: :data:`SCHEMA_MAJORS`: 1 and 2).
SCHEMA_MAJOR = SCHEMA_MAJORS[-1]
#: Inputs of the map, in the order of the validity box and of the C header.
INPUTS = ("lift_stroke_m", "jib_stroke_m", "tip_mass_kg", "extension_m")
_MAP_REQUIRED = ("validity_box", "stage1_basis", "stage2_basis", "coefficients", "m_offset_kg", "extension",
                 "f_min_hz")
_POLY_REQUIRED = ("validity_box", "polynomial", "extension", "f_min_hz")


#: Most terms a basis may have: the cubic stage-1 basis has 10, the thesis's stage 2 has 3; 64 bounds the
#: per-sample work of the scalar path (one multiply-add per term).
_MAX_TERMS = 64


def _finite(path: str, v: Any) -> float:
    if isinstance(v, int) and not isinstance(v, bool) and abs(v) >= 10**INT_MAX_DIGITS:  # no OverflowError below
        raise ValidationError(f"{path}: an integer of {len(str(abs(v)))} digits; at most {INT_MAX_DIGITS} digits")
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ValidationError(f"{path}: expected a finite number, got {v!r}")
    return float(v)


def _pair(path: str, v: Any, strict: bool) -> tuple[float, float]:
    if not isinstance(v, (list, tuple)) or len(v) != 2:
        raise ValidationError(f"{path}: expected [min, max], got {v!r}")
    lo, hi = _finite(f"{path}[0]", v[0]), _finite(f"{path}[1]", v[1])
    if (lo >= hi) if strict else (lo > hi):
        raise ValidationError(f"{path}: min must be {'<' if strict else '<='} max, got [{lo}, {hi}]")
    return lo, hi


def _basis(path: str, d: Any, n_vars: int, integer: bool) -> tuple[tuple[float, ...], ...]:
    try:
        terms = d["terms"]
        if not isinstance(terms, list) or len(terms) > _MAX_TERMS:
            raise ValidationError(f"{path}.terms: expected a list of 1 to {_MAX_TERMS} terms")
        if len(d["variables"]) != n_vars or not terms:
            raise ValidationError(f"{path}: expected {n_vars} variable(s) and at least one term")
        out = []
        for i, t in enumerate(terms):
            exps = tuple(_finite(f"{path}.terms[{i}].exponents[{k}]", e) for k, e in enumerate(t["exponents"]))
            if len(exps) != n_vars:
                raise ValidationError(f"{path}.terms[{i}].exponents: expected {n_vars} exponent(s)")
            if integer:
                B.check_stage1_exponents(f"{path}.terms[{i}].exponents", exps)
            else:
                B.check_stage2_exponents(f"{path}.terms[{i}].exponents", exps)
            out.append(exps)
    except (KeyError, TypeError) as exc:
        raise ValidationError(f"{path}: malformed basis ({exc!r} missing or wrong type)") from exc
    return tuple(out)


def _matrix(a: Any, n_rows: int, n_cols: int) -> np.ndarray:
    """The coefficient matrix a (eq. 3.20), shape (stage-2 terms, stage-1 terms), finite values."""
    if not isinstance(a, list) or len(a) != n_rows:
        raise ValidationError(f"coefficients: expected {n_rows} rows (stage-2 terms)")
    for i, row in enumerate(a):
        if not isinstance(row, list) or len(row) != n_cols:
            raise ValidationError(f"coefficients[{i}]: expected {n_cols} values (stage-1 terms)")
    return np.array([[_finite(f"coefficients[{i}][{j}]", v) for j, v in enumerate(r)] for i, r in enumerate(a)])


def _extension(ext: Any) -> tuple[float, tuple[float, float]]:
    """k_E [Hz/m] and the jib-stroke interval [m] of eq. 3.23, within their plausibility bounds."""
    try:
        k_e = _finite("extension.k_e_hz_per_m", ext["k_e_hz_per_m"])
        ext_y = _pair("extension.jib_stroke_range_m", ext["jib_stroke_range_m"], False)
    except (KeyError, TypeError) as exc:
        raise ValidationError(f"extension: missing field {exc}") from exc
    if not abs(k_e) <= B.K_E_HZ_PER_M_LIMIT:
        raise ValidationError(f"extension.k_e_hz_per_m = {k_e!r} Hz/m is outside the allowed range "
                              f"[-{B.K_E_HZ_PER_M_LIMIT:g}, {B.K_E_HZ_PER_M_LIMIT:g}] Hz/m")
    if not max(abs(ext_y[0]), abs(ext_y[1])) <= B.JIB_STROKE_LIMIT_M:
        raise ValidationError(f"extension.jib_stroke_range_m = {list(ext_y)}: allowed within "
                              f"[-{B.JIB_STROKE_LIMIT_M:g}, {B.JIB_STROKE_LIMIT_M:g}] m")
    return k_e, ext_y


def _read(path: str | Path) -> Any:
    """The parsed JSON of a coefficient file; ValidationError naming the file if unreadable or too large."""
    check_coeffs_file(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except (OSError, ValueError) as exc:
        raise ValidationError(f"cannot read coefficient file {path}: {exc}") from exc
    return parse_json_text(text, f"coefficient file {path}")


def _pow(x: np.ndarray, e: float) -> np.ndarray:
    # ndarray ** python-scalar has fast paths for -1, 0, 0.5, 1, 2
    return x**e


class FrequencyMap:
    """A fitted natural-frequency map f(lift stroke, jib stroke, tip mass, extension) [Hz] of one mode family.

    Use :meth:`load` or :meth:`from_dict` with ``family="vertical"`` (default: the luffing-plane mode, the
    thesis's f1) or ``"lateral"`` (the slew sway of the 3D model, schema 2 files that carry one; made at the
    file's ``model.slew_angle_deg``, which is no input of the map); :meth:`families` lists a file's maps.
    Attributes ``family``, ``output_name`` (``"f_vertical_hz"`` / ``"f_lateral_hz"``), ``schema_major`` (of the
    file), ``model_dimension`` and ``slew_angle_deg`` [deg] (None for planar files). The methods are named for
    the thesis's f1 (``lowest_frequency_hz``); for a lateral map they return its lateral frequency [Hz].
    Validation errors name the field where it is in the file (``maps.lateral.coefficients[0][1]`` in a
    version-2 file, ``coefficients[0][1]`` in a version-1 file). After each call of :meth:`lowest_frequency_hz` or
    :meth:`lowest_frequency_hz_scalar` the attributes ``last_clamped``, ``last_floored`` and ``last_capped``
    tell whether an input left the validity box (clamped to it, or an extension at a jib stroke where the
    workspace rule allows none: *Validity* in :meth:`lowest_frequency_hz`) and whether the result was floored
    at ``f_min_hz`` or capped at ``f_max_hz`` (a bool for scalar calls, a bool array for array calls). Not
    thread-safe with respect to these attributes.

    The result is always finite and inside ``[f_min_hz, f_max_hz]``: the file's numbers are checked
    against the plausibility bounds of :mod:`freqmap.runtime.bounds` at load (every term of the surface
    bounded over the validity box, the surface below ``f_max_hz`` on a grid over the box), and the
    evaluation floors and caps the result. ``f_max_hz`` is read from the file (schema 1.1) or is
    :data:`freqmap.runtime.bounds.F_MAX_HZ_DEFAULT` = 10 Hz (schema 1.0 files).
    """

    def __init__(self, d: Mapping[str, Any], family: str = "vertical"):
        if not isinstance(d, Mapping):
            raise ValidationError("coefficient file: expected a JSON object")
        prefix = field_prefix(d, family)  # checks the schema version: "" (version 1) or "maps.<family>."
        sec = map_section(d, family)
        self.form = sec.get("form", "two-stage")
        if self.form not in MAP_FORMS:
            raise ValidationError(f"{prefix}form = {self.form!r}: allowed {', '.join(MAP_FORMS)}")
        need = _POLY_REQUIRED if self.form == "polynomial" else _MAP_REQUIRED
        missing = [prefix + k if k in need else k for k in ("crane", *need) if k not in sec]
        if missing:
            raise ValidationError(f"coefficient file lacks field(s): {', '.join(missing)}")
        self.family = family
        self.output_name = OUTPUT_NAMES[family]
        self.schema_major = schema_major(d)
        self.model_dimension, self.slew_angle_deg = check_model(d)
        self.crane = check_crane_name(sec["crane"])
        try:
            self._load_section(sec)
        except ValidationError as exc:
            if not prefix:
                raise
            raise ValidationError(prefix + str(exc)) from exc  # name the field where it is in the file
        self.last_clamped: Any = False
        self.last_floored: Any = False
        self.last_capped: Any = False

    def _load_section(self, d: Mapping[str, Any]) -> None:
        """Read and check one map's fields (paths in messages relative to the map)."""
        box = d["validity_box"]
        if not isinstance(box, Mapping):
            raise ValidationError("validity_box: expected an object")
        try:
            self.box = {k: _pair(f"validity_box.{k}", box[k], k != "extension_m") for k in INPUTS}
        except KeyError as exc:
            raise ValidationError(f"validity_box.{exc.args[0]}: missing") from exc
        B.check_box_limits(self.box)
        self.f_min_hz = _finite("f_min_hz", d["f_min_hz"])
        self.f_max_hz = _finite("f_max_hz", d.get("f_max_hz", B.F_MAX_HZ_DEFAULT))
        B.check_band(self.f_min_hz, self.f_max_hz)
        if self.form == "polynomial":
            self.poly: PolynomialSurface | None = PolynomialSurface(d["polynomial"], self.box)
            ext = d["extension"]
            self.ext_y = _pair("extension.jib_stroke_range_m", ext.get("jib_stroke_range_m") if isinstance(
                ext, Mapping) else None, False)
            self.k_e_hz_per_m = 0.0
            self.m_offset_kg = self.poly.m_offset_kg
        else:
            self.poly = None
            self._load_two_stage(d)
        self._prepare()
        self._check_surface_in_band()

    def _load_two_stage(self, d: Mapping[str, Any]) -> None:
        """The two-stage form's fields (eq. 3.20-3.23)."""
        self.e1 = _basis("stage1_basis", d["stage1_basis"], 2, integer=True)
        self.e2 = tuple(e[0] for e in _basis("stage2_basis", d["stage2_basis"], 1, integer=False))
        self.a = _matrix(d["coefficients"], len(self.e2), len(self.e1))
        self.m_offset_kg = _finite("m_offset_kg", d["m_offset_kg"])
        lo, hi = B.M_OFFSET_KG_RANGE
        if not lo <= self.m_offset_kg <= hi:
            raise ValidationError(f"m_offset_kg = {self.m_offset_kg!r} kg is outside the allowed range "
                                  f"[{lo:g}, {hi:g}] kg")
        if self.box["tip_mass_kg"][0] + self.m_offset_kg <= 0:
            raise ValidationError("m_offset_kg: tip mass box minimum + m_offset_kg must be > 0 (1/m_e term)")
        B.check_term_bounds(self.a.tolist(), B.term_sup(self.box, self.m_offset_kg, self.e1, self.e2))
        self.k_e_hz_per_m, self.ext_y = _extension(d["extension"])

    def _check_surface_in_band(self) -> None:
        """Refuse a surface that exceeds ``f_max_hz`` on a grid over the box (7 values per axis, both
        extension ends): a sound map stays well below (its fitted f1 are at most half of the default 10 Hz),
        a wild fit is refused at load instead of being capped silently sample after sample."""
        axes = [np.linspace(lo, hi, 7 if k != "extension_m" else 2) for k, (lo, hi) in self.box.items()]
        grid = np.meshgrid(*axes, indexing="ij")
        f = self._full_surface(*(g.ravel() for g in grid))
        i = int(np.argmax(np.where(np.isnan(f), -np.inf, f)))
        if not f[i] <= self.f_max_hz:
            at = ", ".join(f"{k} = {float(g.ravel()[i]):.6g}" for k, g in zip(INPUTS, grid, strict=True))
            raise ValidationError(f"coefficients: the {'f1' if self.family == 'vertical' else 'f_lateral'} surface reaches {float(f[i]):.6g} Hz at {at}, above "
                                  f"f_max_hz = {self.f_max_hz:g} Hz (allowed band [{self.f_min_hz:g}, "
                                  f"{self.f_max_hz:g}] Hz)")

    def _full_surface(self, x: np.ndarray, y: np.ndarray, m: np.ndarray, s: np.ndarray) -> np.ndarray:
        """The map's value [Hz] on 1-D arrays inside the box, before the band: eq. 3.22-3.23 (two-stage) or the
        polynomial (:mod:`freqmap.runtime.polynomial_map`) with ``s_E = 0`` outside the extension's jib interval."""
        lo, hi = self.ext_y
        inside = (y >= lo) & (y <= hi)
        if self.poly is not None:
            return self.poly.evaluate(x, y, m, np.where(inside, s, 0.0))
        f = self._surface(x, y, m)
        if self.k_e_hz_per_m != 0.0:
            f = f - np.where(inside, self.k_e_hz_per_m * s, 0.0)  # eq. 3.23
        return f

    def _prepare(self) -> None:
        """Precompute plain-Python tuples for the scalar path."""
        (self._xl, self._xh), (self._yl, self._yh), (self._ml, self._mh), (self._sl, self._sh) = (
            self.box[k] for k in INPUTS
        )
        self._el, self._eh = self.ext_y
        if self.poly is not None:
            return
        self._deg_x = int(max(e[0] for e in self.e1))
        self._deg_y = int(max(e[1] for e in self.e1))
        self._ix = tuple(int(e[0]) for e in self.e1)
        self._iy = tuple(int(e[1]) for e in self.e1)
        self._rows = tuple(tuple(float(v) for v in r) for r in self.a)
        self._ij = tuple(zip(self._ix, self._iy, strict=True))
        e2i = tuple(int(e) if e == int(e) else e for e in self.e2)
        self._e2rows = tuple(zip(e2i, self._rows, strict=True))

    # ---------------------------------------------------------------------------------- construction
    @classmethod
    def from_dict(cls, d: Mapping[str, Any], family: str = "vertical") -> FrequencyMap:
        """Build from a parsed coefficient-file dictionary (light validation, no jsonschema).

        Parameters
        ----------
        d : Mapping
            Coefficient dictionary, schema version 1.x (one map, the vertical family) or 2.x.
        family : {"vertical", "lateral"}, default "vertical"
            Which of the file's maps (:meth:`families`); UnknownNameError naming the file's families if absent.
        """
        if not isinstance(d, Mapping):
            raise ValidationError("coefficient file: expected a JSON object")
        check_v2_keys(d)
        return cls(d, family)

    @classmethod
    def load(cls, path: str | Path, family: str = "vertical") -> FrequencyMap:
        """Load one family's map from a JSON coefficient file [path] (schema 1.x or 2.x)."""
        return cls.from_dict(_read(path), family)

    @staticmethod
    def families(d_or_path: Mapping[str, Any] | str | Path) -> tuple[str, ...]:
        """Mode families a coefficient file (dictionary or path) holds a map for, e.g. ``("vertical", "lateral")``.

        A version-1 file holds ``("vertical",)``.
        """
        return _families(d_or_path if isinstance(d_or_path, Mapping) else _read(d_or_path))

    # ---------------------------------------------------------------------------------- evaluation
    def lowest_frequency_hz_scalar(self, x: float, y: float, m: float, s_e: float = 0.0) -> float:
        """Fast scalar f1 [Hz]: plain floats, clamping to the box, extension term, floor at f_min_hz.

        Parameters
        ----------
        x, y : float
            Lift and jib cylinder strokes [m].
        m : float
            Total tip mass (gripper + rotator + payload) [kg].
        s_e : float
            Extension stroke [m].
        """
        # x*0.0 is 0.0 for finite x and NaN for inf/NaN; no overflow for huge finite values
        if x * 0.0 + y * 0.0 + m * 0.0 + s_e * 0.0 != 0.0:
            raise ValueError(f"non-finite input: x={x!r}, y={y!r}, m={m!r}, s_e={s_e!r}")
        c = False
        if x < self._xl:
            x, c = self._xl, True
        elif x > self._xh:
            x, c = self._xh, True
        if y < self._yl:
            y, c = self._yl, True
        elif y > self._yh:
            y, c = self._yh, True
        if m < self._ml:
            m, c = self._ml, True
        elif m > self._mh:
            m, c = self._mh, True
        if s_e < self._sl:
            s_e, c = self._sl, True
        elif s_e > self._sh:
            s_e, c = self._sh, True
        if self.poly is not None:
            if not self._el <= y <= self._eh and s_e != 0.0:
                s_e, c = 0.0, True  # extended where the workspace rule allows none: the s_E = 0 value, flagged
            f = self.poly.scalar(x, y, m, s_e)
            return self._band_scalar(f, c)
        px = [1.0]
        for _ in range(self._deg_x):
            px.append(px[-1] * x)
        py = [1.0]
        for _ in range(self._deg_y):
            py.append(py[-1] * y)
        p = [px[i] * py[j] for i, j in self._ij]  # eq. 3.16
        me = m + self.m_offset_kg
        f = 0.0
        for e, row in self._e2rows:  # eq. 3.22: sum_k M_k(m_e) (a_k . p)
            f += me**e * sum(map(mul, row, p))
        if self._el <= y <= self._eh:
            f -= self.k_e_hz_per_m * s_e  # eq. 3.23
        elif s_e != 0.0:
            c = True  # extended where the workspace rule allows no extension: the s_E = 0 value, flagged
        return self._band_scalar(f, c)

    def _band_scalar(self, f: float, c: bool) -> float:
        """Floor at f_min_hz (NaN included), cap at f_max_hz, and record the flags of a scalar call."""
        fl = not f > self.f_min_hz  # NaN included: the floor is the safe (slow) side
        if fl:
            f = self.f_min_hz
        cap = f > self.f_max_hz
        if cap:
            f = self.f_max_hz
        self.last_clamped, self.last_floored, self.last_capped = c, fl, cap
        return f

    def lowest_frequency_hz(self, lift_stroke_m, jib_stroke_m, mass_kg, extension_m=0.0, *,
                            out_of_box: str = "clamp", return_mask: bool = False):
        r"""Lowest natural frequency f1 [Hz] of the crane at a pose and tip mass (scalars or arrays).

        Parameters
        ----------
        lift_stroke_m, jib_stroke_m : float or array_like
            Lift cylinder stroke X and jib cylinder stroke Y [m].
        mass_kg : float or array_like
            Total tip mass m = gripper + rotator + payload [kg].
        extension_m : float or array_like, default 0.0
            Extension cylinder stroke s_E [m]. All four inputs broadcast against each other.
        out_of_box : {"clamp", "raise"}, default "clamp"
            Clamp inputs to the validity box (*Validity* below; reported in ``last_clamped``) or raise ValueError.
        return_mask : bool, default False
            Also return the mask of the points outside the validity box.

        Returns
        -------
        float or numpy.ndarray
            f1 [Hz], finite and in ``[f_min_hz, f_max_hz]``; a float when every input is a scalar.

        Notes
        -----
        The two-stage surface of [1]_ (eq. 3.22), with the stage-1 basis :math:`p_j = X^{e^x_j} Y^{e^y_j}`
        (eq. 3.16: thesis ``[1, X, Y, X^2, XY, Y^2]``), the stage-2 basis :math:`M_k = m_e^{e_k}` (eq. 3.19:
        thesis ``[1, 1/m_e, m_e^2]``) and the matrix :math:`a` [Hz] (eq. 3.20) read from the file:

        .. math::

           F(X, Y, m) = p(X, Y) \cdot (M(m_e)\, a) = \sum_k M_k(m_e) \sum_j a_{kj}\, p_j(X, Y),
           \quad m_e = m + m_{offset}                                                    \qquad (3.22)

           F_E = F - k_E\, s_E \ \text{ if } Y_{lo} \le Y \le Y_{hi} \text{, else } F,
           \qquad f_1 = \min(\max(F_E, f_{min}), f_{max})                                \qquad (3.23)

        :math:`m_{offset}` [kg] (``m_offset_kg``) keeps :math:`1/m_e` finite at m = 0 kg; :math:`k_E` [Hz/m]
        (``extension.k_e_hz_per_m``; 0.15 Hz/m for TJ71F100 in [1]_) applies only on :math:`[Y_{lo}, Y_{hi}]` [m]
        (``extension.jib_stroke_range_m``, jib angles 0 to -90 deg); :math:`f_{min}`, :math:`f_{max}` [Hz]
        (``f_min_hz``, ``f_max_hz``) bound f1. :meth:`lowest_frequency_hz_scalar` and the C header of
        :func:`freqmap.fit.export_c_header` compute the same. *Validity* (``last_clamped``, the mask, the
        Controller's and C header's ``clamped``): an input outside ``validity_box`` (clamped to it), or
        :math:`s_E \ne 0` at a jib stroke outside :math:`[Y_{lo}, Y_{hi}]` (the workspace rule allows no
        extension there; the :math:`s_E = 0` value is returned, unchanged).

        References
        ----------
        .. [1] Kovanen, J., 2003, "Improving dynamic characteristics of open-loop controlled log crane",
           doctoral thesis, Lappeenranta University of Technology, section 3.2.2 and Appendix A.

        Examples
        --------
        Stage 1 ``(1, X)``, stage 2 ``(1, 1/m_e)``, m_offset 56 kg: at m = 200 kg, F = (2 - X) + 256 / 256.

        >>> t = lambda *e: {"name": "t", "exponents": list(e)}
        >>> fmap = FrequencyMap.from_dict({"schema_version": "1.0", "crane": "demo", "validity_box": {
        ...     "lift_stroke_m": [0, 1], "jib_stroke_m": [0, 1], "tip_mass_kg": [0, 800], "extension_m": [0, 2]},
        ...     "stage1_basis": {"name": "x", "variables": ["X", "Y"], "terms": [t(0, 0), t(1, 0)]},
        ...     "stage2_basis": {"name": "m", "variables": ["m_e"], "terms": [t(0), t(-1)]},
        ...     "coefficients": [[2.0, -1.0], [256.0, 0.0]], "m_offset_kg": 56.0, "f_min_hz": 0.5,
        ...     "extension": {"k_e_hz_per_m": 0.25, "jib_stroke_range_m": [0.0, 0.5]}})
        >>> fmap.lowest_frequency_hz(0.5, 0.3, 200.0)                  # eq. 3.22: 3 - 0.5
        2.5
        >>> fmap.lowest_frequency_hz(0.5, 0.3, 200.0, extension_m=1.0)  # eq. 3.23: 2.5 - 0.25 * 1.0
        2.25
        >>> fmap.lowest_frequency_hz(0.5, 0.8, 200.0, extension_m=1.0), fmap.last_clamped  # Y outside [0, 0.5]
        (2.5, True)
        >>> fmap.lowest_frequency_hz([0.5, 2.0], 0.3, 200.0, return_mask=True)  # X = 2 clamped to 1
        (array([2.5, 2. ]), array([False,  True]))
        """
        x, y, m, s, clamped = self._box_inputs((lift_stroke_m, jib_stroke_m, mass_kg, extension_m), out_of_box)
        f = self._full_surface(x.ravel(), y.ravel(), m.ravel(), s.ravel()).reshape(x.shape)
        floored, capped = ~(f > self.f_min_hz), f > self.f_max_hz  # NaN floored: the safe (slow) side
        f = np.where(floored, self.f_min_hz, np.minimum(f, self.f_max_hz))
        if x.ndim == 0:
            f, clamped, floored, capped = float(f), bool(clamped), bool(floored), bool(capped)
        self.last_clamped, self.last_floored, self.last_capped = clamped, floored, capped
        return (f, clamped) if return_mask else f

    def _box_inputs(self, values, out_of_box: str):
        """Broadcast the four inputs to float arrays, check them finite and clamp them to the box.

        Returns ``(x, y, m, s_e, clamped)``, ``clamped`` the bool mask of points outside the validity box: a
        clamped input, or an extension at a (clamped) jib stroke outside the k_E interval (*Validity* in
        :meth:`lowest_frequency_hz`).
        """
        if out_of_box not in ("clamp", "raise"):
            raise ValueError(f"out_of_box must be 'clamp' or 'raise', got {out_of_box!r}")
        arrs = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in values))
        clamped = np.zeros(arrs[0].shape, dtype=bool)
        vals = []
        for name, v in zip(INPUTS, arrs, strict=True):
            if not np.all(np.isfinite(v)):
                raise ValueError(f"{name}: non-finite input (NaN or inf)")
            lo, hi = self.box[name]
            out = (v < lo) | (v > hi)
            if out.any():
                if out_of_box == "raise":
                    bad = float(v[out].flat[0])
                    raise ValueError(f"{name} = {bad!r} outside the validity box [{lo}, {hi}]")
                clamped |= out
                v = np.clip(v, lo, hi)
            vals.append(v)
        y, s = vals[1], vals[3]
        lo, hi = self.ext_y
        off = (s != 0.0) & ~((y >= lo) & (y <= hi))  # extended where the workspace rule allows none
        if off.any():
            if out_of_box == "raise":
                i = int(np.flatnonzero(off.ravel())[0])
                raise ValueError(f"extension_m = {float(s.ravel()[i])!r} at jib_stroke_m = {float(y.ravel()[i])!r}: "
                                 f"outside the validity box (extension allowed only for jib_stroke_m in [{lo}, {hi}])")
            clamped |= off
        return (*vals, clamped)

    def _surface(self, x: np.ndarray, y: np.ndarray, m: np.ndarray) -> np.ndarray:
        """eq. 3.22 on 1-D arrays: ``sum_j p_j(x, y) * sum_k a_kj M_k(m_e)``."""
        px = [None, x] + [None] * max(0, self._deg_x - 1)
        py = [None, y] + [None] * max(0, self._deg_y - 1)
        for i in range(2, self._deg_x + 1):
            px[i] = px[i - 1] * x
        for i in range(2, self._deg_y + 1):
            py[i] = py[i - 1] * y
        me = m + self.m_offset_kg
        mk = [None if e == 0 else _pow(me, e) for e in self.e2]  # eq. 3.19
        f = np.zeros_like(x)
        for j, (ix, iy) in enumerate(self._ij):
            cj = None  # c_j(m) = sum_k a_kj M_k  (eq. 3.22)
            for k, mkv in enumerate(mk):
                akj = self.a[k, j]
                term = akj if mkv is None else akj * mkv
                cj = term if cj is None else cj + term
            if ix:
                cj = cj * px[ix]
            if iy:
                cj = cj * py[iy]
            f += cj
        return f

    def filter_frequency_rad_s(self, lift_stroke_m, jib_stroke_m, mass_kg, extension_m=0.0, *, tuning=0.25, **kw):
        """Adaptive-filter frequency ``omega = tuning * 2 pi f1`` [rad/s] (section 3.2.3).

        ``tuning`` is the fraction of the lowest natural frequency (thesis field tests: 25-30 %).
        Keyword arguments are passed to :meth:`lowest_frequency_hz` (``return_mask`` is not supported).
        """
        if not 0.0 < tuning < 1.0:
            raise ValueError(f"tuning must be in (0, 1), got {tuning!r}")
        kw.pop("return_mask", None)
        return tuning * 2.0 * math.pi * self.lowest_frequency_hz(lift_stroke_m, jib_stroke_m, mass_kg, extension_m, **kw)
