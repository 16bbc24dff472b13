"""Real Zenoh sessions on 127.0.0.1: egress byte-identity, ingress gate, rate limits, auth.

Every session listens on a loopback port chosen here, multicast scouting is off and
peers connect explicitly. Waits are bounded polls; nothing asserts on timing.
"""

from __future__ import annotations

import json
import os
import pathlib
import shutil
import subprocess
import sys
import threading
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any, Generic, TypeVar

import pytest
import zenoh

from liftsim_ros.bridge import (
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
)
from liftsim_ros.bridge.accel import accel_to_json
from liftsim_ros.bridge.loopback import free_tcp_port, tcp_endpoint, wait_until

T = TypeVar("T")
NS = "buildings/a/lifts/1"
ACCEL_KEY = "buildings/a/sensors/accel/roof"
CDR_HEADER = b"\x00\x01\x00\x00"
WAIT_S = 5.0


class FakeClock:
    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


@dataclass
class Collected(Generic[T]):
    """Thread-safe list of what a callback received."""

    items: list[T] = field(default_factory=list)
    lock: threading.Lock = field(default_factory=threading.Lock)

    def add(self, item: T) -> None:
        with self.lock:
            self.items.append(item)

    def snapshot(self) -> list[T]:
        with self.lock:
            return list(self.items)

    def __len__(self) -> int:
        with self.lock:
            return len(self.items)


def raw_peer_config(connect_port: int) -> zenoh.Config:
    """A plain zenoh peer, built by hand (independent of the library): no listening,
    no scouting, one explicit loopback connection."""
    config = zenoh.Config()
    config.insert_json5("mode", '"peer"')
    config.insert_json5("listen/endpoints", "[]")
    config.insert_json5("connect/endpoints", json.dumps([tcp_endpoint(connect_port)]))
    config.insert_json5("scouting/multicast/enabled", "false")
    config.insert_json5("scouting/gossip/enabled", "false")
    config.insert_json5("scouting/delay", "0")
    return config


@dataclass
class Pair:
    bridge: TwinBridge
    raw: zenoh.Session
    clock: FakeClock


def open_pair(egress: EgressOptions | None = None, ingress: IngressOptions | None = None) -> Pair:
    port = free_tcp_port()
    clock = FakeClock()
    options = BridgeOptions(
        session=SessionOptions(mode="peer", listen=(tcp_endpoint(port),)),
        namespace=NS,
        egress=egress or EgressOptions(),
        ingress=ingress or IngressOptions(),
    )
    bridge = TwinBridge(options, clock=clock)
    raw = zenoh.open(raw_peer_config(port))
    assert wait_until(lambda: len(raw.info.peers_zid()) == 1, WAIT_S)
    return Pair(bridge, raw, clock)


def close_pair(p: Pair) -> None:
    p.raw.close()
    p.bridge.close()


@pytest.fixture
def pair() -> Iterator[Pair]:
    p = open_pair()
    yield p
    close_pair(p)


def ros_vector3_stamped() -> tuple[bytes, Any, Any] | None:
    """Real CDR from rclpy (tests may import ROS; the library does not)."""
    os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)
    try:
        from geometry_msgs.msg import Vector3Stamped
        from rclpy.serialization import deserialize_message, serialize_message
    except ImportError:
        return None
    msg = Vector3Stamped()
    msg.header.stamp.sec = 1718000000
    msg.header.stamp.nanosec = 123
    msg.header.frame_id = "hoistway"
    msg.vector.x, msg.vector.y, msg.vector.z = 0.031, -0.012, 0.0
    return serialize_message(msg), Vector3Stamped, deserialize_message


def accel(seq: int, ax: float = 0.01, frame: str = "roof_accel") -> bytes:
    return accel_to_json(ImuSample(1_718_000_000_000_000_000 + seq, frame, (ax, 0.0, 9.81), seq))


# -- egress -----------------------------------------------------------------------------
def test_egress_cdr_round_trip_is_byte_identical(pair: Pair) -> None:
    ros = ros_vector3_stamped()
    payloads = [CDR_HEADER + bytes(range(256)) * 7 + b"\x00"]  # 1797 bytes, every byte value
    if ros is not None:
        payloads.insert(0, ros[0])
    key = "buildings/a/lifts/1/building/sway/displacement"
    assert pair.bridge.egress.key_for("/building/sway/displacement") == key

    exact: Collected[tuple[str, bytes, str]] = Collected()
    everything: Collected[str] = Collected()
    pair.raw.declare_subscriber(key, lambda s: exact.add((str(s.key_expr), s.payload.to_bytes(), str(s.encoding))))
    pair.raw.declare_subscriber("**", lambda s: everything.add(str(s.key_expr)))

    prime = CDR_HEADER + b"prime"
    assert wait_until(  # until the subscription is known; primes are filtered out below
        lambda: len(exact) > 0,
        WAIT_S,
        action=lambda: pair.bridge.egress.publish_cdr("/building/sway/displacement", prime),
    )
    for p in payloads:
        assert pair.bridge.egress.publish_cdr("/building/sway/displacement", p)

    def real() -> list[tuple[str, bytes, str]]:
        return [item for item in exact.snapshot() if item[1] != prime]

    assert wait_until(lambda: len(real()) >= len(payloads), WAIT_S)
    got = real()
    assert len(got) == len(payloads)
    for (k, data, encoding), sent in zip(got, payloads, strict=True):
        assert k == key
        assert data == sent  # byte for byte, in order
        assert encoding.startswith("application/cdr")
    assert set(everything.snapshot()) == {key}
    if ros is not None:  # and it is still the ROS message
        _, msg_type, deserialize = ros
        back = deserialize(got[0][1], msg_type)
        assert back.header.frame_id == "hoistway" and back.vector.x == 0.031


def test_egress_json_for_dashboards(pair: Pair) -> None:
    got: Collected[tuple[str, Any]] = Collected()
    pair.raw.declare_subscriber(f"json/{NS}/**", lambda s: got.add((str(s.key_expr), json.loads(s.payload.to_bytes()))))
    value = {"stamp_ns": 5, "frame_id": "hoistway", "vector": {"x": 0.5, "y": 0, "z": -1.25}}
    assert wait_until(
        lambda: len(got) > 0,
        WAIT_S,
        action=lambda: pair.bridge.egress.publish_json("/building/sway/displacement", value),
    )
    key, decoded = got.snapshot()[0]
    assert key == f"json/{NS}/building/sway/displacement"
    assert decoded == value
    assert not pair.bridge.egress.publish_json("/building/sway/displacement", {"x": float("nan")})
    assert not pair.bridge.egress.publish_json("/building/sway/displacement", {"x": object()})
    rejected = pair.bridge.egress.stats()["rejected"]
    assert rejected == {"non_finite": 1, "not_serialisable": 1}


def test_egress_rejections_and_allow_list() -> None:
    p = open_pair(
        egress=EgressOptions(allow=(f"{NS}/building/**",), max_payload_bytes=1000),
    )
    try:
        seen: Collected[str] = Collected()
        p.raw.declare_subscriber("**", lambda s: seen.add(str(s.key_expr)))
        eg = p.bridge.egress
        assert wait_until(
            lambda: len(seen) > 0,
            WAIT_S,
            action=lambda: eg.publish_cdr("/building/sway/displacement", CDR_HEADER + b"ok"),
        )
        assert not eg.publish_cdr("/drive/state", CDR_HEADER + bytes(8))  # not in allow
        assert not eg.publish_cdr("/building/sway/accel", CDR_HEADER + bytes(1000))  # oversized
        assert not eg.publish_cdr("/building/sway/accel", b"{json}")  # not CDR
        assert not eg.publish_cdr_key("buildings/b/lifts/1/building/x", CDR_HEADER)  # other twin
        assert eg.publish_cdr("/building/sway/accel", CDR_HEADER + b"last")
        assert wait_until(lambda: f"{NS}/building/sway/accel" in seen.snapshot(), WAIT_S)
        stats = eg.stats()
        assert stats["rejected"] == {"not_allowed": 2, "oversized": 1, "bad_cdr_header": 1}
        assert set(seen.snapshot()) == {f"{NS}/building/sway/displacement", f"{NS}/building/sway/accel"}
    finally:
        close_pair(p)


def test_egress_rate_limit_drops_excess() -> None:
    p = open_pair(egress=EgressOptions(rates=(RateRule(f"{NS}/drive/**", 100.0, burst=3),)))
    try:
        eg = p.bridge.egress
        sent = [eg.publish_cdr("/drive/state", CDR_HEADER + bytes([i])) for i in range(10)]
        assert sent == [True] * 3 + [False] * 7
        p.clock.t += 0.02  # two tokens
        assert sum(eg.publish_cdr("/drive/state", CDR_HEADER) for _ in range(10)) == 2
        assert all(eg.publish_cdr("/building/sway/displacement", CDR_HEADER) for _ in range(20))
        assert eg.stats()["rejected"] == {"rate_limited": 15}
    finally:
        close_pair(p)


# -- ingress ----------------------------------------------------------------------------
def prime_accel(raw: zenoh.Session, got: Collected, key: str = ACCEL_KEY) -> None:
    """Put samples until the bridge's subscription is known to the raw peer."""
    seq = iter(range(1_000_000, 2_000_000))
    assert wait_until(lambda: len(got) > 0, WAIT_S, action=lambda: raw.put(key, accel(next(seq))))


def test_ingress_accel_json_yields_imu_samples(pair: Pair) -> None:
    got: Collected[ImuSample] = Collected()
    pair.bridge.ingress.subscribe_accel("buildings/a/sensors/accel/*", got.add)
    prime_accel(pair.raw, got)
    for seq in range(5):
        pair.raw.put(ACCEL_KEY, accel(seq, ax=0.1 * seq))

    def real() -> list[ImuSample]:
        return [s for s in got.snapshot() if s.seq < 1_000_000]

    assert wait_until(lambda: len(real()) >= 5, WAIT_S)
    samples = real()
    assert samples == [
        ImuSample(1_718_000_000_000_000_000 + s, "roof_accel", (0.1 * s, 0.0, 9.81), s, ACCEL_KEY) for s in range(5)
    ]
    stats = pair.bridge.ingress.stats()
    assert stats["rejected_total"] == 0
    assert stats["per_key"] == {ACCEL_KEY: stats["passed"]}


def test_ingress_bad_samples_rejected_counted_and_bridge_keeps_running() -> None:
    p = open_pair(
        ingress=IngressOptions(allow=("buildings/a/sensors/accel/*", f"{NS}/remote/**"), max_payload_bytes=4096)
    )
    try:
        ing = p.bridge.ingress
        samples: Collected[ImuSample] = Collected()
        cdr: Collected[CdrMessage] = Collected()
        ing.subscribe_accel("buildings/a/sensors/**", samples.add)  # wider than the allow-list

        def crash_on_marker(msg: CdrMessage) -> None:
            cdr.add(msg)
            if msg.payload.endswith(b"crash"):
                raise RuntimeError("callback bug")

        ing.subscribe_cdr(f"{NS}/remote/*", crash_on_marker, CdrType("std_msgs/msg/Float64"))
        prime_accel(p.raw, samples)
        assert wait_until(
            lambda: len(cdr) > 0,
            WAIT_S,
            action=lambda: p.raw.put(f"{NS}/remote/x", CDR_HEADER + bytes(8)),
        )
        base = ing.stats()
        assert base["rejected_total"] == 0

        bad_accel = [
            b"{this is not json",
            b'{"stamp_ns":1,"frame_id":"f","accel_m_s2":[NaN,0,0],"seq":0}',
            b'{"stamp_ns":"1","frame_id":"f","accel_m_s2":[0,0,0],"seq":0}',
            b'{"stamp_ns":1,"frame_id":"f","accel_m_s2":[0,0,0],"seq":0,"x":"' + b"y" * 2000 + b'"}',
        ]
        for payload in bad_accel:
            p.raw.put(ACCEL_KEY, payload)
        p.raw.put("buildings/a/sensors/temp/roof", accel(7))  # subscribed, not allowed
        p.raw.put(f"{NS}/remote/x", b"\x7b\x22\x61\x22\x3a\x31\x7d\x00\x00\x00\x00\x00")  # JSON
        p.raw.put(f"{NS}/remote/x", CDR_HEADER + bytes(4))  # shorter than a Float64
        p.raw.put(f"{NS}/remote/x", CDR_HEADER + bytes(4096))  # oversized
        p.raw.put(f"{NS}/remote/x", CDR_HEADER + bytes(3) + b"crash")  # callback raises
        p.raw.delete(ACCEL_KEY)
        p.raw.put(ACCEL_KEY, accel(99, ax=0.5))  # still running: a good one passes
        p.raw.put(f"{NS}/remote/x", CDR_HEADER + b"\x00" * 7 + b"\x01")

        want = {
            "malformed_json": 1,
            "non_finite": 1,
            "wrong_type": 1,
            "oversized": 2,
            "not_allowed": 1,
            "bad_cdr_header": 1,
            "too_short": 1,
            "delete": 1,
        }
        assert wait_until(lambda: ing.stats()["rejected"] == want, WAIT_S), ing.stats()
        assert wait_until(lambda: samples.snapshot()[-1].seq == 99, WAIT_S)
        assert wait_until(lambda: cdr.snapshot()[-1].payload.endswith(b"\x01"), WAIT_S)
        stats = ing.stats()
        assert stats["callback_errors"] == 1
        assert stats["rejected_total"] == sum(want.values())
        assert stats["last_rejection"]["reason"] in want
        assert "buildings/a/sensors/temp/roof" not in stats["per_key"]
    finally:
        close_pair(p)


def test_ingress_rate_limit_drops_excess() -> None:
    p = open_pair(
        ingress=IngressOptions(
            rates=(RateRule("buildings/a/sensors/accel/prime", 1e6, burst=1000),),
            default_rate=RateRule("**", 10.0, burst=5),
        )
    )
    try:
        got: Collected[ImuSample] = Collected()
        p.bridge.ingress.subscribe_accel("buildings/a/sensors/accel/*", got.add)
        prime_accel(p.raw, got, key="buildings/a/sensors/accel/prime")
        ing = p.bridge.ingress

        def roof_seen() -> int:
            s = ing.stats()
            return s["per_key"].get(ACCEL_KEY, 0) + s["rejected"].get("rate_limited", 0)

        for seq in range(20):  # the fake clock stands still: 5 tokens
            p.raw.put(ACCEL_KEY, accel(seq))
        assert wait_until(lambda: roof_seen() == 20, WAIT_S)
        assert ing.stats()["per_key"][ACCEL_KEY] == 5
        p.clock.t += 1.0  # 10 tokens' worth, capped at the burst of 5
        for seq in range(20, 30):
            p.raw.put(ACCEL_KEY, accel(seq))
        assert wait_until(lambda: roof_seen() == 30, WAIT_S)
        stats = ing.stats()
        assert stats["per_key"][ACCEL_KEY] == 10
        assert stats["rejected"] == {"rate_limited": 20}
        assert [s.seq for s in got.snapshot() if s.key == ACCEL_KEY] == [0, 1, 2, 3, 4, 20, 21, 22, 23, 24]
        assert stats["seq_gaps"] == 15
    finally:
        close_pair(p)


def test_ingress_cdr_with_caller_deserialiser(pair: Pair) -> None:
    ros = ros_vector3_stamped()
    if ros is None:
        pytest.skip("rclpy not importable")
    payload, msg_type, deserialize = ros
    got: Collected[CdrMessage] = Collected()
    cdr_type = CdrType(
        "geometry_msgs/msg/Vector3Stamped",
        deserialize=lambda b: deserialize(b, msg_type),
    )
    key = f"{NS}/building/sway/displacement"
    pair.bridge.ingress.subscribe_cdr(key, got.add, cdr_type)
    assert wait_until(lambda: len(got) > 0, WAIT_S, action=lambda: pair.raw.put(key, payload))
    msg = got.snapshot()[0]
    assert isinstance(msg, CdrMessage) and msg.payload == payload
    value: Any = msg.value
    assert value.header.frame_id == "hoistway"
    # a string length that runs past the end: the deserialiser's exception rejects it
    broken = payload[:12] + b"\xff\xff\x00\x00" + payload[16:]
    pair.raw.put(key, broken)
    assert wait_until(lambda: pair.bridge.ingress.stats()["rejected"].get("deserialize_failed") == 1, WAIT_S)


def test_subscription_outside_allow_list_is_a_config_error() -> None:
    from liftsim_ros.errors import ConfigError

    bridge = TwinBridge(
        BridgeOptions(
            session=SessionOptions(listen=(tcp_endpoint(free_tcp_port()),)),
            ingress=IngressOptions(allow=("buildings/a/**",)),
        )
    )
    with bridge, pytest.raises(ConfigError, match=r"matches nothing in ingress.allow"):
        bridge.ingress.subscribe_accel("buildings/b/**", lambda s: None)


# -- authentication ---------------------------------------------------------------------
def test_usrpwd_authentication_on_loopback(tmp_path: pathlib.Path) -> None:
    users = tmp_path / "users.txt"
    users.write_text("twin_a:correct-horse\n")
    port = free_tcp_port()
    router = TwinBridge(
        BridgeOptions(
            session=SessionOptions(
                mode="router",
                listen=(tcp_endpoint(port),),
                auth=UsrPwdAuth(dictionary_file=str(users)),
            )
        )
    )
    try:

        def client(password: str) -> SessionOptions:
            return SessionOptions(
                mode="client",
                connect=(tcp_endpoint(port),),
                auth=UsrPwdAuth(user="twin_a", password=password),
            )

        with pytest.raises(SessionOpenError, match=r"zenoh.open failed"):
            TwinBridge(BridgeOptions(session=client("wrong")))
        with TwinBridge(BridgeOptions(session=client("correct-horse"), namespace=NS)) as twin:
            assert twin.connected_routers() == 1
            got: Collected[bytes] = Collected()
            router.session.declare_subscriber(f"{NS}/**", lambda s: got.add(s.payload.to_bytes()))
            assert wait_until(
                lambda: len(got) > 0,
                WAIT_S,
                action=lambda: twin.egress.publish_cdr("/drive/state", CDR_HEADER + b"auth"),
            )
            assert got.snapshot()[0] == CDR_HEADER + b"auth"
    finally:
        router.close()


# -- TLS --------------------------------------------------------------------------------
def make_test_pki(directory: pathlib.Path) -> dict[str, str]:
    """A throw-away CA and a server certificate for localhost/127.0.0.1 (openssl CLI)."""
    openssl = shutil.which("openssl")
    if openssl is None:
        pytest.skip("openssl not installed")
    d = directory
    (d / "ext.cnf").write_text(
        "subjectAltName=DNS:localhost,IP:127.0.0.1\nbasicConstraints=CA:FALSE\nextendedKeyUsage=serverAuth\n"
    )
    ec = ["-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:prime256v1", "-nodes"]
    steps = [
        ["req", "-x509", *ec, "-keyout", "ca.key", "-out", "ca.pem", "-days", "2", "-subj", "/CN=liftsim-test-ca"],
        ["req", *ec, "-keyout", "s.key", "-out", "s.csr", "-subj", "/CN=localhost"],
        [
            "x509",
            "-req",
            "-in",
            "s.csr",
            "-CA",
            "ca.pem",
            "-CAkey",
            "ca.key",
            "-CAcreateserial",
            "-out",
            "s.pem",
            "-days",
            "2",
            "-extfile",
            "ext.cnf",
        ],
    ]
    for args in steps:
        subprocess.run([openssl, *args], cwd=d, check=True, capture_output=True, timeout=30)
    return {name: str(d / name) for name in ("ca.pem", "s.pem", "s.key")}


def test_tls_link_on_loopback(tmp_path: pathlib.Path) -> None:
    pki = make_test_pki(tmp_path)
    port = free_tcp_port()
    endpoint = f"tls/localhost:{port}"
    router = TwinBridge(
        BridgeOptions(
            session=SessionOptions(
                mode="router",
                listen=(endpoint,),
                tls=TlsOptions(listen_certificate=pki["s.pem"], listen_private_key=pki["s.key"]),
            )
        )
    )
    try:
        with pytest.raises(SessionOpenError):  # without the CA the server is not trusted
            TwinBridge(BridgeOptions(session=SessionOptions(mode="client", connect=(endpoint,))))
        client = SessionOptions(mode="client", connect=(endpoint,), tls=TlsOptions(root_ca_certificate=pki["ca.pem"]))
        with TwinBridge(BridgeOptions(session=client, namespace=NS)) as twin:
            links = twin.session.info.links()
            assert links and all(link.dst.startswith("tls/127.0.0.1:") for link in links)
            got: Collected[bytes] = Collected()
            router.session.declare_subscriber(f"{NS}/**", lambda s: got.add(s.payload.to_bytes()))
            assert wait_until(
                lambda: len(got) > 0,
                WAIT_S,
                action=lambda: twin.egress.publish_cdr("/drive/state", CDR_HEADER + b"tls"),
            )
            assert got.snapshot()[0] == CDR_HEADER + b"tls"
    finally:
        router.close()
