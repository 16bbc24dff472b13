"""Interoperability: our bags read by rosbags and by mcap-ros2-support, theirs read by us.

Every decoded field is compared with the rclpy message that was serialised, after turning
each library's message objects into plain nested dicts and lists. Readers are used through
their public, strict APIs only (rosbags' ``AnyReader.deserialize`` / ``deserialize_cdr``
refuse a payload whose length is not the message's serialized size); a batch bag
(``liftsim simulate``) and a live recording (the recorder node on DDS) are read the same way.
"""

from __future__ import annotations

import array
import dataclasses
import os
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from mcap_ros2.writer import Writer as McapRos2Writer
from rosbags.interfaces import (
    ConnectionExtRosbag2,
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)
from rosbags.rosbag2 import Reader as RosbagsReader
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2 import Writer as RosbagsWriter
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from liftsim_ros.io import BagReader, BagWriter, QosProfile, WriterOptions
from liftsim_ros.io.cdr import deserialize, serialize
from liftsim_ros.io.sample import SAMPLE_START_NS, SAMPLE_TOPICS, build_message, sample_messages
from liftsim_ros.io.schemas import message_definition, type_description_hash

os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)

DURATION_NS = 600_000_000


def to_plain(value: Any) -> Any:
    """rclpy, rosbags and mcap_ros2 message objects as comparable dicts/lists/scalars."""
    if hasattr(value, "get_fields_and_field_types"):  # rclpy
        return {k: to_plain(getattr(value, k)) for k in value.get_fields_and_field_types()}
    if dataclasses.is_dataclass(value) and not isinstance(value, type):  # rosbags
        # ROS field names are lower case; rosbags also lists __msgtype__ and the constants
        names = [f.name for f in dataclasses.fields(value) if f.name[0].islower()]
        return {name: to_plain(getattr(value, name)) for name in names}
    if type(value).__module__.startswith("mcap_ros2"):
        return {k: to_plain(getattr(value, k)) for k in type(value).__slots__}
    if isinstance(value, bytes):  # rclpy's `byte` scalars; uint8[] arrive as arrays
        return int.from_bytes(value, "little") if len(value) == 1 else list(value)
    if isinstance(value, (list, tuple, array.array, np.ndarray)):
        return [to_plain(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


@pytest.fixture(scope="module")
def our_bag(tmp_path_factory) -> tuple[Path, list[tuple[str, Any, int]]]:
    path = tmp_path_factory.mktemp("interop") / "ours"
    written = []
    options = WriterOptions(chunk_size_bytes=8192, max_file_duration_ns=250_000_000)
    with BagWriter(path, options) as bag:
        for topic, (type_name, qos, _) in SAMPLE_TOPICS.items():
            bag.add_topic(topic, type_name, (qos,))
        for topic, msg, t_ns in sample_messages(DURATION_NS):
            bag.write(topic, serialize(msg), t_ns, publish_time_ns=t_ns + 1)
            written.append((topic, msg, t_ns))
    assert len(bag.file_paths) == 3  # split by duration, so rosbags reads a multi-file bag
    return path, written


def test_sample_traffic_covers_the_required_types():
    assert {t for t, _, _ in SAMPLE_TOPICS.values()} >= {
        "geometry_msgs/msg/Vector3Stamped",
        "sensor_msgs/msg/Imu",
        "diagnostic_msgs/msg/DiagnosticArray",
        "sensor_msgs/msg/JointState",
        "visualization_msgs/msg/MarkerArray",
        "trajectory_msgs/msg/JointTrajectory",
        "rosgraph_msgs/msg/Clock",
    }


def test_rosbags_reads_metadata_and_every_field(our_bag):
    path, written = our_bag
    typestore = get_typestore(Stores.EMPTY)
    with RosbagsReader(path) as reader:
        assert reader.message_count == len(written)
        assert reader.start_time == SAMPLE_START_NS
        assert reader.end_time == written[-1][2] + 1  # rosbags' end is exclusive
        assert reader.ros_distro == "kilted"
        by_topic = {c.topic: c for c in reader.connections}
        assert set(by_topic) == set(SAMPLE_TOPICS)
        for topic, (type_name, qos, _) in SAMPLE_TOPICS.items():
            conn = by_topic[topic]
            assert conn.msgtype == type_name
            assert conn.msgcount == sum(1 for w in written if w[0] == topic)
            assert conn.digest == type_description_hash(type_name)
            assert isinstance(conn.ext, ConnectionExtRosbag2)
            (offered,) = conn.ext.offered_qos_profiles
            assert offered.depth == qos.depth
            assert offered.reliability.name.lower() == qos.reliability
            assert offered.durability.name.lower() == qos.durability
            assert offered.deadline.sec == 9223372036 and offered.deadline.nsec == 854775807
        # the schemas stored in the MCAP files are what rosbags builds its types from
        for conn in reader.connections:
            typestore.register(get_types_from_msg(conn.msgdef.data, conn.msgtype))
        got = [(conn.topic, typestore.deserialize_cdr(raw, conn.msgtype), t) for conn, t, raw in reader.messages()]
    # rosbags hashes the types it parsed from our schema text: same RIHS01 as rosidl's
    for type_name, _, _ in SAMPLE_TOPICS.values():
        assert typestore.hash_rihs01(type_name) == type_description_hash(type_name)
    assert [(t, ts) for t, _, ts in got] == [(t, ts) for t, _, ts in written]
    for (_, theirs, _), (_, ours, _) in zip(got, written, strict=True):
        assert to_plain(theirs) == to_plain(ours)


def test_mcap_ros2_decoder_decodes_every_field_with_our_schemas(our_bag):
    path, written = our_bag
    got = []
    for f in sorted(path.glob("*.mcap")):
        with f.open("rb") as stream:
            reader = make_reader(stream, decoder_factories=[DecoderFactory()])
            for schema, channel, message, decoded in reader.iter_decoded_messages():
                assert schema is not None and schema.encoding == "ros2msg"
                assert channel.message_encoding == "cdr"
                assert message.publish_time == message.log_time + 1
                got.append((channel.topic, to_plain(decoded), message.log_time))
    assert got == [(t, to_plain(m), ts) for t, m, ts in written]


def test_our_reader_reads_an_mcap_ros2_writer_file(tmp_path: Path):
    path = tmp_path / "theirs.mcap"
    with path.open("wb") as stream:
        writer = McapRos2Writer(stream)
        imu_schema = writer.register_msgdef("sensor_msgs/msg/Imu", message_definition("sensor_msgs/msg/Imu").text)
        vec_schema = writer.register_msgdef(
            "geometry_msgs/msg/Vector3Stamped",
            message_definition("geometry_msgs/msg/Vector3Stamped").text,
        )
        for i in range(50):
            stamp = {"sec": 100 + i, "nanosec": 7}
            writer.write_message(
                "/imu",
                imu_schema,
                {"header": {"stamp": stamp, "frame_id": "car"}, "linear_acceleration": {"z": i}},
                log_time=1000 + 2 * i,
                publish_time=999 + 2 * i,
            )
            writer.write_message(
                "/vec",
                vec_schema,
                {"header": {"stamp": stamp, "frame_id": "s"}, "vector": {"x": -i}},
                log_time=1001 + 2 * i,
            )
        writer.finish()
    with BagReader(path) as reader:
        topics = reader.topics
        got = list(reader.messages())
        imu_only = list(reader.messages(topics="/imu", start_ns=1010))
    assert {n: (t.type_name, t.message_count) for n, t in topics.items()} == {
        "/imu": ("sensor_msgs/msg/Imu", 50),
        "/vec": ("geometry_msgs/msg/Vector3Stamped", 50),
    }
    assert topics["/imu"].offered_qos_profiles == ()  # mcap_ros2 records no QoS
    assert [m.log_time_ns for m in got] == list(range(1000, 1100))
    assert len(imu_only) == 45
    first_imu = deserialize(got[0].data, got[0].type_name)
    first_vec = deserialize(got[1].data, got[1].type_name)
    assert (first_vec.vector.x, first_vec.header.frame_id) == (0.0, "s")
    assert got[0].publish_time_ns == 999
    assert (first_imu.header.stamp.sec, first_imu.header.frame_id) == (100, "car")
    assert first_imu.linear_acceleration.z == 0.0
    last = deserialize(got[-1].data, got[-1].type_name)
    assert (last.vector.x, last.header.stamp.sec) == (-49.0, 149)


def test_our_reader_reads_a_rosbags_written_bag(tmp_path: Path):
    typestore = get_typestore(getattr(Stores, "ROS2_KILTED", Stores.LATEST))
    path = tmp_path / "rosbags_bag"
    ours = [build_message("/car/imu", SAMPLE_START_NS + k * 10_000_000) for k in range(30)]
    with RosbagsWriter(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        inf = QosTime(9223372036, 854775807)
        qos = Qos(
            QosHistory.KEEP_LAST, 7, QosReliability.BEST_EFFORT, QosDurability.VOLATILE,
            inf, inf, QosLiveliness.AUTOMATIC, inf, False,
        )  # fmt: skip
        conn = writer.add_connection("/car/imu", "sensor_msgs/msg/Imu", typestore=typestore, offered_qos_profiles=[qos])
        for k, msg in enumerate(ours):
            writer.write(conn, SAMPLE_START_NS + k * 10_000_000, serialize(msg))
    with BagReader(path) as reader:
        assert reader.metadata is not None and reader.metadata.ros_distro == "rosbags"
        info = reader.topics["/car/imu"]
        got = list(reader.messages())
    assert info.type_name == "sensor_msgs/msg/Imu"
    assert info.message_count == 30
    assert info.offered_qos_profiles == (QosProfile(depth=7, reliability="best_effort"),)
    assert [to_plain(deserialize(m.data, m.type_name)) for m in got] == [to_plain(m) for m in ours]


# -- bytes as on the wire ----------------------------------------------------------------------


def test_our_cdr_is_rosbags_serialization_byte_for_byte():
    """An independent CDR encoder (rosbags') gives the same bytes as ours for every sample
    message, including JointState / JointTrajectoryPoint with empty float64 sequences."""
    typestore = get_typestore(getattr(Stores, "ROS2_KILTED", Stores.LATEST))
    for topic, msg, _ in sample_messages(DURATION_NS):
        type_name = SAMPLE_TOPICS[topic][0]
        ours = serialize(msg)
        theirs = typestore.serialize_cdr(typestore.deserialize_cdr(ours, type_name), type_name)
        assert ours == bytes(theirs), topic


def test_tf_message_decodes_strictly_with_the_vendored_schema():
    from liftsim_ros.tf import FrameGeometry, TfTracker

    typestore = get_typestore(Stores.EMPTY)
    definition = message_definition("tf2_msgs/msg/TFMessage")
    typestore.register(get_types_from_msg(definition.text, "tf2_msgs/msg/TFMessage"))
    assert typestore.hash_rihs01("tf2_msgs/msg/TFMessage") == type_description_hash("tf2_msgs/msg/TFMessage")
    geo = FrameGeometry(machine_room_height_m=300.0, travel_m=236.0, cw_offset_m=3.0)
    (static_topic, static), (dyn_topic, dyn) = TfTracker(geo).on_drive(5_250_000_001, 84.0)
    assert (static_topic, dyn_topic) == ("/tf_static", "/tf")
    frames = typestore.deserialize_cdr(dyn, "tf2_msgs/msg/TFMessage").transforms
    assert [(f.header.frame_id, f.child_frame_id) for f in frames] == [
        ("hoistway", "car"), ("hoistway", "counterweight"), ("building", "machine_room"),
    ]  # fmt: skip
    assert frames[0].transform.translation.z == 84.0
    assert frames[1].transform.translation.z == 236.0 - 84.0 + 3.0
    assert (frames[0].header.stamp.sec, frames[0].header.stamp.nanosec) == (5, 250_000_001)
    assert bytes(typestore.serialize_cdr(typestore.deserialize_cdr(static, "tf2_msgs/msg/TFMessage"),
                                         "tf2_msgs/msg/TFMessage")) == static  # fmt: skip
    # and the hand encoder equals TFMessage composed from rclpy's TransformStamped (count + items)
    from geometry_msgs.msg import TransformStamped

    from liftsim_ros.io.cdr import CDR_LE_HEADER, encode_into
    from liftsim_ros.tf import dynamic_transforms

    buf = bytearray(CDR_LE_HEADER + (3).to_bytes(4, "little"))
    for tr in dynamic_transforms(geo, 84.0, (0.0, 0.0)):
        ts = TransformStamped(child_frame_id=tr.child)
        ts.header.frame_id, ts.header.stamp.sec, ts.header.stamp.nanosec = tr.parent, 5, 250_000_001
        ts.transform.translation.x, ts.transform.translation.y, ts.transform.translation.z = tr.translation_m
        ts.transform.rotation.w = 1.0
        encode_into(buf, ts)
    assert bytes(buf) == dyn


def _strict_read_everything(path: Path) -> dict[str, list[Any]]:
    """Every message of a bag through rosbags' AnyReader (strict) and mcap-ros2-support's
    decoder, checked against each other field by field; returns the rosbags objects per topic."""
    from rosbags.highlevel import AnyReader

    by_topic: dict[str, list[Any]] = {}
    with AnyReader([path]) as reader:
        for conn, _, raw in reader.messages():
            by_topic.setdefault(conn.topic, []).append(reader.deserialize(raw, conn.msgtype))
    decoded: dict[str, list[Any]] = {}
    for f in sorted(path.glob("*.mcap")):
        with f.open("rb") as stream:
            for _, channel, _, msg in make_reader(stream, decoder_factories=[DecoderFactory()]).iter_decoded_messages():
                decoded.setdefault(channel.topic, []).append(to_plain(msg))
    assert set(decoded) == set(by_topic)
    for topic, msgs in by_topic.items():
        assert [to_plain(x) for x in msgs] == decoded[topic], topic
    return by_topic


def _check_rosbag2_metadata(path: Path, counts: dict[str, int]) -> None:
    """metadata.yaml as rosbag2 writes it: version, storage, per-topic type/format/QoS/count."""
    import yaml

    info = yaml.safe_load((path / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["storage_identifier"] == "mcap"
    assert info["version"] >= 8
    assert info["message_count"] == sum(counts.values())
    assert info["relative_file_paths"] and all((path / p).is_file() for p in info["relative_file_paths"])
    meta = {t["topic_metadata"]["name"]: t for t in info["topics_with_message_count"]}
    assert {n: t["message_count"] for n, t in meta.items()} == counts
    for t in meta.values():
        md = t["topic_metadata"]
        assert md["serialization_format"] == "cdr"
        assert md["type_description_hash"].startswith("RIHS01_")
        qos = yaml.safe_load(md["offered_qos_profiles"]) if isinstance(md["offered_qos_profiles"], str) else md[
            "offered_qos_profiles"]  # fmt: skip
        assert qos and all("reliability" in q and "durability" in q for q in qos)


def test_batch_bag_reads_strictly_in_every_reader(tmp_path: Path):
    import contextlib
    import io as _io

    from liftsim_ros.cli import main

    out = tmp_path / "sim"
    case = Path(__file__).resolve().parent.parent / "config" / "highrise.yaml"
    with contextlib.redirect_stdout(_io.StringIO()):
        assert main(["simulate", str(case), "--out", str(out), "--modes", "2", "--duration", "1", "--quiet"]) == 0
    msgs = _strict_read_everything(out)
    # the topics whose rclpy buffers were too long (empty float64 sequences) are all there
    for topic in ("/twin/rope/modal_state", "/twin/rope/envelope", "/twin/rope/frequencies", "/twin/forecast",
                  "/building/sway/estimate", "/drive/state", "/drive/plan", "/tf", "/tf_static"):  # fmt: skip
        assert msgs.get(topic), topic
    assert len(msgs["/tf"]) == len(msgs["/drive/state"]) and len(msgs["/tf_static"]) == 1
    heights = [d.points[0].positions[0] for d in msgs["/drive/state"]]
    assert [t.transforms[0].transform.translation.z for t in msgs["/tf"]] == heights
    with BagReader(out) as reader:
        counts = {name: t.message_count for name, t in reader.topics.items()}
    assert counts == {t: len(v) for t, v in msgs.items()}
    _check_rosbag2_metadata(out, counts)


def test_live_recording_reads_strictly_and_has_tf(tmp_path: Path):
    """The recorder on DDS: the wire bytes equal io.cdr.serialize's, rosbags reads them
    strictly, and /tf follows the recorded /drive/state and /building/sway/state."""
    import threading
    import time

    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node

    from liftsim_ros.io import messages as m
    from liftsim_ros.nodes import ros_env
    from liftsim_ros.nodes.recorder import start_recorder

    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    ctx = Context()
    rclpy.init(context=ctx, domain_id=100 + (os.getpid() + 12) % 100)
    executor = SingleThreadedExecutor(context=ctx)
    node = Node("interop_probe", context=ctx)
    executor.add_node(node)
    stop = threading.Event()
    thread = threading.Thread(target=lambda: [executor.spin_once(0.02) for _ in iter(stop.is_set, True)], daemon=True)
    thread.start()
    topics = ("/drive/state", "/building/sway/state", "/twin/rope/frequencies")
    wire: dict[str, list[bytes]] = {t: [] for t in topics}
    pubs = {t: node.create_publisher(ros_env.msg_type(t), t, ros_env.topic_qos(t)) for t in topics}
    for t in topics:
        node.create_subscription(ros_env.msg_type(t), t, lambda b, t=t: wire[t].append(bytes(b)),
                                 ros_env.topic_qos(t), raw=True)  # fmt: skip
    out = tmp_path / "live"
    rec = start_recorder(executor, output=out, topics=list(topics), discovery_period_s=0.1)
    sent: dict[str, list[Any]] = {t: [] for t in topics}
    try:
        deadline = time.monotonic() + 30  # bounded poll (a loaded machine discovers slowly)
        while time.monotonic() < deadline and (len(rec.recorded_topics) < 3 or any(
                p.get_subscription_count() < 2 for p in pubs.values())):  # fmt: skip
            time.sleep(0.05)
        for k in range(20):
            t_ns = 1_000_000_000 + k * 10_000_000
            msgs = {
                "/drive/state": m.drive_state_msg(t_ns, (2.0 * k, 1.0, 0.5, 0.0)),
                "/building/sway/state": m.sway_state_msg(t_ns, np.array([[0.01 * k, 0.0, 0.0], [-0.02 * k, 0.0, 0.0]])),
                "/twin/rope/frequencies": m.named_vector_msg(t_ns, "", ["susp_car/in_plane/f1_hz"], [0.3]),
            }
            for t in ("/building/sway/state", "/drive/state", "/twin/rope/frequencies"):
                pubs[t].publish(msgs[t])
                sent[t].append(msgs[t])
            time.sleep(0.01)
        deadline = time.monotonic() + 30  # bounded poll (a loaded machine discovers slowly)
        while time.monotonic() < deadline and (rec.stats().written < 60 + 21 or sum(map(len, wire.values())) < 60):
            time.sleep(0.05)
        # one more drive state once every sway sample is recorded: its /tf has the last sway
        last = m.drive_state_msg(1_200_000_000, (40.0, 0.0, 0.0, 0.0))
        pubs["/drive/state"].publish(last)
        sent["/drive/state"].append(last)
        deadline = time.monotonic() + 30  # bounded poll (a loaded machine discovers slowly)
        while time.monotonic() < deadline and (rec.stats().written < 60 + 21 + 2 or sum(map(len, wire.values())) < 61):
            time.sleep(0.05)
    finally:
        executor.remove_node(rec)
        rec.finish()
        rec.destroy_node()
        stop.set()
        thread.join(5)
        executor.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=ctx)
    for t in topics:
        assert wire[t] == [serialize(x) for x in sent[t]], t  # our encoding is the wire's
    msgs = _strict_read_everything(out)
    assert len(msgs["/drive/state"]) == 21 and len(msgs["/tf"]) == 21 and len(msgs["/tf_static"]) == 1
    car = [tf.transforms[0].transform.translation.z for tf in msgs["/tf"]]
    assert car == [2.0 * k for k in range(20)] + [40.0]
    # the machine room follows the latest sway sample the recorder has seen (DDS gives no order
    # across topics, so a drive state may arrive before the sway sample published just before it)
    sway_x = [tf.transforms[2].transform.translation.x for tf in msgs["/tf"]]
    assert set(sway_x) <= {0.01 * k for k in range(20)} and sway_x == sorted(sway_x)
    assert sway_x[-1] == 0.01 * 19
    with BagReader(out) as reader:
        counts = {name: t.message_count for name, t in reader.topics.items()}
    _check_rosbag2_metadata(out, counts)
