"""Evaluators: what computes the frequencies at one operating point of a sweep.

An evaluator factory (:class:`EvaluatorFactory`) is a picklable module-level callable
``factory(crane_ref, fidelity, n_modes)`` returning an :class:`Evaluator`, ``evaluate(point, reset) -> dict``.
``crane_ref`` is the variant name or absolute path (workers load the crane and build their model themselves:
Exudyn systems are not picklable); ``point`` is a dict with ``point_id, lift_stroke_m, jib_stroke_m,
extension_m, tip_mass_kg`` [-, m, m, m, kg]; ``reset`` is true at the first point of every chunk (the model
must then start from a state that does not depend on earlier chunks, which makes every chunk a deterministic
function of the grid). The result dict has ``frequencies_hz`` (ascending, >= 1 value) and optionally
``damping_ratios``, ``mode_label``, ``mode_shape`` (a short real vector of mode 1, e.g. tip and cylinder
displacements, for the MAC) and ``solver_path``. An exception marks the point ``failed`` with its message.

Evaluator strings
-----------------
A spec names its evaluator by a registry name (:data:`EVALUATORS`: ``"exudyn"``, ``"analytic"``) or
``"package.module:factory"``. Strings of factories that moved (:data:`MOVED_EVALUATORS`, e.g. the flat
layout's ``freqmap.calibrate:make_calibration_evaluator``) resolve to the new location. The grid hash
(:func:`freqmap.sweep.store.grid_hash`) covers the string as written in the spec, so an old spec keeps
resuming its own interrupted run.
"""

from __future__ import annotations

import dataclasses
import importlib
import inspect
import time
from collections.abc import Callable, Mapping, Sequence
from typing import Any, Protocol

import numpy as np

from freqmap.errors import FreqmapError, ValidationError
from freqmap.model import CraneModel, Fidelity, OperatingPoint, linearize_model
from freqmap.sweep.spatial_evaluator import SpatialEvaluator
from freqmap.variants import load_crane

__all__ = [
    "EVALUATORS",
    "EXUDYN_EXTRA_MODES",
    "MOVED_EVALUATORS",
    "Evaluator",
    "EvaluatorFactory",
    "ExudynEvaluator",
    "ModalResult",
    "boom_end_shape",
    "check_evaluator",
    "check_result",
    "linearization_to_dict",
    "analytic_lateral_hz",
    "make_analytic_evaluator",
    "make_exudyn_evaluator",
    "resolve_factory",
]

#: Registry names of the shipped evaluators -> ``module:factory``.
EVALUATORS = {
    "analytic": "freqmap.sweep:make_analytic_evaluator",
    "exudyn": "freqmap.sweep:make_exudyn_evaluator",
}
#: Evaluator strings of factories that moved -> where they live now (old pipeline files keep working).
MOVED_EVALUATORS = {
    "freqmap.sweep.run:make_analytic_evaluator": EVALUATORS["analytic"],
    "freqmap.sweep.run:make_exudyn_evaluator": EVALUATORS["exudyn"],
    "freqmap.calibrate:make_calibration_evaluator": "freqmap.calibration:make_calibration_evaluator",
    "freqmap.calibration.calibrate:make_calibration_evaluator": "freqmap.calibration:make_calibration_evaluator",
}
#: Modes requested beyond ``n_modes`` so that n_modes structural ones remain after dropping spurious modes.
EXUDYN_EXTRA_MODES = 4
_SHAPE_GROUPS = ("lift_boom", "jib_boom", "extension")


class Evaluator(Protocol):
    """What a sweep calls at every point (see the module docstring for the point and result dicts)."""

    def __call__(self, point: Mapping[str, Any], reset: bool = False) -> dict[str, Any]:
        """Frequencies [Hz] and mode data at ``point``; ``reset`` at the first point of a chunk."""
        ...


class EvaluatorFactory(Protocol):
    """What an evaluator string names: builds one :class:`Evaluator` per worker."""

    def __call__(self, crane_ref: str, fidelity: Mapping[str, Any], n_modes: int) -> Evaluator:
        """The evaluator of variant ``crane_ref`` with the spec's ``model.fidelity`` and ``n_modes``."""
        ...


class ModalResult(Protocol):
    """The fields of ``freqmap.model``'s linearisation result that the Exudyn evaluator reads."""

    f1_hz: float
    frequencies_hz: Sequence[float]
    damping_ratios: Sequence[float]
    mode_label: str
    mode_index: int
    mode_kinds: Sequence[str]
    mode_shapes: np.ndarray
    diagnostics: Mapping[str, Any]


# ------------------------------------------------------------------------------------------ analytic
_ANALYTIC_KEYS = {"k0_n_m": 1.0e5, "modal_mass_kg": 215.0, "extension_drop_per_m": 0.04, "delay_s": 0.0,
                  "fail_point_ids": [], "fail_above_lift_stroke_m": None, "mode_switch_point_ids": [],
                  "dimension": "planar", "slew_angle_deg": 0.0, "k_slew_n_m_rad": 9.5e5, "yaw_inertia_kg_m2": 2.0e4,
                  "lateral_mode_switch_point_ids": []}


def analytic_lateral_hz(x, y, s, m, params: Mapping[str, float], xr, yr):
    """Rigid-boom slew mode of the analytic evaluator: ``sqrt(k_slew / (J_0 + (M + m) r^2)) / 2 pi`` [Hz].

    The reach r = 3 + 2 X_n + 1.5 Y_n + s_E [m] grows with the normalised strokes and the extension; k_slew
    [N m/rad] is softest at mid stroke (psi = 0) and stiffer by (1 + 0.5 (psi / 80 deg)^2) towards the ends.
    """
    xn = (np.asarray(x) - xr[0]) / max(xr[1] - xr[0], 1e-9)
    yn = (np.asarray(y) - yr[0]) / max(yr[1] - yr[0], 1e-9)
    r = 3.0 + 2.0 * xn + 1.5 * yn + np.asarray(s)
    k = params["k_slew_n_m_rad"] * (1.0 + 0.5 * (params["slew_angle_deg"] / 80.0) ** 2)
    return np.sqrt(k / (params["yaw_inertia_kg_m2"] + (params["modal_mass_kg"] + np.asarray(m)) * r**2)) / (2 * np.pi)


def _analytic_f1(x, y, s, m, params: Mapping[str, float], xr, yr):
    """1-DOF f = sqrt(k(X, Y) / (M + m)) / 2 pi [Hz], k falling with X and rising with Y; eq. 3.23-like s_E."""
    xn = (np.asarray(x) - xr[0]) / max(xr[1] - xr[0], 1e-9)
    yn = (np.asarray(y) - yr[0]) / max(yr[1] - yr[0], 1e-9)
    k = params["k0_n_m"] * (1.0 - 0.35 * xn + 0.10 * xn**2) * (1.0 + 0.45 * yn - 0.15 * xn * yn)
    f = np.sqrt(k / (params["modal_mass_kg"] + np.asarray(m))) / (2 * np.pi)
    return f * (1.0 - params["extension_drop_per_m"] * np.asarray(s))


def make_analytic_evaluator(crane_ref: str, fidelity: Mapping[str, Any], n_modes: int) -> Evaluator:
    """Cheap analytic evaluator (1-DOF spring-mass, for tests and benchmarks).

    Parameters
    ----------
    crane_ref : str
        Crane name or path (the stroke ranges [m] normalise X and Y).
    fidelity : mapping
        Optional keys: ``k0_n_m`` [N/m] stiffness scale, ``modal_mass_kg`` [kg] crane modal mass at the tip,
        ``extension_drop_per_m`` [1/m], ``delay_s`` [s] sleep per point (to slow a sweep down),
        ``fail_point_ids`` (raise for these ids), ``fail_above_lift_stroke_m`` [m] (raise above),
        ``mode_switch_point_ids`` (return an orthogonal mode shape there, to test mode tracking);
        ``dimension = "3d"`` adds the ``"lateral"`` family of :func:`analytic_lateral_hz` (keys
        ``slew_angle_deg`` [deg], ``k_slew_n_m_rad`` [N m/rad], ``yaw_inertia_kg_m2`` [kg m^2];
        ``lateral_mode_switch_point_ids`` gives an orthogonal lateral shape there).
    n_modes : int
        Number of frequencies returned (higher modes are fixed multiples of f1).

    Raises
    ------
    ValidationError
        For an unknown ``fidelity`` key.
    """
    unknown = set(fidelity) - set(_ANALYTIC_KEYS)
    if unknown:
        raise ValidationError(f"model.fidelity: unknown key(s) {sorted(unknown)} for the analytic evaluator; "
                              f"allowed: {sorted(_ANALYTIC_KEYS)}")
    p = {**_ANALYTIC_KEYS, **fidelity}
    crane = load_crane(crane_ref)
    xr, yr = crane.lift_cylinder.stroke_range_m, crane.jib_cylinder.stroke_range_m
    fail_ids = {int(i) for i in p["fail_point_ids"]}
    switch_ids = {int(i) for i in p["mode_switch_point_ids"]}
    lat_switch_ids = {int(i) for i in p["lateral_mode_switch_point_ids"]}
    ratios = 1.0 + 1.7 * np.arange(n_modes)

    def evaluate(point: Mapping[str, Any], reset: bool = False) -> dict:
        if p["delay_s"]:
            time.sleep(float(p["delay_s"]))
        pid = int(point["point_id"])
        x, y = point["lift_stroke_m"], point["jib_stroke_m"]
        if pid in fail_ids or (p["fail_above_lift_stroke_m"] is not None and x > p["fail_above_lift_stroke_m"]):
            raise RuntimeError(f"analytic evaluator: forced failure at point {pid}")
        f1 = float(_analytic_f1(x, y, point["extension_m"], point["tip_mass_kg"], p, xr, yr))
        shape = [1.0, 0.3 + 0.2 * x, 0.1 - 0.1 * y] if pid not in switch_ids else [-0.3 - 0.2 * x, 1.0, 0.0]
        out = {"frequencies_hz": (f1 * ratios).tolist(), "damping_ratios": (0.02 + 0.01 * np.arange(n_modes)).tolist(),
               "mode_label": "lift-cylinder/tip bounce" if pid not in switch_ids else "lift-boom/jib sway",
               "mode_shape": shape, "solver_path": "analytic"}
        if p["dimension"] == "3d":
            f_lat = float(analytic_lateral_hz(x, y, point["extension_m"], point["tip_mass_kg"], p, xr, yr))
            out["lateral"] = {"frequencies_hz": (f_lat * (1.0 + 2.1 * np.arange(n_modes))).tolist(),
                              "mode_label": "lateral slew drive",
                              "mode_shape": [0.2, 0.5 + 0.1 * x, 1.0] if pid not in lat_switch_ids else [1.0, 0.0, -0.2],
                              "slew_share": 0.8}
        return out

    return evaluate


# -------------------------------------------------------------------------------------------- Exudyn
class ExudynEvaluator:
    """Evaluator on the Exudyn model of :mod:`freqmap.model` (one model per worker, re-posed per point).

    Every static solve starts from the commanded pose, so a point's numbers do not depend on the points
    before it (re-pose == fresh build, bit for bit). At ``reset`` (first point of a chunk) the model is reset
    (``CraneModel.reset()``), so resumed and uninterrupted sweeps agree.

    Parameters
    ----------
    crane_ref : str
        Crane name or path.
    fidelity : mapping
        ``freqmap.model.Fidelity`` fields, plus the evaluator option ``damped`` (default true: damping ratios
        from the complex eigenproblem, about half of the per-point cost; false writes zeros).
    n_modes : int
        Structural modes returned.

    Raises
    ------
    ValidationError
        For an unknown ``fidelity`` key or a non-boolean ``damped``.
    """

    def __init__(self, crane_ref: str, fidelity: Mapping[str, Any], n_modes: int) -> None:
        fidelity = dict(fidelity)
        damped = fidelity.pop("damped", True)
        if not isinstance(damped, bool):
            raise ValidationError(f"model.fidelity.damped = {damped!r}: expected true or false")
        try:
            fid = Fidelity(**fidelity)
        except TypeError as exc:
            allowed = [f.name for f in dataclasses.fields(Fidelity)] + ["damped"]
            raise ValidationError(f"model.fidelity = {dict(fidelity)!r}: {exc}; allowed keys are {allowed}") from None
        self.n_modes = n_modes
        self.damped = damped
        self.model = CraneModel(load_crane(crane_ref), fid)
        self.fresh = True  # a new model needs no reset

    def __call__(self, point: Mapping[str, Any], reset: bool = False) -> dict[str, Any]:
        """Structural frequencies [Hz], damping ratios [-], mode label and MAC vector at ``point``."""
        if reset and not self.fresh:
            self.model.reset()
        self.fresh = False
        self.model.set_point(OperatingPoint(point["lift_stroke_m"], point["jib_stroke_m"], point["extension_m"],
                                            point["tip_mass_kg"]))
        # damping ratios of the structural modes kept (the extra ones only make sure n_modes remain)
        r = linearize_model(self.model, n_modes=self.n_modes + EXUDYN_EXTRA_MODES, damped=self.damped,
                            n_damped=self.n_modes)
        out = linearization_to_dict(r)
        out["mode_shape"] = boom_end_shape(self.model, r)
        out["frequencies_hz"] = out["frequencies_hz"][:self.n_modes]
        out["damping_ratios"] = out["damping_ratios"][:self.n_modes]
        return out


def make_exudyn_evaluator(crane_ref: str, fidelity: Mapping[str, Any], n_modes: int) -> Evaluator:
    """Factory of the ``"exudyn"`` registry entry: :class:`ExudynEvaluator` (planar), or
    :class:`freqmap.sweep.spatial_evaluator.SpatialEvaluator` when ``fidelity["dimension"]`` is ``"3d"``
    (a spec's ``model.dimension = "3d"``)."""
    dim = fidelity.get("dimension", "planar")
    if dim == "3d":
        return SpatialEvaluator(crane_ref, fidelity, n_modes)
    if dim != "planar":
        raise ValidationError(f"model.dimension = {dim!r}: allowed values are ['3d', 'planar']")
    return ExudynEvaluator(crane_ref, {k: v for k, v in fidelity.items() if k != "dimension"}, n_modes)


def boom_end_shape(model: CraneModel, r: ModalResult) -> list[float] | None:
    """Small mode-1 vector for the MAC: (x, y) displacement [m] of the last beam node of lift boom, jib, extension.

    The extension's last node is the tip J5. Taken from the mass-normalised f1 mode shape in the ODE2 coordinates
    (ANCF cable nodes: 4 coordinates, position first); independent of the mesh size. None if a group is missing.
    """
    try:
        phi = np.asarray(r.mode_shapes)[:, int(r.mode_index)]
        groups = model.coordinate_groups()
        return [float(v) for g in _SHAPE_GROUPS for v in phi[np.asarray(groups[g])[-4:-2]]]
    except (KeyError, IndexError, TypeError):
        return None


def linearization_to_dict(r: ModalResult) -> dict[str, Any]:
    """The evaluator result dict of a linearisation: only the *structural* modes (rigid-body and spurious dropped).

    Raises
    ------
    FreqmapError
        If the model's f1 is not the lowest structural frequency (a bookkeeping error, never silently fitted).
    """
    freqs, damp, kinds = list(r.frequencies_hz), list(r.damping_ratios), list(r.mode_kinds)
    if len(kinds) == len(freqs):
        keep = [i for i, k in enumerate(kinds) if k == "structural"]
        freqs = [freqs[i] for i in keep]
        if len(damp) == len(kinds):
            damp = [damp[i] for i in keep]
    f1 = float(r.f1_hz)
    if not freqs or abs(float(freqs[0]) - f1) > 1e-9 * abs(f1):
        raise FreqmapError(f"evaluator: f1_hz = {f1} is not the lowest structural frequency {freqs[:3]}")
    solver = r.diagnostics.get("static_path")
    return {"frequencies_hz": [float(v) for v in freqs],
            "damping_ratios": [float(v) for v in damp],
            "mode_label": str(r.mode_label),
            "mode_shape": None,
            "solver_path": None if solver is None else str(solver)}


# ---------------------------------------------------------------------------------------- resolution
def resolve_factory(evaluator: str) -> EvaluatorFactory:
    """Import the evaluator factory named by a registry name or ``'package.module:factory'``.

    Strings in :data:`MOVED_EVALUATORS` resolve to the factory's new location.

    Raises
    ------
    ValidationError
        If the module or the factory cannot be imported; the message lists the registry names.
    """
    target = EVALUATORS.get(evaluator, evaluator)
    target = MOVED_EVALUATORS.get(target, target)
    mod, _, attr = target.partition(":")
    try:
        factory: Callable = getattr(importlib.import_module(mod), attr)
    except (ImportError, AttributeError) as exc:
        raise ValidationError(f"evaluator {evaluator!r}: cannot import {target} ({exc}); allowed values are "
                              f"{sorted(EVALUATORS)} or 'package.module:factory'") from exc
    return factory


def check_evaluator(evaluator: str) -> EvaluatorFactory:
    """The factory of an evaluator string, refused unless it can be called as an :class:`EvaluatorFactory`.

    Run before a sweep starts: a string naming any importable callable (``"math:sqrt"``) would otherwise
    fail in every worker. The factory must be callable as ``factory(crane_ref, fidelity, n_modes)``; what it
    returns is checked by the worker at its first point (:func:`check_result`).

    Raises
    ------
    ValidationError
        If the factory cannot be imported, is not callable, or does not take ``(crane_ref, fidelity, n_modes)``.
    """
    factory = resolve_factory(evaluator)
    what = (f"evaluator {evaluator!r}: {getattr(factory, '__module__', '?')}.{getattr(factory, '__qualname__', '?')} "
            "is not an evaluator factory")
    if not callable(factory):
        raise ValidationError(f"{what} (not callable)")
    try:
        sig = inspect.signature(factory)
    except (TypeError, ValueError):  # a builtin without a signature: cannot be a factory we can check
        raise ValidationError(f"{what} (no inspectable signature; expected factory(crane_ref, fidelity, n_modes))"
                              ) from None
    try:
        sig.bind("crane", {}, 1)
    except TypeError as exc:
        raise ValidationError(f"{what}: it cannot be called as factory(crane_ref, fidelity, n_modes) ({exc}); "
                              f"allowed values are {sorted(EVALUATORS)} or 'package.module:factory'") from None
    return factory


def check_result(evaluator: str, result: Any, families: Sequence[str] = ("vertical",)) -> None:
    """Refuse an evaluator result that is not what :class:`Evaluator` promises (checked at a worker's first point).

    Raises
    ------
    ValidationError
        If ``result`` is not a mapping with a non-empty ``frequencies_hz`` sequence of numbers [Hz], or (with
        the ``"lateral"`` family) has no ``"lateral"`` mapping with such a sequence.
    """
    if "lateral" in families:
        lat = result.get("lateral") if isinstance(result, Mapping) else None
        if not isinstance(lat, Mapping):
            raise ValidationError(f"evaluator {evaluator!r} returned no 'lateral' family, which a 3D sweep "
                                  "(model.dimension = '3d') needs: is it a 3D evaluator?")
        check_result(evaluator, lat)
    fr = result.get("frequencies_hz") if isinstance(result, Mapping) else None
    ok = isinstance(fr, Sequence | np.ndarray) and not isinstance(fr, str | bytes) and len(fr) > 0
    if ok:
        try:
            [float(v) for v in fr]  # noqa: B018 - numbers only (NaN is a point failure, not a protocol breach)
        except (TypeError, ValueError):
            ok = False
    if not ok:
        raise ValidationError(f"evaluator {evaluator!r} returned {type(result).__name__} {str(result)[:80]!r}: not an "
                              "evaluator result (a mapping with a non-empty 'frequencies_hz' list [Hz])")
