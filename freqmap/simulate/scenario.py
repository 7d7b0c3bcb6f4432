"""Scenario files of ``freqmap simulate`` (TOML): crane, pose, tip mass, command profile, duration, controllers.

Validated like every other input file: unknown keys are refused, every number is range-checked, and an
error names the file, the field, the value and the allowed range (:class:`freqmap.errors.ValidationError`).
Paths in a scenario are relative to the scenario file's folder. Example (``pipelines/scenarios/step_stop.toml``)::

    scenario_version = "1.0"
    pipeline = "../tj71f72.toml"          # or crane = "tj71f72-calibrated"
    duration_s = 6.0
    sample_time_s = 0.01
    controllers = ["raw", "ramp0.4", "ramp0.8", "af25", "af25+sa1"]
    [pose]
    lift_stroke_m = 0.25
    jib_stroke_m = 0.40
    tip_mass_kg = 400.0
    [command]
    profile = "step"                      # "step", "piecewise" or "log"
    level_v = 8.0
    start_s = 0.5
    hold_s = 1.5
    [map]
    eigendata = "../../data/reference/thesis_appendix_a.csv"   # or coefficient_file = ..., or from_pipeline = true

Sample time: default :data:`DEFAULT_SAMPLE_TIME_S` = 10 ms, the cycle of a typical mobile-machine controller
(100 Hz CAN/controller loops); it must be a whole number of integration steps, and with the payload
estimator at most :data:`ESTIMATOR_MAX_SAMPLE_TIME_S` (the Controller's default estimator, "motion": its 2 Hz
stroke differentiators need 2 pi 2 Hz h <= 0.5, 39.8 ms; :func:`freqmap.runtime.payload_motion.estimator_max_sample_time_s`).
"""

from __future__ import annotations

import math
import re
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from freqmap._checks import check_file_size, check_finite_tree, check_known_keys, check_range
from freqmap.errors import ValidationError, where
from freqmap.model import OperatingPoint, TimeIntegration
from freqmap.paths import PIPELINES_DIR
from freqmap.runtime.payload_motion import estimator_max_sample_time_s
from freqmap.simulate.controllers import ControllerSpec, parse_controller
from freqmap.simulate.cycle import CycleSpec, parse_cycle
from freqmap.sweep import load_spec, resolve_crane_ref
from freqmap.variants import CraneVariant, load_crane

__all__ = [
    "DEFAULT_CONTROLLERS",
    "DEFAULT_SAMPLE_TIME_S",
    "DURATION_RANGE_S",
    "ESTIMATOR_MAX_SAMPLE_TIME_S",
    "MAX_SIMULATED_S",
    "SCENARIO_VERSION",
    "CommandProfile",
    "ControllerSettings",
    "MapSource",
    "Scenario",
    "available_scenarios",
    "load_scenario",
    "parse_scenario",
    "scenario_path",
    "shipped_scenarios",
]

SCENARIO_VERSION = "1.0"
#: 10 ms: the cycle of a typical mobile-machine controller; 5 integration steps of 2 ms.
DEFAULT_SAMPLE_TIME_S = 0.01
#: Allowed controller sample time [s]: 1 ms .. 50 ms (at least 4 samples per period of a 5 Hz mode).
SAMPLE_TIME_RANGE_S = (1e-3, 0.05)
#: Longest sample time the payload estimator runs at [s]: the Controller's default ("motion", 2 Hz: 39.8 ms),
#: the estimator simulate's controllers use.
ESTIMATOR_MAX_SAMPLE_TIME_S = estimator_max_sample_time_s("motion")
#: Allowed duration of one run [s].
DURATION_RANGE_S = (0.1, 600.0)
#: Largest total simulated time of a scenario (duration x controllers) [s]: about 10 min of one core at 5x
#: real time; beyond that the run is refused before anything is built.
MAX_SIMULATED_S = 3000.0
DEFAULT_CONTROLLERS = ("raw", "ramp0.4", "ramp0.8", "af20", "af25", "af30", "af20+sa1", "af20+sa2",
                       "af25+sa1", "af25+sa2", "af30+sa1", "af30+sa2")
_NAME = re.compile(r"[a-z0-9][a-z0-9_.-]{0,63}")
_TOP = ("scenario_version", "name", "crane", "pipeline", "duration_s", "sample_time_s", "controllers", "baseline",
        "pose", "command", "map", "controller", "integration")
_POSE = ("lift_stroke_m", "jib_stroke_m", "extension_m", "tip_mass_kg")
_COMMAND = {"step": ("profile", "channel", "level_v", "start_s", "hold_s"),
            "piecewise": ("profile", "time_s", "lift_v", "jib_v"),
            "log": ("profile", "path", "time_offset_s")}
_MAP = ("coefficient_file", "eigendata", "from_pipeline")
_CONTROLLER = ("zeta", "damping_full_scale_v", "damping_cutoff_hz", "efficiency", "estimate_mass")
_INTEGRATION = ("step_s", "spectral_radius")
_JOYSTICK_RANGE_V = (-10.0, 10.0)


@dataclass(frozen=True)
class CommandProfile:
    """Joystick commands [V] as a piecewise-linear function of time (a repeated time is a jump).

    ``time_s`` non-decreasing breakpoints; before the first and after the last the end values hold.
    """

    kind: str
    time_s: tuple[float, ...]
    lift_v: tuple[float, ...]
    jib_v: tuple[float, ...]
    source: str = ""

    def sample(self, t_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Lift and jib joystick [V] at the times ``t_s`` [s] (right-continuous at a jump)."""
        return _piecewise(t_s, self.time_s, self.lift_v), _piecewise(t_s, self.time_s, self.jib_v)


def _piecewise(t: np.ndarray, xp: tuple[float, ...], fp: tuple[float, ...]) -> np.ndarray:
    x, f = np.asarray(xp, dtype=float), np.asarray(fp, dtype=float)
    t = np.asarray(t, dtype=float)
    i = np.clip(np.searchsorted(x, t, side="right") - 1, 0, len(x) - 1)
    j = np.minimum(i + 1, len(x) - 1)
    dx = x[j] - x[i]
    w = np.where(dx > 0.0, (t - x[i]) / np.where(dx > 0.0, dx, 1.0), 0.0)
    return np.where(t < x[0], f[0], f[i] + np.clip(w, 0.0, 1.0) * (f[j] - f[i]))


@dataclass(frozen=True)
class MapSource:
    """Where the coefficient file comes from: ``kind`` in coefficient_file, eigendata (fitted in memory), pipeline."""

    kind: str
    path: str


@dataclass(frozen=True)
class ControllerSettings:
    """Options of :class:`freqmap.runtime.Controller` for the adaptive controllers (None: the runtime default)."""

    zeta: float = 0.95
    damping_full_scale_v: float | None = None
    damping_cutoff_hz: float | None = None
    efficiency: float | None = None
    estimate_mass: bool = True


@dataclass(frozen=True)
class Scenario:
    """A validated scenario (:func:`parse_scenario`)."""

    name: str
    crane_ref: str
    crane_name: str
    point: OperatingPoint
    command: CommandProfile
    duration_s: float
    sample_time_s: float
    controllers: tuple[ControllerSpec, ...]
    map_source: MapSource | None
    baseline: str = "ramp0.4"
    settings: ControllerSettings = field(default_factory=ControllerSettings)
    integration: TimeIntegration = field(default_factory=TimeIntegration)
    path: str = "<scenario>"
    #: The operator of a loading cycle (``[command] profile = "cycle"``, :mod:`freqmap.simulate.cycle`), else None.
    cycle: CycleSpec | None = None

    def crane(self) -> CraneVariant:
        """The variant (loaded again: a scenario is plain data that crosses process boundaries)."""
        return load_crane(self.crane_ref)

    def with_controllers(self, names: list[str]) -> Scenario:
        """Copy running ``names`` (checked like the file's list) instead of the file's controllers."""
        specs = _parse_controllers(names, "--controllers", self.map_source is not None, self.sample_time_s,
                                   self.settings)
        return replace(self, controllers=specs)

    def with_duration(self, duration_s: float) -> Scenario:
        """Copy with another duration [s] (checked against the command's stop)."""
        d = _range(duration_s, "duration_s", *DURATION_RANGE_S, "s", "the duration")
        if self.cycle is None:
            _check_stop(self.command, d, self.sample_time_s, "duration_s")
        return replace(self, duration_s=d)


# ------------------------------------------------------------------------------------------ scalars
def _number(v: Any, at: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(float(v)):
        raise ValidationError(f"{at} = {v!r}: expected a finite number")
    return float(v)


def _range(v: Any, at: str, lo: float, hi: float, unit: str = "", why: str = "") -> float:
    _number(v, at)  # bools and non-numbers refused with this module's message first
    return check_range(at, v, lo, hi, unit, why)


def _table(doc: Mapping[str, Any], key: str, allowed: tuple[str, ...], origin: str) -> dict[str, Any]:
    sec = doc.get(key, {})
    if not isinstance(sec, Mapping):
        raise ValidationError(f"{where(origin, key)}: expected a table [{key}]")
    check_known_keys(sec, allowed, origin, key + ".")
    return dict(sec)


def _path(raw: Any, at: str, base: Path) -> Path:
    if not isinstance(raw, str) or not raw.strip():
        raise ValidationError(f"{at} = {raw!r}: expected a path string")
    p = Path(raw)
    p = p if p.is_absolute() else base / p
    if not p.is_file():
        raise ValidationError(f"{at} = {raw!r}: file {p} does not exist")
    return p


# ------------------------------------------------------------------------------------------ sections
def _parse_pose(sec: Mapping[str, Any], crane: CraneVariant, origin: str) -> OperatingPoint:
    for k in ("lift_stroke_m", "jib_stroke_m", "tip_mass_kg"):
        if k not in sec:
            raise ValidationError(f"{where(origin, 'pose.' + k)}: missing (the pose needs {list(_POSE)})")
    ranges = {"lift_stroke_m": crane.lift_cylinder.stroke_range_m, "jib_stroke_m": crane.jib_cylinder.stroke_range_m,
              "extension_m": crane.extension.extension_range_m, "tip_mass_kg": crane.tip.tip_mass_range_kg}
    units = {"tip_mass_kg": "kg"}
    vals = {k: _range(sec.get(k, 0.0), where(origin, "pose." + k), *map(float, ranges[k]), units.get(k, "m"),
                      f"crane {crane.name}'s range") for k in _POSE}
    return OperatingPoint(vals["lift_stroke_m"], vals["jib_stroke_m"], vals["extension_m"], vals["tip_mass_kg"])


def _series(raw: Any, at: str, lo: float, hi: float, unit: str) -> tuple[float, ...]:
    if not isinstance(raw, list) or not raw:
        raise ValidationError(f"{at} = {raw!r}: expected a non-empty list of numbers")
    return tuple(_range(v, f"{at}[{i}]", lo, hi, unit) for i, v in enumerate(raw))


def _parse_command(sec: Mapping[str, Any], origin: str, base: Path) -> CommandProfile:
    kind = sec.get("profile")
    if kind not in _COMMAND:
        raise ValidationError(f"{where(origin, 'command.profile')} = {kind!r}: expected one of "
                              f"{[*_COMMAND, 'cycle']}")
    for k in sec:
        if k not in _COMMAND[kind]:
            raise ValidationError(f"{where(origin, 'command.' + k)}: unknown key for profile {kind!r}; allowed keys "
                                  f"are {list(_COMMAND[kind])}")
    at = lambda k: where(origin, "command." + k)  # noqa: E731
    lo, hi = _JOYSTICK_RANGE_V
    if kind == "step":
        ch = sec.get("channel", "lift")
        if ch not in ("lift", "jib"):
            raise ValidationError(f"{at('channel')} = {ch!r}: expected 'lift' or 'jib'")
        level = _range(sec.get("level_v", 8.0), at("level_v"), lo, hi, "V", "the valve's command range")
        start = _range(sec.get("start_s", 0.5), at("start_s"), 0.0, DURATION_RANGE_S[1], "s")
        hold = _range(sec.get("hold_s", 1.5), at("hold_s"), 0.01, DURATION_RANGE_S[1], "s")
        t = (0.0, start, start, start + hold, start + hold)
        v = (0.0, 0.0, level, level, 0.0)
        zero = (0.0,) * 5
        return CommandProfile("step", t, v if ch == "lift" else zero, zero if ch == "lift" else v,
                              f"{ch} joystick step to {level:g} V at {start:g} s, held {hold:g} s, released")
    if kind == "piecewise":
        t = _series(sec.get("time_s"), at("time_s"), 0.0, DURATION_RANGE_S[1], "s")
        if any(b < a for a, b in zip(t, t[1:], strict=False)):
            raise ValidationError(f"{at('time_s')} = {list(t)}: must be non-decreasing (a repeated time is a jump)")
        chans = {}
        for c in ("lift_v", "jib_v"):
            chans[c] = _series(sec[c], at(c), lo, hi, "V") if c in sec else (0.0,) * len(t)
            if len(chans[c]) != len(t):
                raise ValidationError(f"{at(c)}: {len(chans[c])} values for {len(t)} times in command.time_s")
        return CommandProfile("piecewise", t, chans["lift_v"], chans["jib_v"], f"piecewise-linear, {len(t)} points")
    return _log_profile(_path(sec.get("path"), at("path"), base),
                        _range(sec.get("time_offset_s", 0.0), at("time_offset_s"), 0.0, DURATION_RANGE_S[1], "s"),
                        at("path"))


def _log_profile(path: Path, offset_s: float, at: str) -> CommandProfile:
    """The joystick columns of a controller log in the ``freqmap filter`` format (time_s, joystick_lift_v,
    optional joystick_jib_v); time relative to the first row, shifted by ``offset_s``."""
    try:
        log = pd.read_csv(path)
    except Exception as exc:  # noqa: BLE001 - any parser failure is bad input
        raise ValidationError(f"{at}: cannot read the log {path} as CSV ({exc})") from None
    for c in ("time_s", "joystick_lift_v"):
        if c not in log.columns:
            raise ValidationError(f"{at}: the log {path} has no column {c!r} (freqmap filter format: time_s, "
                                  "joystick_lift_v, joystick_jib_v, ...)")
    t = log["time_s"].to_numpy(float)
    lift = log["joystick_lift_v"].to_numpy(float)
    jib = log["joystick_jib_v"].to_numpy(float) if "joystick_jib_v" in log.columns else np.zeros_like(t)
    if len(t) < 2 or not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0.0):
        raise ValidationError(f"{at}: the log's time_s must be finite and strictly increasing ({len(t)} rows)")
    lo, hi = _JOYSTICK_RANGE_V
    for name, col in (("joystick_lift_v", lift), ("joystick_jib_v", jib)):
        bad = np.flatnonzero(~(np.isfinite(col) & (col >= lo) & (col <= hi)))
        if bad.size:
            raise ValidationError(f"{at}: {name} = {float(col[bad[0]])!r} V in row {int(bad[0]) + 2} is outside the "
                                  f"allowed range [{lo:g}, {hi:g}] V")
    t = t - t[0] + offset_s
    return CommandProfile("log", tuple(map(float, t)), tuple(map(float, lift)), tuple(map(float, jib)),
                          f"joystick columns of {path.name} ({len(t)} rows)")


def _check_stop(cmd: CommandProfile, duration_s: float, h: float, at: str) -> None:
    t = np.arange(int(round(duration_s / h))) * h
    lift, jib = cmd.sample(t)
    on = np.flatnonzero((np.abs(lift) > 0.0) | (np.abs(jib) > 0.0))
    if not on.size:
        raise ValidationError(f"{at}: the command is zero for the whole run; nothing to simulate")
    if on[-1] + 1 >= len(t) - 1:
        raise ValidationError(f"{at} = {duration_s!r} s: the command is still on at the end of the run; the "
                              "metrics need a stop (joystick back to 0) before the end")


def _parse_controllers(raw: Any, at: str, have_map: bool, h: float, settings: ControllerSettings
                       ) -> tuple[ControllerSpec, ...]:
    if not isinstance(raw, (list, tuple)) or not raw:
        raise ValidationError(f"{at} = {raw!r}: expected a non-empty list of controller names")
    # "<file>: field 'controllers'" -> "<file>: field 'controllers[1]'"
    item = (lambda i: f"{at[:-1]}[{i}]'") if at.endswith("'") else (lambda i: f"{at}[{i}]")
    specs = tuple(parse_controller(n, item(i)) for i, n in enumerate(raw))
    names = [s.name for s in specs]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise ValidationError(f"{at}: controllers {dup} are listed twice")
    adaptive = [s.name for s in specs if s.needs_map]
    if adaptive and not have_map:
        raise ValidationError(f"{at}: {adaptive} need a coefficient file; add a [map] table")
    if adaptive and settings.estimate_mass and h > ESTIMATOR_MAX_SAMPLE_TIME_S:
        raise ValidationError(f"sample_time_s = {h!r} s: the payload estimator of {adaptive} runs at most at "
                              f"{ESTIMATOR_MAX_SAMPLE_TIME_S:.4g} s (or set controller.estimate_mass = false)")
    return specs


def _parse_map(sec: Mapping[str, Any], origin: str, base: Path, pipeline: Path | None) -> MapSource | None:
    keys = [k for k in _MAP if k in sec]
    if len(keys) > 1:
        raise ValidationError(f"{where(origin, 'map')}: give one of {list(_MAP)}, not {keys}")
    if not keys:
        return None
    k = keys[0]
    if k == "from_pipeline":
        if sec[k] is not True:
            raise ValidationError(f"{where(origin, 'map.from_pipeline')} = {sec[k]!r}: expected true (or leave it out)")
        if pipeline is None:
            raise ValidationError(f"{where(origin, 'map.from_pipeline')}: needs a top-level pipeline = \"...toml\"")
        return MapSource("pipeline", str(pipeline))
    return MapSource(k, str(_path(sec[k], where(origin, "map." + k), base).resolve()))


def _parse_settings(sec: Mapping[str, Any], origin: str) -> ControllerSettings:
    at = lambda k: where(origin, "controller." + k)  # noqa: E731
    est = sec.get("estimate_mass", True)
    if not isinstance(est, bool):
        raise ValidationError(f"{at('estimate_mass')} = {est!r}: expected true or false")
    opt = {"damping_full_scale_v": (0.1, 20.0, "V"), "damping_cutoff_hz": (0.01, 5.0, "Hz"),
           "efficiency": (0.5, 1.0, "")}
    kw = {k: _range(sec[k], at(k), *opt[k]) for k in opt if k in sec}
    return ControllerSettings(zeta=_range(sec.get("zeta", 0.95), at("zeta"), 0.3, 2.0), estimate_mass=est, **kw)


def _parse_integration(sec: Mapping[str, Any], origin: str) -> TimeIntegration:
    at = lambda k: where(origin, "integration." + k)  # noqa: E731
    step = _range(sec.get("step_s", 0.002), at("step_s"), 1e-4, 0.01, "s", "implicit step of the time integration")
    rho = _range(sec.get("spectral_radius", 0.8), at("spectral_radius"), 0.5, 0.99)
    return TimeIntegration(step_s=step, spectral_radius=rho)


def _crane_ref(doc: Mapping[str, Any], origin: str, base: Path) -> tuple[str, Path | None]:
    if ("crane" in doc) == ("pipeline" in doc):
        raise ValidationError(f"{origin}: give exactly one of crane = \"<name or variant .toml>\" or pipeline = "
                              "\"<pipeline spec .toml>\"")
    if "crane" in doc:
        return resolve_crane_ref(doc["crane"], base, origin), None
    p = _path(doc["pipeline"], where(origin, "pipeline"), base)
    return load_spec(p).crane_ref, p.resolve()


def parse_scenario(doc: Mapping[str, Any], origin: str = "<scenario>", base_dir: str | Path = ".",
                   default_name: str = "scenario") -> Scenario:
    """Validate a parsed scenario document (module docstring for the format).

    Raises
    ------
    ValidationError
        Unknown keys, wrong types, numbers outside their ranges, a run too big to finish (total simulated
        time over :data:`MAX_SIMULATED_S`), a command without a stop; the message names field, value and range.
    """
    base = Path(base_dir)
    check_known_keys(doc, _TOP, origin)
    ver = doc.get("scenario_version", SCENARIO_VERSION)
    if not isinstance(ver, str) or ver.split(".")[0] != SCENARIO_VERSION.split(".")[0]:
        raise ValidationError(f"{where(origin, 'scenario_version')} = {ver!r}: this freqmap reads {SCENARIO_VERSION}")
    name = doc.get("name", default_name)
    if not isinstance(name, str) or not _NAME.fullmatch(name) or ".." in name:
        raise ValidationError(f"{where(origin, 'name')} = {name!r}: expected [a-z0-9][a-z0-9_.-]{{0,63}} without '..'")
    crane_ref, pipeline = _crane_ref(doc, origin, base)
    crane = load_crane(crane_ref)
    if crane.valves is None:
        raise ValidationError(f"{where(origin, 'crane')}: variant {crane.name} has no [valves] section; the time "
                              "simulation needs it")
    point = _parse_pose(_table(doc, "pose", _POSE, origin), crane, origin)
    cmd_sec = doc.get("command")
    if not isinstance(cmd_sec, Mapping):
        raise ValidationError(f"{where(origin, 'command')}: missing table [command] (profile = step, piecewise or log)")
    cycle = None
    if cmd_sec.get("profile") == "cycle":
        cycle = parse_cycle(cmd_sec, crane, point.tip_mass_kg, origin)
        names = " -> ".join(w.name for w in cycle.waypoints)
        command = CommandProfile("cycle", (0.0,), (0.0,), (0.0,), f"loading cycle by the operator model: {names}")
    else:
        command = _parse_command(cmd_sec, origin, base)
    integ = _parse_integration(_table(doc, "integration", _INTEGRATION, origin), origin)
    h = _range(doc.get("sample_time_s", DEFAULT_SAMPLE_TIME_S), where(origin, "sample_time_s"), *SAMPLE_TIME_RANGE_S,
               "s", "1 ms .. 50 ms: 4+ samples per period of a 5 Hz mode")
    n = round(h / integ.step_s)
    if n < 1 or abs(n * integ.step_s - h) > 1e-9:
        raise ValidationError(f"{where(origin, 'sample_time_s')} = {h!r} s: must be a whole number of integration "
                              f"steps (integration.step_s = {integ.step_s:g} s)")
    default_duration = (command.time_s[-1] + 4.0) if command.kind == "log" else None
    dur = _range(doc.get("duration_s", default_duration), where(origin, "duration_s"), *DURATION_RANGE_S, "s")
    if cycle is None:
        _check_stop(command, dur, h, where(origin, "duration_s"))
    settings = _parse_settings(_table(doc, "controller", _CONTROLLER, origin), origin)
    map_source = _parse_map(_table(doc, "map", _MAP, origin), origin, base, pipeline)
    specs = _parse_controllers(doc.get("controllers", list(DEFAULT_CONTROLLERS)), where(origin, "controllers"),
                               map_source is not None, h, settings)
    total = dur * len(specs)
    if total > MAX_SIMULATED_S:
        raise ValidationError(f"{origin}: {len(specs)} controllers x {dur:g} s = {total:g} s of simulated time is "
                              f"over the limit of {MAX_SIMULATED_S:g} s (about 10 min of one core); shorten the run")
    baseline = doc.get("baseline", "ramp0.4")
    if not isinstance(baseline, str):
        raise ValidationError(f"{where(origin, 'baseline')} = {baseline!r}: expected a controller name")
    parse_controller(baseline, where(origin, "baseline"))
    return Scenario(name=name, crane_ref=crane_ref, crane_name=crane.name, point=point, command=command,
                    duration_s=dur, sample_time_s=h, controllers=specs, map_source=map_source, baseline=baseline,
                    settings=settings, integration=integ, path=origin, cycle=cycle)


def shipped_scenarios() -> dict[str, Path]:
    """The scenarios that ship with freqmap (``freqmap/pipelines/scenarios``): name -> file."""
    d = PIPELINES_DIR / "scenarios"
    return {p.stem: p for p in sorted(d.glob("*.toml"))} if d.is_dir() else {}


def available_scenarios() -> list[str]:
    """Names of the shipped scenarios (``freqmap simulate step_stop`` runs one from any folder)."""
    return list(shipped_scenarios())


def scenario_path(name_or_path: str | Path) -> Path:
    """A scenario file given by path, or a shipped scenario by name (``'step_stop'``); a name that is neither is
    returned as given (:func:`load_scenario` says it does not exist and lists the shipped names)."""
    p = Path(name_or_path)
    if not p.is_file() and p.suffix == "" and len(p.parts) == 1 and str(p) in shipped_scenarios():
        return shipped_scenarios()[str(p)]
    return p


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario TOML file (relative paths against its folder; name defaults to its stem).

    ``path`` may also name a shipped scenario (:func:`scenario_path`, e.g. ``loading_cycle``).
    """
    path = scenario_path(path)
    if not path.is_file():
        names = ", ".join(shipped_scenarios())
        raise ValidationError(f"scenario file {path} does not exist (shipped scenarios by name: {names})")
    check_file_size(path, "scenario")
    try:
        doc = tomllib.loads(path.read_bytes().decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise ValidationError(f"{path}: not UTF-8 text (byte {exc.start}); a scenario is a UTF-8 TOML file") from None
    except tomllib.TOMLDecodeError as exc:
        raise ValidationError(f"{path}: not valid TOML: {exc}") from None
    except OSError as exc:
        raise ValidationError(f"scenario file {path}: cannot read it ({exc.strerror or exc})") from None
    stem = re.sub(r"[^a-z0-9_.-]", "-", path.stem.lower()).lstrip("._-") or "scenario"
    check_finite_tree(doc, str(path))
    return parse_scenario(doc, origin=str(path), base_dir=path.resolve().parent, default_name=stem[:64])
