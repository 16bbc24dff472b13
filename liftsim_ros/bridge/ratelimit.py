"""Token buckets with an injectable clock, one per rule (ingress) or per concrete key (egress).

A bucket holds at most ``burst`` tokens and refills at ``rate_hz`` tokens per
second; each message takes one token or is dropped. ``clock`` returns seconds
(``time.monotonic`` in nodes, a fake in tests).

Scope ``"rule"`` (ingress): the budget belongs to the configured key expression, so every
key it matches shares one bucket and rotating through concrete keys buys nothing; keys that
no rule matches share the default rule's bucket per allow-list entry that admits them (one
bucket for all of them when no entry list is given). Scope ``"key"`` (egress, whose keys are
the twin's own topics): one bucket per concrete key, at most ``max_keys``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Literal

import zenoh

from liftsim_ros.bridge.config import RateRule

Clock = Callable[[], float]


class TokenBucket:
    """``allow()`` spends a token if one is available."""

    __slots__ = ("_clock", "_last_s", "_tokens", "burst", "rate_hz")

    def __init__(self, rate_hz: float, burst: int, clock: Clock):
        self.rate_hz = float(rate_hz)
        self.burst = int(burst)
        self._clock = clock
        self._tokens = float(burst)
        self._last_s = clock()

    def allow(self) -> bool:
        now_s = self._clock()
        elapsed_s = now_s - self._last_s
        if elapsed_s > 0.0:
            self._tokens = min(float(self.burst), self._tokens + elapsed_s * self.rate_hz)
        self._last_s = max(now_s, self._last_s)
        if self._tokens >= 1.0 - 1e-9:  # float refill: 0.1 s x 10 Hz must give one token
            self._tokens = max(0.0, self._tokens - 1.0)
            return True
        return False


class KeyRateLimiter:
    """The first :class:`RateRule` whose expression includes the key sets its rate, else
    ``default`` (None: unlimited).

    ``scope="key"``: one bucket per concrete key; at most ``max_keys`` buckets are kept and
    further keys share one overflow bucket at the default (or the first rule's) rate.
    ``scope="rule"``: one bucket per rule; keys no rule matches take ``default`` with one
    bucket per entry of ``entries`` (the allow-list) that includes them, or one shared bucket.
    The key -> bucket lookup is cached for ``max_keys`` keys (beyond, it is recomputed).
    """

    def __init__(
        self,
        rules: tuple[RateRule, ...],
        default: RateRule | None,
        clock: Clock,
        max_keys: int = 4096,
        *,
        scope: Literal["key", "rule"] = "key",
        entries: tuple[str, ...] = (),
    ):
        if scope not in ("key", "rule"):
            raise ValueError(f"scope = {scope!r}: must be 'key' or 'rule'")
        self._rules = tuple((zenoh.KeyExpr(r.key_expr), r) for r in rules)
        self._default = default
        self._clock = clock
        self._max_keys = max_keys
        self._scope = scope
        self._entries = tuple(zenoh.KeyExpr(e) for e in entries)
        self._buckets: dict[str, TokenBucket | None] = {}
        fallback = default or (rules[0] if rules else None)
        self._overflow = TokenBucket(fallback.rate_hz, fallback.burst, clock) if fallback else None
        # scope "rule": one bucket per rule, per allow-list entry (default rate), or shared
        self._rule_buckets = [TokenBucket(r.rate_hz, r.burst, clock) for r in rules]
        self._entry_buckets = (
            [TokenBucket(default.rate_hz, default.burst, clock) for _ in self._entries] if default else []
        )
        self._shared_default = TokenBucket(default.rate_hz, default.burst, clock) if default else None
        self._bucket_of_key: dict[str, TokenBucket | None] = {}

    def _rule_for(self, key: str) -> RateRule | None:
        try:
            ke = zenoh.KeyExpr(key)
        except zenoh.ZError:
            return self._default
        for expr, rule in self._rules:
            if expr.includes(ke):
                return rule
        return self._default

    def _shared_bucket_for(self, key: str) -> TokenBucket | None:
        try:
            ke = zenoh.KeyExpr(key)
        except zenoh.ZError:
            return self._shared_default
        for i, (expr, _rule) in enumerate(self._rules):
            if expr.includes(ke):
                return self._rule_buckets[i]
        if self._default is None:
            return None
        for j, entry in enumerate(self._entries):
            if entry.includes(ke):
                return self._entry_buckets[j]
        return self._shared_default

    def allow(self, key: str) -> bool:
        if self._scope == "rule":
            try:
                shared = self._bucket_of_key[key]
            except KeyError:
                shared = self._shared_bucket_for(key)
                if len(self._bucket_of_key) < self._max_keys:
                    self._bucket_of_key[key] = shared
            return shared.allow() if shared is not None else True
        try:
            bucket = self._buckets[key]
        except KeyError:
            if len(self._buckets) >= self._max_keys:
                return self._overflow.allow() if self._overflow else True
            rule = self._rule_for(key)
            bucket = TokenBucket(rule.rate_hz, rule.burst, self._clock) if rule else None
            self._buckets[key] = bucket
        return bucket.allow() if bucket is not None else True
