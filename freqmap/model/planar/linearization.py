"""Lowest natural frequencies of a crane at one operating point (:func:`linearize`, :func:`linearize_model`).

The thesis's procedure (section 3.2.1: static analysis, then ADAMS/Linear at that state, eq. 3.5-3.10):

1. statics at the commanded strokes (:func:`freqmap.model.analysis.statics.solve_static`);
2. M, K, D at the static state, projected into the constraint nullspace
   (:func:`freqmap.model.analysis.linear_system.linear_system`);
3. eigen solve, damping ratios, mode classification and the f1 label
   (:func:`freqmap.model.analysis.modes.modal_analysis`);
4. static cylinder forces and chamber pressures (:func:`freqmap.model.core.hydraulics.chamber_pressures_pa`).
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field

import numpy as np

from freqmap.errors import ValidationError
from freqmap.model.analysis.modes import modal_analysis
from freqmap.model.analysis.statics import STATIC_PATHS, solve_static
from freqmap.model.core.blas import single_thread_blas
from freqmap.model.core.hydraulics import chamber_pressures_pa
from freqmap.model.core.parameters import Fidelity, resolve_point
from freqmap.model.core.quiet import quiet_exudyn
from freqmap.model.planar.build import CraneModel
from freqmap.variants import CraneVariant

__all__ = ["LinearizationResult", "linearize", "linearize_model"]


@dataclass
class LinearizationResult:
    """Result of one operating point.

    Attributes
    ----------
    point : dict
        'lift_stroke_m', 'jib_stroke_m', 'extension_m' [m] and 'tip_mass_kg' [kg].
    f1_hz : float
        Lowest structural natural frequency [Hz] (rigid-body and spurious modes excluded).
    frequencies_hz : list of float
        The lowest ``n_modes`` undamped natural frequencies [Hz], ascending (spurious ones included,
        flagged in ``mode_kinds``).
    damping_ratios : list of float
        Damping ratio [-] of each of those modes (0 when undamped).
    mode_label : str
        Classification of the f1 mode.
    mode_index : int
        Index of the f1 mode in ``frequencies_hz``.
    mode_kinds : list of str
        'structural', 'rigid' or 'spurious' per mode.
    energy_shares : list of dict
        Per mode: {'kinetic': {component: share}, 'strain': {component: share}}.
    mode_shapes : ndarray
        (n_ode2, n_modes) mode shapes in the full ODE2 coordinates [m or -], mass-normalised.
    static_cylinder_forces_n : dict
        Pushing force [N] of 'lift_cylinder' and 'jib_cylinder' (positive = pushing/compression).
    static_pressures_pa : dict
        'lift_cylinder_p1_pa', 'lift_cylinder_p2_pa', 'jib_cylinder_p1_pa', 'jib_cylinder_p2_pa' [Pa gauge]
        (see :func:`freqmap.model.core.hydraulics.chamber_pressures_pa` for the split).
    cylinder_stiffness_n_m : dict
        Closed-valve stiffness [N/m] used.
    diagnostics : dict
        Static path, iterations, residual [N], DOF counts, timings [s].
    """

    point: dict
    f1_hz: float
    frequencies_hz: list
    damping_ratios: list
    mode_label: str
    mode_index: int
    mode_kinds: list
    energy_shares: list
    mode_shapes: np.ndarray = field(repr=False)
    static_cylinder_forces_n: dict = field(default_factory=dict)
    static_pressures_pa: dict = field(default_factory=dict)
    cylinder_stiffness_n_m: dict = field(default_factory=dict)
    diagnostics: dict = field(default_factory=dict)

    def to_dict(self, with_shapes: bool = False) -> dict:
        """JSON-friendly dict (mode shapes omitted unless ``with_shapes``)."""
        d = asdict(self)
        if not with_shapes:
            d.pop("mode_shapes")
        else:
            d["mode_shapes"] = np.asarray(self.mode_shapes).tolist()
        return d


def linearize_model(model: CraneModel, n_modes: int = 6, damped: bool = True,
                    paths: tuple[str, ...] = STATIC_PATHS, n_damped: int | None = None) -> LinearizationResult:
    """Statics + linearisation + modes of a :class:`~freqmap.model.CraneModel` at its current operating point.

    Parameters
    ----------
    model : CraneModel
        Posed at the operating point (:meth:`~freqmap.model.CraneModel.set_point`).
    n_modes : int
        Number of modes returned.
    damped : bool
        Also compute damping ratios from the complex eigenproblem.
    paths : tuple of str
        Static strategies tried in order (:func:`freqmap.model.solve_static`).
    n_damped : int, optional
        Damping ratios only up to the ``n_damped``-th structural mode, NaN after it (a sweep keeps only its
        ``n_modes`` structural ones; :func:`freqmap.model.modal_analysis`); default: all ``n_modes``.

    Returns
    -------
    LinearizationResult

    Raises
    ------
    SolverError
        If the statics or the eigen solve fail.
    """
    with single_thread_blas(), quiet_exudyn():
        t0 = time.perf_counter()
        st = solve_static(model, paths=paths)
        t1 = time.perf_counter()
        ma = modal_analysis(model, n_modes=n_modes, damped=damped, n_damped=n_damped)
        t2 = time.perf_counter()
    c = model.crane
    forces, press, stiff = {}, {}, {}
    for name, cyl in (("lift_cylinder", c.lift_cylinder), ("jib_cylinder", c.jib_cylinder)):
        push = -model.spring_tension_n(name)  # Exudyn ForceLocal is negative in compression
        forces[name] = push
        p1, p2 = chamber_pressures_pa(cyl, push)
        press[f"{name}_p1_pa"] = p1
        press[f"{name}_p2_pa"] = p2
        stiff[name] = model.springs[name].stiffness_n_m
    p = model.point
    diag = {"static_path": st.path, "newton_iterations": st.newton_iterations,
            "preload_iterations": st.preload_iterations, "residual_n": st.residual_n,
            "max_length_error_m": st.max_length_error_m, "n_ode2": ma["n_ode2"], "n_dof": ma["n_dof"],
            "n_constraints": int(model.mbs.systemData.AEsize()), "time_static_s": t1 - t0,
            "time_eigen_s": t2 - t1, "time_eigh_s": ma["t_eigh_s"], "k_asymmetry": ma["k_asymmetry"],
            "n_builds": model.n_builds}
    return LinearizationResult(
        point={"lift_stroke_m": p.lift_stroke_m, "jib_stroke_m": p.jib_stroke_m,
               "extension_m": p.extension_m, "tip_mass_kg": p.tip_mass_kg},
        f1_hz=ma["f1_hz"], frequencies_hz=[float(x) for x in ma["frequencies_hz"]],
        damping_ratios=[float(x) for x in ma["damping_ratios"]], mode_label=ma["label"],
        mode_index=int(ma["f1_index"]), mode_kinds=list(ma["kinds"]), energy_shares=list(ma["shares"]),
        mode_shapes=ma["mode_shapes"], static_cylinder_forces_n=forces, static_pressures_pa=press,
        cylinder_stiffness_n_m=stiff, diagnostics=diag)


def linearize(crane: CraneVariant | str, lift_stroke_m: float, jib_stroke_m: float, extension_m: float = 0.0,
              tip_mass_kg: float | None = None, fidelity: Fidelity | None = None, n_modes: int = 6,
              model: CraneModel | None = None, damped: bool = True,
              check_workspace: bool = True) -> LinearizationResult:
    """Lowest natural frequencies of a crane at one operating point.

    Parameters
    ----------
    crane : CraneVariant or str
        Variant or its registered name / TOML path.
    lift_stroke_m, jib_stroke_m, extension_m : float
        Lift stroke X [m], jib stroke Y [m], extension s_E [m].
    tip_mass_kg : float, optional
        Total tip mass (gripper + rotator + payload) [kg]; default ``tip.gripper_rotator_mass_kg``.
    fidelity : Fidelity, optional
    n_modes : int
        Number of modes returned.
    model : CraneModel, optional
        Re-use (re-pose) this model instead of building one (must belong to ``crane``).
    damped : bool
        Also compute damping ratios from the complex eigenproblem.
    check_workspace : bool
        Raise :class:`ValidationError` for points outside the variant's workspace.

    Returns
    -------
    LinearizationResult
    """
    crane, pt = resolve_point(crane, lift_stroke_m, jib_stroke_m, extension_m, tip_mass_kg, check_workspace)
    if model is None:
        model = CraneModel(crane, fidelity, pt)
    else:
        if model.crane is not crane and model.crane != crane:
            raise ValidationError("linearize: the model given belongs to another crane variant")
        model.set_point(pt)
    return linearize_model(model, n_modes=n_modes, damped=damped)
