"""player: publishes a rosbag2 MCAP bag's messages raw, with their original timing.

Each recorded topic gets a publisher of its type with the QoS adapted from the recorded
``offered_qos_profiles`` (:func:`~liftsim_ros.io.playback.offer_qos_for_recorded`); the
CDR bytes are published unchanged (``Publisher.publish(bytes)``). Timing comes from
:class:`~liftsim_ros.io.playback.PlaybackSchedule` on the steady clock: ``rate`` factor,
``start_offset_s``, ``loop``, ``topics`` filter. With ``clock_rate_hz`` > 0 the bag time is
published on ``/clock`` (rosgraph_msgs/Clock, best effort, depth 1) at that rate while
playing, for ``use_sim_time`` consumers; a recorded ``/clock`` is then not replayed.

Publishing runs on a thread of its own (so timing does not depend on the executor);
``delay_s`` waits for subscribers to be discovered before the first message, and
``wait_for_subscribers`` > 0 then waits (up to ``discovery_timeout_s``) until every played
topic has that many matched subscriptions, which a fixed delay cannot promise on a loaded
host. At the end, reliable publishers wait up to ``ack_timeout_s`` for their last messages to
be acknowledged (as ``ros2 bag play --wait-for-all-acked`` does), so a short playback is not
cut off by destroying its publishers.

Parameters: ``bag`` (required), ``rate`` (1.0), ``start_offset_s`` (0.0), ``loop`` (false),
``topics`` (empty: all), ``clock_rate_hz`` (0: no /clock), ``delay_s`` (0.5),
``wait_for_subscribers`` (0: do not wait), ``discovery_timeout_s`` (10.0), ``ack_timeout_s`` (2.0).
"""

from __future__ import annotations

import os
import sys
import threading
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)

import rclpy
import rclpy.qos as rq
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions
from rosgraph_msgs.msg import Clock

from liftsim_ros.errors import BagError, ConfigError
from liftsim_ros.io.cdr import message_class
from liftsim_ros.io.playback import PlaybackOptions, PlaybackSchedule, offer_qos_for_recorded
from liftsim_ros.io.reader import BagReader
from liftsim_ros.nodes.recorder import qos_to_rclpy, spin_until_stopped, start_supervised
from liftsim_ros.nodes.ros_env import declare

CLOCK_TOPIC = "/clock"
#: messages published per wake-up at most, so /clock and stop requests are served in bursts
_BURST = 1000

DEFAULTS: dict[str, Any] = {
    "bag": "",
    "rate": 1.0,
    "start_offset_s": 0.0,
    "loop": False,
    "topics": Parameter.Type.STRING_ARRAY,
    "clock_rate_hz": 0.0,
    "delay_s": 0.5,
    "wait_for_subscribers": 0,
    "discovery_timeout_s": 10.0,
    "ack_timeout_s": 2.0,
}


class Player(Node):
    """The player node; in-process use: construct, add to an executor, wait for :attr:`done`.

    Keyword arguments override the ROS parameters of the same name (None keeps them).
    Playback starts on construction (after ``delay_s``) unless ``autostart=False``, then
    :meth:`start`. :meth:`stop` ends it early; the bag is closed on :meth:`destroy_node`.

    Raises:
        ConfigError: bad parameter (no ``bag``, rate ≤ 0, offset beyond the bag, ...).
        BagError: the bag cannot be opened.
    """

    def __init__(
        self,
        node_name: str = "player",
        *,
        bag: str | Path | None = None,
        rate: float | None = None,
        start_offset_s: float | None = None,
        loop: bool | None = None,
        topics: Sequence[str] | None = None,
        clock_rate_hz: float | None = None,
        delay_s: float | None = None,
        wait_for_subscribers: int | None = None,
        discovery_timeout_s: float | None = None,
        ack_timeout_s: float | None = None,
        autostart: bool = True,
        **node_kwargs: Any,
    ):
        given: dict[str, Any] = {
            "bag": str(bag) if bag is not None else None,
            "rate": None if rate is None else float(rate),
            "start_offset_s": None if start_offset_s is None else float(start_offset_s),
            "loop": loop,
            "topics": list(topics) if topics else None,
            "clock_rate_hz": None if clock_rate_hz is None else float(clock_rate_hz),
            "delay_s": None if delay_s is None else float(delay_s),
            "wait_for_subscribers": None if wait_for_subscribers is None else int(wait_for_subscribers),
            "discovery_timeout_s": None if discovery_timeout_s is None else float(discovery_timeout_s),
            "ack_timeout_s": None if ack_timeout_s is None else float(ack_timeout_s),
        }
        overrides = list(node_kwargs.pop("parameter_overrides", None) or [])
        overrides += [Parameter(k, value=v) for k, v in given.items() if v is not None]
        super().__init__(node_name, parameter_overrides=overrides, **node_kwargs)
        self.done = threading.Event()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.published = 0
        self.error = ""
        self.reader: BagReader | None = None
        try:
            self._setup()
        except BaseException:
            self.destroy_node()
            raise
        if autostart:
            self.start()

    def _setup(self) -> None:
        p = declare(self, DEFAULTS)
        if not p["bag"]:
            raise ConfigError("bag", p["bag"], "must name a bag directory or .mcap file")
        if not p["clock_rate_hz"] >= 0:
            raise ConfigError("clock_rate_hz", p["clock_rate_hz"], "must be ≥ 0 (0: no /clock)")
        if not p["delay_s"] >= 0:
            raise ConfigError("delay_s", p["delay_s"], "must be ≥ 0 s")
        if not p["wait_for_subscribers"] >= 0:
            raise ConfigError("wait_for_subscribers", p["wait_for_subscribers"], "must be ≥ 0 (0: do not wait)")
        for name in ("discovery_timeout_s", "ack_timeout_s"):
            if not p[name] >= 0:
                raise ConfigError(name, p[name], "must be ≥ 0 s")
        self.wait_for_subscribers = int(p["wait_for_subscribers"])
        self.discovery_timeout_s = float(p["discovery_timeout_s"])
        self.ack_timeout_s = float(p["ack_timeout_s"])
        self.options = PlaybackOptions(
            rate=float(p["rate"]),
            start_offset_s=float(p["start_offset_s"]),
            loop=bool(p["loop"]),
            topics=tuple(p["topics"]),
        )
        self.clock_rate_hz = float(p["clock_rate_hz"])
        self.delay_s = float(p["delay_s"])
        self.reader = BagReader(p["bag"])
        self._publishers_by_topic = self._make_publishers(self.reader)
        start, end = self.reader.start_time_ns, self.reader.end_time_ns
        if start is None or end is None:
            raise BagError(f"{p['bag']}: the bag holds no messages")
        self.schedule = PlaybackSchedule(self._source, start, end, self.options)
        self._clock_pub = None
        if self.clock_rate_hz > 0:
            qos = rq.QoSProfile(depth=1, reliability=rq.ReliabilityPolicy.BEST_EFFORT)
            self._clock_pub = self.create_publisher(Clock, CLOCK_TOPIC, qos)

    def _make_publishers(self, reader: BagReader) -> dict[str, Any]:
        selected = set(self.options.topics)
        out: dict[str, Any] = {}
        topics = reader.topics
        for name, info in topics.items():
            if selected and name not in selected:
                continue
            if name == CLOCK_TOPIC and self.clock_rate_hz > 0:
                self.get_logger().info("the bag's /clock is not replayed: the player publishes its own")
                continue
            if info.serialization_format != "cdr":
                self.get_logger().warning(f"not playing {name}: serialization {info.serialization_format!r}")
                continue
            try:
                msg_type = message_class(info.type_name)
            except BagError as exc:
                self.get_logger().warning(f"not playing {name}: {exc}")
                continue
            profile, warning = offer_qos_for_recorded(info.offered_qos_profiles)
            if warning:
                self.get_logger().warning(f"{name}: {warning}")
            out[name] = self.create_publisher(msg_type, name, qos_to_rclpy(profile))
        missing = selected - set(topics)
        if missing:
            raise ConfigError("topics", sorted(missing), f"not in the bag (it has {sorted(topics)})")
        return out

    def _source(self, topics: frozenset[str] | None, start_ns: int) -> Any:
        wanted = set(self._publishers_by_topic) if topics is None else set(topics) & set(self._publishers_by_topic)
        assert self.reader is not None
        return self.reader.messages(sorted(wanted), start_ns=start_ns)

    @property
    def topic_names(self) -> tuple[str, ...]:
        return tuple(getattr(self, "_publishers_by_topic", ()))

    # -- playing ---------------------------------------------------------------------------------

    def start(self) -> None:
        """Start the playback thread (once)."""
        if self._thread is None:
            self._thread = threading.Thread(target=self._play, name="bag-player", daemon=True)
            self._thread.start()

    def stop(self, timeout_s: float = 5.0) -> None:
        """End playback (if still running) and wait for the thread."""
        self._stop.set()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout_s)

    def _publish_clock(self, now_ns: int) -> None:
        if self._clock_pub is not None:
            t = self.schedule.bag_time_ns(now_ns)
            msg = Clock()
            msg.clock.sec, msg.clock.nanosec = divmod(t, 1_000_000_000)
            self._clock_pub.publish(msg)

    def _await_subscribers(self) -> bool:
        """Wait until every publisher has ``wait_for_subscribers`` matches; False if stopped.

        A timeout is not an error (a bag may be played to nobody): it is logged and playback
        starts.
        """
        if self.wait_for_subscribers <= 0:
            return True
        deadline = time.monotonic() + self.discovery_timeout_s
        while True:
            short = [t for t, pub in self._publishers_by_topic.items()
                     if pub.get_subscription_count() < self.wait_for_subscribers]
            if not short:
                return True
            if time.monotonic() >= deadline:
                self.get_logger().warning(
                    f"playing although {short} have fewer than {self.wait_for_subscribers} "
                    f"subscriber(s) after {self.discovery_timeout_s} s")
                return True
            if self._stop.wait(0.02):  # discovery has no event to wait on in rclpy: poll
                return False

    def _await_acks(self) -> None:
        if self.ack_timeout_s <= 0:
            return
        from rclpy.duration import Duration

        deadline = time.monotonic() + self.ack_timeout_s
        for topic, pub in self._publishers_by_topic.items():
            left = max(0.0, deadline - time.monotonic())
            if not pub.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9))):
                self.get_logger().warning(f"{topic}: not every message acknowledged within {self.ack_timeout_s} s")

    def _play(self) -> None:
        try:
            if self._stop.wait(self.delay_s) or not self._await_subscribers():
                return
            sched = self.schedule
            sched.start(time.monotonic_ns())
            clock_period_ns = round(1e9 / self.clock_rate_hz) if self.clock_rate_hz > 0 else 0
            next_clock_ns = time.monotonic_ns()
            while not self._stop.is_set():
                now = time.monotonic_ns()
                for m in sched.due(now, limit=_BURST):
                    self._publishers_by_topic[m.topic].publish(m.data)
                    self.published += 1
                if clock_period_ns and now >= next_clock_ns:
                    self._publish_clock(now)
                    next_clock_ns = max(next_clock_ns + clock_period_ns, now)
                if sched.finished:
                    self._publish_clock(time.monotonic_ns())
                    self._await_acks()
                    break
                wake = sched.next_due_ns()
                if clock_period_ns:
                    wake = next_clock_ns if wake is None else min(wake, next_clock_ns)
                if wake is not None:
                    delay = (wake - time.monotonic_ns()) / 1e9
                    if delay > 0:
                        self._stop.wait(delay)
        except Exception as exc:  # an unreadable chunk, a destroyed publisher: report, end
            self.error = f"{type(exc).__name__}: {exc}"
            self.get_logger().error(f"playback failed: {self.error}")
        finally:
            self.done.set()

    def destroy_node(self) -> None:
        self.stop()
        if self.reader is not None:
            self.reader.close()
            self.reader = None
        super().destroy_node()


def main(args: list[str] | None = None) -> None:
    with rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO):
        node, executor = start_supervised("player", Player)
        try:
            why = spin_until_stopped(executor, done=node.done.is_set)
        except (KeyboardInterrupt, ExternalShutdownException):
            why = "interrupted"
        finally:
            node.stop()
            executor.remove_node(node)
            node.destroy_node()
        print(f"player: {node.published} messages published ({why})", flush=True)
        if node.error:
            raise SystemExit(1)


if __name__ == "__main__":
    main()
