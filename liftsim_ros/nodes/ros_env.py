"""What every liftsim node needs from ROS besides messages: environment, QoS, clock, status.

- :func:`ensure_ament_prefix` sets ``AMENT_PREFIX_PATH`` (the PyPI wheels need it
  before the first rclpy import; importing this module does it).
- :func:`qos` turns a :class:`liftsim_ros.contract.QoS` into an rclpy profile;
  :func:`topic_qos` looks the topic up in the contract.
- clock helpers read a node's ROS clock (wall or sim) as integer nanoseconds.
- :class:`StatusReporter` publishes one node's ``/diagnostics`` status at 1 Hz and
  immediately on a level change.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable, Mapping
from typing import Any


def ensure_ament_prefix() -> None:
    os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)


ensure_ament_prefix()

from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from rclpy.exceptions import ParameterUninitializedException  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402

from liftsim_ros import contract  # noqa: E402
from liftsim_ros.io import messages as m  # noqa: E402
from liftsim_ros.physics.config import LiftCase, default_case_path, load_lift_case  # noqa: E402

_RELIABILITY = {"reliable": ReliabilityPolicy.RELIABLE, "best_effort": ReliabilityPolicy.BEST_EFFORT}
_DURABILITY = {"volatile": DurabilityPolicy.VOLATILE, "transient_local": DurabilityPolicy.TRANSIENT_LOCAL}


def qos(q: contract.QoS) -> QoSProfile:
    """rclpy QoS profile (keep_last depth, reliability, durability) of a contract QoS."""
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=q.depth,
        reliability=_RELIABILITY[q.reliability],
        durability=_DURABILITY[q.durability],
    )


def topic_qos(name: str) -> QoSProfile:
    """The contract's QoS for a topic name."""
    return qos(contract.topic(name).qos)


def msg_type(name: str) -> type:
    """The message class of a contract topic (``pkg/msg/Type``)."""
    import importlib

    pkg, _, cls = contract.topic(name).type.split("/")
    return getattr(importlib.import_module(f"{pkg}.msg"), cls)


# -- clock -------------------------------------------------------------------


def now_ns(node: Node) -> int:
    """The node's ROS clock (sim time under use_sim_time) in integer nanoseconds."""
    return int(node.get_clock().now().nanoseconds)


def clock_started(node: Node) -> bool:
    """False until the clock reads > 0 (a sim-time node before its first /clock)."""
    return now_ns(node) > 0


def uses_sim_time(node: Node) -> bool:
    return bool(node.get_parameter("use_sim_time").value)


class Ticker:
    """A timer that counts its completed calls, so a lock-step clock can tell it has caught up.

    Under sim time a timer created before the first /clock (clock 0) fires at k·period;
    :meth:`caught_up` is True when every call due at or before t_ns has completed.
    """

    def __init__(self, node: Node, period_s: float, callback: Callable[[], None]):
        self.period_ns = round(period_s * 1e9)
        self.t0_ns = now_ns(node)
        self.done = 0
        self._callback = callback
        self.timer = node.create_timer(period_s, self._run)

    def _run(self) -> None:
        try:
            self._callback()
        finally:
            self.done += 1

    def caught_up(self, t_ns: int) -> bool:
        return self.done >= (t_ns - self.t0_ns) // self.period_ns


# -- parameters -----------------------------------------------------------------


def load_case_parameter(node: Node, name: str = "case") -> LiftCase:
    """Declare (if needed) the ``case`` parameter (a lift YAML path; "" = the embedded default) and load it."""
    if not node.has_parameter(name):
        node.declare_parameter(name, "")
    path = str(node.get_parameter(name).value) or str(default_case_path())
    return load_lift_case(path)


def declare(node: Node, values: Mapping[str, object]) -> dict[str, Any]:
    """Declare parameters with defaults and return their current values.

    A default given as a :class:`rclpy.parameter.Parameter.Type` (e.g.
    ``Parameter.Type.DOUBLE_ARRAY``) declares a typed parameter without a value:
    it reads as ``[]`` unless set (ROS cannot infer a type from an empty list).
    """
    out: dict[str, Any] = {}
    for k, v in values.items():
        if not node.has_parameter(k):
            node.declare_parameter(k, v)
        try:
            out[k] = node.get_parameter(k).value
        except ParameterUninitializedException:
            out[k] = []
    return out


# -- diagnostics -----------------------------------------------------------------


class StatusReporter:
    """Publishes a node's status on /diagnostics at ``rate_hz`` and at once on a level change.

    ``status()`` is called to get (level 0..3, message, key-values).
    """

    def __init__(
        self,
        node: Node,
        name: str,
        status: Callable[[], tuple[int, str, Mapping[str, object]]],
        rate_hz: float = 1.0,
    ):
        self.node = node
        self.name = name
        self._status = status
        self._pub = node.create_publisher(DiagnosticArray, "/diagnostics", topic_qos("/diagnostics"))
        self._last_level: int | None = None
        self.published = 0
        node.create_timer(1.0 / rate_hz, self.publish)

    def publish(self) -> None:
        level, message, values = self._status()
        st = m.diagnostic_status(self.name, level, message, values)
        self._pub.publish(m.diagnostics_msg(now_ns(self.node), [st]))
        self._last_level = level
        self.published += 1

    def check_level(self) -> None:
        """Publish now if the level changed since the last report (call after state changes)."""
        level = self._status()[0]
        if level != self._last_level:
            self.publish()


__all__ = [
    "StatusReporter",
    "Ticker",
    "clock_started",
    "declare",
    "ensure_ament_prefix",
    "load_case_parameter",
    "msg_type",
    "now_ns",
    "qos",
    "topic_qos",
    "uses_sim_time",
]


def spin_node(factory: Callable[[], Node], args: list[str] | None, name: str) -> None:
    """The body of every simple node's ``main``: init, create, spin, destroy.

    ``with rclpy.init(args=args)``; Ctrl-C and an external shutdown end it quietly;
    a :class:`~liftsim_ros.errors.ConfigError` at creation exits with the message.
    """
    import rclpy
    from rclpy.executors import ExternalShutdownException

    from liftsim_ros.errors import ConfigError

    try:
        with rclpy.init(args=args):
            try:
                node = factory()
            except ConfigError as exc:
                raise SystemExit(f"{name}: configuration error: {exc}") from None
            try:
                rclpy.spin(node)
            finally:
                node.destroy_node()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
