"""Gate rules without a network: accelerometer schema, CDR checks, token buckets."""

from __future__ import annotations

import math
import os
import sys

import pytest

from liftsim_ros.bridge.accel import ImuSample, SampleRejected, accel_to_json, parse_accel_json
from liftsim_ros.bridge.cdr import MIN_CDR_SIZES, CdrRejected, CdrType, check_cdr, check_header
from liftsim_ros.bridge.config import AccelLimits, RateRule
from liftsim_ros.bridge.ratelimit import KeyRateLimiter, TokenBucket
from liftsim_ros.errors import ConfigError

LIMITS = AccelLimits()
GOOD = b'{"stamp_ns": 1718000000123456789, "frame_id": "roof_accel", "accel_m_s2": [0.012, -0.004, 9.806], "seq": 42}'


class FakeClock:
    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


# -- accelerometer JSON ---------------------------------------------------------------
def test_good_sample_converts() -> None:
    s = parse_accel_json(GOOD, LIMITS, key="k")
    assert s == ImuSample(1718000000123456789, "roof_accel", (0.012, -0.004, 9.806), 42, "k")
    assert parse_accel_json(accel_to_json(s), LIMITS, "k") == s


def test_integers_accepted_as_accelerations() -> None:
    s = parse_accel_json(b'{"stamp_ns":0,"frame_id":"f","accel_m_s2":[0,1,-2],"seq":0}', LIMITS)
    assert s.accel_m_s2 == (0.0, 1.0, -2.0) and all(isinstance(a, float) for a in s.accel_m_s2)


BAD = [
    (b"{not json", "malformed_json"),
    (b"\xff\xfe", "malformed_json"),
    (b"[1,2,3]", "malformed_json"),
    (b'{"stamp_ns":1,"stamp_ns":2,"frame_id":"f","accel_m_s2":[0,0,0],"seq":0}', "malformed_json"),
    (b'{"stamp_ns":1,"frame_id":"f","accel_m_s2":[NaN,0,0],"seq":0}', "non_finite"),
    (b'{"stamp_ns":1,"frame_id":"f","accel_m_s2":[Infinity,0,0],"seq":0}', "non_finite"),
    (b'{"stamp_ns":1,"frame_id":"f","accel_m_s2":[1e400,0,0],"seq":0}', "non_finite"),
    (b'{"stamp_ns":1,"frame_id":"f","accel_m_s2":[0,0,0]}', "missing_field"),
    (b'{"stamp_ns":1,"frame_id":"f","accel_m_s2":[0,0,0],"seq":0,"t":1}', "unknown_field"),
    (b'{"stamp_ns":"1","frame_id":"f","accel_m_s2":[0,0,0],"seq":0}', "wrong_type"),
    (b'{"stamp_ns":1.5,"frame_id":"f","accel_m_s2":[0,0,0],"seq":0}', "wrong_type"),
    (b'{"stamp_ns":1,"frame_id":"f","accel_m_s2":[0,0,0],"seq":true}', "wrong_type"),
    (b'{"stamp_ns":1,"frame_id":7,"accel_m_s2":[0,0,0],"seq":0}', "wrong_type"),
    (b'{"stamp_ns":1,"frame_id":"f","accel_m_s2":[0,0],"seq":0}', "wrong_type"),
    (b'{"stamp_ns":1,"frame_id":"f","accel_m_s2":[0,"0",0],"seq":0}', "wrong_type"),
    (b'{"stamp_ns":1,"frame_id":"f","accel_m_s2":[0,false,0],"seq":0}', "wrong_type"),
    (b'{"stamp_ns":-1,"frame_id":"f","accel_m_s2":[0,0,0],"seq":0}', "out_of_bounds"),
    (b'{"stamp_ns":1,"frame_id":"f","accel_m_s2":[0,0,0],"seq":4294967296}', "out_of_bounds"),
    (b'{"stamp_ns":1,"frame_id":"f","accel_m_s2":[0,0,50.5],"seq":0}', "out_of_bounds"),
    (b'{"stamp_ns":1,"frame_id":"","accel_m_s2":[0,0,0],"seq":0}', "out_of_bounds"),
    (b'{"stamp_ns":1,"frame_id":"a b","accel_m_s2":[0,0,0],"seq":0}', "out_of_bounds"),
    (b'{"stamp_ns":1,"frame_id":"f","accel_m_s2":[0,0,0],"seq":0,"pad":"' + b"x" * 2000 + b'"}', "oversized"),
]


@pytest.mark.parametrize(("payload", "reason"), BAD)
def test_bad_samples_rejected_with_reason(payload: bytes, reason: str) -> None:
    with pytest.raises(SampleRejected) as info:
        parse_accel_json(payload, LIMITS)
    assert info.value.reason == reason


def test_extra_fields_allowed_when_configured() -> None:
    payload = b'{"stamp_ns":1,"frame_id":"f","accel_m_s2":[0,0,0],"seq":0,"temp_c":21.5}'
    assert parse_accel_json(payload, AccelLimits(allow_extra_fields=True)).seq == 0


def test_accel_limits_validated() -> None:
    with pytest.raises(ConfigError, match=r"accel.max_abs_accel_m_s2"):
        AccelLimits(max_abs_accel_m_s2=-1.0)


# -- CDR -------------------------------------------------------------------------------
def test_cdr_header_check() -> None:
    assert check_header(b"\x00\x01\x00\x00") == 1
    assert check_header(b"\x00\x00\x00\x03") == 0  # XCDR padding bits are fine
    for payload, reason in [
        (b"\x00\x01", "too_short"),
        (b"\x00\x07\x00\x00", "bad_cdr_header"),
        (b'{"a"', "bad_cdr_header"),
        (b"\x00\x01\x01\x00", "bad_cdr_header"),
    ]:
        with pytest.raises(CdrRejected) as info:
            check_header(payload)
        assert info.value.reason == reason
    assert check_header(b"\x00\x07\x00\x00", (0x0007,)) == 7


def test_cdr_type_min_size_and_deserialiser() -> None:
    imu = CdrType("sensor_msgs/msg/Imu")
    with pytest.raises(CdrRejected, match=r"too_short"):
        check_cdr(b"\x00\x01\x00\x00" + bytes(100), imu)

    def boom(_payload: bytes) -> object:
        raise ValueError("truncated string")

    typed = CdrType("std_msgs/msg/Float64", deserialize=boom)
    with pytest.raises(CdrRejected, match=r"deserialize_failed.*truncated string"):
        check_cdr(b"\x00\x01\x00\x00" + bytes(8), typed)
    ok = CdrType("std_msgs/msg/Float64", deserialize=lambda b: len(b))
    assert check_cdr(b"\x00\x01\x00\x00" + bytes(8), ok) == 12
    with pytest.raises(ConfigError, match=r"cdr_type.name"):
        CdrType("Imu")


def test_min_sizes_are_lower_bounds_of_real_ros_messages() -> None:
    """Known answer: rclpy's own serialisation of default-constructed messages."""
    os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)
    serialization = pytest.importorskip("rclpy.serialization")
    import importlib

    for name, min_size in MIN_CDR_SIZES.items():
        pkg, _, cls = name.split("/")
        msg_type = getattr(importlib.import_module(f"{pkg}.msg"), cls)
        real = serialization.serialize_message(msg_type())
        assert real[:4] == b"\x00\x01\x00\x00"
        assert min_size <= len(real), name
        assert len(real) - min_size <= 8, name  # tight: only empty-sequence padding differs

        def deserialize(b: bytes, t: type = msg_type) -> object:
            return serialization.deserialize_message(b, t)

        check_cdr(real, CdrType(name, deserialize=deserialize))
        with pytest.raises(CdrRejected):
            check_cdr(real[: min_size - 1], CdrType(name))


# -- rate limiting ---------------------------------------------------------------------
def test_token_bucket_with_fake_clock() -> None:
    clock = FakeClock()
    bucket = TokenBucket(rate_hz=10.0, burst=3, clock=clock)
    assert [bucket.allow() for _ in range(5)] == [True, True, True, False, False]
    clock.t += 0.1  # one token
    assert [bucket.allow() for _ in range(2)] == [True, False]
    clock.t += 10.0  # refill caps at burst
    assert sum(bucket.allow() for _ in range(10)) == 3
    clock.t -= 5.0  # a clock going backwards never mints tokens
    assert not bucket.allow()


def test_key_rate_limiter_rules_per_key() -> None:
    clock = FakeClock()
    limiter = KeyRateLimiter((RateRule("fast/**", 100.0, burst=5),), RateRule("**", 1.0, burst=1), clock)
    assert sum(limiter.allow("fast/a") for _ in range(20)) == 5
    assert sum(limiter.allow("fast/b") for _ in range(20)) == 5  # own bucket per key
    assert sum(limiter.allow("slow/a") for _ in range(20)) == 1
    clock.t += 1.0
    assert sum(limiter.allow("slow/a") for _ in range(20)) == 1
    unlimited = KeyRateLimiter((), None, clock)
    assert all(unlimited.allow("x") for _ in range(1000))


def test_key_flood_shares_overflow_bucket() -> None:
    clock = FakeClock()
    limiter = KeyRateLimiter((), RateRule("**", 1.0, burst=1), clock, max_keys=4)
    passed = sum(limiter.allow(f"k/{i}") for i in range(100))
    assert passed == 4 + 1
    assert math.isfinite(clock.t)


# -- rate limits per rule / allow-list entry (issue 11.7) -----------------------------------
def test_rule_scope_shares_one_budget_over_rotating_keys() -> None:
    clock = FakeClock()
    rule = RateRule("buildings/a/sensors/accel/**", 200.0, burst=50)
    limiter = KeyRateLimiter((rule,), None, clock, scope="rule")
    passed = 0
    for i in range(20_000):  # 2 000 keys, 10 each, over 2 s
        passed += limiter.allow(f"buildings/a/sensors/accel/k{i % 2000}")
        clock.t += 1e-4
    budget = rule.burst + rule.rate_hz * 2.0
    assert budget - 2 <= passed <= budget  # the rule's budget, not 2 000 of them
    per_key = KeyRateLimiter((rule,), None, FakeClock(), scope="key")  # the old behaviour, for contrast
    assert sum(per_key.allow(f"buildings/a/sensors/accel/k{i % 2000}") for i in range(20_000)) >= 2000 * 10


def test_rule_scope_default_rate_per_allow_entry() -> None:
    clock = FakeClock()
    limiter = KeyRateLimiter(
        (), RateRule("**", 10.0, burst=5), clock, scope="rule", entries=("site/a/**", "site/b/**")
    )
    assert sum(limiter.allow(f"site/a/k{i}") for i in range(2000)) == 5  # one bucket for entry a
    assert sum(limiter.allow(f"site/b/k{i}") for i in range(2000)) == 5  # and one for entry b
    assert sum(limiter.allow(f"other/k{i}") for i in range(100)) == 5  # no entry: one shared bucket
    clock.t += 1.0
    assert sum(limiter.allow(f"site/a/k{i}") for i in range(2000)) == 5  # refilled (capped at burst)


def _ingress(options: object | None = None, now_ns: int = 1_800_000_000 * 10**9) -> tuple[object, FakeClock]:
    from liftsim_ros.bridge.config import IngressOptions
    from liftsim_ros.bridge.ingress import Ingress

    clock = FakeClock()
    opts = options if options is not None else IngressOptions()
    wall = [now_ns]
    ing = Ingress(None, opts, clock=clock, wall_clock_ns=lambda: wall[0])  # type: ignore[arg-type]
    ing.wall = wall  # type: ignore[attr-defined]
    return ing, clock


def _accel_json(stamp_ns: int, seq: int) -> bytes:
    return accel_to_json(ImuSample(stamp_ns, "roof_accel", (0.01, -0.02, 9.81), seq))


def test_ingress_flood_over_2000_keys_passes_only_the_entry_budget() -> None:
    from liftsim_ros.bridge.config import IngressOptions

    rule = RateRule("buildings/a/sensors/accel/**", 200.0, burst=50)
    ing, clock = _ingress(IngressOptions(rates=(rule,)))
    now = ing.wall[0]  # type: ignore[attr-defined]
    passed = 0
    for i in range(20_000):
        key = f"buildings/a/sensors/accel/rot{i % 2000}"
        passed += ing.accept_accel(key, _accel_json(now - 10**9, i)) is not None  # type: ignore[attr-defined]
        clock.t += 1e-4
    stats = ing.stats()  # type: ignore[attr-defined]
    budget = rule.burst + rule.rate_hz * 2.0
    assert budget - 2 <= passed <= budget
    assert stats["passed"] == passed and stats["rejected"]["rate_limited"] == 20_000 - passed


def test_ingress_rejects_future_and_invalid_stamps_and_keeps_serving() -> None:
    ing, _ = _ingress()
    now = ing.wall[0]  # type: ignore[attr-defined]
    key = "buildings/a/sensors/accel/roof"
    assert ing.accept_accel(key, _accel_json(now - 20_000_000, 0)) is not None  # type: ignore[attr-defined]
    assert ing.accept_accel(key, _accel_json(now + 3600 * 10**9, 1)) is None  # type: ignore[attr-defined]
    assert ing.accept_accel(key, _accel_json(now + 200_000_000, 2)) is not None  # within 0.25 s: clock skew
    assert ing.accept_accel(key, _accel_json(2**62, 3)) is None  # sec beyond int32  # type: ignore[attr-defined]
    # a later valid sample still passes: the future one was never a reference
    assert ing.accept_accel(key, _accel_json(now + 10_000_000, 4)) is not None  # type: ignore[attr-defined]
    stats = ing.stats()  # type: ignore[attr-defined]
    assert stats["rejected"] == {"future": 1, "sec_range": 1}
    assert stats["last_rejection"]["reason"] == "sec_range"


def _ros() -> tuple[object, object, object, object]:
    pytest.importorskip("rclpy")
    os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)
    from rclpy.serialization import deserialize_message, serialize_message
    from sensor_msgs.msg import Imu
    from std_msgs.msg import Float64

    return serialize_message, deserialize_message, Imu, Float64


def test_ingress_rejects_absurd_cdr_values_with_the_edge_rules() -> None:
    from liftsim_ros.bridge.config import IngressOptions, ValueBound

    serialize, deserialize, Imu, Float64 = _ros()
    opts = IngressOptions(value_bounds=(ValueBound("site/cmd/speed_limit", 0.05, 4.0),))
    ing, _ = _ingress(opts)
    now = ing.wall[0]  # type: ignore[attr-defined]
    imu_t = CdrType("sensor_msgs/msg/Imu", None, lambda b: deserialize(b, Imu))  # type: ignore[operator]
    f64_t = CdrType("std_msgs/msg/Float64", None, lambda b: deserialize(b, Float64))  # type: ignore[operator]

    def imu(sec: int, nanosec: int, ax: float) -> bytes:
        msg = Imu()  # type: ignore[operator]
        msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
        msg.linear_acceleration.x = ax
        return serialize(msg)  # type: ignore[operator,no-any-return]

    def f64(v: float) -> bytes:
        return serialize(Float64(data=v))  # type: ignore[operator,no-any-return]

    good_sec = now // 10**9 - 1
    cases = [
        (imu(good_sec, 0, 0.1), imu_t, "site/imu", None),
        (imu(good_sec, 4_000_000_000, 0.1), imu_t, "site/imu", "nanosec_range"),
        (imu(good_sec + 3600, 0, 0.1), imu_t, "site/imu", "future"),
        (imu(good_sec, 0, float("nan")), imu_t, "site/imu", "non_finite"),
        (imu(good_sec, 0, 1e300), imu_t, "site/imu", "out_of_range"),
        (f64(1e-300), f64_t, "site/cmd/speed_limit", "out_of_range"),
        (f64(1e-9), f64_t, "site/cmd/speed_limit", "out_of_range"),
        (f64(2.5), f64_t, "site/cmd/speed_limit", None),
        (f64(1e-300), f64_t, "site/cmd/other", None),  # no bound on this key: only finite and |x| <= 1e6
        (f64(float("inf")), f64_t, "site/cmd/other", "non_finite"),
    ]
    for payload, cdr_type, key, reason in cases:
        before = dict(ing.stats()["rejected"])  # type: ignore[attr-defined]
        got = ing.accept_cdr(key, payload, cdr_type)  # type: ignore[attr-defined]
        after = ing.stats()["rejected"]  # type: ignore[attr-defined]
        if reason is None:
            assert got is not None, (key, after)
        else:
            assert got is None and after.get(reason, 0) == before.get(reason, 0) + 1, (key, reason, after)
    assert ing.stats()["passed"] == 3  # type: ignore[attr-defined]


def test_node_parameters_for_value_checks() -> None:
    pytest.importorskip("rclpy")
    os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)
    from liftsim_ros.bridge.config import ValueBound
    from liftsim_ros.nodes import zenoh_bridge as zb

    p = {k: ([] if v is zb._SA else v) for k, v in zb.DEFAULTS.items()}
    p.update(namespace="site", ingress_value_bounds=["{ns}/cmd/speed_limit=0.05=4"], ingress_future_tolerance_s=0.25)
    ingress = zb.bridge_options(p).ingress
    assert ingress.value_bounds == (ValueBound("site/cmd/speed_limit", 0.05, 4.0),)
    assert ingress.future_tolerance_s == 0.25 and ingress.max_abs_value == 1e6
    for bad in ("{ns}/x=1", "{ns}/x=a=2", "{ns}/x=3=1"):
        p["ingress_value_bounds"] = [bad]
        with pytest.raises(ConfigError, match=r"^ingress_value_bounds = "):
            zb.bridge_options(p)
