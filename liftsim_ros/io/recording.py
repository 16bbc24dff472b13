"""The recorder's middleware-free half: a bounded queue drained into a bag by a writer thread.

The ROS node (:mod:`liftsim_ros.nodes.recorder`) only receives raw CDR and calls
:meth:`Recording.offer`; this module owns everything after that:

- a bounded FIFO (``queue_size`` messages over all topics); :meth:`Recording.offer` never
  blocks the receiving thread: when the queue is full the message is dropped and counted
  for its topic;
- one writer thread that drains the queue in batches into a :class:`~liftsim_ros.io.BagWriter`
  (or anything with its ``write``/``finish`` methods) and measures each message's write lag
  (time from ``offer`` to the end of ``write``) on an injected monotonic clock;
- a periodic ``flush()`` of the sink (``flush_period_ns``), so a recorder killed by SIGKILL
  loses at most the messages written since the last flush (the open chunk and the file
  buffer), not the whole recording;
- per-topic counters (received, written, dropped, lag) and a diagnostic verdict
  (:func:`diagnostic_status`) as plain values;
- :meth:`Recording.close`: drains what is queued, stops the thread, finishes the bag; safe
  to call twice and from a signal handler's aftermath;
- a failing sink (disk full): writing stops at the first error, which is passed at once to
  ``on_error`` (the node logs it on the console) and reported as ERROR; later messages are
  counted as dropped; :meth:`Recording.close` still finishes the bag (a
  :class:`~liftsim_ros.io.BagWriter` keeps every complete chunk and writes a valid
  ``metadata.yaml``) and never raises: a failing ``finish()`` is one more error line.

No rclpy here: tests drive it with a fake sink and a fake clock.
"""

from __future__ import annotations

import threading
import time
from collections import deque
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any, NamedTuple, Protocol

from liftsim_ros.errors import BagError, ConfigError
from liftsim_ros.io.qos import QosProfile
from liftsim_ros.levels import ERROR, OK, STALE, WARN

#: a write lag above this (ns) is reported as WARN: the writer is falling behind
DEFAULT_LAG_WARN_NS = 500_000_000
#: queued messages taken by the writer thread per batch
_BATCH = 4096


class BagSink(Protocol):
    """What :class:`Recording` needs from a bag writer (:class:`~liftsim_ros.io.BagWriter` fits)."""

    def add_topic(self, name: str, type_name: str, qos_profiles: Iterable[QosProfile] = ...) -> None: ...

    def write(
        self, topic: str, data: bytes, log_time_ns: int, publish_time_ns: int | None = ..., sequence: int = ...
    ) -> None: ...

    def finish(self) -> Any: ...


# a sink may also have ``flush()``: close the open chunk and push the bytes to the OS


class QueuedMessage(NamedTuple):
    topic: str
    data: bytes
    log_time_ns: int  #: receive time on the recorder's ROS clock (sim time under use_sim_time)
    publish_time_ns: int  #: the publisher's send time (DDS source timestamp), ns
    sequence: int
    enqueued_ns: int  #: monotonic clock at offer(), for the write lag


@dataclass
class TopicStats:
    """Counters of one topic. ``received = written + dropped + queued``."""

    name: str
    type_name: str
    received: int = 0
    written: int = 0
    dropped: int = 0
    last_lag_ns: int = 0
    max_lag_ns: int = 0
    lag_sum_ns: int = 0

    @property
    def mean_lag_ns(self) -> float:
        return self.lag_sum_ns / self.written if self.written else 0.0

    def as_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "type_name": self.type_name,
            "received": self.received,
            "written": self.written,
            "dropped": self.dropped,
            "last_lag_ns": self.last_lag_ns,
            "max_lag_ns": self.max_lag_ns,
            "mean_lag_ns": self.mean_lag_ns,
        }


@dataclass(frozen=True)
class RecordingStats:
    """A consistent snapshot of a :class:`Recording`."""

    topics: Mapping[str, TopicStats]
    queued: int
    queue_size: int
    max_queued: int
    closed: bool
    error: str = ""
    dropped_since_last: int = 0  #: drops since the previous :meth:`Recording.stats` call with ``mark=True``
    extra: Mapping[str, Any] = field(default_factory=dict)

    @property
    def received(self) -> int:
        return sum(t.received for t in self.topics.values())

    @property
    def written(self) -> int:
        return sum(t.written for t in self.topics.values())

    @property
    def dropped(self) -> int:
        return sum(t.dropped for t in self.topics.values())

    @property
    def max_lag_ns(self) -> int:
        return max((t.max_lag_ns for t in self.topics.values()), default=0)

    def as_dict(self) -> dict[str, Any]:
        return {
            "received": self.received,
            "written": self.written,
            "dropped": self.dropped,
            "queued": self.queued,
            "queue_size": self.queue_size,
            "max_queued": self.max_queued,
            "max_lag_ns": self.max_lag_ns,
            "closed": self.closed,
            "error": self.error,
            "topics": {name: t.as_dict() for name, t in self.topics.items()},
        }


def request_qos_for_offers(offers: Iterable[QosProfile], depth: int = 1000) -> tuple[QosProfile, str]:
    """The QoS a recorder subscribes with, adapted to the publishers' offers as rosbag2 does.

    Reliable if every publisher offers reliable, else best effort (a reliable reader would
    not match a best-effort writer); transient_local if every publisher offers it (so their
    latched samples are recorded), else volatile; keep_last ``depth``.

    Returns:
        (profile, warning): the warning is "" unless the offers disagree.
    """
    offers = tuple(offers)
    if isinstance(depth, bool) or not isinstance(depth, int) or depth < 1:
        raise ConfigError("subscription_depth", depth, "must be an integer ≥ 1")
    reliable = bool(offers) and all(o.reliability == "reliable" for o in offers)
    latched = bool(offers) and all(o.durability == "transient_local" for o in offers)
    warnings = []
    if not reliable and any(o.reliability == "reliable" for o in offers):
        warnings.append("publishers offer mixed reliability; subscribing best_effort (reliable ones may lose messages)")
    if not latched and any(o.durability == "transient_local" for o in offers):
        warnings.append("publishers offer mixed durability; subscribing volatile (latched messages are not recorded)")
    profile = QosProfile(
        history="keep_last",
        depth=depth,
        reliability="reliable" if reliable else "best_effort",
        durability="transient_local" if latched else "volatile",
    )
    return profile, "; ".join(warnings)


def diagnostic_status(
    stats: RecordingStats, lag_warn_ns: int = DEFAULT_LAG_WARN_NS
) -> tuple[int, str, dict[str, object]]:
    """(level, message, key-values) of a recording for ``/diagnostics``.

    ERROR when the writer failed, WARN when messages were dropped since the last report or
    a write lagged more than ``lag_warn_ns``, else OK. Key-values hold the totals and, per
    topic, ``<topic>/dropped`` and ``<topic>/lag_ms`` (last write lag).
    """
    values: dict[str, object] = {
        "received": stats.received,
        "written": stats.written,
        "dropped": stats.dropped,
        "queued": stats.queued,
        "queue_size": stats.queue_size,
        "max_queued": stats.max_queued,
        "max_lag_ms": stats.max_lag_ns / 1e6,
    }
    for name, t in sorted(stats.topics.items()):
        values[f"{name}/received"] = t.received
        values[f"{name}/dropped"] = t.dropped
        values[f"{name}/lag_ms"] = t.last_lag_ns / 1e6
    values.update(stats.extra)
    if stats.error:
        return ERROR, f"writer failed: {stats.error}", values
    if stats.dropped_since_last:
        return WARN, f"dropped {stats.dropped_since_last} messages (queue full)", values
    lagging = [n for n, t in stats.topics.items() if t.last_lag_ns > lag_warn_ns]
    if lagging:
        return WARN, f"write lag above {lag_warn_ns / 1e6:.0f} ms on {', '.join(sorted(lagging))}", values
    return OK, f"recording {len(stats.topics)} topics, {stats.written} messages written", values


class Recording:
    """A bag being recorded: bounded queue, writer thread, per-topic counters.

    Args:
        sink: the bag writer; :meth:`close` calls its ``finish()``.
        queue_size: messages the queue holds over all topics (≥ 1); more are dropped.
        clock_ns: monotonic clock for write lags and flushes (default :func:`time.monotonic_ns`).
        flush_period_ns: at most this long between a write and the sink's ``flush()`` (which
            closes the open chunk and hands the bytes to the OS, bounding what a killed
            recorder loses); 0 never flushes before :meth:`close`.
        start: start the writer thread now (tests may drive :meth:`drain_once` instead).
        on_error: called once, from the writer thread, with the first write error (and again
            if finishing the bag fails), so it reaches the console when it happens.

    Thread use: :meth:`add_topic` and :meth:`offer` from the receiving thread(s),
    :meth:`stats` from anywhere, :meth:`close` once from the owner.
    """

    def __init__(
        self,
        sink: BagSink,
        queue_size: int = 100_000,
        *,
        clock_ns: Callable[[], int] = time.monotonic_ns,
        flush_period_ns: int = 0,
        start: bool = True,
        on_error: Callable[[str], None] | None = None,
    ):
        if isinstance(queue_size, bool) or not isinstance(queue_size, int) or queue_size < 1:
            raise ConfigError("queue_size", queue_size, "must be an integer ≥ 1")
        self.sink = sink
        if isinstance(flush_period_ns, bool) or not isinstance(flush_period_ns, int) or flush_period_ns < 0:
            raise ConfigError("flush_period_ns", flush_period_ns, "must be an integer ≥ 0 (0: never)")
        self.queue_size = queue_size
        self.flush_period_ns = flush_period_ns
        self.flushes = 0
        self._on_error = on_error
        self._clock_ns = clock_ns
        self._last_flush_ns = clock_ns()
        self._unflushed = False
        self._queue: deque[QueuedMessage] = deque()
        self._cond = threading.Condition()
        self._topics: dict[str, TopicStats] = {}
        self._max_queued = 0
        self._dropped_marked = 0
        self._closing = False
        self._closed = False
        self._error = ""
        self._close_lock = threading.Lock()
        self._result: Any = None
        self._thread: threading.Thread | None = None
        if start:
            self._thread = threading.Thread(target=self._run, name="bag-writer", daemon=True)
            self._thread.start()

    # -- receiving side --------------------------------------------------------------

    def add_topic(self, name: str, type_name: str, qos_profiles: Iterable[QosProfile] = (QosProfile(),)) -> None:
        """Declare a topic in the bag (schema, channel, QoS) before offering its messages.

        Raises:
            BagError: from the sink (unknown type, no ``.msg`` definition) or after close.
        """
        with self._cond:
            if self._closing:
                raise BagError(f"topic = {name!r}: recording is closed")
            if name in self._topics:
                return
        self.sink.add_topic(name, type_name, tuple(qos_profiles))
        with self._cond:
            self._topics.setdefault(name, TopicStats(name, type_name))

    @property
    def topic_names(self) -> tuple[str, ...]:
        with self._cond:
            return tuple(self._topics)

    def offer(self, topic: str, data: bytes, log_time_ns: int, publish_time_ns: int, sequence: int = 0) -> bool:
        """Queue one message for writing; never blocks.

        Returns:
            True if queued, False if dropped (queue full, recording closed or writer failed).

        Raises:
            BagError: the topic was not declared with :meth:`add_topic`.
        """
        now = self._clock_ns()
        with self._cond:
            stats = self._topics.get(topic)
            if stats is None:
                raise BagError(f"topic = {topic!r}: not added; call add_topic() before offer()")
            stats.received += 1
            if self._closing or self._error or len(self._queue) >= self.queue_size:
                stats.dropped += 1
                return False
            was_empty = not self._queue
            self._queue.append(QueuedMessage(topic, data, log_time_ns, publish_time_ns, sequence, now))
            if len(self._queue) > self._max_queued:
                self._max_queued = len(self._queue)
            if was_empty:
                self._cond.notify()
            return True

    # -- writing side ------------------------------------------------------------------

    def drain_once(self) -> int:
        """Write up to one batch of queued messages; returns how many (the thread's loop body)."""
        with self._cond:
            n = min(len(self._queue), _BATCH)
            batch = [self._queue.popleft() for _ in range(n)]
        if n:
            self._write(batch)
            self._unflushed = True
        return n

    def _write(self, batch: list[QueuedMessage]) -> None:
        for i, item in enumerate(batch):
            try:
                self.sink.write(item.topic, item.data, item.log_time_ns, item.publish_time_ns, item.sequence)
            except Exception as exc:  # disk full, bad time, ...: stop writing, report, keep receiving
                with self._cond:
                    self._error = f"{type(exc).__name__}: {exc}"
                    for lost in batch[i:]:
                        self._topics[lost.topic].dropped += 1
                    while self._queue:
                        self._topics[self._queue.popleft().topic].dropped += 1
                self._report(self._error)
                return
            lag = self._clock_ns() - item.enqueued_ns
            with self._cond:
                stats = self._topics[item.topic]
                stats.written += 1
                stats.last_lag_ns = lag
                stats.lag_sum_ns += lag
                if lag > stats.max_lag_ns:
                    stats.max_lag_ns = lag

    def maybe_flush(self) -> bool:
        """Push completed data to the OS if ``flush_period_ns`` has passed since the last flush
        and something was written since (the writer thread calls it); True if it flushed."""
        flush = getattr(self.sink, "flush", None)
        if not self.flush_period_ns or flush is None or not self._unflushed:
            return False
        now = self._clock_ns()
        if now - self._last_flush_ns < self.flush_period_ns:
            return False
        try:
            flush()
        except Exception as exc:
            with self._cond:
                first = not self._error
                self._error = self._error or f"{type(exc).__name__}: {exc}"
            if first:
                self._report(self._error)
            return False
        self._last_flush_ns, self._unflushed = now, False
        self.flushes += 1
        return True

    def _report(self, message: str) -> None:
        if self._on_error is not None:
            try:
                self._on_error(message)
            except Exception:  # a reporting callback must not stop the recording
                pass

    def _idle_wait_s(self) -> float:
        if not self.flush_period_ns or not self._unflushed:
            return 0.5
        left_ns = self._last_flush_ns + self.flush_period_ns - self._clock_ns()
        return min(0.5, max(left_ns, 1_000_000) / 1e9)

    def _run(self) -> None:
        while True:
            with self._cond:
                if not self._queue and not self._closing:
                    self._cond.wait(self._idle_wait_s())
                if not self._queue and self._closing:
                    return
            self.drain_once()
            self.maybe_flush()

    # -- status and end ----------------------------------------------------------------

    def stats(self, *, mark: bool = False) -> RecordingStats:
        """A snapshot of the counters. ``mark=True`` resets ``dropped_since_last`` for the next call."""
        with self._cond:
            topics = {
                name: TopicStats(
                    t.name, t.type_name, t.received, t.written, t.dropped, t.last_lag_ns, t.max_lag_ns, t.lag_sum_ns
                )
                for name, t in self._topics.items()
            }
            dropped = sum(t.dropped for t in topics.values())
            since = dropped - self._dropped_marked
            if mark:
                self._dropped_marked = dropped
            return RecordingStats(
                topics=topics,
                queued=len(self._queue),
                queue_size=self.queue_size,
                max_queued=self._max_queued,
                closed=self._closed,
                error=self._error,
                dropped_since_last=since,
            )

    @property
    def closed(self) -> bool:
        return self._closed

    def close(self, timeout_s: float | None = None) -> Any:
        """Stop accepting messages, write everything queued, finish the bag. Safe to call twice.

        Args:
            timeout_s: longest wait for the writer thread; messages still queued after it are
                counted as dropped and the bag is finished anyway.

        Returns:
            whatever the sink's ``finish()`` returns (the bag's metadata for a BagWriter).
        """
        with self._close_lock:
            if self._closed:
                return self._result
            with self._cond:
                self._closing = True
                self._cond.notify_all()
            if self._thread is not None:
                self._thread.join(timeout_s)
                if self._thread.is_alive():
                    with self._cond:
                        while self._queue:
                            self._topics[self._queue.popleft().topic].dropped += 1
            else:
                while self.drain_once() and not self._error:
                    pass
            try:
                self._result = self.sink.finish()
            except Exception as exc:  # metadata.yaml cannot be written, ...: reported, not raised
                message = f"finishing the bag failed: {type(exc).__name__}: {exc}"
                with self._cond:
                    self._error = f"{self._error}; {message}" if self._error else message
                self._report(message)
                self._result = None
            self._closed = True
            return self._result


__all__ = [
    "DEFAULT_LAG_WARN_NS",
    "ERROR",
    "OK",
    "STALE",
    "WARN",
    "BagSink",
    "QueuedMessage",
    "Recording",
    "RecordingStats",
    "TopicStats",
    "diagnostic_status",
    "request_qos_for_offers",
]
