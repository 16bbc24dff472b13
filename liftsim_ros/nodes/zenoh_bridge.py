"""zenoh_bridge: the twin's ROS topics out to Zenoh, gateway accelerometers and CDR keys in.

Parameters (``config/zenoh_bridge.yaml``; ``{ns}`` in a key expression is the namespace)
-----------------------------------------------------------------------------------------
session: mode (peer | client), listen, connect (endpoints; [] = the library's loopback
default), loopback_only (true), retry_period_init_ms / retry_period_max_ms (reconnect
back-off), lease_ms (0: Zenoh's), open_retry_s (zenoh.open is retried this often while it
fails); tls_* (file paths, Zenoh's transport/link/tls keys), auth_user, auth_password_file,
auth_dictionary_file (transport/auth/usrpwd). namespace, e.g. ``buildings/a/lifts/1``.
egress: egress_topics ("topic" or "topic=pkg/msg/Type"), egress_json_topics + json_rate_hz
(decoded copies on ``json/<key>``, outside the CDR key space), egress_allow ([] = ``{ns}/**``),
egress_rates ("key_expr=rate_hz[=burst]"), egress_max_payload_bytes.
ingress: accel_key ("" = off) -> accel_topic (sensor_msgs/Imu), accel_max_abs_m_s2,
accel_max_json_bytes; ingress_cdr ("key_expr=topic=pkg/msg/Type"), ingress_cdr_validate
(deserialise before republishing), ingress_allow ([] = everything subscribed),
ingress_rates (one budget per rule, shared by every key it matches), ingress_max_payload_bytes,
ingress_future_tolerance_s (stamps further ahead of the wall clock are rejected),
ingress_max_abs_value and ingress_value_bounds ("key_expr=lo=hi": every float of a CDR
message on those keys in [lo, hi]). Empty strings in a list are ignored (``[""]`` is
an empty list: ROS cannot type ``[]``).

zenoh-bridge-ros2dds interop (:mod:`liftsim_ros.bridge.liveliness`): once the session is open,
every egress topic is announced with a publisher liveliness token
(``@/<zid>/@ros2_lv/MP/<key>/<type>/<qos>``, the contract's QoS and the type's RIHS01 hash) and
every concrete ingress CDR key with a subscriber token (``MS``), so a ros2dds bridge on the
same Zenoh network creates the DDS side by itself. Transient-local topics (``/drive/plan``,
``/twin/forecast``) are served from a publication cache: a late joiner's ``get(key)`` (and a
ros2dds bridge's history query) receives the latched sample.

Egress subscriptions are raw (CDR bytes go out unchanged). Ingress callbacks run on Zenoh
threads and publish directly: rclpy's ``Publisher.publish`` holds the publisher handle for
the call (a destroyed handle raises, which the library counts as ``callback_errors``) and
``rcl_publish`` is thread-safe. /diagnostics (1 Hz): ERROR while the session is not open or
a client has no router, WARN when rejections other than ``rate_limited`` grew, else OK.
"""

from __future__ import annotations

import importlib
import threading
import time
from functools import partial
from pathlib import Path
from typing import Any

from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import Imu

from liftsim_ros import contract
from liftsim_ros.bridge import (
    AccelLimits,
    BridgeOptions,
    CdrMessage,
    CdrType,
    EgressOptions,
    ImuSample,
    IngressOptions,
    RateRule,
    SessionOpenError,
    SessionOptions,
    TlsOptions,
    TwinBridge,
    UsrPwdAuth,
    ValueBound,
    topic_to_key,
)
from liftsim_ros.bridge.keys import is_concrete_key
from liftsim_ros.bridge.liveliness import PUBLISHER, SUBSCRIBER, RouteQos
from liftsim_ros.errors import ConfigError
from liftsim_ros.io import messages as m
from liftsim_ros.nodes.ros_env import StatusReporter, declare, spin_node, topic_qos

#: default egress: the twin's outputs, its risk topics (every contract topic under /twin/risk), inputs
TWIN_TOPICS = (
    ["/twin/rope/envelope", "/twin/rope/frequencies", "/twin/car/imu", "/twin/forecast"]
    + [t.name for t in contract.TOPICS if t.name == "/twin/risk" or t.name.startswith("/twin/risk/")]
    + ["/diagnostics", "/building/sway/displacement", "/drive/state", "/drive/plan"]
)
_SA, _TLS = Parameter.Type.STRING_ARRAY, ("root_ca_certificate", "listen_certificate", "listen_private_key",
                                          "connect_certificate", "connect_private_key")  # fmt: skip
DEFAULTS: dict[str, Any] = {
    "mode": "peer", "listen": _SA, "connect": _SA, "loopback_only": True, "namespace": "",
    "retry_period_init_ms": 1000, "retry_period_max_ms": 4000, "lease_ms": 0, "open_retry_s": 1.0,
    "egress_topics": TWIN_TOPICS, "egress_json_topics": _SA, "json_rate_hz": 1.0, "egress_allow": _SA,
    "egress_rates": _SA, "egress_max_payload_bytes": 1 << 20,
    "accel_key": "{ns}/sensors/accel/**", "accel_topic": "/building/sway/accel", "accel_max_abs_m_s2": 50.0,
    "accel_max_json_bytes": 1024, "ingress_cdr": _SA, "ingress_cdr_validate": True, "ingress_allow": _SA,
    "ingress_rates": _SA, "ingress_max_payload_bytes": 1 << 20, "ingress_future_tolerance_s": 0.25,
    "ingress_max_abs_value": 1.0e6, "ingress_value_bounds": _SA,
    **{f"tls_{k}": "" for k in _TLS}, "tls_enable_mtls": False, "tls_verify_name_on_connect": True,
    "auth_user": "", "auth_password_file": "", "auth_dictionary_file": "",
}  # fmt: skip


def msg_class(name: str, fld: str) -> type:
    """``pkg/msg/Type`` -> the message class (ConfigError if it cannot be imported)."""
    parts = name.split("/")
    try:
        if len(parts) == 3 and parts[1] == "msg":
            return getattr(importlib.import_module(f"{parts[0]}.msg"), parts[2])
    except (ImportError, AttributeError):
        pass
    raise ConfigError(fld, name, "an importable ROS message type like sensor_msgs/msg/Imu")


def topic_type_qos(topic: str, type_name: str | None, fld: str) -> tuple[type, QoSProfile]:
    """Message class and QoS of a topic: the contract's, or the given type with depth-10 reliable."""
    known = {t.name: t for t in contract.TOPICS}.get(topic)
    if type_name is None and known is None:
        raise ConfigError(fld, topic, "not in the topic contract: write topic=pkg/msg/Type")
    cls = msg_class(type_name or known.type, fld)  # type: ignore[union-attr]
    return cls, (topic_qos(topic) if known is not None else QoSProfile(depth=10))


def to_plain(v: Any) -> Any:
    """A ROS message as JSON-able values (nested dicts; arrays as lists; one byte as an int)."""
    if hasattr(v, "get_fields_and_field_types"):
        return {f: to_plain(getattr(v, f)) for f in v.get_fields_and_field_types()}
    if isinstance(v, bytes):
        return v[0] if len(v) == 1 else list(v)
    if hasattr(v, "tolist") or isinstance(v, list | tuple):
        return [to_plain(x) for x in (v.tolist() if hasattr(v, "tolist") else v)]
    return v


def route_qos(topic: str, type_name: str | None) -> tuple[str, RouteQos]:
    """(type, QoS with type hash) a route token announces: the contract's, or reliable depth 10."""
    from liftsim_ros.io.schemas import type_description_hash

    known = {t.name: t for t in contract.TOPICS}.get(topic)
    name = type_name or (known.type if known is not None else "")
    q = known.qos if known is not None else contract.QoS()
    return name, RouteQos(q.reliability, q.durability, q.depth, type_hash=type_description_hash(name))


def bridge_options(p: dict[str, Any]) -> BridgeOptions:
    """BridgeOptions from the node's parameter values (ConfigError names the parameter)."""
    ns = BridgeOptions(namespace=str(p["namespace"])).namespace
    ke = partial(expand, ns)

    def rates(fld: str) -> tuple[RateRule, ...]:
        out = []
        for item in p[fld]:
            parts = str(item).split("=")
            if len(parts) not in (2, 3):
                raise ConfigError(fld, item, "key_expr=rate_hz or key_expr=rate_hz=burst")
            try:
                rate_hz, burst = float(parts[1]), int(parts[2]) if len(parts) == 3 else 1
            except ValueError as exc:
                raise ConfigError(fld, item, f"rate_hz a number, burst an int ({exc})") from None
            out.append(RateRule(ke(parts[0]), rate_hz, burst))
        return tuple(out)

    tls = {k: str(p[f"tls_{k}"]) or None for k in _TLS}
    password = None
    if p["auth_password_file"]:
        try:
            password = Path(p["auth_password_file"]).read_text(encoding="utf-8").strip()
        except OSError as exc:
            raise ConfigError("auth_password_file", p["auth_password_file"], f"a readable file ({exc})") from None
    auth = (p["auth_user"] or None, password, p["auth_dictionary_file"] or None)
    session = SessionOptions(
        mode=p["mode"], listen=tuple(p["listen"]) or None, connect=tuple(p["connect"]),
        loopback_only=bool(p["loopback_only"]), retry_period_init_ms=int(p["retry_period_init_ms"]),
        retry_period_max_ms=int(p["retry_period_max_ms"]), lease_ms=int(p["lease_ms"]) or None,
        tls=TlsOptions(**tls, enable_mtls=p["tls_enable_mtls"], verify_name_on_connect=p["tls_verify_name_on_connect"])
        if any(tls.values()) or p["tls_enable_mtls"] else None,
        auth=UsrPwdAuth(*auth) if any(auth) else None,
    )  # fmt: skip
    egress = EgressOptions(allow=tuple(map(ke, p["egress_allow"] or ["{ns}/**"])), rates=rates("egress_rates"),
                           max_payload_bytes=int(p["egress_max_payload_bytes"]))  # fmt: skip
    limits = AccelLimits(max_json_bytes=int(p["accel_max_json_bytes"]),
                         max_abs_accel_m_s2=float(p["accel_max_abs_m_s2"]))  # fmt: skip
    bounds = []
    for item in p["ingress_value_bounds"]:
        parts = str(item).split("=")
        try:
            if len(parts) != 3:
                raise ValueError("three parts")
            bounds.append(ValueBound(ke(parts[0]), float(parts[1]), float(parts[2])))
        except ValueError as exc:
            raise ConfigError("ingress_value_bounds", item, f"key_expr=lo=hi with numbers lo <= hi ({exc})") from None
    ingress = IngressOptions(allow=tuple(map(ke, p["ingress_allow"] or ["**"])), rates=rates("ingress_rates"),
                             max_payload_bytes=int(p["ingress_max_payload_bytes"]), accel=limits,
                             future_tolerance_s=float(p["ingress_future_tolerance_s"]),
                             max_abs_value=float(p["ingress_max_abs_value"]), value_bounds=tuple(bounds))  # fmt: skip
    return BridgeOptions(session=session, namespace=ns, egress=egress, ingress=ingress)


def expand(ns: str, expr: str) -> str:
    """``{ns}`` in a key expression -> the namespace (``{ns}/`` drops out when it is empty)."""
    return expr.replace("{ns}/", "").replace("{ns}", "") if not ns else expr.replace("{ns}", ns)


class ZenohBridgeNode(Node):
    def __init__(self, node_name: str = "zenoh_bridge", **kwargs: Any):
        super().__init__(node_name, **kwargs)
        self.bridge: TwinBridge | None = None
        self._lock = threading.Lock()
        p: dict[str, Any] = {
            k: [x for x in v if x] if isinstance(v, list) else v for k, v in declare(self, DEFAULTS).items()
        }
        self.options = bridge_options(p)
        ke = partial(expand, self.options.namespace)
        self.accel_key = ke(str(p["accel_key"]))
        self.json_period_s = 1.0 / float(p["json_rate_hz"]) if float(p["json_rate_hz"]) > 0 else float("inf")
        self.open_error, self.open_attempts, self.no_session_drops = "", 0, 0
        self._json_last: dict[str, float] = {}
        self._last_rejected = 0
        self.egress: dict[str, type] = {}
        self.routes: dict[str, tuple[str, str, RouteQos]] = {}  # topic -> (MP|MS, type, QoS) to announce
        json_topics = set(p["egress_json_topics"])
        for item in list(p["egress_topics"]) + [t for t in json_topics if t not in p["egress_topics"]]:
            topic, _, type_name = str(item).partition("=")
            cls, q = topic_type_qos(topic, type_name or None, "egress_topics")
            topic_to_key(topic, self.options.namespace)  # a bad topic name fails here, not in a callback
            self.egress[topic] = cls
            self.routes[topic] = (PUBLISHER, *route_qos(topic, type_name or None))
            self.create_subscription(cls, topic, partial(self.on_ros, topic, topic in json_topics), q, raw=True)
        self.ingress_cdr: list[tuple[str, Any, CdrType]] = []
        for item in p["ingress_cdr"]:
            parts = str(item).split("=")
            if len(parts) != 3:
                raise ConfigError("ingress_cdr", item, "key_expr=topic=pkg/msg/Type")
            cls, q = topic_type_qos(parts[1], parts[2], "ingress_cdr")
            deser = partial(deserialize_message, message_type=cls) if p["ingress_cdr_validate"] else None
            self.ingress_cdr.append(
                (ke(parts[0]), self.create_publisher(cls, parts[1], q), CdrType(parts[2], None, deser))
            )
            if is_concrete_key(ke(parts[0])):
                self.routes[ke(parts[0])] = (SUBSCRIBER, *route_qos(parts[1], parts[2]))
        self.pub_accel = self.create_publisher(Imu, str(p["accel_topic"]), topic_qos("/building/sway/accel"))
        self.status = StatusReporter(self, "liftsim/zenoh_bridge", self.report)
        self._open_timer = self.create_timer(float(p["open_retry_s"]), self.try_open)
        self.try_open()

    # -- session -------------------------------------------------------------------------
    def try_open(self) -> None:
        """Open the session and declare ingress; ERROR on /diagnostics while it fails."""
        if self.bridge is not None:
            return
        self.open_attempts += 1
        try:
            bridge = TwinBridge(self.options)
        except SessionOpenError as exc:
            self.open_error = str(exc)
            self.get_logger().error(f"{exc} (retrying)", throttle_duration_sec=10.0)
            return
        try:
            for name, (kind, type_name, qos) in self.routes.items():
                key = bridge.egress.key_for(name) if kind == PUBLISHER else name
                if kind == PUBLISHER and qos.durability == "transient_local":
                    bridge.egress.declare_latched(name, max(1, qos.depth))
                bridge.liveliness.announce(kind, key, type_name, qos)
            if self.accel_key:
                bridge.ingress.subscribe_accel(self.accel_key, self.on_accel)
            for key_expr, pub, cdr_type in self.ingress_cdr:
                bridge.ingress.subscribe_cdr(key_expr, partial(self.on_cdr, pub), cdr_type)
        except BaseException:
            bridge.close()
            raise
        with self._lock:
            self.bridge = bridge
        self._open_timer.cancel()
        self.status.check_level()

    # -- egress (executor thread) / ingress (Zenoh threads) -------------------------------
    def on_ros(self, topic: str, with_json: bool, data: bytes) -> None:
        bridge = self.bridge
        if bridge is None:
            self.no_session_drops += 1
            return
        bridge.egress.publish_cdr(topic, data)
        now_s = time.monotonic()
        if with_json and now_s - self._json_last.get(topic, -float("inf")) >= self.json_period_s:
            self._json_last[topic] = now_s
            bridge.egress.publish_json(topic, to_plain(deserialize_message(data, self.egress[topic])))

    def on_accel(self, s: ImuSample) -> None:
        self.pub_accel.publish(m.imu_msg(s.stamp_ns, s.accel_m_s2, s.frame_id))

    def on_cdr(self, pub: Any, msg: CdrMessage) -> None:
        pub.publish(msg.payload)

    # -- diagnostics ---------------------------------------------------------------------
    def report(self) -> tuple[int, str, dict[str, object]]:
        values: dict[str, object] = {
            "namespace": self.options.namespace or "-",
            "mode": self.options.session.mode,
            "open_attempts": self.open_attempts,
            "no_session_drops": self.no_session_drops,
        }
        bridge = self.bridge
        if bridge is None:
            return m.ERROR, f"zenoh session not open: {self.open_error}", values
        st = bridge.stats()
        values["routers"] = st["routers"]
        values["peers"] = len(bridge.session.info.peers_zid())
        warn = 0
        for d in ("egress", "ingress"):
            s = st[d]
            values.update({f"{d}_{k}": s[k] for k in ("received", "passed", "passed_bytes", "rejected_total")})
            values.update({f"{d}_rejected_{r}": n for r, n in sorted(s["rejected"].items())})
            values.update({f"{d}_{k}": v for k, v in s.items() if k in ("seq_gaps", "seq_restarts_or_reorders",
                                                                         "callback_errors")})  # fmt: skip
            warn += s["rejected_total"] - s["rejected"].get("rate_limited", 0) + s.get("callback_errors", 0)
            if s["last_rejection"]:
                values[f"{d}_last_rejection"] = " ".join(s["last_rejection"].values())
        grew, self._last_rejected = warn - self._last_rejected, warn
        if self.options.session.mode == "client" and st["routers"] == 0:
            return m.ERROR, f"client not connected to a router {list(self.options.session.connect)} (retrying)", values
        if grew > 0:
            return m.WARN, f"{grew} message(s) rejected since the last report", values
        return m.OK, "bridging", values

    def destroy_node(self) -> None:
        with self._lock:
            bridge, self.bridge = self.bridge, None
        if bridge is not None:
            bridge.close()
        super().destroy_node()


def make_node(**node_kwargs: Any) -> ZenohBridgeNode:
    return ZenohBridgeNode(**node_kwargs)


def main(args: list[str] | None = None) -> None:
    spin_node(ZenohBridgeNode, args, "zenoh_bridge")


if __name__ == "__main__":
    main()
