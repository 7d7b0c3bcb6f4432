"""CLI: ``freqmap fit``, ``freqmap eval``, ``freqmap export`` (two-stage surface, eq. 3.14-3.23).

Coefficient files of schema 2 hold one map per mode family (vertical: the thesis's f1; lateral: the slew sway of
the 3D model). ``eval`` and ``export --format csv|mat`` take ``--family`` (default vertical) and name the
file's families when it lacks the one asked for; ``export --format c-header`` writes every map of the file.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated

import typer

from freqmap._checks import check_range
from freqmap._io import atomic_write_text
from freqmap.cli._common import JsonFlag, emit, print_record, print_table
from freqmap.cli._units import ClampFlag, check_point, eval_ranges, warn_changed_variant
from freqmap.errors import UnknownNameError, ValidationError
from freqmap.fit import (
    DEFAULT_POINTS_PER_AXIS,
    FAMILIES,
    FAMILY_COLUMNS,
    coeffs_from_fits,
    eigendata_manifest,
    export_c_header,
    families,
    family_table,
    load_coeffs,
    lookup_table,
    map_section,
    save_coeffs,
    sha256_file,
    table_csv,
    validity_rule,
    write_mat,
)
from freqmap.fit import surface as F
from freqmap.runtime import DEFAULT_SHAPER_ZETA, SHAPER_ZETA_RANGE, SHAPERS, FrequencyMap
from freqmap.variants import available_cranes, crane_path, load_crane

__all__ = ["EXPORT_FORMATS", "eval_cmd", "export_cmd", "fit_cmd", "register"]

#: c-header: C99 header (freqmap.fit.c_header); csv / mat: the map on a regular grid over the validity box
#: (freqmap.fit.lookup_table), mat for MATLAB/Simulink.
EXPORT_FORMATS = ("c-header", "csv", "mat")


def _range(v) -> tuple[float, float] | None:
    if v is None or any(x is None for x in v):
        return None
    return float(v[0]), float(v[1])


def _print_fit(coeffs: dict, out: Path | None, family: str = "vertical") -> None:
    d = map_section(coeffs, family)
    e = d["fit_errors"]
    rows = [
        (p["tip_mass_kg"], p["count"], p["min_hz"], p["max_hz"], p["rms_hz"], p["cv_rms_hz"])  # None prints as n/a
        for p in e["per_mass"]
    ]
    o = e["overall"]
    rows.append(("all", o["count"], o["min_hz"], o["max_hz"], o["rms_hz"], e["cv_rms_hz"]))
    print_table(
        f"{d['crane']} ({d['family']} map): fit error, residual = fitted - simulated [Hz] "
        f"(stage 1 {d['stage1_basis']['name']}, stage 2 {d['stage2_basis']['name']}, m_offset {d['m_offset_kg']:g} kg)",
        ["tip mass [kg]", "n", "min [Hz]", "max [Hz]", "RMS [Hz]", "CV RMS [Hz]"],
        rows,
    )
    if e["cv_rms_hz"] is None:
        typer.echo(f"cross validation {e['cv_note']}")
    g = d["glitches"]
    print_table(
        f"glitches: {len(g)} flagged" + (" (excluded from the fit)" if e["excluded_glitch_points"] else ""),
        ["tip mass [kg]", "lift stroke [m]", "jib stroke [m]", "f1 [Hz]", "LOO residual [Hz]", "robust z"],
        [(x["tip_mass_kg"], x["lift_stroke_m"], x["jib_stroke_m"], x["f1_hz"], x["residual_hz"], x["robust_z"]) for x in g],
        vertical=False,
    )
    ext = d["extension"]
    typer.echo(
        f"k_E = {ext['k_e_hz_per_m']:g} Hz/m ({ext['source']}), applied for jib stroke in "
        f"[{ext['jib_stroke_range_m'][0]:g}, {ext['jib_stroke_range_m'][1]:g}] m; "
        f"excluded rows with status != ok: {e['excluded_status_rows']}"
    )
    if out is not None:
        typer.echo(f"wrote {out}")


def _variant_ranges(variant, crane, table, jib_range, ext_range):
    """Fill the extension ranges not given with the validity rule `freqmap run` uses (freqmap.fit.validity_rule)."""
    if variant is None:
        names = [crane] if crane else sorted(set(table["crane"])) if "crane" in table else []
        if len(names) == 1 and names[0] in available_cranes():
            variant = names[0]
    rows = table[table["crane"].astype(str) == crane] if crane and "crane" in table else table
    rule = validity_rule(rows, None if variant is None else load_crane(variant))
    if jib_range is None:
        jib_range = rule.extension_jib_stroke_range_m
    if ext_range is None:
        ext_range = rule.extension_range_m
    return jib_range, ext_range


def fit_cmd(
    eigendata: Annotated[Path, typer.Argument(help="Tidy eigendata table (CSV or Parquet).")],
    output: Annotated[Path | None, typer.Option("-o", "--output", help="Coefficient file to write.")] = None,
    crane: Annotated[str | None, typer.Option("--crane", help="Crane to fit if the table holds several.")] = None,
    stage1_basis: Annotated[str, typer.Option("--stage1-basis", help="Stage-1 basis over the strokes: "
                                              "thesis-quadratic (eq. 3.16), linear or cubic.")] = "thesis-quadratic",
    stage2_basis: Annotated[str, typer.Option("--stage2-basis", help="Stage-2 basis over the mass: thesis "
                                              "(eq. 3.18), inverse-sqrt, inverse or quadratic.")] = "thesis",
    mass_offset_kg: Annotated[float | None, typer.Option("--mass-offset-kg", help="m_e = m + offset [kg].")] = None,
    extension_slope: Annotated[
        float | None, typer.Option("--extension-slope-hz-per-m", help="k_E if no extension data [Hz/m].")
    ] = None,
    extension_jib_stroke_range: Annotated[
        tuple[float, float] | None,
        typer.Option("--extension-jib-stroke-range", help="LO HI jib stroke [m] where eq. 3.23 applies."),
    ] = None,
    extension_range: Annotated[
        tuple[float, float] | None,
        typer.Option("--extension-range", help="LO HI validity range of the extension stroke [m]."),
    ] = None,
    exclude_glitches: Annotated[bool, typer.Option("--exclude-glitches", help="Leave the flagged glitch points "
                                                   "out of the fit.")] = False,
    variant: Annotated[
        str | None,
        typer.Option("--variant", help="Crane variant (name or TOML) for the extension ranges; "
                     "defaults to --crane when that is a registered variant."),
    ] = None,
    slew_angle_deg: Annotated[
        float | None,
        typer.Option("--slew-angle-deg", help="Slew angle [deg] of a 3D sweep's eigendata without a freqmap "
                     "manifest (a CSV); read from the eigendata.parquet of freqmap sweep otherwise."),
    ] = None,
    as_json: JsonFlag = False,
) -> None:
    """Fit the two-stage frequency surface and print its error table and glitch list.

    The extension validity range and the jib-stroke interval where eq. 3.23 applies (jib angles
    0 .. -90 deg, section 3.2.2) come from the crane variant unless given explicitly. Eigendata of a 3D sweep
    (with ``f_lateral_1_hz``) gives a file with both maps, vertical and lateral, fitted with the same options.
    """
    table = F.read_eigendata(eigendata)
    extension_jib_stroke_range, extension_range = _variant_ranges(
        variant, crane, table, extension_jib_stroke_range, extension_range)
    kw = {}
    if mass_offset_kg is not None:
        kw["m_offset_kg"] = mass_offset_kg
    if extension_slope is not None:
        kw["extension_slope_hz_per_m"] = extension_slope
    fits = {}
    # the vertical family always (the fit names missing columns); the lateral one when the table has it
    for fam in [f for f, col in FAMILY_COLUMNS.items() if f == "vertical" or col in table.columns]:
        fits[fam] = F.fit_surface(
            family_table(table, fam) if fam != "vertical" else table,
            crane=crane,
            stage1_basis=stage1_basis,
            stage2_basis=stage2_basis,
            extension_jib_stroke_range_m=_range(extension_jib_stroke_range),
            extension_range_m=_range(extension_range),
            exclude_glitches=exclude_glitches,
            **kw,
        )
    model = _eigendata_model(eigendata, slew_angle_deg) if "lateral" in fits else None
    vref = variant or (crane if crane in available_cranes() else None)
    d = coeffs_from_fits(fits, source_sha256=sha256_file(eigendata), source_name=eigendata.name, model=model,
                         inputs={"eigendata": eigendata, "variant": None if vref is None else crane_path(vref)})
    if output is not None:
        save_coeffs(d, output)

    def human() -> None:
        for fam in fits:
            _print_fit(d, None, fam)
        if output is not None:
            typer.echo(f"wrote {output}")

    emit({"output_path": None if output is None else str(output), "coeffs": d}, as_json, human)


def _eigendata_model(path: Path, slew_angle_deg: float | None) -> dict:
    """The coefficient file's ``model`` for eigendata with a lateral family: 3D, at the sweep's slew angle [deg]
    (from the Parquet file's manifest, else ``--slew-angle-deg``).

    Raises
    ------
    ValidationError
        Neither the file nor the option gives the slew angle, or the two disagree.
    """
    psi = eigendata_manifest(path).get("slew_angle_deg")
    if slew_angle_deg is not None:
        check_range("--slew-angle-deg", slew_angle_deg, -180.0, 180.0, "deg")
        if psi is not None and float(psi) != float(slew_angle_deg):
            raise ValidationError(f"--slew-angle-deg {slew_angle_deg:g}: the eigendata {path} was swept at "
                                  f"slew angle {float(psi):g} deg")
        psi = slew_angle_deg
    if psi is None:
        raise ValidationError(f"{path} holds a lateral family (f_lateral_1_hz) but no slew angle: give "
                              "--slew-angle-deg (the slew angle the 3D sweep was made at [deg])")
    return {"dimension": "3d", "slew_angle_deg": float(psi)}


def eval_cmd(
    coeffs: Annotated[Path, typer.Argument(help="Coefficient file (coeffs-2 JSON; version-1 files load too).")],
    lift_stroke: Annotated[float, typer.Option("--lift-stroke", help="Lift cylinder stroke [m].")],
    jib_stroke: Annotated[float, typer.Option("--jib-stroke", help="Jib cylinder stroke [m].")],
    mass: Annotated[float, typer.Option("--mass", help="Total tip mass, gripper + rotator + payload [kg].")],
    extension: Annotated[float, typer.Option("--extension", help="Extension stroke [m].")] = 0.0,
    family: Annotated[str, typer.Option("--family", help=f"Which map of the file: {' or '.join(FAMILIES)} "
                                        "(lateral: the slew sway of a 3D model's file).")] = "vertical",
    clamp: ClampFlag = False,
    as_json: JsonFlag = False,
) -> None:
    """Evaluate one map's frequency [Hz] at one operating point (inputs outside the validity box are clamped).

    Numbers outside the crane's plausible ranges (a stroke in mm, a mass in t or negative) are refused naming the
    likely mistake, unless --clamp.

    The output names the value by the map: ``f1_hz`` for the vertical map (the thesis's f1), ``f_lateral_hz``
    for the lateral one; ``families`` lists the maps the file holds.
    """
    d = load_coeffs(coeffs)
    warn_changed_variant(d, coeffs)
    fm = FrequencyMap.from_dict(d, _family(d, family, coeffs))
    check_point(eval_ranges(d), {"lift_stroke_m": ("--lift-stroke", lift_stroke),
                                 "jib_stroke_m": ("--jib-stroke", jib_stroke), "tip_mass_kg": ("--mass", mass),
                                 "extension_m": ("--extension", extension)}, clamp)
    try:
        f = fm.lowest_frequency_hz(lift_stroke, jib_stroke, mass, extension)
    except ValueError as exc:
        raise ValidationError(str(exc)) from exc
    if not (math.isfinite(f) and fm.f_min_hz <= f <= fm.f_max_hz):  # the runtime promises this; never print null
        raise ValidationError(f"{_VALUE[family]} = {f!r} outside the map's band [{fm.f_min_hz:g}, {fm.f_max_hz:g}] Hz")
    out = {
        "crane": fm.crane,
        "family": fm.family,
        "families": list(families(d)),
        "lift_stroke_m": lift_stroke,
        "jib_stroke_m": jib_stroke,
        "tip_mass_kg": mass,
        "extension_m": extension,
        _VALUE[family]: f,
        "clamped": fm.last_clamped,
        "floored": fm.last_floored,
    }
    title = "lowest natural frequency (vertical map)" if family == "vertical" else "lateral frequency (slew sway)"
    emit(out, as_json, lambda: print_record(f"{fm.crane}: {title}", out))


def export_cmd(
    coeffs: Annotated[Path, typer.Argument(help="Coefficient file (coeffs-2 JSON; version-1 files load too).")],
    fmt: Annotated[str, typer.Option("--format", help="Export format: c-header (C99), csv or mat (the map on a "
                                     "regular grid over the validity box, for MATLAB/Simulink).")] = "c-header",
    output: Annotated[Path | None, typer.Option("-o", "--output", help="File to write (default: stdout; "
                                                "required for mat).")] = None,
    prefix: Annotated[str | None, typer.Option("--prefix", help="c-header: prefix of every C identifier "
                                               "(default: the crane name as a C identifier).")] = None,
    points: Annotated[int, typer.Option("--points", help="csv/mat: grid values per input [-] (an input whose "
                                        "box is one value gets one).")] = DEFAULT_POINTS_PER_AXIS,
    shaper: Annotated[str | None, typer.Option("--shaper", help=f"c-header: also write this input shaper's "
                                               f"constants and its ring-buffer rule ({', '.join(SHAPERS)}; "
                                               "freqmap tune recommends one).")] = None,
    shaper_zeta: Annotated[float, typer.Option("--shaper-zeta", help="c-header: design damping ratio of the "
                                               "shaper [-], 0 .. 0.3.")] = DEFAULT_SHAPER_ZETA,
    family: Annotated[str | None, typer.Option("--family", help=f"csv/mat: which map ({' or '.join(FAMILIES)}; "
                                               "default vertical). A c-header carries every map of the file "
                                               "(<prefix>_f1_hz, <prefix>_f_lateral_hz).")] = None,
) -> None:
    """Export a coefficient file: C99 header (every map) or one map's lookup table (csv, mat); stdout without -o."""
    if fmt not in EXPORT_FORMATS:
        raise UnknownNameError(f"unknown export format {fmt!r}; valid: {', '.join(EXPORT_FORMATS)}")
    if shaper is not None and fmt != "c-header":
        raise ValidationError(f"--shaper goes into a C header only (--format c-header), not --format {fmt}")
    if shaper is not None and shaper not in SHAPERS:
        raise UnknownNameError(f"unknown --shaper {shaper!r}; valid: {', '.join(SHAPERS)}")
    if shaper is None and shaper_zeta != DEFAULT_SHAPER_ZETA:
        raise ValidationError("--shaper-zeta is the design damping of a shaper: give --shaper too")
    check_range("--shaper-zeta", shaper_zeta, *SHAPER_ZETA_RANGE, why="design damping ratio of the shaped mode")
    if family is not None and fmt == "c-header":
        raise ValidationError("--family chooses the map of a csv/mat table; a c-header carries every map of the file "
                              "(<prefix>_f1_hz and, with a lateral map, <prefix>_f_lateral_hz)")
    if fmt == "mat" and output is None:
        raise ValidationError("--format mat: give -o/--output (a MAT-file is binary)")
    if output is not None and not output.parent.is_dir():
        raise ValidationError(f"-o/--output {output}: folder {output.parent} does not exist")
    d = load_coeffs(coeffs)
    warn_changed_variant(d, coeffs)
    if fmt == "c-header":
        text = export_c_header(d, prefix=prefix, shaper=shaper, shaper_zeta=shaper_zeta)
    else:
        table = lookup_table(d, points, _family(d, family or "vertical", coeffs))
        if fmt == "mat":
            write_mat(table, output)
            typer.echo(f"wrote {output}", err=True)
            return
        text = table_csv(table)
    if output is None:
        typer.echo(text, nl=False)
    else:
        atomic_write_text(output, text)
        typer.echo(f"wrote {output}", err=True)


#: Name of the evaluated frequency in ``freqmap eval``'s output, per family [Hz].
_VALUE = {"vertical": "f1_hz", "lateral": "f_lateral_hz"}


def _family(d: dict, family: str, coeffs: Path) -> str:
    """``family`` if the file has that map; UnknownNameError naming the file's families otherwise."""
    if family not in FAMILIES:
        raise UnknownNameError(f"--family {family!r}: not a mode family; valid: {', '.join(FAMILIES)}")
    have = families(d)
    if family not in have:
        raise UnknownNameError(f"--family {family}: {coeffs} has no {family} map; it has: {', '.join(have)}")
    return family


def register(app: typer.Typer) -> None:
    """Add fit/eval/export to the freqmap app."""
    app.command("fit")(fit_cmd)
    app.command("eval")(eval_cmd)
    app.command("export")(export_cmd)
