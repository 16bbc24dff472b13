"""The demo's in-process executor (ros_env.DirectDispatch behind Graph.spin_once) on a small graph.

A lock-step clock in process drives one test node: a 100 Hz timer (a Ticker, so the clock
waits for it) publishes a counter that the node's own subscription receives over DDS; a second
subscription destroys itself in its first callback; the timer raises once. What must hold:
the dispatcher serves the graph (no fallback), every published message arrives in order, the
self-destroyed subscription is called exactly once and the wait set is rebuilt without it, the
raised exception is caught at the node boundary (counted, the node keeps being served), the
heartbeat carries the clock's time. A node with a service is not served directly: spin_once
falls back to the rclpy executor and still runs its callbacks.
"""

from __future__ import annotations

import time
from typing import Any

from rcl_interfaces.srv import ListParameters
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from ros_fixtures import domain_id
from std_msgs.msg import Float64

from liftsim_ros.nodes import ros_env
from liftsim_ros.nodes.graph import Graph, LockstepClock

STEPS = 60
TOPIC = "/dispatch_test/count"


class Counter(Node):
    def __init__(self, context: Any, with_service: bool = False):
        overrides = [Parameter("use_sim_time", value=True), Parameter("start_type_description_service", value=False)]
        super().__init__("counter", context=context, parameter_overrides=overrides, start_parameter_services=False)
        qos = QoSProfile(depth=200, reliability=ReliabilityPolicy.RELIABLE)
        self.pub = self.create_publisher(Float64, TOPIC, qos)
        self.got: list[float] = []
        self.once_calls = 0
        self.ticks = 0
        self.create_subscription(Float64, TOPIC, lambda msg: self.got.append(msg.data), qos)
        self._once = self.create_subscription(Float64, TOPIC, self.on_once, qos)
        self.ticker = ros_env.Ticker(self, 0.01, self.on_tick)
        if with_service:
            self.create_service(ListParameters, "/dispatch_test/trigger", lambda req, resp: resp)

    def on_tick(self) -> None:
        self.ticks += 1
        if self.ticks == 3:
            raise RuntimeError("the third tick fails on purpose")
        self.pub.publish(Float64(data=float(self.ticks)))

    def on_once(self, msg: Float64) -> None:
        self.once_calls += 1
        self.destroy_subscription(self._once)

    def ready_for(self, t_ns: int) -> bool:
        return self.ticker.caught_up(t_ns)


def _drain(g: Graph, node: Counter, n: int, timeout_s: float = 60.0) -> None:
    deadline = time.monotonic() + timeout_s
    while len(node.got) < n and time.monotonic() < deadline:
        g.spin_once(timeout_s=0.05)


def _run(with_service: bool) -> tuple[Graph, Counter, LockstepClock]:
    g = Graph((), use_sim_time=True, domain_id=domain_id(__name__) + int(with_service), parameter_services=False,
              background=False)  # fmt: skip
    g.start()
    node = Counter(g.context, with_service)
    g.add_node(node)
    clock = LockstepClock(g, dt_s=0.01, max_wait_s=120.0)
    clock.run_until(STEPS * 0.01)
    _drain(g, node, STEPS - 1)
    return g, node, clock


def test_direct_dispatch_serves_the_lockstep_graph() -> None:
    g, node, clock = _run(with_service=False)
    try:
        d = g._dispatch
        assert d is not None and d.supported, d.why_not if d else "no dispatcher"
        assert node.ticks == STEPS  # every tick of the clock ran, the failing one included
        assert node.got == [float(k) for k in range(1, STEPS + 1) if k != 3]  # all arrived, in order
        assert node.once_calls == 1
        assert d.rebuilds >= 2  # the first wait set, then one without the destroyed subscription
        rec = ros_env.faults(node)
        assert rec.count == 1 and "the third tick fails on purpose" in rec.last
        assert rec.callbacks >= STEPS + len(node.got)
        assert rec.last_callback_ros_ns == clock.t_ns  # the heartbeat reads the lock-step clock
        assert d.waits <= 3 * STEPS + 200  # about one wait per step, not one per callback
    finally:
        clock.close()
        g.shutdown()


def test_a_node_with_a_service_falls_back_to_the_rclpy_executor() -> None:
    g, node, clock = _run(with_service=True)
    try:
        d = g._dispatch
        assert d is not None and not d.supported and "1 services" in d.why_not
        assert d.callbacks == 0
        assert node.ticks == STEPS
        assert node.got == [float(k) for k in range(1, STEPS + 1) if k != 3]
        assert ros_env.faults(node).count == 1
    finally:
        clock.close()
        g.shutdown()
