"""Layering (issue 10.5): a module imports only from its own layer or below, and the README's layout
section names every package and top-level module of the tree.

Layers, bottom to top (as the README states them)."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PKG = ROOT / "liftsim_ros"
LAYERS: tuple[tuple[str, ...], ...] = (
    ("contract", "levels", "timeunits", "validate", "errors", "__init__"),
    ("physics",),
    ("monitors",),
    ("io",),
    ("outputs",),
    ("batch", "bridge", "study", "tf"),
    ("nodes", "foxglove_view"),
    ("commands", "bench", "cli"),
)
RANK = {name: k for k, names in enumerate(LAYERS) for name in names}


def _part(module: str) -> str:
    """The layer key of ``liftsim_ros.<part>...``."""
    return module.split(".")[1] if module.count(".") else "__init__"


def _imports(path: Path) -> list[tuple[int, str]]:
    """(line, liftsim_ros module) of every import in a file, lazy ones inside functions included."""
    out = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("liftsim_ros"):
            if node.module == "liftsim_ros":  # from liftsim_ros import contract, tf
                out += [(node.lineno, f"liftsim_ros.{a.name}") for a in node.names]
            else:
                out.append((node.lineno, node.module))
        elif isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names if a.name.startswith("liftsim_ros.")]
    return out


def _modules() -> list[Path]:
    return sorted(p for p in PKG.rglob("*.py") if "__pycache__" not in p.parts)


def test_every_module_has_a_layer() -> None:
    parts = {_part(".".join(p.relative_to(ROOT).with_suffix("").parts)) for p in _modules()}
    assert parts <= set(RANK), f"modules without a layer: {sorted(parts - set(RANK))}"


@pytest.mark.parametrize("path", _modules(), ids=lambda p: str(p.relative_to(PKG)))
def test_no_module_imports_a_layer_above_it(path: Path) -> None:
    own = _part(".".join(path.relative_to(ROOT).with_suffix("").parts))
    for line, mod in _imports(path):
        other = _part(mod)
        if other in RANK and own in RANK:
            where = f"{path.relative_to(ROOT)}:{line} ({own})"
            assert RANK[other] <= RANK[own], f"{where} imports {mod} ({other}), a layer above"


def test_readme_layout_names_the_tree() -> None:
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    block = text.split("\n## Layout", 1)[1].split("```", 2)[1]
    packages = sorted(p.parent.name for p in PKG.glob("*/__init__.py"))
    modules = sorted(p.name for p in PKG.glob("*.py") if p.name != "__init__.py")
    top = sorted(p.name for p in ROOT.iterdir()
                 if p.is_dir() and not p.name.startswith(".") and "egg-info" not in p.name)  # fmt: skip
    for name in packages:
        assert f"  {name}/" in block, f"README layout does not name liftsim_ros/{name}/"
    for name in modules:
        assert name in block, f"README layout does not name liftsim_ros/{name}"
    for name in top:
        assert f"{name}/" in block, f"README layout does not name {name}/"
