"""Zenoh keys in: raw CDR for ROS topics, gateway accelerometer JSON as :class:`ImuSample`.

Every received sample goes through the same gate, in this order, and each failure
is counted under its reason in :meth:`Ingress.stats` (the bridge keeps running):

1. ``delete``        -- a Zenoh DELETE, not data;
2. ``not_allowed``   -- the key matches none of ``IngressOptions.allow``;
3. ``oversized``     -- more than ``max_payload_bytes`` (accel: ``accel.max_json_bytes``);
4. ``rate_limited``  -- the bucket of the rule (or allow-list entry) matching the key is
   empty: budgets belong to key expressions, so spreading a flood over many keys buys nothing;
5. decoding: for CDR ``too_short``, ``bad_cdr_header``, ``deserialize_failed``
   (see :mod:`.cdr`); for accelerometer JSON the reasons of :mod:`.accel`;
6. values (:mod:`.values`, the rules of :mod:`liftsim_ros.monitors.input_checks`):
   ``future`` (a stamp ahead of the wall clock beyond ``future_tolerance_s``),
   ``sec_range`` / ``nanosec_range`` (a time field no ROS Time can hold), and for a
   deserialised CDR message ``non_finite`` / ``out_of_range`` (a float that is NaN, inf,
   above ``max_abs_value`` or outside the key's ``value_bounds``). Without a deserialiser
   a CDR payload is only checked as far as step 5.

Callbacks run on a Zenoh thread: keep them short (a ROS publish, a queue put).
An exception in a callback is counted as ``callback_errors`` and swallowed.
The ``accept_*`` methods run the gate on a payload directly (used by the
subscriptions, and by tests with a fake clock).
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import zenoh

from liftsim_ros.bridge.accel import ImuSample, SampleRejected, parse_accel_json
from liftsim_ros.bridge.cdr import CdrRejected, CdrType, check_cdr
from liftsim_ros.bridge.config import IngressOptions
from liftsim_ros.bridge.keys import KeyAllowList, validate_key_expr
from liftsim_ros.bridge.ratelimit import Clock, KeyRateLimiter
from liftsim_ros.bridge.stats import BridgeStats
from liftsim_ros.bridge.values import check_message, check_sample_stamp
from liftsim_ros.errors import ConfigError

__all__ = ["CdrMessage", "ImuSample", "Ingress"]


@dataclass(frozen=True)
class CdrMessage:
    """A CDR payload that passed the gate; ``value`` is what the type's deserialiser returned."""

    key: str
    payload: bytes
    value: object | None = None


class Ingress:
    """Subscriptions on key expressions (wildcards allowed) feeding plain-value callbacks."""

    def __init__(
        self,
        session: zenoh.Session,
        options: IngressOptions | None = None,
        clock: Clock = time.monotonic,
        wall_clock_ns: Callable[[], int] = time.time_ns,
    ):
        self.options = options or IngressOptions()
        self._session = session
        self._wall_clock_ns = wall_clock_ns
        self._future_tol_ns = round(self.options.future_tolerance_s * 1e9)
        self._bounds = tuple((zenoh.KeyExpr(b.key_expr), (float(b.lo), float(b.hi))) for b in self.options.value_bounds)
        self._allow = KeyAllowList(self.options.allow, "ingress.allow")
        # budgets per rule / allow-list entry, not per concrete key: key rotation buys nothing
        self._limiter = KeyRateLimiter(
            self.options.rates, self.options.default_rate, clock, scope="rule", entries=self.options.allow
        )
        self._stats = BridgeStats("ingress")
        self._lock = threading.Lock()
        self._subscribers: list[zenoh.Subscriber[None]] = []
        self._last_seq: dict[str, int] = {}
        self._closed = False

    # -- the gate -------------------------------------------------------------------
    def _admit(self, key: str, nbytes: int, max_bytes: int) -> bool:
        self._stats.seen()
        if not self._allow.allows(key):
            self._stats.reject("not_allowed", key)
            return False
        if nbytes > max_bytes:
            self._stats.reject("oversized", key, f"{nbytes} > {max_bytes}")
            return False
        with self._lock:
            allowed = self._limiter.allow(key)
        if not allowed:
            self._stats.reject("rate_limited", key)
            return False
        return True

    def accept_cdr(self, key: str, payload: bytes, cdr_type: CdrType | None = None) -> CdrMessage | None:
        """Gate + CDR checks; the message, or None when rejected (and counted)."""
        if not self._admit(key, len(payload), self.options.max_payload_bytes):
            return None
        try:
            value = check_cdr(payload, cdr_type, self.options.cdr_representations)
        except CdrRejected as exc:
            self._stats.reject(exc.reason, key, exc.detail)
            return None
        if value is not None:
            verdict = check_message(
                value,
                self._wall_clock_ns(),
                tolerance_ns=self._future_tol_ns,
                max_abs=self.options.max_abs_value,
                bound=self._bound_for(key),
            )
            if not verdict.accepted:
                self._stats.reject(verdict.code, key, verdict.message)
                return None
        self._stats.ok(key, len(payload))
        return CdrMessage(key, payload, value)

    def _bound_for(self, key: str) -> tuple[float, float] | None:
        if not self._bounds:
            return None
        try:
            ke = zenoh.KeyExpr(key)
        except zenoh.ZError:
            return None
        return next((b for expr, b in self._bounds if expr.includes(ke)), None)

    def accept_accel(self, key: str, payload: bytes) -> ImuSample | None:
        """Gate + the accelerometer JSON schema; the sample, or None when rejected."""
        limit = min(self.options.max_payload_bytes, self.options.accel.max_json_bytes)
        if not self._admit(key, len(payload), limit):
            return None
        try:
            sample = parse_accel_json(payload, self.options.accel, key)
        except SampleRejected as exc:
            self._stats.reject(exc.reason, key, exc.detail)
            return None
        verdict = check_sample_stamp(sample.stamp_ns, self._wall_clock_ns(), self._future_tol_ns)
        if not verdict.accepted:  # never forwarded, so never a validator's reference downstream
            self._stats.reject(verdict.code, key, verdict.message)
            return None
        self._track_seq(key, sample.seq)
        self._stats.ok(key, len(payload))
        return sample

    def _track_seq(self, key: str, seq: int) -> None:
        with self._lock:
            last = self._last_seq.get(key)
            if key in self._last_seq or len(self._last_seq) < 1024:
                self._last_seq[key] = seq
        if last is None:
            return
        if seq > last + 1:
            self._stats.bump("seq_gaps", seq - last - 1)
        elif seq <= last:
            self._stats.bump("seq_restarts_or_reorders")

    # -- subscriptions ----------------------------------------------------------------
    def _check_subscription(self, key_expr: str) -> None:
        validate_key_expr("ingress.key_expr", key_expr)
        ke = zenoh.KeyExpr(key_expr)
        if not any(zenoh.KeyExpr(a).intersects(ke) for a in self.options.allow):
            raise ConfigError("ingress.key_expr", key_expr, f"matches nothing in ingress.allow {self.options.allow}")
        if self._closed:
            raise ConfigError("ingress", "closed", "no subscriptions after close()")

    def _declare(self, key_expr: str, handle: Callable[[str, bytes], None]) -> None:
        def on_sample(sample: zenoh.Sample) -> None:
            key = str(sample.key_expr)
            if sample.kind != zenoh.SampleKind.PUT:
                self._stats.seen()
                self._stats.reject("delete", key)
                return
            try:
                handle(key, sample.payload.to_bytes())
            except Exception:  # a user callback failed: count it, keep the subscriber alive
                self._stats.bump("callback_errors")

        sub = self._session.declare_subscriber(key_expr, on_sample)
        with self._lock:
            self._subscribers.append(sub)

    def subscribe_cdr(
        self,
        key_expr: str,
        on_message: Callable[[CdrMessage], None],
        cdr_type: CdrType | None = None,
    ) -> None:
        """Raw CDR on ``key_expr``; ``on_message`` gets each message that passes."""
        self._check_subscription(key_expr)

        def handle(key: str, payload: bytes) -> None:
            msg = self.accept_cdr(key, payload, cdr_type)
            if msg is not None:
                on_message(msg)

        self._declare(key_expr, handle)

    def subscribe_accel(self, key_expr: str, on_sample: Callable[[ImuSample], None]) -> None:
        """Gateway accelerometer JSON on ``key_expr``; ``on_sample`` gets valid samples."""
        self._check_subscription(key_expr)

        def handle(key: str, payload: bytes) -> None:
            sample = self.accept_accel(key, payload)
            if sample is not None:
                on_sample(sample)

        self._declare(key_expr, handle)

    # -- lifecycle ------------------------------------------------------------------
    def stats(self) -> dict[str, Any]:
        return self._stats.snapshot()

    def close(self) -> None:
        """Undeclare subscribers; safe to call twice. The session is not closed here."""
        with self._lock:
            if self._closed:
                return
            self._closed = True
            subs, self._subscribers = self._subscribers, []
        for sub in subs:
            try:
                sub.undeclare()
            except zenoh.ZError:
                pass
