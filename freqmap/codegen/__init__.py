"""Code generators: a coefficient file as code for the crane's controller (runtime-only).

Modules: ``c_header`` (C99 header: the map(s), the adaptive low-pass, optionally an input shaper; double or
float), ``structured_text`` (an IEC 61131-3 function block, LREAL or REAL), ``vectors`` (reference vectors in
CSV and a C harness that replays them), ``accuracy`` (the error of a lower-precision map against the double
one) and ``_common`` (precisions, literals, safe comment text, identifiers, the basis of a map).

Imports numpy, the standard library, ``freqmap.errors``, ``freqmap._checks`` and ``freqmap.runtime`` only, so
``freqmap export`` works in a runtime-only install. The map is generated from the runtime's loaded
:class:`freqmap.runtime.FrequencyMap` through one writer per basis (:data:`BASES`).
"""

from freqmap.codegen._common import BASES, PRECISIONS, Precision, basis_of, precision
from freqmap.codegen.c_header import C_PREFIX_PATTERN, default_prefix, export_c_header

__all__ = ["BASES", "C_PREFIX_PATTERN", "PRECISIONS", "Precision", "basis_of", "default_prefix", "export_c_header",
           "precision"]
