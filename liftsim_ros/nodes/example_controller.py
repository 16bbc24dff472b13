"""example_controller: a minimal external controller for the gated lock-step graph (a template).

What a user's own rclpy controller does (:mod:`liftsim_ros.nodes.controller_gate` has the
protocol): it subscribes to observations — here ``/building/sway/estimate`` (the larger plane's
amplitude) and ``/twin/risk/impact`` (the smallest margin) — and on each ``/controller/step``
decides, publishes its action on ``/drive/speed_limit`` and answers on ``/controller/answer``
(stamp = the request's, frame_id = its name). Its rule: the rated speed while the sway amplitude
is below ``slow_amplitude_m`` and every impact margin above ``slow_margin_m``, else
``reduced_speed_m_s``; with ``park_amplitude_m`` > 0 it also sends the car to ``park_floor_m`` on
``/drive/command`` once when the amplitude reaches it. Only standard messages and rclpy are used
(the contract's QoS comes from :func:`liftsim_ros.nodes.ros_env.topic_qos`; any ``QoSProfile``
with the same reliability and durability works).

Run it next to a gated graph (``liftsim run --controller external``, which waits for it)::

    example_controller --ros-args -p slow_amplitude_m:=0.05

or let ``liftsim run --controller example_controller`` create it in the graph. Parameters:
rated_speed_m_s (4.0), reduced_speed_m_s (2.0), slow_amplitude_m (0.05), slow_margin_m (0.1),
park_amplitude_m (0: never), park_floor_m (100.0).
"""

from __future__ import annotations

import math
from typing import Any

from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Header

from liftsim_ros.nodes.ros_env import declare, spin_node, topic_qos

NAME = "example_controller"


class ExampleController(Node):
    def __init__(self, **kwargs: Any):
        super().__init__(NAME, **kwargs)
        self.p = declare(self, {
            "rated_speed_m_s": 4.0, "reduced_speed_m_s": 2.0, "slow_amplitude_m": 0.05, "slow_margin_m": 0.1,
            "park_amplitude_m": 0.0, "park_floor_m": 100.0,
        })  # fmt: skip
        self.amplitude_m = 0.0
        self.margin_m = math.inf
        self.answered_ns = -1
        self.parked = False
        self.limit: float | None = None
        self.decisions = 0
        self.create_subscription(JointState, "/building/sway/estimate", self.on_estimate,
                                 topic_qos("/building/sway/estimate"))  # fmt: skip
        self.create_subscription(JointState, "/twin/risk/impact", self.on_impact, topic_qos("/twin/risk/impact"))
        self.create_subscription(Header, "/controller/step", self.on_step, topic_qos("/controller/step"))
        self.pub_limit = self.create_publisher(Float64, "/drive/speed_limit", topic_qos("/drive/speed_limit"))
        self.pub_command = self.create_publisher(Float64, "/drive/command", topic_qos("/drive/command"))
        self.pub_answer = self.create_publisher(Header, "/controller/answer", topic_qos("/controller/answer"))

    def on_estimate(self, msg: JointState) -> None:
        v = dict(zip(msg.name, msg.position, strict=False))
        if v.get("valid", 0.0) == 1.0:
            self.amplitude_m = max(
                float(v.get("in_plane/amplitude_m", 0.0)), float(v.get("out_of_plane/amplitude_m", 0.0))
            )
        else:
            self.amplitude_m = 0.0

    def on_impact(self, msg: JointState) -> None:
        margins = [float(x) for n, x in zip(msg.name, msg.position, strict=False) if n.endswith("/margin_m")]
        self.margin_m = min(margins, default=math.inf)

    def decide(self) -> None:
        p = self.p
        slow = self.amplitude_m >= float(p["slow_amplitude_m"]) or self.margin_m <= float(p["slow_margin_m"])
        limit = float(p["reduced_speed_m_s"] if slow else p["rated_speed_m_s"])
        if limit != self.limit:
            self.pub_limit.publish(Float64(data=limit))
            self.limit = limit
        park = float(p["park_amplitude_m"])
        if park > 0 and self.amplitude_m >= park and not self.parked:
            self.pub_command.publish(Float64(data=float(p["park_floor_m"])))
            self.parked = True
        self.decisions += 1

    def on_step(self, msg: Header) -> None:
        t_ns = msg.stamp.sec * 1_000_000_000 + msg.stamp.nanosec
        if t_ns > self.answered_ns:  # act once per control period; answer every (re-sent) request
            self.decide()
            self.answered_ns = t_ns
        self.pub_answer.publish(Header(stamp=msg.stamp, frame_id=self.get_name()))


def main(args: list[str] | None = None) -> None:
    spin_node(ExampleController, args, NAME)


if __name__ == "__main__":
    main()
