"""Modes of the 3D crane by family: vertical (luffing plane) and lateral (out of plane) (:func:`linearize_spatial`).

1. Statics at the commanded strokes (:func:`freqmap.model.solve_static`; the loads are in the luffing plane,
   so the static state is planar).
2. M, K at the static state (Exudyn's assembly, as :mod:`freqmap.model.analysis.linear_system`; the tangent stiffness
   is Exudyn's analytic Jacobian with the lug nodes' angle columns from central differences,
   :func:`hybrid_tangent`) and the constraint nullspace. All constraints of the 3D model fix one coordinate
   or tie two coordinates of coincident nodes, so the nullspace basis is built directly (one row per group of tied coordinates,
   entries 1/sqrt(group size): orthonormal, the same space as the SVD's; :func:`selection_nullspace`).
3. The structure and its loads are symmetric about the luffing plane, so at a planar static state M and K
   do not couple the in-plane coordinates (x, y, angle z) with the out-of-plane ones (z, angles x and y).
   The two blocks are solved separately (half the size each, about a quarter of the work of one solve);
   the coupling is measured and, above ``COUPLING_TOL``, one full solve is done instead and each mode is
   assigned to the family holding most of its kinetic energy (the in-plane mass share).
4. Shares per mode: kinetic by component; elastic strain energy in each beam (element strains of the
   geometrically exact beam about the reference: Gamma = R^T (dr' + r' x dtheta), kappa = R^T dtheta'), in
   every spring (1/2 k dL^2, dL from a central difference of Exudyn's marker positions along the mode), in
   the slew drive and the base springs (1/2 k dpsi^2); the geometric stiffness of the preloads is reported
   apart ('geometric': lambda/2 minus the elastic sum, as a share of it). Lateral modes are 'slew drive' when the slew spring holds at least
   ``SLEW_SHARE_LABEL`` of the strain energy, else 'boom bending/torsion' (or 'base roll').
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field

import exudyn as exu
import numpy as np
import scipy.linalg as sla
import scipy.sparse as sparse

from freqmap.errors import SolverError
from freqmap.model.analysis.modes import F_MIN_HZ, SPURIOUS_SHARE, lowest_eigenpairs
from freqmap.model.analysis.statics import STATIC_PATHS, solve_static, static_solver_settings
from freqmap.model.core.blas import single_thread_blas
from freqmap.model.core.parameters import Fidelity, resolve_point
from freqmap.model.core.quiet import quiet_exudyn
from freqmap.model.spatial.model import SpatialCraneModel
from freqmap.variants import CraneVariant

__all__ = ["COUPLING_TOL", "FAMILIES", "FD_STEP", "SLEW_SHARE_LABEL", "SpatialLinearizationResult",
           "hybrid_tangent", "linearize_3d", "linearize_spatial", "selection_nullspace",
           "spatial_energy_shares", "spatial_matrices", "tangent_stiffness"]

#: Largest relative in-plane/out-of-plane coupling of K and M for the two block solves.
COUPLING_TOL = 1e-9
#: A lateral mode with at least this strain-energy share in the slew drive is labelled 'slew drive'.
SLEW_SHARE_LABEL = 0.5
#: The mode families.
FAMILIES = ("vertical", "lateral")
#: Modes solved per family beyond the requested ones (rigid and spurious modes may come first).
EXTRA_MODES = 4
_SIM = None
#: Nullspaces by constraint Jacobian (the model is rebuilt per point; the constraints repeat per extension)
_NULLSPACES: dict = {}


def _sim() -> exu.SimulationSettings:
    global _SIM
    if _SIM is None:
        _SIM = static_solver_settings()
    return _SIM


def selection_nullspace(C: np.ndarray) -> np.ndarray | None:
    """Orthonormal nullspace basis (rows) of C^T q = 0 for constraints that fix or tie single coordinates.

    Every column of ``C`` (n x n_constraints) must have one non-zero (a fixed coordinate) or two of opposite
    sign and equal size (two coordinates tied). Coordinates tied together form a group; a group containing
    a fixed coordinate is removed; every other group gives one basis row with entries 1/sqrt(size).
    Returns None if C has another structure (the caller then uses an SVD).
    """
    n = C.shape[0]
    parent = list(range(n))

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    fixed = set()
    rr, cc = np.nonzero(C.T)  # by constraint, then coordinate
    bounds = np.searchsorted(rr, np.arange(C.shape[1] + 1))
    for j in range(C.shape[1]):
        nz = cc[bounds[j]:bounds[j + 1]]
        if len(nz) == 1:
            fixed.add(int(nz[0]))
        elif len(nz) == 2 and C[nz[0], j] == -C[nz[1], j] != 0.0:
            a, b = find(int(nz[0])), find(int(nz[1]))
            parent[a] = b
        else:
            return None
    dead = {find(i) for i in fixed}
    groups: dict[int, list[int]] = {}
    for i in range(n):
        r = find(i)
        if r not in dead:
            groups.setdefault(r, []).append(i)
    N = np.zeros((len(groups), n))
    for row, idx in enumerate(sorted(groups.values())):
        N[row, idx] = 1.0 / math.sqrt(len(idx))
    return N


#: Step [m or rad] of the central differences of the tangent stiffness.
FD_STEP = 1e-7


def _colour(nodes, links: dict[int, set[int]]) -> list[tuple[list[int], set[int]]]:
    """Greedy distance-2 colouring of ``nodes`` in the given order: no two nodes of a colour act on a common
    node (``links[n]``: the nodes whose forces node n's coordinates reach). Returns (members, covered) per colour."""
    colours: list[tuple[list[int], set[int]]] = []
    for nd in nodes:
        for members, covered in colours:
            if not (links[nd] & covered):
                members.append(nd)
                covered.update(links[nd])
                break
        else:
            colours.append(([nd], set(links[nd])))
    return colours


def _fd_groups(model: SpatialCraneModel) -> list[list[tuple[int, list[int]]]]:
    """Column groups of the tangent's differences: per group, (perturbed column, rows it can change).

    Nodes are coloured so that no two nodes of a colour act on a common node (a distance-2 colouring of
    the coupling graph ``builder.node_links``: elements and connectors); the same coordinate of all nodes
    of a colour is then perturbed at once (Curtis-Powell-Reid), each row seeing one perturbation only.
    """
    mbs = model.mbs
    links = model.builder.node_links
    info = {}
    for nd in links:
        i0 = mbs.GetNodeODE2Index(nd)
        info[nd] = (i0, len(mbs.GetNodeParameter(nd, "referenceCoordinates")))
    colours = _colour(sorted(links, key=lambda x: -len(links[x])), links)
    groups = []
    for members, _cov in colours:
        for k in range(6):
            g = []
            for nd in members:
                i0, nc = info[nd]
                if k < nc:
                    rows = [info[o][0] + j for o in sorted(links[nd]) for j in range(info[o][1])]
                    g.append((i0 + k, rows))
            if g:
                groups.append(g)
    return groups


def tangent_stiffness(model: SpatialCraneModel, solver: exu.MainSolverStatic, n: int) -> np.ndarray:
    """Tangent stiffness K = -d(residual)/dq [N/m, N, N m/rad] by central differences of Exudyn's ODE2
    right-hand side at the current state, symmetrised.

    Exudyn's analytic Jacobian of this model is symmetric but not the tangent of its own residual: with
    ``MarkerBodyPosition`` lugs on ``ObjectBeamGeometricallyExact`` elements and large pin forces it made
    the vertical f1 up to 0.65 % high against the planar model; a central difference of the residual agrees
    with the planar model within 0.2 % on every variant (docs/exudyn-notes.md, "Tangent of the 3D model").
    Central differences (step ``FD_STEP``): truncation ~ h^2 (negligible), round-off ~ eps |f| / h.
    Forward differences were tried and rejected: their O(h) error (h/2 times the stiff springs' second
    derivatives, ~1e3 N/m at h = 1e-7) left negative eigenvalues, and h = 1e-9 left noise. Columns are
    grouped (:func:`_fd_groups`), so a few dozen residual pairs do instead of one per coordinate. The
    structure is symmetric about the luffing plane, so at a planar state no entry couples in-plane and
    out-of-plane coordinates; those entries (round-off only) are set to zero.
    """
    if model.fd_groups is None:  # per build
        model.fd_groups = _fd_groups(model)
    K = _fd_columns(model, solver, n, model.fd_groups)
    mask = model.inplane_mask
    K[np.ix_(mask, ~mask)] = 0.0
    K[np.ix_(~mask, mask)] = 0.0
    return 0.5 * (K + K.T)


def _hybrid_groups(model: SpatialCraneModel) -> list[list[tuple[int, list[int]]]]:
    """Column groups of the hybrid tangent's differences: the angle columns of the nodes with offset markers.

    Only those columns (and, by symmetry, rows) of Exudyn's analytic Jacobian are wrong (docs/exudyn-notes.md,
    "Tangent of the 3D model"). The nodes of ``builder.offset_nodes`` are coloured as in :func:`_fd_groups`
    (no two of a colour act on a common node); per colour the in-plane angle (z) is one column group and
    the out-of-plane angles (x, y) two. An in-plane and an out-of-plane group are then perturbed together:
    at a planar state an out-of-plane perturbation changes the in-plane residual only at second order,
    which a central difference cancels (and vice versa), so each column keeps only the rows of its own
    plane. Returns groups of (perturbed column, rows it can change).
    """
    mbs, links, mask = model.mbs, model.builder.node_links, model.inplane_mask
    info = {nd: (mbs.GetNodeODE2Index(nd), len(mbs.GetNodeParameter(nd, "referenceCoordinates"))) for nd in links}
    colours = _colour(sorted(model.builder.lug_nodes, key=lambda x: (-len(links[x]), x)), links)
    planes: dict[bool, list] = {True: [], False: []}
    for members, _cov in colours:
        for k in (5, 3, 4):  # angles z (in-plane), x, y (out of plane)
            g = []
            for nd in members:
                c = info[nd][0] + k
                rows = np.array([info[o][0] + j for o in sorted(links[nd]) for j in range(info[o][1])], dtype=np.intp)
                g.append((c, rows[mask[rows] == mask[c]]))
            planes[bool(mask[g[0][0]])].append(g)
    ins, outs = planes[True], planes[False]
    return [(ins[i] if i < len(ins) else []) + (outs[i] if i < len(outs) else [])
            for i in range(max(len(ins), len(outs)))]


def _fd_columns(model: SpatialCraneModel, solver: exu.MainSolverStatic, n: int, groups: list) -> np.ndarray:
    """Central differences -d(residual)/dq of the grouped columns (zero elsewhere) at the current state."""
    mbs = model.mbs
    sd = mbs.systemData
    cur = exu.ConfigurationType.Current
    q0 = np.asarray(sd.GetODE2Coordinates(configuration=cur))
    q = q0.copy()
    K = np.zeros((n, n))
    for g in groups:
        cols = [c for c, _r in g]
        r = []
        for sgn in (1.0, -1.0):
            q[cols] = q0[cols] + sgn * FD_STEP
            sd.SetODE2Coordinates(q, configuration=cur)
            solver.ComputeODE2RHS(mbs)
            r.append(np.array(solver.GetSystemResidual())[:n])
        q[cols] = q0[cols]
        d = (r[1] - r[0]) / (2 * FD_STEP)
        for c, rows in g:
            K[rows, c] = d[rows]
    sd.SetODE2Coordinates(q0, configuration=cur)
    return K


def hybrid_tangent(model: SpatialCraneModel, K_fd: np.ndarray, K_analytic: np.ndarray) -> np.ndarray:
    """Tangent stiffness [N/m, N, N m/rad]: Exudyn's analytic ``K_analytic`` with the columns of the offset
    nodes' angles replaced by the differences ``K_fd`` (:func:`_hybrid_groups`), the in-plane/out-of-plane
    entries zeroed, symmetrised: the same matrix as :func:`tangent_stiffness` up to round-off.

    The residual's own Jacobian is not symmetric in these entries: d(force)/d(lug angle) (the columns)
    differs from d(angle residual)/d(displacement) (the rows) by up to 4e7 N/rad on TJ71F100. Exudyn's
    analytic Jacobian is symmetric and equals the differences in the rows (within 6e2 against entries of
    1e9..1e11) but not in the columns, and within 4e3 elsewhere. So the symmetrised matrix is
    1/2 (FD column + analytic row) where one index is an offset node's angle, the FD block between two
    such angles, and the analytic value elsewhere - what :func:`tangent_stiffness` gives from
    differences of every column (docs/exudyn-notes.md, "Tangent of the 3D model").
    """
    if model.hybrid_columns is None:
        model.hybrid_columns = np.array(sorted(c for g in model.fd_groups_hybrid for c, _r in g), dtype=int)
    cols = model.hybrid_columns
    K = np.array(K_analytic, dtype=float)
    K[:, cols] = K_fd[:, cols]  # the rows of these angles are right in the analytic Jacobian, the columns not
    K += K.T
    K *= 0.5
    i_in, i_out = np.flatnonzero(model.inplane_mask), np.flatnonzero(~model.inplane_mask)
    K[np.ix_(i_in, i_out)] = 0.0
    K[np.ix_(i_out, i_in)] = 0.0
    return K


def spatial_matrices(model: SpatialCraneModel, tangent: str = "hybrid"
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Full M [kg, kg m, ...], K [N/m, ...] at the current (static) state and the nullspace basis N (rows).

    M from Exudyn's assembly and the constraint Jacobian as in :func:`freqmap.model.analysis.linear_system.linear_system`
    (docs/exudyn-notes.md, "Linearised system"); K by :func:`hybrid_tangent` (``tangent='hybrid'``: Exudyn's
    analytic Jacobian, differences only where it is wrong) or :func:`tangent_stiffness` (``'fd'``: all
    columns by differences, the reference the hybrid is tested against); the nullspace is
    :func:`selection_nullspace` (an SVD only if the constraints are not of that kind), cached while the
    constraint Jacobian is unchanged.
    """
    if tangent not in ("hybrid", "fd"):
        raise ValueError(f"tangent = {tangent!r}: expected 'hybrid' or 'fd'")
    mbs, sim, solver = model.mbs, _sim(), model.cache.linear_solver
    with quiet_exudyn():
        solver.InitializeSolver(mbs, sim)
        n = solver.GetODE2size()
        # the residual differences first: a mass-matrix computation before them spoiled the residuals
        if tangent == "fd":
            K = tangent_stiffness(model, solver, n)
        else:
            if model.fd_groups_hybrid is None:  # per build
                model.fd_groups_hybrid = _hybrid_groups(model)
            K_fd = _fd_columns(model, solver, n, model.fd_groups_hybrid)
        solver.ComputeMassMatrix(mbs)
        M = np.array(solver.GetSystemMassMatrix())[:n, :n]
        # the ODE2 Jacobian call (re)initialises the whole system Jacobian; without it the constraint block
        # read below held stale memory (docs/exudyn-notes.md, "Tangent of the 3D model")
        solver.ComputeJacobianODE2RHS(mbs, scalarFactor_ODE2=-1, scalarFactor_ODE2_t=0, scalarFactor_ODE1=0)
        solver.ComputeJacobianAE(mbs, scalarFactor_ODE2=1., scalarFactor_ODE2_t=0., scalarFactor_ODE1=0.,
                                 velocityLevel=False)
        # one read of the system Jacobian (0.35 ms each on TJ71F72): the AE call leaves the ODE2 block as it was
        J = np.asarray(solver.GetSystemJacobian())
        if tangent == "hybrid":
            K = hybrid_tangent(model, K_fd, J[:n, :n])
        C = np.array(J[:n, n + solver.GetODE1size():])
        solver.FinalizeSolver(mbs, sim)
    cache = model.cache.nullspace
    if cache is None or cache[0].shape != C.shape or not np.array_equal(cache[0], C):
        key = (C.shape, C.tobytes())
        if key in _NULLSPACES:  # a rebuild at the same extension has the same constraints
            cache = model.cache.nullspace = _NULLSPACES[key]
            return M, K, cache[1]
        N = selection_nullspace(C)
        if N is None:  # pragma: no cover - the 3D model's constraints are all coordinate selections
            U, sv, _ = sla.svd(C)
            N = np.ascontiguousarray(U[:, int((np.abs(sv) > 1e-12).sum()):].T)
        cache = model.cache.nullspace = (C, N, sparse.csr_matrix(N))
        if len(_NULLSPACES) >= 16:
            _NULLSPACES.pop(next(iter(_NULLSPACES)))
        _NULLSPACES[key] = cache
    return M, K, cache[1]


def _beam_operator(model: SpatialCraneModel) -> tuple[sparse.csr_matrix, np.ndarray, list[str]]:
    """Sparse strain operator of all beams (cached per build) and the beam of each of its rows.

    Six rows per element: sqrt(le C_i / 2) times (Gamma; kappa) = R^T (dr'; dtheta') + R^T (r' x dtheta_mid;
    0) of the element's two nodes (the angle increments are rotations: G = I at zero x and y angles), with
    r' and R of the *static* state: a rigid rotation (dr = w x r, dtheta = w) then strains nothing, also
    about a deformed state (with the reference's r' and R, the static sag made a stiff boom's rigid yaw look
    like shear). The strain energy of a mode phi in beam b is the sum of (B phi)^2 over b's rows.
    """
    if model.cache.beam_operators is not None:
        return model.cache.beam_operators
    mbs = model.mbs
    n = int(mbs.systemData.ODE2Size())
    q = np.asarray(mbs.systemData.GetODE2Coordinates(configuration=exu.ConfigurationType.Current))
    names = list(model.builder.elements)
    els = [(bi, e) for bi, nm in enumerate(names) for e in model.builder.elements[nm]]
    ne = len(els)
    owner = np.repeat(np.array([bi for bi, _e in els], dtype=int), 6)
    i0 = np.array([mbs.GetNodeODE2Index(e[4][0]) for _b, e in els])
    i1 = np.array([mbs.GetNodeODE2Index(e[4][1]) for _b, e in els])
    ref = {nd: np.asarray(mbs.GetNodeParameter(nd, "referenceCoordinates"), float)
           for _b, e in els for nd in e[4]}
    x0 = np.array([ref[e[4][0]] for _b, e in els]) + q[i0[:, None] + np.arange(6)]
    x1 = np.array([ref[e[4][1]] for _b, e in els]) + q[i1[:, None] + np.arange(6)]
    le = np.array([e[1] for _b, e in els])[:, None, None]
    th = 0.5 * (x0[:, 5] + x1[:, 5])  # mid-element luffing angle; x and y angles are zero (planar state)
    c, s_ = np.cos(th), np.sin(th)
    rt = np.zeros((ne, 3, 3))  # R^T per element
    rt[:, 0, 0], rt[:, 0, 1], rt[:, 1, 0], rt[:, 1, 1], rt[:, 2, 2] = c, s_, -s_, c, 1.0
    w = np.sqrt(0.5 * le[:, :, 0] * np.array([e[2] for _b, e in els]))  # (ne, 6)
    t = (x1[:, :3] - x0[:, :3]) / le[:, :, 0]  # r' of the static state
    tx = np.zeros((ne, 3, 3))  # r' x (.)
    tx[:, 0, 1], tx[:, 0, 2], tx[:, 1, 2] = -t[:, 2], t[:, 1], -t[:, 0]
    tx[:, 1, 0], tx[:, 2, 0], tx[:, 2, 1] = t[:, 2], -t[:, 1], t[:, 0]
    blk = np.zeros((ne, 6, 12))  # columns: dp0, dp1, dtheta0, dtheta1
    blk[:, :3, 0:3], blk[:, :3, 3:6] = -rt / le, rt / le
    half = 0.5 * rt @ tx
    blk[:, :3, 6:9], blk[:, :3, 9:12] = half, half
    blk[:, 3:, 6:9], blk[:, 3:, 9:12] = -rt / le, rt / le
    blk *= w[:, :, None]
    k3 = np.arange(3)
    cols = np.concatenate([i0[:, None] + k3, i1[:, None] + k3, i0[:, None] + 3 + k3, i1[:, None] + 3 + k3], axis=1)
    rows = np.arange(6 * ne).reshape(ne, 6)
    B = sparse.csr_matrix((blk.ravel(), (np.broadcast_to(rows[:, :, None], blk.shape).ravel(),
                                         np.broadcast_to(cols[:, None, :], blk.shape).ravel())), shape=(6 * ne, n))
    B.eliminate_zeros()
    op = (B, owner, names)
    model.cache.beam_operators = op
    return op


def _spring_strain(model: SpatialCraneModel, phi: np.ndarray, q0: np.ndarray) -> dict[str, float]:
    """1/2 k dL^2 of every axial spring and 1/2 sum k_i dx_i^2 of every Cartesian spring along ``phi``
    (dL, dx by a central difference of Exudyn's marker positions along the mode)."""
    mbs = model.mbs
    sd = mbs.systemData
    pos = exu.OutputVariableType.Position
    eps = 1e-6 / max(float(np.max(np.abs(phi))), 1e-300)
    items = [(n, s.markers) for n, s in model.springs.items()] + \
        [(n, (m0, m1)) for n, (_o, m0, m1, _k) in model.builder.cartesian_springs.items()]
    d = []
    for sgn in (1.0, -1.0):
        sd.SetODE2Coordinates(q0 + sgn * eps * phi, configuration=exu.ConfigurationType.Current)
        d.append([np.asarray(mbs.GetMarkerOutput(m1, pos)) - np.asarray(mbs.GetMarkerOutput(m0, pos))
                  for _n, (m0, m1) in items])
    sd.SetODE2Coordinates(q0, configuration=exu.ConfigurationType.Current)
    out = {}
    for (name, _m), dp, dm in zip(items, d[0], d[1], strict=True):
        ddot = (dp - dm) / (2 * eps)
        if name in model.springs:
            u = dp + dm
            u = u / max(float(np.linalg.norm(u)), 1e-300)
            out[name] = 0.5 * model.springs[name].stiffness_n_m * float(u @ ddot) ** 2
        else:
            out[name] = 0.5 * float(np.asarray(model.builder.cartesian_springs[name][3]) @ ddot**2)
    return out


def spatial_energy_shares(model: SpatialCraneModel, M: np.ndarray, phi: np.ndarray, lam: float,
                          q0: np.ndarray) -> dict:
    """Kinetic and strain-energy shares [-] of one mass-normalised mode ``phi`` (full coordinates).

    Strain shares are of the elastic energy (the sum of the parts, always positive): each beam,
    'lift_cylinder', 'jib_cylinder', 'slew_drive', 'base' (roll and pitch springs) and 'pins_links' (link,
    coupler, rear pad, attachment and lateral springs). 'geometric' is (lambda/2 - elastic) / elastic, the
    share the preloads (cylinder forces, beam axial forces) take off or add.

    Returns {'kinetic': {component: share}, 'strain': {component: share}, 'geometric': share,
    'inplane_mass_share': share}.
    """
    mphi = M @ phi
    ke = phi * mphi
    tot_k = float(ke.sum()) or 1.0
    kin = {g: float(ke[idx].sum()) / tot_k for g, idx in model.coordinate_groups().items()}
    B, owner, names = _beam_operator(model)
    e_rows = np.asarray(B @ phi) ** 2
    strain = {nm: float(e_rows[owner == i].sum()) for i, nm in enumerate(names)}
    springs = _spring_strain(model, phi, q0)
    for name in [n for n, sp in model.springs.items() if sp.kind == "cylinder"]:
        strain[name] = springs.pop(name)
    strain["pins_links"] = sum(springs.values())
    mbs = model.mbs
    base = 0.0
    for name, (_o, node, k, stiff) in model.builder.coordinate_springs.items():
        e = 0.5 * stiff * float(phi[mbs.GetNodeODE2Index(node) + k]) ** 2
        if name == "slew_drive":
            strain["slew_drive"] = e
        else:
            base += e
    strain["base"] = base
    elastic = sum(strain.values()) or 1.0
    return {"kinetic": kin, "strain": {k: v / elastic for k, v in strain.items()},
            "geometric": (0.5 * lam - elastic) / elastic, "inplane_mass_share": float(ke[model.inplane_mask].sum()) / tot_k}


@dataclass
class SpatialLinearizationResult:
    """Modes of the 3D crane at one operating point and slew angle.

    Attributes
    ----------
    point : dict
        'lift_stroke_m', 'jib_stroke_m', 'extension_m' [m], 'tip_mass_kg' [kg].
    slew_angle_deg, k_slew_n_m_rad : float
        Slew angle [deg] and the slew drive's closed-valve stiffness there [N m/rad].
    f_vertical_hz, f_lateral_hz : float
        Lowest structural frequency [Hz] of each family.
    f1_hz : float
        The lower of the two [Hz]; ``f1_family`` says which.
    vertical_label, lateral_label : str
        Labels of the two lowest modes ('vertical <strain part>/<moving part>'; 'lateral slew drive',
        'lateral boom bending/torsion' or 'lateral base roll').
    lateral_slew_share : float
        Strain-energy share [-] of the slew drive in the lowest lateral mode.
    modes : list of dict
        Per returned mode (ascending): 'f_hz', 'family', 'kind' ('structural', 'rigid', 'spurious'),
        'inplane_mass_share' and the energy 'shares' (structural modes of the requested count).
    mode_shapes : ndarray
        (n_ode2, n_modes) mass-normalised shapes in full coordinates.
    diagnostics : dict
        Static path, iterations, DOF counts, coupling, timings [s].
    """

    point: dict
    slew_angle_deg: float
    k_slew_n_m_rad: float
    f_vertical_hz: float
    f_lateral_hz: float
    f1_hz: float
    f1_family: str
    vertical_label: str
    lateral_label: str
    lateral_slew_share: float
    modes: list
    mode_shapes: np.ndarray = field(repr=False)
    diagnostics: dict = field(default_factory=dict)

    def to_dict(self, with_shapes: bool = False) -> dict:
        """JSON-friendly dict (mode shapes omitted unless ``with_shapes``)."""
        d = asdict(self)
        d["mode_shapes"] = np.asarray(self.mode_shapes).tolist() if with_shapes else None
        if not with_shapes:
            d.pop("mode_shapes")
        return d


def _short(name: str) -> str:
    return name.replace("_", "-").replace("-boom", "")


def _label(family: str, shares: dict) -> str:
    s, k = shares["strain"], shares["kinetic"]
    if family == "vertical":
        return f"vertical {_short(max(s, key=s.get))}/{_short(max(k, key=k.get))}"
    if s.get("slew_drive", 0.0) >= SLEW_SHARE_LABEL:
        return "lateral slew drive"
    beams = sum(v for n, v in s.items() if n in ("pillar", "lift_boom", "jib_boom", "extension"))
    return "lateral base roll" if s.get("base", 0.0) > beams else "lateral boom bending/torsion"


def _block_solves(Mr: np.ndarray, Kr: np.ndarray, sel: np.ndarray, n_want: int) -> tuple[list, float]:
    """(lambda, reduced shape, family) of the lowest ``n_want`` modes of each family and the coupling [-]."""
    i_in, i_out = np.flatnonzero(sel), np.flatnonzero(~sel)
    cpl = max(float(np.max(np.abs(Kr[np.ix_(i_in, i_out)]), initial=0.0)) / max(float(np.max(np.abs(Kr))), 1e-300),
              float(np.max(np.abs(Mr[np.ix_(i_in, i_out)]), initial=0.0)) / max(float(np.max(np.abs(Mr))), 1e-300))
    out = []
    if cpl <= COUPLING_TOL:
        for fam, idx in (("vertical", i_in), ("lateral", i_out)):
            lam, V = lowest_eigenpairs(Kr[np.ix_(idx, idx)], Mr[np.ix_(idx, idx)], min(n_want, len(idx)))
            for j in range(len(lam)):
                v = np.zeros(Mr.shape[0])
                v[idx] = V[:, j]
                out.append((float(lam[j]), v, fam))
    else:  # coupled (an asymmetric state): one solve, families by mass share later
        lam, V = lowest_eigenpairs(Kr, Mr, min(2 * n_want, Mr.shape[0]))
        out = [(float(lam[j]), V[:, j], None) for j in range(len(lam))]
    out.sort(key=lambda x: x[0])
    return out, cpl


def _classify(model: SpatialCraneModel, M: np.ndarray, N: np.ndarray, modes: list, n_modes: int) -> list:
    """Kind, family and shares of each mode until both families have a structural mode and ``n_modes`` are done."""
    q0 = np.asarray(model.mbs.systemData.GetODE2Coordinates(configuration=exu.ConfigurationType.Current))
    lam_max = max(1.0, max(abs(m[0]) for m in modes))
    res, found = [], set()
    for lam, v, fam in modes:
        if len(res) >= n_modes and len(found) == 2:
            break
        phi = N.T @ v
        f_hz = math.sqrt(lam) / (2 * math.pi) if lam > 0 else 0.0
        rec = {"f_hz": f_hz, "family": fam, "kind": "rigid", "inplane_mass_share": float("nan"), "shares": None,
               "phi": phi}
        if f_hz >= F_MIN_HZ and lam > -1e-6 * lam_max:
            sh = spatial_energy_shares(model, M, phi, lam, q0)
            rec["inplane_mass_share"] = sh["inplane_mass_share"]
            rec["family"] = fam or ("vertical" if sh["inplane_mass_share"] >= 0.5 else "lateral")
            rec["kind"] = "spurious" if sh["strain"]["pins_links"] > SPURIOUS_SHARE else "structural"
            rec["shares"] = sh
            if rec["kind"] == "structural":
                found.add(rec["family"])
        res.append(rec)
    return res


def linearize_spatial(model: SpatialCraneModel, n_modes: int = 6, paths: tuple[str, ...] = STATIC_PATHS, *,
                      tangent: str = "hybrid") -> SpatialLinearizationResult:
    """Statics, the two families' eigen solves and the mode labels of a :class:`SpatialCraneModel`.

    Parameters
    ----------
    model : SpatialCraneModel
        At its operating point (built by :meth:`SpatialCraneModel.set_point`).
    n_modes : int
        Modes returned (at least until both families have a structural mode).
    paths : tuple of str
        Static strategies (:func:`freqmap.model.solve_static`).
    tangent : str
        'hybrid' (default) or 'fd': the tangent stiffness of :func:`spatial_matrices`.

    Returns
    -------
    SpatialLinearizationResult

    Raises
    ------
    SolverError
        If the statics or an eigen solve fail, or a family has no structural mode.
    """
    with single_thread_blas(), quiet_exudyn():
        t0 = time.perf_counter()
        st = solve_static(model, paths=paths)
        t1 = time.perf_counter()
        M, K, N = spatial_matrices(model, tangent)
        Ns = model.cache.nullspace[2]
        Mr = np.asarray((Ns @ np.asarray(Ns @ M).T).T)
        Kr = np.asarray((Ns @ np.asarray(Ns @ K).T).T)
        sel = np.asarray(np.abs(Ns) @ model.inplane_mask.astype(float)).ravel() > 0.5
        t2 = time.perf_counter()
        try:
            modes, cpl = _block_solves(Mr, Kr, sel, max(n_modes, 2) + EXTRA_MODES)
        except (np.linalg.LinAlgError, ValueError) as exc:
            raise SolverError(f"3D eigen solve failed at {model.point}: {exc}") from None
        t3 = time.perf_counter()
        if not all(math.isfinite(m[0]) for m in modes):
            raise SolverError(f"non-finite eigenvalues at {model.point}")
        recs = _classify(model, M, N, modes, n_modes)
    first = {}
    for r in recs:
        if r["kind"] == "structural" and r["family"] not in first:
            first[r["family"]] = r
    missing = [f for f in FAMILIES if f not in first]
    if missing:
        raise SolverError(f"no structural {missing} mode among the lowest {len(recs)} at {model.point}")
    fv, fl = first["vertical"], first["lateral"]
    p = model.point
    shapes = np.column_stack([r.pop("phi") for r in recs])
    diag = {"static_path": st.path, "newton_iterations": st.newton_iterations,
            "preload_iterations": st.preload_iterations, "residual_n": st.residual_n,
            "n_ode2": int(M.shape[0]), "n_dof": int(Mr.shape[0]), "n_dof_vertical": int(sel.sum()),
            "n_dof_lateral": int((~sel).sum()), "family_coupling": cpl, "time_static_s": t1 - t0,
            "time_matrices_s": t2 - t1, "time_eigh_s": t3 - t2, "time_total_s": time.perf_counter() - t0,
            "n_builds": model.n_builds}
    return SpatialLinearizationResult(
        point={"lift_stroke_m": p.lift_stroke_m, "jib_stroke_m": p.jib_stroke_m, "extension_m": p.extension_m,
               "tip_mass_kg": p.tip_mass_kg},
        slew_angle_deg=model.slew_angle_deg, k_slew_n_m_rad=model.k_slew_n_m_rad,
        f_vertical_hz=fv["f_hz"], f_lateral_hz=fl["f_hz"], f1_hz=min(fv["f_hz"], fl["f_hz"]),
        f1_family="vertical" if fv["f_hz"] <= fl["f_hz"] else "lateral",
        vertical_label=_label("vertical", fv["shares"]), lateral_label=_label("lateral", fl["shares"]),
        lateral_slew_share=float(fl["shares"]["strain"].get("slew_drive", 0.0)), modes=recs, mode_shapes=shapes,
        diagnostics=diag)


def linearize_3d(crane: CraneVariant | str, lift_stroke_m: float, jib_stroke_m: float, extension_m: float = 0.0,
                 tip_mass_kg: float | None = None, fidelity: Fidelity | None = None, slew_angle_deg: float = 0.0,
                 n_modes: int = 6, check_workspace: bool = True) -> SpatialLinearizationResult:
    """Both mode families of a crane at one operating point and slew angle (the 3D twin of
    :func:`freqmap.model.linearize`).

    Parameters
    ----------
    crane : CraneVariant or str
        Variant or its registered name / TOML path (needs the ``[slew]`` and ``[lateral]`` sections).
    lift_stroke_m, jib_stroke_m, extension_m : float
        Lift stroke X [m], jib stroke Y [m], extension s_E [m].
    tip_mass_kg : float, optional
        Total tip mass [kg]; default ``tip.gripper_rotator_mass_kg``.
    fidelity : Fidelity, optional
    slew_angle_deg : float
        Slew angle [deg] (0 = mid stroke of the slew cylinders).
    n_modes : int
        Modes returned.
    check_workspace : bool
        Raise :class:`ValidationError` for points outside the variant's workspace.

    Returns
    -------
    SpatialLinearizationResult
    """
    crane, pt = resolve_point(crane, lift_stroke_m, jib_stroke_m, extension_m, tip_mass_kg, check_workspace)
    return linearize_spatial(SpatialCraneModel(crane, fidelity, pt, slew_angle_deg), n_modes=n_modes)
