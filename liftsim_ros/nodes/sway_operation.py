"""sway_operation: a controller prototype acting on the rope risk (see
:mod:`liftsim_ros.monitors.sway_operation` for the policy).

Subscribes ``/twin/risk/resonance`` and ``/twin/risk/impact`` (merged), ``/building/sway/estimate``
(for the floors to avoid: :func:`~liftsim_ros.physics.modes.resonance_map` of the
case at the estimated sway frequencies, then
:func:`~liftsim_ros.physics.modes.floors_to_avoid`) and ``/drive/state``;
publishes ``/drive/speed_limit`` and ``/drive/command`` when the policy decides,
and its status on ``/diagnostics`` (``sway_operation``). The work is
:class:`liftsim_ros.outputs.monitors.SwayOperationStation`.

Parameters (``config/sway_operation.yaml``): case ("" = embedded high-rise),
enabled (false: decide and report, publish no commands), normal_speed_m_s
(<= 0: the case's drive v_max), reduced_speed_m_s, restore_after_s, floor_band_m,
at_floor_m, parked_speed_m_s, command_hold_s, the four ``*_level`` thresholds,
min_sway_amplitude_m, map_heights, sway_change_tolerance, decision_rate_hz,
risk_stale_after_s.
"""

from __future__ import annotations

from typing import Any

from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64
from trajectory_msgs.msg import JointTrajectory

from liftsim_ros.io import messages as m
from liftsim_ros.monitors.sway_operation import RISK_PARSERS
from liftsim_ros.nodes.outlets import Outlets
from liftsim_ros.nodes.ros_env import declare, load_case_parameter, now_ns, spin_node, topic_qos
from liftsim_ros.outputs.monitors import SwayOperationStation

NAME = "sway_operation"


class SwayOperationNode(Node):
    def __init__(self, **kwargs: Any):
        super().__init__(NAME, **kwargs)
        self.case = load_case_parameter(self)
        self.station = SwayOperationStation(self.case, declare(self, SwayOperationStation.DEFAULTS))
        self.op = self.station.op
        self.out = Outlets(
            self, {"/drive/speed_limit": Float64, "/drive/command": Float64, "/diagnostics": m.DiagnosticArray}
        )
        for risk in RISK_PARSERS:
            self.create_subscription(JointState, risk, lambda msg, t=risk: self.on_risk(t, msg), topic_qos(risk))
        sway_topic = "/building/sway/estimate"
        self.create_subscription(JointState, sway_topic, self.on_sway, topic_qos(sway_topic))
        self.create_subscription(JointTrajectory, "/drive/state", self.on_drive, topic_qos("/drive/state"))
        self.create_timer(self.station.period_ns / m.NS_PER_S, self.decide)

    def on_risk(self, topic: str, msg: JointState) -> None:
        self.station.on_risk(now_ns(self), topic, list(msg.name), list(msg.position))

    def on_drive(self, msg: JointTrajectory) -> None:
        try:
            self.station.on_drive(now_ns(self), m.drive_state_from_msg(msg)[1])
        except (ValueError, IndexError) as exc:
            self.station.on_drive(now_ns(self), exc)

    def on_sway(self, msg: JointState) -> None:
        self.station.on_sway_estimate(now_ns(self), list(msg.name), list(msg.position))

    def decide(self) -> None:
        reason = self.station.last_reason
        self.out.send(self.station.publish(now_ns(self)))
        if self.station.last_reason != reason:
            self.get_logger().info(self.station.last_reason)


def main(args: list[str] | None = None) -> None:
    spin_node(SwayOperationNode, args, "sway_operation")


if __name__ == "__main__":
    main()
