"""Options ``liftsim run`` and ``liftsim demo`` share: ``--foxglove [PORT]`` (the live
Foxglove view, :mod:`liftsim_ros.nodes.foxglove_view`), ``--foxglove-host`` and, for ``run``,
``--record [DIR]`` (the recorder node in the same process; ``/tf`` included)."""

from __future__ import annotations

import argparse
from typing import Any

from liftsim_ros.commands.argtypes import bounded_int
from liftsim_ros.foxglove_view import DEFAULT_HOST, DEFAULT_PORT

VIEW_NODE = "foxglove_view"


def add_view_arguments(p: argparse.ArgumentParser, record: bool = True) -> None:
    p.add_argument(
        "--foxglove",
        nargs="?",
        const=DEFAULT_PORT,
        default=None,
        type=bounded_int(0, 65535),
        metavar="PORT",
        help=f"serve the topics to Foxglove over WebSocket (default port {DEFAULT_PORT})",
    )
    p.add_argument(
        "--foxglove-host",
        default=DEFAULT_HOST,
        metavar="HOST",
        help=f"address the Foxglove server binds to (default {DEFAULT_HOST}: this machine only)",
    )
    if record:
        p.add_argument(
            "--record",
            nargs="?",
            const="",
            default=None,
            metavar="DIR",
            help="record every topic (and /tf) to DIR (default bags/rec-<stamp>)",
        )


def view_nodes(args: argparse.Namespace) -> list[str]:
    """The extra graph nodes the options ask for."""
    return [VIEW_NODE] if getattr(args, "foxglove", None) is not None else []


def view_params(args: argparse.Namespace, case_path: str = "") -> dict[str, dict[str, object]]:
    """Graph parameter overrides for the extra nodes (``case``: the TF heights' lift YAML)."""
    if getattr(args, "foxglove", None) is None:
        return {}
    values: dict[str, object] = {"port": int(args.foxglove), "host": str(args.foxglove_host)}
    if case_path:
        values["case"] = case_path
    return {VIEW_NODE: values}


def start_recording(graph: Any, args: argparse.Namespace, case_path: str = "") -> Any:
    """The recorder node on the graph's context when ``--record`` was given (else None)."""
    if getattr(args, "record", None) is None:
        return None
    from rclpy.parameter import Parameter

    from liftsim_ros.nodes.recorder import Recorder, default_output

    overrides = [Parameter("case", Parameter.Type.STRING, case_path)] if case_path else []
    rec = Recorder(output=args.record or default_output(), context=graph.context, parameter_overrides=overrides)
    graph.add_node(rec)
    print(f"recording to {rec.output}", flush=True)
    return rec


def recorder_case(case_path: str) -> list[Any]:
    """Recorder parameter overrides naming the lift YAML its /tf heights come from."""
    from rclpy.parameter import Parameter

    return [Parameter("case", Parameter.Type.STRING, case_path)] if case_path else []
