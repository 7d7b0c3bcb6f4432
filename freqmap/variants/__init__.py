"""Crane variants as data: schema, registry, loading and the vectorised kinematics of a variant."""

from freqmap.variants.kinematics import (
    extension_jib_stroke_range_m,
    require_in_workspace,
    workspace_check,
)
from freqmap.variants.schema import (
    TRAPPED_CHOICES,
    CraneVariant,
    Cylinder,
    Hydraulics,
    available_cranes,
    crane_path,
    figure_table,
    figure_value,
    load_crane,
    parse_crane,
    replace_figure,
)

__all__ = [
    "CraneVariant",
    "Cylinder",
    "Hydraulics",
    "TRAPPED_CHOICES",
    "available_cranes",
    "crane_path",
    "extension_jib_stroke_range_m",
    "figure_table",
    "figure_value",
    "load_crane",
    "parse_crane",
    "replace_figure",
    "require_in_workspace",
    "workspace_check",
]
