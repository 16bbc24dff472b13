"""ROS topics out: raw CDR bytes onto zenoh-bridge-ros2dds-style keys, JSON for dashboards.

The node hands over the serialised message exactly as a raw subscription received
it; the bytes go out unchanged (encoding ``application/cdr``), so a remote
zenoh-bridge-ros2dds or rmw-less consumer can deserialise them as the ROS type.
A dashboard copy may be published as JSON (``application/json``) from a plain dict
on ``json/<key>`` (:data:`JSON_PREFIX`: outside the CDR key space, where a ros2dds peer would
take ``<key>/json`` for a ROS topic of its own); the allow-list is checked on the CDR key.

Transient-local (latched) topics (:meth:`Egress.declare_latched`) keep their last ``depth``
samples: they go out through a ``zenoh.ext`` AdvancedPublisher with a cache (what
zenoh-bridge-ros2dds 1.x's AdvancedSubscriber queries for history) and a queryable on the key
itself answers a plain late joiner's ``session.get(key)`` with them.

``publish_*`` never raise for a bad message: they return False and count the
reason (``not_allowed``, ``oversized``, ``bad_cdr_header``, ``too_short``,
``rate_limited``, ``non_finite``, ``not_serialisable``, ``put_failed``).
An invalid topic name is a configuration error and raises ``ConfigError``.
"""

from __future__ import annotations

import json
import threading
import time
from collections import deque
from collections.abc import Mapping
from typing import Any

import zenoh
import zenoh.ext

from liftsim_ros.bridge.cdr import CdrRejected, check_header
from liftsim_ros.bridge.config import EgressOptions
from liftsim_ros.bridge.keys import KeyAllowList, normalize_namespace, topic_to_key
from liftsim_ros.bridge.ratelimit import Clock, KeyRateLimiter
from liftsim_ros.bridge.stats import BridgeStats
from liftsim_ros.errors import ConfigError

Payload = bytes | bytearray | memoryview
#: first chunk of the JSON copies' keys: ``json/<namespace>/<topic>``
JSON_PREFIX = "json"


class Egress:
    """Publishes onto ``<namespace>/<topic without leading slash>``.

    ``clock`` (seconds) drives the rate limiter. Thread-safe.
    """

    def __init__(
        self,
        session: zenoh.Session,
        options: EgressOptions | None = None,
        namespace: str = "",
        clock: Clock = time.monotonic,
        json_prefix: str = JSON_PREFIX,
    ):
        self.options = options or EgressOptions()
        self.json_prefix = normalize_namespace(json_prefix, "egress.json_prefix")
        self.namespace = normalize_namespace(namespace, "egress.namespace")
        self._session = session
        self._allow = KeyAllowList(self.options.allow, "egress.allow")
        self._limiter = KeyRateLimiter(self.options.rates, self.options.default_rate, clock)
        self._stats = BridgeStats("egress")
        self._lock = threading.Lock()
        self._keys: dict[str, str] = {}
        self._publishers: dict[str, Any] = {}
        self._latched: dict[str, deque[tuple[bytes, zenoh.Encoding]]] = {}
        self._queryables: list[Any] = []
        self._closed = False
        self._congestion = (
            zenoh.CongestionControl.DROP if self.options.congestion_control == "drop" else zenoh.CongestionControl.BLOCK
        )

    # -- keys ---------------------------------------------------------------------
    def key_for(self, topic: str) -> str:
        """The key a topic is published on (raises ConfigError for a bad topic)."""
        key = self._keys.get(topic)
        if key is None:
            key = topic_to_key(topic, self.namespace)
            self._keys[topic] = key
        return key

    def json_key_for(self, topic: str) -> str:
        """``json/<key>``: the JSON copy's key, outside the CDR key space."""
        return f"{self.json_prefix}/{self.key_for(topic)}" if self.json_prefix else f"{self.key_for(topic)}/json"

    def declare_latched(self, topic: str, depth: int = 1) -> str:
        """Keep the last ``depth`` samples of a transient-local topic for late joiners (see the
        module docstring); returns its key. Call before the first publish."""
        if not isinstance(depth, int) or depth < 1:
            raise ConfigError("depth", depth, "an integer >= 1 (samples kept for late joiners)")
        key = self.key_for(topic)
        with self._lock:
            if key in self._latched:
                return key
            self._latched[key] = deque(maxlen=depth)
        self._queryables.append(self._session.declare_queryable(key, self._on_query))
        return key

    def _on_query(self, query: zenoh.Query) -> None:
        key = str(query.key_expr)
        with self._lock:
            samples = list(self._latched.get(key, ()))
        for data, encoding in samples:
            try:
                query.reply(key, data, encoding=encoding)
            except zenoh.ZError:
                return

    def _publisher(self, key: str, encoding: zenoh.Encoding) -> Any:
        pub = self._publishers.get(key)
        if pub is None:
            with self._lock:
                pub = self._publishers.get(key)
                if pub is None:
                    cache = self._latched.get(key)
                    pub = None
                    if cache is not None:
                        try:  # needs timestamping in the session's configuration (bridge.session sets it)
                            pub = zenoh.ext.declare_advanced_publisher(
                                self._session,
                                key,
                                encoding=encoding,
                                congestion_control=self._congestion,
                                express=self.options.express,
                                cache=zenoh.ext.CacheConfig(max_samples=cache.maxlen),
                                publisher_detection=True,
                            )
                        except zenoh.ZError:
                            pub = None  # the queryable still serves late joiners' get()
                    if pub is None:
                        pub = self._session.declare_publisher(
                            key, encoding=encoding, congestion_control=self._congestion, express=self.options.express
                        )
                    self._publishers[key] = pub
        return pub

    # -- publishing -----------------------------------------------------------------
    def publish_cdr(self, topic: str, payload: Payload) -> bool:
        """Put a serialised ROS message (CDR, header included) on the topic's key."""
        return self.publish_cdr_key(self.key_for(topic), payload)

    def publish_cdr_key(self, key: str, payload: Payload) -> bool:
        """Same, on an explicit key (no namespace applied)."""
        data = bytes(payload) if not isinstance(payload, bytes) else payload
        if not self._admit(key, len(data)):
            return False
        if self.options.check_cdr_header:
            try:
                check_header(data)
            except CdrRejected as exc:
                self._stats.reject(exc.reason, key, exc.detail)
                return False
        return self._put(key, data, zenoh.Encoding.APPLICATION_CDR)

    def publish_json(self, topic: str, value: Mapping[str, object]) -> bool:
        """Put a decoded message (plain dict of str/int/float/bool/list/dict) as JSON on ``json/<key>``."""
        key = self.json_key_for(topic)
        self._stats.seen()
        try:
            data = json.dumps(value, allow_nan=False, separators=(",", ":")).encode("utf-8")
        except ValueError as exc:
            self._stats.reject("non_finite", key, str(exc))
            return False
        except (TypeError, RecursionError) as exc:
            self._stats.reject("not_serialisable", key, str(exc))
            return False
        if not self._admit(key, len(data), counted=True, allow_key=self.key_for(topic)):
            return False
        return self._put(key, data, zenoh.Encoding.APPLICATION_JSON)

    def _admit(self, key: str, nbytes: int, counted: bool = False, allow_key: str | None = None) -> bool:
        if not counted:
            self._stats.seen()
        if self._closed:
            self._stats.reject("closed", key)
            return False
        if not self._allow.allows(allow_key or key):
            self._stats.reject("not_allowed", key)
            return False
        if nbytes > self.options.max_payload_bytes:
            self._stats.reject("oversized", key, f"{nbytes} > {self.options.max_payload_bytes}")
            return False
        with self._lock:
            allowed = self._limiter.allow(key)
        if not allowed:
            self._stats.reject("rate_limited", key)
            return False
        return True

    def _put(self, key: str, data: bytes, encoding: zenoh.Encoding) -> bool:
        try:
            self._publisher(key, encoding).put(data)
        except zenoh.ZError as exc:
            self._stats.reject("put_failed", key, str(exc))
            return False
        cache = self._latched.get(key)
        if cache is not None:
            with self._lock:
                cache.append((data, encoding))
        self._stats.ok(key, len(data))
        return True

    # -- lifecycle ------------------------------------------------------------------
    def stats(self) -> dict[str, Any]:
        return self._stats.snapshot()

    def close(self) -> None:
        """Undeclare publishers; safe to call twice. The session is not closed here."""
        with self._lock:
            if self._closed:
                return
            self._closed = True
            pubs, self._publishers = list(self._publishers.values()), {}
            pubs += self._queryables
            self._queryables = []
        for pub in pubs:
            try:
                pub.undeclare()
            except zenoh.ZError:
                pass
