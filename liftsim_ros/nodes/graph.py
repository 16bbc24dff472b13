"""Several liftsim nodes in one process, and a lock-step sim-time clock.

:class:`Graph` owns an rclpy context (optionally on its own ``domain_id``), creates
nodes by name (``liftsim_ros.nodes.<name>.make_node(**node_kwargs)``) or accepts
extra ones (test probes, the recorder), and spins them on one executor in a
background thread. Parameters come from params files (``--ros-args --params-file``,
keyed by node name) and per-node overrides; ``use_sim_time`` applies to every node.

:class:`LockstepClock` publishes ``/clock`` in steps of ``dt_s`` and, after each
step, waits until every node that has ``ready_for(t_ns) -> bool`` says it has
done the work due at that time (the twin: its tick ran, the core has caught up,
no forecast is pending). The run therefore goes as fast as the graph computes,
faster than real time, and each node sees every clock step (deterministic up to
message-arrival order, which the twin's input delay absorbs). A step that does
not become ready within ``max_wait_s`` raises :class:`LockstepTimeout`. Two ways:

- **in process** (a graph started with ``background=False``; ``liftsim demo``):
  the clock sets every node's ROS clock directly (each time source's ``/clock``
  subscription is removed, so there is no delivery per node and step), runs the
  executor itself in the calling thread and checks ``ready_for`` after each
  callback: readiness is seen the moment the callback that completes it returns,
  nothing sleeps. It also drops the nodes' default QoS event handlers
  (incompatible-QoS warnings), which would otherwise be rebuilt into every wait
  set. ``/clock`` is still published once per step for the recorder and outside
  subscribers. ``Graph(parameter_services=False)`` leaves out the six parameter
  services per node that nobody calls in a demo.
- **over DDS** (a graph spinning in its background thread; the tests' probes):
  ``/clock`` is published and re-sent while waiting (it is best-effort), and
  readiness is polled.

Typical use (what ``liftsim demo`` needs)::

    with Graph(("building_sway", "drive_profile", "twin"), use_sim_time=True,
               params={"twin": {"case": path}}, param_files=[...]) as g:
        g.add_node(recorder_node)                 # created with context=g.context
        clock = LockstepClock(g, dt_s=0.01)
        clock.run_until(90.0, progress=lambda t: ...)
"""

from __future__ import annotations

import importlib
import threading
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import rclpy
from rclpy.clock_type import ClockType
from rclpy.context import Context
from rclpy.event_handler import EventHandler
from rclpy.executors import ShutdownException, TimeoutException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.time import Time
from rclpy.time_source import TimeSource
from rosgraph_msgs.msg import Clock

from liftsim_ros.errors import LiftsimError
from liftsim_ros.io import messages as m
from liftsim_ros.nodes import ros_env

CORE_NODES = ("building_sway", "drive_profile", "twin")


class LockstepTimeout(LiftsimError):
    """A node did not catch up with a lock-step clock step in time."""


def make_node(name: str, **node_kwargs: Any) -> Node:
    """Create the liftsim node ``name``: ``liftsim_ros.nodes.<name>.make_node(**node_kwargs)``, or the
    module's one Node subclass called with ``node_kwargs`` (context, parameter_overrides)."""
    mod = importlib.import_module(f"liftsim_ros.nodes.{name}")
    factory = getattr(mod, "make_node", None)
    if factory is None:  # else the one Node subclass the module defines
        classes = [
            c for c in vars(mod).values()
            if isinstance(c, type) and issubclass(c, Node) and c.__module__ == mod.__name__
        ]  # fmt: skip
        if len(classes) != 1:
            raise LiftsimError(f"liftsim_ros.nodes.{name}: no make_node(**node_kwargs) and not one Node class")
        factory = classes[0]
    node = factory(**node_kwargs)
    if not isinstance(node, Node):
        raise LiftsimError(f"liftsim_ros.nodes.{name}.make_node returned {type(node).__name__}, not a Node")
    return node


class Graph:
    """Nodes on one executor in a background thread, in their own rclpy context.

    Parameters
    ----------
    nodes : names of liftsim nodes to create (``CORE_NODES`` by default).
    use_sim_time : set on every node created here.
    params : per-node parameter overrides, ``{node_name: {param: value}}``; the key
        ``"*"`` applies to every node (e.g. ``{"*": {"case": path}}``).
    param_files : ROS params files (``<node>: ros__parameters: ...``).
    domain_id : DDS domain of this graph's context (None: ``ROS_DOMAIN_ID``).
    parameter_services : False: nodes are created without their parameter services
        (``start_parameter_services=False``; parameters still come from files and overrides)
        and without the ``~/get_type_description`` service.
    background : False: :meth:`start` does not spin; the caller drives the executor
        (:meth:`spin_once`, or a :class:`LockstepClock`, which then runs in process).
    """

    def __init__(
        self,
        nodes: Sequence[str] = CORE_NODES,
        *,
        use_sim_time: bool = False,
        params: Mapping[str, Mapping[str, Any]] | None = None,
        param_files: Iterable[str] = (),
        domain_id: int | None = None,
        parameter_services: bool = True,
        background: bool = True,
    ):
        self.names = tuple(nodes)
        self.parameter_services = parameter_services
        self.background = background
        self.use_sim_time = use_sim_time
        self.params = dict(params or {})
        self.param_files = [str(p) for p in param_files]
        self.domain_id = domain_id
        self.context = Context()
        self.nodes: dict[str, Node] = {}
        self.executor: ros_env.SupervisedExecutor | None = None
        self._thread: threading.Thread | None = None
        self.thread_error = ""  # why the background thread ended, if it died
        self._closing = False  # set by shutdown(): errors of the spinning thread are then expected
        self.direct = True  # spin_once through ros_env.DirectDispatch (False: always the rclpy executor)
        self.drop_qos_events = False  # set by a LockstepClock in process: see _drop_qos_event_handlers
        self.clock_ns: int | None = None  # the nodes' clock when a LockstepClock in process sets it
        self._dispatch: ros_env.DirectDispatch | None = None

    # -- lifecycle -------------------------------------------------------------------
    def start(self) -> Graph:
        args = ["--ros-args"] + [a for f in self.param_files for a in ("--params-file", f)]
        kw: dict[str, Any] = {"context": self.context, "args": args if self.param_files else None}
        if self.domain_id is not None:
            kw["domain_id"] = self.domain_id
        rclpy.init(**kw)
        self.executor = ros_env.SupervisedExecutor(context=self.context)
        try:
            for name in self.names:
                self.add_node(make_node(name, **self.node_kwargs(name)))
        except BaseException:
            self.shutdown()
            raise
        if self.background:
            self._thread = threading.Thread(target=self._spin, name="liftsim-graph", daemon=True)
            self._thread.start()
        return self

    @property
    def spinning(self) -> bool:
        """True while the background thread spins the executor."""
        return self._thread is not None and self._thread.is_alive()

    def spin_once(self, timeout_s: float | None) -> bool:
        """Run ready callbacks in the calling thread (graphs with ``background=False``).

        Waits up to ``timeout_s`` (None: forever) once; True if a callback ran. With
        :attr:`direct` (the default) every callback ready after that wait runs, through
        :class:`~liftsim_ros.nodes.ros_env.DirectDispatch`; a graph it cannot serve (services,
        clients, other waitables) falls back to the rclpy executor, one callback per call.
        """
        assert self.executor is not None and not self.spinning, "only for a graph started with background=False"
        if self.direct:
            if self._dispatch is None:
                self._dispatch = ros_env.DirectDispatch(
                    lambda: list(self.nodes.values()), self.context, prepare=self._prepare_node
                )
            self._dispatch.ros_ns = self.clock_ns
            ran = self._dispatch.spin(timeout_s)
            if ran is not None:
                return ran
        try:
            handler, entity, node = self.executor.wait_for_ready_callbacks(timeout_sec=timeout_s)
        except (TimeoutException, ShutdownException):
            return False
        ros_env.run_handler(handler, node, entity)  # a callback's exception is caught and reported there
        return True

    def _prepare_node(self, node: Node) -> None:
        if self.drop_qos_events:
            _drop_qos_event_handlers(node)

    def node_kwargs(self, name: str) -> dict[str, Any]:
        """Keyword arguments for a node created in this graph (context and parameter overrides)."""
        values = {"use_sim_time": self.use_sim_time, **self.params.get("*", {}), **self.params.get(name, {})}
        if not self.parameter_services:  # nor the ~/get_type_description service
            values.setdefault("start_type_description_service", False)
        kw: dict[str, Any] = {
            "context": self.context,
            "parameter_overrides": [Parameter(k, value=v) for k, v in values.items()],
        }
        if not self.parameter_services:
            kw["start_parameter_services"] = False
        return kw

    def add_node(self, node: Node) -> Node:
        """Spin an extra node (created with ``context=graph.context``) with the graph."""
        assert self.executor is not None, "Graph.start() first"
        self.nodes[node.get_name()] = node
        self.executor.add_node(node)
        return node

    def _spin(self) -> None:
        assert self.executor is not None
        try:
            self.executor.spin()
        except BaseException as exc:  # context shut down under the executor, or the executor itself failed
            if self.context.ok() and not self._closing:
                self.thread_error = f"{type(exc).__name__}: {exc}"
                raise
        finally:
            if self.context.ok() and not self.thread_error and not self._closing:
                self.thread_error = "the executor stopped spinning"

    def problems(self, silent_s: float = 3.0, stall_s: float = 30.0) -> list[str]:
        """What a watchdog sees wrong now (empty: healthy).

        The background executor thread died; or a liftsim node created by this graph (one
        with a timer) completed no callback for ``silent_s`` (wall seconds; on sim time, seconds of the
        graph's clock, so a lock-step clock waiting on a forecast is not silence); or, on
        sim time, no callback at all completed for ``stall_s`` wall seconds (stalled: a hung
        callback, or a clock that stopped).
        """
        out: list[str] = []
        if self.background and self.executor is not None and self._thread is not None and not self.spinning:
            out.append(f"executor thread died: {self.thread_error or 'ended'}")
        # nodes with a timer beat at least at its rate; a subscription-only node (a viewer) may be quiet
        recs = {n: ros_env.faults(self.nodes[n]) for n in self.names if n in self.nodes and list(self.nodes[n].timers)}
        if not recs:
            return out
        now = time.monotonic()
        if self.use_sim_time:
            newest = max(r.last_callback_ros_ns for r in recs.values())
            for name, r in recs.items():
                age = (newest - r.last_callback_ros_ns) / 1e9 if r.last_callback_ros_ns else 0.0
                if age > silent_s:
                    out.append(f"node {name} silent for {age:.1f} s of sim time")
            stall = now - max(r.last_callback_mono for r in recs.values())
            if stall > stall_s:
                out.append(f"graph stalled: no callback completed for {stall:.1f} s")
        else:
            for name, r in recs.items():
                age = now - r.last_callback_mono
                if age > silent_s:
                    out.append(f"node {name} silent for {age:.1f} s")
        return out

    def shutdown(self) -> None:
        """Stop spinning, destroy every node, shut the context down (safe to call twice)."""
        self._closing = True  # an entity destroyed under a still-spinning executor is not an error now
        if self._dispatch is not None:
            self._dispatch.close()  # releases the handles it holds, so the nodes can be destroyed
            self._dispatch = None
        if self.executor is not None:
            self.executor.shutdown(timeout_sec=30.0)
        if self._thread is not None:
            self._thread.join(timeout=30.0)  # a loaded host can take seconds to leave the wait set
            self._thread = None
        for node in list(self.nodes.values()):
            node.destroy_node()
        self.nodes.clear()
        self.executor = None
        self.context.try_shutdown()

    def __enter__(self) -> Graph:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.shutdown()

    # -- helpers -----------------------------------------------------------------------
    def __getitem__(self, name: str) -> Node:
        return self.nodes[name]

    def wait_for(self, predicate: Callable[[], bool], timeout_s: float, poll_s: float = 0.01) -> bool:
        """Wait (wall time) until predicate() is true; False on timeout."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if predicate():
                return True
            time.sleep(poll_s)
        return bool(predicate())


class Watchdog:
    """Watches a :class:`Graph` from a daemon thread: reports problems, gives up on lasting ones.

    Every ``poll_s`` it calls :meth:`Graph.problems`; a new problem is passed to
    ``report`` (default: print to stderr), a cleared one reported as recovered. A dead
    executor thread, or a problem lasting ``give_up_s``, cannot be recovered in process:
    (silences in the first ``startup_grace_s`` are not counted: the twin builds its model in
    its first tick, which holds the single-threaded executor for seconds on a loaded machine)
    :attr:`fatal` gets the reason and ``on_fatal(reason)`` is called (default: interrupt
    the main thread, which then exits non-zero with :attr:`fatal`).
    """

    def __init__(
        self,
        graph: Graph,
        silent_s: float = 3.0,
        give_up_s: float = 10.0,
        poll_s: float = 0.25,
        report: Callable[[str], None] | None = None,
        on_fatal: Callable[[str], None] | None = None,
        startup_grace_s: float = 10.0,
    ):
        import sys

        self.startup_grace_s = startup_grace_s
        self._t_start = time.monotonic()
        self.graph, self.silent_s, self.give_up_s, self.poll_s = graph, silent_s, give_up_s, poll_s
        self.report = report or (lambda line: print(line, file=sys.stderr, flush=True))
        self.on_fatal = on_fatal if on_fatal is not None else self._interrupt_main
        self.fatal = ""
        self.reported: list[str] = []  # every problem line reported, in order
        self._since: dict[str, float] = {}
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, name="liftsim-watchdog", daemon=True)

    @staticmethod
    def _interrupt_main(reason: str) -> None:
        import _thread

        _thread.interrupt_main()

    def start(self) -> Watchdog:
        self._t_start = time.monotonic()
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=2.0)

    def check(self) -> list[str]:
        """One watchdog pass (the thread calls it; tests may too): the current problems."""
        probs = self.graph.problems(self.silent_s)
        now = time.monotonic()
        if now - self._t_start < self.startup_grace_s:
            probs = [p for p in probs if p.startswith("executor thread died")]
        keys = {p.split(" for ")[0]: p for p in probs}
        for key, line in keys.items():
            if key not in self._since:
                self._since[key] = now
                self.reported.append(line)
                self.report(f"liftsim watchdog: {line}")
        for key in [k for k in self._since if k not in keys]:
            del self._since[key]
            self.report(f"liftsim watchdog: recovered: {key}")
        if not self.fatal:
            dead = [line for key, line in keys.items() if key.startswith("executor thread died")]
            lasting = [line for key, line in keys.items() if now - self._since[key] >= self.give_up_s]
            if dead or lasting:
                why = " (cannot recover)" if dead else f" (for over {self.give_up_s:g} s)"
                self.fatal = (dead or lasting)[0] + why
                self.report(f"liftsim watchdog: giving up: {self.fatal}")
                self.on_fatal(self.fatal)
        return probs

    def _loop(self) -> None:
        while not self._stop.wait(self.poll_s):
            try:
                self.check()
            except Exception as exc:  # the graph is being torn down
                if self.graph.executor is not None:
                    self.report(f"liftsim watchdog: check failed: {type(exc).__name__}: {exc}")


@dataclass
class LockstepStats:
    steps: int = 0
    sim_s: float = 0.0
    wall_s: float = 0.0
    resends: int = 0

    @property
    def real_time_factor(self) -> float:
        """Simulated seconds per wall second (> 1: faster than real time)."""
        return self.sim_s / self.wall_s if self.wall_s > 0 else 0.0


def _drop_qos_event_handlers(node: Node) -> None:
    """Remove the default QoS event handlers (incompatible QoS / type warnings) of a node's publishers
    and subscriptions from its waitables: two per endpoint, each rebuilt into every executor wait set
    (120 in the demo graph, most of the executor's wait-set work). Inside one graph whose endpoints
    all take their QoS from the contract there is nothing for them to report."""
    for ent in [*node.publishers, *node.subscriptions]:
        handlers = getattr(ent, "event_handlers", None)
        if not handlers:
            continue
        for h in list(handlers):
            if isinstance(h, EventHandler):  # (not QoSEventHandler: a deprecated subclass nothing creates)
                node.remove_waitable(h)
                handlers.remove(h)
                h.destroy()


class LockstepClock:
    """Drives a graph's sim time: set the clock to t, wait for ``ready_for(t)``, step.

    ``dt_s`` must divide every node's timer period (10 ms suits the 100, 50, 10 and
    1 Hz timers); nodes must be created before the first step (their timers then
    run on the clock's grid). ``in_process`` (default: when the graph does not spin
    in the background) sets the nodes' clocks directly and runs the executor here;
    otherwise ``/clock`` goes over DDS and readiness is polled (module docstring).
    """

    def __init__(
        self,
        graph: Graph,
        dt_s: float = 0.01,
        t0_s: float = 0.0,
        max_wait_s: float = 60.0,
        resend_s: float = 0.05,
        in_process: bool | None = None,
    ):
        self.graph = graph
        self.dt_ns = m.s_to_ns(dt_s)
        self.t_ns = m.s_to_ns(t0_s)
        self.max_wait_s = max_wait_s
        self.resend_s = resend_s
        self.in_process = (not graph.spinning) if in_process is None else in_process
        if self.in_process and graph.spinning:
            raise LiftsimError("LockstepClock(in_process=True) needs a graph started with background=False")
        self.node = Node("liftsim_clock", context=graph.context, start_parameter_services=False)
        qos = ros_env.topic_qos("/clock")
        self._pub = self.node.create_publisher(Clock, "/clock", qos)
        self.stats = LockstepStats()
        self._clocks: dict[int, Any] = {}  # id(node) -> its ROS clock, driven directly (in process)
        self._ready_nodes: list[Any] = []

    @property
    def t_s(self) -> float:
        return m.ns_to_s(self.t_ns)

    def _adopt_nodes(self) -> None:
        """Take over the clocks of graph nodes not seen yet: remove their /clock subscriptions."""
        nodes = list(self.graph.nodes.values())
        self._ready_nodes = [n for n in nodes if hasattr(n, "ready_for")]
        for node in nodes:
            if id(node) in self._clocks or node is self.node:
                continue
            for sub in list(node.subscriptions):
                owner = getattr(getattr(sub, "callback", None), "__self__", None)
                if isinstance(owner, TimeSource):  # the time source's own /clock subscription
                    node.destroy_subscription(sub)
            _drop_qos_event_handlers(node)
            self._clocks[id(node)] = node.get_clock()
        self.graph.drop_qos_events = True  # also those of endpoints created later (the recorder's)

    def _waiting(self) -> list[str]:
        if not self.in_process:
            self._ready_nodes = [n for n in list(self.graph.nodes.values()) if hasattr(n, "ready_for")]
        return [n.get_name() for n in self._ready_nodes if not n.ready_for(self.t_ns)]

    def step(self) -> None:
        """Advance the clock by one step and wait until the graph has caught up."""
        self.t_ns += self.dt_ns
        msg = m.clock_msg(self.t_ns)
        if self.in_process:
            self._step_in_process(msg)
        else:
            self._step_over_dds(msg)
        self.stats.steps += 1

    def _timeout(self) -> LockstepTimeout:
        return LockstepTimeout(f"at t = {self.t_s:.3f} s: {self._waiting()} did not catch up in {self.max_wait_s} s")

    def _step_in_process(self, msg: Clock) -> None:
        if len(self._clocks) != len(self.graph.nodes):
            self._adopt_nodes()
        now = Time(nanoseconds=self.t_ns, clock_type=ClockType.ROS_TIME)
        for clk in self._clocks.values():
            clk.set_ros_time_override(now)  # wakes the executor for the timers now due
        self._pub.publish(msg)
        g = self.graph
        g.clock_ns = self.t_ns
        deadline = time.monotonic() + self.max_wait_s
        # each spin_once waits once and runs every callback ready then (DirectDispatch); readiness is
        # checked after each batch. (On the rclpy fallback, one callback per call: keep the timeout the
        # same, rclpy keeps the rest of a wait's batch only while its arguments do not change.)
        while self._waiting():
            if not g.spin_once(timeout_s=self.resend_s) and time.monotonic() > deadline:
                raise self._timeout()

    def _step_over_dds(self, msg: Clock) -> None:
        self._pub.publish(msg)
        wall0 = time.monotonic()
        last_send = wall0
        while self._waiting():
            now = time.monotonic()
            if now - wall0 > self.max_wait_s:
                raise self._timeout()
            if now - last_send > self.resend_s:
                self._pub.publish(msg)
                self.stats.resends += 1
                last_send = now
            time.sleep(0.0002)

    def run_until(self, t_end_s: float, progress: Callable[[float], None] | None = None) -> LockstepStats:
        """Step until the clock reads t_end_s; ``progress(t_s)`` about once per simulated second."""
        wall0 = time.monotonic()
        sim0 = self.t_ns
        end_ns = m.s_to_ns(t_end_s)
        per_s = max(1, m.NS_PER_S // self.dt_ns)
        while self.t_ns + self.dt_ns <= end_ns:
            self.step()
            if progress is not None and self.stats.steps % per_s == 0:
                progress(self.t_s)
        self.stats.sim_s += m.ns_to_s(self.t_ns - sim0)
        self.stats.wall_s += time.monotonic() - wall0
        return self.stats

    def close(self) -> None:
        self.node.destroy_node()


__all__ = ["CORE_NODES", "Graph", "LockstepClock", "LockstepStats", "LockstepTimeout", "Watchdog", "make_node"]
