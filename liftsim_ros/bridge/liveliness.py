"""Liveliness tokens in zenoh-bridge-ros2dds's format, so a ros2dds bridge discovers the twin.

zenoh-bridge-ros2dds (``zenoh-plugin-ros2dds/src/liveliness_mgt.rs``, Zenoh 1.x) announces every
route with a liveliness token and creates the matching DDS entities on the other side when it
sees one::

    @/<zenoh_id>/@ros2_lv                                   the bridge itself
    @/<zenoh_id>/@ros2_lv/MP/<key>/<type>/<qos>             a publisher routed to Zenoh <key>
    @/<zenoh_id>/@ros2_lv/MS/<key>/<type>/<qos>             a subscriber fed from Zenoh <key>

``<key>`` is the Zenoh key expression and ``<type>`` the ROS type (``sensor_msgs/msg/Imu``),
both with ``/`` replaced by ``§``. ``<qos>`` is ``<keyless>:<reliability>:<durability>:<history>,<depth>``
with ``K`` for a keyed topic (ROS topics are keyless: empty), the Cyclone DDS enum values
(reliability best_effort 0 / reliable 1; durability volatile 0 / transient_local 1; history
keep_last 0 / keep_all 1), and, since ROS 2 Iron, ``:<USER_DATA>`` where rmw puts the type hash
(``typehash=RIHS01_<sha256>;``).

The egress (ROS → Zenoh) announces ``MP`` tokens, the CDR ingress (Zenoh → ROS) ``MS`` tokens.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass

import zenoh

from liftsim_ros.errors import ConfigError

SLASH = "§"
RELIABILITY = {"best_effort": 0, "reliable": 1}
DURABILITY = {"volatile": 0, "transient_local": 1, "transient": 2, "persistent": 3}
HISTORY = {"keep_last": 0, "keep_all": 1}
PUBLISHER, SUBSCRIBER = "MP", "MS"


def escape(text: str) -> str:
    """``/`` → ``§`` (a token's key and type are single key chunks)."""
    return text.replace("/", SLASH)


def unescape(text: str) -> str:
    return text.replace(SLASH, "/")


@dataclass(frozen=True)
class RouteQos:
    """The QoS a ros2dds bridge reads from a token (rosbag2's vocabulary)."""

    reliability: str = "reliable"
    durability: str = "volatile"
    depth: int = 10
    history: str = "keep_last"
    keyless: bool = True
    type_hash: str = ""  # RIHS01_...; "" = no USER_DATA (pre-Iron peers)

    def __post_init__(self) -> None:
        checks = (
            ("reliability", self.reliability, RELIABILITY),
            ("durability", self.durability, DURABILITY),
            ("history", self.history, HISTORY),
        )
        for fld, value, table in checks:
            if value not in table:
                raise ConfigError(f"qos.{fld}", value, f"one of {sorted(table)}")
        if not isinstance(self.depth, int) or self.depth < 0:
            raise ConfigError("qos.depth", self.depth, "an integer >= 0")

    def chunk(self) -> str:
        """The ``<qos>`` chunk of a token (see the module docstring)."""
        text = ("" if self.keyless else "K") + f":{RELIABILITY[self.reliability]}:{DURABILITY[self.durability]}:"
        text += f"{HISTORY[self.history]},{self.depth}"
        if self.type_hash:
            text += f":typehash={self.type_hash};"
        return text

    @classmethod
    def parse(cls, chunk: str) -> RouteQos:
        parts = chunk.split(":")
        if len(parts) < 4:
            raise ValueError(f"{chunk!r}: a ros2dds QoS chunk has at least 4 ':'-separated fields")
        tables = (("r", RELIABILITY), ("d", DURABILITY), ("h", HISTORY))
        inv = {name: {v: k for k, v in table.items()} for name, table in tables}
        kind, _, depth = parts[3].partition(",")
        user = ":".join(parts[4:])
        type_hash = user[len("typehash=") :].rstrip(";") if user.startswith("typehash=") else ""
        return cls(
            reliability=inv["r"][int(parts[1])] if parts[1] else "reliable",
            durability=inv["d"][int(parts[2])] if parts[2] else "volatile",
            depth=int(depth) if depth else 10,
            history=inv["h"][int(kind)] if kind else "keep_last",
            keyless=parts[0] == "",
            type_hash=type_hash,
        )


def plugin_token(zid: str) -> str:
    return f"@/{zid}/@ros2_lv"


def route_token(zid: str, kind: str, key: str, type_name: str, qos: RouteQos) -> str:
    """The token key of a publisher (``MP``) or subscriber (``MS``) route on Zenoh ``key``."""
    if kind not in (PUBLISHER, SUBSCRIBER):
        raise ConfigError("kind", kind, "MP (publisher) or MS (subscriber)")
    return f"{plugin_token(zid)}/{kind}/{escape(key)}/{escape(type_name)}/{qos.chunk()}"


@dataclass(frozen=True)
class Route:
    """A parsed route token."""

    zid: str
    kind: str
    key: str
    type_name: str
    qos: RouteQos


def parse_route_token(token: str) -> Route:
    """Inverse of :func:`route_token` (ValueError for anything else)."""
    parts = token.split("/")
    if len(parts) != 7 or parts[0] != "@" or parts[2] != "@ros2_lv" or parts[3] not in (PUBLISHER, SUBSCRIBER):
        raise ValueError(f"{token!r}: not a ros2dds publisher/subscriber liveliness token")
    return Route(parts[1], parts[3], unescape(parts[4]), unescape(parts[5]), RouteQos.parse(parts[6]))


class Liveliness:
    """Holds the tokens of one session: the bridge's own, and one per announced route."""

    def __init__(self, session: zenoh.Session):
        self._session = session
        self.zid = str(session.zid())
        self._lock = threading.Lock()
        self._tokens: dict[str, zenoh.LivelinessToken] = {}
        self._declare(plugin_token(self.zid))

    def _declare(self, key: str) -> str:
        with self._lock:
            if key not in self._tokens:
                self._tokens[key] = self._session.liveliness().declare_token(key)
        return key

    def announce(self, kind: str, key: str, type_name: str, qos: RouteQos) -> str:
        """Declare the route's token (idempotent); returns its key."""
        return self._declare(route_token(self.zid, kind, key, type_name, qos))

    @property
    def tokens(self) -> list[str]:
        with self._lock:
            return list(self._tokens)

    def close(self) -> None:
        with self._lock:
            tokens, self._tokens = list(self._tokens.values()), {}
        for token in tokens:
            try:
                token.undeclare()
            except zenoh.ZError:
                pass
