"""The zenoh_bridge node: real rclpy graphs on isolated domains, real Zenoh sessions on 127.0.0.1.

Every Zenoh session listens on or connects to a loopback port chosen here; scouting is off.
Waits are bounded polls (a publish repeated until it is seen); nothing asserts on timing.

- egress: a ROS message on /twin/car/imu reaches a plain zenoh subscriber byte for byte
  under ``<ns>/twin/car/imu`` (and as JSON under ``json/<ns>/...``);
- zenoh-bridge-ros2dds interop: a plain session joining late finds the bridge's liveliness
  tokens and gets the latched /twin/forecast and /drive/plan with ``get()``;
- ingress: gateway JSON samples of a 0.3 Hz sway (50 Hz sample stamps, sent up to 0.1 s
  before their stamps) drive building_sway (source: live); its displacement, on the integrator's
  grid, equals its resampler + integrator run offline on the same samples; malformed, NaN,
  oversized, future-stamped and out-of-bounds samples are counted per reason on /diagnostics,
  never reach ROS, and the bridge keeps going;
- fleet: two twins (own ROS domains, params from config/fleet/) as clients of a router
  opened from config/fleet/zenohd.json5; each twin's data only under its keys; the router
  restarts on the same port and the same nodes resume.
"""

from __future__ import annotations

import json
import math
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
import zenoh
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.serialization import serialize_message
from ros_fixtures import Probe, domain_id

from liftsim_ros.bridge.accel import ImuSample, accel_to_json
from liftsim_ros.bridge.loopback import free_tcp_port, tcp_endpoint, wait_until
from liftsim_ros.errors import ConfigError
from liftsim_ros.io import cdr
from liftsim_ros.io import messages as m
from liftsim_ros.monitors.sway_estimate import AccelToDisplacement, Resampler
from liftsim_ros.nodes import ros_env
from liftsim_ros.nodes import zenoh_bridge as zb
from liftsim_ros.nodes.graph import Graph, make_node

CONFIG = Path(__file__).resolve().parent.parent / "config"
NS = "buildings/a/lifts/1"
STATUS = "liftsim/zenoh_bridge"
WAIT_S = 10.0
T_NS = 20_000_000  # building_sway's integrator grid (sensor_rate_hz 50 Hz), ns


def domain(k: int) -> int:
    """Distinct isolated domains for the graphs of this module."""
    return 100 + (domain_id(__name__) - 100 + k) % 100


class Keys:
    """Thread-safe record of (key, payload, encoding) a zenoh subscriber received."""

    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.items: list[tuple[str, bytes, str]] = []

    def __call__(self, s: zenoh.Sample) -> None:
        with self.lock:
            self.items.append((str(s.key_expr), s.payload.to_bytes(), str(s.encoding)))

    def get(self, key: str | None = None) -> list[bytes]:
        with self.lock:
            return [p for k, p, _ in self.items if key is None or k == key]

    def keys(self) -> set[str]:
        with self.lock:
            return {k for k, _, _ in self.items}


def raw_session(mode: str, connect_port: int) -> zenoh.Session:
    """A plain zenoh session built by hand (independent of the library), one explicit connection."""
    config = zenoh.Config()
    config.insert_json5("mode", json.dumps(mode))
    config.insert_json5("listen/endpoints", "[]")
    config.insert_json5("connect/endpoints", json.dumps([tcp_endpoint(connect_port)]))
    config.insert_json5("scouting/multicast/enabled", "false")
    config.insert_json5("scouting/gossip/enabled", "false")
    config.insert_json5("connect/retry", '{"period_init_ms": 50, "period_max_ms": 200}')
    return zenoh.open(config)


def statuses(probe: Probe) -> list[Any]:
    return probe.statuses(STATUS)


def stamps_of(msgs: list[Any]) -> set[int]:
    return {m.time_to_ns(x.header.stamp) for x in msgs}


def values(st: Any) -> dict[str, str]:
    return m.diagnostic_values(st)


class Talker(Node):
    """Publishes one fixed message on a topic with the contract's QoS."""

    def __init__(self, context: Any, topic: str, msg: Any, name: str = "talker"):
        super().__init__(name, context=context)
        self.msg = msg
        self.pub = self.create_publisher(type(msg), topic, ros_env.topic_qos(topic))

    def send(self) -> None:
        self.pub.publish(self.msg)


# -- egress -----------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def peer_graph() -> Iterator[tuple[Graph, Probe, zenoh.Session]]:
    """A bridge (peer, listening on a test port) + building_sway (live) + a probe, and a raw peer."""
    port = free_tcp_port()
    params: dict[str, dict[str, Any]] = {
        "building_sway": {"source": "live"},
        "zenoh_bridge": {"namespace": NS, "listen": [tcp_endpoint(port)], "egress_json_topics": ["/twin/car/imu"],
                         "json_rate_hz": 50.0, "accel_max_json_bytes": 512},
    }  # fmt: skip
    with Graph(("building_sway", "zenoh_bridge"), params=params, domain_id=domain(0)) as g:
        probe = Probe(g.context, ["/building/sway/accel", "/building/sway/displacement", "/diagnostics"])
        g.add_node(probe)
        raw = raw_session("peer", port)
        try:
            assert wait_until(lambda: len(raw.info.peers_zid()) == 1, WAIT_S)
            yield g, probe, raw
        finally:
            raw.close()


def test_egress_cdr_byte_identical_under_namespace(peer_graph: tuple[Graph, Probe, zenoh.Session]) -> None:
    g, _, raw = peer_graph
    seen = Keys()
    raw.declare_subscriber("**", seen)
    msg = m.car_imu_msg(1_718_000_000_123_456_789, (0.031, -0.012, 0.25))
    talker = g.add_node(Talker(g.context, "/twin/car/imu", msg))
    assert isinstance(talker, Talker)
    key = f"{NS}/twin/car/imu"
    jkey = f"json/{key}"
    assert wait_until(lambda: bool(seen.get(key)) and bool(seen.get(jkey)), WAIT_S, 0.05, talker.send)
    sent = serialize_message(msg)
    assert all(p == sent for p in seen.get(key))  # byte for byte
    with seen.lock:
        assert all(e.startswith("application/cdr") for k, _, e in seen.items if k == key)
    as_json = json.loads(seen.get(jkey)[0])
    assert as_json["header"]["frame_id"] == "car" and as_json["header"]["stamp"]["nanosec"] == 123_456_789
    assert as_json["linear_acceleration"] == {"x": 0.031, "y": -0.012, "z": 0.25 + m.GRAVITY_M_S2}
    assert as_json["orientation_covariance"][0] == -1.0
    # the bridge's own /diagnostics goes out too; every key lies under the namespace
    assert wait_until(lambda: f"{NS}/diagnostics" in seen.keys(), WAIT_S)
    assert all(k.startswith((NS + "/", f"json/{NS}/")) for k in seen.keys())


# -- zenoh-bridge-ros2dds interop --------------------------------------------------------------
def test_late_joiner_discovers_tokens_and_gets_latched_topics(peer_graph: tuple[Graph, Probe, zenoh.Session]) -> None:
    """A plain session that joins after the plan and forecast were published finds the
    bridge's ros2dds liveliness tokens and receives both latched samples with get()."""
    from liftsim_ros.bridge.liveliness import parse_route_token
    from liftsim_ros.io.schemas import type_description_hash

    g, _, _ = peer_graph
    plan = m.drive_state_msg(1_700_000_000_000_000_000, (20.0, 1.0, 0.0, 0.0))
    forecast = m.forecast_msg(1_700_000_000_000_000_000, np.full((2, 4), 0.4), np.full((2, 4), 12.5),
                              np.full((2, 4), 84.0))  # fmt: skip
    for topic, msg in (("/drive/plan", plan), ("/twin/forecast", forecast)):
        talker = g.add_node(Talker(g.context, topic, msg, name=f"late_{topic.replace('/', '_')}"))
        assert isinstance(talker, Talker)
        assert g.wait_for(lambda t=talker: t.pub.get_subscription_count() >= 1, WAIT_S)
        talker.send()  # once: only the cache can give it to someone who joins later
    bridge = g["zenoh_bridge"]
    assert isinstance(bridge, zb.ZenohBridgeNode)
    port = int(bridge.options.session.listen[0].rsplit(":", 1)[1])  # type: ignore[index]
    time.sleep(0.5)  # the single samples reach the bridge before the late session exists
    late = raw_session("peer", port)
    try:
        assert wait_until(lambda: len(late.info.peers_zid()) >= 1, WAIT_S)
        got: dict[str, bytes] = {}

        def fetch() -> None:
            for topic in ("/drive/plan", "/twin/forecast"):
                for reply in late.get(f"{NS}{topic}", timeout=2.0):
                    if reply.ok is not None:
                        got[topic] = reply.ok.payload.to_bytes()

        assert wait_until(lambda: len(got) == 2, WAIT_S, 0.2, fetch)
        # the bytes off the wire (the exact CDR size; rclpy's serialize_message pads empty float64 sequences)
        assert got == {"/drive/plan": cdr.serialize(plan), "/twin/forecast": cdr.serialize(forecast)}
        tokens: list[str] = []

        def lv() -> None:
            tokens[:] = [str(r.ok.key_expr) for r in late.liveliness().get("@/*/@ros2_lv/**", timeout=2.0) if r.ok]

        assert wait_until(lambda: any("@ros2_lv/MP/" in t for t in tokens), WAIT_S, 0.2, lv)
        routes = {r.key: r for r in map(parse_route_token, [t for t in tokens if "/MP/" in t or "/MS/" in t])}
        zid = str(bridge.bridge.session.zid())  # type: ignore[union-attr]
        own = late.liveliness().get(f"@/{zid}/@ros2_lv", timeout=2.0)
        assert f"@/{zid}/@ros2_lv" in [str(r.ok.key_expr) for r in own if r.ok]
        fc = routes[f"{NS}/twin/forecast"]
        assert (fc.zid, fc.kind, fc.type_name) == (zid, "MP", "sensor_msgs/msg/JointState")
        assert (fc.qos.reliability, fc.qos.durability, fc.qos.depth) == ("reliable", "transient_local", 1)
        assert fc.qos.type_hash == type_description_hash("sensor_msgs/msg/JointState")
        imu = routes[f"{NS}/twin/car/imu"]
        assert (imu.type_name, imu.qos.durability, imu.qos.depth) == ("sensor_msgs/msg/Imu", "volatile", 50)
        assert set(routes) >= {f"{NS}{t}" for t in zb.TWIN_TOPICS}
    finally:
        late.close()


# -- ingress ----------------------------------------------------------------------------------
def test_accel_ingress_drives_live_building_sway(peer_graph: tuple[Graph, Probe, zenoh.Session]) -> None:
    g, probe, raw = peer_graph
    bridge = g["zenoh_bridge"]
    assert isinstance(bridge, zb.ZenohBridgeNode)
    # building_sway and the probe subscribe to /building/sway/accel
    assert g.wait_for(lambda: bridge.pub_accel.get_subscription_count() >= 2, WAIT_S)
    pub = raw.declare_publisher(f"{NS}/sensors/accel/roof", encoding=zenoh.Encoding.APPLICATION_JSON)
    assert wait_until(lambda: pub.matching_status.matching, WAIT_S)  # type: ignore[attr-defined]  # stub says bool

    # 0.3 Hz sway of 0.2 m in-plane / 0.1 m out-of-plane: 5 s of samples at 50 Hz, stamped from now and
    # sent up to 0.1 s before their stamps (ingress and building_sway reject stamps more than 0.25 s ahead)
    w = 2 * math.pi * 0.3
    t0_ns, n = time.time_ns(), 250
    samples = [ImuSample(t0_ns + i * 20_000_000, "roof_accel",
                         (0.2 * w * w * math.sin(w * i * 0.02), 0.1 * w * w * math.cos(w * i * 0.02), 9.81), i)
               for i in range(n)]  # fmt: skip
    for s in samples:
        while time.time_ns() < s.stamp_ns - 100_000_000:
            time.sleep(0.002)
        pub.put(accel_to_json(s))
    stamps = [s.stamp_ns for s in samples]

    def displacements() -> list[tuple[int, tuple[float, float]]]:
        return [d for d in map(m.sway_displacement_from_msg, probe.get("/building/sway/displacement"))
                if d[0] >= t0_ns]  # fmt: skip

    # building_sway puts every input on its integrator's grid (Resampler at sensor_rate_hz = 50 Hz, period T)
    # and stamps each displacement with its grid time g = k*T: g is emitted once its box [g - T, g] lies
    # within the samples' span (the dense path waits for the first sample at or after g), so the stamps
    # are exactly the multiples of T in [t0 + T, t_last]: n - 1 of them if t0 is on the grid, else n - 2
    grid = list(range(-(-(t0_ns + T_NS) // T_NS) * T_NS, stamps[-1] + 1, T_NS))
    assert len(grid) == n - 1 - (t0_ns % T_NS != 0)
    assert g.wait_for(lambda: len(displacements()) >= len(grid), WAIT_S), (len(displacements()), bridge.report())
    got = displacements()
    assert [t for t, _ in got] == grid
    # building_sway's pipeline (defaults) run offline on the same samples
    resampler, oracle = Resampler(50.0), AccelToDisplacement(50.0, 0.05)
    want = [(gt, oracle.update(gt, ax, ay)) for s in samples
            for gt, ax, ay in resampler.push(s.stamp_ns, s.accel_m_s2[0], s.accel_m_s2[1])]  # fmt: skip
    assert [t for t, _ in want] == grid
    for (_, d), (_, w_d) in zip(got, want, strict=True):
        assert d == pytest.approx(w_d, abs=1e-12)
    peak = max(abs(d[0]) for _, d in got[-100:])
    assert 0.05 < peak < 0.4  # the sway, after the start-up transient (the filter leads and settles slowly)

    imus = [x for x in probe.get("/building/sway/accel") if m.time_to_ns(x.header.stamp) >= t0_ns]
    first = imus[0]
    assert m.time_to_ns(first.header.stamp) == t0_ns and first.header.frame_id == "roof_accel"
    assert first.linear_acceleration.y == samples[0].accel_m_s2[1] and first.linear_acceleration.z == 9.81
    assert first.orientation_covariance[0] == -1.0 and first.angular_velocity_covariance[0] == -1.0


def test_bad_samples_are_counted_and_the_bridge_keeps_going(peer_graph: tuple[Graph, Probe, zenoh.Session]) -> None:
    g, probe, raw = peer_graph
    key = f"{NS}/sensors/accel/roof"
    # after the previous test's stamps (at most 0.1 s ahead when sent), within the 0.25 s tolerance
    stamp = time.time_ns() + 150_000_000
    nan = b'{"stamp_ns": %d, "frame_id": "roof_accel", "accel_m_s2": [NaN, 0.0, 9.81], "seq": 1}' % stamp
    oversized = accel_to_json(ImuSample(stamp, "roof_accel", (0.0, 0.0, 9.81), 1)) + b" " * 600
    future = ImuSample(time.time_ns() + 5_000_000_000, "roof_accel", (0.01, 0.0, 9.81), 1)  # 5 s > 0.25 s ahead
    absurd = accel_to_json(ImuSample(stamp, "roof_accel", (1e3, 0.0, 9.81), 1))  # |a| > accel.max_abs 50 m/s²
    before = len(statuses(probe))
    for bad in (b'{"stamp_ns": 1, "frame_id": ', nan, oversized, accel_to_json(future), absurd):
        raw.put(key, bad)
    want = {
        "ingress_rejected_malformed_json": "1",
        "ingress_rejected_non_finite": "1",
        "ingress_rejected_oversized": "1",
        "ingress_rejected_future": "1",
        "ingress_rejected_out_of_bounds": "1",
        "ingress_rejected_total": "5",
    }

    def warned() -> bool:
        return any(m.level_of(s) == m.WARN and values(s).items() >= want.items() for s in statuses(probe)[before:])

    assert g.wait_for(warned, WAIT_S), [values(s) for s in statuses(probe)[-2:]]
    # still bridging: good samples reach ROS and building_sway. After the previous test building_sway
    # went stale and rejects the first one after the pause as a gap (its stream restarts there); the
    # resampler then emits the first grid time whose box [g - T, g] starts at or after good[1]'s stamp
    # once a sample at or after it has arrived (good[3] at the latest)
    good = [ImuSample(stamp + i * T_NS, "roof_accel", (0.01, 0.0, 9.81), 2 + i) for i in range(4)]
    for s in good:
        raw.put(key, accel_to_json(s))
    first_grid = -(-(good[1].stamp_ns + T_NS) // T_NS) * T_NS
    assert first_grid <= good[3].stamp_ns
    assert g.wait_for(lambda: {s.stamp_ns for s in good} <= stamps_of(probe.get("/building/sway/accel")), WAIT_S)
    assert g.wait_for(lambda: first_grid in stamps_of(probe.get("/building/sway/displacement")), WAIT_S)
    # the rejected samples never reached ROS: building_sway saw no future stamp and no absurd value
    assert not {future.stamp_ns} & stamps_of(probe.get("/building/sway/accel"))
    sway = probe.statuses("liftsim/building_sway")
    assert sway and values(sway[-1]).items() >= {"rejected_future": "0", "rejected_magnitude": "0"}.items()
    # and the level returns to OK once no new rejection arrives
    assert g.wait_for(lambda: m.level_of(statuses(probe)[-1]) == m.OK, WAIT_S)


# -- configuration errors ---------------------------------------------------------------------
@pytest.mark.parametrize(
    ("params", "match"),
    [
        ({"mode": "bogus"}, "session.mode"),
        ({"mode": "client", "connect": ["tcp/10.0.0.1:7447"]}, "loopback"),
        ({"egress_topics": ["/not/in/contract"]}, "topic=pkg/msg/Type"),
        ({"ingress_cdr": ["{ns}/x=/drive/command=std_msgs/msg/Nope"]}, "importable ROS message type"),
        ({"egress_rates": ["**=fast"]}, "egress_rates"),
        ({"auth_user": "u", "auth_password_file": "/nonexistent/pw"}, "auth_password_file"),
    ],
)
def test_bad_parameters_are_clear_config_errors(params: dict[str, Any], match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        Graph(("zenoh_bridge",), params={"zenoh_bridge": params}, domain_id=domain(1)).start()


def test_main_reports_a_config_error_and_exits(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("ROS_DOMAIN_ID", str(domain(1)))
    with pytest.raises(SystemExit, match=r"zenoh_bridge: configuration error: session.mode = 'bogus'"):
        zb.main(["--ros-args", "-p", "mode:=bogus"])


def test_shipped_params_file_builds_valid_options() -> None:
    params = yaml.safe_load((CONFIG / "zenoh_bridge.yaml").read_text())["zenoh_bridge"]["ros__parameters"]
    assert set(params) == set(zb.DEFAULTS)
    opts = zb.bridge_options({k: [x for x in v if x] if isinstance(v, list) else v for k, v in params.items()})
    assert opts.namespace == "buildings/site/lifts/car"
    assert opts.egress.allow == ("buildings/site/lifts/car/**",)


# -- fleet --------------------------------------------------------------------------------------
def open_router(port: int) -> zenoh.Session:
    """The fleet router from config/fleet/zenohd.json5 on a test port (retried while the port is released)."""
    result: list[zenoh.Session] = []

    def attempt() -> None:
        config = zenoh.Config.from_file(str(CONFIG / "fleet" / "zenohd.json5"))
        config.insert_json5("listen/endpoints", json.dumps([tcp_endpoint(port)]))
        try:
            result.append(zenoh.open(config))
        except zenoh.ZError:
            pass

    assert wait_until(lambda: bool(result), WAIT_S, poll_s=0.05, action=attempt)
    return result[0]


class Twin:
    """One twin's ROS graph: the bridge node from its fleet params file, a talker, a probe."""

    def __init__(self, site: str, port: int, k: int):
        self.site = site
        self.ns = f"buildings/{site}/lifts/1"
        self.graph = Graph((), domain_id=domain(k)).start()
        ctx = self.graph.context
        overrides = [Parameter("connect", value=[tcp_endpoint(port)]), Parameter("retry_period_init_ms", value=50),
                     Parameter("retry_period_max_ms", value=200), Parameter("open_retry_s", value=0.2)]  # fmt: skip
        node = make_node("zenoh_bridge", context=ctx, namespace=f"/site_{site}/lift_1",
                         cli_args=["--ros-args", "--params-file", str(CONFIG / "fleet" / f"twin_{site}.yaml")],
                         parameter_overrides=overrides)  # fmt: skip
        assert isinstance(node, zb.ZenohBridgeNode)
        self.bridge = node
        self.graph.add_node(node)
        self.msg = m.car_imu_msg(1_718_000_000_000_000_000, (0.1 if site == "a" else -0.2, 0.0, 0.0))
        self.talker = Talker(ctx, "/twin/car/imu", self.msg)
        self.graph.add_node(self.talker)
        self.probe = Probe(ctx, ["/building/sway/accel", "/diagnostics"])
        self.graph.add_node(self.probe)

    def accel_stamps(self) -> set[int]:
        return {m.time_to_ns(x.header.stamp) for x in self.probe.get("/building/sway/accel")}

    def close(self) -> None:
        self.graph.shutdown()


@pytest.fixture
def fleet() -> Iterator[tuple[int, list[zenoh.Session], Twin, Twin, zenoh.Session]]:
    port = free_tcp_port()
    router = [open_router(port)]
    a, b = Twin("a", port, 2), Twin("b", port, 3)
    observer = raw_session("client", port)
    try:
        yield port, router, a, b, observer
    finally:
        observer.close()
        b.close()
        a.close()
        router[0].close()


def accel_json(stamp_ns: int, seq: int) -> bytes:
    return accel_to_json(ImuSample(stamp_ns, "roof_accel", (0.01, 0.0, 9.81), seq))


def test_fleet_isolation_and_router_restart(fleet: tuple[int, list[zenoh.Session], Twin, Twin, zenoh.Session]) -> None:
    port, router, a, b, observer = fleet
    assert a.bridge.options.namespace == a.ns and b.bridge.options.namespace == b.ns  # from the params files
    seen = Keys()
    observer.declare_subscriber("**", seen)
    imu_a, imu_b = f"{a.ns}/twin/car/imu", f"{b.ns}/twin/car/imu"

    def both_send() -> None:
        a.talker.send()
        b.talker.send()

    assert wait_until(lambda: bool(seen.get(imu_a)) and bool(seen.get(imu_b)), WAIT_S, 0.05, both_send)
    bytes_a, bytes_b = serialize_message(a.msg), serialize_message(b.msg)
    assert set(seen.get(imu_a)) == {bytes_a} and set(seen.get(imu_b)) == {bytes_b}
    with seen.lock:
        for k, p, _ in seen.items:  # each twin's data under its own keys, nowhere else
            assert k.startswith((a.ns + "/", b.ns + "/")), k
            assert p != bytes_a or k.startswith(a.ns + "/")
            assert p != bytes_b or k.startswith(b.ns + "/")

    # ingress: building a's gateway reaches twin a only, and b's twin b only
    t_ns = time.time_ns()
    assert wait_until(lambda: t_ns in a.accel_stamps(), WAIT_S, 0.05,
                      lambda: observer.put("buildings/a/sensors/accel/roof", accel_json(t_ns, 0)))  # fmt: skip
    assert wait_until(lambda: t_ns + 1 in b.accel_stamps(), WAIT_S, 0.05,
                      lambda: observer.put("buildings/b/sensors/accel/roof", accel_json(t_ns + 1, 0)))  # fmt: skip
    assert t_ns + 1 not in a.accel_stamps() and t_ns not in b.accel_stamps()

    # the router goes away: the client bridge reports ERROR ...
    router[0].close()
    n_before = len(a.probe.statuses(STATUS))

    def error_reported() -> bool:
        return any(m.level_of(s) == m.ERROR and values(s).get("routers") == "0"
                   for s in a.probe.statuses(STATUS)[n_before:])  # fmt: skip

    assert wait_until(error_reported, WAIT_S)
    # ... and comes back on the same port: the same nodes resume in both directions
    router[0] = open_router(port)
    n_seen = len(seen.get(imu_a))
    assert wait_until(lambda: len(seen.get(imu_a)) > n_seen, WAIT_S, 0.05, a.talker.send), a.bridge.report()
    t2_ns = time.time_ns()
    assert wait_until(lambda: t2_ns in a.accel_stamps(), WAIT_S, 0.05,
                      lambda: observer.put("buildings/a/sensors/accel/roof", accel_json(t2_ns, 1)))  # fmt: skip
    assert a.bridge.open_attempts == 1  # never reconfigured nor reopened
    n_now = len(a.probe.statuses(STATUS))
    assert wait_until(lambda: any(values(s).get("routers") == "1" and m.level_of(s) != m.ERROR
                                  for s in a.probe.statuses(STATUS)[n_now:]), WAIT_S)  # fmt: skip


def test_client_started_before_its_router_reports_error_then_connects() -> None:
    port = free_tcp_port()
    twin = Twin("a", port, 4)
    try:
        assert wait_until(lambda: twin.bridge.open_attempts >= 2, WAIT_S)  # zenoh.open keeps failing
        assert wait_until(lambda: any(m.level_of(s) == m.ERROR and "not open" in s.message
                                      for s in twin.probe.statuses(STATUS)), WAIT_S)  # fmt: skip
        router = open_router(port)
        try:
            assert wait_until(lambda: twin.bridge.bridge is not None, WAIT_S)
            assert wait_until(lambda: any(values(s).get("routers") == "1" for s in twin.probe.statuses(STATUS)),
                              WAIT_S)  # fmt: skip
        finally:
            router.close()
    finally:
        twin.close()


def test_usrpwd_from_a_password_file(tmp_path: Path) -> None:
    (tmp_path / "users.txt").write_text("twin_a:correct-horse\n")
    (tmp_path / "good.pw").write_text("correct-horse\n")
    (tmp_path / "bad.pw").write_text("wrong\n")
    port = free_tcp_port()
    config = zenoh.Config.from_file(str(CONFIG / "fleet" / "zenohd.json5"))
    config.insert_json5("listen/endpoints", json.dumps([tcp_endpoint(port)]))
    config.insert_json5("transport/auth/usrpwd/dictionary_file", json.dumps(str(tmp_path / "users.txt")))
    router = zenoh.open(config)
    try:
        for pw, opens in (("bad.pw", False), ("good.pw", True)):
            params = {"mode": "client", "connect": [tcp_endpoint(port)], "auth_user": "twin_a",
                      "auth_password_file": str(tmp_path / pw), "open_retry_s": 0.1}  # fmt: skip
            with Graph(("zenoh_bridge",), params={"zenoh_bridge": params}, domain_id=domain(5)) as g:
                node = g["zenoh_bridge"]
                assert isinstance(node, zb.ZenohBridgeNode)

                def connected(n: zb.ZenohBridgeNode = node) -> bool:
                    return n.bridge is not None and n.report()[0] == m.OK

                def retried(n: zb.ZenohBridgeNode = node) -> bool:
                    return n.open_attempts >= 3

                if opens:
                    assert g.wait_for(connected, WAIT_S)
                else:
                    assert g.wait_for(retried, WAIT_S)
                    assert node.bridge is None and "zenoh.open failed" in node.report()[1]
                    assert "wrong" not in node.report()[1] and "correct-horse" not in node.report()[1]
    finally:
        router.close()
