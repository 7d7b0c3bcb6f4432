"""The 3D sweep evaluator: both mode families of :class:`freqmap.model.SpatialCraneModel` at one point.

A spec with ``model.dimension = "3d"`` gives the evaluator factory ``fidelity`` with ``dimension = "3d"`` and
``slew_angle_deg`` (:attr:`freqmap.sweep.spec.PipelineSpec.evaluator_options`); ``make_exudyn_evaluator`` then
returns a :class:`SpatialEvaluator`. Its result has the vertical family in the planar keys (``frequencies_hz``,
``mode_label``, ``mode_shape``) and the lateral family under ``"lateral"`` (``frequencies_hz`` [Hz],
``mode_label``, ``mode_shape``, ``slew_share`` [-]); :mod:`freqmap.sweep.store` writes them as the ``f1_hz`` ...
and ``f_lateral_1_hz`` ... columns.

Damping ratios are not computed in the 3D model (it has no damped eigen solve yet): they are NaN in the
eigendata, never zeros that would read as "undamped".
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from freqmap.errors import SolverError, ValidationError
from freqmap.model import Fidelity, OperatingPoint, SpatialCraneModel, linearize_spatial
from freqmap.variants import load_crane

__all__ = ["SPATIAL_SHAPE_GROUPS", "SpatialEvaluator", "spatial_end_shapes"]

#: Beams whose last node's displacement makes the MAC vectors of the 3D modes (the last extension node is J5).
SPATIAL_SHAPE_GROUPS = ("lift_boom", "jib_boom", "extension")


def spatial_end_shapes(model: SpatialCraneModel, phi: np.ndarray) -> tuple[list[float], list[float]]:
    """Small MAC vectors of a 3D mode shape ``phi`` (full ODE2 coordinates): in-plane (x, y) [m] and
    out-of-plane z [m] displacement of the last node of lift boom, jib and extension.

    Returns
    -------
    vertical, lateral : list of float
        6 and 3 values; the vertical family is tracked on the first, the lateral family on the second.
    """
    mbs = model.mbs
    vert, lat = [], []
    for b in SPATIAL_SHAPE_GROUPS:
        i0 = int(mbs.GetNodeODE2Index(model.beams[b].nodes[-1]))
        vert += [float(phi[i0]), float(phi[i0 + 1])]
        lat.append(float(phi[i0 + 2]))
    return vert, lat


class SpatialEvaluator:
    """Sweep evaluator on the 3D model (one model per worker; rebuilt per point, so no point depends on another).

    Parameters
    ----------
    crane_ref : str
        Crane name or path; the variant needs the ``[slew]`` and ``[lateral]`` sections.
    fidelity : mapping
        ``freqmap.model.Fidelity`` fields plus ``dimension`` (``"3d"``) and ``slew_angle_deg`` [deg]; the
        planar evaluator's ``damped = true`` is refused (no damped 3D solve).
    n_modes : int
        Structural modes returned per family (fewer when the model's lowest modes hold fewer of a family: the
        columns past them are NaN).

    Raises
    ------
    ValidationError
        For an unknown fidelity key, ``damped = true``, a variant without the 3D sections or a slew angle
        outside its range.
    """

    def __init__(self, crane_ref: str, fidelity: Mapping[str, Any], n_modes: int) -> None:
        fid = dict(fidelity)
        psi = float(fid.pop("slew_angle_deg", 0.0))
        if fid.pop("damped", False) is not False:
            raise ValidationError("model.fidelity.damped: the 3D model computes no damping ratios (they are NaN in "
                                  "the eigendata); remove the key or set it to false")
        try:
            f = Fidelity(**fid)
        except TypeError as exc:
            allowed = [x.name for x in dataclasses.fields(Fidelity)] + ["slew_angle_deg"]
            raise ValidationError(f"model.fidelity = {dict(fidelity)!r}: {exc}; allowed keys are {allowed}") from None
        crane = load_crane(crane_ref)
        lo, hi = crane.slew.slew_angle_range_deg if crane.slew is not None else (0.0, 0.0)
        if crane.slew is not None and not lo <= psi <= hi:
            raise ValidationError(f"model.slew_angle_deg = {psi!r} deg is outside {crane.name}'s slew range "
                                  f"[{lo:g}, {hi:g}] deg")
        self.n_modes = n_modes
        self.slew_angle_deg = psi
        self.model = SpatialCraneModel(crane, dataclasses.replace(f, dimension="3d"), None, psi)

    def __call__(self, point: Mapping[str, Any], reset: bool = False) -> dict[str, Any]:
        """Vertical frequencies [Hz] (damping ratios NaN), labels and MAC vectors, and the ``"lateral"`` family."""
        m = self.model
        m.set_point(OperatingPoint(point["lift_stroke_m"], point["jib_stroke_m"], point["extension_m"],
                                   point["tip_mass_kg"]))
        r = linearize_spatial(m, n_modes=self.n_modes)
        fam = {"vertical": [], "lateral": []}
        for i, rec in enumerate(r.modes):
            if rec["kind"] == "structural":
                fam[rec["family"]].append((rec["f_hz"], i))
        (fv, iv), (fl, il) = fam["vertical"][0], fam["lateral"][0]
        if abs(fv - r.f_vertical_hz) > 1e-12 * fv or abs(fl - r.f_lateral_hz) > 1e-12 * fl:
            raise SolverError(f"3D evaluator: the lowest structural modes ({fv}, {fl} Hz) are not the result's "
                              f"f_vertical_hz / f_lateral_hz ({r.f_vertical_hz}, {r.f_lateral_hz} Hz)")
        shapes = np.asarray(r.mode_shapes)
        vert_shape, _ = spatial_end_shapes(m, shapes[:, iv])
        _, lat_shape = spatial_end_shapes(m, shapes[:, il])
        fv_all = [f for f, _ in fam["vertical"]][:self.n_modes]
        return {"frequencies_hz": fv_all, "damping_ratios": [math.nan] * len(fv_all),
                "mode_label": r.vertical_label, "mode_shape": vert_shape,
                "solver_path": str(r.diagnostics.get("static_path")),
                "lateral": {"frequencies_hz": [f for f, _ in fam["lateral"]][:self.n_modes],
                            "mode_label": r.lateral_label, "mode_shape": lat_shape,
                            "slew_share": float(r.lateral_slew_share)}}
