"""CLI: ``freqmap fit``, ``freqmap eval``, ``freqmap export`` (two-stage surface, eq. 3.14-3.23).

Coefficient files of schema 2 hold one map per mode family (vertical: the thesis's f1; lateral: the slew sway of
the 3D model). ``eval`` and ``export --format csv|mat`` take ``--family`` (default vertical) and name the
file's families when it lacks the one asked for; ``export --format c-header|st|vectors`` writes every map of the
file (the generators are :mod:`freqmap.codegen`, imported when ``export`` runs).
"""

from __future__ import annotations

import math
import os
import shutil
from pathlib import Path
from typing import Annotated, Literal

from freqmap._checks import check_range
from freqmap._io import atomic_write_text, check_output_file
from freqmap.cli._common import OUT_NAME, JsonFlag, aliased, emit, print_record, print_table
from freqmap.cli._typer import typer
from freqmap.cli._units import ClampFlag, check_point, eval_ranges, warn_changed_variant
from freqmap.errors import UnknownNameError, ValidationError
from freqmap.runtime import DEFAULT_SHAPER_ZETA, FAMILIES, SHAPER_ZETA_RANGE, SHAPERS, FrequencyMap
from freqmap.runtime.coeffs_format import families, map_section

# The fit's modules load when a command runs (a fast start; eval and export need neither SciPy nor pandas).
#: names of freqmap.fit.STAGE1_BASES / STAGE2_BASES and freqmap.fit.DEFAULT_POINTS_PER_AXIS, for --help
#: (tests/cli/test_cli_vocabulary.py checks that they match)
STAGE1_NAMES = ("thesis-quadratic", "linear", "cubic")
STAGE2_NAMES = ("thesis", "inverse-sqrt", "inverse", "quadratic")
DEFAULT_POINTS_PER_AXIS = 11

__all__ = ["EXPORT_FORMATS", "eval_cmd", "export_cmd", "fit_cmd", "register"]

#: c-header: C99 header (freqmap.codegen.c_header); st: IEC 61131-3 Structured Text (freqmap.codegen.structured_text);
#: vectors: reference vectors and a C harness (freqmap.codegen.vectors); csv / mat: the map on a regular grid over
#: the validity box (freqmap.fit.lookup_table), mat for MATLAB/Simulink.
EXPORT_FORMATS = ("c-header", "st", "vectors", "csv", "mat")
#: --precision: the generated code's floating-point type (c-header, st, vectors).
PRECISIONS = ("float64", "float32")
_CODE_FORMATS = ("c-header", "st")
Precision = Literal[PRECISIONS]
#: the values ``--format`` lists in its help and accepts (extend EXPORT_FORMATS to add a format)
ExportFormat = Literal[EXPORT_FORMATS]
Family = Literal[FAMILIES]
Shaper = Literal[SHAPERS]
Stage1Basis = Literal[STAGE1_NAMES]
Stage2Basis = Literal[STAGE2_NAMES]
#: hidden old spelling of -o/--out (fit, export), kept for one release
OldOutput = Annotated[Path | None, typer.Option("--output", hidden=True, help="Deprecated: -o/--out.")]


def _range(v) -> tuple[float, float] | None:
    if v is None or any(x is None for x in v):
        return None
    return float(v[0]), float(v[1])


def _print_heldout(d: dict) -> None:
    v = d.get("validation")
    if v and v.get("count"):
        h = v["errors"]
        typer.echo(f"held-out ({d['family']}, {h['count']} points, map - model): RMS {h['rms_pct']:.3g} % "
                   f"({h['rms_hz']:.3g} Hz), p95 {h['p95_abs_pct']:.3g} %, max {h['max_abs_pct']:.3g} %; signed "
                   f"{h['min_pct']:+.3g} .. {h['max_pct']:+.3g} % (positive = map high, unsafe)")


def _print_fit(coeffs: dict, out: Path | None, family: str = "vertical") -> None:
    d = map_section(coeffs, family)
    e = d["fit_errors"]
    if d.get("form") == "polynomial":
        o = e["overall"]
        typer.echo(f"{d['crane']} ({family} map): polynomial {d['polynomial']['name']} "
                   f"({len(d['polynomial']['exponents'])} terms); training error RMS {o['rms_hz']:.4g} Hz over "
                   f"{o['count']} rows, CV RMS {e['cv_rms_hz']:.4g} Hz")
        _print_heldout(d)
        return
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
    _print_heldout(d)
    if out is not None:
        typer.echo(f"wrote {out}")


def _variant_ranges(variant, crane, table, jib_range, ext_range):
    """Fill the extension ranges not given with the validity rule `freqmap run` uses (freqmap.fit.validity_rule)."""
    from freqmap.fit import validity_rule
    from freqmap.variants import available_cranes, load_crane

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
    output: Annotated[Path | None, typer.Option("-o", "--out", help="Coefficient file to write.")] = None,
    crane: Annotated[str | None, typer.Option("--crane", help="Crane to fit if the table holds several.")] = None,
    stage1_basis: Annotated[Stage1Basis, typer.Option("--stage1-basis", help="Stage-1 basis over the strokes "
                                                      "(thesis-quadratic: eq. 3.16).")] = "thesis-quadratic",
    stage2_basis: Annotated[Stage2Basis, typer.Option("--stage2-basis", help="Stage-2 basis over the mass "
                                                      "(thesis: eq. 3.18).")] = "thesis",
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
    basis: Annotated[str, typer.Option("--basis", help="'thesis' (the two-stage form, eq. 3.14-3.23), 'auto' "
                                       "(chosen by 5-fold CV) or a name of freqmap.fit.MAP_BASES.")] = "thesis",
    holdout: Annotated[Path | None, typer.Option("--holdout", help="Held-out eigendata for the map's validation "
                                                 "(default: holdout/eigendata.parquet beside EIGENDATA).")] = None,
    as_json: JsonFlag = False,
    old_output: OldOutput = None,
) -> None:
    """Fit the frequency map and print its error table, glitch list and held-out error.

    The extension validity range and the jib-stroke interval where eq. 3.23 applies (jib angles
    0 .. -90 deg, section 3.2.2) come from the crane variant unless given explicitly. Eigendata of a 3D sweep
    (with ``f_lateral_1_hz``) gives a file with both maps, vertical and lateral, fitted with the same options.
    """
    from freqmap.fit import FAMILY_COLUMNS, coeffs_from_fits, family_table, save_coeffs, sha256_file
    from freqmap.fit import map_fit as F_map
    from freqmap.fit import surface as F

    output = aliased(output, old_output, "--output")
    if output is not None:
        check_output_file(output)  # before the fit, not after
    table = F.read_eigendata(eigendata)
    extension_jib_stroke_range, extension_range = _variant_ranges(
        variant, crane, table, extension_jib_stroke_range, extension_range)
    kw = {k: v for k, v in (("m_offset_kg", mass_offset_kg), ("extension_slope_hz_per_m", extension_slope))
          if v is not None}
    fits, sels = {}, {}
    # the vertical family always (the fit names missing columns); the lateral one when the table has it
    for fam in [f for f, col in FAMILY_COLUMNS.items() if f == "vertical" or col in table.columns]:
        fits[fam], sels[fam] = F_map.fit_map(
            family_table(table, fam) if fam != "vertical" else table, crane=crane, basis=basis,
            stage1_basis=stage1_basis, stage2_basis=stage2_basis,
            extension_jib_stroke_range_m=_range(extension_jib_stroke_range), extension_range_m=_range(extension_range),
            exclude_glitches=exclude_glitches, **kw)
    model = _eigendata_model(eigendata, slew_angle_deg) if "lateral" in fits else None
    d = coeffs_from_fits(fits, source_sha256=sha256_file(eigendata), source_name=eigendata.name, model=model,
                         inputs=_fit_inputs(eigendata, variant, crane))
    _attach_validation(d, sels, eigendata, holdout)
    if output is not None:
        save_coeffs(d, output)

    def human() -> None:
        for fam in fits:
            _print_fit(d, None, fam)
        if output is not None:
            typer.echo(f"wrote {output}")

    emit({"output_path": None if output is None else str(output), "coeffs": d}, as_json, human)


def _fit_inputs(eigendata: Path, variant: str | None, crane: str | None) -> dict:
    """The coefficient file's provenance inputs: the eigendata and the variant file behind the fit (``--variant``,
    else ``--crane`` when it names a registered variant)."""
    from freqmap.variants import available_cranes, crane_path

    vref = variant or (crane if crane in available_cranes() else None)
    return {"eigendata": eigendata, "variant": None if vref is None else crane_path(vref)}


def _attach_validation(d: dict, sels: dict, eigendata: Path, holdout: Path | None) -> None:
    """Each map's basis selection and its held-out validation (``holdout``, else ``holdout/eigendata.parquet``
    beside ``eigendata`` when a run wrote one) into the coefficient document ``d``."""
    from freqmap.fit import FAMILY_COLUMNS
    from freqmap.fit import surface as F
    from freqmap.fit.heldout import heldout_validation

    ho_path = holdout if holdout is not None else eigendata.parent / "holdout" / "eigendata.parquet"
    ho = F.read_eigendata(ho_path) if holdout is not None or ho_path.is_file() else None
    for fam, sel in sels.items():
        body = d["maps"][fam]
        body["basis_selection"] = None if sel is None else sel.to_dict()
        body["validation"] = None if ho is None else heldout_validation(d, ho, fam, column=FAMILY_COLUMNS[fam])


def _eigendata_model(path: Path, slew_angle_deg: float | None) -> dict:
    """The coefficient file's ``model`` for eigendata with a lateral family: 3D, at the sweep's slew angle [deg]
    (from the Parquet file's manifest, else ``--slew-angle-deg``).

    Raises
    ------
    ValidationError
        Neither the file nor the option gives the slew angle, or the two disagree.
    """
    from freqmap.fit import eigendata_manifest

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
    family: Annotated[Family, typer.Option("--family", help="Which map of the file (lateral: the slew sway of a "
                                           "3D model's file).")] = "vertical",
    clamp: ClampFlag = False,
    as_json: JsonFlag = False,
) -> None:
    """Evaluate one map's frequency [Hz] at one operating point (inputs outside the validity box are clamped).

    Numbers outside the crane's plausible ranges (a stroke in mm, a mass in t or negative) are refused naming the
    likely mistake, unless --clamp.

    The output names the value by the map: ``f1_hz`` for the vertical map (the thesis's f1), ``f_lateral_hz``
    for the lateral one; ``families`` lists the maps the file holds.
    """
    from freqmap.fit import load_coeffs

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
    fmt: Annotated[ExportFormat, typer.Option("--format", help="Export format: c-header (C99), st (IEC 61131-3 "
                                              "Structured Text), vectors (reference vectors in CSV and a C harness, "
                                              "into the folder -o), csv or mat (the map on a regular grid over the "
                                              "validity box, for MATLAB/Simulink).")] = "c-header",
    output: Annotated[Path | None, typer.Option("-o", "--out", help="File to write (default: stdout; "
                                                "required for mat; a new or empty folder for vectors).")] = None,
    prefix: Annotated[str | None, typer.Option("--prefix", help="c-header/st/vectors: prefix of every generated "
                                               "identifier (default: the crane name as an identifier).")] = None,
    precision_name: Annotated[Precision, typer.Option("--precision", help="c-header/st/vectors: float64 (C double, ST "
                                                "LREAL) or float32 (C float, ST REAL; the header states its "
                                                "error against the double map).")] = "float64",
    points: Annotated[int, typer.Option("--points", help="csv/mat: grid values per input [-] (an input whose "
                                        "box is one value gets one).")] = DEFAULT_POINTS_PER_AXIS,
    shaper: Annotated[Shaper | None, typer.Option("--shaper", help="c-header/st: also write this input shaper "
                                                  "(freqmap tune recommends one): its constants and ring-buffer "
                                                  "rule in C, the filter of every channel in ST.")] = None,
    shaper_zeta: Annotated[float, typer.Option("--shaper-zeta", help="c-header/st: design damping ratio of the "
                                               "shaper [-], 0 .. 0.3.")] = DEFAULT_SHAPER_ZETA,
    family: Annotated[Family | None, typer.Option("--family", help="csv/mat: which map (default vertical). A "
                                                  "c-header carries every map of the file (<prefix>_f1_hz, "
                                                  "<prefix>_f_lateral_hz).")] = None,
    old_output: OldOutput = None,
) -> None:
    """Export a coefficient file: C99 header, Structured Text, reference vectors, or one map's lookup table."""
    from freqmap.fit import load_coeffs, lookup_table, sha256_file, table_csv, write_mat

    output = aliased(output, old_output, "--output")
    _check_export_options(fmt, output, precision_name, shaper, shaper_zeta, family)
    d = load_coeffs(coeffs)
    warn_changed_variant(d, coeffs)
    sha = sha256_file(coeffs)
    if fmt == "vectors":
        from freqmap.codegen.vectors import reference_vectors

        crane = _payload_crane(d)
        files = reference_vectors(d, prefix=prefix, precision_name=precision_name, coeffs_sha256=sha, crane=crane)
        _write_folder(output, files)
        typer.echo(f"wrote {len(files)} files to {output}" + ("" if crane is not None else
                   f" (no payload.csv: crane {d['crane']!r} is not a registered variant)"), err=True)
        return
    if fmt in _CODE_FORMATS:
        from freqmap.codegen import export_c_header
        from freqmap.codegen.structured_text import export_structured_text

        gen = export_c_header if fmt == "c-header" else export_structured_text
        text = gen(d, prefix, shaper=shaper, shaper_zeta=shaper_zeta, precision_name=precision_name,
                   coeffs_sha256=sha)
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


def _check_export_options(fmt, output, precision_name, shaper, shaper_zeta, family) -> None:
    """Refuse a bad combination of export options before anything is read (one ``error:`` line each)."""
    if fmt not in EXPORT_FORMATS:
        raise UnknownNameError(f"unknown export format {fmt!r}; valid: {', '.join(EXPORT_FORMATS)}")
    if precision_name not in PRECISIONS:
        raise UnknownNameError(f"unknown --precision {precision_name!r}; valid: {', '.join(PRECISIONS)}")
    if precision_name != "float64" and fmt in ("csv", "mat"):
        raise ValidationError(f"--precision is the type of generated code (c-header, st, vectors), not of --format {fmt}")
    if shaper is not None and fmt not in _CODE_FORMATS:
        raise ValidationError(f"--shaper goes into a C header only (--format c-header) or Structured Text "
                              f"(--format st), not --format {fmt}")
    if shaper is not None and shaper not in SHAPERS:
        raise UnknownNameError(f"unknown --shaper {shaper!r}; valid: {', '.join(SHAPERS)}")
    if shaper is None and shaper_zeta != DEFAULT_SHAPER_ZETA:
        raise ValidationError("--shaper-zeta is the design damping of a shaper: give --shaper too")
    check_range("--shaper-zeta", shaper_zeta, *SHAPER_ZETA_RANGE, why="design damping ratio of the shaped mode")
    if family is not None and fmt not in ("csv", "mat"):
        raise ValidationError("--family chooses the map of a csv/mat table; a c-header carries every map of the file "
                              "(<prefix>_f1_hz and, with a lateral map, <prefix>_f_lateral_hz)")
    if fmt in ("mat", "vectors") and output is None:
        raise ValidationError(f"--format {fmt}: give {OUT_NAME} (" + ("a MAT-file is binary)" if fmt == "mat" else
                              "the folder the vectors and the harness go into)"))
    if fmt == "vectors":
        if output.exists() and (not output.is_dir() or any(output.iterdir())):
            raise ValidationError(f"{OUT_NAME} {output}: exists and is not an empty folder (vectors are never "
                                  "written over a user's files)")
        if not output.parent.is_dir():
            raise ValidationError(f"{OUT_NAME} {output}: folder {output.parent} does not exist")
    elif output is not None:
        check_output_file(output)  # a folder, a missing folder, below a file, read-only: before the work


def _write_folder(out: Path, files: dict[str, str]) -> None:
    """Write ``files`` into a sibling temporary folder and rename it to ``out``: all of them or none."""
    tmp = out.with_name(f".{out.name}.tmp-{os.getpid()}")
    tmp.mkdir()
    try:
        for name, text in files.items():
            atomic_write_text(tmp / name, text)
        if out.exists():
            out.rmdir()  # empty (checked before the work)
        tmp.rename(out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def _payload_crane(d: dict):
    """The crane variant of the file's crane for the payload vectors, or None (not a registered variant)."""
    from freqmap.variants import available_cranes, load_crane

    try:
        return load_crane(d["crane"].removesuffix("-calibrated")) if d["crane"] not in available_cranes() \
            else load_crane(d["crane"])
    except (UnknownNameError, ValidationError, OSError):
        return None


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
