"""Two-stage polynomial surface fit (eq. 3.14-3.23), the coefficient file and its C header.

Modules: ``basis`` (bases as data, eq. 3.16, 3.18), ``stages`` (stage 1 / stage 2 least squares and the
evaluation, eq. 3.17, 3.20, 3.22, 3.23), ``diagnostics`` (errors, cross validation, glitches),
``eigendata`` (the input table), ``surface`` (:func:`fit_surface`), ``poly`` (polynomial maps over X, Y, m,
s_E), ``selection`` (the basis family and its k-fold cross validation), ``map_fit`` (:func:`fit_map`: the basis
chosen or named), ``heldout`` (errors on held-out model points), ``refine`` (where to sample next),
``validation``, ``coefficient_file`` (schema 3: one map per mode family, :func:`coeffs_from_fits`, :func:`map_section`),
``c_header`` (C99 header, optionally with the command filter's shaper) and ``lookup_table`` (csv / mat grids).

The names below load their module on first use (PEP 562): ``from freqmap.fit import export_c_header`` needs
neither SciPy nor pandas, so the C header and the csv table export work with the runtime-only install
(``pip install freqmap``); the fit itself needs ``freqmap[offline]``.
"""

import importlib

# a function named like its module: bound now, or importing the submodule would leave the module under that name
from freqmap.fit.lookup_table import lookup_table

#: public name -> the module that defines it
_WHERE = {
    "sha256_file": "freqmap._io",
    "STAGE1_BASES": "freqmap.fit.basis",
    "STAGE2_BASES": "freqmap.fit.basis",
    "Basis": "freqmap.fit.basis",
    "get_basis": "freqmap.fit.basis",
    "C_PREFIX_PATTERN": "freqmap.fit.c_header",
    "default_prefix": "freqmap.fit.c_header",
    "export_c_header": "freqmap.fit.c_header",
    "FAMILIES": "freqmap.fit.coefficient_file",
    "coeffs_from_fit": "freqmap.fit.coefficient_file",
    "coeffs_from_fits": "freqmap.fit.coefficient_file",
    "families": "freqmap.fit.coefficient_file",
    "load_coeffs": "freqmap.fit.coefficient_file",
    "map_section": "freqmap.fit.coefficient_file",
    "save_coeffs": "freqmap.fit.coefficient_file",
    "upgrade_coeffs": "freqmap.fit.coefficient_file",
    "Diagnostics": "freqmap.fit.diagnostics",
    "Glitch": "freqmap.fit.diagnostics",
    "MassDiagnostics": "freqmap.fit.diagnostics",
    "FAMILY_COLUMNS": "freqmap.fit.eigendata",
    "eigendata_manifest": "freqmap.fit.eigendata",
    "family_table": "freqmap.fit.eigendata",
    "read_eigendata": "freqmap.fit.eigendata",
    "select_crane": "freqmap.fit.eigendata",
    "DEFAULT_POINTS_PER_AXIS": "freqmap.fit.lookup_table",
    "MAX_TABLE_POINTS": "freqmap.fit.lookup_table",
    "UNITS": "freqmap.fit.lookup_table",
    "VALUE_NAMES": "freqmap.fit.lookup_table",
    "lookup_table": "freqmap.fit.lookup_table",
    "table_csv": "freqmap.fit.lookup_table",
    "write_csv": "freqmap.fit.lookup_table",
    "write_mat": "freqmap.fit.lookup_table",
    "evaluate_surface": "freqmap.fit.stages",
    "fit_extension_slope": "freqmap.fit.stages",
    "fit_stage1": "freqmap.fit.stages",
    "fit_stage2": "freqmap.fit.stages",
    "loo_residuals": "freqmap.fit.stages",
    "DEFAULT_EXTENSION_SLOPE_HZ_PER_M": "freqmap.fit.surface",
    "DEFAULT_GLITCH_THRESHOLD": "freqmap.fit.surface",
    "DEFAULT_MASS_OFFSET_KG": "freqmap.fit.surface",
    "SurfaceFit": "freqmap.fit.surface",
    "ValidityRule": "freqmap.fit.surface",
    "fit_surface": "freqmap.fit.surface",
    "validity_rule": "freqmap.fit.surface",
    "SCHEMA_PATH": "freqmap.fit.validation",
    "SCHEMA_VERSION": "freqmap.fit.validation",
    "validate_coeffs": "freqmap.fit.validation",
    "HeldoutDistribution": "freqmap.fit.heldout",
    "error_summary": "freqmap.fit.heldout",
    "heldout_distribution": "freqmap.fit.heldout",
    "heldout_validation": "freqmap.fit.heldout",
    "PolyMapFit": "freqmap.fit.map_fit",
    "fit_map": "freqmap.fit.map_fit",
    "PolyBasis": "freqmap.fit.poly",
    "PolyFit": "freqmap.fit.poly",
    "fit_poly": "freqmap.fit.poly",
    "MAP_BASES": "freqmap.fit.selection",
    "Selection": "freqmap.fit.selection",
    "check_map_basis": "freqmap.fit.selection",
    "select_basis": "freqmap.fit.selection",
}


def __getattr__(name: str):
    module = _WHERE.get(name)
    if module is None:
        raise AttributeError(f"module 'freqmap.fit' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value  # later lookups skip this function
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))


__all__ = [
    "HeldoutDistribution",
    "MAP_BASES",
    "PolyBasis",
    "PolyFit",
    "PolyMapFit",
    "Selection",
    "check_map_basis",
    "error_summary",
    "fit_map",
    "fit_poly",
    "heldout_distribution",
    "heldout_validation",
    "select_basis",
    "Basis",
    "C_PREFIX_PATTERN",
    "DEFAULT_POINTS_PER_AXIS",
    "DEFAULT_EXTENSION_SLOPE_HZ_PER_M",
    "DEFAULT_GLITCH_THRESHOLD",
    "DEFAULT_MASS_OFFSET_KG",
    "FAMILIES",
    "Diagnostics",
    "Glitch",
    "MAX_TABLE_POINTS",
    "MassDiagnostics",
    "SCHEMA_PATH",
    "SCHEMA_VERSION",
    "STAGE1_BASES",
    "STAGE2_BASES",
    "SurfaceFit",
    "UNITS",
    "VALUE_NAMES",
    "ValidityRule",
    "coeffs_from_fit",
    "coeffs_from_fits",
    "default_prefix",
    "evaluate_surface",
    "export_c_header",
    "families",
    "fit_extension_slope",
    "fit_stage1",
    "fit_stage2",
    "fit_surface",
    "get_basis",
    "load_coeffs",
    "lookup_table",
    "loo_residuals",
    "map_section",
    "eigendata_manifest",
    "FAMILY_COLUMNS",
    "family_table",
    "read_eigendata",
    "save_coeffs",
    "select_crane",
    "sha256_file",
    "table_csv",
    "upgrade_coeffs",
    "validate_coeffs",
    "validity_rule",
    "write_csv",
    "write_mat",
]
