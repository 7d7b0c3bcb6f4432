"""Static equilibrium, linearisation and modal analysis of the Exudyn crane models (:mod:`freqmap.model.build`).

Procedure at one operating point (the thesis's ADAMS macro, section 3.2.1: static analysis, then
ADAMS/Linear at that state, eq. 3.5-3.10):

1. **Statics** with robust Newton settings (relative 1e-8, absolute 1e-2 N, analytic Jacobians, no solution
   file). The cylinder preloads are iterated so that the static pose holds the *commanded* strokes (closed
   valves after the crane has been driven there): preload <- static cylinder force until
   |L - L_commanded| < ``LENGTH_TOL_M``. If Newton fails the solve is repeated with load stepping (gravity
   and preloads ramped together) and finally after a damped dynamic settling run; the path that worked is
   recorded ('static', 'load-stepping', 'dynamic-settling'). An unconverged state raises
   :class:`~freqmap.errors.SolverError`; no frequency is ever returned from it.
2. **Linearisation** at the static state: M, K, D from ``ComputeLinearizedSystem``, projected into the
   nullspace of the (linear) constraint Jacobian. The model's constraints are all linear (coincident-node
   pins, fixed coordinates), so the projection is exact; every offset joint is a spring whose Jacobian
   includes its geometric stiffness.
3. **Eigen**: ``scipy.linalg.eigh(K, M)`` (undamped; frequencies in Hz, mass-normalised modes) and, when
   the variant has damping, the complex eigenvalues of the first-order form (eq. 3.10) matched to the
   undamped modes: damping ratio zeta = -Re(sigma)/|sigma|.
4. **Mode identification**: modal kinetic-energy shares per component (pillar, lift boom, jib, extension,
   tip, four-bar) and strain-energy shares (beam bending+axial per boom from the Hermite interpolation,
   lift/jib cylinder 1/2 k dL^2, base spring, the rest: pins, links, lumped-mass attachments). Modes below
   ``F_MIN_HZ`` (rigid-body/zero) and modes whose strain energy sits mainly in the stiff attachment
   springs (spurious) are excluded; the lowest remaining mode is f1, labelled '<strain part>/<moving part>
   <bounce|sway>' (e.g. 'lift-cylinder/tip bounce').
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field

import exudyn as exu
import numpy as np
import scipy.linalg as sla
import scipy.sparse as sparse

from freqmap.errors import SolverError, ValidationError
from freqmap.model.build import CraneModel, Fidelity, OperatingPoint, chamber_pressures_pa, quiet_exudyn
from freqmap.variants import CraneVariant, load_crane
from freqmap.variants import kinematics as kin


# --------------------------------------------------------------------------------------------------
# BLAS threads: the matrices are ~100 x 100; multi-threaded OpenBLAS on a shared 2-core machine made the
# eigen solve 30x slower (measured 44 ms vs 1.3 ms). Solves run with one BLAS thread, restored afterwards.
# --------------------------------------------------------------------------------------------------
def _openblas_handles() -> list:
    import ctypes
    import glob
    import os

    import scipy

    out = []
    for pkg in (np, scipy):
        libdir = os.path.join(os.path.dirname(os.path.dirname(pkg.__file__)), pkg.__name__ + ".libs")
        for path in glob.glob(os.path.join(libdir, "*openblas*.so*")):
            try:
                lib = ctypes.CDLL(path)
            except OSError:
                continue
            for suffix in ("64_", ""):
                get = getattr(lib, f"scipy_openblas_get_num_threads{suffix}", None)
                set_ = getattr(lib, f"scipy_openblas_set_num_threads{suffix}", None)
                if get is not None and set_ is not None:
                    set_.argtypes = [ctypes.c_int]
                    out.append((get, set_))
                    break
    return out


_BLAS = None
_BLAS_DEPTH = 0


class single_thread_blas:
    """Context manager: run with one OpenBLAS thread (numpy's and scipy's), restore the count on exit.

    Nested uses (the per-point functions inside a sweep's or benchmark's loop) only count the depth.
    """

    def __enter__(self):
        global _BLAS, _BLAS_DEPTH
        if _BLAS_DEPTH == 0:
            if _BLAS is None:
                try:
                    _BLAS = _openblas_handles()
                except Exception:  # pragma: no cover - unusual BLAS builds: just run multi-threaded
                    _BLAS = []
            self._old = [get() for get, _ in _BLAS]
            for _, set_ in _BLAS:
                set_(1)
        _BLAS_DEPTH += 1
        return self

    def __exit__(self, *exc):
        global _BLAS_DEPTH
        _BLAS_DEPTH -= 1
        if _BLAS_DEPTH == 0:
            for (_, set_), n in zip(_BLAS, self._old, strict=True):
                set_(n)
        return False


#: Modes below this frequency [Hz] count as rigid-body/zero modes.
F_MIN_HZ = 0.01
#: A mode with more than this share of its strain energy in stiff attachment springs is spurious.
SPURIOUS_SHARE = 0.5
#: Tolerance [m] on the static cylinder length against the commanded length.
LENGTH_TOL_M = 1e-6
MAX_PRELOAD_ITERATIONS = 8
#: Cylinder stiffness multiplier for the first (locked-cylinder) static solve.
HOLD_STIFFNESS_FACTOR = 1.0e4
#: ... capped [N/m] (10-100x the closed-valve stiffness). Stiffer locks make Newton's first step from the
#: undeformed pose overshoot harder (second-order length changes of the stiff members around the four-bar
#: pin J10): 1e10 took 7.6-7.9 Newton steps on TJ71F100/PATU 655, 1e9 takes 6.5 (~60 us less per solve;
#: f1 moves < 2e-6 relative, the eigensolver's noise). The length error (force - preload estimate) / lock
#: stiffness stays ~1e-7 m against LENGTH_TOL_M; above it the preload iteration corrects it.
HOLD_STIFFNESS_MAX_N_M = 1.0e9
STATIC_RELATIVE_TOL = 1e-8
STATIC_ABSOLUTE_TOL_N = 1e-2


# --------------------------------------------------------------------------------------------------
# Results
# --------------------------------------------------------------------------------------------------
@dataclass
class StaticInfo:
    """Diagnostics of the static solve."""

    path: str
    newton_iterations: int
    preload_iterations: int
    residual_n: float
    time_s: float
    max_length_error_m: float = 0.0


@dataclass
class LinearizationResult:
    """Result of one operating point.

    Attributes
    ----------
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
        (see :func:`freqmap.model.build.chamber_pressures_pa` for the split).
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


# --------------------------------------------------------------------------------------------------
# Statics
# --------------------------------------------------------------------------------------------------
#: Round-off bound of the residual: eps x (largest element stiffness) x (largest coordinate). A residual
#: below it is noise (Newton then bounces around it), so the absolute tolerance never goes below it.
ROUNDOFF_EPS = float(np.finfo(float).eps)
#: Newton iterations per solve: converging solves take 2-5; more only re-sample the round-off floor.
NEWTON_MAX_ITERATIONS = 25


def _settings() -> exu.SimulationSettings:
    sim = exu.SimulationSettings()
    sim.solution.file.write = False            # ~25 % faster (findings)
    sim.solution.sensors.active = False
    ss = sim.staticSolver
    ss.verboseMode = 0
    ss.newton.relativeTolerance = STATIC_RELATIVE_TOL
    ss.newton.absoluteTolerance = STATIC_ABSOLUTE_TOL_N
    ss.newton.numericalDifferentiation.forODE2 = False  # analytic Jacobians (findings)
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
_SIM_LINEAR = None


def _sim() -> exu.SimulationSettings:
    """Settings of the static solves."""
    global _SIM
    if _SIM is None:
        _SIM = _settings()
        # Newton's Jacobian without the derivative of the marker Jacobians (the lug offsets' rotation
        # terms, force x offset ~1e4 N m against ~1e10 N/m axial terms): ~16 us less per Jacobian, the
        # same iteration counts; it only steers Newton, the converged state meets the same tolerances.
        _SIM.staticSolver.newton.numericalDifferentiation.jacobianConnectorDerivative = False
    return _SIM


def _sim_linear() -> exu.SimulationSettings:
    """Settings of the linearisation (:func:`linear_system`): the exact tangent stiffness, all terms."""
    global _SIM_LINEAR
    if _SIM_LINEAR is None:
        _SIM_LINEAR = _settings()
    return _SIM_LINEAR


def _solver(mbs, key: str = "freqmap_static_solver"):
    """One MainSolverStatic per system, reused (SolveSystem re-initialises it from the system each call)."""
    s = mbs.sys.get(key)
    if s is None:
        s = mbs.sys[key] = exu.MainSolverStatic()
    return s


def _solve_once(solver, mbs, sim) -> bool:
    with quiet_exudyn():
        try:
            ok = bool(solver.SolveSystem(mbs, sim))
        except Exception:  # Exudyn raises on singular/failed Newton
            ok = False
    return ok and bool(solver.conv.newtonConverged)


def _newton(mbs, sim) -> tuple[bool, int, float]:
    """One static Newton solve from the initial state; on success the result becomes the initial state.

    Modified Newton first (see :func:`_settings`); if that fails, full Newton from the same initial state
    (the iterations of both are counted)."""
    solver = _solver(mbs)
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


def _reset_state(mbs) -> None:
    n = mbs.systemData.ODE2Size()
    z = mbs.sys.get("freqmap_zeros")
    if z is None or z.size != n:
        z = mbs.sys["freqmap_zeros"] = np.zeros(n)
    # the solvers start from the initial configuration (they copy it into the current one), so only
    # that one needs resetting
    mbs.systemData.SetODE2Coordinates(z, configuration=exu.ConfigurationType.Initial)
    mbs.systemData.SetODE2Coordinates_t(z, configuration=exu.ConfigurationType.Initial)


def _cylinders(model) -> list[str]:
    return [n for n, s in model.springs.items() if s.kind == "cylinder"]


def _reach_m(model) -> float:
    """Bound [m] on the largest absolute position coordinate (sum of the beam lengths + base offset)."""
    tot = 0.0
    for beam in model.beams.values():
        tot += float(beam.length) + float(np.max(np.abs(beam.a0)))
    return max(tot, 1.0)


def static_absolute_tolerance_n(model) -> float:
    """Absolute Newton tolerance [N] for ``model``: ``STATIC_ABSOLUTE_TOL_N``, or the residual's round-off
    floor if that is larger.

    Residual forces are differences of element forces computed from absolute coordinates (positions of
    several metres), so they carry an error of about eps * k_max * reach, k_max the stiffest element
    (12 EI/le^3, EA/le, the stiff attachment springs). On PATU 655 a 7 mm jib element between J2 and a
    lumped mass (12 EI/le^3 = 7e13 N/m) puts that floor at ~0.03-0.1 N, above 1e-2 N: Newton then
    bounced there until the iteration limit (10-90 iterations, or a failed point). Depends only on the
    built model (not on the pose), so a re-posed model and a fresh build use the same tolerance.
    """
    cache = model.mbs.sys.get("freqmap_abs_tol")
    if cache is not None:
        return cache
    k_max = 0.0
    for beam in model.beams.values():
        le = np.diff(np.asarray(beam.s_nodes, float))
        if le.size:
            k_max = max(k_max, float(np.max(12.0 * beam.ei / le**3)), float(np.max(beam.ea / le)))
    for sp in model.springs.values():
        if sp.kind != "cylinder":
            k_max = max(k_max, float(sp.stiffness_n_m))
    tol = max(STATIC_ABSOLUTE_TOL_N, ROUNDOFF_EPS * k_max * _reach_m(model))
    model.mbs.sys["freqmap_abs_tol"] = tol
    return tol


def _gravity_scale(model, factor: float) -> None:
    g = model.B.gravity * factor
    for ld in model.B.gravity_loads:
        model.mbs.SetLoadParameter(ld, "loadVector", [0.0, -g, 0.0])


def _static_once(model, sim, path: str) -> tuple[bool, int, float]:
    mbs = model.mbs
    if path == "static":
        return _newton(mbs, sim)
    if path == "load-stepping":
        _reset_state(mbs)
        cyl = _cylinders(model)
        full = {n: model.springs[n].preload_n for n in cyl}
        its, ok, res = 0, False, float("nan")
        try:
            for lam in (0.125, 0.25, 0.5, 0.75, 1.0):
                _gravity_scale(model, lam)
                for n in cyl:
                    model.set_preload(n, lam * full[n])
                ok, it, res = _newton(mbs, sim)
                its += it
                if not ok:
                    break
        finally:
            _gravity_scale(model, 1.0)
            for n in cyl:
                model.set_preload(n, full[n])
        return ok, its, res
    if path == "dynamic-settling":
        _reset_state(mbs)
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
        return _newton(mbs, sim)
    raise ValueError(path)  # pragma: no cover


def _set_stiffness(model, name: str, k: float) -> None:
    model.mbs.SetObjectParameter(model.springs[name].obj, "stiffness", float(k))


def solve_static(model, paths: tuple[str, ...] = ("static", "load-stepping", "dynamic-settling"),
                 hold_strokes: bool = True) -> StaticInfo:
    """Static equilibrium of ``model`` (a :class:`~freqmap.model.build.CraneModel` or verification model).

    With ``hold_strokes`` the cylinders are *locked* for the solve (stiffness x ``HOLD_STIFFNESS_FACTOR``,
    capped at ``HOLD_STIFFNESS_MAX_N_M``): the static forces at the commanded pose come out directly, the
    length error is (force - preload) / lock stiffness; the first preload is the rigid-body estimate
    :meth:`~freqmap.model.build.CraneModel.static_tension_estimate_n` (if the model has one). While it exceeds ``LENGTH_TOL_M`` the preload is set to the
    static force and the locked solve repeated (each round shrinks the error by about geometric stiffness
    / lock stiffness; one round is typical). Finally the closed-valve stiffness k is restored with the
    preload P = T - k (L - L_commanded): the spring force at the solved state is unchanged, so that state
    is the equilibrium of the closed-valve model too, and no further solve is needed. If the locked solve
    fails, the same iteration runs with the hydraulic stiffness. Every point starts from the reference
    pose with zero preload, so the result does not depend on earlier points.

    Parameters
    ----------
    paths : tuple of str
        Strategies tried in order.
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


def _solve_static(model, paths, hold_strokes) -> StaticInfo:
    t0 = time.perf_counter()
    sim = _sim()
    sim.staticSolver.newton.absoluteTolerance = static_absolute_tolerance_n(model)
    mbs = model.mbs
    cyl = _cylinders(model) if hold_strokes else []
    k_h = {n: model.springs[n].stiffness_n_m for n in cyl}
    k_lock = {n: min(HOLD_STIFFNESS_FACTOR * k_h[n], HOLD_STIFFNESS_MAX_N_M) for n in cyl}
    # first preload: rigid-body estimate (within ~0.5 %: length error ~1e-8 m at the lock stiffness, so one
    # locked solve usually suffices); verification models start from zero
    estimate = getattr(model, "static_tension_estimate_n", None)
    p0 = estimate() if (cyl and callable(estimate)) else {}
    errors = []
    done = False
    try:
        for path in paths:
            _reset_state(mbs)
            for n in cyl:
                _set_stiffness(model, n, k_lock[n])
                model.set_preload(n, p0.get(n, 0.0))
            ok, its, res = _static_once(model, sim, path)
            if not ok and cyl:  # locked cylinders stiffen the problem: retry with the hydraulic stiffness
                _reset_state(mbs)
                for n in cyl:
                    _set_stiffness(model, n, k_h[n])
                ok, its, res = _static_once(model, sim, path)
            if not ok:
                errors.append(path)
                continue
            n_pre, err = 0, 0.0
            while True:
                dl = {n: model.spring_length_m(n) - model.springs[n].reference_length_m for n in cyl}
                err = max([abs(v) for v in dl.values()], default=0.0)
                if err < LENGTH_TOL_M or n_pre >= MAX_PRELOAD_ITERATIONS:
                    break
                n_pre += 1
                for n in cyl:  # preload <- static force: the cylinder then sits (nearly) at the commanded length
                    model.set_preload(n, model.spring_tension_n(n))
                ok, it, res = _newton(mbs, sim)
                its += it
                if not ok:
                    break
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
    raise SolverError(f"static equilibrium failed at {getattr(model, 'point', None)}: {'; '.join(errors)}")


# --------------------------------------------------------------------------------------------------
# Linearisation and modes
# --------------------------------------------------------------------------------------------------
def linear_system(model, damped: bool = True) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, np.ndarray]:
    """Full M, K, D [SI] at the current state and the constraint nullspace basis N (rows).

    The reduced matrices are N M N^T etc.; full coordinates are N^T times reduced ones. The same
    computation as Exudyn's ``ComputeLinearizedSystem`` (static-solver Jacobians at the initial state, SVD
    nullspace of the constraint Jacobian), with a solver object kept per system instead of a new one per
    call and the nullspace kept while the constraint Jacobian is bit-for-bit unchanged (the model's
    constraints are linear: it changes only when the model is rebuilt). ``damped=False`` skips D (None).
    """
    mbs = model.mbs
    sim = _sim_linear()
    solver = _solver(mbs, "freqmap_linear_solver")
    with quiet_exudyn():
        solver.InitializeSolver(mbs, sim)
        n = solver.GetODE2size()
        n_ae = solver.GetAEsize()
        M = _mass_matrix(model, solver, n)
        solver.ComputeJacobianODE2RHS(mbs, scalarFactor_ODE2=-1, scalarFactor_ODE2_t=0, scalarFactor_ODE1=0)
        if n_ae:
            solver.ComputeJacobianAE(mbs, scalarFactor_ODE2=1., scalarFactor_ODE2_t=0., scalarFactor_ODE1=0.,
                                     velocityLevel=False)
        jac = np.asarray(solver.GetSystemJacobian())
        K = np.array(jac[0:n, 0:n])
        C = np.array(jac[0:n, n + solver.GetODE1size():]) if n_ae else None
        if damped:
            solver.ComputeJacobianODE2RHS(mbs, scalarFactor_ODE2=0, scalarFactor_ODE2_t=-1, scalarFactor_ODE1=0)
            D = np.array(np.asarray(solver.GetSystemJacobian())[0:n, 0:n])
        else:
            D = None
        solver.FinalizeSolver(mbs, sim)
    if C is None or not C.size:
        return M, K, D, np.eye(n)
    cache = mbs.sys.get("freqmap_nullspace")
    if cache is None or cache[0].shape != C.shape or not np.array_equal(cache[0], C):
        U, sv, _ = sla.svd(C)
        nnz = int((np.abs(sv) > 1e-12).sum())  # Exudyn's singularValuesTolerance
        N = np.ascontiguousarray(U[:, nnz:].T)
        cache = mbs.sys["freqmap_nullspace"] = (C, N, sparse.csr_matrix(N))
    return M, K, D, cache[1]


def _exudyn_mass_matrix(mbs, solver, n: int) -> np.ndarray:
    solver.ComputeMassMatrix(mbs)
    M = solver.GetSystemMassMatrix()  # a fresh array (n x n): no further copy needed
    if M.shape != (n, n):  # pragma: no cover - other Exudyn versions
        M = np.array(M[0:n, 0:n])
    return M


def _mass_matrix(model, solver, n: int) -> np.ndarray:
    """Mass matrix [kg, kg m, ...] at the current operating point.

    A :class:`~freqmap.model.build.CraneModel`'s M changes between operating points only by the tip mass (the
    ANCF elements' and the other point masses' matrices are constant for a build): M = M_0 + m_tip on the tip
    node's x, y diagonal, M_0 assembled once per build by Exudyn with the tip mass set to zero. Same
    entries as Exudyn's assembly (``tests/test_linearize.py``), without re-assembling ~1e4 of them.
    Other models: Exudyn's assembly.
    """
    mbs = model.mbs
    tip = getattr(model, "tip_mass", None)
    if tip is None:
        return _exudyn_mass_matrix(mbs, solver, n)
    obj, (ix, iy), m_tip = tip()
    base = mbs.sys.get("freqmap_mass_base")
    if base is None or base.shape != (n, n):
        try:
            mbs.SetObjectParameter(obj, "mass", 0.0)
            base = mbs.sys["freqmap_mass_base"] = _exudyn_mass_matrix(mbs, solver, n)
        finally:
            mbs.SetObjectParameter(obj, "mass", m_tip)
    M = base.copy()
    M[ix, ix] += m_tip
    M[iy, iy] += m_tip
    return M


def _project(model, N: np.ndarray, A: np.ndarray) -> np.ndarray:
    """N A N^T; with the cached nullspace as a sparse matrix (the pins and fixed coordinates touch few
    coordinates: ~120 of 97 x 106 entries are non-zero), ~4x faster than the dense product."""
    cache = model.mbs.sys.get("freqmap_nullspace")
    if cache is not None and cache[1] is N:
        Ns = cache[2]
        return np.asarray((Ns @ np.asarray(Ns @ A).T).T)
    return N @ A @ N.T


_GAUSS = [(0.5 - math.sqrt(15) / 10, 5 / 18), (0.5, 8 / 18), (0.5 + math.sqrt(15) / 10, 5 / 18)]


def _hermite(xi: float, le: float) -> tuple[np.ndarray, np.ndarray]:
    """First and second derivative [1/m, 1/m^2] of the cubic Hermite shape functions at xi in [0, 1]."""
    d1 = np.array([6 * xi * xi - 6 * xi, 3 * xi * xi - 4 * xi + 1, -6 * xi * xi + 6 * xi, 3 * xi * xi - 2 * xi])
    d2 = np.array([12 * xi - 6, 6 * xi - 4, -12 * xi + 6, 6 * xi - 2])
    d1 = d1 * np.array([1 / le, 1, 1 / le, 1])
    d2 = d2 * np.array([1 / le**2, 1 / le, 1 / le**2, 1 / le])
    return d1, d2


def _beam_operators(model) -> tuple:
    """Sparse strain operators of all beams (cached per system).

    Rows are (element, Gauss point) of every beam; D1x/D1y (D2x/D2y) map the full coordinates to the x/y
    components of r' (r'') there, scaled by sqrt(w le). Stacked as G = [D1x; D2y; D1y; -D2x], so that with
    the beam's unit tangent t per row, t_x G_top + t_y G_bottom gives [t . r'; n . r''] (axial strain and
    curvature, n = rot90(t)) in one sparse product. Returned with the beam names and first nodes, the beam
    index of each of the 2r rows, 0.5 [EA; EI] per row and the (beam x 2r) summation matrix.
    """
    mbs = model.mbs
    ops = mbs.sys.get("freqmap_beam_ops")
    if ops is not None:
        return ops
    n = int(mbs.systemData.ODE2Size())
    names, node0, rows_beam, ea, ei = [], [], [], [], []
    trip = {k: ([], [], []) for k in ("d1x", "d1y", "d2x", "d2y")}
    r = 0
    for bi, (name, beam) in enumerate(model.beams.items()):
        names.append(name)
        node0.append(beam.nodes[0])
        idx = [mbs.GetNodeODE2Index(nd) for nd in beam.nodes]
        for e in range(len(beam.nodes) - 1):
            le = float(beam.s_nodes[e + 1] - beam.s_nodes[e])
            a, b = idx[e], idx[e + 1]
            cx, cy = (a, a + 2, b, b + 2), (a + 1, a + 3, b + 1, b + 3)
            for xi, w in _GAUSS:
                h1, h2 = _hermite(xi, le)
                sc = math.sqrt(w * le)
                for key, h, cols in (("d1x", h1, cx), ("d1y", h1, cy), ("d2x", h2, cx), ("d2y", h2, cy)):
                    rr, cc, vv = trip[key]
                    rr.extend([r] * 4)
                    cc.extend(cols)
                    vv.extend((h * sc).tolist())
                rows_beam.append(bi)
                ea.append(float(beam.ea))
                ei.append(float(beam.ei))
                r += 1
    rr, cc, vv = [], [], []
    for k, (key, sign) in enumerate((("d1x", 1.0), ("d2y", 1.0), ("d1y", 1.0), ("d2x", -1.0))):
        rr.extend(i + k * r for i in trip[key][0])
        cc.extend(trip[key][1])
        vv.extend(sign * v for v in trip[key][2])
    G = sparse.csr_matrix((vv, (rr, cc)), shape=(4 * r, n))
    rows2 = np.concatenate([np.array(rows_beam, dtype=int)] * 2)
    summ = np.zeros((len(names), 2 * r))
    summ[rows2, np.arange(2 * r)] = 1.0
    w = 0.5 * np.concatenate([ea, ei])[:, None]
    ops = (names, node0, rows2, G, w, summ)
    mbs.sys["freqmap_beam_ops"] = ops
    return ops


def _beam_energies_batch(model, phis: np.ndarray) -> dict[str, np.ndarray]:
    """Linear strain energy [J] of each beam for the full-coordinate mode shapes phis (n_ode2, m).

    Axial and bending energy 0.5 (EA (t . r')^2 + EI (n . r'')^2) integrated by Gauss points about the
    straight reference (tangent t, normal n) of each beam.
    """
    names, node0, rows2, G, w, summ = _beam_operators(model)
    slopes = getattr(model, "beam_slopes", None)  # CraneModel: kept per pose (the values written to the nodes)
    t = []
    for name, nd in zip(names, node0, strict=True):  # straight beam: one tangent for all its elements
        if slopes is not None:
            sx, sy = slopes[name]
        else:
            sx, sy = model.mbs.GetNodeParameter(nd, "referenceCoordinates")[2:4]
        h = math.hypot(sx, sy)
        t.append((sx / h, sy / h))
    tr = np.array(t)[rows2]
    g = G @ phis
    h = g.shape[0] // 2
    c = tr[:, :1] * g[:h] + tr[:, 1:] * g[h:]
    e = summ @ (w * c * c)
    return dict(zip(names, e, strict=True))


def _marker_layout(mbs, marker: int) -> tuple[list, float, tuple[float, float]]:
    """Position of ``marker``: terms (node, c, S_k, S'_k) over the node's coordinate pairs (c, c + 1), the
    lateral offset t [m] and a constant part [m].

    Node marker: the node's (x, y) (a ground node: the constant part only). Marker on an ANCF cable element at local (x, t): the cubic Hermite
    interpolation r(x) of the element's positions and slopes, offset by t along the normal
    (r = sum S_k q_k, r' = sum S'_k q_k, p = r + t * rot90(r' / |r'|), Exudyn's definition, checked in
    ``tests/test_linearize.py``).
    """
    md = mbs.GetMarker(marker)
    if md["markerType"] == "NodePosition":
        nd = mbs.GetNode(md["nodeNumber"])
        if "Ground" in nd["nodeType"]:  # fixed point: no coordinates (its position is the constant term)
            return [], 0.0, (float(nd["referenceCoordinates"][0]), float(nd["referenceCoordinates"][1]))
        return [(md["nodeNumber"], 0, 1.0, 0.0)], 0.0, (0.0, 0.0)
    if md["markerType"] != "BodyPosition":  # pragma: no cover - not built by the model
        raise TypeError(f"marker {marker}: {md['markerType']}")
    od = mbs.GetObject(md["bodyNumber"])
    le = float(od["physicsLength"] if "physicsLength" in od else od["length"])
    x, t = float(md["localPosition"][0]), float(md["localPosition"][1])
    xi = x / le
    s = [1 - 3 * xi**2 + 2 * xi**3, le * (xi - 2 * xi**2 + xi**3), 3 * xi**2 - 2 * xi**3, le * (-xi**2 + xi**3)]
    sd = [(-6 * xi + 6 * xi**2) / le, 1 - 4 * xi + 3 * xi**2, (6 * xi - 6 * xi**2) / le, -2 * xi + 3 * xi**2]
    n0, n1 = od["nodeNumbers"]
    pairs = [(n0, 0), (n0, 2), (n1, 0), (n1, 2)]  # (node, first coordinate): positions, slopes
    return [(nd, c, s[k], sd[k]) for k, (nd, c) in enumerate(pairs) if s[k] or sd[k]], t, (0.0, 0.0)


def _hermite_sums(terms, vals) -> tuple[float, float, float, float]:
    """(sum S_k x_k, sum S_k y_k, sum S'_k x_k, sum S'_k y_k) over a marker's terms, x_k, y_k = vals[ix], vals[iy]."""
    x = y = dx = dy = 0.0
    for ix, iy, a, b in terms:
        vx, vy = vals[ix], vals[iy]
        x += a * vx
        y += a * vy
        dx += b * vx
        dy += b * vy
    return x, y, dx, dy


def _cylinder_length_rates(model, phis: np.ndarray, q_static: np.ndarray) -> dict[str, np.ndarray]:
    """Length change [m per unit modal amplitude] of each cylinder for the mode shapes phis (n_ode2, m).

    The exact directional derivative dL/dq . phi of the pin-to-pin length at ``q_static`` (chain rule
    through the marker positions of :func:`_marker_layout`), in plain floats. It replaced a one-sided
    finite difference, which cost four system updates per mode and was accurate to only ~2e-6.
    """
    mbs = model.mbs
    lay = mbs.sys.get("freqmap_cylinder_layout")
    if lay is None:
        cyl, idx, refs = [], [], []
        for n, sp in model.springs.items():
            if sp.kind != "cylinder":
                continue
            mks = []
            for mk in sp.markers:
                terms, t, const = _marker_layout(mbs, mk)
                mks.append(([(len(idx) + 2 * k, len(idx) + 2 * k + 1, a, b)
                             for k, (_nd, _c, a, b) in enumerate(terms)], t, const))
                for nd, c, _a, _b in terms:
                    i = mbs.GetNodeODE2Index(nd) + c
                    idx.extend((i, i + 1))
                    refs.extend(((nd, c), (nd, c + 1)))
            cyl.append((n, mks))
        nodes = list(dict.fromkeys(nd for nd, _c in refs))
        lay = mbs.sys["freqmap_cylinder_layout"] = (cyl, np.array(idx, dtype=int), nodes, refs)
    cyl, idx, nodes, refs = lay
    # absolute coordinates = reference (the node parameter: a re-pose rewrites it) + displacement
    ref = {nd: mbs.GetNodeParameter(nd, "referenceCoordinates") for nd in nodes}
    qa = [ref[nd][c] + d for (nd, c), d in zip(refs, q_static[idx].tolist(), strict=True)]
    ph = phis[idx].T.tolist()                                # per mode
    out = {}
    for n, mks in cyl:
        geo = []
        for terms, t, (cx, cy) in mks:  # position p; for an offset also the unit tangent and 1/|r'|
            px, py, rx, ry = _hermite_sums(terms, qa)
            px, py = px + cx, py + cy
            if t:
                inv = 1.0 / math.hypot(rx, ry)
                tx, ty = rx * inv, ry * inv
                px, py = px - t * ty, py + t * tx
                geo.append((px, py, tx, ty, inv))
            else:
                geo.append((px, py, 0.0, 0.0, 0.0))
        (p0x, p0y, *_), (p1x, p1y, *_) = geo
        d = math.hypot(p1x - p0x, p1y - p0y)
        ux, uy = (p1x - p0x) / d, (p1y - p0y) / d
        vals = []
        for v in ph:
            dl = 0.0
            for sign, (terms, t, _c), (_px, _py, tx, ty, inv) in zip((-1.0, 1.0), mks, geo, strict=True):
                dx, dy, drx, dry = _hermite_sums(terms, v)
                if t:  # d(t n) = t rot90((I - tau tau^T) dr' / |r'|)
                    w = tx * drx + ty * dry
                    dtx, dty = (drx - w * tx) * inv, (dry - w * ty) * inv
                    dx, dy = dx - t * dty, dy + t * dtx
                dl += sign * (ux * dx + uy * dy)
            vals.append(dl)
        out[n] = np.array(vals)
    return out


def _coordinate_groups(model) -> dict[str, np.ndarray]:
    """``model.coordinate_groups()``, cached per system (the numbering changes only with a rebuild)."""
    g = model.mbs.sys.get("freqmap_groups")
    if g is None:
        g = model.mbs.sys["freqmap_groups"] = model.coordinate_groups()
    return g


def _share_layout(model) -> tuple:
    """Per-build constants of :func:`_energy_shares_batch` (cached per system): component names and their
    (component x coordinate) indicator matrix, the tip-mass node's coordinate index, the cylinders and the
    base spring's coordinate index."""
    mbs = model.mbs
    lay = mbs.sys.get("freqmap_share_layout")
    if lay is not None:
        return lay
    groups = _coordinate_groups(model)
    n = int(mbs.systemData.ODE2Size())
    gmat = np.zeros((len(groups), n))
    for r, ix in enumerate(groups.values()):
        gmat[r, ix] = 1.0
    tip = getattr(model, "tip_node", None)
    # a tip mass on the extension's last node (no node of its own): its share is split off the extension
    tip_i = mbs.GetNodeODE2Index(tip[0]) if (tip is not None and "tip" not in groups) else None
    cyl = [n_ for n_, sp in model.springs.items() if sp.kind == "cylinder"]
    base = getattr(model, "base_spring", None)
    base_ik = (mbs.GetNodeODE2Index(base[0]) + base[1], float(base[2])) if base is not None else None
    lay = mbs.sys["freqmap_share_layout"] = (list(groups), gmat, tip_i, cyl, base_ik)
    return lay


def _energy_shares_batch(model, M: np.ndarray, K: np.ndarray, phis: np.ndarray, q_static: np.ndarray,
                         lam: np.ndarray | None = None) -> list:
    """:func:`energy_shares` for the columns of ``phis`` (n_ode2, m).

    ``lam``: the eigenvalues [rad^2/s^2] of M-normalised ``phis`` (phi^T M phi = 1), if known: the total strain
    energy is then lam / 2 (= phi^T K phi / 2) and the product K phi is skipped.
    """
    names, gmat, tip_i, cyl, base_ik = _share_layout(model)
    pm = phis * (M @ phis)
    kin_tot = pm.sum(axis=0)
    kg = (gmat @ pm) / kin_tot
    kin = dict(zip(names, kg, strict=True))
    if tip_i is not None:
        kin["tip"] = model.tip_node[1] * (phis[tip_i] ** 2 + phis[tip_i + 1] ** 2) / kin_tot
        kin["extension"] = kin.get("extension", 0.0) - kin["tip"]
    if lam is None:
        strain_tot = 0.5 * np.einsum("im,im->m", phis, K @ phis)
    else:
        strain_tot = 0.5 * np.asarray(lam, float)  # = omega^2/2 for a mass-normalised mode
    inv = 1.0 / strain_tot
    strain = {k: v * inv for k, v in _beam_energies_batch(model, phis).items()}
    dls = _cylinder_length_rates(model, phis, q_static)
    for n in cyl:
        strain[n] = (0.5 * model.springs[n].stiffness_n_m) * dls[n] ** 2 * inv
    if base_ik is not None:
        i, k = base_ik
        strain["base"] = (0.5 * k) * phis[i] ** 2 * inv
    rest = 1.0 - sum(strain.values())
    kin_l = {k: v.tolist() for k, v in kin.items()}
    strain_l = {k: v.tolist() for k, v in strain.items()}
    rest_l = rest.tolist()
    out = []
    for j in range(phis.shape[1]):
        s_j = {k: v[j] for k, v in strain_l.items()}
        s_j["pins_links"] = rest_l[j]
        out.append({"kinetic": {k: v[j] for k, v in kin_l.items()}, "strain": s_j})
    return out


def energy_shares(model, M: np.ndarray, K: np.ndarray, phi: np.ndarray, q_static: np.ndarray) -> dict:
    """Kinetic and strain energy shares [-] per component for one full-coordinate mode shape."""
    return _energy_shares_batch(model, M, K, np.asarray(phi)[:, None], q_static)[0]


def _label(shares: dict, direction: str) -> str:
    s = {k: v for k, v in shares["strain"].items()}
    k = shares["kinetic"]
    top_s = max(s, key=s.get).replace("_", "-").replace("-boom", "")
    top_k = max(k, key=k.get).replace("_", "-").replace("-boom", "")
    return f"{top_s}/{top_k} {direction}"


def _tip_direction(model, phi: np.ndarray) -> str:
    groups = _coordinate_groups(model)
    key = "tip" if "tip" in groups and len(groups["tip"]) else "extension"
    if key not in groups:
        key = next(iter(groups))
    ix = groups[key]
    if key == "tip":
        dx, dy = phi[ix[0]], phi[ix[1]]
    else:
        beam = model.beams[key]
        i0 = model.mbs.GetNodeODE2Index(beam.nodes[-1])
        dx, dy = phi[i0], phi[i0 + 1]
    return "bounce" if abs(dy) >= abs(dx) else "sway"


def modal_analysis(model, n_modes: int = 6, damped: bool = True, all_shares: bool = True) -> dict:
    """Eigen analysis at the current (static) state of ``model``.

    Returns a dict with frequencies [Hz], damping ratios [-], full mode shapes, kinds, shares, the f1
    index and label, the DOF counts and the time of the bare dense eigen solve [s]. With
    ``all_shares=False`` modes after f1 are left 'unclassified' (no energy shares).
    """
    mbs = model.mbs
    q_static = np.asarray(mbs.systemData.GetODE2Coordinates(configuration=exu.ConfigurationType.Current))
    M, K, D, N = linear_system(model, damped=damped)
    Mr, Kr = _project(model, N, M), _project(model, N, K)
    # K is symmetric to round-off (k_asymmetry ~1e-16: conservative forces at an equilibrium) and the
    # eigen solve reads only the lower triangles, so no symmetrised copies are formed; the check itself is
    # a diagnostic of the full analysis (NaN on the fast path)
    asym = float("nan")
    if all_shares:
        asym = float(np.max(np.abs(Kr - Kr.T)) / max(np.max(np.abs(Kr)), 1e-300))
    t0 = time.perf_counter()
    n_want = min(Mr.shape[0], max(n_modes, 6) + 6)
    try:
        lam, V = _eigh(Kr, Mr, n_want)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise SolverError(f"eigen solve failed at {getattr(model, 'point', None)}: {exc}") from None
    t_eig = time.perf_counter() - t0
    lam_l = lam.tolist()  # a dozen values: plain floats are cheaper than numpy calls here
    if not all(math.isfinite(x) for x in lam_l):
        raise SolverError(f"non-finite eigenvalues at {getattr(model, 'point', None)}")
    n = min(n_modes, len(lam_l))
    n_cls = len(lam_l)  # a few more than requested: f1 is found even behind spurious/rigid modes
    neg_tol = -1e-6 * max(1.0, max(abs(x) for x in lam_l))
    omega_l = [math.sqrt(x) if x > 0.0 else 0.0 for x in lam_l]
    rigid = [w / (2 * math.pi) < F_MIN_HZ or x < neg_tol for w, x in zip(omega_l, lam_l, strict=True)]
    omega = np.array(omega_l)
    freqs = omega / (2 * np.pi)
    # full-coordinate shapes of the returned modes; more columns only if f1 lies beyond them
    phis = N.T @ V[:, :n]
    kinds: list = [None] * n_cls
    shares: list = [None] * n_cls
    idx = None
    j = 0
    while j < n_cls and not (j >= n and idx is not None):
        # the next batch of modes that need shares: up to n (all_shares) or just the next one
        stop = min(n_cls, max(n, j + 1)) if all_shares else j + 1
        todo = [i for i in range(j, stop) if not rigid[i]]
        if stop > phis.shape[1]:
            phis = N.T @ V[:, :stop]
        sh = dict(zip(todo, _energy_shares_batch(model, M, K, phis[:, todo], q_static, lam[todo]), strict=True)) \
            if todo else {}
        for i in range(j, stop):
            if i >= n and idx is not None:
                break
            if rigid[i]:
                kinds[i], shares[i] = "rigid", {"kinetic": {}, "strain": {}}
            elif not all_shares and idx is not None:  # fast path: classify only up to f1
                kinds[i], shares[i] = "unclassified", {"kinetic": {}, "strain": {}}
            else:
                spurious = sh[i]["strain"].get("pins_links", 0.0) > SPURIOUS_SHARE
                kinds[i], shares[i] = ("spurious" if spurious else "structural"), sh[i]
                if idx is None and not spurious:
                    idx = i
            j = i + 1
        if not all_shares and idx is not None:
            break
    for i in range(n):  # modes after f1 on the fast path
        if kinds[i] is None:
            kinds[i], shares[i] = ("rigid", {"kinetic": {}, "strain": {}}) if rigid[i] else \
                ("unclassified", {"kinetic": {}, "strain": {}})
    if idx is None:
        raise SolverError(f"no structural mode among the lowest {n_cls} at {getattr(model, 'point', None)}")
    label = _label(shares[idx], _tip_direction(model, phis[:, idx]))
    zeta = np.zeros(n)
    if damped and D is not None and np.any(D):
        Dr = _project(model, N, D)
        zeta = _damping_ratios(0.5 * (Mr + Mr.T), 0.5 * (Kr + Kr.T), Dr, omega[:n])
    return {"frequencies_hz": freqs[:n], "damping_ratios": zeta, "mode_shapes": phis[:, :n],
            "kinds": kinds[:n], "shares": shares[:n], "f1_index": idx, "f1_hz": float(freqs[idx]),
            "label": label, "n_ode2": M.shape[0], "n_dof": Mr.shape[0], "t_eigh_s": t_eig,
            "k_asymmetry": asym, "f1_shares": shares[idx], "Mr": Mr, "Kr": Kr}


def _eigh(K: np.ndarray, M: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Lowest ``n`` eigenpairs of K v = lambda M v (dense, LAPACK sygvd; reads the lower triangles).

    The subset driver sygvx was faster (0.63 vs 0.82 ms at 97 DOF) but gave f1 2e-5 off, the stiff
    attachment springs (1e10 N/m against omega^2 ~ 400) defeat its default tolerance; sygvd agrees with
    sygv to 1e-8.
    """
    with single_thread_blas():
        w, v = sla.eigh(K, M, driver="gvd", check_finite=False)
    return w[:n], v[:, :n]


def _damping_ratios(Mr, Kr, Dr, omega) -> np.ndarray:
    """Damping ratios [-] from the complex eigenvalues of the first-order form (eq. 3.10), matched by |sigma|.

    Standard eigenproblem of [[0, I], [-M^-1 K, -M^-1 D]] (M by Cholesky), about twice as fast as the QZ
    of the pencil (A, blockdiag(I, M)); the ratios agree to the pencil's own round-off sensitivity (~1e-5:
    a 1e-15 relative perturbation of D moves them as much).
    """
    n = Mr.shape[0]
    A = np.zeros((2 * n, 2 * n))
    A[:n, n:] = np.eye(n)
    try:
        c = sla.cho_factor(Mr, check_finite=False)
        A[n:, :n] = -sla.cho_solve(c, Kr, check_finite=False)
        A[n:, n:] = -sla.cho_solve(c, Dr, check_finite=False)
        sig = sla.eigvals(A, check_finite=False, overwrite_a=True)
    except np.linalg.LinAlgError:  # pragma: no cover - M not positive definite: the pencil's QZ
        A = np.zeros((2 * n, 2 * n))
        B = np.zeros((2 * n, 2 * n))
        A[:n, n:] = np.eye(n)
        A[n:, :n] = -Kr
        A[n:, n:] = -Dr
        B[:n, :n] = np.eye(n)
        B[n:, n:] = Mr
        sig = sla.eig(A, B, right=False)
    sig = sig[np.isfinite(sig) & (np.imag(sig) >= 0)]
    mag = np.abs(sig)
    zeta = np.zeros(len(omega))
    for i, w in enumerate(omega):
        if w <= 0:
            continue
        j = int(np.argmin(np.abs(mag - w) / w))
        zeta[i] = float(-np.real(sig[j]) / max(mag[j], 1e-300))
    return zeta


# --------------------------------------------------------------------------------------------------
# Public API
# --------------------------------------------------------------------------------------------------
def linearize_model(model: CraneModel, n_modes: int = 6, damped: bool = True,
                    paths: tuple[str, ...] = ("static", "load-stepping", "dynamic-settling")) -> LinearizationResult:
    """Statics + linearisation + modes of a :class:`CraneModel` at its current operating point."""
    with single_thread_blas(), quiet_exudyn():
        t0 = time.perf_counter()
        st = solve_static(model, paths=paths)
        t1 = time.perf_counter()
        ma = modal_analysis(model, n_modes=n_modes, damped=damped)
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
    if isinstance(crane, str):
        crane = load_crane(crane)
    if tip_mass_kg is None:
        tip_mass_kg = crane.tip.gripper_rotator_mass_kg
    if check_workspace:
        kin.require_in_workspace(crane, lift_stroke_m, jib_stroke_m, extension_m, tip_mass_kg)
    pt = OperatingPoint(float(lift_stroke_m), float(jib_stroke_m), float(extension_m), float(tip_mass_kg))
    if model is None:
        model = CraneModel(crane, fidelity, pt)
    else:
        if model.crane is not crane and model.crane != crane:
            raise ValidationError("linearize: the model given belongs to another crane variant")
        model.set_point(pt)
    return linearize_model(model, n_modes=n_modes, damped=damped)


#: Passes of :func:`bench_model` (and ``freqmap bench model --repeats``).
BENCH_REPEATS = 5


def bench_model(crane_names: list[str], n_points: int = 20, fidelity: Fidelity | None = None,
                seed: int = 0, repeats: int = BENCH_REPEATS) -> list[dict]:
    """Time re-pose + static + eigen per operating point on one core.

    Each variant's ``n_points`` random operating points are run in ``repeats`` passes (each re-poses
    through all of them). Each pass is followed at once by its reference: the bare dense eigen solve of the
    same reduced M, K (the call ``modal_analysis`` makes), once on every point's matrices. The ratio of a
    pass is its time over its reference's, both measured within ~0.1 s, so a slow phase of a shared machine
    (seconds long here) moves both; ``ratio`` is the median over the passes. ``ms_per_point`` is the best
    pass (like :mod:`timeit`: noise only adds time), ``eigh_ms`` the reference of that pass.

    Returns, per variant, ``ms_per_point``, ``ms_per_point_median``, ``dof`` (after constraint
    projection), ``n_ode2``, ``eigh_ms``, ``ratio``, ``ratios`` (per pass) and, for reference,
    ``eigh_in_loop_ms`` (median of that call's time inside the timed passes, where it runs after Exudyn's
    work with colder caches; it is part of ms_per_point).
    """
    rows = []
    rng = np.random.default_rng(seed)
    for name in crane_names:
        crane = load_crane(name)
        lx, hx = crane.lift_cylinder.stroke_range_m
        ly, hy = crane.jib_cylinder.stroke_range_m
        lm, hm = crane.tip.tip_mass_range_kg
        pts = [OperatingPoint(float(rng.uniform(lx, hx)), float(rng.uniform(ly, hy)), 0.0,
                              float(rng.uniform(lm, hm))) for _ in range(n_points)]
        model = CraneModel(crane, fidelity, pts[0])
        linearize_model(model, damped=False)  # warm-up
        passes, bare, t_in, last, st = [], [], [], None, None
        with single_thread_blas():
            for _ in range(max(1, repeats)):
                mats = []
                t0 = time.perf_counter()
                for p in pts:
                    model.set_point(p)
                    st = solve_static(model)
                    last = modal_analysis(model, n_modes=6, damped=False, all_shares=False)
                    t_in.append(last["t_eigh_s"])
                    mats.append((last["Kr"], last["Mr"]))
                passes.append((time.perf_counter() - t0) / n_points)
                t1 = time.perf_counter()
                for Kr, Mr in mats:
                    _eigh(Kr, Mr, 12)  # the same call modal_analysis makes
                bare.append((time.perf_counter() - t1) / n_points)
        ratios = [a / b for a, b in zip(passes, bare, strict=True)]
        k = int(np.argmin(passes))
        rows.append({"crane": name, "n_points": n_points, "repeats": len(passes), "ms_per_point": 1e3 * passes[k],
                     "ms_per_point_median": 1e3 * float(np.median(passes)), "dof": int(last["Mr"].shape[0]),
                     "n_ode2": int(last["n_ode2"]), "eigh_ms": 1e3 * bare[k], "ratio": float(np.median(ratios)),
                     "ratios": ratios, "eigh_in_loop_ms": 1e3 * float(np.median(t_in)),
                     "static_path_last": st.path})
    return rows
