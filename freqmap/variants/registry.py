"""Registry of crane variants: the shipped files (``freqmap/data/cranes``) and the folders on
``FREQMAP_CRANE_PATH`` by name, or any variant file by path.

Like PyBaMM's parameter sets, a failed lookup names every valid choice. A crane reference (a registered name
or a path) is resolved here: :func:`crane_path` gives the file, :func:`crane_ref` the string a worker process
loads (the calibration's pool uses it; a spec parser can wrap it to put the spec file into its messages).
"""

from __future__ import annotations

from pathlib import Path

from freqmap.errors import UnknownNameError
from freqmap.paths import crane_dirs
from freqmap.variants.loading import parse_crane, read_document
from freqmap.variants.schema import CraneVariant

__all__ = ["available_cranes", "crane_path", "crane_ref", "load_crane"]


def available_cranes() -> list[str]:
    """Registered crane names, sorted: the stems of ``*.toml`` in every folder of :func:`freqmap.paths.crane_dirs`."""
    return sorted({p.stem for d in crane_dirs() if d.is_dir() for p in d.glob("*.toml")})


def _registered(name: str) -> Path | None:
    """The file of a registered name: the first folder of :func:`freqmap.paths.crane_dirs` that has it."""
    for d in crane_dirs():
        cand = d / f"{name}.toml"
        if cand.is_file():
            return cand
    return None


def crane_path(name_or_path: str | Path, base_dir: str | Path | None = None) -> Path:
    """Resolve a registered name or a file path to the variant file.

    Parameters
    ----------
    name_or_path : str or Path
        ``'tj71f72'`` (registered) or a path; anything ending in ``.toml``, with a folder part, or naming an
        existing file is taken as a path.
    base_dir : str or Path, optional
        Folder a relative path is taken from (e.g. the folder of the spec file that names the crane); default
        the working directory.

    Returns
    -------
    Path
        The variant file (as given or joined to ``base_dir``; not resolved).

    Raises
    ------
    UnknownNameError
        If it is neither a registered name nor an existing file; the message lists the valid names.
    """
    raw = Path(name_or_path)
    p = raw if base_dir is None or raw.is_absolute() else Path(base_dir) / raw
    if raw.suffix == ".toml" or p.exists() or len(raw.parts) > 1:
        if not p.is_file():
            raise UnknownNameError(f"crane file '{p}' does not exist")
        return p
    cand = _registered(str(name_or_path))
    if cand is not None:
        return cand
    raise UnknownNameError(f"unknown crane '{name_or_path}'; valid names are {available_cranes()} "
                           "(or give the path to a TOML file)")


def crane_ref(name_or_path: str | Path, base_dir: str | Path | None = None) -> str:
    """A crane reference that any process can load with :func:`load_crane`.

    A registered name stays the name; a path becomes the absolute path of the file, so that worker processes
    with another working directory find it.

    Parameters
    ----------
    name_or_path, base_dir
        As for :func:`crane_path`.

    Returns
    -------
    str

    Raises
    ------
    UnknownNameError
        As :func:`crane_path`.
    """
    p = crane_path(name_or_path, base_dir)
    if p == _registered(str(name_or_path)):  # found by its registered name
        return str(name_or_path)
    return str(p.resolve())


def load_crane(name_or_path: str | Path) -> CraneVariant:
    """Load and validate a crane variant by registered name or TOML path.

    Parameters
    ----------
    name_or_path : str or Path
        ``'tj71f72'`` or ``'path/to/my_crane.toml'``.

    Returns
    -------
    CraneVariant
        With ``path`` set to the file it was read from.

    Raises
    ------
    UnknownNameError
        Unknown name or missing file (the message lists the valid names).
    ValidationError
        Invalid TOML or a figure that breaks the schema (the message names the file and the field).
    """
    path = crane_path(name_or_path)
    return parse_crane(read_document(path), origin=str(path))
