"""The sample bag in ``bags/sample/``: two seconds of a lift rope's topics, deterministic.

Regenerate with ``python -m liftsim_ros.io.sample bags/sample --force``. The messages are
built as rclpy objects and serialised with :mod:`liftsim_ros.io.cdr`; times start at
:data:`SAMPLE_START_NS` and every value is a closed-form function of time, so two runs
write the same messages.
"""

from __future__ import annotations

import argparse
import math
import shutil
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from liftsim_ros.io.cdr import message_class, serialize
from liftsim_ros.io.metadata import BagMetadata
from liftsim_ros.io.qos import QosProfile
from liftsim_ros.io.writer import BagWriter, WriterOptions
from liftsim_ros.timeunits import NS_PER_S

#: 2026-01-01T00:00:00Z, ns since the Unix epoch
SAMPLE_START_NS = 1_767_225_600_000_000_000
_G = 9.80665

#: topic -> (type, offered QoS, period in ns; 0 = once at the start)
SAMPLE_TOPICS: dict[str, tuple[str, QosProfile, int]] = {
    "/clock": ("rosgraph_msgs/msg/Clock", QosProfile(depth=1, reliability="best_effort"), 10**7),
    "/rope/top_tension": ("geometry_msgs/msg/Vector3Stamped", QosProfile(), 10**7),
    "/car/imu": ("sensor_msgs/msg/Imu", QosProfile(depth=5, reliability="best_effort"), 10**7),
    "/hoist/joint_states": ("sensor_msgs/msg/JointState", QosProfile(), 2 * 10**7),
    "/rope/markers": ("visualization_msgs/msg/MarkerArray", QosProfile(), 2 * 10**8),
    "/diagnostics": ("diagnostic_msgs/msg/DiagnosticArray", QosProfile(), 5 * 10**8),
    "/hoist/trajectory": (
        "trajectory_msgs/msg/JointTrajectory",
        QosProfile(depth=1, durability="transient_local"),
        0,
    ),
}


def _stamp(msg: Any, t_ns: int) -> None:
    msg.sec, msg.nanosec = t_ns // NS_PER_S, t_ns % NS_PER_S


def build_message(topic: str, t_ns: int) -> Any:
    """The sample message on ``topic`` at log time ``t_ns`` (ns since the epoch)."""
    type_name = SAMPLE_TOPICS[topic][0]
    msg = message_class(type_name)()
    t_s = (t_ns - SAMPLE_START_NS) / NS_PER_S
    sway = math.sin(2.0 * math.pi * 0.8 * t_s)
    if topic == "/clock":
        _stamp(msg.clock, t_ns)
        return msg
    if hasattr(msg, "header"):
        _stamp(msg.header.stamp, t_ns)
    if topic == "/rope/top_tension":
        msg.header.frame_id = "traction_sheave"
        msg.vector.z = 3200.0 * _G * (1.0 + 0.04 * sway)
        msg.vector.x = 35.0 * sway
    elif topic == "/car/imu":
        msg.header.frame_id = "car"
        msg.linear_acceleration.z = _G + 0.3 * sway
        msg.linear_acceleration.x = 0.02 * math.cos(2.0 * math.pi * 3.1 * t_s)
        msg.orientation.w = 1.0
        msg.orientation_covariance[0] = -1.0  # orientation not estimated
        msg.angular_velocity_covariance[0::4] = [1e-4] * 3
        msg.linear_acceleration_covariance[0::4] = [4e-4] * 3
    elif topic == "/hoist/joint_states":
        msg.name = ["sheave", "car_travel"]
        msg.position = [2.5 * t_s / 0.32, 2.5 * t_s]
        msg.velocity = [2.5 / 0.32, 2.5]
        msg.effort = [31_000.0 * (1.0 + 0.04 * sway), 0.0]
    elif topic == "/rope/markers":
        marker_cls = message_class("visualization_msgs/msg/Marker")
        point_cls = message_class("geometry_msgs/msg/Point")
        rope = marker_cls()
        rope.header.frame_id = "shaft"
        _stamp(rope.header.stamp, t_ns)
        rope.ns, rope.id, rope.type, rope.action = "rope", 0, marker_cls.LINE_STRIP, 0
        rope.pose.orientation.w = 1.0
        rope.scale.x = 0.016
        rope.color.r, rope.color.g, rope.color.b, rope.color.a = 0.75, 0.5, 0.25, 1.0
        top, bottom = 120.0, 120.0 - 2.5 * t_s - 10.0
        for i in range(21):
            s = i / 20.0
            p = point_cls()
            p.z = top + (bottom - top) * s
            p.x = 0.05 * sway * math.sin(math.pi * s)
            rope.points.append(p)
        msg.markers = [rope]
    elif topic == "/diagnostics":
        status_cls = message_class("diagnostic_msgs/msg/DiagnosticStatus")
        kv_cls = message_class("diagnostic_msgs/msg/KeyValue")
        status = status_cls()
        status.level = status_cls.OK
        status.name = "liftsim: rope model"
        status.message = "ok"
        status.hardware_id = "sample"
        status.values = [
            kv_cls(key="tension_top_N", value=f"{3200.0 * _G * (1.0 + 0.04 * sway):.1f}"),
            kv_cls(key="dropped_messages", value="0"),
        ]
        msg.status = [status]
    elif topic == "/hoist/trajectory":
        point_cls = message_class("trajectory_msgs/msg/JointTrajectoryPoint")
        msg.joint_names = ["car_travel"]
        for k, (pos, vel) in enumerate(((0.0, 0.0), (2.5, 2.5), (5.0, 0.0))):
            p = point_cls()
            p.positions, p.velocities = [pos], [vel]
            p.time_from_start.sec = 2 * k
            msg.points.append(p)
    return msg


def sample_messages(duration_ns: int = 2 * NS_PER_S) -> Iterator[tuple[str, Any, int]]:
    """``(topic, message, log_time_ns)`` for every sample message, in log-time order."""
    events: list[tuple[int, int, str]] = []
    for order, (topic, (_, _, period_ns)) in enumerate(SAMPLE_TOPICS.items()):
        if period_ns == 0:
            events.append((SAMPLE_START_NS, order, topic))
            continue
        for k in range(duration_ns // period_ns):
            events.append((SAMPLE_START_NS + k * period_ns, order, topic))
    for t_ns, _, topic in sorted(events):
        yield topic, build_message(topic, t_ns), t_ns


def write_sample_bag(
    path: str | Path, *, duration_ns: int = 2 * NS_PER_S, options: WriterOptions | None = None
) -> BagMetadata:
    """Write the sample bag to the new directory ``path``; returns its metadata."""
    opts = options if options is not None else WriterOptions(chunk_size_bytes=64 * 1024)
    with BagWriter(path, opts) as bag:
        for topic, (type_name, qos, _) in SAMPLE_TOPICS.items():
            bag.add_topic(topic, type_name, (qos,))
        for topic, msg, t_ns in sample_messages(duration_ns):
            bag.write(topic, serialize(msg), t_ns, publish_time_ns=t_ns - 150_000)
    return bag.finish()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("path", type=Path, help="bag directory to create")
    parser.add_argument("--force", action="store_true", help="replace an existing directory")
    args = parser.parse_args(argv)
    if args.force and args.path.exists():
        shutil.rmtree(args.path)
    metadata = write_sample_bag(args.path)
    size = sum(p.stat().st_size for p in args.path.iterdir())
    print(f"{args.path}: {metadata.message_count} messages, {size} bytes")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
