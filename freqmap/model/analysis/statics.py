"""Static equilibrium of a model at the commanded cylinder strokes (:func:`solve_static`).

The thesis's ADAMS macro (section 3.2.1) runs a static analysis before the linearisation at that state.
Here: Newton with robust settings (relative 1e-8, absolute 1e-2 N or the residual's round-off floor,
analytic Jacobians, no solution file: docs/exudyn-notes.md, "Static solver settings"). The cylinder preloads
are set so that the static pose holds the *commanded* strokes (closed valves after the crane has been
driven there). If Newton fails the solve is repeated with load stepping (gravity and preloads ramped
together) and finally after a damped dynamic settling run; the path that worked is recorded ('static',
'load-stepping', 'dynamic-settling'). An unconverged state raises :class:`~freqmap.errors.SolverError`;
no frequency is ever computed from it. On success the static state is also the *initial* state, which the
linearisation reads (docs/exudyn-notes.md, "Eigen routines read the initial state").
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import exudyn as exu
import numpy as np

from freqmap.errors import SolverError, ValidationError
from freqmap.model.core.interface import StructuralModel
from freqmap.model.core.quiet import quiet_exudyn

__all__ = [
    "HOLD_STIFFNESS_FACTOR",
    "HOLD_STIFFNESS_MAX_N_M",
    "LENGTH_TOL_M",
    "MAX_PRELOAD_ITERATIONS",
    "NEWTON_MAX_ITERATIONS",
    "ROUNDOFF_EPS",
    "STATIC_ABSOLUTE_TOL_N",
    "STATIC_PATHS",
    "STATIC_RELATIVE_TOL",
    "StaticInfo",
    "solve_static",
    "static_absolute_tolerance_n",
    "static_solver_settings",
]

#: Tolerance [m] on the static cylinder length against the commanded length.
LENGTH_TOL_M = 1e-6
#: Rounds of "preload <- static force" after the first locked solve.
MAX_PRELOAD_ITERATIONS = 8
#: Cylinder stiffness multiplier for the first (locked-cylinder) static solve.
HOLD_STIFFNESS_FACTOR = 1.0e4
#: ... capped [N/m] (10-100x the closed-valve stiffness). Stiffer locks make Newton's first step from the
#: undeformed pose overshoot harder (second-order length changes of the stiff members around the four-bar
#: pin J10): 1e10 took 7.6-7.9 Newton steps on TJ71F100/PATU 655, 1e9 takes 6.5 (~60 us less per solve;
#: f1 moves < 2e-6 relative, the eigensolver's noise). The length error (force - preload estimate) / lock
#: stiffness stays ~1e-7 m against LENGTH_TOL_M; above it the preload iteration corrects it.
HOLD_STIFFNESS_MAX_N_M = 1.0e9
#: Newton's relative tolerance [-].
STATIC_RELATIVE_TOL = 1e-8
#: Newton's absolute tolerance [N] (raised to the round-off floor where that is higher).
STATIC_ABSOLUTE_TOL_N = 1e-2
#: Round-off bound of the residual: eps x (largest element stiffness) x (largest coordinate). A residual
#: below it is noise (Newton then bounces around it), so the absolute tolerance never goes below it.
ROUNDOFF_EPS = float(np.finfo(float).eps)
#: Newton iterations per solve: converging solves take 2-5; more only re-sample the round-off floor.
NEWTON_MAX_ITERATIONS = 25
#: The static strategies, in the order they are tried by default.
STATIC_PATHS = ("static", "load-stepping", "dynamic-settling")
#: Load factors of the load-stepping path (gravity and preloads together).
LOAD_STEPS = (0.125, 0.25, 0.5, 0.75, 1.0)


@dataclass
class StaticInfo:
    """Diagnostics of the static solve.

    Attributes
    ----------
    path : str
        The strategy that converged ('static', 'load-stepping' or 'dynamic-settling').
    newton_iterations, preload_iterations : int
        Newton steps over all solves; rounds of preload correction.
    residual_n : float
        Newton's last residual [N].
    time_s : float
        Wall time [s].
    max_length_error_m : float
        Largest |static cylinder length - commanded length| [m].
    """

    path: str
    newton_iterations: int
    preload_iterations: int
    residual_n: float
    time_s: float
    max_length_error_m: float = 0.0


def static_solver_settings() -> exu.SimulationSettings:
    """A new set of Exudyn settings for the static solves and the linearisation (the tuned Newton).

    Returns
    -------
    exudyn.SimulationSettings
    """
    sim = exu.SimulationSettings()
    sim.solution.file.write = False  # ~25 % faster (docs/exudyn-notes.md, "Static solver settings")
    sim.solution.sensors.active = False
    ss = sim.staticSolver
    ss.verboseMode = 0
    ss.newton.relativeTolerance = STATIC_RELATIVE_TOL
    ss.newton.absoluteTolerance = STATIC_ABSOLUTE_TOL_N
    # analytic Jacobians (docs/exudyn-notes.md, "Static solver settings": finite differences scatter f1)
    ss.newton.numericalDifferentiation.forODE2 = False
    ss.numberOfLoadSteps = 1
    # the only loads are gravity (LoadMassProportional, scaled in load stepping): constant in the
    # coordinates, so their Jacobian is zero; skipping it saves ~35 us per solve (f1 bit-identical)
    ss.computeLoadsJacobian = False
    # no automatic step halving: a stalled Newton sits at the round-off floor, where smaller load steps do
    # not help (PATU 655 burnt ~1000 iterations there); load stepping is an explicit fallback path
    ss.adaptiveStep = False
    ss.newton.maxIterations = NEWTON_MAX_ITERATIONS
    # modified Newton: the Jacobian (and its LU) is kept while the residual contracts by at least
    # modifiedNewtonContractivity (0.5) per step; converging solves then take ~2.3 Jacobians instead of
    # ~3.7 (the extra steps are residual-only: ~0.02 ms against ~0.2 ms for Jacobian + LU). The converged
    # state meets the same tolerances (f1 moves < 1e-6 relative, below the basis-change noise of ~2.5e-6).
    # A failed modified solve is repeated with full Newton (_newton), so robustness is that of full Newton.
    ss.newton.useModifiedNewton = True
    # up to 12 residual-only steps before a forced Jacobian update (default 8): slowly contracting tails
    # (contractivity just under 0.5) finish without the extra Jacobian + LU (~8 residual steps' worth)
    ss.newton.maxModifiedNewtonIterations = 12
    # Eigen's dense LU: same Newton iterates up to round-off, factorisation ~3x faster than EXUdense
    sim.linearSolver.solverType = exu.LinearSolverType.EigenDense
    sim.show.computationTime = False
    sim.show.globalTimers = False
    return sim


_SIM = None


def _sim() -> exu.SimulationSettings:
    """Settings of the static solves (one object per process, created on first use)."""
    global _SIM
    if _SIM is None:
        _SIM = static_solver_settings()
        # Newton's Jacobian without the derivative of the marker Jacobians (the lug offsets' rotation
        # terms, force x offset ~1e4 N m against ~1e10 N/m axial terms): ~16 us less per Jacobian, the
        # same iteration counts; it only steers Newton, the converged state meets the same tolerances.
        _SIM.staticSolver.newton.numericalDifferentiation.jacobianConnectorDerivative = False
    return _SIM


def _solve_once(solver: exu.MainSolverStatic, mbs: exu.MainSystem, sim: exu.SimulationSettings) -> bool:
    with quiet_exudyn():
        try:
            ok = bool(solver.SolveSystem(mbs, sim))
        except Exception:  # a failed Newton raises (docs/exudyn-notes.md, "Static solver settings")
            ok = False
    return ok and bool(solver.conv.newtonConverged)


def _newton(model: StructuralModel, sim: exu.SimulationSettings) -> tuple[bool, int, float]:
    """One static Newton solve from the initial state; on success the result becomes the initial state.

    Modified Newton first (see :func:`static_solver_settings`); if that fails, full Newton from the same
    initial state (the iterations of both are counted). Returns (converged, Newton steps, residual [N]).
    """
    mbs = model.mbs
    solver = model.cache.static_solver
    ok = _solve_once(solver, mbs, sim)
    it = int(solver.it.newtonStepsCount)
    newton = sim.staticSolver.newton
    if not ok and newton.useModifiedNewton:
        newton.useModifiedNewton = False
        try:
            ok = _solve_once(solver, mbs, sim)
        finally:
            newton.useModifiedNewton = True
        it += int(solver.it.newtonStepsCount)
    res = float(solver.conv.residual)
    if ok:  # updateInitialValues: the eigen routines and the next solve start from this state
        sd = mbs.systemData
        sd.SetSystemState(systemStateList=sd.GetSystemState(), configuration=exu.ConfigurationType.Initial)
    return ok, it, res


def _reset_state(model: StructuralModel) -> None:
    mbs = model.mbs
    n = mbs.systemData.ODE2Size()
    z = model.cache.zeros
    if z is None or z.size != n:
        z = model.cache.zeros = np.zeros(n)
    # the solvers start from the initial configuration (they copy it into the current one), so only
    # that one needs resetting
    mbs.systemData.SetODE2Coordinates(z, configuration=exu.ConfigurationType.Initial)
    mbs.systemData.SetODE2Coordinates_t(z, configuration=exu.ConfigurationType.Initial)


def _cylinders(model: StructuralModel) -> list[str]:
    return [n for n, s in model.springs.items() if s.kind == "cylinder"]


def _reach_m(model: StructuralModel) -> float:
    """Bound [m] on the largest absolute position coordinate (sum of the beam lengths + base offset)."""
    tot = 0.0
    for beam in model.beams.values():
        tot += float(beam.length) + float(np.max(np.abs(beam.a0)))
    return max(tot, 1.0)


def static_absolute_tolerance_n(model: StructuralModel) -> float:
    """Absolute Newton tolerance [N] for ``model``: ``STATIC_ABSOLUTE_TOL_N``, or the residual's round-off
    floor if that is larger.

    Residual forces are differences of element forces computed from absolute coordinates (positions of
    several metres), so they carry an error of about eps * k_max * reach, k_max the stiffest element
    (12 EI/le^3, EA/le, the stiff attachment springs). On PATU 655 a 7 mm jib element between J2 and a
    lumped mass (12 EI/le^3 = 7e13 N/m) puts that floor at ~0.03-0.1 N, above 1e-2 N: Newton then
    bounced there until the iteration limit (10-90 iterations, or a failed point). Depends only on the
    built model (not on the pose), so a re-posed model and a fresh build use the same tolerance.
    """
    if model.cache.absolute_tolerance_n is not None:
        return model.cache.absolute_tolerance_n
    k_max = 0.0
    for beam in model.beams.values():
        le = np.diff(np.asarray(beam.s_nodes, float))
        if le.size:
            k_max = max(k_max, float(np.max(12.0 * beam.ei / le**3)), float(np.max(beam.ea / le)))
    for sp in model.springs.values():
        if sp.kind != "cylinder":
            k_max = max(k_max, float(sp.stiffness_n_m))
    tol = max(STATIC_ABSOLUTE_TOL_N, ROUNDOFF_EPS * k_max * _reach_m(model))
    model.cache.absolute_tolerance_n = tol
    return tol


def _gravity_scale(model: StructuralModel, factor: float) -> None:
    g = model.builder.gravity_m_s2 * factor
    for ld in model.builder.gravity_loads:
        model.mbs.SetLoadParameter(ld, "loadVector", [0.0, -g, 0.0])


def _load_stepping(model: StructuralModel, sim: exu.SimulationSettings) -> tuple[bool, int, float]:
    """Gravity and cylinder preloads ramped together over ``LOAD_STEPS``, one Newton solve each."""
    _reset_state(model)
    cyl = _cylinders(model)
    full = {n: model.springs[n].preload_n for n in cyl}
    its, ok, res = 0, False, float("nan")
    try:
        for lam in LOAD_STEPS:
            _gravity_scale(model, lam)
            for n in cyl:
                model.set_preload(n, lam * full[n])
            ok, it, res = _newton(model, sim)
            its += it
            if not ok:
                break
    finally:
        _gravity_scale(model, 1.0)
        for n in cyl:
            model.set_preload(n, full[n])
    return ok, its, res


def _dynamic_settling(model: StructuralModel, sim: exu.SimulationSettings) -> tuple[bool, int, float]:
    """A strongly damped dynamic run from the reference pose (4 s), then Newton from its end state."""
    mbs = model.mbs
    _reset_state(model)
    dsim = exu.SimulationSettings()
    dsim.solution.file.write = False
    dsim.timeIntegration.verboseMode = 0
    dsim.timeIntegration.endTime = 4.0
    dsim.timeIntegration.numberOfSteps = 2000
    dsim.timeIntegration.generalizedAlpha.spectralRadius = 0.3  # strong numerical damping
    dsim.timeIntegration.newton.relativeTolerance = 1e-6
    dsim.timeIntegration.newton.absoluteTolerance = 1e-1
    dsim.linearSolver.solverType = exu.LinearSolverType.EXUdense
    try:
        with quiet_exudyn():
            mbs.SolveDynamic(dsim, updateInitialValues=True)
    except Exception:
        return False, 0, float("nan")
    z = np.zeros(mbs.systemData.ODE2Size())
    mbs.systemData.SetODE2Coordinates_t(z, configuration=exu.ConfigurationType.Initial)
    return _newton(model, sim)


def _static_once(model: StructuralModel, sim: exu.SimulationSettings, path: str) -> tuple[bool, int, float]:
    if path == "static":
        return _newton(model, sim)
    if path == "load-stepping":
        return _load_stepping(model, sim)
    if path == "dynamic-settling":
        return _dynamic_settling(model, sim)
    raise ValidationError(f"solve_static: path {path!r} is not one of {list(STATIC_PATHS)}")


def _set_stiffness(model: StructuralModel, name: str, k: float) -> None:
    model.mbs.SetObjectParameter(model.springs[name].obj, "stiffness", float(k))


def solve_static(model: StructuralModel, paths: tuple[str, ...] = STATIC_PATHS,
                 hold_strokes: bool = True) -> StaticInfo:
    """Static equilibrium of ``model`` (a :class:`~freqmap.model.CraneModel` or a reference model).

    With ``hold_strokes`` the cylinders are *locked* for the solve (stiffness x ``HOLD_STIFFNESS_FACTOR``,
    capped at ``HOLD_STIFFNESS_MAX_N_M``): the static forces at the commanded pose come out directly, the
    length error is (force - preload) / lock stiffness; the first preload is the model's
    ``static_tension_estimate_n()`` (the rigid-body estimate for a crane, zero for a reference model).
    While the error exceeds ``LENGTH_TOL_M`` the preload is set to the static force and the locked solve
    repeated (each round shrinks the error by about geometric stiffness / lock stiffness; one round is
    typical). Finally the closed-valve stiffness k is restored with the preload P = T - k (L - L_commanded):
    the spring force at the solved state is unchanged, so that state is the equilibrium of the closed-valve
    model too, and no further solve is needed. If the locked solve fails, the same iteration runs with the
    hydraulic stiffness. Every point starts from the reference pose, so the result does not depend on
    earlier points.

    Parameters
    ----------
    model : StructuralModel
    paths : tuple of str
        Strategies tried in order (of ``STATIC_PATHS``).
    hold_strokes : bool
        Iterate the cylinder preloads until the static cylinder lengths equal the commanded ones.

    Returns
    -------
    StaticInfo

    Raises
    ------
    SolverError
        If no strategy converges.
    """
    with quiet_exudyn():
        return _solve_static(model, paths, hold_strokes)


def _hold_strokes(model: StructuralModel, sim: exu.SimulationSettings, cyl: list[str], ok: bool,
                  res: float) -> tuple[bool, int, int, float, float, dict]:
    """Preload <- static force until the cylinder lengths are within ``LENGTH_TOL_M`` [m] of the commanded.

    Returns (converged, Newton steps, preload rounds, largest length error [m], residual [N], length
    errors [m] by cylinder)."""
    its, n_pre, err = 0, 0, 0.0
    while True:
        dl = {n: model.spring_length_m(n) - model.springs[n].reference_length_m for n in cyl}
        err = max([abs(v) for v in dl.values()], default=0.0)
        if err < LENGTH_TOL_M or n_pre >= MAX_PRELOAD_ITERATIONS:
            break
        n_pre += 1
        for n in cyl:  # preload <- static force: the cylinder then sits (nearly) at the commanded length
            model.set_preload(n, model.spring_tension_n(n))
        ok, it, res = _newton(model, sim)
        its += it
        if not ok:
            break
    return ok, its, n_pre, err, res, dl


def _solve_static(model: StructuralModel, paths: tuple[str, ...], hold_strokes: bool) -> StaticInfo:
    t0 = time.perf_counter()
    sim = _sim()
    sim.staticSolver.newton.absoluteTolerance = static_absolute_tolerance_n(model)
    cyl = _cylinders(model) if hold_strokes else []
    k_h = {n: model.springs[n].stiffness_n_m for n in cyl}
    k_lock = {n: min(HOLD_STIFFNESS_FACTOR * k_h[n], HOLD_STIFFNESS_MAX_N_M) for n in cyl}
    # first preload: rigid-body estimate (within ~0.5 %: length error ~1e-8 m at the lock stiffness, so one
    # locked solve usually suffices); reference models start from zero
    p0 = model.static_tension_estimate_n() if cyl else {}
    errors = []
    done = False
    try:
        for path in paths:
            _reset_state(model)
            for n in cyl:
                _set_stiffness(model, n, k_lock[n])
                model.set_preload(n, p0.get(n, 0.0))
            ok, its, res = _static_once(model, sim, path)
            if not ok and cyl:  # locked cylinders stiffen the problem: retry with the hydraulic stiffness
                _reset_state(model)
                for n in cyl:
                    _set_stiffness(model, n, k_h[n])
                ok, its, res = _static_once(model, sim, path)
            if not ok:
                errors.append(path)
                continue
            ok, it, n_pre, err, res, dl = _hold_strokes(model, sim, cyl, ok, res)
            its += it
            if not (ok and err < LENGTH_TOL_M):
                errors.append(f"{path} (preload iteration, length error {err:.2g} m)")
                continue
            for n in cyl:  # closed valves: same spring force at this state with the hydraulic stiffness
                t_n = model.spring_tension_n(n)
                _set_stiffness(model, n, k_h[n])
                model.set_preload(n, t_n - k_h[n] * dl[n])
            done = True
            return StaticInfo(path=path, newton_iterations=its, preload_iterations=n_pre, residual_n=res,
                              time_s=time.perf_counter() - t0, max_length_error_m=err)
    finally:
        if not done:  # never leave a locked stiffness behind
            for n in cyl:
                _set_stiffness(model, n, k_h[n])
    raise SolverError(f"static equilibrium failed at {model.point}: {'; '.join(errors)}")
