"""Packaging: what the code imports is declared (setup.py / package.xml), and everything
requirements.txt and setup.py name is pinned in constraints.txt (what dev.sh installs with)."""

from __future__ import annotations

import ast
import re
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

from liftsim_ros import contract

REPO = Path(__file__).resolve().parent.parent
#: import name -> distribution name, where they differ
DIST = {"yaml": "pyyaml", "zenoh": "eclipse-zenoh", "foxglove": "foxglove-sdk", "distributed": "dask"}


def _name(req: str) -> str:
    return re.split(r"[<>=\[ ;]", req.strip(), maxsplit=1)[0].lower().replace("_", "-")


def _setup_requires() -> tuple[set[str], set[str]]:
    tree = ast.parse((REPO / "setup.py").read_text(encoding="utf-8"))
    call = next(n for n in ast.walk(tree) if isinstance(n, ast.Call) and getattr(n.func, "id", "") == "setup")
    kw = {k.arg: k.value for k in call.keywords}
    install = {_name(e.value) for e in kw["install_requires"].elts}  # type: ignore[attr-defined]
    extras = {_name(e.value) for v in kw["extras_require"].values for e in v.elts}  # type: ignore[attr-defined]
    return install, extras


def _constraints() -> dict[str, str]:
    out = {}
    for line in (REPO / "constraints.txt").read_text(encoding="utf-8").splitlines():
        m = re.match(r"^([A-Za-z0-9_.-]+)==(\S+)$", line.strip())
        if m:
            out[m.group(1).lower().replace("_", "-")] = m.group(2)
    return out


def _third_party_imports() -> set[str]:
    found: set[str] = set()
    for path in (REPO / "liftsim_ros").rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                found |= {a.name.split(".")[0] for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                found.add(node.module.split(".")[0])
    return {n for n in found if n not in sys.stdlib_module_names and n != "liftsim_ros"}


def test_every_import_is_declared() -> None:
    install, extras = _setup_requires()
    ros = {e.text for e in ET.parse(REPO / "package.xml").getroot() if e.tag == "exec_depend"}
    for name in sorted(_third_party_imports()):
        if name in ros:
            continue
        dist = DIST.get(name, name).lower()
        assert dist in install | extras, f"liftsim_ros imports {name!r}: not in setup.py install_requires/extras"
    # the message packages of every contract type (and rclpy) are ROS dependencies
    for t in [*contract.TOPICS, *contract.TF_TOPICS]:
        assert t.type.split("/")[0] in ros, t.type
    assert "rclpy" in ros and "launch_ros" in ros


def test_constraints_pin_everything_installed() -> None:
    pins = _constraints()
    install, extras = _setup_requires()
    reqs = {_name(line) for line in (REPO / "requirements.txt").read_text(encoding="utf-8").splitlines()
            if line.strip() and not line.startswith("#")}  # fmt: skip
    missing = sorted(n for n in (install | extras | reqs) - {"setuptools"} if n not in pins)
    assert not missing, f"not pinned in constraints.txt: {missing}"
    # requirements.txt's own pins agree with the constraints
    for line in (REPO / "requirements.txt").read_text(encoding="utf-8").splitlines():
        m = re.match(r"^([A-Za-z0-9_.-]+)==(\S+)$", line.strip())
        if m:
            assert pins[_name(m.group(1))] == m.group(2), line
    dev = (REPO / "dev.sh").read_text(encoding="utf-8")
    assert "-c constraints.txt -r requirements.txt" in dev
