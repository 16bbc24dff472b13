"""Publishers for the outputs of a middleware-free component (:mod:`liftsim_ros.outputs`).

``Outlets(node, {topic: message type})`` creates one publisher per topic with the
contract's QoS; ``send(outs)`` publishes each ``(topic, t_ns, message)`` of a list.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any

from rclpy.node import Node

from liftsim_ros.nodes.ros_env import topic_qos


class Outlets:
    def __init__(self, node: Node, topics: Mapping[str, type]):
        self.pubs: dict[str, Any] = {t: node.create_publisher(cls, t, topic_qos(t)) for t, cls in topics.items()}

    def send(self, outs: Iterable[tuple[str, int, Any]]) -> None:
        for topic, _, msg in outs:
            self.pubs[topic].publish(msg)


__all__ = ["Outlets"]
