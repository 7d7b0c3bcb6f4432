"""Two-stage polynomial surface fit (eq. 3.14-3.23), the coefficient file and its C header."""

from freqmap.fit.coefficient_file import (
    coeffs_from_fit,
    export_c_header,
    load_coeffs,
    save_coeffs,
    sha256_file,
)
from freqmap.fit.surface import (
    fit_surface,
    get_basis,
    read_eigendata,
)

__all__ = [
    "coeffs_from_fit",
    "export_c_header",
    "fit_surface",
    "get_basis",
    "load_coeffs",
    "read_eigendata",
    "save_coeffs",
    "sha256_file",
]
