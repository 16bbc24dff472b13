"""Bags for the batch path: contract topics written through :class:`~liftsim_ros.io.BagWriter`,
recorded inputs read back for re-simulation.

Writing: :class:`ContractBag` declares each topic with the contract's type and QoS
(:mod:`liftsim_ros.contract`) on first use, serialises rclpy messages to CDR and writes them
with ``log_time = publish_time = the message's sim time`` (integer ns) and a per-topic
sequence number. Raw CDR from another bag is copied byte for byte (:meth:`ContractBag.write_raw`).
Payloads are the exact serialized size (:func:`liftsim_ros.io.cdr.serialize`, not rclpy's
buffer estimate), so strict readers (rosbags' ``AnyReader``) accept them. Every bag also gets
``/tf_static`` and ``/tf`` (:mod:`liftsim_ros.tf`), computed from the ``/drive/state`` and
``/building/sway/state`` messages written or copied into it, stamped like them.

Reading: :func:`read_inputs` returns what a re-simulation needs from a bag: the sway record
(``/building/sway/state``, else ``/building/sway/displacement``), the drive plans
(``/drive/plan``, else the ``/drive/state`` samples), the sway estimates, the ``/clock``
ticks, and the raw messages of the input topics (:data:`INPUT_TOPICS`) to copy unchanged.
"""

from __future__ import annotations

import weakref
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np

from liftsim_ros import contract, tf
from liftsim_ros.errors import BagError
from liftsim_ros.io import BagMessage, BagReader, BagWriter, QosProfile, TopicInfo, WriterOptions, cdr
from liftsim_ros.io import messages as m

#: topics that are the twin's inputs (and the clock): copied unchanged by ``resim``
INPUT_TOPICS = (
    "/clock",
    "/building/sway/accel",
    "/building/sway/displacement",
    "/building/sway/state",
    "/building/sway/estimate",
    "/drive/command",
    "/drive/speed_limit",
    "/drive/encoder",
    "/drive/state",
    "/drive/plan",
)
#: /diagnostics statuses of the input nodes; arrays holding only these are copied by ``resim``
INPUT_STATUS_NAMES = ("liftsim/building_sway", "liftsim/drive_profile")

#: custom_data keys the batch runner stores in metadata.yaml (all values are strings)
KEY_CASE_YAML = "liftsim.case_yaml"
KEY_CASE_SOURCE = "liftsim.case_source"
KEY_BUILDING_HEIGHT = "liftsim.building_height_m"
KEY_MODE_SHAPE = "liftsim.mode_shape"
KEY_MAGNIFY = "liftsim.marker_magnify"
KEY_N_MODES = "liftsim.n_modes"
KEY_KIND = "liftsim.kind"
KEY_SWAY_HZ = "liftsim.sway_hz"
KEY_GRAVITY = "liftsim.gravity_m_s2"


def qos_profile(q: contract.QoS) -> QosProfile:
    """The rosbag2 offered-QoS profile of a contract QoS (keep_last depth, reliability, durability)."""
    return QosProfile(history="keep_last", depth=q.depth, reliability=q.reliability, durability=q.durability)


class ContractBag:
    """A bag of contract topics. Use as a context manager; :meth:`finish` is safe to call twice.

    Args:
        path: the bag directory (must not exist: :class:`~liftsim_ros.errors.BagError`).
        custom_data: strings for ``metadata.yaml``'s ``custom_data``.
        frames: the geometry of the TF frames; default from the case YAML in ``custom_data``
            (:data:`KEY_CASE_YAML`), and without either no TF is written.
    """

    def __init__(
        self,
        path: str | Path,
        custom_data: Mapping[str, str] | None = None,
        frames: tf.FrameGeometry | None = None,
    ):
        self.path = Path(path)
        self._writer = BagWriter(self.path, WriterOptions(custom_data=dict(custom_data or {})))
        self._seq: dict[str, int] = {}
        self.counts: dict[str, int] = {}
        if frames is None and custom_data and custom_data.get(KEY_CASE_YAML):
            frames = frames_of_case_yaml(custom_data[KEY_CASE_YAML], custom_data.get(KEY_CASE_SOURCE) or None)
        self._tf = tf.TfTracker(frames) if frames is not None else None

    def _write_tf(self, items: list[tuple[str, bytes]], t_ns: int) -> None:
        for topic, data in items:
            if topic not in self._seq:
                self._declare(topic)
            self._seq[topic] += 1
            self.counts[topic] += 1
            self._writer.write(topic, data, t_ns, t_ns, self._seq[topic])

    def _declare(self, topic: str) -> None:
        t = contract.topic(topic)
        self._writer.add_topic(topic, t.type, (qos_profile(t.qos),))
        self._seq[topic] = 0
        self.counts[topic] = 0

    def add_raw_topic(self, info: TopicInfo) -> None:
        """Declare a topic as another bag recorded it (type, QoS, hash), for :meth:`write_raw`."""
        if info.name in self._seq:
            return
        self._writer.add_topic(
            info.name,
            info.type_name,
            info.offered_qos_profiles or (QosProfile(),),
            serialization_format=info.serialization_format,
            type_hash=info.type_description_hash or None,
        )
        self._seq[info.name] = 0
        self.counts[info.name] = 0

    def write(self, topic: str, t_ns: int, msg: Any) -> None:
        """Serialise ``msg`` and write it on a contract topic at sim time ``t_ns``."""
        if topic not in self._seq:
            self._declare(topic)
        self._seq[topic] += 1
        self.counts[topic] += 1
        self._writer.write(topic, cdr.serialize(msg), int(t_ns), int(t_ns), self._seq[topic])
        if self._tf is not None:
            if topic == tf.SWAY_TOPIC and len(msg.position) >= 2:
                self._tf.on_sway((msg.position[0], msg.position[1]))
            elif topic == tf.DRIVE_TOPIC and msg.points and len(msg.points[0].positions):
                self._write_tf(self._tf.on_drive(int(t_ns), float(msg.points[0].positions[0])), int(t_ns))

    def write_raw(self, msg: BagMessage, sequence: int | None = None) -> None:
        """Copy a recorded message: the same CDR bytes, log and publish times."""
        if msg.topic not in self._seq:
            raise BagError(f"topic = {msg.topic!r}: call add_raw_topic() before write_raw()")
        self._seq[msg.topic] += 1
        self.counts[msg.topic] += 1
        seq = self._seq[msg.topic] if sequence is None else sequence
        self._writer.write(msg.topic, msg.data, msg.log_time_ns, msg.publish_time_ns, seq)
        if self._tf is not None and msg.topic in (tf.DRIVE_TOPIC, tf.SWAY_TOPIC):
            self._write_tf(self._tf.feed(msg.topic, msg.data), msg.log_time_ns)

    def finish(self) -> None:
        self._writer.finish()

    def __enter__(self) -> ContractBag:
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.finish()


def frames_of_case_yaml(text: str, source: str | None = None) -> tf.FrameGeometry | None:
    """The TF frame geometry of a lift case given as YAML text (None: not a lift case, e.g. a
    ``liftsim simulate config/vertical_*.yaml`` bag of the standalone seed-001 model).

    ``source``: the case file the text came from, so its relative paths (``vertical_config``)
    resolve against that file's directory as when it was loaded.
    """
    import warnings

    import yaml

    from liftsim_ros.errors import ConfigError
    from liftsim_ros.physics.config import LiftCase, parse_case

    data = yaml.safe_load(text)
    if not isinstance(data, dict) or data.get("kind") != "lift":
        return None  # a seed-001 vertical-model config (no shaft frames) or a rig
    try:
        case = parse_case(data, source)
    except ConfigError as exc:
        warnings.warn(f"{source or 'case'}: no /tf in this bag, the stored case does not load ({exc})", stacklevel=2)
        return None
    return tf.FrameGeometry.of(case) if isinstance(case, LiftCase) else None


@dataclass
class RecordedInputs:
    """A bag's inputs, decoded (plain values) and raw (for copying).

    ``sway_t_s`` shape ``(n,)``, ``sway`` shape ``(n, 2, 3)`` ([[S, dS, ddS] in-plane,
    out-of-plane]; velocity/acceleration 0 when only displacement was recorded);
    ``plans``: (log_time_ns, knots) in log order; ``drive``: (t_s, (p, v, a, j)) samples;
    ``estimates``: (log_time_ns, values); ``clock_ns``: the /clock ticks.
    """

    path: Path
    sway_topic: str
    sway_t_s: np.ndarray
    sway: np.ndarray
    plans: list[tuple[int, m.PlanKnots]]
    drive: list[tuple[float, tuple[float, float, float, float]]]
    estimates: list[tuple[int, m.SwayEstimateValues]]
    clock_ns: list[int]
    raw: list[BagMessage]
    topics: dict[str, TopicInfo]
    custom_data: dict[str, str] = field(default_factory=dict)
    start_ns: int = 0
    end_ns: int = 0


def _is_input_diagnostics(data: bytes) -> bool:
    msg = cdr.deserialize(data, "diagnostic_msgs/msg/DiagnosticArray")
    return bool(msg.status) and all(st.name in INPUT_STATUS_NAMES for st in msg.status)


def read_inputs(path: str | Path) -> RecordedInputs:
    """Read a bag's recorded inputs (see the module docstring).

    Raises:
        BagError: not a bag, or it holds no sway record or no drive record.
    """
    with BagReader(path) as reader:
        topics = reader.topics
        custom = dict(reader.metadata.custom_data) if reader.metadata is not None else {}
        sway_topic = next((t for t in ("/building/sway/state", "/building/sway/displacement") if t in topics), "")
        if not sway_topic:
            raise BagError(f"{path}: no /building/sway/state or /building/sway/displacement recorded")
        if "/drive/plan" not in topics and "/drive/state" not in topics:
            raise BagError(f"{path}: no /drive/plan or /drive/state recorded")
        wanted = [t for t in (*INPUT_TOPICS, "/diagnostics") if t in topics]
        raw: list[BagMessage] = []
        t_sway: list[float] = []
        s_sway: list[np.ndarray] = []
        plans: list[tuple[int, m.PlanKnots]] = []
        drive: list[tuple[float, tuple[float, float, float, float]]] = []
        estimates: list[tuple[int, m.SwayEstimateValues]] = []
        clock: list[int] = []
        for msg in reader.messages(wanted):
            if msg.topic == "/diagnostics":
                if _is_input_diagnostics(msg.data):
                    raw.append(msg)
                continue
            raw.append(msg)
            try:
                if msg.topic == sway_topic:
                    obj = cdr.deserialize(msg.data, topics[msg.topic].type_name)
                    if sway_topic == "/building/sway/state":
                        t_ns, s = m.sway_state_from_msg(obj)
                    else:
                        t_ns, (dx, dy) = m.sway_displacement_from_msg(obj)
                        s = np.array([[dx, 0.0, 0.0], [dy, 0.0, 0.0]])
                    t = t_ns / m.NS_PER_S
                    if np.all(np.isfinite(s)) and (not t_sway or t > t_sway[-1]):
                        t_sway.append(t)
                        s_sway.append(s)
                elif msg.topic == "/drive/plan":
                    plans.append(
                        (msg.log_time_ns, m.plan_from_msg(cdr.deserialize(msg.data, topics[msg.topic].type_name)))
                    )
                elif msg.topic == "/drive/state":
                    t_ns, st = m.drive_state_from_msg(cdr.deserialize(msg.data, topics[msg.topic].type_name))
                    drive.append((t_ns / m.NS_PER_S, st))
                elif msg.topic == "/building/sway/estimate":
                    est = m.sway_estimate_from_msg(cdr.deserialize(msg.data, topics[msg.topic].type_name))
                    estimates.append((msg.log_time_ns, est))
                elif msg.topic == "/clock":
                    clock.append(m.time_to_ns(cdr.deserialize(msg.data, topics[msg.topic].type_name).clock))
            except ValueError as exc:
                raise BagError(f"{path}: {msg.topic} at log time {msg.log_time_ns} ns: {exc}") from None
        start, end = reader.start_time_ns or 0, reader.end_time_ns or 0
    if len(t_sway) < 2:
        raise BagError(f"{path}: {sway_topic} holds {len(t_sway)} usable samples; at least 2 are needed")
    if not plans and len(drive) < 2:
        raise BagError(f"{path}: no /drive/plan and {len(drive)} /drive/state samples; at least 2 are needed")
    return RecordedInputs(
        Path(path),
        sway_topic,
        np.array(t_sway),
        np.array(s_sway),
        plans,
        drive,
        estimates,
        clock,
        raw,
        {k: v for k, v in topics.items()},
        custom,
        start,
        end,
    )


_RAW_CACHE: weakref.WeakKeyDictionary[BagReader, dict[str, list[tuple[int, bytes]]]] = weakref.WeakKeyDictionary()


def read_topic(reader: BagReader, topic: str) -> list[tuple[int, Any]]:
    """Every message of one topic as (log_time_ns, rclpy message); [] if it is not recorded.

    The first call reads the whole bag once and keeps every topic's raw bytes for the
    reader's lifetime, so a report asking for eight topics decompresses the chunks once.
    """
    info = reader.topics.get(topic)
    if info is None:
        return []
    raw = _RAW_CACHE.get(reader)
    if raw is None:
        raw = {}
        for msg in reader.messages():
            raw.setdefault(msg.topic, []).append((msg.log_time_ns, msg.data))
        _RAW_CACHE[reader] = raw
    return [(t, cdr.deserialize(data, info.type_name)) for t, data in raw.get(topic, [])]


__all__ = [
    "INPUT_STATUS_NAMES",
    "INPUT_TOPICS",
    "ContractBag",
    "RecordedInputs",
    "frames_of_case_yaml",
    "qos_profile",
    "read_inputs",
    "read_topic",
]
