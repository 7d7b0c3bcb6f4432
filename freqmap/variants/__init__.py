"""Crane variants as data: schema, loading, registry, writing, and the vectorised kinematics of a variant.

Standard library and numpy only (plus ``freqmap.errors`` and ``freqmap.paths``), so a controller can load a
variant file without the offline stack.
"""

from freqmap.variants.kinematics import (
    extension_jib_stroke_range_m,
    require_in_workspace,
    workspace_check,
)
from freqmap.variants.loading import (
    parse_crane,
    read_document,
    validate_calibration,
)
from freqmap.variants.registry import (
    available_cranes,
    crane_path,
    crane_ref,
    load_crane,
)
from freqmap.variants.schema import (
    TRAPPED_CHOICES,
    CraneVariant,
    Cylinder,
    Figure,
    Hydraulics,
    Lateral,
    Slew,
    Valves,
    figure_table,
    figure_value,
)
from freqmap.variants.writing import (
    calibrated_document,
    dump_variant,
    render_variant,
    replace_figure,
)

__all__ = [
    "CraneVariant",
    "Cylinder",
    "Figure",
    "Hydraulics",
    "Lateral",
    "Slew",
    "TRAPPED_CHOICES",
    "Valves",
    "available_cranes",
    "calibrated_document",
    "crane_path",
    "crane_ref",
    "dump_variant",
    "extension_jib_stroke_range_m",
    "figure_table",
    "figure_value",
    "load_crane",
    "parse_crane",
    "read_document",
    "render_variant",
    "replace_figure",
    "require_in_workspace",
    "validate_calibration",
    "workspace_check",
]
