"""Pipeline specs: ``pipelines/<crane>.toml`` parsed and validated into a :class:`PipelineSpec`.

File format (see :func:`load_spec`)::

    spec_version = "1.0"
    crane = "tj71f72"                 # registered name or a variant TOML path (relative to this file)

    [grid]                            # explicit lists or { start, stop, count } ranges
    lift_stroke_m = [0.185, 0.33, 0.49, 0.61]
    jib_stroke_m = { start = 0.134, stop = 0.73, count = 5 }
    extension_m = [0.0]
    tip_mass_kg = [0, 200, 400, 600, 800]

    [model]
    evaluator = "exudyn"              # "exudyn", "analytic" or "package.module:factory"
    n_modes = 6
    fidelity = { }                    # passed to the evaluator factory (it validates the keys)
    dimension = "planar"              # "planar" (luffing plane) or "3d" (also the lateral / slew modes)
    slew_angle_deg = 0.0              # 3d only: the slew angle the maps are made at [deg] (0 = mid stroke)

    [sweep]
    chunk_points = 16                 # points per chunk (part of the grid hash)
    mac_min = 0.8                     # mode tracking: MAC with the previous point below this -> flag
    f1_jump_max_ratio = 0.35          # |f1 - f1_prev| / f1_prev above this -> flag

    [fit]                             # options of freqmap.fit.fit_map / fit_surface
    basis = "auto"                    # "auto" (chosen by k-fold CV), "thesis" (eq. 3.14-3.23) or a candidate name
    stage1_basis = "thesis-quadratic" # basis = "thesis" only: its two stages
    stage2_basis = "thesis"
    mass_offset_kg = 250.0
    extension_slope_hz_per_m = 0.15
    exclude_glitches = false
    exclude_mode_flagged = false

    [holdout]                         # the off-grid validation set (freqmap.sweep.holdout)
    points = 128                      # scrambled Sobol points inside the workspace; 0: none
    seed = 24

    [refine]                          # adaptive sampling (freqmap.sweep.refine; `freqmap run --refine`)
    enabled = false
    max_model_runs = 128              # extra model runs at most (default: the grid's, less the held-out set)
    batch_points = 32
    target_rms_pct = 1.0              # stop when the cross-validated error meets all three [%]
    target_p95_pct = 2.0
    target_max_pct = 4.0
    seed = 25

    [output]
    out_dir = "out/tj71f72"           # relative to the current directory

Every section and key except ``crane`` is optional; missing grid axes default to the thesis's
Appendix A grids (:data:`THESIS_GRIDS`) for the shipped variants, else to the variant's ranges.

The ``[fit]`` basis names are the fit package's vocabulary and the sweep does not import it: pass
``check_basis`` (``freqmap.pipeline.parse_spec`` and ``load_spec`` pass ``freqmap.fit.get_basis``).
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from freqmap._checks import check_file_size, check_finite_tree, check_known_keys
from freqmap.errors import FreqmapError, ValidationError, where
from freqmap.sweep.evaluators import EVALUATORS
from freqmap.sweep.grid import AXES, AXIS_UNITS, Grid
from freqmap.sweep.outdir import safe_path_name
from freqmap.variants import CraneVariant, available_cranes, load_crane

__all__ = [
    "BasisCheck",
    "DISK_BYTES_PER_POINT",
    "MAX_AXIS_VALUES",
    "MAX_GRID_POINTS",
    "POINT_COST_S",
    "check_grid_size",
    "DEFAULT_CHUNK_POINTS",
    "DEFAULT_F1_JUMP_MAX_RATIO",
    "FAMILIES_BY_DIMENSION",
    "DEFAULT_MAC_MIN",
    "DEFAULT_N_MODES",
    "FIT_DEFAULTS",
    "HOLDOUT_DEFAULTS",
    "REFINE_DEFAULTS",
    "SPEC_VERSION",
    "THESIS_GRIDS",
    "PipelineSpec",
    "default_grid",
    "load_spec",
    "parse_axis",
    "parse_spec",
    "resolve_crane_ref",
]

SPEC_VERSION = "1.0"
DEFAULT_CHUNK_POINTS = 16
DEFAULT_N_MODES = 6
#: ``model.dimension`` values and the mode families each sweep writes (see freqmap.model.FAMILIES).
FAMILIES_BY_DIMENSION = {"planar": ("vertical",), "3d": ("vertical", "lateral")}
DEFAULT_MAC_MIN = 0.8
DEFAULT_F1_JUMP_MAX_RATIO = 0.35
#: Largest grid a spec may describe [points]: 1e7 points are ~100 core-hours of the Exudyn model and ~10 GB.
MAX_GRID_POINTS = 10_000_000
#: Most values one grid axis may have.
MAX_AXIS_VALUES = 100_000
#: Evaluation cost [s per point and core] for the time estimate of a refused grid; the Exudyn figure is
#: ``freqmap bench sweep`` on TJ71F72 (about 30 points/s per core), unknown evaluators count as Exudyn.
POINT_COST_S = {"exudyn": 0.035, "analytic": 2e-5}
#: Disk [bytes per point] of a sweep: chunk files plus the consolidated table (~530 B per row each).
DISK_BYTES_PER_POINT = 1100

#: Appendix A grids (thesis) of the shipped variants. Appendix A has no extension; the extension axes are
#: added and span each variant's whole extension range (s_E > 0 is swept only where the jib angle allows it,
#: the rest is skipped by the workspace rule), so the map's extension box is the variant's and k_E (eq. 3.23)
#: is fitted.
THESIS_GRIDS: dict[str, dict[str, list[float]]] = {
    "patu655": {
        "lift_stroke_m": [0.03, 0.07, 0.134, 0.20, 0.264, 0.30, 0.40, 0.45, 0.50],
        "jib_stroke_m": [0.00001, 0.19, 0.39, 0.59, 0.65],
        "extension_m": [0.0],
        "tip_mass_kg": [0.0, 200.0, 400.0],
    },
    "tj71f72": {
        "lift_stroke_m": [0.185, 0.33, 0.49, 0.61],
        "jib_stroke_m": [0.134, 0.323, 0.417, 0.59, 0.73],
        "extension_m": [0.0, 0.625, 1.25],
        "tip_mass_kg": [0.0, 200.0, 400.0, 600.0, 800.0],
    },
    "tj71f100": {
        "lift_stroke_m": [0.185, 0.33, 0.49, 0.61],
        "jib_stroke_m": [0.134, 0.323, 0.417, 0.59, 0.73],
        "extension_m": [0.0, 0.55, 1.1, 1.65, 2.2],
        "tip_mass_kg": [300.0, 600.0, 800.0, 1000.0],
    },
}

#: Options of the ``[fit]`` section and their defaults (None: the fit's own default).
FIT_DEFAULTS: dict[str, Any] = {
    "basis": "auto",
    "stage1_basis": "thesis-quadratic",
    "stage2_basis": "thesis",
    "mass_offset_kg": None,
    "extension_slope_hz_per_m": None,
    "exclude_glitches": False,
    "glitch_threshold": None,
    "exclude_mode_flagged": False,
}

#: Options of the ``[holdout]`` section: the off-grid validation set (:mod:`freqmap.sweep.holdout`). 128 points
#: put about 6 beyond the 95th percentile of |error|, enough for a p95 that moves by a few tenths of a percent
#: between seeds; 0 points: no validation set.
HOLDOUT_DEFAULTS: dict[str, Any] = {"points": 128, "seed": 24}
#: Options of the ``[refine]`` section (:mod:`freqmap.sweep.refine`); ``max_model_runs`` None: the grid's
#: workspace points less the held-out set (all model runs together twice the grid's).
REFINE_DEFAULTS: dict[str, Any] = {"enabled": False, "max_model_runs": None, "batch_points": 32,
                                   "target_rms_pct": 1.0, "target_p95_pct": 2.0, "target_max_pct": 4.0, "seed": 25}
_REFINE_LIMITS = {"max_model_runs": (0, 100_000), "batch_points": (1, 10_000), "seed": (0, 2**32 - 1)}

_SPEC_KEYS: dict[str, dict[str, str]] = {
    "grid": {a: "list of numbers or { start, stop, count }" for a in AXES},
    "model": {"evaluator": "string", "n_modes": "integer 1..50", "fidelity": "table",
              "dimension": "'planar' or '3d'", "slew_angle_deg": "number (3d only) in the variant's slew range"},
    "sweep": {"chunk_points": "integer 1..100000", "mac_min": "number in [0, 1]",
              "f1_jump_max_ratio": "number > 0"},
    "fit": {"basis": "'auto', 'thesis' or a candidate name (freqmap.fit.MAP_BASES)", "stage1_basis": "string", "stage2_basis": "string", "mass_offset_kg": "number >= 0",
            "extension_slope_hz_per_m": "number", "exclude_glitches": "true/false",
            "glitch_threshold": "number > 0", "exclude_mode_flagged": "true/false"},
    "holdout": {"points": "integer 0..100000", "seed": "integer >= 0"},
    "refine": {"enabled": "true/false", "max_model_runs": "integer 0..100000", "batch_points": "integer 1..10000",
               "target_rms_pct": "number > 0", "target_p95_pct": "number > 0", "target_max_pct": "number > 0",
               "seed": "integer >= 0"},
    "output": {"out_dir": "string (path)"},
}
_TOP_KEYS = ("spec_version", "crane", *_SPEC_KEYS)

#: ``check_basis(stage, name)`` raises a FreqmapError for a basis name unknown to the fit.
BasisCheck = Callable[[int, str], object]


@dataclass(frozen=True)
class PipelineSpec:
    """A validated pipeline spec (see the module docstring for the file format).

    ``crane_ref`` is a registered variant name or an absolute path; ``out_dir`` an absolute path; ``evaluator``
    the string as written in the spec (part of the grid hash).
    """

    crane_ref: str
    crane_name: str
    grid: Grid
    evaluator: str = "exudyn"
    n_modes: int = DEFAULT_N_MODES
    fidelity: dict = field(default_factory=dict)
    dimension: str = "planar"
    slew_angle_deg: float = 0.0
    chunk_points: int = DEFAULT_CHUNK_POINTS
    mac_min: float = DEFAULT_MAC_MIN
    f1_jump_max_ratio: float = DEFAULT_F1_JUMP_MAX_RATIO
    fit: dict = field(default_factory=lambda: dict(FIT_DEFAULTS))
    holdout: dict = field(default_factory=lambda: dict(HOLDOUT_DEFAULTS))
    refine: dict = field(default_factory=lambda: dict(REFINE_DEFAULTS))
    out_dir: str = ""
    path: str = ""

    def replace(self, **kw: Any) -> PipelineSpec:
        """Copy with fields replaced."""
        return dataclasses.replace(self, **kw)

    @property
    def families(self) -> tuple[str, ...]:
        """Mode families the sweep writes: ``("vertical",)`` planar, ``("vertical", "lateral")`` 3D."""
        return FAMILIES_BY_DIMENSION[self.dimension]

    @property
    def evaluator_options(self) -> dict:
        """What the evaluator factory gets as ``fidelity``: the spec's fidelity, plus ``dimension`` and
        ``slew_angle_deg`` [deg] for a 3D sweep (a planar spec's dict is its fidelity as written, so the grid
        hash of a planar sweep is unchanged)."""
        if self.dimension == "planar":
            return dict(self.fidelity)
        return {**self.fidelity, "dimension": self.dimension, "slew_angle_deg": self.slew_angle_deg}


# ------------------------------------------------------------------------------------- scalar checks
def _number(v: Any, at: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(float(v)):
        raise ValidationError(f"{at} = {v!r}: expected a finite number")
    return float(v)


def _integer(v: Any, at: str, lo: int, hi: int) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
        raise ValidationError(f"{at} = {v!r}: expected an integer in [{lo}, {hi}]")
    return int(v)


def _bool(v: Any, at: str) -> bool:
    if not isinstance(v, bool):
        raise ValidationError(f"{at} = {v!r}: expected true or false")
    return v


# ------------------------------------------------------------------------------------------ grid axes
def parse_axis(raw: Any, name: str, origin: str = "<spec>") -> tuple[float, ...]:
    """One grid axis from a list of numbers or a ``{ start, stop, count }`` range (stop included).

    Parameters
    ----------
    raw : list or dict
        The TOML value [m or kg].
    name : str
        Field name for messages, e.g. ``"grid.jib_stroke_m"``.
    origin : str
        File name for messages.

    Returns
    -------
    tuple of float
        Sorted unique values [m or kg].

    Raises
    ------
    ValidationError
        Naming the field, its value and what is allowed.
    """
    def w(sub: str = "") -> str:
        return where(origin, name + sub)

    if isinstance(raw, dict):
        extra = set(raw) - {"start", "stop", "count"}
        missing = {"start", "stop", "count"} - set(raw)
        if extra or missing:
            raise ValidationError(f"{w()} = {raw!r}: a range needs exactly the keys start, stop, count"
                                  + (f" (unknown: {sorted(extra)})" if extra else "")
                                  + (f" (missing: {sorted(missing)})" if missing else ""))
        start, stop = _number(raw["start"], w(".start")), _number(raw["stop"], w(".stop"))
        count = _integer(raw["count"], w(".count"), 1, MAX_AXIS_VALUES)
        if count == 1 and start != stop:
            raise ValidationError(f"{w()}: count = 1 needs start == stop, got {start!r} and {stop!r}")
        if stop < start:
            raise ValidationError(f"{w()}: stop = {stop!r} must not be below start = {start!r}")
        vals = np.linspace(start, stop, count).tolist()
    elif isinstance(raw, list):
        if not raw:
            raise ValidationError(f"{w()} = []: expected at least one value")
        if len(raw) > MAX_AXIS_VALUES:
            raise ValidationError(f"{w()}: {len(raw):,} values, more than the {MAX_AXIS_VALUES:,} allowed per axis")
        vals = [_number(v, w(f"[{i}]")) for i, v in enumerate(raw)]
        if len(set(vals)) != len(vals):
            dup = sorted({v for v in vals if vals.count(v) > 1})
            raise ValidationError(f"{w()}: duplicate value(s) {dup}")
    else:
        raise ValidationError(f"{w()} = {raw!r}: expected a list of numbers or {{ start, stop, count }}")
    return tuple(sorted(float(v) for v in vals))


def default_grid(crane: CraneVariant) -> dict[str, list[float]]:
    """The default grid of a variant: :data:`THESIS_GRIDS` if listed, else 5 strokes x 3 masses [m, kg]."""
    if crane.name in THESIS_GRIDS:
        return {k: list(v) for k, v in THESIS_GRIDS[crane.name].items()}
    (xl, xh), (yl, yh) = crane.lift_cylinder.stroke_range_m, crane.jib_cylinder.stroke_range_m
    ml, mh = crane.tip.tip_mass_range_kg
    el, eh = crane.extension.extension_range_m
    return {"lift_stroke_m": np.linspace(xl, xh, 5).tolist(), "jib_stroke_m": np.linspace(yl, yh, 5).tolist(),
            "extension_m": [el] if eh <= el else np.linspace(el, eh, 3).tolist(),
            "tip_mass_kg": np.linspace(ml, mh, 3).tolist()}


def _axis_count(raw: Any, name: str, origin: str) -> int:
    """Number of values an axis will have, read without building it (``count`` checked as an integer)."""
    if isinstance(raw, dict) and "count" in raw:
        return _integer(raw["count"], where(origin, name + ".count"), 1, MAX_AXIS_VALUES)
    return len(raw) if isinstance(raw, list) else 1


def check_grid_size(counts: Mapping[str, int], evaluator: str, origin: str = "<spec>") -> int:
    """Refuse a grid above :data:`MAX_GRID_POINTS` before anything is allocated.

    Parameters
    ----------
    counts : mapping
        Values per axis (Python ints, so the product cannot overflow).
    evaluator : str
        The spec's evaluator (its per-point cost, :data:`POINT_COST_S`, gives the time estimate).
    origin : str
        File name for messages.

    Returns
    -------
    int
        The number of grid points.

    Raises
    ------
    ValidationError
        With the point count, the axis lengths, an estimate of the time [core-hours] and of the disk [GB].
    """
    n = math.prod(int(c) for c in counts.values())
    if n <= MAX_GRID_POINTS:
        return n
    cost = POINT_COST_S.get(evaluator, POINT_COST_S["exudyn"])
    shape = " x ".join(f"{counts[a]} {a}" for a in AXES if a in counts)
    raise ValidationError(
        f"{where(origin, 'grid')}: {n:,} points ({shape}) is above the limit of {MAX_GRID_POINTS:,} points; "
        f"at about {cost:g} s per point and core that is ~{n * cost / 3600:.3g} core-hours and "
        f"~{n * DISK_BYTES_PER_POINT / 1e9:.3g} GB of eigendata: use fewer values per axis")


def _parse_grid(g: Mapping[str, Any], crane: CraneVariant, origin: str, evaluator: str) -> Grid:
    dflt = default_grid(crane)
    check_grid_size({a: _axis_count(g[a], "grid." + a, origin) if a in g else len(dflt[a]) for a in AXES},
                    evaluator, origin)
    axes = {a: parse_axis(g[a], "grid." + a, origin) if a in g else tuple(sorted(dflt[a])) for a in AXES}
    ranges = {"lift_stroke_m": crane.lift_cylinder.stroke_range_m, "jib_stroke_m": crane.jib_cylinder.stroke_range_m,
              "extension_m": crane.extension.extension_range_m, "tip_mass_kg": crane.tip.tip_mass_range_kg}
    for a in AXES:
        lo, hi = ranges[a]
        bad = [v for v in axes[a] if v < lo - 1e-9 or v > hi + 1e-9]
        if bad and len(bad) == len(axes[a]):
            raise ValidationError(f"{where(origin, 'grid.' + a)} = {list(axes[a])}: no value lies in the range "
                                  f"[{lo:g}, {hi:g}] {AXIS_UNITS[a]} of crane '{crane.name}'")
    return Grid(**axes)


# ------------------------------------------------------------------------------------------- sections
def resolve_crane_ref(raw: Any, base: str | Path, origin: str) -> str:
    """The crane reference of a spec: a registered name, or a variant TOML path made absolute.

    Parameters
    ----------
    raw : str
        The ``crane`` value: a registered name, or a path (``.toml`` or with a directory part).
    base : str or Path
        Directory a relative path is resolved against (the spec file's directory).
    origin : str
        File name for messages.

    Returns
    -------
    str
        The registered name, or the resolved absolute path of an existing file.

    Raises
    ------
    ValidationError
        For a missing file or an unknown name (the message lists the registered names).
    """
    if not isinstance(raw, str) or not raw.strip():
        raise ValidationError(f"{where(origin, 'crane')} = {raw!r}: expected a registered crane name "
                              f"({', '.join(available_cranes())}) or a path to a variant TOML file")
    p = Path(raw)
    if p.suffix == ".toml" or len(p.parts) > 1:
        p = p if p.is_absolute() else (Path(base) / p)
        if not p.is_file():
            raise ValidationError(f"{where(origin, 'crane')} = {raw!r}: file {p} does not exist")
        return str(p.resolve())
    if raw not in available_cranes():
        raise ValidationError(f"{where(origin, 'crane')} = {raw!r}: unknown crane; valid names are "
                              f"{available_cranes()} (or a path to a variant TOML file)")
    return raw


def _check_top(doc: Mapping[str, Any], origin: str) -> None:
    """Top-level keys, ``spec_version`` and the presence of ``crane`` checked."""
    check_known_keys(doc, _TOP_KEYS, origin)
    ver = doc.get("spec_version", SPEC_VERSION)
    if not isinstance(ver, str) or ver.split(".")[0] != SPEC_VERSION.split(".")[0]:
        raise ValidationError(f"{where(origin, 'spec_version')} = {ver!r}: this freqmap reads \"{SPEC_VERSION}\"")
    if "crane" not in doc:
        raise ValidationError(f"{where(origin, 'crane')}: missing (a registered crane name or a variant TOML path)")


def _sections(doc: Mapping[str, Any], origin: str) -> dict[str, dict]:
    """Section keys checked; every section as a dict (empty when missing)."""
    sections: dict[str, dict] = {}
    for sec, allowed in _SPEC_KEYS.items():
        table = doc.get(sec, {})
        if not isinstance(table, dict):
            raise ValidationError(f"{where(origin, sec)} = {table!r}: expected a table")
        check_known_keys(table, allowed, origin, sec + ".")
        sections[sec] = table
    return sections


def _parse_model(m: Mapping[str, Any], origin: str) -> dict[str, Any]:
    evaluator = m.get("evaluator", "exudyn")
    if not isinstance(evaluator, str) or (evaluator not in EVALUATORS and ":" not in evaluator):
        raise ValidationError(f"{where(origin, 'model.evaluator')} = {evaluator!r}: allowed values are "
                              f"{sorted(EVALUATORS)} or 'package.module:factory'")
    n_modes = _integer(m.get("n_modes", DEFAULT_N_MODES), where(origin, "model.n_modes"), 1, 50)
    fidelity = m.get("fidelity", {})
    if not isinstance(fidelity, dict):
        raise ValidationError(f"{where(origin, 'model.fidelity')} = {fidelity!r}: expected a table")
    for key in ("dimension", "slew_angle_deg"):
        if key in fidelity:  # one place for each setting: it is part of the grid hash
            raise ValidationError(f"{where(origin, 'model.fidelity.' + key)}: set it as model.{key}, not in fidelity")
    dimension = m.get("dimension", "planar")
    if dimension not in FAMILIES_BY_DIMENSION:
        raise ValidationError(f"{where(origin, 'model.dimension')} = {dimension!r}: allowed values are "
                              f"{sorted(FAMILIES_BY_DIMENSION)}")
    psi = _number(m.get("slew_angle_deg", 0.0), where(origin, "model.slew_angle_deg"))
    if dimension == "planar" and psi != 0.0:
        raise ValidationError(f"{where(origin, 'model.slew_angle_deg')} = {psi!r}: the planar model has no slew; "
                              "set model.dimension = \"3d\"")
    return {"evaluator": evaluator, "n_modes": n_modes, "fidelity": dict(fidelity), "dimension": dimension,
            "slew_angle_deg": psi}


def _check_slew(crane: CraneVariant, model: Mapping[str, Any], origin: str) -> None:
    """A 3D spec needs a variant with the [slew] and [lateral] sections and a slew angle in its range."""
    if model["dimension"] != "3d":
        return
    missing = [s for s in ("slew", "lateral") if getattr(crane, s, None) is None]
    if missing:
        raise ValidationError(f"{where(origin, 'model.dimension')} = '3d': crane {crane.name!r} lacks the "
                              f"{missing} section(s) the 3D model needs")
    lo, hi = crane.slew.slew_angle_range_deg
    psi = model["slew_angle_deg"]
    if not lo <= psi <= hi:
        raise ValidationError(f"{where(origin, 'model.slew_angle_deg')} = {psi!r} deg is outside {crane.name}'s "
                              f"slew range [{lo:g}, {hi:g}] deg")


def _parse_sweep(s: Mapping[str, Any], origin: str) -> dict[str, Any]:
    chunk = _integer(s.get("chunk_points", DEFAULT_CHUNK_POINTS), where(origin, "sweep.chunk_points"), 1, 100_000)
    mac_min = _number(s.get("mac_min", DEFAULT_MAC_MIN), where(origin, "sweep.mac_min"))
    if not 0.0 <= mac_min <= 1.0:
        raise ValidationError(f"{where(origin, 'sweep.mac_min')} = {mac_min!r}: allowed range is [0, 1]")
    jump = _number(s.get("f1_jump_max_ratio", DEFAULT_F1_JUMP_MAX_RATIO), where(origin, "sweep.f1_jump_max_ratio"))
    if jump <= 0:
        raise ValidationError(f"{where(origin, 'sweep.f1_jump_max_ratio')} = {jump!r}: must be > 0")
    return {"chunk_points": chunk, "mac_min": mac_min, "f1_jump_max_ratio": jump}


def _parse_fit(f: Mapping[str, Any], origin: str, check_basis: BasisCheck | None) -> dict[str, Any]:
    fit = dict(FIT_DEFAULTS)
    for key, val in f.items():
        w = where(origin, "fit." + key)
        if key in ("exclude_glitches", "exclude_mode_flagged"):
            fit[key] = _bool(val, w)
        elif key in ("basis", "stage1_basis", "stage2_basis"):
            if not isinstance(val, str):
                raise ValidationError(f"{w} = {val!r}: expected a basis name")
            if check_basis is not None:  # stage 0: the map's basis (freqmap.fit.check_map_basis)
                try:
                    check_basis({"basis": 0, "stage1_basis": 1, "stage2_basis": 2}[key], val)
                except FreqmapError as exc:
                    raise ValidationError(f"{w} = {val!r}: {exc}") from None
            fit[key] = val
        else:
            x = _number(val, w)
            if key == "mass_offset_kg" and x < 0:
                raise ValidationError(f"{w} = {x!r}: must be >= 0 kg")
            if key == "glitch_threshold" and x <= 0:
                raise ValidationError(f"{w} = {x!r}: must be > 0")
            fit[key] = x
    return fit


def _parse_holdout(h: Mapping[str, Any], origin: str) -> dict[str, Any]:
    out = dict(HOLDOUT_DEFAULTS)
    out["points"] = _integer(h.get("points", out["points"]), where(origin, "holdout.points"), 0, 100_000)
    out["seed"] = _integer(h.get("seed", out["seed"]), where(origin, "holdout.seed"), 0, 2**32 - 1)
    return out


def _parse_refine(r: Mapping[str, Any], origin: str) -> dict[str, Any]:
    out = dict(REFINE_DEFAULTS)
    for key, val in r.items():
        w = where(origin, "refine." + key)
        if key == "enabled":
            out[key] = _bool(val, w)
        elif key in _REFINE_LIMITS:
            out[key] = _integer(val, w, *_REFINE_LIMITS[key])
        else:
            x = _number(val, w)
            if x <= 0:
                raise ValidationError(f"{w} = {x!r}: must be > 0 [%]")
            out[key] = x
    return out


def _parse_out_dir(o: Mapping[str, Any], crane_name: str, origin: str) -> str:
    # the default folder is named after the crane: a name like "../../x" must not leave ./out
    out_dir = o.get("out_dir", f"out/{safe_path_name(crane_name)}")
    if not isinstance(out_dir, str) or not out_dir.strip():
        raise ValidationError(f"{where(origin, 'output.out_dir')} = {out_dir!r}: expected a path string")
    return str(Path(out_dir).absolute())


def parse_spec(doc: Mapping[str, Any], origin: str = "<spec>", base_dir: str | Path = ".", *,
               check_basis: BasisCheck | None = None) -> PipelineSpec:
    """Validate a parsed pipeline-spec document.

    Parameters
    ----------
    doc : mapping
        Parsed TOML.
    origin : str
        Name used in error messages (the file path).
    base_dir : str or Path
        Directory against which a relative crane path is resolved (the spec file's directory).
    check_basis : callable, optional
        ``check_basis(stage, name)`` raising a FreqmapError for an unknown fit basis name; without it
        the ``[fit]`` basis names are checked to be strings only (``freqmap.pipeline.parse_spec`` passes
        ``freqmap.fit.get_basis``).

    Returns
    -------
    PipelineSpec

    Raises
    ------
    ValidationError
        For unknown keys, wrong types, values outside the allowed range or outside the crane's workspace
        ranges; the message names the field, the value and what is allowed.
    """
    check_finite_tree(doc, origin)  # gravity = nan / inf, a 300-digit integer: refused here, named
    _check_top(doc, origin)
    crane_ref = resolve_crane_ref(doc["crane"], base_dir, origin)
    crane = load_crane(crane_ref)
    sections = _sections(doc, origin)
    model = _parse_model(sections["model"], origin)
    _check_slew(crane, model, origin)
    grid = _parse_grid(sections["grid"], crane, origin, model["evaluator"])
    sweep = _parse_sweep(sections["sweep"], origin)
    fit = _parse_fit(sections["fit"], origin, check_basis)
    out_dir = _parse_out_dir(sections["output"], crane.name, origin)
    return PipelineSpec(crane_ref=crane_ref, crane_name=crane.name, grid=grid, **model, **sweep, fit=fit,
                        holdout=_parse_holdout(sections["holdout"], origin),
                        refine=_parse_refine(sections["refine"], origin), out_dir=out_dir, path=origin)


def load_spec(path: str | Path, *, check_basis: BasisCheck | None = None) -> PipelineSpec:
    """Load and validate a pipeline spec TOML file (a relative crane path is resolved against its directory).

    Parameters
    ----------
    path : str or Path
        The spec file.
    check_basis : callable, optional
        See :func:`parse_spec`.

    Raises
    ------
    ValidationError
        If the file is missing, not TOML, or invalid (the message names field, value and allowed values).
    """
    path = Path(path)
    if not path.is_file():
        raise ValidationError(f"pipeline spec {path} does not exist")
    check_file_size(path, "pipeline spec")
    try:
        doc = tomllib.loads(path.read_bytes().decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise ValidationError(f"{path}: not UTF-8 text (byte {exc.start}: {exc.object[exc.start:exc.start + 1]!r}); "
                              "a pipeline spec is a UTF-8 TOML file") from None
    except tomllib.TOMLDecodeError as exc:
        raise ValidationError(f"{path}: not valid TOML: {exc}") from None
    except OSError as exc:
        raise ValidationError(f"pipeline spec {path}: cannot read it ({exc.strerror or exc})") from None
    return parse_spec(doc, origin=str(path), base_dir=path.resolve().parent, check_basis=check_basis)
