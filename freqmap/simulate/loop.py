"""One controller in the loop with the crane in time, and the coefficient file the adaptive ones run on.

Per controller sample k (time t_k = k h): the sensors are read from the model (lift and jib strokes, the
lift cylinder's chamber pressures; the extension is the pose's), the controller computes the valve
commands from the joystick at t_k, and the model integrates [t_k, t_k+1) with those commands held
(zero-order hold, as a machine controller's analogue outputs). The recorded row k is the state at t_k
with the commands computed from it.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd

from freqmap.errors import ValidationError
from freqmap.fit import coeffs_from_fit, fit_surface, load_coeffs, read_eigendata, sha256_file, validity_rule
from freqmap.model import CraneModel, DynamicCrane, OperatingPoint, linearize_model
from freqmap.model.dynamic.crane import SAMPLE_FIELDS
from freqmap.runtime import FrequencyMap, same_crane
from freqmap.simulate.controllers import ControllerSpec, make_stepper
from freqmap.simulate.cycle import Operator
from freqmap.simulate.scenario import Scenario
from freqmap.sweep import load_spec
from freqmap.variants import CraneVariant

__all__ = ["RECORD_FIELDS", "f1_at_stop_hz", "resolve_map", "simulate_controller"]

#: Columns of one controller's time series (SI units in the names).
#: ``cycle_phase``: the operator's waypoint index (0, 1, ...; :data:`freqmap.simulate.cycle.DONE` once the end
#: criterion held; NaN without a cycle).
RECORD_FIELDS = ("time_s", "joystick_lift_v", "joystick_jib_v", "lift_valve_v", "jib_valve_v", "damping_v",
                 "tip_mass_estimate_kg", "f1_map_hz", "cycle_phase", *SAMPLE_FIELDS[1:])
_N_CTRL = 9  # RECORD_FIELDS before the model's sample


def _crane_rows(table: pd.DataFrame, crane: CraneVariant) -> tuple[pd.DataFrame, str]:
    """Rows of the variant: its own name, else the reference crane it was calibrated to, else its prior."""
    if "crane" not in table.columns:
        return table, crane.name
    names = set(table["crane"].astype(str))
    for n in (crane.name, (crane.calibration or {}).get("reference_crane"), crane.name.removesuffix("-calibrated")):
        if n in names:
            return table[table["crane"].astype(str) == n], n
    raise ValidationError(f"map.eigendata holds cranes {sorted(names)}, none of them is {crane.name!r} or the "
                          "crane it was calibrated to")


def resolve_map(scn: Scenario, crane: CraneVariant) -> tuple[dict | None, dict]:
    """The coefficient-file dict of ``scn.map_source`` (None without one) and where it came from.

    ``eigendata`` is fitted in memory with the options of ``freqmap fit`` (the extension rule of the
    variant); ``pipeline`` is the pipeline's ``<out_dir>/coeffs.json`` (``freqmap run`` writes it).

    Raises
    ------
    ValidationError
        The map is missing, or belongs to another crane than the scenario's variant.
    """
    src = scn.map_source
    if src is None:
        return None, {"kind": None}
    if src.kind == "eigendata":
        table, ref = _crane_rows(read_eigendata(src.path), crane)
        rule = validity_rule(table, crane)
        fit = fit_surface(table, crane=ref if "crane" in table.columns else None,
                          extension_jib_stroke_range_m=rule.extension_jib_stroke_range_m,
                          extension_range_m=rule.extension_range_m)
        d = coeffs_from_fit(fit, source_sha256=sha256_file(src.path), source_name=Path(src.path).name)
        d["provenance"]["created_utc"] = None  # the in-memory fit is a function of the file: no clock in it
        info = {"kind": "eigendata (fitted in memory, as freqmap fit)", "path": src.path, "rows_crane": ref}
    else:
        path = Path(src.path) if src.kind == "coefficient_file" else Path(load_spec(src.path).out_dir) / "coeffs.json"
        if not path.is_file():
            raise ValidationError(f"{path}: no coefficient file; run `freqmap run {src.path}` first (or give "
                                  "map.coefficient_file or map.eigendata)")
        d = load_coeffs(path)
        info = {"kind": src.kind, "path": str(path)}
    if not same_crane(d["crane"], crane.name):
        raise ValidationError(f"{scn.path}: field 'map': the coefficient file is for crane {d['crane']!r}, the "
                              f"scenario simulates {crane.name!r}; the map must belong to the simulated variant")
    info["crane"] = d["crane"]
    info["source_sha256"] = d["provenance"].get("source_sha256")
    return d, info


def f1_at_stop_hz(crane: CraneVariant, scn: Scenario, cols: dict[str, np.ndarray]) -> float:
    """f1 [Hz] of the linearised model (the same build) at the strokes of the run's last sample."""
    clip = lambda x, cyl: min(max(float(x), 0.0), cyl.stroke_max_m)  # noqa: E731 - an end stop's mm of contact
    mass = float(cols["tip_mass_kg"][-1]) if "tip_mass_kg" in cols else scn.point.tip_mass_kg
    p = OperatingPoint(clip(cols["lift_stroke_m"][-1], crane.lift_cylinder),
                       clip(cols["jib_stroke_m"][-1], crane.jib_cylinder), scn.point.extension_m, mass)
    return float(linearize_model(CraneModel(crane, point=p), n_modes=1).f1_hz)


def simulate_controller(scn: Scenario, spec: ControllerSpec, coeffs: dict | None) -> dict[str, np.ndarray]:
    """Run ``spec`` over the scenario's command; the time series as arrays named by :data:`RECORD_FIELDS`,
    plus ``f1_model_hz`` (a 1-element array: :func:`f1_at_stop_hz`).

    Raises
    ------
    SolverError
        The time integration failed.
    KeyboardInterrupt
        Ctrl-C (from the model's interval or between samples).
    """
    crane = scn.crane()
    fmap = FrequencyMap.from_dict(coeffs) if coeffs is not None else None
    h = scn.sample_time_s
    stepper = make_stepper(spec, crane, h, fmap, scn.settings)
    dyn = DynamicCrane(crane, scn.point, integration=scn.integration)
    n = int(round(scn.duration_s / h))
    t = np.arange(n + 1) * h
    lift_cmd, jib_cmd = scn.command.sample(t)
    rec = np.empty((n + 1, len(RECORD_FIELDS)))
    ext = scn.point.extension_m
    op = None if scn.cycle is None else Operator(scn.cycle, crane, h, scn.point.tip_mass_kg, ext)
    i_mass = SAMPLE_FIELDS.index("tip_mass_kg")
    end = n
    f1_seen = math.nan
    full_scale = float(crane.valves.command_range_v[1])
    level = scn.cycle.max_joystick_v if scn.cycle is not None else 0.0
    for k in range(n + 1):
        s = dyn.sample()
        if op is None:
            lj, jj, phase = float(lift_cmd[k]), float(jib_cmd[k]), math.nan
        else:
            delay = spec.delay_s(f1_seen, level, full_scale, scn.settings.zeta)
            lj, jj = op.step(float(t[k]), s[1], s[2], s[7], s[8], delay)
            phase = float(op.index)
            if op.mass_kg != s[i_mass]:
                dyn.set_tip_mass_kg(op.mass_kg)  # a payload event: grab or release
        m_true = None if scn.settings.estimate_mass else s[i_mass]
        out = stepper.step(lj, jj, s[1], s[2], ext, s[3], s[4], m_true)
        f1_seen = out[4]
        rec[k, :_N_CTRL] = (t[k], lj, jj, *out, phase)
        rec[k, _N_CTRL:] = s[1:]
        if op is not None and op.done_s is not None and t[k] >= op.done_s + scn.cycle.tail_s - 1e-9:
            end = k  # the cycle is done and its tail recorded
            break
        if k < n:
            dyn.set_valve_commands_v(out[0], out[1])
            dyn.advance(h)
    cols = {name: rec[: end + 1, i].copy() for i, name in enumerate(RECORD_FIELDS)}
    if not math.isfinite(float(cols["tip_y_m"][-1])):
        raise ValidationError(f"controller {spec.name}: the simulation produced non-finite values")  # pragma: no cover
    cols["f1_model_hz"] = np.array([f1_at_stop_hz(crane, scn, cols)])
    return cols
