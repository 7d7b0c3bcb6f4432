"""Helpers the notebooks in ``notebooks/`` share: the figure unit check, ``show`` and the data to validate.

Every notebook draws through :func:`show`, which asserts that each axis label carries a unit in
``[brackets]`` (``[-]`` for dimensionless) before the figure is displayed and closed; the last cell of a
notebook asserts with :func:`assert_all_shown` that no figure bypassed it. matplotlib comes from
:func:`freqmap.report.plotting.pyplot` (Agg), so :func:`show` displays a rendered PNG, which Jupyter shows
whatever back end is active.

The data a notebook validates is a parameter (:func:`notebook_inputs`): the environment variables
``FREQMAP_NOTEBOOK_EIGENDATA`` (an eigendata table, ``.csv`` or ``.parquet``), ``FREQMAP_NOTEBOOK_COEFFS``
(a coefficient file, e.g. ``out/<crane>/coeffs.json`` of ``freqmap run``) and ``FREQMAP_NOTEBOOK_CRANE`` (a
crane variant, registered name or ``.toml`` file, for the notebooks that build its model). Without them a
notebook uses the thesis's Appendix A eigendata and the thesis's cranes.
"""

from __future__ import annotations

import io
import os
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from freqmap.errors import ValidationError
from freqmap.fit import load_coeffs
from freqmap.paths import REFERENCE_DIR
from freqmap.report.plotting import pyplot

try:  # IPython comes with the ``dev`` extra (Jupyter); outside a notebook show() only checks and closes
    from IPython.display import Image, display
except ImportError:  # pragma: no cover - exercised only without IPython
    Image = display = None

__all__ = ["COEFFS_ENV", "CRANE_ENV", "EIGENDATA_ENV", "THESIS_CRANES", "THESIS_EIGENDATA", "NotebookInputs",
           "assert_all_shown", "check_axis_units", "notebook_inputs", "show", "xy_grid"]

#: Environment variable naming the eigendata table a notebook validates against.
EIGENDATA_ENV = "FREQMAP_NOTEBOOK_EIGENDATA"
#: Environment variable naming the coefficient file a notebook validates.
COEFFS_ENV = "FREQMAP_NOTEBOOK_COEFFS"
#: Environment variable naming the crane variant (registered name or .toml file) a notebook builds the model of.
CRANE_ENV = "FREQMAP_NOTEBOOK_CRANE"
#: The cranes of the thesis's Appendix A (the default of the notebooks that build models).
THESIS_CRANES = ("patu655", "tj71f72", "tj71f100")
#: The default eigendata: the thesis's Appendix A (all three cranes).
THESIS_EIGENDATA = REFERENCE_DIR / "thesis_appendix_a.csv"
_UNIT = re.compile(r"\[[^\]]+\]")
_EIGENDATA_SUFFIXES = (".csv", ".parquet")


def _axis_label(ax, which: str) -> str:
    """Label of axis 'x', 'y' or 'z' of ax; for x/y also that of a shared sibling (panel grids)."""
    label = getattr(ax, f"get_{which}label")()
    if not label and which in "xy":
        group = ax.get_shared_x_axes() if which == "x" else ax.get_shared_y_axes()
        label = next((getattr(s, f"get_{which}label")() for s in group.get_siblings(ax)
                      if getattr(s, f"get_{which}label")()), "")
    return label


def check_axis_units(fig) -> None:
    """Raise AssertionError if a visible axes of ``fig`` has an axis label without a [unit]."""
    for ax in fig.axes:
        if not ax.get_visible() or not ax.axison:
            continue
        if ax.get_label() == "<colorbar>":
            labels = {"colorbar": ax.get_ylabel() or ax.get_xlabel()}
        else:
            axes = ("x", "y", "z") if hasattr(ax, "get_zlabel") else ("x", "y")
            labels = {w: _axis_label(ax, w) for w in axes}
        for which, text in labels.items():
            assert _UNIT.search(text or ""), (
                f"figure {fig.number}, axes {ax.get_title()!r}: {which} label {text!r} has no unit in [brackets]")


def show(fig, dpi: int = 90) -> None:
    """Check the unit labels, render ``fig``, display it as a PNG (in Jupyter) and close it."""
    check_axis_units(fig)
    fig.canvas.draw()
    if display is not None:
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=dpi)
        display(Image(data=buf.getvalue()))
    pyplot().close(fig)


def assert_all_shown() -> None:
    """The last cell's check: no open figure, i.e. none bypassed :func:`show` (and its unit check)."""
    plt = pyplot()
    assert not plt.get_fignums(), f"figure(s) {plt.get_fignums()} were not shown through show() (unit check)"
    print("every figure passed the unit-label check")


@dataclass(frozen=True)
class NotebookInputs:
    """What a notebook validates: an eigendata table and, optionally, a coefficient file (its dict) and a crane
    variant (a registered name or the path of a ``.toml`` file, as :func:`freqmap.variants.load_crane` takes it)."""

    eigendata: Path
    coeffs_path: Path | None
    coeffs: dict | None
    crane: str | None = None

    @property
    def is_thesis_data(self) -> bool:
        """True when the eigendata is the thesis's Appendix A (the notebooks then assert the thesis's numbers)."""
        return self.eigendata.resolve() == THESIS_EIGENDATA.resolve()


def _existing(path: str, var: str, suffixes: tuple[str, ...]) -> Path:
    p = Path(path).expanduser()
    if not p.is_file():
        raise ValidationError(f"{var}={path}: no such file")
    if p.suffix.lower() not in suffixes:
        raise ValidationError(f"{var}={path}: file type {p.suffix!r} is not one of {', '.join(suffixes)}")
    return p


def notebook_inputs(environ=None) -> NotebookInputs:
    """Read :data:`EIGENDATA_ENV`, :data:`COEFFS_ENV` and :data:`CRANE_ENV` (default: the thesis's Appendix A, no
    coefficient file, no crane: the thesis's cranes).

    With only a coefficient file given, the eigendata is the ``eigendata.parquet`` next to it (where
    ``freqmap run`` writes both) if that exists, else the thesis data. The coefficient file is loaded and
    schema-checked (:func:`freqmap.fit.load_coeffs`).

    Raises
    ------
    ValidationError
        A named file that does not exist or has the wrong type, or a coefficient file that fails its checks
        (a crane given by name is checked when the notebook loads it).
    """
    env = os.environ if environ is None else environ
    coeffs_path = coeffs = None
    crane = env.get(CRANE_ENV) or None
    if crane is not None and (crane.lower().endswith(".toml") or os.sep in crane):
        crane = str(_existing(crane, CRANE_ENV, (".toml",)))
    if env.get(COEFFS_ENV):
        coeffs_path = _existing(env[COEFFS_ENV], COEFFS_ENV, (".json",))
        coeffs = load_coeffs(coeffs_path)
    if env.get(EIGENDATA_ENV):
        eig = _existing(env[EIGENDATA_ENV], EIGENDATA_ENV, _EIGENDATA_SUFFIXES)
    elif coeffs_path is not None and (coeffs_path.parent / "eigendata.parquet").is_file():
        eig = coeffs_path.parent / "eigendata.parquet"
    else:
        eig = THESIS_EIGENDATA
    return NotebookInputs(eigendata=eig, coeffs_path=coeffs_path, coeffs=coeffs, crane=crane)


def xy_grid(sub, value):
    """(X, Y) grid of one tip mass: unique lift strokes [m], jib strokes [m] and a (ny, nx) array of ``value``.

    ``sub`` has ``lift_stroke_m`` and ``jib_stroke_m`` columns; cells without a point are NaN. Both notebook
    01 (residual maps) and 02 (model - thesis maps) draw their per-mass panels from it.
    """
    xs, ys = np.unique(sub["lift_stroke_m"]), np.unique(sub["jib_stroke_m"])
    z = np.full((ys.size, xs.size), np.nan)
    z[np.searchsorted(ys, sub["jib_stroke_m"]), np.searchsorted(xs, sub["lift_stroke_m"])] = value
    return xs, ys, z
