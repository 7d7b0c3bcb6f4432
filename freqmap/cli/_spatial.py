"""``freqmap linearize --model 3d``: both mode families of the 3D model (vertical and lateral) at one point."""

from __future__ import annotations

from freqmap.cli._common import emit, print_record, print_table
from freqmap.errors import ValidationError

__all__ = ["MODEL_CHOICES", "check_model_choice", "linearize_3d_command"]

#: Values of ``freqmap linearize --model``.
MODEL_CHOICES = ("planar", "3d")


def check_model_choice(model: str, slew_angle_deg: float, plot: object) -> None:
    """Refuse an unknown ``--model``, a slew angle without the 3D model and ``--plot`` with it (before any work).

    Raises
    ------
    ValidationError
        Naming the option, its value and what is allowed.
    """
    if model not in MODEL_CHOICES:
        raise ValidationError(f"--model {model!r}: allowed values are {list(MODEL_CHOICES)}")
    if model == "planar" and slew_angle_deg != 0.0:
        raise ValidationError(f"--slew-angle {slew_angle_deg!r}: the planar model has no slew; use --model 3d")
    if model == "3d" and plot is not None:
        raise ValidationError("--plot: not available for --model 3d yet (the planar mode-shape plot only)")


def linearize_3d_command(crane: str, lift_stroke_m: float, jib_stroke_m: float, extension_m: float,
                         tip_mass_kg: float | None, n_modes: int, elements: int | None, slew_angle_deg: float,
                         as_json: bool) -> None:
    """Run the 3D model at one point and print (or emit as JSON) f_vertical_hz, f_lateral_hz, f1_hz (the lower),
    the family of f1, the labels and the modes."""
    from freqmap.model import Fidelity, linearize_3d
    from freqmap.variants import load_crane

    c = load_crane(crane)
    fid = Fidelity(dimension="3d") if elements is None else Fidelity(elements_per_boom=elements, dimension="3d")
    r = linearize_3d(c, lift_stroke_m, jib_stroke_m, extension_m, tip_mass_kg, fid, slew_angle_deg, n_modes)
    modes = [{"f_hz": m["f_hz"], "family": m["family"], "kind": m["kind"],
              "inplane_mass_share": m["inplane_mass_share"],
              "slew_share": (m["shares"] or {}).get("strain", {}).get("slew_drive")} for m in r.modes]
    data = {"crane": c.name, "model": "3d", **r.point, "slew_angle_deg": r.slew_angle_deg,
            "k_slew_n_m_rad": r.k_slew_n_m_rad, "f_vertical_hz": r.f_vertical_hz, "f_lateral_hz": r.f_lateral_hz,
            "f1_hz": r.f1_hz, "f1_family": r.f1_family, "vertical_label": r.vertical_label,
            "lateral_label": r.lateral_label, "lateral_slew_share": r.lateral_slew_share, "modes": modes,
            "diagnostics": r.diagnostics}

    def human() -> None:
        print_record(f"{c.name} (3D): f1 = {r.f1_hz:.4f} Hz ({r.f1_family})",
                     {k: data[k] for k in ("f_vertical_hz", "vertical_label", "f_lateral_hz", "lateral_label",
                                           "lateral_slew_share", "slew_angle_deg", "k_slew_n_m_rad")})
        print_table("modes", ["mode", "f [Hz]", "family", "kind", "slew share [-]"],
                    [[i + 1, m["f_hz"], m["family"], m["kind"], m["slew_share"]] for i, m in enumerate(modes)],
                    vertical=False)

    emit(data, as_json, human)
