"""Package-wide conventions that guard the architecture (one test module, python-control's kwargs_test spirit).

- The runtime side imports numpy, the standard library, ``freqmap.errors`` and ``freqmap._checks`` only:
  checked statically (ast) and by running it in a process where the offline stack cannot be imported.
- Imports flow one way between the packages (``LAYERS``) and form no cycle, function-level imports included.
- No module over 700 lines, no function over 80 lines, ``__all__`` in every public module, imports at module
  top (optional dependencies in the few places listed in ``DEFERRED_IMPORTS_ALLOWED``; CLI commands may import
  the freqmap subsystem they drive when they run, see ``LAZY_FREQMAP_IMPORTS_UNIT``).
"""

from __future__ import annotations

import ast
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PKG = ROOT / "freqmap"
COEFFS = ROOT / "data" / "maps" / "patu655-appendix-a.json"

#: top-level unit -> the freqmap units it may import (besides itself). Shared modules import nothing of freqmap
#: but ``errors``. Read a row as "may depend on".
SHARED = {"freqmap", "freqmap.errors", "freqmap._checks", "freqmap._io", "freqmap._stats", "freqmap.paths",
          "freqmap._compat", "freqmap.quantities", "freqmap.provenance"}
LAYERS: dict[str, set[str]] = {
    "freqmap.runtime": {"freqmap.errors", "freqmap._checks", "freqmap.quantities"},
    "freqmap.variants": {"freqmap.errors", "freqmap._checks", "freqmap.paths", "freqmap._io", "freqmap.quantities"},
    # the code generators run in a runtime-only install: numpy, the standard library and the runtime
    "freqmap.codegen": {"freqmap", "freqmap.errors", "freqmap._checks", "freqmap.quantities", "freqmap.runtime"},
    "freqmap.model": {"freqmap.variants", "freqmap.runtime"} | SHARED,
    "freqmap.sweep": {"freqmap.model", "freqmap.variants", "freqmap.runtime"} | SHARED,
    "freqmap.fit": {"freqmap.variants", "freqmap.runtime", "freqmap.codegen"} | SHARED,
    "freqmap.report": {"freqmap.fit", "freqmap.variants", "freqmap.runtime"} | SHARED,
    "freqmap.calibration": {"freqmap.sweep", "freqmap.model", "freqmap.variants", "freqmap.fit", "freqmap.report",
                            "freqmap.runtime"} | SHARED,
    "freqmap.pipeline": {"freqmap.sweep", "freqmap.fit", "freqmap.report", "freqmap.model", "freqmap.variants",
                         "freqmap.runtime"} | SHARED,
    "freqmap.bench": {"freqmap.pipeline", "freqmap.sweep", "freqmap.fit", "freqmap.report", "freqmap.model",
                      "freqmap.variants", "freqmap.runtime", "freqmap.calibration", "freqmap.simulate"} | SHARED,
    # tune after simulate (the brief's order): `tune --score simulate` runs the candidates in the virtual test drive
    "freqmap.tune": {"freqmap.fit", "freqmap.sweep", "freqmap.report", "freqmap.variants", "freqmap.runtime",
                     "freqmap.simulate", "freqmap.model"} | SHARED,
    "freqmap.simulate": {"freqmap.model", "freqmap.variants", "freqmap.runtime", "freqmap.fit", "freqmap.sweep",
                         "freqmap.report"} | SHARED,
    "freqmap.cli": {"freqmap.pipeline", "freqmap.sweep", "freqmap.fit", "freqmap.report", "freqmap.model",
                    "freqmap.variants", "freqmap.runtime", "freqmap.calibration", "freqmap.bench",
                    "freqmap.tune", "freqmap.simulate", "freqmap.codegen"} | SHARED,
}
for _shared in SHARED - {"freqmap"}:
    LAYERS[_shared] = {"freqmap", "freqmap.errors"}
LAYERS["freqmap"] = {"freqmap._compat"}

#: (module, function) pairs allowed to import inside a function body, and why
DEFERRED_IMPORTS_ALLOWED = {
    ("freqmap.report.plotting", "pyplot"): "matplotlib.pyplot binds its backend when first imported",
    ("freqmap._compat", "create_module"): "the alias target is named by a string",
    ("freqmap.fit.lookup_table", "write_mat"): "scipy is offline-only: csv and the C header export with the "
                                               "runtime-only install",
    ("freqmap", "_installed_version"): "importlib.metadata only when the dist-info is not on sys.path: its import "
                                        "costs more than numpy's (a fast freqmap --version)",
    ("freqmap._io", "atomic_write_table"): "pyarrow is offline-only: the runtime-only install writes text and "
                                           "JSON through the same writer",
    ("freqmap.cli.info", "read_provenance"): "pyarrow is offline-only: `freqmap info` of a coefficient file or a "
                                             "report runs in the runtime-only install",
}
#: The CLI is thin and starts fast: a command imports the freqmap subsystem it drives when it runs (importing
#: every subsystem up front costs ~1.7 s, loading Exudyn, SciPy and pandas, for `freqmap --help`). Only freqmap
#: modules may be imported that way, and only in freqmap.cli; the standard library and third-party packages go
#: to the top of the module like everywhere else.
LAZY_FREQMAP_IMPORTS_UNIT = "freqmap.cli"
#: packages the runtime must run without
OFFLINE_STACK = ("exudyn", "scipy", "pandas", "pyarrow", "typer", "rich", "matplotlib", "dask", "jsonschema")


def _modules() -> dict[str, Path]:
    out = {}
    for p in sorted(PKG.rglob("*.py")):
        if p.relative_to(PKG).parts[0] in ("data", "pipelines"):
            continue  # shipped data (an example's generator script), not package code
        name = ".".join(p.relative_to(ROOT).with_suffix("").parts)
        out[name.removesuffix(".__init__")] = p
    return out


MODULES = _modules()


def _unit(module: str) -> str:
    """The layer a module belongs to: its package below freqmap, or the top-level module itself."""
    parts = module.split(".")
    return ".".join(parts[:2]) if len(parts) > 1 else module


def _resolve(module: str, path: Path, node: ast.ImportFrom | ast.Import) -> list[str]:
    """freqmap modules an import statement refers to (existing modules only)."""
    if isinstance(node, ast.Import):
        targets = [a.name for a in node.names]
    else:
        pkg = module if path.name == "__init__.py" else module.rsplit(".", 1)[0]
        base = node.module or ""
        if node.level:
            up = pkg.split(".")[: len(pkg.split(".")) - node.level + 1]
            base = ".".join(up + ([base] if base else []))
        targets = [base] + [f"{base}.{a.name}" for a in node.names]
    out = []
    for t in targets:
        while t and t not in MODULES:
            t = t.rsplit(".", 1)[0] if "." in t else ""
        if t and t.startswith("freqmap"):
            out.append(t)
    return out


def _edges() -> dict[str, set[str]]:
    edges: dict[str, set[str]] = {}
    for m, p in MODULES.items():
        edges[m] = set()
        for node in ast.walk(ast.parse(p.read_text())):
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                for t in _resolve(m, p, node):
                    # a module importing its own package (or the package its submodules) is not a cycle
                    if t != m and not m.startswith(t + ".") and not t.startswith(m + "."):
                        edges[m].add(t)
    return edges


EDGES = _edges()


def test_no_import_cycles():
    """Depth-first search over every import, function-level ones included."""
    state: dict[str, int] = {}
    cycles: list[str] = []

    def visit(v: str, stack: list[str]) -> None:
        state[v] = 1
        for w in sorted(EDGES[v]):
            if state.get(w) == 1:
                cycles.append(" -> ".join(stack[stack.index(w):] + [w]))
            elif w not in state:
                visit(w, stack + [w])
        state[v] = 2

    for v in sorted(EDGES):
        if v not in state:
            visit(v, [v])
    assert not cycles, "import cycles:\n" + "\n".join(cycles)


def test_imports_flow_one_way():
    bad = []
    for m, targets in EDGES.items():
        unit = _unit(m)
        allowed = LAYERS.get(unit)
        assert allowed is not None, f"{m}: unit {unit} has no row in LAYERS (add it, with what it may import)"
        for t in targets:
            tu = _unit(t)
            if tu != unit and tu not in allowed:
                bad.append(f"{m} imports {t} ({unit} may import {sorted(allowed)})")
    assert not bad, "\n".join(bad)


@pytest.mark.parametrize("package, allowed_freqmap", [
    ("freqmap.runtime", {"freqmap", "freqmap.errors", "freqmap._checks", "freqmap.quantities"}),
    ("freqmap.codegen", {"freqmap", "freqmap.errors", "freqmap._checks", "freqmap.quantities", "freqmap.runtime"}),
])
def test_runtime_imports_numpy_stdlib_errors_checks_only(package, allowed_freqmap):
    """Static check: every import in freqmap/runtime/ (and the code generators, which run in a runtime-only
    install) is numpy, the standard library or an allowed freqmap module."""
    bad = []
    for m, p in MODULES.items():
        if not m.startswith(package):
            continue
        for node in ast.walk(ast.parse(p.read_text())):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and not node.level:
                names = [node.module or ""]
            for n in names:
                top = n.split(".")[0]
                if top == "freqmap":
                    if not (n in allowed_freqmap or n.startswith(("freqmap.runtime", package))):
                        bad.append(f"{m}: {n}")
                elif top != "numpy" and top not in sys.stdlib_module_names:
                    bad.append(f"{m}: {n}")
    assert not bad, "runtime imports outside numpy/stdlib/errors/_checks:\n" + "\n".join(bad)


def test_runtime_runs_without_the_offline_stack(tmp_path):
    """In a process where exudyn, scipy, pandas, ... raise ImportError: import every runtime module, load a
    shipped coefficient file and run 1,000 controller steps."""
    code = textwrap.dedent(f"""
        import importlib, pkgutil, sys
        BLOCKED = {OFFLINE_STACK!r}

        class Block:
            def find_spec(self, name, path=None, target=None):
                if name.split(".")[0] in BLOCKED:
                    raise ImportError(f"blocked for the runtime contract: {{name}}")
                return None

        sys.meta_path.insert(0, Block())
        import freqmap.runtime as rt
        mods = [m.name for m in pkgutil.walk_packages(rt.__path__, "freqmap.runtime.")]
        for name in mods:
            importlib.import_module(name)
        from freqmap.variants import load_crane  # standard-library TOML parsing: allowed on a controller

        crane = load_crane("patu655")
        fmap = rt.FrequencyMap.load({str(COEFFS)!r})
        ctl = rt.Controller(fmap, crane, sample_time_s=0.01)
        a1 = crane.lift_cylinder.piston_area_m2
        for k in range(1000):
            out = ctl.step(2.0 if k < 500 else 0.0, 0.0, 0.2 + 1e-4 * k, 0.39, 0.0, 4.0e4 / a1, 1.0e5)
            assert out.lift_valve_v == out.lift_valve_v and out.f1_hz == out.f1_hz
        import freqmap.codegen as cg  # freqmap export's generators: runtime-only too
        for name in [m.name for m in pkgutil.walk_packages(cg.__path__, "freqmap.codegen.")]:
            importlib.import_module(name)
        import json
        d = json.load(open({str(COEFFS)!r}))
        assert "patu655_f1_hz(" in cg.export_c_header(d, precision_name="float32")
        loaded = sorted(m for m in sys.modules if m.split(".")[0] in BLOCKED)
        assert not loaded, loaded
        print(len(mods), "modules", out.f1_hz)
    """)
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path, timeout=120)
    assert r.returncode == 0, r.stderr
    n_mods, _, f1 = r.stdout.split()
    assert int(n_mods) >= 5
    assert 0.5 < float(f1) < 10.0


def _functions(tree: ast.AST):
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            yield node


@pytest.mark.parametrize("module", sorted(MODULES))
def test_module_conventions(module):
    path = MODULES[module]
    text = path.read_text()
    n_lines = text.count("\n") + (not text.endswith("\n"))
    assert n_lines <= 700, f"{path}: {n_lines} lines (at most 700)"
    tree = ast.parse(text)
    long = [f"{f.name} ({f.end_lineno - f.lineno + 1} lines)" for f in _functions(tree)
            if f.end_lineno - f.lineno + 1 > 80]
    assert not long, f"{path}: functions over 80 lines: {long}"
    leaf = module.rsplit(".", 1)[-1]
    public = not leaf.startswith("_") or path.name == "__init__.py"
    if public and module != "freqmap":
        has_all = any((isinstance(n, ast.Assign) and any(getattr(t, "id", None) == "__all__" for t in n.targets))
                      or (isinstance(n, ast.AnnAssign) and getattr(n.target, "id", None) == "__all__")
                      for n in tree.body)
        assert has_all, f"{path}: public module without __all__"
    deferred = []
    for f in _functions(tree):
        for node in ast.walk(f):
            if not isinstance(node, (ast.Import, ast.ImportFrom)) or (module, f.name) in DEFERRED_IMPORTS_ALLOWED:
                continue
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else [node.module or ""]
            lazy_ok = _unit(module) == LAZY_FREQMAP_IMPORTS_UNIT and all(n.startswith("freqmap.") for n in names)
            if not lazy_ok:
                deferred.append(f"{f.name}: line {node.lineno}")
    assert not deferred, f"{path}: imports inside functions (move them to the top): {deferred}"


def test_importing_freqmap_imports_only_the_standard_library():
    code = ("import sys; before = set(sys.modules); import freqmap; "
            "new = {m.split('.')[0] for m in set(sys.modules) - before}; "
            "print(sorted(n for n in new if n != 'freqmap' and n not in sys.stdlib_module_names))")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "[]"


@pytest.mark.parametrize("old, name", [("freqmap.controller", "Controller"), ("freqmap.filters", "AdaptiveLowPass2"),
                                       ("freqmap.cranes", "load_crane"), ("freqmap.coeffs", "load_coeffs")])
def test_old_import_paths_still_work_with_a_warning(old, name):
    code = (f"import warnings; warnings.simplefilter('always')\n"
            f"with warnings.catch_warnings(record=True) as w:\n"
            f"    from {old} import {name}\n"
            f"print(w[0].category.__name__, str(w[0].message))")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith("DeprecationWarning") and "moved to freqmap." in r.stdout


def test_runtime_frequency_map_old_attribute_path():
    import freqmap.runtime

    assert freqmap.runtime.FrequencyMap.__name__ == "FrequencyMap"
