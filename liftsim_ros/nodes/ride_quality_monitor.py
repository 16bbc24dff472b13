"""ride_quality_monitor: ISO 18738-1 ride quality of every trip from the car accelerometer.

Subscribes ``/twin/car/imu`` and ``/drive/state`` (times from their header stamps, so
the record is as uniform as it was sampled); at each trip end publishes
``/twin/ride_quality`` (JointState, names = figure names with units, e.g.
``max_pk_pk_x_m_s2``, plus ``trip_start_s`` ...) and reports the last trip on
``/diagnostics`` (``ride_quality_monitor``) at ``publish_rate_hz``. Logic:
:mod:`liftsim_ros.monitors.ride_quality_live`.

Parameters (``config/ride_quality_monitor.yaml``): the fields of
:class:`~liftsim_ros.monitors.ride_quality_live.RideQualitySettings`, and the
diagnostic limits (project choices, not ISO values: ISO 18738-1 defines the
measurement, not acceptance) warn/error_lateral_pk_pk_m_s2 (max of x, y) and
warn/error_vertical_pk_pk_m_s2 (z); publish_rate_hz.
"""

from __future__ import annotations

import math
from dataclasses import fields
from typing import Any

from rclpy.node import Node
from sensor_msgs.msg import Imu, JointState
from trajectory_msgs.msg import JointTrajectory

from liftsim_ros.io import messages as m
from liftsim_ros.monitors.ride_quality_live import RideQualitySettings, TripResult, TripRideQuality
from liftsim_ros.nodes.ros_env import declare, now_ns, spin_node, topic_qos

NAME = "ride_quality_monitor"


class RideQualityMonitorNode(Node):
    def __init__(self, **kwargs: Any):
        super().__init__(NAME, **kwargs)
        defaults = RideQualitySettings()
        p = declare(self, {f.name: getattr(defaults, f.name) for f in fields(defaults)})
        self.tracker = TripRideQuality(RideQualitySettings(**p))
        self.limits = declare(self, {
            "warn_lateral_pk_pk_m_s2": 0.15, "error_lateral_pk_pk_m_s2": 0.30,
            "warn_vertical_pk_pk_m_s2": 0.20, "error_vertical_pk_pk_m_s2": 0.40, "publish_rate_hz": 1.0,
        })  # fmt: skip
        self.last: TripResult | None = None
        self.pub_rq = self.create_publisher(JointState, "/twin/ride_quality", topic_qos("/twin/ride_quality"))
        self.pub_diag = self.create_publisher(m.DiagnosticArray, "/diagnostics", topic_qos("/diagnostics"))
        self.create_subscription(Imu, "/twin/car/imu", self.on_imu, topic_qos("/twin/car/imu"))
        self.create_subscription(JointTrajectory, "/drive/state", self.on_drive, topic_qos("/drive/state"))
        self.create_timer(1.0 / float(self.limits["publish_rate_hz"]), self.publish_status)

    def on_imu(self, msg: Imu) -> None:
        t_ns, (ax, ay, az) = m.imu_from_msg(msg)
        self.tracker.add_imu(m.ns_to_s(t_ns), ax, ay, az)

    def on_drive(self, msg: JointTrajectory) -> None:
        try:
            t_ns, (pos, vel, _, _) = m.drive_state_from_msg(msg)
        except (ValueError, IndexError) as exc:
            self.tracker.rejected += 1
            self.tracker.last_rejection = f"/drive/state: {exc}"
            return
        result = self.tracker.add_drive(m.ns_to_s(t_ns), pos, vel)
        if result is not None:
            self.last = result
            names, vals = zip(*result.values(), strict=True)
            self.pub_rq.publish(m.named_vector_msg(now_ns(self), "", names, vals))
            self.publish_status()

    def _level(self) -> tuple[int, str]:
        r = self.last
        if r is None:
            return m.OK, "no trip yet" if not self.tracker.active else "trip in progress"
        if r.figures is None:
            return m.WARN, f"last trip not evaluated: {r.error}"
        f, lim = r.figures, self.limits
        lat = max((x for x in (f.max_pk_pk_x_m_s2, f.max_pk_pk_y_m_s2) if not math.isnan(x)), default=math.nan)
        vert = f.max_pk_pk_z_m_s2
        level = m.OK
        for value, key in ((lat, "lateral"), (vert, "vertical")):
            if math.isnan(value):
                continue
            if value > float(lim[f"error_{key}_pk_pk_m_s2"]):
                level = max(level, m.ERROR)
            elif value > float(lim[f"warn_{key}_pk_pk_m_s2"]):
                level = max(level, m.WARN)
        return level, f"last trip: lateral {lat:.3f} m/s², vertical {vert:.3f} m/s² max pk-pk" + (
            f" ({r.note})" if r.note else ""
        )

    def publish_status(self) -> None:
        level, msg = self._level()
        values: dict[str, object] = {
            "trips": self.tracker.trips, "trip_active": str(self.tracker.active).lower(),
            "samples_rejected": self.tracker.rejected, "last_rejection": self.tracker.last_rejection,
        }  # fmt: skip
        if self.last is not None:
            values.update(dict(self.last.values()))
        st = m.diagnostic_status(NAME, level, msg, values)
        self.pub_diag.publish(m.diagnostics_msg(now_ns(self), [st]))


def main(args: list[str] | None = None) -> None:
    spin_node(RideQualityMonitorNode, args, "ride_quality_monitor")


if __name__ == "__main__":
    main()
