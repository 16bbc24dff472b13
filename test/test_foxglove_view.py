"""The live Foxglove view: a WebSocket client sees every channel advertised with its ros2msg
schema and decodes subscribed messages strictly (rosbags, from the advertised schema); the
shipped layout names only contract topics and fields; the RViz config only contract topics."""

from __future__ import annotations

import asyncio
import json
import os
import re
import struct
import sys
import time
from pathlib import Path
from typing import Any

os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"

import numpy as np
import pytest
import websockets
import yaml
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from liftsim_ros import contract
from liftsim_ros.foxglove_view import LAYOUT_PATH, build_layout
from liftsim_ros.physics.config import default_case_path, load_lift_case

REPO = Path(__file__).resolve().parent.parent
SUBPROTOCOL = "foxglove.sdk.v1"  # what foxglove-sdk 0.30 speaks (the ws-protocol's successor name)


async def _client(port: int, subscribe: list[str], publish: Any, want: int, timeout_s: float = 10.0) -> Any:
    """Connect, collect the advertisements, subscribe to ``subscribe``, call ``publish()``, and
    return (channels by topic, [(topic, log_time_ns, payload)]) once ``want`` messages arrived."""
    async with websockets.connect(f"ws://127.0.0.1:{port}", subprotocols=[SUBPROTOCOL]) as ws:
        channels: dict[str, dict[str, Any]] = {}
        info = json.loads(await asyncio.wait_for(ws.recv(), timeout_s))
        assert info["op"] == "serverInfo"
        while not {t.name for t in contract.TF_TOPICS} <= set(channels):
            msg = json.loads(await asyncio.wait_for(ws.recv(), timeout_s))
            if msg["op"] == "advertise":
                channels.update({c["topic"]: c for c in msg["channels"]})
        by_id = {}
        subs = []
        for k, topic in enumerate(subscribe):
            subs.append({"id": 100 + k, "channelId": channels[topic]["id"]})
            by_id[100 + k] = topic
        await ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
        await asyncio.sleep(0.3)
        publish()
        got = []
        deadline = time.monotonic() + timeout_s
        while len(got) < want and time.monotonic() < deadline:
            try:
                frame = await asyncio.wait_for(ws.recv(), max(0.1, deadline - time.monotonic()))
            except TimeoutError:
                break
            if isinstance(frame, bytes) and frame[0] == 0x01:  # opcode: message data
                sub, log_time = struct.unpack_from("<IQ", frame, 1)
                got.append((by_id[sub], log_time, frame[13:]))
        return channels, got


def _typestore(channels: dict[str, dict[str, Any]]) -> Any:
    store = get_typestore(Stores.EMPTY)
    for ch in channels.values():
        store.register(get_types_from_msg(ch["schema"], ch["schemaName"]))
    return store


def test_node_serves_contract_topics_and_a_client_decodes_them() -> None:
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.parameter import Parameter

    from liftsim_ros.io import messages as m
    from liftsim_ros.nodes import ros_env
    from liftsim_ros.nodes.foxglove_view import FoxgloveViewNode

    ctx = Context()
    rclpy.init(context=ctx, domain_id=100 + (os.getpid() + 33) % 100)
    executor = SingleThreadedExecutor(context=ctx)
    view = FoxgloveViewNode(context=ctx, parameter_overrides=[Parameter("port", Parameter.Type.INTEGER, 0)])
    pub_node = Node("fox_probe", context=ctx)
    executor.add_node(view)
    executor.add_node(pub_node)
    topics = ("/twin/rope/envelope", "/drive/plan", "/drive/state", "/building/sway/state")
    pubs = {t: pub_node.create_publisher(ros_env.msg_type(t), t, ros_env.topic_qos(t)) for t in topics}
    import threading

    stop = threading.Event()
    spin = threading.Thread(target=lambda: [executor.spin_once(0.02) for _ in iter(stop.is_set, True)], daemon=True)
    spin.start()
    env = m.envelope_msg(2_000_000_000, np.full((2, 4), 0.25), np.full((2, 4), 84.0), np.full((2, 4), 0.5),
                         np.arange(4.0))  # fmt: skip
    plan = m.drive_state_msg(1_000_000_000, (0.0, 0.0, 0.0, 0.0))
    pubs["/drive/plan"].publish(plan)  # latched: before the client connects

    def publish() -> None:
        pubs["/building/sway/state"].publish(m.sway_state_msg(2_000_000_000, np.array([[0.3, 0, 0], [-0.1, 0, 0]])))
        time.sleep(0.05)
        pubs["/twin/rope/envelope"].publish(env)
        pubs["/drive/state"].publish(m.drive_state_msg(2_000_000_000, (84.0, 4.0, 0.0, 0.0)))

    try:
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline and any(p.get_subscription_count() < 1 for p in pubs.values()):
            time.sleep(0.05)
        while time.monotonic() < deadline + 10 and "/drive/plan" not in view.view.latched_topics:
            time.sleep(0.05)  # the transient-local plan reaches the view before the client connects
        channels, got = asyncio.run(
            _client(view.view.port, ["/twin/rope/envelope", "/drive/plan", "/tf", "/tf_static"], publish, want=4)
        )
    finally:
        stop.set()
        spin.join(5)
        executor.shutdown()
        view.destroy_node()
        pub_node.destroy_node()
        rclpy.shutdown(context=ctx)
    # every contract topic (but /clock) and the TF topics are advertised, CDR with ros2msg schemas
    expected = {t.name for t in contract.TOPICS if t.name != "/clock"} | {t.name for t in contract.TF_TOPICS}
    assert set(channels) == expected
    for t in [*contract.TOPICS, *contract.TF_TOPICS]:
        if t.name in channels:
            ch = channels[t.name]
            assert (ch["encoding"], ch["schemaEncoding"], ch["schemaName"]) == ("cdr", "ros2msg", t.type)
    store = _typestore(channels)
    decoded = {topic: store.deserialize_cdr(payload, channels[topic]["schemaName"]) for topic, _, payload in got}
    assert set(decoded) == {"/twin/rope/envelope", "/drive/plan", "/tf", "/tf_static"}, [g[0] for g in got]
    e = decoded["/twin/rope/envelope"]
    assert list(e.name) == list(env.name) and list(e.position) == list(env.position)
    assert decoded["/drive/plan"].header.stamp.sec == 1  # the latched plan, resent on subscribe
    car, _, machine_room = decoded["/tf"].transforms
    assert (car.child_frame_id, car.transform.translation.z) == ("car", 84.0)
    assert (machine_room.child_frame_id, machine_room.transform.translation.x) == ("machine_room", 0.3)
    assert decoded["/tf_static"].transforms[0].child_frame_id == "hoistway"


def test_a_taken_port_is_a_clear_error() -> None:
    from liftsim_ros.errors import ConfigError
    from liftsim_ros.foxglove_view import FoxgloveView

    first = FoxgloveView(None, port=0)
    try:
        with pytest.raises(ConfigError, match=f"127.0.0.1:{first.port}.*free TCP address"):
            FoxgloveView(None, port=first.port)
    finally:
        first.close()


# -- the layout -------------------------------------------------------------------------------


def _paths(node: Any) -> list[tuple[str, str]]:
    """(key, value) of every message path in a layout: plot paths, topic paths, 3D topics."""
    out: list[tuple[str, str]] = []
    if isinstance(node, dict):
        for k, v in node.items():
            if k in ("value", "topicPath", "topicToRender") and isinstance(v, str) and v:
                out.append((k, v))
            elif k == "topics" and isinstance(v, dict):
                out.extend(("topics", t) for t in v)
            else:
                out.extend(_paths(v))
    elif isinstance(node, list):
        for v in node:
            out.extend(_paths(v))
    return out


def _topic_of(path: str) -> contract.Topic:
    """The contract topic a message path starts with (an AssertionError if none)."""
    topics = sorted([*contract.TOPICS, *contract.TF_TOPICS], key=lambda t: -len(t.name))
    topic = next((t for t in topics if path == t.name or path.startswith(t.name + ".")), None)
    assert topic is not None, f"{path}: not a contract topic"
    return topic


def test_shipped_layout_is_the_generated_one() -> None:
    shipped = json.loads(LAYOUT_PATH.read_text(encoding="utf-8"))
    assert shipped == build_layout(load_lift_case(default_case_path()))


def _published() -> dict[str, Any]:
    """The last message of each plotted topic in a 1 s batch run of the default case."""
    import contextlib
    import io
    import tempfile

    from liftsim_ros.cli import main
    from liftsim_ros.io import BagReader, cdr

    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "sim"
        with contextlib.redirect_stdout(io.StringIO()):
            assert main(["simulate", str(default_case_path()), "--out", str(out), "--duration", "1.2", "--quiet"]) == 0
        wanted = ("/twin/rope/envelope", "/twin/rope/frequencies", "/building/sway/estimate", "/drive/state",
                  "/twin/risk/impact")  # fmt: skip
        with BagReader(out) as reader:
            last = {msg.topic: msg for msg in reader.messages(list(wanted))}
        return {t: cdr.deserialize(msg.data, msg.type_name) for t, msg in last.items()}


def test_layout_names_only_contract_topics_and_fields() -> None:
    layout = json.loads(LAYOUT_PATH.read_text(encoding="utf-8"))
    paths = _paths(layout["configById"])
    assert len(paths) >= 15
    built = _published()  # what the twin and building_sway actually publish (a 1 s batch run)
    for key, path in paths:
        topic = _topic_of(path)
        if key != "value":
            continue
        field = re.fullmatch(re.escape(topic.name) + r"\.(.*)", path)
        assert field is not None, path
        msg = built[topic.name]
        value = msg
        for name, idx in re.findall(r"([a-z_]+)((?:\[\d+\])*)", field.group(1)):
            value = getattr(value, name)
            for i in re.findall(r"\[(\d+)\]", idx):
                value = value[int(i)]  # an IndexError is a path beyond what the node publishes
        assert isinstance(value, float), path
    # a JointState value's label is the name at its index, and a name the contract documents
    for cfg in layout["configById"].values():
        for p in cfg.get("paths", []):
            match = re.fullmatch(r"(/[a-z_/]+)\.position\[(\d+)\]", p["value"])
            if match is None:
                continue
            topic, i = match.group(1), int(match.group(2))
            assert built[topic].name[i] == p["label"], p
            key = p["label"].split("/")[-1]
            assert key in contract.topic(topic).description or re.sub(r"\d", "<n>", key) in re.sub(
                r"<[nk]>", "<n>", contract.topic(topic).description
            ), p
    # the envelope plots end at the case's wall clearances
    case = load_lift_case(default_case_path())
    assert case.installation.clearances is not None
    for plane in contract.PLANES:
        cfg = layout["configById"][f"Plot!env_{plane}"]
        assert cfg["maxYValue"] == max(getattr(c, f"{plane}_m") for _, c in case.installation.clearances.items())
    assert layout["configById"]["3D!ropes"]["followTf"] in ("hoistway", "building")
    margins = [p["label"] for p in layout["configById"]["Plot!margin"]["paths"]]
    assert margins == [f"{s}/margin_m" for s, _ in case.installation.clearances.items()]


def test_rviz_config_names_contract_topics_and_frames() -> None:
    doc = yaml.safe_load((REPO / "rviz" / "liftsim.rviz").read_text(encoding="utf-8"))
    names = {t.name for t in [*contract.TOPICS, *contract.TF_TOPICS]}
    displays = doc["Visualization Manager"]["Displays"]
    topics = [d["Topic"]["Value"] for d in displays if isinstance(d.get("Topic"), dict)]
    assert topics and all(t in names for t in topics)
    from liftsim_ros import tf

    frames = {v for k, v in vars(tf).items() if k.startswith("FRAME_")}
    assert doc["Visualization Manager"]["Global Options"]["Fixed Frame"] in frames


@pytest.mark.parametrize("flag", ["--foxglove", "--record"])
def test_run_accepts_the_view_and_record_options(flag: str) -> None:
    import argparse

    from liftsim_ros.commands import run

    p = argparse.ArgumentParser()
    run.add_arguments(p)
    args = p.parse_args([flag])
    assert (args.foxglove, args.record) == ((8765, None) if flag == "--foxglove" else (None, ""))
    assert p.parse_args(["--foxglove", "9000"]).foxglove == 9000
    assert run.build_params(p.parse_args(["--foxglove", "0"]))["foxglove_view"] == {"port": 0, "host": "127.0.0.1"}
    with pytest.raises(SystemExit):
        p.parse_args(["--foxglove", "70000"])
