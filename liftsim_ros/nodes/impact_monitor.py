"""impact_monitor: rope displacement against the installation's clearances, per section.

Subscribes ``/twin/rope/envelope`` and ``/twin/forecast``; publishes ``/diagnostics``
(``impact_monitor: <section>`` per monitored section plus ``impact_monitor``) and
``/twin/risk`` (``impact/<section>/margin_m``, ``impact/<section>/level``) at
``publish_rate_hz`` and at once on a level change. Logic: :mod:`liftsim_ros.monitors.impact`.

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
from liftsim_ros.nodes.ros_env import declare, now_ns, spin_node, topic_qos

NAME = "impact_monitor"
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
        p = declare(self, {
            "warn_fraction": 0.30, "warn_exit_fraction": 0.35, "error_exit_fraction": 0.05, "min_dwell_s": 2.0,
            "contact_release_fraction": 0.02, "growth_window_s": 10.0, "growth_min_span_s": 1.0,
            "forecast_warns": True, "publish_rate_hz": 1.0, "stale_after_s": 3.0, "publish_on_input": False,
        })  # fmt: skip
        self.p = p
        settings = im.ImpactSettings(**{k: p[k] for k in im.ImpactSettings.__dataclass_fields__})
        self.monitor = im.ImpactMonitor(clearances, settings)
        self.statuses: list[im.ImpactStatus] = []
        self.env_ns = 0
        self.counts = {"envelopes": 0, "rejected": 0, "forecasts": 0}
        self.last_rejection, self.last_rejected = "", False
        self.pub_diag = self.create_publisher(m.DiagnosticArray, "/diagnostics", topic_qos("/diagnostics"))
        self.pub_risk = self.create_publisher(JointState, "/twin/risk", topic_qos("/twin/risk"))
        self.create_subscription(JointState, "/twin/rope/envelope", self.on_envelope, topic_qos("/twin/rope/envelope"))
        self.create_subscription(JointState, "/twin/forecast", self.on_forecast, topic_qos("/twin/forecast"))
        self.create_timer(1.0 / float(p["publish_rate_hz"]), self.publish)

    def _reject(self, topic: str, exc: Exception) -> None:
        self.counts["rejected"] += 1
        self.last_rejection = f"{topic}: {exc}"
        self.get_logger().warning(f"rejected {self.last_rejection}", throttle_duration_sec=5.0)

    def on_envelope(self, msg: JointState) -> None:
        try:
            env = im.parse_envelope(list(msg.name), list(msg.position))
        except ConfigError as exc:
            self.last_rejected = True
            self._reject("/twin/rope/envelope", exc)
            self.publish()
            return
        self.last_rejected = False
        self.counts["envelopes"] += 1
        t_ns = self.env_ns = now_ns(self)
        self.statuses = self.monitor.update(m.ns_to_s(t_ns), env)
        if bool(self.p["publish_on_input"]) or any(st.changed for st in self.statuses):
            self.publish()

    def on_forecast(self, msg: JointState) -> None:
        try:
            self.monitor.set_forecast(im.parse_forecast(list(msg.name), list(msg.position)))
            self.counts["forecasts"] += 1
        except ConfigError as exc:
            self._reject("/twin/forecast", exc)

    def publish(self) -> None:
        t_ns = now_ns(self)
        stale = not self.env_ns or (t_ns - self.env_ns) / m.NS_PER_S > float(self.p["stale_after_s"])
        out = []
        if stale or not self.statuses:
            out += [m.diagnostic_status(f"{NAME}: {s}", m.STALE, "no rope envelope") for s in self.monitor.sections]
        else:
            names, vals = [], []
            for st in self.statuses:
                out.append(m.diagnostic_status(
                    f"{NAME}: {st.section}", st.level, im.status_message(st), dict(im.status_values(st))
                ))  # fmt: skip
                names += [f"impact/{st.section}/margin_m", f"impact/{st.section}/level"]
                vals += [st.margin_m, float(st.level)]
            self.pub_risk.publish(m.named_vector_msg(t_ns, "", names, vals))
        level, msg = (m.STALE, "no rope envelope") if stale else (m.OK, "ok")
        if self.last_rejected:
            level, msg = m.WARN, "last envelope message rejected"
        out.append(m.diagnostic_status(NAME, level, msg, {
            "sections": ",".join(self.monitor.sections), "contacts": self.monitor.total_contacts,
            "envelopes_received": self.counts["envelopes"], "forecasts_received": self.counts["forecasts"],
            "messages_rejected": self.counts["rejected"], "last_rejection": self.last_rejection,
        }))  # fmt: skip
        self.pub_diag.publish(m.diagnostics_msg(t_ns, out))


def main(args: list[str] | None = None) -> None:
    spin_node(ImpactMonitorNode, args, "impact_monitor")


if __name__ == "__main__":
    main()
