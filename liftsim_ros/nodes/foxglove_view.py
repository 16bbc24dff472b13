"""foxglove_view: serves the twin's topics to Foxglove over its WebSocket protocol.

Subscribes raw (CDR as received) to every contract topic except ``/clock``, with the
contract's QoS, and forwards each message to a :class:`liftsim_ros.foxglove_view.FoxgloveView`
(official foxglove-sdk server) stamped with the node's clock (sim time under
``use_sim_time``); ``/tf`` and ``/tf_static`` are added from the drive state and sway.
Open Foxglove, "Open connection" → ``ws://127.0.0.1:<port>``, and import
``foxglove/liftsim.json`` as the layout.

Parameters: ``host`` (``127.0.0.1``: loopback only; ``0.0.0.0`` to serve other machines),
``port`` (8765; 0 = any free port), ``case`` (the lift YAML the TF heights come from;
"" = the embedded default), ``tf`` (true).
"""

from __future__ import annotations

from typing import Any

from rclpy.node import Node

from liftsim_ros.errors import ConfigError
from liftsim_ros.foxglove_view import DEFAULT_HOST, DEFAULT_PORT, FoxgloveView
from liftsim_ros.nodes.ros_env import declare, load_case_parameter, msg_type, spin_node, topic_qos
from liftsim_ros.tf import FrameGeometry


class FoxgloveViewNode(Node):
    def __init__(self, **kwargs: Any):
        super().__init__("foxglove_view", **kwargs)
        p = declare(self, {"host": DEFAULT_HOST, "port": DEFAULT_PORT, "tf": True})
        port = p["port"]
        if not isinstance(port, int) or not 0 <= port <= 65535:
            raise ConfigError("port", port, "must be a TCP port 0..65535 (0: any free port)")
        frames = FrameGeometry.of(load_case_parameter(self)) if bool(p["tf"]) else None
        self.view = FoxgloveView(frames, host=str(p["host"]), port=port)
        clock = self.get_clock()
        from liftsim_ros import contract

        for t in contract.TOPICS:
            if t.name == "/clock":
                continue

            def forward(data: bytes, name: str = t.name, type_name: str = t.type) -> None:
                self.view.log(name, type_name, data, clock.now().nanoseconds)

            self.create_subscription(msg_type(t.name), t.name, forward, topic_qos(t.name), raw=True)
        self.get_logger().info(
            f"Foxglove WebSocket server on ws://{self.view.host}:{self.view.port} ({len(self.view.topics)} channels)"
        )

    def destroy_node(self) -> None:
        self.view.close()
        super().destroy_node()


def make_node(**kwargs: Any) -> FoxgloveViewNode:
    return FoxgloveViewNode(**kwargs)


def main(args: list[str] | None = None) -> None:
    spin_node(make_node, args, "foxglove_view")


if __name__ == "__main__":
    main()
