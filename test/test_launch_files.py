"""The launch files, read with ``ast`` (ros2launch cannot be installed here): every executable is a
console script of setup.py, every parameter file exists under config/, is installed by
setup.py's data_files and is keyed by the node's (namespaced) name, every parameter override
is one the node declares, every remapping starts from a contract topic."""

from __future__ import annotations

import ast
import fnmatch
from pathlib import Path
from typing import Any

import pytest
import yaml

from liftsim_ros import contract

REPO = Path(__file__).resolve().parent.parent
LAUNCH = sorted((REPO / "launch").glob("*.launch.py"))


def _setup() -> tuple[set[str], list[str]]:
    """setup.py's node console scripts and the glob patterns its data_files install."""
    tree = ast.parse((REPO / "setup.py").read_text(encoding="utf-8"))
    nodes: set[str] = set()
    globs: list[str] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Assign) and any(isinstance(t, ast.Name) and t.id == "NODES" for t in node.targets):
            nodes = {e.value for e in node.value.elts if isinstance(e, ast.Constant)}  # type: ignore[attr-defined]
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "glob":
            globs.append(node.args[0].value)  # type: ignore[attr-defined]
    return nodes, globs


def _helpers(tree: ast.Module) -> dict[str, list[str]]:
    """Parameter-file helpers: function name -> the directory parts after FindPackageShare."""
    out = {}
    for fn in tree.body:
        if isinstance(fn, ast.FunctionDef):
            for call in ast.walk(fn):
                if isinstance(call, ast.Call) and getattr(call.func, "id", "") == "PathJoinSubstitution":
                    parts = [e.value for e in call.args[0].elts if isinstance(e, ast.Constant)]  # type: ignore[attr-defined]
                    out[fn.name] = parts
    return out


def _kw(call: ast.Call, name: str) -> Any:
    return next((k.value for k in call.keywords if k.arg == name), None)


def _const(node: Any, tree: ast.Module) -> Any:
    """A string constant, or a module-level NAME bound to one."""
    if isinstance(node, ast.Constant):
        return node.value
    if isinstance(node, ast.Name):
        for st in tree.body:
            if isinstance(st, ast.Assign) and any(getattr(t, "id", "") == node.id for t in st.targets):
                return _const(st.value, tree)
    if isinstance(node, ast.JoinedStr):  # f"/{site}/lift_1": the parts we can see
        return "".join(v.value if isinstance(v, ast.Constant) else "*" for v in node.values)
    return None


def _launch_args(tree: ast.Module) -> dict[str, str]:
    out = {}
    for call in ast.walk(tree):
        if isinstance(call, ast.Call) and getattr(call.func, "id", "") == "DeclareLaunchArgument":
            out[call.args[0].value] = _const(_kw(call, "default_value"), tree)  # type: ignore[attr-defined]
    return out


@pytest.mark.parametrize("path", LAUNCH, ids=lambda p: p.name)
def test_launch_file_names_only_what_exists(path: Path) -> None:
    source = path.read_text(encoding="utf-8")
    tree = ast.parse(source)
    assert any(isinstance(f, ast.FunctionDef) and f.name == "generate_launch_description" for f in tree.body)
    nodes, globs = _setup()
    helpers = _helpers(tree)
    args = _launch_args(tree)
    calls = [c for c in ast.walk(tree) if isinstance(c, ast.Call) and getattr(c.func, "id", "") == "Node"]
    assert len(calls) >= 5
    full_names = []
    for call in calls:
        namespace = _const(_kw(call, "namespace"), tree) or ""
        name = _const(_kw(call, "name"), tree)
        full_names.append(f"{namespace}/{name}" if namespace else name)
    # every parameter file the launch file names (also through a helper's argument) exists, is
    # installed and is keyed by one of the launched nodes
    files = [c for c in ast.walk(tree) if isinstance(c, ast.Call) and getattr(c.func, "id", "") in helpers]
    assert files
    for item in files:
        rel = Path(*helpers[item.func.id], item.args[0].value)  # type: ignore[attr-defined]
        assert (REPO / rel).is_file(), f"{path.name}: {rel} does not exist"
        assert any(fnmatch.fnmatch(str(rel), g) for g in globs), f"{rel} is not installed by setup.py"
        keys = list(yaml.safe_load((REPO / rel).read_text(encoding="utf-8")))
        assert any(fnmatch.fnmatch(k, pattern) for k in keys for pattern in full_names), (rel, keys)
    for call in calls:
        assert _const(_kw(call, "package"), tree) == "liftsim_ros"
        exe = _const(_kw(call, "executable"), tree)
        assert exe in nodes, f"{path.name}: executable {exe!r} is not a console script of setup.py"
        name = _const(_kw(call, "name"), tree)
        namespace = _const(_kw(call, "namespace"), tree) or ""
        node_src = (REPO / "liftsim_ros" / "nodes" / f"{exe}.py").read_text(encoding="utf-8")
        declared = set()
        cfg = REPO / "config" / f"{exe}.yaml"
        if cfg.is_file():  # the node's params file lists (and comments) every parameter
            declared |= set(next(iter(yaml.safe_load(cfg.read_text(encoding="utf-8")).values()))["ros__parameters"])
        if "load_case_parameter(" in node_src:
            declared.add("case")
        params = _kw(call, "parameters")
        assert params is not None, exe
        for item in params.elts:
            if isinstance(item, ast.Call):
                assert getattr(item.func, "id", "") in helpers, ast.unparse(item)
                rel = Path(*helpers[item.func.id], item.args[0].value)  # type: ignore[attr-defined]
                keys = list(yaml.safe_load((REPO / rel).read_text(encoding="utf-8")))
                full = f"{namespace}/{name}" if namespace else name
                assert any(fnmatch.fnmatch(k, full) for k in keys), (rel, keys, full)
            elif isinstance(item, ast.Dict):
                for k in item.keys:
                    key = k.value  # type: ignore[union-attr]
                    ok = key == "use_sim_time" or key in declared or f'"{key}"' in node_src
                    assert ok, f"{exe} declares no parameter {key!r}"
            elif isinstance(item, ast.Name):  # a dict bound in the function (common = {...})
                continue
            else:
                raise AssertionError(ast.unparse(item))
        remaps = _kw(call, "remappings")
        for pair in remaps.elts if remaps is not None else []:
            src, dst = pair.elts
            assert src.value in {t.name for t in contract.TOPICS}, ast.unparse(pair)
            target = dst.value if isinstance(dst, ast.Constant) else args[dst.args[0].value]
            assert target.startswith("/"), ast.unparse(pair)


def test_launch_files_are_installed() -> None:
    _, globs = _setup()
    assert LAUNCH and all(any(fnmatch.fnmatch(f"launch/{p.name}", g) for g in globs) for p in LAUNCH)
    assert {p.name for p in LAUNCH} >= {"twin.launch.py", "fleet.launch.py"}
