"""Recorder and player nodes with real rclpy on an isolated domain.

Recorded bytes are compared with the same messages serialised here; a recorder subprocess
is stopped by SIGINT, SIGTERM and SIGKILL; the player replays synthetic bags to a
subscriber. Every wait is bounded; timing is checked only against generous bounds.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
import warnings
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest

os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"

import rclpy
from geometry_msgs.msg import Vector3Stamped
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, String

from liftsim_ros import cli
from liftsim_ros.errors import ConfigError
from liftsim_ros.io import BagReader, BagRecoveryWarning, BagWriter, QosProfile
from liftsim_ros.nodes.player import Player
from liftsim_ros.nodes.recorder import Recorder, start_recorder

DOMAIN_ID = 200 + os.getpid() % 30  # passed to rclpy.init and the subprocesses
REPO = Path(__file__).resolve().parent.parent
WAIT_S = 10.0
MS = 1_000_000


def wait_for(cond: Callable[[], bool], timeout_s: float = WAIT_S, poll_s: float = 0.02) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if cond():
            return True
        time.sleep(poll_s)
    return cond()


@pytest.fixture(scope="module")
def ros() -> Iterator[tuple[Context, SingleThreadedExecutor]]:
    """An rclpy context on this module's domain with an executor spinning in a thread."""
    ctx = Context()
    rclpy.init(context=ctx, domain_id=DOMAIN_ID)
    executor = SingleThreadedExecutor(context=ctx)
    stop = threading.Event()

    def spin() -> None:
        while not stop.is_set() and ctx.ok():
            executor.spin_once(timeout_sec=0.05)

    thread = threading.Thread(target=spin, daemon=True)
    thread.start()
    yield ctx, executor
    stop.set()
    thread.join(5)
    executor.shutdown()
    rclpy.shutdown(context=ctx)


@pytest.fixture
def node(ros: tuple[Context, SingleThreadedExecutor]) -> Iterator[Node]:
    ctx, executor = ros
    n = Node(f"probe_{os.getpid()}", context=ctx)
    executor.add_node(n)
    yield n
    executor.remove_node(n)
    n.destroy_node()


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env.update(
        ROS_DOMAIN_ID=str(DOMAIN_ID),
        ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
        PYTHONPATH=os.pathsep.join([str(REPO), env.get("PYTHONPATH", "")]),
        AMENT_PREFIX_PATH=env.get("AMENT_PREFIX_PATH", sys.prefix),
    )
    return env


def _float_msgs(n: int, offset: float = 0.0) -> list[Float64]:
    return [Float64(data=offset + i * 0.5) for i in range(n)]


# -- recorder ------------------------------------------------------------------------------------


def test_records_every_type_byte_for_byte_with_qos(ros: Any, node: Node, tmp_path: Path) -> None:
    _, executor = ros
    latched_qos = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    pub_latched = node.create_publisher(String, "/rec/latched", latched_qos)
    latched = String(data="installation: thesis high-rise")
    pub_latched.publish(latched)  # before the recorder exists: only transient_local brings it in
    pub_f = node.create_publisher(Float64, "/rec/float", 10)
    best_effort = QoSProfile(depth=50, reliability=ReliabilityPolicy.BEST_EFFORT)
    pub_v = node.create_publisher(Vector3Stamped, "/rec/vec", best_effort)

    rec = start_recorder(
        executor, output=tmp_path / "bag", exclude=["/rosout", "/parameter_events", "/diagnostics"],
        discovery_period_s=0.2,
    )
    try:
        assert wait_for(lambda: {"/rec/latched", "/rec/float", "/rec/vec"} <= set(rec.recorded_topics))
        assert wait_for(lambda: pub_f.get_subscription_count() > 0 and pub_v.get_subscription_count() > 0)
        floats = _float_msgs(40)
        vecs: list[bytes] = []
        for i, f in enumerate(floats):
            v = Vector3Stamped()
            v.header.stamp.sec, v.header.frame_id = i, "building"
            v.vector.x, v.vector.y, v.vector.z = 0.1 * i, -0.2 * i, 1.0
            vecs.append(serialize_message(v))
            pub_f.publish(f)
            # CDR alignment padding is not initialised by the serialiser: publish the very bytes
            # compared below (raw), so that the comparison is exact
            pub_v.publish(vecs[-1])
            time.sleep(0.002)
        # a topic that starts after the recorder: found by the discovery timer
        pub_late = node.create_publisher(JointState, "/rec/late", 10)
        assert wait_for(lambda: "/rec/late" in rec.recorded_topics and pub_late.get_subscription_count() > 0)
        lates = [serialize_message(JointState(name=["susp_car/in_plane/f1_hz"], position=[0.1 * i])) for i in range(15)]
        for data in lates:
            pub_late.publish(data)
        expected = {
            "/rec/latched": [serialize_message(latched)],  # no padding in these two: typed publish
            "/rec/float": [serialize_message(x) for x in floats],
            "/rec/vec": vecs,
            "/rec/late": lates,
        }
        total = sum(len(v) for v in expected.values())
        assert wait_for(lambda: rec.stats().written >= total), rec.stats().as_dict()
    finally:
        executor.remove_node(rec)
        metadata = rec.finish()
        assert rec.finish() is metadata  # idempotent
        rec.destroy_node()

    assert rec.stats().dropped == 0
    with warnings.catch_warnings():
        warnings.simplefilter("error", BagRecoveryWarning)
        with BagReader(tmp_path / "bag") as bag:
            topics = bag.topics
            got: dict[str, list[Any]] = {}
            times = []
            for m in bag.messages(list(expected)):
                got.setdefault(m.topic, []).append(m)
                times.append(m.log_time_ns)
    assert (tmp_path / "bag" / "metadata.yaml").is_file()
    for topic, msgs in expected.items():
        assert [m.data for m in got[topic]] == msgs, topic
        assert all(m.publish_time_ns > 0 for m in got[topic])
    assert times == sorted(times)
    assert topics["/rec/float"].type_name == "std_msgs/msg/Float64"
    assert topics["/rec/vec"].type_name == "geometry_msgs/msg/Vector3Stamped"
    assert topics["/rec/late"].type_name == "sensor_msgs/msg/JointState"
    assert topics["/rec/late"].message_count == 15
    assert [q.reliability for q in topics["/rec/vec"].offered_qos_profiles] == ["best_effort"]
    assert [q.reliability for q in topics["/rec/float"].offered_qos_profiles] == ["reliable"]
    assert [q.durability for q in topics["/rec/latched"].offered_qos_profiles] == ["transient_local"]
    assert topics["/rec/float"].type_description_hash.startswith("RIHS01_")
    assert not any(t.startswith("/rosout") or t == "/parameter_events" for t in topics)


def test_recorder_publishes_drop_counts_on_diagnostics(ros: Any, node: Node, tmp_path: Path) -> None:
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus

    ctx, executor = ros
    seen: list[Any] = []
    node.create_subscription(DiagnosticArray, "/diagnostics", lambda m: seen.extend(m.status), 10)
    rec = Recorder("diag_recorder", output=tmp_path / "bag", topics=["/rec/none"], context=ctx,
                   parameter_overrides=[rclpy.parameter.Parameter("diagnostics_period_s", value=0.2)])
    executor.add_node(rec)
    try:
        assert wait_for(lambda: any(s.name == "diag_recorder" for s in seen))
    finally:
        executor.remove_node(rec)
        rec.destroy_node()
    status = next(s for s in seen if s.name == "diag_recorder")
    values = {kv.key: kv.value for kv in status.values}
    assert status.level == DiagnosticStatus.OK
    assert values["dropped"] == "0" and values["queue_size"] == "100000"


def test_bad_parameters_are_refused(ros: Any, tmp_path: Path) -> None:
    ctx, _ = ros
    with pytest.raises(ConfigError, match="queue_size = 0: must be an integer ≥ 1"):
        Recorder("bad_recorder", output=tmp_path / "b", queue_size=0, context=ctx)
    with pytest.raises(ConfigError, match="topics = 'car': must be fully qualified"):
        Recorder("bad_recorder2", output=tmp_path / "c", topics=["car"], context=ctx)


def _start_recorder(out: Path, topic: str, *extra: str) -> subprocess.Popen[str]:
    return subprocess.Popen(
        [sys.executable, "-m", "liftsim_ros.nodes.recorder", "--ros-args",
         "-p", f"output:={out}", "-p", f"topics:=[{topic}]", "-p", "discovery_period_s:=0.2", *extra],
        env=_env(), cwd=str(REPO), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
    )


def _publish_when_matched(node: Node, topic: str, msgs: list[Float64], proc: subprocess.Popen[str]) -> Any:
    pub = node.create_publisher(Float64, topic, 100)
    assert wait_for(lambda: pub.get_subscription_count() > 0 or proc.poll() is not None, 20.0)
    assert proc.poll() is None, proc.communicate()[0]
    for m in msgs:
        pub.publish(m)
        time.sleep(0.001)
    return pub


def test_sigint_and_sigterm_finish_a_complete_bag(node: Node, tmp_path: Path) -> None:
    runs = {sig: (tmp_path / sig.name, f"/rec/{sig.name.lower()}") for sig in (signal.SIGINT, signal.SIGTERM)}
    procs = {sig: _start_recorder(out, topic) for sig, (out, topic) in runs.items()}
    try:
        msgs = _float_msgs(30, offset=100.0)
        for sig, (_, topic) in runs.items():
            _publish_when_matched(node, topic, msgs, procs[sig])
        time.sleep(1.0)  # delivered and queued (the bag is finished from the queue anyway)
        for sig, proc in procs.items():
            proc.send_signal(sig)
        outputs = {sig: proc.communicate(timeout=20)[0] for sig, proc in procs.items()}
    finally:
        for proc in procs.values():
            if proc.poll() is None:
                proc.kill()
    for sig, (out, topic) in runs.items():
        assert procs[sig].returncode == 0, outputs[sig]
        assert f"stopped ({sig.name})" in outputs[sig]
        assert (out / "metadata.yaml").is_file()
        with warnings.catch_warnings():
            warnings.simplefilter("error", BagRecoveryWarning)
            with BagReader(out) as bag:
                assert not bag.recovered
                data = [m.data for m in bag.messages(topic)]
        assert data == [serialize_message(m) for m in msgs], sig.name


def test_sigkill_loses_at_most_the_open_chunk(node: Node, tmp_path: Path) -> None:
    """Killed 1.5 s after the last message, with a 0.5 s flush period: everything written is on disk
    except, at worst, the chunk that was open."""
    out, topic, chunk = tmp_path / "killed", "/rec/killed", 2048
    proc = _start_recorder(out, topic, "-p", f"chunk_size_bytes:={chunk}", "-p", "flush_period_s:=0.5")
    try:
        msgs = _float_msgs(400, offset=-7.0)
        _publish_when_matched(node, topic, msgs, proc)
        time.sleep(1.5)
        proc.kill()
        proc.communicate(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert not (out / "metadata.yaml").exists()
    with pytest.warns(BagRecoveryWarning):
        with BagReader(out) as bag:
            data = [m.data for m in bag.messages(topic)]
            assert bag.recovered
    expected = [serialize_message(m) for m in msgs]
    per_chunk = chunk // (len(expected[0]) + 31) + 1  # payload + MCAP Message record overhead
    assert data == expected[: len(data)]  # a clean prefix, in order
    assert len(expected) - len(data) <= per_chunk, (len(data), per_chunk)


# -- player ------------------------------------------------------------------------------------------

BAG_START_NS = 1_700_000_000 * 1_000_000_000


@pytest.fixture(scope="module")
def play_bag(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list[tuple[str, bytes, int]]]:
    """/play/a (Float64) every 50 ms over 0.95 s, /play/b (String, best effort) every 100 ms."""
    path = tmp_path_factory.mktemp("player") / "bag"
    items = [("/play/a", serialize_message(Float64(data=float(i))), BAG_START_NS + i * 50 * MS) for i in range(20)]
    items += [
        ("/play/b", serialize_message(String(data=f"b{i}")), BAG_START_NS + 25 * MS + i * 100 * MS) for i in range(9)
    ]
    items.sort(key=lambda x: x[2])
    with BagWriter(path) as bag:
        bag.add_topic("/play/a", "std_msgs/msg/Float64")
        bag.add_topic("/play/b", "std_msgs/msg/String", (QosProfile(reliability="best_effort", depth=5),))
        for topic, data, t in items:
            bag.write(topic, data, t)
    return path, items


class Sink:
    """Records (topic, bytes, receive time) from raw subscriptions."""

    def __init__(self, node: Node, topics: dict[str, type]):
        self.got: list[tuple[str, bytes, float]] = []
        self.clock: list[int] = []
        qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.BEST_EFFORT)
        for topic, typ in topics.items():
            node.create_subscription(
                typ, topic, lambda data, t=topic: self.got.append((t, data, time.monotonic())), qos, raw=True
            )
        node.create_subscription(
            Clock, "/clock", lambda m: self.clock.append(m.clock.sec * 1_000_000_000 + m.clock.nanosec), qos
        )

    def on(self, topic: str) -> list[bytes]:
        return [d for t, d, _ in self.got if t == topic]


def _player(ros: Any, **kwargs: Any) -> Player:
    ctx, executor = ros
    # start once the sink is matched (a fixed delay lost messages on a loaded CI host)
    kwargs.setdefault("wait_for_subscribers", 1)
    p = Player(f"player_{len(kwargs)}_{time.monotonic_ns()}", delay_s=0.0, context=ctx, **kwargs)
    executor.add_node(p)
    return p


def _close(ros: Any, p: Player) -> None:
    ros[1].remove_node(p)
    p.destroy_node()


def test_player_replays_in_order_at_double_rate_with_clock(ros: Any, node: Node, play_bag: Any) -> None:
    path, items = play_bag
    sink = Sink(node, {"/play/a": Float64, "/play/b": String})
    p = _player(ros, bag=path, rate=2.0, clock_rate_hz=100.0)
    try:
        assert wait_for(p.done.is_set)
        assert wait_for(lambda: len(sink.got) >= len(items), 3.0)
    finally:
        _close(ros, p)
    assert p.error == "" and p.published == len(items)
    # in order on every topic; across topics DDS gives no delivery order between separate readers
    # (a loaded machine once swapped two messages 12.5 ms apart on /play/a and /play/b)
    for topic in ("/play/a", "/play/b"):
        assert sink.on(topic) == [d for t, d, _ in items if t == topic]
    assert sorted((t, d) for t, d, _ in sink.got) == sorted((t, d) for t, d, _ in items)
    span = sink.got[-1][2] - sink.got[0][2]
    bag_span = (items[-1][2] - items[0][2]) / 1e9
    assert 0.25 * bag_span / 2 < span < bag_span, span  # about half the bag's 0.95 s
    assert len(sink.clock) >= 5
    assert sink.clock == sorted(sink.clock)
    assert BAG_START_NS <= sink.clock[0] and sink.clock[-1] == items[-1][2]


def test_player_loop_and_topic_filter(ros: Any, node: Node, play_bag: Any) -> None:
    path, items = play_bag
    sink = Sink(node, {"/play/a": Float64, "/play/b": String})
    p = _player(ros, bag=path, rate=4.0, loop=True, topics=["/play/b"])
    try:
        assert wait_for(lambda: len(sink.on("/play/b")) >= 20)
        assert not p.done.is_set()
    finally:
        p.stop()
        _close(ros, p)
    assert p.schedule.loops_completed >= 2
    b = [d for t, d, _ in items if t == "/play/b"]
    got = sink.on("/play/b")
    assert got == (b * (len(got) // len(b) + 1))[: len(got)]
    assert sink.on("/play/a") == []


def test_player_start_offset_and_bad_options(ros: Any, node: Node, play_bag: Any) -> None:
    path, items = play_bag
    sink = Sink(node, {"/play/a": Float64})
    p = _player(ros, bag=path, rate=4.0, start_offset_s=0.5, topics=["/play/a"])
    try:
        assert wait_for(p.done.is_set)
        assert wait_for(lambda: len(sink.on("/play/a")) >= 10, 3.0)
    finally:
        _close(ros, p)
    assert sink.on("/play/a") == [d for t, d, s in items if t == "/play/a" and s >= BAG_START_NS + 500 * MS]
    with pytest.raises(ConfigError, match=r"start_offset_s = 5\.0: must not exceed"):
        _player(ros, bag=path, start_offset_s=5.0)
    with pytest.raises(ConfigError, match=r"wait_for_subscribers = -1: must be ≥ 0"):
        _player(ros, bag=path, wait_for_subscribers=-1)
    with pytest.raises(ConfigError, match="topics = \\['/nope'\\]: not in the bag"):
        _player(ros, bag=path, topics=["/nope"])


def test_liftsim_replay_command(node: Node, play_bag: Any, capsys: pytest.CaptureFixture[str]) -> None:
    path, items = play_bag
    sink = Sink(node, {"/play/a": Float64, "/play/b": String})
    os.environ["ROS_DOMAIN_ID"] = str(DOMAIN_ID)  # run() uses the default context, from the environment
    rc = cli.main(["replay", str(path), "--rate", "4", "--topics", "/play/b", "--delay", "0",
                     "--wait-for-subscribers", "1"])
    assert rc == 0
    assert wait_for(lambda: len(sink.on("/play/b")) >= 9, 3.0)
    assert sink.on("/play/b") == [d for t, d, _ in items if t == "/play/b"]
    assert "9 messages on /play/b (finished" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:  # a usage error (argparse, exit 2): the bag argument names nothing
        cli.main(["replay", str(path.parent / "missing")])
    assert exc.value.code == 2
