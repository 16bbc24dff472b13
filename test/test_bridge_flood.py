"""A key-rotation flood through a real Zenoh link (issue 11.7): 20 000 samples over 2 000 keys
under one rate rule pass no more than that rule's budget.

The bridge's rate-limit clock is a fake that stands still, so the budget is exactly the
rule's burst; the raw publisher rotates through 2 000 concrete keys.
"""

from __future__ import annotations

import zenoh
from test_bridge_loopback import ACCEL_KEY, WAIT_S, Collected, accel, close_pair, open_pair, prime_accel

from liftsim_ros.bridge import ImuSample, IngressOptions, RateRule
from liftsim_ros.bridge.loopback import wait_until

FLOOD_KEYS = "buildings/a/sensors/accel/rot"


def test_key_rotation_buys_nothing() -> None:
    burst = 40
    p = open_pair(
        ingress=IngressOptions(
            rates=(
                RateRule(ACCEL_KEY, 1e6, burst=1000),  # the priming key: its own budget
                RateRule("buildings/a/sensors/accel/**", 100.0, burst=burst),
            ),
        )
    )
    try:
        got: Collected[ImuSample] = Collected()
        p.bridge.ingress.subscribe_accel("buildings/a/sensors/accel/**", got.add)
        prime_accel(p.raw, got)  # the subscription is known to the raw peer
        ing = p.bridge.ingress
        for i in range(20_000):  # BLOCK: zenoh's default (DROP) sheds samples when a loaded host falls behind
            p.raw.put(f"{FLOOD_KEYS}{i % 2000}", accel(i), congestion_control=zenoh.CongestionControl.BLOCK)

        def flood_seen() -> int:  # every flood sample is either passed (and delivered) or rate-limited
            delivered = len([x for x in got.snapshot() if x.key.startswith(FLOOD_KEYS)])
            return delivered + ing.stats()["rejected"].get("rate_limited", 0)

        assert wait_until(lambda: flood_seen() == 20_000, 4 * WAIT_S), ing.stats()
        stats = ing.stats()
        flood_passed = len([x for x in got.snapshot() if x.key.startswith(FLOOD_KEYS)])
        assert flood_passed == burst  # the clock stands still: the rule's burst, not 2 000 of them
        assert stats["rejected"] == {"rate_limited": 20_000 - burst}
    finally:
        close_pair(p)
