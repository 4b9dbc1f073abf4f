"""The import graph of the package: layers point down, engines never import each other, and
code outside an engine uses its public API (the package ``mcvesicle.engines.X``)."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "src" / "mcvesicle"

# The layers, lowest first; a module may import only from lower layers (and its own
# package). docs/architecture.md draws the same picture.
LAYERS = (
    ("errors", "parameters"),
    ("geometry",),
    ("config",),
    ("initial", "membrane", "stokes", "close_evaluation", "rheology", "schemes",
     "regimes"),
    ("walls", "probes"),
    ("suspension",),
    ("io",),
    ("driver",),
    ("engines",),
    ("simulate",),
    ("plots", "sweep", "inference"),
    ("paper", "bench"),
    ("cli",),
    ("__main__",),
)
RANK = {name: rank for rank, names in enumerate(LAYERS) for name in names}


def _modules() -> dict[str, Path]:
    out = {}
    for path in PACKAGE.rglob("*.py"):
        parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        out[name] = path
    return out


def _imports(name: str, path: Path) -> set[str]:
    """The mcvesicle modules ``name`` imports, at run time or for type checking."""
    package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            if node.module is None:  # from . import x: the module x
                found |= {f"{module}.{alias.name}" for alias in node.names}
            else:
                found.add(module)
        elif isinstance(node, ast.Import):
            found |= {alias.name for alias in node.names}
    return {m for m in found if m.split(".")[0] == "mcvesicle"}


def _top(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else ""


EDGES = {name: _imports(name, path) for name, path in _modules().items()}


def test_every_module_has_a_layer():
    tops = {_top(m) for m in EDGES} - {""}
    assert tops <= set(RANK), tops - set(RANK)


@pytest.mark.parametrize("module", sorted(m for m in EDGES if m != "mcvesicle"))
def test_imports_point_down(module: str):
    for target in EDGES[module]:
        if target == "mcvesicle" or target == "mcvesicle.__version__":
            continue  # the version string
        if _top(target) == _top(module):
            continue  # within its own package
        assert RANK[_top(target)] < RANK[_top(module)], f"{module} imports {target}"


def test_engines_never_import_each_other_and_others_use_their_api():
    for module, targets in EDGES.items():
        parts = module.split(".")
        for target in targets:
            tparts = target.split(".")
            if tparts[1:2] != ["engines"] or len(tparts) < 3:
                continue
            if parts[1:2] == ["engines"] and len(parts) > 2:
                assert parts[2] == tparts[2], f"{module} imports {target}"
            else:
                assert len(tparts) == 3, f"{module} imports {target}, not the API of {tparts[2]}"
