"""Model options (:class:`Fidelity`) and the operating point of a crane (:class:`OperatingPoint`)."""

from __future__ import annotations

from dataclasses import dataclass

from freqmap._checks import check_range
from freqmap.errors import ValidationError
from freqmap.variants import CraneVariant, load_crane
from freqmap.variants import kinematics as kin

__all__ = ["DIMENSIONS", "ELEMENTS_RANGE", "FIDELITY_RANGES", "GRAVITY_M_S2", "Fidelity", "OperatingPoint",
           "mid_stroke_point", "resolve_point"]

GRAVITY_M_S2 = 9.81


@dataclass(frozen=True)
class Fidelity:
    """Discretisation and modelling options.

    Defaults were chosen from the measured mesh convergence (``tests/model/planar/test_build.py``): with nodes at
    every attachment point, f1 of TJ71F72 changes by less than 0.05 % from 2 to 8 elements per boom.

    Parameters
    ----------
    elements_per_boom : int
        Maximum element length is L_boom / elements_per_boom for lift boom, jib and extension (stations
        at attachment points may add elements); 1 .. 32 (:data:`ELEMENTS_RANGE`).
    elements_pillar : int
        Same for the pillar.
    flexible_pillar : bool or None
        None: as the variant file says; False: pillar rigid (EI, EA x
        :data:`freqmap.model.core.beams.RIGID_FACTOR`).
    rigid_stiffness_n_m : float
        Stiffness [N/m] of the four-bar link/coupler springs and of the lumped-mass attachments.
    contact_stiffness_n_m : float
        Normal stiffness [N/m] of the extension's rear slide pad.
    boom_stiffness_factor : float
        Multiply EI and EA of all booms (verification of rigid-body statics; 10 is about the stiffest
        Newton still converges at 1e-2 N with).
    gravity_m_s2 : float
        Gravity [m/s^2].
    dimension : str
        ``"planar"`` (:class:`freqmap.model.CraneModel`, the luffing plane) or ``"3d"``
        (:class:`freqmap.model.SpatialCraneModel`: also the lateral/slew modes; :func:`freqmap.model.build_model`
        picks the class).

    Raises
    ------
    ValidationError
        A field outside its range (:data:`ELEMENTS_RANGE`, :data:`FIDELITY_RANGES`: each with its reason),
        before anything is built.
    """

    elements_per_boom: int = 2
    elements_pillar: int = 2
    flexible_pillar: bool | None = None
    rigid_stiffness_n_m: float = 1.0e10
    contact_stiffness_n_m: float = 1.0e10
    boom_stiffness_factor: float = 1.0
    gravity_m_s2: float = GRAVITY_M_S2
    dimension: str = "planar"

    def __post_init__(self) -> None:
        if self.dimension not in DIMENSIONS:
            raise ValidationError(f"Fidelity.dimension = {self.dimension!r}: allowed values are {list(DIMENSIONS)}")
        for name in ("elements_per_boom", "elements_pillar"):
            v = getattr(self, name)
            lo, hi = ELEMENTS_RANGE
            if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
                raise ValidationError(f"Fidelity.{name} = {v!r} is outside the allowed range [{lo}, {hi}] (an "
                                      f"integer; {ELEMENTS_WHY})")
        if self.flexible_pillar is not None and not isinstance(self.flexible_pillar, bool):
            raise ValidationError(f"Fidelity.flexible_pillar = {self.flexible_pillar!r}: expected true, false or "
                                  "None (as the variant file says)")
        for name, (lo, hi, unit, why) in FIDELITY_RANGES.items():
            check_range(f"Fidelity.{name}", getattr(self, name), lo, hi, unit, why)


#: Model dimensions: the planar luffing-plane model or the 3D model with slewing and lateral modes.
DIMENSIONS = ("planar", "3d")
#: Allowed elements per boom (and per pillar). f1 is converged long before 32: with nodes at every attachment
#: point TJ71F72 at X 0.33 m, Y 0.323 m, s_E 0.8 m, 800 kg gives 1.56631 Hz at 8 elements and 1.56620 Hz at
#: 32 (7e-5); each element adds 4 coordinates per boom and the dense eigen solve grows with their cube: 570
#: coordinates and 0.16 s per point at 32, 1086 and 1.4 s at 64; 200 ran 620 s and then failed, 3000 crashed.
ELEMENTS_RANGE = (1, 32)
ELEMENTS_WHY = "f1 changes by 7e-5 from 8 to 32 elements; the eigen solve grows with the cube of the DOF count"
#: Allowed ranges of the other numeric fields: (lo, hi, unit, reason).
FIDELITY_RANGES = {
    "rigid_stiffness_n_m": (1e9, 1e12, "N/m", "a rigid joint must be >= 10x the hydraulic stiffness (~1e8 N/m); "
                            "above 1e12 the static residual's round-off floor and the eigen solve's conditioning "
                            "degrade"),
    "contact_stiffness_n_m": (1e7, 1e12, "N/m", "a slide pad from compliant (1e7) to rigid; above 1e12 as for "
                              "rigid_stiffness_n_m"),
    "boom_stiffness_factor": (0.05, 20.0, "", "the statics converge over this range on TJ71F72 at 800 kg "
                              "(f1 0.62 Hz at 0.05, 1.86 Hz at 20); beyond it Newton is untested"),
    "gravity_m_s2": (0.0, 20.0, "m/s^2", "0 (no preload, the reference models) .. about 2 g"),
}


@dataclass(frozen=True)
class OperatingPoint:
    """One operating point of a crane.

    Parameters
    ----------
    lift_stroke_m : float
        Lift cylinder stroke X [m].
    jib_stroke_m : float
        Jib cylinder stroke Y [m].
    extension_m : float
        Extension s_E [m].
    tip_mass_kg : float
        Total tip mass (gripper + rotator + payload) [kg].
    """

    lift_stroke_m: float
    jib_stroke_m: float
    extension_m: float = 0.0
    tip_mass_kg: float = 0.0


def mid_stroke_point(crane: CraneVariant) -> OperatingPoint:
    """The default pose of a model: both cylinders at mid stroke [m], extension 0 m, no tip mass."""
    lx, hx = crane.lift_cylinder.stroke_range_m
    ly, hy = crane.jib_cylinder.stroke_range_m
    return OperatingPoint(0.5 * (lx + hx), 0.5 * (ly + hy), 0.0, 0.0)


def resolve_point(crane: CraneVariant | str, lift_stroke_m: float, jib_stroke_m: float, extension_m: float,
                  tip_mass_kg: float | None, check_workspace: bool) -> tuple[CraneVariant, OperatingPoint]:
    """The variant (loaded when given by name / TOML path) and the operating point of a linearisation request.

    ``tip_mass_kg`` None means ``tip.gripper_rotator_mass_kg`` [kg]; with ``check_workspace`` a point outside
    the variant's workspace raises :class:`ValidationError`.
    """
    if isinstance(crane, str):
        crane = load_crane(crane)
    if tip_mass_kg is None:
        tip_mass_kg = crane.tip.gripper_rotator_mass_kg
    if check_workspace:
        kin.require_in_workspace(crane, lift_stroke_m, jib_stroke_m, extension_m, tip_mass_kg)
    return crane, OperatingPoint(float(lift_stroke_m), float(jib_stroke_m), float(extension_m), float(tip_mass_kg))
