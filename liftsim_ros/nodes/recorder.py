"""recorder: a rosbag2-compatible MCAP recorder node (raw subscriptions, no rosbag2 needed).

Subscribes raw (CDR bytes exactly as received) to every topic, or to ``topics``, less those
matching an ``exclude`` regular expression; topics that appear later are found by polling
the graph every ``discovery_period_s``. Each subscription's QoS is adapted to the
publishers' offers as rosbag2 does (:func:`~liftsim_ros.io.recording.request_qos_for_offers`)
and the offered profiles go into the channel's ``offered_qos_profiles``. Log time is the
node's clock at receipt (sim time under ``use_sim_time``), publish time the DDS source
timestamp. Messages go through the bounded queue of :class:`~liftsim_ros.io.recording.Recording`
to a writer thread; drops and write lags are published on ``/diagnostics`` at 1 Hz.

Parameters: ``output`` (bag directory, default ``bags/rec-<YYYYmmdd-HHMMSS>``), ``topics``
(empty: all), ``exclude`` (regexes, full match), ``include_hidden``, ``max_bag_size_bytes``
and ``max_bag_duration_s`` (file splits, 0: none), ``queue_size``, ``subscription_depth``,
``chunk_size_bytes``, ``compression``, ``flush_period_s`` (close the open chunk and hand it
to the OS at least this often, so a killed recorder loses at most that much; 0: only full
chunks), ``discovery_period_s``, ``diagnostics_period_s``.

In-process use (the demo)::

    rec = start_recorder(executor, output="bags/demo", exclude=["/rosout"])  # Recorder + add_node
    ...
    rec.finish()          # drains the queue, writes the summary and metadata.yaml

As a program, SIGINT and SIGTERM stop the executor and finish the bag (``main``).
"""

from __future__ import annotations

import os
import re
import signal
import sys
import threading
import time
from collections.abc import Callable, Sequence
from datetime import datetime
from pathlib import Path
from typing import Any, TypeVar

os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)

import rclpy
import rclpy.qos as rq
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions
from rclpy.subscription import MessageInfo
from rclpy.topic_or_service_is_hidden import topic_or_service_is_hidden

from liftsim_ros.errors import BagError, ConfigError
from liftsim_ros.io.cdr import message_class
from liftsim_ros.io.metadata import BagMetadata
from liftsim_ros.io.qos import DURABILITY, DURATION_INFINITE_NS, HISTORY, LIVELINESS, RELIABILITY, QosProfile
from liftsim_ros.io.recording import Recording, RecordingStats, diagnostic_status, request_qos_for_offers
from liftsim_ros.io.writer import BagWriter, WriterOptions
from liftsim_ros.nodes.ros_env import SupervisedExecutor, declare

_LEVELS = (DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR, DiagnosticStatus.STALE)
#: messages taken from one subscription per executor callback (the rest wait for the next one)
_DRAIN_LIMIT = 2000

DEFAULTS: dict[str, Any] = {
    "output": "",
    "topics": Parameter.Type.STRING_ARRAY,
    "exclude": Parameter.Type.STRING_ARRAY,
    "include_hidden": False,
    "max_bag_size_bytes": 0,
    "max_bag_duration_s": 0.0,
    "queue_size": 100_000,
    "subscription_depth": 1000,
    "chunk_size_bytes": 768 * 1024,
    "compression": "zstd",
    "flush_period_s": 1.0,
    "discovery_period_s": 1.0,
    "diagnostics_period_s": 1.0,
    "tf": True,
    "case": "",
}


# -- QoS between rclpy and the bag's vocabulary ---------------------------------------------


def _duration_ns(d: Any) -> int:
    ns = int(d.nanoseconds)
    return DURATION_INFINITE_NS if ns < 0 or ns > DURATION_INFINITE_NS else ns


def _policy_name(value: Any, names: tuple[str, ...]) -> str:
    i = int(value)
    return names[i] if 0 <= i < len(names) else "unknown"


def qos_from_rclpy(p: rq.QoSProfile) -> QosProfile:
    """A publisher's offered rclpy profile in rosbag2's vocabulary (durations in ns)."""
    return QosProfile(
        history=_policy_name(p.history, HISTORY),
        depth=int(p.depth),
        reliability=_policy_name(p.reliability, RELIABILITY),
        durability=_policy_name(p.durability, DURABILITY),
        deadline_ns=_duration_ns(p.deadline),
        lifespan_ns=_duration_ns(p.lifespan),
        liveliness=_policy_name(p.liveliness, LIVELINESS),
        liveliness_lease_duration_ns=_duration_ns(p.liveliness_lease_duration),
        avoid_ros_namespace_conventions=bool(p.avoid_ros_namespace_conventions),
    )


def qos_to_rclpy(p: QosProfile) -> rq.QoSProfile:
    """An rclpy profile with the history, depth, reliability and durability of ``p``
    (durations and liveliness left at the rmw defaults)."""
    history = rq.HistoryPolicy.KEEP_ALL if p.history == "keep_all" else rq.HistoryPolicy.KEEP_LAST
    return rq.QoSProfile(
        history=history,
        depth=max(p.depth, 1),
        reliability=rq.ReliabilityPolicy(RELIABILITY.index(p.reliability)),
        durability=rq.DurabilityPolicy(DURABILITY.index(p.durability)),
    )


def default_output(now: datetime | None = None) -> str:
    """``bags/rec-<YYYYmmdd-HHMMSS>`` (local time), as rosbag2 names ``rosbag2_<stamp>``."""
    return f"bags/rec-{(now or datetime.now()).strftime('%Y%m%d-%H%M%S')}"


def _overrides(values: dict[str, Any]) -> list[Parameter]:
    out = []
    for name, value in values.items():
        if value is None or (isinstance(value, list | tuple) and not value):
            continue
        if isinstance(value, Path):
            value = str(value)
        out.append(Parameter(name, value=list(value) if isinstance(value, tuple) else value))
    return out


class Recorder(Node):
    """The recorder node; usable in-process (add it to any executor) or through :func:`main`.

    Keyword arguments other than ``**node_kwargs`` override the ROS parameters of the same
    name (None keeps the parameter / params-file value). ``parameter_overrides`` and the other
    :class:`rclpy.node.Node` arguments pass through.

    Raises:
        ConfigError: a parameter breaks its rule (named in the message).
        BagError: the output directory already exists.
    """

    def __init__(
        self,
        node_name: str = "recorder",
        *,
        output: str | Path | None = None,
        topics: Sequence[str] | None = None,
        exclude: Sequence[str] | None = None,
        queue_size: int | None = None,
        max_bag_size_bytes: int | None = None,
        max_bag_duration_s: float | None = None,
        chunk_size_bytes: int | None = None,
        discovery_period_s: float | None = None,
        **node_kwargs: Any,
    ):
        given = {
            "output": output,
            "topics": topics,
            "exclude": exclude,
            "queue_size": queue_size,
            "max_bag_size_bytes": max_bag_size_bytes,
            "max_bag_duration_s": max_bag_duration_s,
            "chunk_size_bytes": chunk_size_bytes,
            "discovery_period_s": discovery_period_s,
        }
        overrides = list(node_kwargs.pop("parameter_overrides", None) or []) + _overrides(given)
        super().__init__(node_name, parameter_overrides=overrides, **node_kwargs)
        self._finished: BagMetadata | None = None
        self._finish_lock = threading.Lock()
        self._topic_subs: dict[str, Any] = {}
        self._skipped: dict[str, str] = {}
        try:
            self._setup()
        except BaseException:
            Node.destroy_node(self)
            raise
        self.discover()

    def _setup(self) -> None:
        p = declare(self, DEFAULTS)
        self._check(p)
        self.topics_wanted: frozenset[str] = frozenset(p["topics"])
        self._exclude = [re.compile(x) for x in p["exclude"]]
        self._include_hidden = bool(p["include_hidden"])
        self._depth = int(p["subscription_depth"])
        options = WriterOptions(
            chunk_size_bytes=int(p["chunk_size_bytes"]),
            compression=str(p["compression"]),
            max_file_size_bytes=int(p["max_bag_size_bytes"]),
            max_file_duration_ns=round(float(p["max_bag_duration_s"]) * 1e9),
            custom_data={"recorder": "liftsim_ros.nodes.recorder"},
        )
        self._tf: Any = None
        if bool(p["tf"]):
            from liftsim_ros.physics.config import default_case_path, load_lift_case
            from liftsim_ros.tf import TfTracker

            self._tf = TfTracker.for_case(load_lift_case(str(p["case"]) or default_case_path()))
        self.output = Path(p["output"] or default_output())
        self.writer = BagWriter(self.output, options)
        self.recording = Recording(
            self.writer,
            int(p["queue_size"]),
            flush_period_ns=round(float(p["flush_period_s"]) * 1e9),
            on_error=self._on_write_error,
        )
        self._diag_pub = self.create_publisher(
            DiagnosticArray, "/diagnostics", rq.QoSProfile(depth=10, reliability=rq.ReliabilityPolicy.RELIABLE)
        )
        self._discovery_timer = self.create_timer(float(p["discovery_period_s"]), self.discover)
        self._diag_timer = self.create_timer(float(p["diagnostics_period_s"]), self.publish_diagnostics)
        self.get_logger().info(
            f"recording {'all topics' if not self.topics_wanted else sorted(self.topics_wanted)} to {self.output}"
        )

    @staticmethod
    def _check(p: dict[str, Any]) -> None:
        for name in ("queue_size", "subscription_depth", "chunk_size_bytes"):
            if not isinstance(p[name], int) or p[name] < 1:
                raise ConfigError(name, p[name], "must be an integer ≥ 1")
        for name in ("discovery_period_s", "diagnostics_period_s"):
            if not isinstance(p[name], float | int) or not p[name] > 0:
                raise ConfigError(name, p[name], "must be a number of seconds > 0")
        for name in ("max_bag_duration_s", "flush_period_s"):
            if not isinstance(p[name], float | int) or p[name] < 0:
                raise ConfigError(name, p[name], "must be a number of seconds ≥ 0 (0: never)")
        for t in p["topics"]:
            if not t.startswith("/"):
                raise ConfigError("topics", t, "must be fully qualified topic names starting with '/'")
        for x in p["exclude"]:
            try:
                re.compile(x)
            except re.error as exc:
                raise ConfigError("exclude", x, f"must be a regular expression ({exc})") from None

    def _on_write_error(self, message: str) -> None:
        """The writer thread's first failure (disk full, ...): on the console at once."""
        self.get_logger().error(
            f"{message} -- still receiving (counted as dropped) until stopped; the bag will be finished "
            "with what was written"
        )

    # -- topic discovery -------------------------------------------------------------------

    def wanted(self, name: str) -> bool:
        """Whether a topic is to be recorded (selection, exclusions, hidden topics)."""
        if self.topics_wanted:
            if name not in self.topics_wanted:
                return False
        elif not self._include_hidden and topic_or_service_is_hidden(name):
            return False
        return not any(x.fullmatch(name) for x in self._exclude)

    @property
    def recorded_topics(self) -> tuple[str, ...]:
        """Topics subscribed so far."""
        return tuple(self._topic_subs)

    @property
    def skipped_topics(self) -> dict[str, str]:
        """Topics that cannot be recorded, with the reason."""
        return dict(self._skipped)

    def discover(self) -> None:
        """Subscribe to wanted topics that have publishers and no subscription yet."""
        if self._finished is not None:
            return
        for name, types in self.get_topic_names_and_types():
            if name in self._topic_subs or name in self._skipped or not self.wanted(name):
                continue
            if len(types) != 1:
                self._skip(name, f"published with several types {types}")
                continue
            publishers = self.get_publishers_info_by_topic(name)
            if not publishers:
                continue  # only subscribers so far
            self._subscribe(name, types[0], [qos_from_rclpy(i.qos_profile) for i in publishers])

    def _skip(self, name: str, reason: str) -> None:
        self._skipped[name] = reason
        self.get_logger().warning(f"not recording {name}: {reason}")

    def _subscribe(self, name: str, type_name: str, offers: list[QosProfile]) -> None:
        request, warning = request_qos_for_offers(offers, self._depth)
        if warning:
            self.get_logger().warning(f"{name}: {warning}")
        try:
            msg_type = message_class(type_name)
            self.recording.add_topic(name, type_name, offers)
        except BagError as exc:
            self._skip(name, str(exc))
            return
        holder: list[Any] = []
        clock = self.get_clock()
        offer = self.recording.offer
        if self._tf is not None and name in ("/drive/state", "/building/sway/state"):
            offer = self._tf_offer(offer)

        def on_message(data: bytes, info: MessageInfo) -> None:
            offer(
                name,
                data,
                clock.now().nanoseconds,
                info["source_timestamp"],
                (info.get("publication_sequence_number") or 0) & 0xFFFFFFFF,
            )
            # drain what else is waiting: one executor wake-up per message cannot keep up
            # with 10 kHz topics in Python; take_message is what the executor itself calls
            handle = holder[0].handle
            with handle:
                for _ in range(_DRAIN_LIMIT):
                    taken = handle.take_message(msg_type, True)
                    if taken is None:
                        break
                    offer(
                        name,
                        taken[0],
                        clock.now().nanoseconds,
                        taken[1]["source_timestamp"],
                        (taken[1].get("publication_sequence_number") or 0) & 0xFFFFFFFF,
                    )

        holder.append(self.create_subscription(msg_type, name, on_message, qos_to_rclpy(request), raw=True))
        self._topic_subs[name] = holder[0]
        self.get_logger().info(f"recording {name} [{type_name}] {request.reliability}, {request.durability}")

    def _tf_offer(self, offer: Callable[..., bool]) -> Callable[..., bool]:
        """``offer`` that also offers the TF messages the drive / sway message implies."""
        from liftsim_ros.tf import tf_topics

        tracker = self._tf
        lock = threading.Lock()

        def tf_offer(topic: str, data: bytes, log_ns: int, pub_ns: int, seq: int = 0) -> bool:
            ok = offer(topic, data, log_ns, pub_ns, seq)
            if "/tf" in self._topic_subs or "/tf_static" in self._topic_subs:
                return ok  # a real tf2 publisher is on the graph (full ROS install): record its TF only
            with lock:
                items = tracker.feed(topic, data)
            for tf_topic, tf_data in items:
                if tf_topic not in self.recording.topic_names:
                    q = tf_topics()[tf_topic]
                    offered = QosProfile(depth=q.depth, reliability=q.reliability, durability=q.durability)
                    self.recording.add_topic(tf_topic, "tf2_msgs/msg/TFMessage", (offered,))
                offer(tf_topic, tf_data, log_ns, pub_ns, seq)
            return ok

        return tf_offer

    # -- status and end ----------------------------------------------------------------------

    def stats(self) -> RecordingStats:
        return self.recording.stats()

    def publish_diagnostics(self) -> None:
        level, message, values = diagnostic_status(self.recording.stats(mark=True))
        status = DiagnosticStatus(
            level=_LEVELS[level], name=self.get_name(), message=message, hardware_id=str(self.output)
        )
        status.values = [
            KeyValue(key=k, value=f"{v:.6g}" if isinstance(v, float) else str(v)) for k, v in values.items()
        ]
        msg = DiagnosticArray(status=[status])
        msg.header.stamp = self.get_clock().now().to_msg()
        self._diag_pub.publish(msg)

    @property
    def finished(self) -> bool:
        return self._finished is not None

    def finish(self, timeout_s: float | None = 30.0) -> BagMetadata:
        """Stop subscribing, write what is queued, close the bag (summary, ``metadata.yaml``).

        Safe to call twice (later calls return the same metadata) and before ``destroy_node``.
        """
        with self._finish_lock:
            if self._finished is not None:
                return self._finished
            for sub in self._topic_subs.values():
                self.destroy_subscription(sub)
            self._discovery_timer.cancel()
            self._diag_timer.cancel()
            metadata: BagMetadata | None = self.recording.close(timeout_s)
            if metadata is None:  # the bag could not be finished (reported by the recording)
                metadata = self.writer.metadata
            self._finished = metadata
            stats = self.recording.stats()
            log = self.get_logger()
            summary = (
                f"{self.output}: {metadata.message_count} messages on {len(stats.topics)} topics in the bag, "
                f"{stats.dropped} dropped"
            )
            if stats.error:
                log.error(f"{summary}; recording failed: {stats.error}")
            else:
                log.info(summary)
            return metadata

    def destroy_node(self) -> None:
        self.finish()
        super().destroy_node()


def start_recorder(executor: rclpy.executors.Executor, **kwargs: Any) -> Recorder:
    """A :class:`Recorder` on ``executor``'s context, added to it (for an in-process graph such
    as the demo). Keyword arguments as for :class:`Recorder`; call ``finish()`` when done."""
    kwargs.setdefault("context", executor.context)
    recorder = Recorder(**kwargs)
    executor.add_node(recorder)
    return recorder


# -- running a node until a signal --------------------------------------------------------------


def spin_until_stopped(
    executor: rclpy.executors.Executor, done: Callable[[], bool] | None = None, poll_s: float = 0.1
) -> str:
    """Spin ``executor`` in this (main) thread until SIGINT/SIGTERM or ``done()``.

    Installs Python handlers for SIGINT and SIGTERM for the duration (restoring the previous
    ones after), so the caller's cleanup (e.g. :meth:`Recorder.finish`) runs in order.
    Initialise rclpy with ``signal_handler_options=SignalHandlerOptions.NO`` so that rclpy's
    own handlers do not shut the context down first.

    Returns:
        why it stopped: ``"SIGINT"``, ``"SIGTERM"``, ``"done"`` or ``"shutdown"``.
    """
    reason: list[str] = []

    def handler(signum: int, _frame: object) -> None:
        reason.append(signal.Signals(signum).name)

    previous = {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        while not reason:
            if done is not None and done():
                return "done"
            if not executor.context.ok():
                return "shutdown"
            executor.spin_once(timeout_sec=poll_s)
    except (KeyboardInterrupt, ExternalShutdownException):
        return reason[0] if reason else "shutdown"
    finally:
        for s, h in previous.items():
            signal.signal(s, h)
    return reason[0]


NodeT = TypeVar("NodeT", bound=Node)


def start_supervised(prog: str, make: Callable[[], NodeT]) -> tuple[NodeT, SupervisedExecutor]:
    """A node script's start: ``make()`` its node and add it to a :class:`SupervisedExecutor`
    (a callback exception is caught and reported, not fatal). A ConfigError or BagError from
    ``make`` is printed as ``<prog>: error: ...`` on stderr and exits with status 1."""
    try:
        node = make()
    except (ConfigError, BagError) as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        raise SystemExit(1) from None
    executor = SupervisedExecutor()
    executor.add_node(node)
    return node, executor


def main(args: list[str] | None = None) -> None:
    with rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO):
        node, executor = start_supervised("recorder", Recorder)
        started = time.monotonic()
        try:
            why = spin_until_stopped(executor)
        except (KeyboardInterrupt, ExternalShutdownException):
            why = "interrupted"
        finally:
            node.finish()
            executor.remove_node(node)
            node.destroy_node()
        print(f"recorder: stopped ({why}) after {time.monotonic() - started:.1f} s; bag {node.output}", flush=True)
        error = node.recording.stats().error
        if error:
            print(f"recorder: error: {error}", file=sys.stderr, flush=True)
            raise SystemExit(1)


if __name__ == "__main__":
    main()
