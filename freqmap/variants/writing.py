"""Changing variants: one figure in memory, a calibrated document, and the TOML text of a variant file.

The TOML emitter writes what :mod:`tomllib` reads back to the same document: every figure on one line as an
inline table (``beta_eff_pa = { value = 1.1e9, source = "...", note = "..." }``), sections as ``[tables]``,
the free-form ``[calibration]`` table with its sub-tables spelled out. Floats are written with ``repr`` (the
shortest string that reads back to the same double), so a written variant reproduces its figures bit for bit.
"""

from __future__ import annotations

import copy
import dataclasses
import json
import math
import tomllib
from collections.abc import Mapping
from typing import Any

import numpy as np

from freqmap.errors import ValidationError
from freqmap.variants.loading import parse_crane, parse_field_value
from freqmap.variants.schema import CraneVariant, Figure

__all__ = ["CALIBRATED_TITLE_SUFFIX", "calibrated_document", "dump_variant", "render_variant", "replace_figure"]

#: Suffix of the title of a calibrated variant.
CALIBRATED_TITLE_SUFFIX = " (calibrated)"


def replace_figure(crane: CraneVariant, path: str, value: Any) -> CraneVariant:
    """Return a copy of ``crane`` with the figure at dotted ``path`` replaced (validated).

    Used by calibration and sensitivity studies. The provenance becomes ``'override'``; a stated plausible
    range is kept (not enforced here: calibration bounds its parameters by it).

    Parameters
    ----------
    crane : CraneVariant
    path : str
        Dotted figure path, e.g. ``'hydraulics.beta_eff_pa'``.
    value : Any
        New value in the figure's unit (checked against the field's range).

    Raises
    ------
    ValidationError
        Unknown field or a value the field does not allow.
    """
    parts = path.split(".")
    objs = [crane]
    for p in parts[:-1]:
        objs.append(getattr(objs[-1], p))
    leaf_owner = objs[-1]
    fmeta = {f.name: f.metadata for f in dataclasses.fields(leaf_owner)}
    if parts[-1] not in fmeta:
        raise ValidationError(f"field '{path}' does not exist")
    parsed = parse_field_value(list(value) if isinstance(value, tuple) else value, fmeta[parts[-1]], "<override>",
                               path)
    new = dataclasses.replace(leaf_owner, **{parts[-1]: parsed})
    for obj, name in zip(reversed(objs[:-1]), reversed(parts[:-1]), strict=True):
        new = dataclasses.replace(obj, **{name: new})
    figs = dict(crane.figures)
    old = figs.get(path, Figure(""))
    figs[path] = Figure(source=f"override (was {old.source})", plausible=old.plausible)
    return dataclasses.replace(new, figures=figs)


# --------------------------------------------------------------------------------------------------
# TOML emitter
# --------------------------------------------------------------------------------------------------
def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            return '"nan"' if math.isnan(v) else ('"inf"' if v > 0 else '"-inf"')
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, Mapping):
        return "{ " + ", ".join(f"{_key(k)} = {_toml_value(x)}" for k, x in v.items()) + " }"
    if isinstance(v, np.generic):
        return _toml_value(v.item())
    raise TypeError(f"cannot write {type(v).__name__} to TOML")  # pragma: no cover


def _key(k: str) -> str:
    return k if k.replace("_", "").replace("-", "").isalnum() else json.dumps(k)


def _emit_table(lines: list[str], name: str, table: Mapping[str, Any], inline_figures: bool) -> None:
    scalars = {k: v for k, v in table.items()
               if not isinstance(v, Mapping) or (inline_figures and "value" in v)}
    subs = {k: v for k, v in table.items() if k not in scalars}
    if name:
        lines.append("")
        lines.append(f"[{name}]")
    for k, v in scalars.items():
        lines.append(f"{_key(k)} = {_toml_value(v)}")
    for k, v in subs.items():
        _emit_table(lines, f"{name}.{_key(k)}" if name else _key(k), v, inline_figures)


def dump_variant(doc: Mapping[str, Any], header: str = "") -> str:
    """Serialise a variant document (as parsed by ``tomllib``) to TOML, figures as inline tables.

    Parameters
    ----------
    doc : mapping
        The document: top-level keys, then one table per section (and ``calibration``).
    header : str
        Comment lines put at the top of the file.

    Returns
    -------
    str
        TOML text ending in a newline.
    """
    lines = [f"# {h}" if h else "#" for h in header.splitlines()] if header else []
    top = {k: v for k, v in doc.items() if not isinstance(v, Mapping)}
    for k, v in top.items():
        lines.append(f"{_key(k)} = {_toml_value(v)}")
    for k, v in doc.items():
        if isinstance(v, Mapping):
            _emit_table(lines, _key(k), v, inline_figures=(k != "calibration"))
    return "\n".join(lines) + "\n"


# --------------------------------------------------------------------------------------------------
# Calibrated documents and files
# --------------------------------------------------------------------------------------------------
def _figure_entry(doc: Mapping[str, Any], path: str) -> dict:
    d: Any = doc
    for part in path.split("."):
        d = d[part]
    return d


def calibrated_document(source: Mapping[str, Any], *, name: str, description: str,
                        figures: Mapping[str, Mapping[str, Any]], calibration: Mapping[str, Any]) -> dict:
    """A copy of the variant document ``source`` with changed figures and a ``[calibration]`` table.

    Parameters
    ----------
    source : mapping
        The prior variant's document (as :func:`freqmap.variants.loading.read_document` returns it); not changed.
    name, description : str
        ``meta.name`` and ``meta.description`` of the new variant; the title gets the suffix
        :data:`CALIBRATED_TITLE_SUFFIX` (once).
    figures : mapping
        Dotted figure path -> keys of its entry to set, in order (``value``, ``source``, ``note`` ...); a key
        mapped to ``None`` is removed (e.g. ``printed``, which no longer applies to a fitted value).
    calibration : mapping
        The ``[calibration]`` table (see :func:`freqmap.variants.loading.validate_calibration`); it replaces one
        the source may have and goes at the end of the file.

    Returns
    -------
    dict
    """
    doc = copy.deepcopy(dict(source))
    doc.pop("calibration", None)
    meta = doc["meta"]
    meta["name"] = name
    meta["title"] = meta["title"].removesuffix(CALIBRATED_TITLE_SUFFIX) + CALIBRATED_TITLE_SUFFIX
    meta["description"] = description
    for path, keys in figures.items():
        entry = _figure_entry(doc, path)
        for k, v in keys.items():
            if v is None:
                entry.pop(k, None)
            else:
                entry[k] = v
    doc["calibration"] = dict(calibration)
    return doc


def render_variant(doc: Mapping[str, Any], origin: str = "<variant>", header: str = "") -> str:
    """The TOML text of the variant document ``doc``, checked to load as a variant.

    Writing the text to a file is the caller's (the offline side writes atomically with
    :func:`freqmap._io.atomic_write_text`; this package stays importable on a controller).

    Parameters
    ----------
    doc : mapping
    origin : str
        File name for error messages (the file the text is meant for).
    header : str
        Comment lines at the top.

    Returns
    -------
    str

    Raises
    ------
    ValidationError
        If the text would not load as a variant.
    """
    text = dump_variant(doc, header)
    parse_crane(tomllib.loads(text), origin=origin)
    return text
