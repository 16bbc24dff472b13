"""ride_quality_monitor: ISO 18738-1 ride quality of every trip from the car accelerometer.

Subscribes ``imu_topic`` (default ``/twin/car/vibration``, the twin's >= 256 Hz record;
``/twin/car/imu`` also works, up-sampled) and ``/drive/state`` (times from their header
stamps, so the record is as uniform as it was sampled); at each trip end publishes
``/twin/ride_quality`` (names = figure names with units, e.g. ``max_pk_pk_x_m_s2``, plus
``trip_start_s`` ...) and reports the last trip on ``/diagnostics``
(``ride_quality_monitor``) at ``publish_rate_hz``. The work is
:class:`liftsim_ros.outputs.monitors.RideQualityStation` (logic:
:mod:`liftsim_ros.monitors.ride_quality_live`).

Parameters (``config/ride_quality_monitor.yaml``): the fields of
:class:`~liftsim_ros.monitors.ride_quality_live.RideQualitySettings`, imu_topic, and the
diagnostic limits (project choices, not ISO values: ISO 18738-1 defines the
measurement, not acceptance) warn/error_lateral_pk_pk_m_s2 (max of x, y) and
warn/error_vertical_pk_pk_m_s2 (z); publish_rate_hz.
"""

from __future__ import annotations

from typing import Any

from rclpy.node import Node
from sensor_msgs.msg import Imu, JointState
from trajectory_msgs.msg import JointTrajectory

from liftsim_ros.io import messages as m
from liftsim_ros.nodes.outlets import Outlets
from liftsim_ros.nodes.ros_env import declare, now_ns, spin_node, topic_qos
from liftsim_ros.outputs.monitors import RideQualityStation

NAME = RideQualityStation.NAME


class RideQualityMonitorNode(Node):
    def __init__(self, **kwargs: Any):
        super().__init__(NAME, **kwargs)
        self.station = RideQualityStation(declare(self, RideQualityStation.DEFAULTS))
        self.out = Outlets(self, {"/diagnostics": m.DiagnosticArray, "/twin/ride_quality": JointState})
        imu = self.station.imu_topic
        self.create_subscription(Imu, imu, self.on_imu, topic_qos(imu))
        self.create_subscription(JointTrajectory, "/drive/state", self.on_drive, topic_qos("/drive/state"))
        self.create_timer(self.station.period_ns / m.NS_PER_S, self.publish)

    def on_imu(self, msg: Imu) -> None:
        t_ns, acc = m.imu_from_msg(msg)
        self.station.on_imu(t_ns, acc)

    def on_drive(self, msg: JointTrajectory) -> None:
        try:
            t_ns, state = m.drive_state_from_msg(msg)
            self.out.send(self.station.on_drive(t_ns, now_ns(self), state))
        except (ValueError, IndexError) as exc:
            self.out.send(self.station.on_drive(0, now_ns(self), exc))

    def publish(self) -> None:
        self.out.send(self.station.publish(now_ns(self)))


def main(args: list[str] | None = None) -> None:
    spin_node(RideQualityMonitorNode, args, NAME)


if __name__ == "__main__":
    main()
