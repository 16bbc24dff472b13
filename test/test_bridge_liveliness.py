"""zenoh-bridge-ros2dds liveliness token format (liveliness_mgt.rs) and the egress cache, no ROS."""

from __future__ import annotations

import json
import time

import pytest
import zenoh
import zenoh.ext

from liftsim_ros.bridge import BridgeOptions, SessionOptions, TwinBridge
from liftsim_ros.bridge.liveliness import RouteQos, parse_route_token, route_token
from liftsim_ros.bridge.loopback import free_tcp_port, tcp_endpoint, wait_until
from liftsim_ros.errors import ConfigError

NS = "buildings/a/lifts/1"


def test_token_format_is_the_ros2dds_bridges() -> None:
    qos = RouteQos("reliable", "transient_local", 1, type_hash="RIHS01_ab12")
    token = route_token("1f2e3d", "MP", f"{NS}/drive/plan", "trajectory_msgs/msg/JointTrajectory", qos)
    # "<keyless>:<reliability>:<durability>:<history>,<depth>[:<user_data>]", Cyclone enum values
    assert token == ("@/1f2e3d/@ros2_lv/MP/buildings§a§lifts§1§drive§plan/trajectory_msgs§msg§JointTrajectory/"
                     ":1:1:0,1:typehash=RIHS01_ab12;")  # fmt: skip
    back = parse_route_token(token)
    assert (back.zid, back.kind, back.key, back.type_name, back.qos) == (
        "1f2e3d", "MP", f"{NS}/drive/plan", "trajectory_msgs/msg/JointTrajectory", qos,
    )  # fmt: skip
    best = RouteQos("best_effort", "volatile", 5)
    assert best.chunk() == ":0:0:0,5"
    assert RouteQos.parse(":::") == RouteQos()  # the bridge leaves defaults empty
    assert RouteQos.parse("K:1::1,0").keyless is False
    zenoh.KeyExpr(token)  # a valid key expression
    with pytest.raises(ConfigError, match=r"qos\.durability"):
        RouteQos(durability="latched")
    with pytest.raises(ValueError):
        parse_route_token(f"{NS}/drive/plan")


def _raw(port: int) -> zenoh.Session:
    c = zenoh.Config()
    c.insert_json5("mode", '"peer"')
    c.insert_json5("listen/endpoints", "[]")
    c.insert_json5("connect/endpoints", json.dumps([tcp_endpoint(port)]))
    c.insert_json5("scouting/multicast/enabled", "false")
    return zenoh.open(c)


def test_latched_topic_served_to_a_late_get_and_an_advanced_subscriber() -> None:
    port = free_tcp_port()
    opts = BridgeOptions(session=SessionOptions(mode="peer", listen=(tcp_endpoint(port),)), namespace=NS)
    with TwinBridge(opts) as bridge:
        key = bridge.egress.declare_latched("/drive/plan", depth=2)
        for k in range(3):
            assert bridge.egress.publish_cdr("/drive/plan", b"\x00\x01\x00\x00" + bytes([k]) * 8)
        bridge.liveliness.announce("MP", key, "trajectory_msgs/msg/JointTrajectory",
                                   RouteQos(durability="transient_local", depth=2))  # fmt: skip
        assert bridge.egress.publish_json("/drive/plan", {"k": 2})
        late = _raw(port)  # joins after every sample was published
        try:
            assert wait_until(lambda: len(late.info.peers_zid()) >= 1, 10.0)
            got: list[bytes] = []

            def fetch() -> None:
                replies = late.get(key, timeout=2.0, consolidation=zenoh.ConsolidationMode.NONE)
                got[:] = [r.ok.payload.to_bytes() for r in replies if r.ok is not None]

            assert wait_until(lambda: len(got) == 2, 10.0, 0.2, fetch)
            assert [g[4] for g in got] == [1, 2]  # the last `depth` samples, in order
            latest = [r.ok.payload.to_bytes() for r in late.get(key, timeout=2.0) if r.ok is not None]
            assert [x[4] for x in latest] == [2]  # a default get() consolidates to the newest
            history: list[bytes] = []
            sub = zenoh.ext.declare_advanced_subscriber(
                late, key, lambda s: history.append(s.payload.to_bytes()),
                history=zenoh.ext.HistoryConfig(detect_late_publishers=True),
            )  # fmt: skip
            assert wait_until(lambda: len(history) >= 2, 10.0)
            assert [h[4] for h in history[:2]] == [1, 2]
            sub.undeclare()
            sub_key = bridge.liveliness.announce("MS", f"{NS}/drive/command", "std_msgs/msg/Float64", RouteQos())
            tokens: list[str] = []

            def lv() -> None:
                tokens[:] = [str(r.ok.key_expr) for r in late.liveliness().get("@/*/@ros2_lv/**", timeout=2.0) if r.ok]

            assert wait_until(lambda: sub_key in tokens, 10.0, 0.2, lv), tokens
            routes = {parse_route_token(t).kind: parse_route_token(t) for t in tokens if "/M" in t}
            assert routes["MP"].key == key and routes["MP"].qos.durability == "transient_local"
            assert (routes["MS"].key, routes["MS"].type_name) == (f"{NS}/drive/command", "std_msgs/msg/Float64")
            assert f"@/{bridge.session.zid()}/@ros2_lv" in tokens
            bridge.liveliness.close()  # undeclared tokens disappear for the late joiner too
            assert wait_until(lambda: not tokens, 10.0, 0.2, lv), tokens
            assert bridge.egress.json_key_for("/drive/plan") == f"json/{key}"
            assert not key.endswith("/json")
        finally:
            late.close()
        time.sleep(0.05)
