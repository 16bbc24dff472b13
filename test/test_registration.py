"""A node is registered in four places: ``setup.py`` (NODES: its console script), its module in
``liftsim_ros/nodes/`` (what :func:`liftsim_ros.nodes.graph.make_node` creates), the topic contract
(``liftsim_ros/contract.py``: the topics it publishes) and the README's Nodes table. These tests
fail when a node is only half added."""

from __future__ import annotations

import ast
import importlib
import inspect
import re
from pathlib import Path

import pytest

from liftsim_ros import contract

ROOT = Path(__file__).resolve().parent.parent
NODES_DIR = ROOT / "liftsim_ros" / "nodes"
#: modules of liftsim_ros/nodes that are not nodes
HELPERS = {"__init__", "graph", "outlets", "ros_env", "controller_gate"}
#: publishers in the contract that are not nodes of this package
EXTERNAL = {"batch runner", "player", "demo clock", "building sensors", "controllers", "operator",
            "drive encoder (live mode)", "every node", "recorder", "foxglove view",
            "dispatcher", "controller gate"}  # fmt: skip


def setup_nodes() -> list[str]:
    tree = ast.parse((ROOT / "setup.py").read_text(encoding="utf-8"))
    for node in ast.walk(tree):
        if isinstance(node, ast.Assign) and any(isinstance(t, ast.Name) and t.id == "NODES" for t in node.targets):
            return list(ast.literal_eval(node.value))
    raise AssertionError("setup.py has no NODES list")


def test_setup_nodes_are_the_node_modules() -> None:
    modules = {p.stem for p in NODES_DIR.glob("*.py")} - HELPERS
    assert set(setup_nodes()) == modules, "setup.py NODES and the modules in liftsim_ros/nodes/ differ"


@pytest.mark.parametrize("name", setup_nodes())
def test_every_node_has_main_and_is_creatable_by_the_graph(name: str) -> None:
    from rclpy.node import Node

    mod = importlib.import_module(f"liftsim_ros.nodes.{name}")
    assert callable(getattr(mod, "main", None)), f"liftsim_ros.nodes.{name} has no main() (its console script)"
    classes = [c for c in vars(mod).values()
               if inspect.isclass(c) and issubclass(c, Node) and c.__module__ == mod.__name__]  # fmt: skip
    assert callable(getattr(mod, "make_node", None)) or len(classes) == 1, (
        f"liftsim_ros.nodes.{name}: graph.make_node needs make_node(**kwargs) or exactly one Node class"
    )


def test_graph_and_demo_name_registered_nodes() -> None:
    from liftsim_ros.commands.demo import NODES as DEMO
    from liftsim_ros.nodes.graph import CORE_NODES

    assert set(CORE_NODES) <= set(setup_nodes())
    assert set(DEMO) <= set(setup_nodes())


def _publishers(t: contract.Topic) -> list[str]:
    return [p.strip() for p in t.publisher.split(" / ")]


def test_contract_publishers_are_registered_nodes() -> None:
    nodes = set(setup_nodes())
    for t in contract.TOPICS + contract.TF_TOPICS:
        for pub in _publishers(t):
            assert pub in nodes or pub in EXTERNAL, f"{t.name}: {pub!r} is not a node in setup.py nor external"


def test_nodes_publish_their_contract_topics() -> None:
    """Every contract topic a node is named as publisher of appears in that node's code (its module or the
    middleware-free outputs layer it publishes from)."""
    outputs = "".join(p.read_text(encoding="utf-8") for p in (ROOT / "liftsim_ros" / "outputs").glob("*.py"))
    for t in contract.TOPICS:
        for pub in _publishers(t):
            if pub in EXTERNAL or t.name == "/diagnostics":
                continue
            src = (NODES_DIR / f"{pub}.py").read_text(encoding="utf-8")
            assert f'"{t.name}"' in src or f'"{t.name}"' in outputs, f"{pub} is the contract's publisher of {t.name}"


def test_readme_nodes_table_lists_every_node() -> None:
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    section = text.split("\n## Nodes", 1)[1].split("\n## ", 1)[0]
    first_cells = re.findall(r"^\| ([^|]+) \|", section, flags=re.M)
    listed = {n for cell in first_cells for n in re.findall(r"`([a-z_]+)`", cell)}
    missing = set(setup_nodes()) - listed
    assert not missing, f"README Nodes table does not list {sorted(missing)}"


def test_every_named_vector_topic_has_a_name_schema() -> None:
    """Writers and readers of a JointState topic go through its schema (10.4): the topic list and the schemas agree."""
    joint = {t.name for t in contract.TOPICS if t.type == "sensor_msgs/msg/JointState"}
    free_form = {"/twin/ride_quality"}  # figure names with units, from ride_quality.RideQuality's fields
    assert joint - free_form == set(contract.SCHEMAS)


def test_readme_topic_table_is_the_contract() -> None:
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    assert contract.markdown_table() in text, "README topic table is stale: paste contract.markdown_table()"
