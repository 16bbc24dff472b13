"""ROS time at the I/O edge: integer nanoseconds <-> ``builtin_interfaces`` Time/Duration, headers, /clock."""

from __future__ import annotations

from typing import Any

from builtin_interfaces.msg import Duration, Time
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Header

from liftsim_ros.timeunits import NS_PER_S, ns_to_s, s_to_ns


def ns_to_time(t_ns: int) -> Time:
    """builtin_interfaces/Time from integer nanoseconds (>= 0)."""
    t_ns = int(t_ns)
    if t_ns < 0:
        raise ValueError(f"t_ns = {t_ns}: ROS time stamps must be >= 0")
    return Time(sec=t_ns // NS_PER_S, nanosec=t_ns % NS_PER_S)


def time_to_ns(stamp: Any) -> int:
    """Integer nanoseconds of a builtin_interfaces/Time (or Duration)."""
    return int(stamp.sec) * NS_PER_S + int(stamp.nanosec)


def ns_to_duration(d_ns: int) -> Duration:
    d_ns = int(d_ns)
    return Duration(sec=d_ns // NS_PER_S, nanosec=d_ns % NS_PER_S)


def header(t_ns: int, frame_id: str = "") -> Header:
    return Header(stamp=ns_to_time(t_ns), frame_id=frame_id)


def clock_msg(t_ns: int) -> Clock:
    return Clock(clock=ns_to_time(t_ns))


__all__ = [
    "NS_PER_S",
    "clock_msg",
    "header",
    "ns_to_duration",
    "ns_to_s",
    "ns_to_time",
    "s_to_ns",
    "time_to_ns",
]
