"""The player's middleware-free half: when each bag message is due, and what bag time it is.

A :class:`PlaybackSchedule` maps bag time (the messages' log times, ns) to the player's
clock (any monotonic clock in ns, injected by the caller)::

    due_ns = base_ns + (log_time_ns - play_start_ns) / rate

with ``play_start_ns = bag_start_ns + start_offset_ns``. With ``loop`` the bag restarts at
``play_start_ns`` as soon as its last message is due, each pass ``(bag_end_ns -
play_start_ns) / rate`` after the previous one (at least 1 ms, so a one-message bag does
not spin). The topic filter and start offset are applied by the message source, so a
filtered bag keeps its original timing. :meth:`PlaybackSchedule.bag_time_ns` is what a
``/clock`` publisher sends.

No rclpy and no sleeping here: the node asks :meth:`due` for what to publish now and
:meth:`next_due_ns` for when to wake up; tests use a fake clock.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass

from liftsim_ros.errors import ConfigError
from liftsim_ros.io.qos import QosProfile
from liftsim_ros.io.reader import BagMessage
from liftsim_ros.timeunits import NS_PER_S

#: shortest loop period in bag time, so a bag whose messages share one stamp cannot spin
MIN_LOOP_PERIOD_NS = 1_000_000

#: ``source(topics, start_ns)``: the bag's messages (those topics, log time ≥ start_ns) in order
MessageSource = Callable[[frozenset[str] | None, int], Iterable[BagMessage]]


@dataclass(frozen=True)
class PlaybackOptions:
    """How a bag is played.

    Attributes:
        rate: playback speed factor (> 0): 2.0 plays twice as fast.
        start_offset_s: skip this much bag time from the bag's start (≥ 0, below its duration).
        loop: restart from the start offset after the last message, forever.
        topics: only these topics; empty plays every topic.
    """

    rate: float = 1.0
    start_offset_s: float = 0.0
    loop: bool = False
    topics: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if isinstance(self.rate, bool) or not isinstance(self.rate, int | float):
            raise ConfigError("rate", self.rate, "must be a number > 0")
        if not math.isfinite(self.rate) or self.rate <= 0:
            raise ConfigError("rate", self.rate, "must be a finite number > 0")
        off = self.start_offset_s
        if isinstance(off, bool) or not isinstance(off, int | float) or not math.isfinite(off) or off < 0:
            raise ConfigError("start_offset_s", off, "must be a finite number of seconds ≥ 0")
        if isinstance(self.topics, str) or not all(isinstance(t, str) and t.startswith("/") for t in self.topics):
            raise ConfigError("topics", self.topics, "must be a list of fully qualified topic names ('/...')")

    @property
    def start_offset_ns(self) -> int:
        return round(self.start_offset_s * NS_PER_S)


class PlaybackSchedule:
    """Original-timing schedule of a bag's messages on the player's clock.

    Args:
        source: yields the bag's messages for a topic set (None: all) from a start time,
            in log-time order; called again for each loop pass.
        bag_start_ns, bag_end_ns: log times of the bag's first and last message (all topics).
        options: rate, start offset, loop, topic filter.

    Raises:
        ConfigError: the start offset lies beyond the bag's end, or the bag times are bad.
    """

    def __init__(self, source: MessageSource, bag_start_ns: int, bag_end_ns: int, options: PlaybackOptions):
        if bag_end_ns < bag_start_ns:
            raise ConfigError("bag_end_ns", bag_end_ns, f"must not be before bag_start_ns = {bag_start_ns}")
        self.options = options
        self.bag_start_ns = bag_start_ns
        self.bag_end_ns = bag_end_ns
        self.play_start_ns = bag_start_ns + options.start_offset_ns
        if self.play_start_ns > bag_end_ns:
            raise ConfigError(
                "start_offset_s",
                options.start_offset_s,
                f"must not exceed the bag's duration {(bag_end_ns - bag_start_ns) / NS_PER_S:.3f} s",
            )
        self._source = source
        self._topics = frozenset(options.topics) if options.topics else None
        self._iter: Iterator[BagMessage] | None = None
        self._next: BagMessage | None = None
        self._base_ns: int | None = None
        self.loops_completed = 0
        self.published = 0
        self._finished = False

    # -- timing ------------------------------------------------------------------------

    @property
    def loop_period_ns(self) -> int:
        """Player-clock time one pass takes (the bag time from the start offset to the end, over rate)."""
        return round(max(self.bag_end_ns - self.play_start_ns, MIN_LOOP_PERIOD_NS) / self.options.rate)

    def due_time_ns(self, log_time_ns: int) -> int:
        """Player-clock time at which a message with this log time is due in the current pass."""
        if self._base_ns is None:
            raise RuntimeError("PlaybackSchedule.start() was not called")
        return self._base_ns + round((log_time_ns - self.play_start_ns) / self.options.rate)

    def bag_time_ns(self, now_ns: int) -> int:
        """The bag time at player-clock ``now_ns`` (for ``/clock``), within [play start, bag end]."""
        if self._base_ns is None:
            return self.play_start_ns
        t = self.play_start_ns + round((now_ns - self._base_ns) * self.options.rate)
        return min(max(t, self.play_start_ns), self.bag_end_ns)

    # -- stepping ----------------------------------------------------------------------

    def start(self, now_ns: int) -> None:
        """Begin playing: the first message (at the start offset) is due at ``now_ns``."""
        self._base_ns = now_ns
        self._open_pass()

    def _open_pass(self) -> None:
        self._iter = iter(self._source(self._topics, self.play_start_ns))
        self._next = next(self._iter, None)
        if self._next is None and not self.options.loop:
            self._finished = True

    @property
    def finished(self) -> bool:
        """True once every message is out (never with loop, unless the selection is empty)."""
        return self._finished

    @property
    def started(self) -> bool:
        return self._base_ns is not None

    def next_due_ns(self) -> int | None:
        """Player-clock time of the next message (or of the next loop restart); None when finished."""
        if self._finished or self._base_ns is None:
            return None
        if self._next is None:  # looping, this pass is exhausted
            return self._base_ns + self.loop_period_ns
        return self.due_time_ns(self._next.log_time_ns)

    def due(self, now_ns: int, limit: int | None = None) -> list[BagMessage]:
        """Every message due at or before ``now_ns``, in order (at most ``limit``).

        With loop, passes that became due are opened on the way (an empty selection
        returns nothing and does not spin).
        """
        if self._base_ns is None:
            raise RuntimeError("PlaybackSchedule.start() was not called")
        out: list[BagMessage] = []
        while not self._finished and (limit is None or len(out) < limit):
            if self._next is None:
                restart = self._base_ns + self.loop_period_ns
                if restart > now_ns:
                    break
                self._base_ns = restart
                self.loops_completed += 1
                self._open_pass()
                if self._next is None:  # nothing selected at all: wait for the next pass
                    break
                continue
            if self.due_time_ns(self._next.log_time_ns) > now_ns:
                break
            assert self._iter is not None
            out.append(self._next)
            self._next = next(self._iter, None)
            if self._next is None and not self.options.loop:
                self._finished = True
        self.published += len(out)
        return out


def offer_qos_for_recorded(recorded: Iterable[QosProfile], default_depth: int = 10) -> tuple[QosProfile, str]:
    """The QoS a player offers on a topic, from the profiles recorded for it (as rosbag2 does).

    One recorded profile, or several that agree on reliability and durability, are offered as
    recorded; disagreeing ones fall back to reliable + volatile with a warning (a reliable
    writer matches both kinds of reader). History is keep_last with the recorded depth, or
    ``default_depth`` when the depth is unknown (rosbag2 records ``unknown``, 0 from discovery).
    An empty list offers the default (reliable, volatile).

    Returns:
        (profile, warning): warning is "" unless the recorded profiles disagree.
    """
    recorded = tuple(recorded)
    depth = max([default_depth] + [p.depth for p in recorded if p.history == "keep_last"])
    if not recorded:
        return QosProfile(depth=depth), ""
    reliabilities = {p.reliability for p in recorded}
    durabilities = {p.durability for p in recorded}
    if len(reliabilities) == 1 and len(durabilities) == 1:
        rel, dur = reliabilities.pop(), durabilities.pop()
        rel = rel if rel in ("reliable", "best_effort") else "reliable"
        dur = dur if dur in ("volatile", "transient_local") else "volatile"
        return QosProfile(depth=depth, reliability=rel, durability=dur), ""
    return QosProfile(depth=depth), (
        f"recorded publishers disagree (reliability {sorted(reliabilities)}, durability {sorted(durabilities)}); "
        "offering reliable, volatile"
    )


def filter_topics(
    messages: Iterable[BagMessage], topics: Sequence[str] | frozenset[str] | None
) -> Iterator[BagMessage]:
    """Only messages on ``topics`` (None or empty: all)."""
    wanted = frozenset(topics) if topics else None
    for m in messages:
        if wanted is None or m.topic in wanted:
            yield m


__all__ = [
    "MIN_LOOP_PERIOD_NS",
    "MessageSource",
    "PlaybackOptions",
    "PlaybackSchedule",
    "filter_topics",
    "offer_qos_for_recorded",
]
