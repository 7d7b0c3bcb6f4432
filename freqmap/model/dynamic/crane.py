"""The crane in time: the :class:`~freqmap.model.CraneModel` build plus hydraulic cylinders with pressure states.

:class:`DynamicCrane` takes the *same* build the linearisation uses (booms, four-bar, extension, masses, tip
mass, the cylinders as axial spring elements between their pins), solves its statics at the pose
(:func:`solve_static`) and integrates it in time with chamber pressures p_A (piston side) and p_B (rod side)
as states of each cylinder:

* continuity, eq. 3.3-3.4: dp_A/dt = beta / V_A (Q_A - A_A ds/dt), dp_B/dt = beta / V_B (Q_B + A_B ds/dt),
  V_A = V_dead,A + A_A s, V_B = V_dead,B + A_B (s_max - s);
* a 4/3 proportional valve: P->A and B->T for an opening u > 0, P->B and A->T for u < 0, each edge an
  orifice (eq. 3.2) scaled from the catalogue point, Q = Q_N |u| sign(dp) sqrt(|dp| / dp_N)
  (:func:`orifice_flow_m3_s`); supply ``hydraulics.supply_pressure_pa``, tank ``valves.tank_pressure_pa``;
* the spool follows the command with a first-order lag of ``valves.spool_bandwidth_hz`` (exact
  discretisation per step); command [V] -> opening u in [-1, 1] through ``valves.command_range_v``;
* a chamber that ``hydraulics.trapped_chambers`` leaves open ('piston' or 'rod') is on a soft line
  (:data:`SOFT_LINE_VOLUME_M3`), so that the closed-valve stiffness is the one the map assumes. Where that
  soft chamber carries the cylinder's static load (a jib cylinder in tension with 'piston' trapped), the
  trapped chamber is what stiffens the cylinder in both directions: at tank pressure it would cavitate at the
  first 0.2 MPa of a load increase and the cylinder would run away on its soft line. Assumption: there the
  trapped chamber starts at a back pressure of :data:`SOFT_LINE_BACK_PRESSURE_FRACTION` x the supply
  (5.25 MPa at 21 MPa; the soft line holds the load plus that), as a circuit that holds the load through a
  soft, pressurised line must; the closed-valve stiffness stays the map's;
* the limits of :mod:`freqmap.model.dynamic.hydraulics`: a cavitation floor at the vapour pressure (oil mass
  conserved), port relief valves, end stops at both stroke ends and cushions where the variant has them.

How the pressures are integrated with the structure (one step h): the volume term of eq. 3.4 is what makes
the oil a spring; it is integrated *implicitly with the structure*: the cylinder's spring element gets, at
the start of every step, the force of the current pressures (``force``, tension p_B A_B - p_A A_A), the
instantaneous oil stiffness k = beta (A_A^2/V_A + A_B^2/V_B) and the current length as reference length, so
the solver's force at the end of the step is the force of the pressures after the step's volume change, to
first order in the stroke change (exactly the linear term; the next step starts from the exact update).
The flow term is integrated per chamber by an implicit Euler step solved in closed form (a quadratic in
sqrt(dp)), stable for any h even at a vanishing pressure drop. With the valve closed the cylinder is thus
exactly the closed-valve spring of the linearisation (:func:`freqmap.model.hydraulic_stiffness_n_m`), and
a model at rest in its static equilibrium stays there.

Exudyn's own ``HydraulicActuatorSimple`` (pressures as ODE1 coordinates) was tried first: with a fixed 2 ms
step its Newton iteration failed within 0.1 s on TJ71F72 (the trapezoidal ODE1 part does not damp the stiff
oil/joint-spring coupling), and with adaptive step reduction it ran about 4x slower than real time.

Time integration: Exudyn's implicit generalised-alpha solver (``MainSolverImplicitSecondOrder``) with a fixed
step (:class:`TimeIntegration`; default 2 ms, spectral radius 0.8). The structure is stiff (the joint
springs of ``Fidelity.rigid_stiffness_n_m`` ring at kHz), so only an implicit method can take steps set by
the physics of interest (f1 of 1-5 Hz, a 6 Hz spool); the numerical damping removes the kHz joint modes and
leaves f1 alone (period error ~ (omega h)^2 / 12 < 0.1 %). The caller advances the model in intervals (a
controller sample, :meth:`DynamicCrane.advance`): one ``SolveSteps`` call per interval, Python only in the
per-step hydraulic update.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import exudyn as exu
import numpy as np
from exudyn.itemInterface import LoadForceVector, MarkerNodePosition

from freqmap.errors import SolverError, ValidationError
from freqmap.model.analysis.statics import solve_static
from freqmap.model.core.hydraulics import chamber_pressures_pa
from freqmap.model.core.parameters import Fidelity, OperatingPoint
from freqmap.model.core.quiet import quiet_exudyn
from freqmap.model.dynamic.hydraulics import (
    CylinderLimits,
    cylinder_limits,
    end_stop,
    relief_step,
    volume_step,
)
from freqmap.model.planar.build import CraneModel
from freqmap.variants import CraneVariant, Cylinder, Valves

__all__ = [
    "CYLINDERS",
    "DEFAULT_SPECTRAL_RADIUS",
    "DEFAULT_STEP_S",
    "NEWTON_ABSOLUTE_TOLERANCE",
    "SAMPLE_FIELDS",
    "SOFT_LINE_BACK_PRESSURE_FRACTION",
    "SOFT_LINE_VOLUME_M3",
    "DynamicCrane",
    "TimeIntegration",
    "orifice_flow_m3_s",
    "spool_opening",
]

#: Default integration step [s]: 100+ steps per period of f1 <= 5 Hz, 25 per spool time constant (6 Hz).
DEFAULT_STEP_S = 0.002
#: Generalised-alpha spectral radius at infinity [-]: damps the kHz joint-spring modes, not f1.
DEFAULT_SPECTRAL_RADIUS = 0.8
#: Volume [m^3] that stands for a soft line on a chamber the valve does not trap (stiffness ~1e-4 of a trapped one).
SOFT_LINE_VOLUME_M3 = 10.0
#: Back pressure of a trapped chamber whose cylinder's load sits on the soft line, as a fraction of the supply
#: pressure (module docstring; assumption: keeps the jib's piston chamber off the vapour pressure in the raw
#: step, whose dynamic tension pulls it down by 4 MPa).
SOFT_LINE_BACK_PRESSURE_FRACTION = 0.25
#: Absolute Newton tolerance of the time integration (the statics' 1e-2 N floor, docs/exudyn-notes.md,
#: "Static solver settings"; Exudyn's default 1e-10 lies below the residual's round-off).
NEWTON_ABSOLUTE_TOLERANCE = 1e-2
CYLINDERS = ("lift_cylinder", "jib_cylinder")
#: Fields of :meth:`DynamicCrane.sample`, in order (SI units in the names).
SAMPLE_FIELDS = ("time_s", "lift_stroke_m", "jib_stroke_m", "lift_pressure_a_pa", "lift_pressure_b_pa",
                 "jib_pressure_a_pa", "jib_pressure_b_pa", "tip_x_m", "tip_y_m", "tip_acceleration_y_m_s2",
                 "lift_spool", "jib_spool", "tip_mass_kg", "hydraulic_energy_j")


@dataclass(frozen=True)
class TimeIntegration:
    """Fixed-step implicit time integration settings.

    Parameters
    ----------
    step_s : float
        Integration step [s], in [1e-4, 0.01].
    spectral_radius : float
        Generalised-alpha spectral radius at infinity [-], in [0.5, 1) (index-3 constraints need < 1).
    """

    step_s: float = DEFAULT_STEP_S
    spectral_radius: float = DEFAULT_SPECTRAL_RADIUS

    def __post_init__(self) -> None:
        if not (1e-4 <= self.step_s <= 0.01):
            raise ValidationError(f"step_s = {self.step_s!r} s is outside the allowed range [0.0001, 0.01] s")
        if not (0.5 <= self.spectral_radius < 1.0):
            raise ValidationError(f"spectral_radius = {self.spectral_radius!r} is outside the allowed range [0.5, 1)")


def spool_opening(command_v: float, valves: Valves) -> float:
    """Relative spool opening u [-] in [-1, 1] commanded by ``command_v`` [V] (``valves.command_range_v``)."""
    lo, hi = valves.command_range_v
    u = command_v / hi if command_v >= 0.0 else -command_v / lo
    return min(1.0, max(-1.0, u))


def orifice_flow_m3_s(opening: float, pressure_drop_pa: float, nominal_flow_m3_s: float,
                      nominal_pressure_drop_pa: float) -> float:
    """Flow [m^3/s] through one metering edge: Q = Q_N |u| sign(dp) sqrt(|dp| / dp_N) (eq. 3.2 scaled).

    Parameters
    ----------
    opening : float
        Relative opening |u| [-].
    pressure_drop_pa : float
        Pressure drop over the edge [Pa].
    nominal_flow_m3_s, nominal_pressure_drop_pa : float
        Catalogue point: flow [m^3/s] at full opening and pressure drop [Pa].
    """
    dp = pressure_drop_pa
    return abs(opening) * nominal_flow_m3_s * math.copysign(math.sqrt(abs(dp) / nominal_pressure_drop_pa), dp)


def _implicit_orifice_pressure_pa(p_pa: float, source_pa: float, c: float) -> float:
    """One implicit Euler step of dp/dt = g sign(P0 - p) sqrt(|P0 - p|) from p [Pa]: p' = p + c sqrts(P0 - p').

    ``c`` = h beta / V x Q_N |u| / sqrt(dp_N) [sqrt(Pa)], >= 0 (flow from the source at ``source_pa``
    into the chamber is positive). With x = sqrt(|P0 - p'|) the step is a quadratic in x (closed form).
    """
    d = source_pa - p_pa
    x = 0.5 * (-c + math.sqrt(c * c + 4.0 * abs(d)))
    return source_pa - x * x if d >= 0.0 else source_pa + x * x


def _initial_pressures_pa(cyl: Cylinder, tension_n: float, tank_pa: float, trapped: str = "both",
                          back_pressure_pa: float = 0.0) -> tuple[float, float]:
    """Chamber pressures (p_A, p_B) [Pa] with p_B A_B - p_A A_A = tension: the unloaded chamber at tank, or at
    ``back_pressure_pa`` where the load sits on the soft line (module docstring)."""
    if trapped == "piston" and tension_n > 0.0:  # the load on the soft rod line, the trapped piston side holds
        return back_pressure_pa, (tension_n + back_pressure_pa * cyl.piston_area_m2) / cyl.rod_side_area_m2
    if trapped == "rod" and tension_n < 0.0:
        return (-tension_n + back_pressure_pa * cyl.rod_side_area_m2) / cyl.piston_area_m2, back_pressure_pa
    return chamber_pressures_pa(cyl, -tension_n, tank_pa)


def _hose_volumes_m3(cyl: Cylinder, trapped: str) -> tuple[float, float]:
    """Dead volumes (A, B) [m^3]; a chamber the valve does not trap gets the soft line."""
    va, vb = cyl.dead_volume_piston_m3, cyl.dead_volume_rod_m3
    if trapped == "piston":
        vb = SOFT_LINE_VOLUME_M3
    elif trapped == "rod":
        va = SOFT_LINE_VOLUME_M3
    return va, vb


@dataclass
class _Actuator:
    """One hydraulic cylinder on its spring element: pressures [Pa], areas, volumes, spool."""

    name: str
    obj: int  # the spring element
    area_a_m2: float
    area_b_m2: float
    dead_a_m3: float
    dead_b_m3: float
    min_length_m: float
    stroke_max_m: float
    nominal_flow_m3_s: float
    p_a: float
    p_b: float
    limits: CylinderLimits
    base_damping_n_s_m: float
    length_m: float = 0.0
    spool: float = 0.0
    target: float = 0.0
    void_a: float = 0.0  # cavitated volume [m^3] of each chamber (oil mass conserved)
    void_b: float = 0.0
    energy_j: float = 0.0  # supply energy into the cylinder's valve, p_s Q_P integrated [J]
    damping_set: float = -1.0  # damping [N s/m] last written to the spring element
    rate_m_s: float = 0.0  # stroke rate over the last step [m/s]
    contact: int = 0  # end stop: -1 at zero stroke, +1 at full stroke, 0 free

    def volumes_m3(self, length_m: float) -> tuple[float, float]:
        """Chamber volumes [m^3]; never below 1 % of the dead volume (an end-stop penetration of a few mm
        at a tiny dead volume would otherwise empty a chamber)."""
        s = length_m - self.min_length_m
        va = self.dead_a_m3 + self.area_a_m2 * s
        vb = self.dead_b_m3 + self.area_b_m2 * (self.stroke_max_m - s)
        return max(va, 0.01 * self.dead_a_m3, 1e-7), max(vb, 0.01 * self.dead_b_m3, 1e-7)

    def tension_n(self) -> float:
        """Cylinder force [N], tension positive (Exudyn's spring convention)."""
        return self.p_b * self.area_b_m2 - self.p_a * self.area_a_m2


class DynamicCrane:
    """A crane variant at an operating point, in time, with both cylinders hydraulic.

    Parameters
    ----------
    crane : CraneVariant
        Must have a ``[valves]`` section.
    point : OperatingPoint
        Pose and total tip mass; the simulation starts from its static equilibrium.
    fidelity : Fidelity, optional
    integration : TimeIntegration, optional

    Raises
    ------
    ValidationError
        The variant has no valve data.
    SolverError
        The statics or the solver initialisation fail.
    """

    def __init__(self, crane: CraneVariant, point: OperatingPoint, fidelity: Fidelity | None = None,
                 integration: TimeIntegration | None = None) -> None:
        if crane.valves is None:
            raise ValidationError(f"{crane.name}: the variant has no [valves] section (tank pressure, command "
                                  "range, nominal flows, spool bandwidth); the time simulation needs it")
        self.crane = crane
        self.valves = crane.valves
        self.integration = integration or TimeIntegration()
        self.model = CraneModel(crane, fidelity, point)
        with quiet_exudyn():
            self.static = solve_static(self.model)
            self._swap_cylinders()
        self._tip_obj = self.model.tip_mass()[0]
        self._tip_mass_kg = float(point.tip_mass_kg)
        self._spool_factor = 1.0 - math.exp(-2.0 * math.pi * self.valves.spool_bandwidth_hz * self.integration.step_s)
        self._interrupted = False
        self._init_solver()

    # ------------------------------------------------------------------ build
    def _swap_cylinders(self) -> None:
        """Cylinders get pressure states balancing the static force; a tip load; the static state kept."""
        m, c, v = self.model, self.crane, self.valves
        flows = {"lift_cylinder": v.lift_nominal_flow_m3_s, "jib_cylinder": v.jib_nominal_flow_m3_s}
        self.actuators: dict[str, _Actuator] = {}
        for name in CYLINDERS:
            cyl: Cylinder = getattr(c, name)
            trapped = c.hydraulics.trapped_chambers
            pa, pb = _initial_pressures_pa(cyl, m.spring_tension_n(name), v.tank_pressure_pa, trapped,
                                           SOFT_LINE_BACK_PRESSURE_FRACTION * c.hydraulics.supply_pressure_pa)
            va, vb = _hose_volumes_m3(cyl, trapped)
            act = _Actuator(name, m.springs[name].obj, cyl.piston_area_m2, cyl.rod_side_area_m2, va, vb,
                            cyl.min_length_m, cyl.stroke_max_m, flows[name], pa, pb,
                            cylinder_limits(cyl, c.hydraulics), c.damping.cylinder_damping_n_s_m,
                            m.spring_length_m(name))
            self.actuators[name] = act
            self._write_spring(act)
        self.static_lengths_m = {n: a.length_m for n, a in self.actuators.items()}
        mbs = m.mbs
        sd = mbs.systemData
        q_static = np.array(sd.GetODE2Coordinates(exu.ConfigurationType.Initial))
        self.tip_node = int(mbs.GetObjectParameter(m.tip_mass()[0], "nodeNumber"))
        self._tip_load = mbs.AddLoad(LoadForceVector(markerNumber=mbs.AddMarker(
            MarkerNodePosition(nodeNumber=self.tip_node)), loadVector=[0.0, 0.0, 0.0]))
        mbs.Assemble()  # resets the initial state from the nodes: put the static state back
        sd.SetODE2Coordinates(q_static, exu.ConfigurationType.Initial)
        sd.SetODE2Coordinates_t(np.zeros_like(q_static), exu.ConfigurationType.Initial)

    def _write_spring(self, act: _Actuator, rate_m_s: float = 0.0) -> None:
        """The step's spring: force of the current pressures at the current length, oil stiffness (eq. 3.4;
        none from a cavitated chamber), plus the end stop or cushion (:mod:`freqmap.model.dynamic.hydraulics`)."""
        va, vb = act.volumes_m3(act.length_m)
        beta = self.crane.hydraulics.beta_eff_pa
        k = beta * ((0.0 if act.void_a > 0.0 else act.area_a_m2**2 / va)
                    + (0.0 if act.void_b > 0.0 else act.area_b_m2**2 / vb))
        stop = end_stop(act.length_m - act.min_length_m, rate_m_s, act.stroke_max_m, act.limits)
        act.contact = stop.contact
        mbs = self.model.mbs
        mbs.SetObjectParameter(act.obj, "referenceLength", act.length_m)
        mbs.SetObjectParameter(act.obj, "stiffness", k + stop.stiffness_n_m)
        mbs.SetObjectParameter(act.obj, "force", act.tension_n() + stop.tension_n)
        damping = act.base_damping_n_s_m + stop.damping_n_s_m
        if damping != act.damping_set:  # rarely changes: skip the parameter write
            mbs.SetObjectParameter(act.obj, "damping", damping)
            act.damping_set = damping

    def _settings(self) -> exu.SimulationSettings:
        sim = exu.SimulationSettings()
        ti = sim.timeIntegration
        ti.numberOfSteps = 1
        ti.endTime = self.integration.step_s
        ti.verboseMode = 0
        ti.generalizedAlpha.spectralRadius = self.integration.spectral_radius
        ti.generalizedAlpha.computeInitialAccelerations = True
        ti.newton.useModifiedNewton = True
        # Exudyn keeps the mass matrices it deems constant (mass points among them) from the solver's start;
        # set_tip_mass_kg changes the tip's mass during the run, so they are recomputed every step. Measured
        # on TJ71F72 (225 -> 800 kg at mid pose): with the reuse the weight changed but not the inertia (it rang
        # at the empty crane's 1.82 Hz, the linearised f1 at 800 kg is 1.21 Hz); the cost is within the timing
        # noise of this host (0.95-1.11x over a 4 s run).
        ti.reuseConstantMassMatrix = False
        # Measured on TJ71F72 at 2 ms: with adaptiveStep = False the modified Newton iteration needs 30-50
        # iterations per step and fails within 0.3 s even for the model at rest; with it on, 1.2 iterations
        # per step and the step stays at h (a reduced step only after a failed Newton, then it grows back).
        ti.adaptiveStep = True
        ti.newton.absoluteTolerance = NEWTON_ABSOLUTE_TOLERANCE
        sim.solution.file.write = False
        sim.linearSolver.solverType = exu.LinearSolverType.EigenDense
        sim.show.statistics = False
        sim.show.computationTime = False
        return sim

    def _init_solver(self) -> None:
        self._sim = self._settings()
        self._solver = exu.MainSolverImplicitSecondOrder()
        self.model.mbs.SetPreStepUserFunction(self._pre_step)
        with quiet_exudyn():
            ok = self._solver.InitializeSolver(self.model.mbs, self._sim)
        if not ok:
            raise SolverError(f"{self.crane.name}: the time integrator did not initialise")  # pragma: no cover
        self.steps = 0

    # ------------------------------------------------------------------ stepping
    def _pre_step(self, mbs: exu.MainSystem, t: float) -> bool:
        """Hydraulic update at the start of a step (never raises into Exudyn: a Ctrl-C is noted and re-raised
        by :meth:`advance` after the interval)."""
        try:
            for act in self.actuators.values():
                self._hydraulic_step(act, mbs)
        except KeyboardInterrupt:
            self._interrupted = True
        return True

    def _hydraulic_step(self, act: _Actuator, mbs: exu.MainSystem) -> None:
        """Volume term of the last step (exact update, cavitation floor), spool lag, implicit flow step,
        relief valves, the next spring."""
        beta, h = self.crane.hydraulics.beta_eff_pa, self.integration.step_s
        pv = act.limits.vapour_pressure_pa
        length = float(mbs.GetObjectOutput(act.obj, exu.OutputVariableType.Distance))
        va, vb = act.volumes_m3(act.length_m)
        dl = length - act.length_m
        # eq. 3.4, dV/dt term over the last step; below the vapour pressure the chamber cavitates
        act.p_a, act.void_a = volume_step(act.p_a, act.void_a, act.area_a_m2 * dl, va, beta, pv)
        act.p_b, act.void_b = volume_step(act.p_b, act.void_b, -act.area_b_m2 * dl, vb, beta, pv)
        act.length_m = length
        act.spool += self._spool_factor * (act.target - act.spool)
        u = act.spool
        va, vb = act.volumes_m3(length)
        if u != 0.0:
            v = self.valves
            g = h * act.nominal_flow_m3_s * abs(u) / math.sqrt(v.nominal_pressure_drop_pa)
            ps, pt = self.crane.hydraulics.supply_pressure_pa, v.tank_pressure_pa
            # eq. 3.4 flow terms with eq. 3.2 edges: u > 0 P->A, B->T; u < 0 P->B, A->T
            act.p_a, act.void_a, qa = self._edge_step(act.p_a, act.void_a, ps if u > 0 else pt, g, va)
            act.p_b, act.void_b, qb = self._edge_step(act.p_b, act.void_b, pt if u > 0 else ps, g, vb)
            act.energy_j += ps * max(qa if u > 0 else qb, 0.0)  # supply energy p_s Q_P h [J]
        lim = act.limits
        act.p_a = relief_step(act.p_a, va, beta, h, lim.relief_pressure_pa, lim.relief_override_pa,
                              act.nominal_flow_m3_s)[0]
        act.p_b = relief_step(act.p_b, vb, beta, h, lim.relief_pressure_pa, lim.relief_override_pa,
                              act.nominal_flow_m3_s)[0]
        act.rate_m_s = dl / h  # the last step's mean stroke rate
        self._write_spring(act, act.rate_m_s)

    def _edge_step(self, p_pa: float, void_m3: float, source_pa: float, g: float,
                   v_m3: float) -> tuple[float, float, float]:
        """One step of the flow through a metering edge from ``source_pa`` into a chamber: pressure [Pa],
        void [m^3] and the step's inflow volume [m^3]. A full chamber: the implicit orifice step; a cavitated
        one sits at the vapour pressure, so its inflow is explicit and fills the void first."""
        beta = self.crane.hydraulics.beta_eff_pa
        if void_m3 > 0.0:
            pv = p_pa
            d = source_pa - pv
            q = g * math.copysign(math.sqrt(abs(d)), d)
            p_new, void_new = volume_step(pv, void_m3, -q, v_m3, beta, pv)
            return p_new, void_new, q
        p_new = _implicit_orifice_pressure_pa(p_pa, source_pa, g * beta / v_m3)
        return p_new, 0.0, (p_new - p_pa) * v_m3 / beta

    @property
    def time_s(self) -> float:
        """Current simulation time [s]."""
        return float(self._solver.it.currentTime)

    def set_valve_commands_v(self, lift_v: float, jib_v: float) -> None:
        """Valve commands [V] held until the next call (the spools follow with their lag)."""
        self.actuators["lift_cylinder"].target = spool_opening(float(lift_v), self.valves)
        self.actuators["jib_cylinder"].target = spool_opening(float(jib_v), self.valves)

    def set_tip_force_n(self, fx_n: float, fy_n: float) -> None:
        """External force [N] on the tip J5 (global x, y), held until changed (pluck tests)."""
        self.model.mbs.SetLoadParameter(self._tip_load, "loadVector", [float(fx_n), float(fy_n), 0.0])

    @property
    def tip_mass_kg(self) -> float:
        """Total tip mass [kg] now (gripper, rotator and payload; :meth:`set_tip_mass_kg`)."""
        return self._tip_mass_kg

    def set_tip_mass_kg(self, mass_kg: float) -> None:
        """Change the total tip mass [kg] from the next step on (a grab adds the log's mass, a release removes it).

        The tip node keeps its position and velocity (the log is picked up at rest relative to the grapple,
        a perfectly plastic grab at the grapple's speed); its weight changes with the mass (the gravity load
        is mass-proportional), so the cylinders take the new load through the oil: a sudden change rings the
        crane like a load step, a change spread over a few samples (call this once per sample) lifts the log
        off the ground. The solver recomputes the mass matrix every step (``reuseConstantMassMatrix`` off), so
        the inertia follows the weight: checked against a fresh static solve and the linearised f1 at the new
        mass, ``tests/model/dynamic``.

        Raises
        ------
        ValidationError
            ``mass_kg`` not finite or outside [0, 1e4] kg.
        """
        m = float(mass_kg)
        if not (math.isfinite(m) and 0.0 <= m <= 1e4):
            raise ValidationError(f"tip mass = {mass_kg!r} kg is outside the allowed range [0, 10000] kg "
                                  "(total tip mass: gripper, rotator and payload, in kg)")
        self.model.mbs.SetObjectParameter(self._tip_obj, "mass", m + self.model.layout.tip_node_kg)
        self._tip_mass_kg = m

    def advance(self, duration_s: float) -> None:
        """Integrate ``duration_s`` [s] (a whole number of steps) with the current commands.

        Raises
        ------
        SolverError
            The Newton iteration failed.
        KeyboardInterrupt
            Ctrl-C arrived during the interval.
        """
        h = self.integration.step_s
        n = int(round(duration_s / h))
        if n < 1 or abs(n * h - duration_s) > 1e-9 * max(1.0, duration_s):
            raise ValidationError(f"duration_s = {duration_s!r} s is not a positive multiple of the step {h} s")
        self.steps += n
        self._solver.it.endTime = self.steps * h
        with quiet_exudyn():
            ok = self._solver.SolveSteps(self.model.mbs, self._sim)
        if self._interrupted:
            self._interrupted = False
            raise KeyboardInterrupt
        if not ok:
            raise SolverError(f"{self.crane.name}: time integration failed at t = {self.time_s:.4f} s "
                              f"(step {h} s)")

    # ------------------------------------------------------------------ outputs
    def pressures_pa(self) -> np.ndarray:
        """Chamber pressures [Pa] at the current state: lift p_A, p_B, jib p_A, p_B (the last step's volume
        change included)."""
        beta = self.crane.hydraulics.beta_eff_pa
        out = []
        for name in CYLINDERS:
            act = self.actuators[name]
            va, vb = act.volumes_m3(act.length_m)
            pv = act.limits.vapour_pressure_pa
            dl = float(self.model.mbs.GetObjectOutput(act.obj, exu.OutputVariableType.Distance)) - act.length_m
            out += [volume_step(act.p_a, act.void_a, act.area_a_m2 * dl, va, beta, pv)[0],
                    volume_step(act.p_b, act.void_b, -act.area_b_m2 * dl, vb, beta, pv)[0]]
        return np.array(out)

    def hydraulic_energy_j(self) -> float:
        """Energy [J] the supply has delivered to both valves since the start: p_s Q_P integrated (a constant-
        pressure supply at ``hydraulics.supply_pressure_pa``)."""
        return sum(a.energy_j for a in self.actuators.values())

    def stroke_m(self, name: str) -> float:
        """Current stroke [m] of cylinder ``name`` (pin-to-pin length minus the zero-stroke length)."""
        act = self.actuators[name]
        return float(self.model.mbs.GetObjectOutput(act.obj, exu.OutputVariableType.Distance)) - act.min_length_m

    def stroke_rate_m_s(self, name: str) -> float:
        """Stroke rate [m/s] of cylinder ``name`` over the last integration step (positive extending)."""
        return self.actuators[name].rate_m_s

    def tip_position_m(self) -> np.ndarray:
        """Tip J5 position [m] (x, y)."""
        return np.asarray(self.model.mbs.GetNodeOutput(self.tip_node, exu.OutputVariableType.Position))[:2]

    def sample(self) -> tuple[float, ...]:
        """The current state as plain floats, in the order of :data:`SAMPLE_FIELDS`."""
        mbs = self.model.mbs
        p = self.pressures_pa()
        tip = mbs.GetNodeOutput(self.tip_node, exu.OutputVariableType.Position)
        acc = mbs.GetNodeOutput(self.tip_node, exu.OutputVariableType.Acceleration)
        return (self.time_s, self.stroke_m("lift_cylinder"), self.stroke_m("jib_cylinder"), float(p[0]),
                float(p[1]), float(p[2]), float(p[3]), float(tip[0]), float(tip[1]), float(acc[1]),
                self.actuators["lift_cylinder"].spool, self.actuators["jib_cylinder"].spool, self._tip_mass_kg,
                self.hydraulic_energy_j())
