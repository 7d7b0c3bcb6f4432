"""Two-stage polynomial surface fit (eq. 3.14-3.23), the coefficient file and its C header.

Modules: ``basis`` (bases as data, eq. 3.16, 3.18), ``stages`` (stage 1 / stage 2 least squares and the
evaluation, eq. 3.17, 3.20, 3.22, 3.23), ``diagnostics`` (errors, cross validation, glitches),
``eigendata`` (the input table), ``surface`` (:func:`fit_surface`), ``poly`` (polynomial maps over X, Y, m,
s_E), ``selection`` (the basis family and its k-fold cross validation), ``map_fit`` (:func:`fit_map`: the basis
chosen or named), ``heldout`` (errors on held-out model points), ``refine`` (where to sample next),
``validation``, ``coefficient_file`` (schema 3: one map per mode family, :func:`coeffs_from_fits`, :func:`map_section`),
``c_header`` (C99 header, optionally with the command filter's shaper) and ``lookup_table`` (csv / mat grids).
"""

from freqmap._io import sha256_file
from freqmap.fit.basis import (
    STAGE1_BASES,
    STAGE2_BASES,
    Basis,
    get_basis,
)
from freqmap.fit.c_header import (
    C_PREFIX_PATTERN,
    default_prefix,
    export_c_header,
)
from freqmap.fit.coefficient_file import (
    FAMILIES,
    coeffs_from_fit,
    coeffs_from_fits,
    families,
    load_coeffs,
    map_section,
    save_coeffs,
    upgrade_coeffs,
)
from freqmap.fit.diagnostics import (
    Diagnostics,
    Glitch,
    MassDiagnostics,
)
from freqmap.fit.eigendata import (
    FAMILY_COLUMNS,
    eigendata_manifest,
    family_table,
    read_eigendata,
    select_crane,
)
from freqmap.fit.heldout import (
    HeldoutDistribution,
    error_summary,
    heldout_distribution,
    heldout_validation,
)
from freqmap.fit.lookup_table import (
    DEFAULT_POINTS_PER_AXIS,
    MAX_TABLE_POINTS,
    UNITS,
    VALUE_NAMES,
    lookup_table,
    table_csv,
    write_csv,
    write_mat,
)
from freqmap.fit.map_fit import PolyMapFit, fit_map
from freqmap.fit.poly import PolyBasis, PolyFit, fit_poly
from freqmap.fit.selection import MAP_BASES, Selection, check_map_basis, select_basis
from freqmap.fit.stages import (
    evaluate_surface,
    fit_extension_slope,
    fit_stage1,
    fit_stage2,
    loo_residuals,
)
from freqmap.fit.surface import (
    DEFAULT_EXTENSION_SLOPE_HZ_PER_M,
    DEFAULT_GLITCH_THRESHOLD,
    DEFAULT_MASS_OFFSET_KG,
    SurfaceFit,
    ValidityRule,
    fit_surface,
    validity_rule,
)
from freqmap.fit.validation import (
    SCHEMA_PATH,
    SCHEMA_VERSION,
    validate_coeffs,
)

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
