"""Modal energy shares per component: which part of the crane moves and which part is strained in a mode.

Kinetic shares come from phi * (M phi) summed over each component's coordinates (pillar, lift boom, jib,
extension, tip, four-bar). Strain shares: beam bending + axial energy per boom from the cubic Hermite
interpolation of the ANCF cable (Gauss points about the straight reference), lift/jib cylinder 1/2 k dL^2
with the exact length change of the pin-to-pin distance, the base spring, and the rest ('pins_links': pins,
links, lumped-mass attachments). :mod:`freqmap.model.analysis.modes` classifies and labels modes by these shares.
"""

from __future__ import annotations

import math

import exudyn as exu
import numpy as np
import scipy.sparse as sparse

from freqmap.model.core.interface import StructuralModel

__all__ = ["energy_shares"]

#: 3-point Gauss-Legendre rule on [0, 1]: (xi, weight).
_GAUSS = [(0.5 - math.sqrt(15) / 10, 5 / 18), (0.5, 8 / 18), (0.5 + math.sqrt(15) / 10, 5 / 18)]


def _hermite(xi: float, le: float) -> tuple[np.ndarray, np.ndarray]:
    """First and second derivative [1/m, 1/m^2] of the cubic Hermite shape functions at xi in [0, 1]."""
    d1 = np.array([6 * xi * xi - 6 * xi, 3 * xi * xi - 4 * xi + 1, -6 * xi * xi + 6 * xi, 3 * xi * xi - 2 * xi])
    d2 = np.array([12 * xi - 6, 6 * xi - 4, -12 * xi + 6, 6 * xi - 2])
    d1 = d1 * np.array([1 / le, 1, 1 / le, 1])
    d2 = d2 * np.array([1 / le**2, 1 / le, 1 / le**2, 1 / le])
    return d1, d2


def _beam_operators(model: StructuralModel) -> tuple:
    """Sparse strain operators of all beams (cached per system).

    Rows are (element, Gauss point) of every beam; D1x/D1y (D2x/D2y) map the full coordinates to the x/y
    components of r' (r'') there, scaled by sqrt(w le). Stacked as G = [D1x; D2y; D1y; -D2x], so that with
    the beam's unit tangent t per row, t_x G_top + t_y G_bottom gives [t . r'; n . r''] (axial strain and
    curvature, n = rot90(t)) in one sparse product. Returned with the beam names and first nodes, the beam
    index of each of the 2r rows, 0.5 [EA; EI] per row and the (beam x 2r) summation matrix.
    """
    mbs = model.mbs
    if model.cache.beam_operators is not None:
        return model.cache.beam_operators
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
    ops = model.cache.beam_operators = (names, node0, rows2, G, w, summ)
    return ops


def _beam_energies(model: StructuralModel, phis: np.ndarray) -> dict[str, np.ndarray]:
    """Linear strain energy [J] of each beam for the full-coordinate mode shapes phis (n_ode2, m).

    Axial and bending energy 0.5 (EA (t . r')^2 + EI (n . r'')^2) integrated by Gauss points about the
    straight reference (tangent t, normal n) of each beam.
    """
    names, node0, rows2, G, w, summ = _beam_operators(model)
    slopes = model.beam_slopes  # CraneModel: kept per pose (the values written to the nodes)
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


def _marker_layout(mbs: exu.MainSystem, marker: int) -> tuple[list, float, tuple[float, float]]:
    """Position of ``marker``: terms (node, c, S_k, S'_k) over the node's coordinate pairs (c, c + 1), the
    lateral offset t [m] and a constant part [m].

    Node marker: the node's (x, y) (a ground node: the constant part only). Marker on an ANCF cable
    element at local (x, t): the cubic Hermite interpolation r(x) of the element's positions and slopes,
    offset by t along the normal (r = sum S_k q_k, r' = sum S'_k q_k, p = r + t * rot90(r' / |r'|);
    docs/exudyn-notes.md, "Offset markers on ANCF elements").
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


def _cylinder_length_rates(model: StructuralModel, phis: np.ndarray, q_static: np.ndarray) -> dict[str, np.ndarray]:
    """Length change [m per unit modal amplitude] of each cylinder for the mode shapes phis (n_ode2, m).

    The exact directional derivative dL/dq . phi of the pin-to-pin length at ``q_static`` (chain rule
    through the marker positions of :func:`_marker_layout`), in plain floats. It replaced a one-sided
    finite difference, which cost four system updates per mode and was accurate to only ~2e-6.
    """
    mbs = model.mbs
    lay = model.cache.cylinder_layout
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
        lay = model.cache.cylinder_layout = (cyl, np.array(idx, dtype=int), nodes, refs)
    cyl, idx, nodes, refs = lay
    # absolute coordinates = reference (the node parameter: a re-pose rewrites it) + displacement
    ref = {nd: mbs.GetNodeParameter(nd, "referenceCoordinates") for nd in nodes}
    qa = [ref[nd][c] + d for (nd, c), d in zip(refs, q_static[idx].tolist(), strict=True)]
    # dL/dq is linear in the mode shape: one gradient row per cylinder (over the coordinates idx), then one
    # product for all modes
    grad = np.zeros((len(cyl), len(idx)))
    for row, (_n, mks) in enumerate(cyl):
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
        g = grad[row]
        for sign, (terms, t, _c), (_px, _py, tx, ty, inv) in zip((-1.0, 1.0), mks, geo, strict=True):
            # dp = S dr + t rot90((I - tau tau^T) dr' / |r'|); dL = u . (dp1 - dp0)
            ox, oy = t * inv * (ux * tx * ty + uy * (1.0 - tx * tx)), -t * inv * (ux * (1.0 - ty * ty) + uy * tx * ty)
            for ix, iy, a, b in terms:
                g[ix] += sign * (ux * a + ox * b)
                g[iy] += sign * (uy * a + oy * b)
    dl = grad @ phis[idx]
    return {n: dl[row] for row, (n, _mks) in enumerate(cyl)}


def _share_layout(model: StructuralModel) -> tuple:
    """Per-build constants of :func:`energy_shares` (cached per build): component names and their
    (component x coordinate) indicator matrix, the tip-mass node's coordinate index, the cylinders and the
    base spring's coordinate index."""
    mbs = model.mbs
    if model.cache.share_layout is not None:
        return model.cache.share_layout
    groups = model.coordinate_groups()
    n = int(mbs.systemData.ODE2Size())
    gmat = np.zeros((len(groups), n))
    for r, ix in enumerate(groups.values()):
        gmat[r, ix] = 1.0
    tip = model.tip_node
    # a tip mass on the extension's last node (no node of its own): its share is split off the extension
    tip_i = mbs.GetNodeODE2Index(tip[0]) if (tip is not None and "tip" not in groups) else None
    cyl = [n_ for n_, sp in model.springs.items() if sp.kind == "cylinder"]
    base = model.base_spring
    base_ik = (mbs.GetNodeODE2Index(base[0]) + base[1], float(base[2])) if base is not None else None
    lay = model.cache.share_layout = (list(groups), gmat, tip_i, cyl, base_ik)
    return lay


def energy_shares(model: StructuralModel, M: np.ndarray, K: np.ndarray, phis: np.ndarray, q_static: np.ndarray,
                  lam: np.ndarray | None = None) -> list[dict]:
    """Kinetic and strain energy shares [-] per component of the full-coordinate mode shapes ``phis``.

    Parameters
    ----------
    model : StructuralModel
    M, K : ndarray
        Full mass and stiffness matrices (:func:`freqmap.model.analysis.linear_system.linear_system`).
    phis : ndarray
        (n_ode2, m) mode shapes in the full ODE2 coordinates.
    q_static : ndarray
        ODE2 displacements [m or -] of the static state.
    lam : ndarray, optional
        The eigenvalues [rad^2/s^2] of M-normalised ``phis`` (phi^T M phi = 1), if known: the total strain
        energy is then lam / 2 (= phi^T K phi / 2) and the product K phi is skipped.

    Returns
    -------
    list of dict
        Per mode: {'kinetic': {component: share}, 'strain': {component: share}}; the strain part not in
        beams, cylinders or the base spring is 'pins_links'.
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
    strain = {k: v * inv for k, v in _beam_energies(model, phis).items()}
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
