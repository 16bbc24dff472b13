"""What every liftsim node needs from ROS besides messages: environment, QoS, clock, status.

- :func:`ensure_ament_prefix` sets ``AMENT_PREFIX_PATH`` (the PyPI wheels need it
  before the first rclpy import; importing this module does it).
- :func:`qos` turns a :class:`liftsim_ros.contract.QoS` into an rclpy profile;
  :func:`topic_qos` looks the topic up in the contract.
- clock helpers read a node's ROS clock (wall or sim) as integer nanoseconds.
- :class:`StatusReporter` publishes one node's ``/diagnostics`` status at 1 Hz and
  immediately on a level change.
- supervision: :class:`SupervisedExecutor` (used by :func:`spin_node` and the graph)
  runs every timer and subscription callback through :func:`run_handler`, the node
  boundary: an exception is caught, counted per node (:func:`faults`), logged and
  reported as ERROR with the exception on ``/diagnostics`` (in the node's own status
  when it has a :class:`StatusReporter`, and as ``liftsim/<node>/callbacks``), and the
  executor keeps serving every node. Every completed callback is a heartbeat
  (:attr:`CallbackFaults.last_callback_mono`) for the graph's watchdog.
  :class:`DirectDispatch` is the lean in-process alternative a lock-step graph uses (one
  wait set kept across waits, callbacks called directly through :func:`run_callback`,
  the same boundary).
"""

from __future__ import annotations

import os
import sys
import time
import traceback
from collections import Counter
from collections.abc import Callable, Mapping
from typing import Any


def ensure_ament_prefix() -> None:
    os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)


ensure_ament_prefix()

from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from rclpy.exceptions import ParameterUninitializedException  # noqa: E402
from rclpy.executors import (  # noqa: E402
    ConditionReachedException,
    ShutdownException,
    SingleThreadedExecutor,
    TimeoutException,
)
from rclpy.node import Node  # noqa: E402
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402

from liftsim_ros import contract  # noqa: E402
from liftsim_ros.io import messages as m  # noqa: E402
from liftsim_ros.physics.config import LiftCase, default_case_path, load_lift_case  # noqa: E402

_RELIABILITY = {"reliable": ReliabilityPolicy.RELIABLE, "best_effort": ReliabilityPolicy.BEST_EFFORT}
_DURABILITY = {"volatile": DurabilityPolicy.VOLATILE, "transient_local": DurabilityPolicy.TRANSIENT_LOCAL}


def qos(q: contract.QoS) -> QoSProfile:
    """rclpy QoS profile (keep_last depth, reliability, durability) of a contract QoS."""
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=q.depth,
        reliability=_RELIABILITY[q.reliability],
        durability=_DURABILITY[q.durability],
    )


def topic_qos(name: str) -> QoSProfile:
    """The contract's QoS for a topic name."""
    return qos(contract.topic(name).qos)


def msg_type(name: str) -> type:
    """The message class of a contract topic (``pkg/msg/Type``)."""
    import importlib

    pkg, _, cls = contract.topic(name).type.split("/")
    return getattr(importlib.import_module(f"{pkg}.msg"), cls)


# -- clock -------------------------------------------------------------------


def now_ns(node: Node) -> int:
    """The node's ROS clock (sim time under use_sim_time) in integer nanoseconds."""
    return int(node.get_clock().now().nanoseconds)


def clock_started(node: Node) -> bool:
    """False until the clock reads > 0 (a sim-time node before its first /clock)."""
    return now_ns(node) > 0


def uses_sim_time(node: Node) -> bool:
    return bool(node.get_parameter("use_sim_time").value)


class Ticker:
    """A timer that counts its completed calls, so a lock-step clock can tell it has caught up.

    Under sim time a timer created before the first /clock (clock 0) fires at k·period;
    :meth:`caught_up` is True when every call due at or before t_ns has completed.
    """

    def __init__(self, node: Node, period_s: float, callback: Callable[[], None]):
        self.period_ns = round(period_s * 1e9)
        self.t0_ns = now_ns(node)
        self.done = 0
        self._callback = callback
        self.timer = node.create_timer(period_s, self._run)

    def _run(self) -> None:
        try:
            self._callback()
        finally:
            self.done += 1

    def caught_up(self, t_ns: int) -> bool:
        return self.done >= (t_ns - self.t0_ns) // self.period_ns


# -- parameters -----------------------------------------------------------------


def load_case_parameter(node: Node, name: str = "case") -> LiftCase:
    """Declare (if needed) the ``case`` parameter (a lift YAML path; "" = the embedded default) and load it."""
    if not node.has_parameter(name):
        node.declare_parameter(name, "")
    path = str(node.get_parameter(name).value) or str(default_case_path())
    return load_lift_case(path)


def declare(node: Node, values: Mapping[str, object]) -> dict[str, Any]:
    """Declare parameters with defaults and return their current values.

    A default given as a :class:`rclpy.parameter.Parameter.Type` (e.g.
    ``Parameter.Type.DOUBLE_ARRAY``) declares a typed parameter without a value:
    it reads as ``[]`` unless set (ROS cannot infer a type from an empty list).
    """
    out: dict[str, Any] = {}
    for k, v in values.items():
        if not node.has_parameter(k):
            node.declare_parameter(k, v)
        try:
            out[k] = node.get_parameter(k).value
        except ParameterUninitializedException:
            out[k] = []
    return out


# -- diagnostics -----------------------------------------------------------------


#: how long (s, monotonic) a caught callback exception keeps the node's status at ERROR
FAULT_HOLD_S = 5.0


class CallbackFaults:
    """One node's supervision record: exceptions caught at its callback boundary, heartbeats."""

    def __init__(self) -> None:
        self.count = 0
        self.by_where: Counter[str] = Counter()
        self.last = ""
        self.last_traceback = ""
        self.last_mono = -1e18
        self.callbacks = 0
        self.last_callback_mono = time.monotonic()
        self.last_callback_ros_ns = 0

    def recent(self, hold_s: float = FAULT_HOLD_S) -> bool:
        return time.monotonic() - self.last_mono < hold_s

    def values(self) -> dict[str, object]:
        out: dict[str, object] = {"callback_exceptions": self.count}
        if self.count:
            out["last_callback_exception"] = self.last
        return out


def faults(node: Node) -> CallbackFaults:
    """The node's :class:`CallbackFaults` (created on first use)."""
    rec = getattr(node, "_liftsim_faults", None)
    if rec is None:
        rec = CallbackFaults()
        node._liftsim_faults = rec  # type: ignore[attr-defined]
    return rec


def _where(entity: object) -> str:
    try:
        topic = getattr(entity, "topic_name", None)
    except Exception:  # destroyed by its own callback (InvalidHandle)
        topic = None
    if topic:
        return f"subscription {topic}"
    cb = getattr(entity, "callback", None)
    name = getattr(cb, "__qualname__", None) or type(entity).__name__
    return f"{type(entity).__name__.lower()} {name}"


def record_fault(node: Node, exc: BaseException, where: str) -> None:
    """Count an exception caught at ``node``'s callback boundary and report it on /diagnostics."""
    rec = faults(node)
    rec.count += 1
    rec.by_where[where] += 1
    rec.last = f"{where}: {type(exc).__name__}: {exc}"[:500]
    rec.last_traceback = "".join(traceback.format_exception(exc))[-4000:]
    rec.last_mono = time.monotonic()
    try:
        node.get_logger().error(f"callback exception caught (node keeps serving): {rec.last}")
        _FaultReporter.of(node).publish()
        reporter = getattr(node, "_liftsim_status", None)
        if isinstance(reporter, StatusReporter):
            reporter.publish()
    except Exception:
        pass


def _heartbeat(node: Node, ros_ns: int | None) -> None:
    rec = faults(node)
    rec.callbacks += 1
    rec.last_callback_mono = time.monotonic()
    if ros_ns is not None:
        rec.last_callback_ros_ns = ros_ns
        return
    try:
        rec.last_callback_ros_ns = now_ns(node)
    except Exception:
        pass


def run_handler(handler: Any, node: Node | None, entity: object) -> BaseException | None:
    """Run one executor handler (rclpy Task) at the node boundary; returns the exception it raised, caught."""
    handler()
    exc = handler.exception()
    if node is not None:
        _heartbeat(node, None)
    if exc is None:
        return None
    if node is None:
        raise exc
    record_fault(node, exc, _where(entity))
    return exc


def run_callback(
    callback: Callable[..., Any], args: tuple[Any, ...], node: Node, entity: object, ros_ns: int | None = None
) -> BaseException | None:
    """:func:`run_handler` for a callback called directly (:class:`DirectDispatch`): same boundary, same
    heartbeat (``ros_ns``: the node's clock if the caller knows it, else read from the node)."""
    try:
        callback(*args)
        exc: Exception | None = None
    except Exception as e:  # the node boundary (KeyboardInterrupt and SystemExit go through)
        exc = e
    _heartbeat(node, ros_ns)
    if exc is not None:
        record_fault(node, exc, _where(entity))
    return exc


class SupervisedExecutor(SingleThreadedExecutor):
    """A single-threaded executor that never lets a callback exception end the spin.

    Each handler goes through :func:`run_handler`: the exception is counted on the node it
    belongs to and reported as ERROR on /diagnostics; every other node keeps being served.
    """

    def _spin_once_impl(
        self,
        timeout_sec: Any = None,
        wait_condition: Callable[[], bool] = lambda: False,
    ) -> None:
        try:
            handler, entity, node = self.wait_for_ready_callbacks(timeout_sec, None, wait_condition)
        except (ShutdownException, TimeoutException, ConditionReachedException):
            return
        run_handler(handler, node, entity)


class DirectDispatch:
    """Runs the timers, subscriptions and guard conditions of a set of nodes in the calling thread,
    without rclpy's executor machinery: what a lock-step clock in process needs (``nodes.graph``).

    rclpy's executor rebuilds its wait set from every entity of every node on each wait (a context
    manager per handle, a filter per entity list) and wraps each callback in a Task and a coroutine;
    in the demo's graph that was most of the executor thread. Here the wait set is built once and
    kept while the nodes' entities stay the same (checked by identity before each wait: a recorder
    subscribing to a new topic, a destroyed subscription, a new timer rebuild it), the handles stay
    entered (in use) meanwhile, and a ready entity's callback is called directly through
    :func:`run_callback` (the same node boundary and heartbeat as :func:`run_handler`). Order
    within one wait is rclpy's: node by node, its timers, then subscriptions, then guard conditions.

    :attr:`supported` is False (:meth:`spin` returns None, :attr:`why_not` says why) for a graph
    this does not serve (services, clients, other waitables such as QoS event handlers, coroutine
    callbacks, timer callbacks that take a TimerInfo); the caller then uses the rclpy executor.
    ``prepare(node)`` (optional) may remove entities first (the lock-step drops QoS event handlers).
    :attr:`ros_ns` (set by the caller: the lock-step time) is the heartbeat's clock reading; None
    reads each node's clock.
    """

    def __init__(self, nodes: Callable[[], list[Node]], context: Any, prepare: Callable[[Node], None] | None = None):
        self._nodes = nodes
        self._prepare = prepare  # called on every node when the entities changed, before the rebuild
        self._context = context
        self._key: tuple[int, ...] | None = None
        self._stack: Any = None
        self._wait_set: Any = None
        self._timers: list[tuple[Node, Any]] = []
        self._subs: list[tuple[Node, Any, bool]] = []  # (node, subscription, callback takes MessageInfo)
        self._guards: list[tuple[Node, Any]] = []
        self._order: list[tuple[int, int]] = []  # (kind 0 timer / 1 sub / 2 guard, index), rclpy's order
        self.supported = True
        self.why_not = ""
        self.ros_ns: int | None = None
        self.rebuilds = 0
        self.waits = 0
        self.callbacks = 0

    def _entity_key(self, nodes: list[Node]) -> tuple[int, ...]:
        key: list[int] = []
        for n in nodes:
            key.append(id(n))
            key.extend(map(id, n._timers))
            key.append(-1)
            key.extend(map(id, n._subscriptions))
            key.append(-2)
            key.extend(map(id, n._guards))
            key.append(-3)
            key.extend(map(id, n.waitables))
            key.append(len(n._clients) + len(n._services))
        return tuple(key)

    @staticmethod
    def _counts(nodes: list[Node]) -> tuple[int, ...]:
        return tuple(len(n._timers) + 1000 * len(n._subscriptions) + 1000000 * len(n._guards) for n in nodes)

    def _alive(self, kind: int, i: int) -> bool:
        if kind == 0:
            node, ent = self._timers[i]
            return ent in node._timers
        if kind == 1:
            node, ent, _ = self._subs[i]
            return ent in node._subscriptions
        node, ent = self._guards[i]
        return ent in node._guards

    def _rebuild(self, nodes: list[Node], key: tuple[int, ...]) -> None:
        import inspect
        from contextlib import ExitStack

        from rclpy import _rclpy_pybind11 as _rclpy  # type: ignore[attr-defined]
        from rclpy.subscription import Subscription
        from rclpy.timer import TimerInfo

        self.close()
        self._key = key
        self.rebuilds += 1
        why = []
        for n in nodes:
            if list(n.waitables):
                why.append(f"{n.get_name()}: waitables {[type(w).__name__ for w in n.waitables]}")
            if n._clients or n._services:
                why.append(f"{n.get_name()}: {len(n._clients)} clients, {len(n._services)} services")
            for ent in [*n._timers, *n._subscriptions, *n._guards]:
                cb = getattr(ent, "callback", None)
                if cb is not None and inspect.iscoroutinefunction(cb):
                    why.append(f"{n.get_name()}: coroutine callback {cb!r}")
            for tmr in n._timers:
                if tmr.callback is not None and any(
                    prm.annotation is TimerInfo for prm in inspect.signature(tmr.callback).parameters.values()
                ):
                    why.append(f"{n.get_name()}: timer callback takes TimerInfo")
        self.supported, self.why_not = not why, "; ".join(why)
        if why:
            return
        stack = ExitStack()
        self._timers, self._subs, self._guards, self._order = [], [], [], []
        try:
            for n in nodes:
                for tmr in n._timers:
                    stack.enter_context(tmr.handle)
                    self._order.append((0, len(self._timers)))
                    self._timers.append((n, tmr))
                for sub in n._subscriptions:
                    stack.enter_context(sub.handle)
                    self._order.append((1, len(self._subs)))
                    self._subs.append((n, sub, sub._callback_type is not Subscription.CallbackType.MessageOnly))
                for gc in n._guards:
                    stack.enter_context(gc.handle)
                    self._order.append((2, len(self._guards)))
                    self._guards.append((n, gc))
            stack.enter_context(self._context.handle)
            self._wait_set = _rclpy.WaitSet(
                len(self._subs), len(self._guards), len(self._timers), 0, 0, 0, self._context.handle
            )
        except BaseException:
            stack.close()
            self._timers, self._subs, self._guards, self._order = [], [], [], []
            raise
        self._stack = stack

    def spin(self, timeout_s: float | None) -> bool | None:
        """Wait up to ``timeout_s`` (None: forever; 0: not at all) and run every callback that was
        ready after that one wait. True if one ran; None (nothing done) if :attr:`supported` is False."""
        nodes = self._nodes()
        key = self._entity_key(nodes)
        if key != self._key:
            if self._prepare is not None:
                for n in nodes:
                    self._prepare(n)
                key = self._entity_key(nodes)
            self._rebuild(nodes, key)
        if not self.supported:
            return None
        ws = self._wait_set
        ws.clear_entities()
        for _, tmr in self._timers:
            ws.add_timer(tmr.handle)
        for _, sub, _ in self._subs:
            ws.add_subscription(sub.handle)
        for _, gc in self._guards:
            ws.add_guard_condition(gc.handle)
        ws.wait(-1 if timeout_s is None else max(0, round(timeout_s * 1e9)))
        self.waits += 1
        if not self._context.ok():
            raise ShutdownException()
        timers_ready = set(ws.get_ready_entities("timer")) if self._timers else set()
        subs_ready = set(ws.get_ready_entities("subscription")) if self._subs else set()
        guards_ready = set(ws.get_ready_entities("guard_condition")) if self._guards else set()
        ran = 0
        ros_ns = self.ros_ns
        counts = self._counts(nodes)
        changed = False  # a callback destroyed or created entities: skip the destroyed ones
        for kind, i in self._order:
            if not changed and ran and self._counts(nodes) != counts:
                changed = True
            if changed and not self._alive(kind, i):
                continue
            if kind == 0:
                node, tmr = self._timers[i]
                if tmr.handle.pointer not in timers_ready or not tmr.handle.is_timer_ready():
                    continue
                try:
                    tmr.handle.call_timer_with_info()
                except Exception:  # cancelled in the meantime (TimerCancelledError)
                    continue
                if tmr.callback is not None:
                    run_callback(tmr.callback, (), node, tmr, ros_ns)
                    ran += 1
            elif kind == 1:
                node, sub, with_info = self._subs[i]
                if sub.handle.pointer not in subs_ready:
                    continue
                taken = sub.handle.take_message(sub.msg_type, sub.raw)
                if taken is None:
                    continue
                run_callback(sub.callback, taken if with_info else (taken[0],), node, sub, ros_ns)
                ran += 1
            else:
                node, gc = self._guards[i]
                if gc.handle.pointer not in guards_ready:
                    continue
                gc._executor_triggered = False
                if gc.callback is not None:
                    run_callback(gc.callback, (), node, gc, ros_ns)
                    ran += 1
        self.callbacks += ran
        return ran > 0

    def close(self) -> None:
        """Release the handles (their entities can then be destroyed) and the wait set."""
        self._wait_set = None
        if self._stack is not None:
            self._stack.close()
            self._stack = None
        self._key = None


class _FaultReporter:
    """``liftsim/<node>/callbacks`` on /diagnostics: ERROR with the exception for FAULT_HOLD_S after
    a caught callback exception (published at once and at 1 Hz), then OK with the count."""

    def __init__(self, node: Node):
        self.node = node
        self.name = f"liftsim/{node.get_name()}/callbacks"
        self._pub = node.create_publisher(DiagnosticArray, "/diagnostics", topic_qos("/diagnostics"))
        self._timer = node.create_timer(1.0, self.publish)

    @classmethod
    def of(cls, node: Node) -> _FaultReporter:
        rep = getattr(node, "_liftsim_fault_reporter", None)
        if rep is None:
            rep = cls(node)
            node._liftsim_fault_reporter = rep  # type: ignore[attr-defined]
        return rep

    def publish(self) -> None:
        rec = faults(self.node)
        values = {**rec.values(), **{f"where {k}": n for k, n in rec.by_where.items()}}
        if rec.recent():
            level, msg = m.ERROR, f"callback exception caught, node keeps serving: {rec.last}"
        else:
            level, msg = m.OK, f"serving; {rec.count} callback exception(s) caught so far"
        st = m.diagnostic_status(self.name, level, msg, values)
        self._pub.publish(m.diagnostics_msg(now_ns(self.node), [st]))


class StatusReporter:
    """Publishes a node's status on /diagnostics at ``rate_hz`` and at once on a level change.

    ``status()`` is called to get (level 0..3, message, key-values). While a callback
    exception of the node was caught in the last FAULT_HOLD_S (or when ``status()`` itself
    raises) the published level is at least ERROR and the message names the exception;
    ``callback_exceptions`` is always among the key-values.
    """

    def __init__(
        self,
        node: Node,
        name: str,
        status: Callable[[], tuple[int, str, Mapping[str, object]]],
        rate_hz: float = 1.0,
    ):
        self.node = node
        self.name = name
        self._status = status
        self._pub = node.create_publisher(DiagnosticArray, "/diagnostics", topic_qos("/diagnostics"))
        self._last_level: int | None = None
        self.published = 0
        self.last_publish_mono = time.monotonic()
        node._liftsim_status = self  # type: ignore[attr-defined]
        node.create_timer(1.0 / rate_hz, self.publish)

    def current(self) -> tuple[int, str, dict[str, object]]:
        """The status as published: the node's own, raised to ERROR by a recent caught exception."""
        rec = faults(self.node)
        try:
            level, message, values = self._status()
            values = dict(values)
        except Exception as exc:  # the status function itself failed: that is the status
            level, message, values = m.ERROR, f"status unavailable: {type(exc).__name__}: {exc}", {}
        values.update(rec.values())
        if rec.recent() and level in (m.OK, m.WARN, m.STALE):
            level, message = m.ERROR, f"callback exception caught, node keeps serving: {rec.last}; was: {message}"
        elif rec.recent():
            message = f"{message}; callback exception caught: {rec.last}"
        return level, message, values

    def publish(self) -> None:
        level, message, values = self.current()
        st = m.diagnostic_status(self.name, level, message, values)
        self._pub.publish(m.diagnostics_msg(now_ns(self.node), [st]))
        self._last_level = level
        self.published += 1
        self.last_publish_mono = time.monotonic()

    def check_level(self) -> None:
        """Publish now if the level changed since the last report (call after state changes)."""
        level = self.current()[0]
        if level != self._last_level:
            self.publish()


__all__ = [
    "FAULT_HOLD_S",
    "CallbackFaults",
    "DirectDispatch",
    "StatusReporter",
    "SupervisedExecutor",
    "Ticker",
    "clock_started",
    "declare",
    "ensure_ament_prefix",
    "faults",
    "load_case_parameter",
    "msg_type",
    "now_ns",
    "qos",
    "record_fault",
    "run_callback",
    "run_handler",
    "topic_qos",
    "uses_sim_time",
]


def spin_node(factory: Callable[[], Node], args: list[str] | None, name: str) -> None:
    """The body of every simple node's ``main``: init, create, spin, destroy.

    ``with rclpy.init(args=args)``; Ctrl-C and an external shutdown end it quietly;
    a :class:`~liftsim_ros.errors.ConfigError` at creation exits with the message.
    """
    import rclpy
    from rclpy.executors import ExternalShutdownException

    from liftsim_ros.errors import ConfigError

    try:
        with rclpy.init(args=args):
            try:
                node = factory()
            except ConfigError as exc:
                raise SystemExit(f"{name}: configuration error: {exc}") from None
            try:
                executor = SupervisedExecutor()
                executor.add_node(node)
                executor.spin()
            finally:
                node.destroy_node()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
