"""impact_monitor: rope displacement against the installation's clearances, per section.

Subscribes ``/twin/rope/envelope`` and ``/twin/forecast``; publishes ``/diagnostics``
(``impact_monitor: <section>`` per monitored section plus ``impact_monitor``) and
``/twin/risk/impact`` (``<section>/margin_m``, ``<section>/level``) at
``publish_rate_hz`` and at once on a level change. The work is
:class:`liftsim_ros.outputs.monitors.ImpactStation` (logic: :mod:`liftsim_ros.monitors.impact`).

Parameters (``config/impact_monitor.yaml``): clearances_file (a YAML file holding
``installation.clearances`` or top-level ``clearances``; "" = the parameters below),
``clearances.<section>.{in_plane_m, out_of_plane_m, neighbour_rope_m,
travelling_cable_m}`` (0 = not set), warn_fraction, warn_exit_fraction,
error_exit_fraction, min_dwell_s, contact_release_fraction, growth_window_s,
growth_min_span_s, forecast_warns, publish_rate_hz, stale_after_s.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml
from rclpy.node import Node
from sensor_msgs.msg import JointState

from liftsim_ros.contract import SECTIONS
from liftsim_ros.errors import ConfigError
from liftsim_ros.io import messages as m
from liftsim_ros.monitors import impact as im
from liftsim_ros.nodes.outlets import Outlets
from liftsim_ros.nodes.ros_env import declare, now_ns, spin_node, topic_qos
from liftsim_ros.outputs.monitors import ImpactStation

NAME = ImpactStation.NAME
_KEYS = ("in_plane_m", "out_of_plane_m", "neighbour_rope_m", "travelling_cable_m")


def load_clearances(node: Node) -> im.Clearances:
    """From ``clearances_file`` if set, else from the ``clearances.<section>.<key>`` parameters."""
    path = str(declare(node, {"clearances_file": ""})["clearances_file"])
    if path:
        try:
            data = yaml.safe_load(Path(path).read_text(encoding="utf-8")) or {}
        except (OSError, yaml.YAMLError) as exc:
            raise ConfigError("clearances_file", path, f"cannot be read as YAML ({exc})") from None
        inst = data.get("installation", {}) if isinstance(data, dict) else {}
        if isinstance(inst, dict) and "clearances" in inst:
            return im.parse_clearances(inst["clearances"], source=path)
        return im.parse_clearances(data.get("clearances") if isinstance(data, dict) else None, "clearances", path)
    vals = declare(node, {f"clearances.{s}.{k}": 0.0 for s in SECTIONS for k in _KEYS})
    tree: dict[str, dict[str, float]] = {}
    for name, v in vals.items():
        _, sec, key = name.split(".")
        if float(v) != 0.0:
            tree.setdefault(sec, {})[key] = float(v)
    return im.parse_clearances(tree, "clearances", "ROS parameters")


class ImpactMonitorNode(Node):
    def __init__(self, **kwargs: Any):
        super().__init__(NAME, **kwargs)
        clearances = load_clearances(self)
        self.station = ImpactStation(clearances, declare(self, ImpactStation.DEFAULTS))
        self.out = Outlets(self, {"/diagnostics": m.DiagnosticArray, "/twin/risk/impact": JointState})
        self.create_subscription(JointState, "/twin/rope/envelope", self.on_envelope, topic_qos("/twin/rope/envelope"))
        self.create_subscription(JointState, "/twin/forecast", self.on_forecast, topic_qos("/twin/forecast"))
        self.create_timer(self.station.period_ns / m.NS_PER_S, self.publish)

    def on_envelope(self, msg: JointState) -> None:
        self.out.send(self.station.on_envelope(now_ns(self), list(msg.name), list(msg.position)))

    def on_forecast(self, msg: JointState) -> None:
        self.out.send(self.station.on_forecast(now_ns(self), list(msg.name), list(msg.position)))

    def publish(self) -> None:
        self.out.send(self.station.publish(now_ns(self)))


def main(args: list[str] | None = None) -> None:
    spin_node(ImpactMonitorNode, args, "impact_monitor")


if __name__ == "__main__":
    main()
