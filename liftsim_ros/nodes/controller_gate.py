"""A lock-step clock gated by controllers: sim time advances only when they have answered.

:class:`ControllerGate` is a :class:`~liftsim_ros.nodes.graph.LockstepClock` that, each time
its clock reaches a multiple of ``control_period_s`` (and the graph has caught up with it, as
for every step), publishes ``/controller/step`` (``std_msgs/Header``, stamp = that instant) and
does not step on until ``controllers`` distinct controllers (``frame_id`` = their names) have
published ``/controller/answer`` with that stamp. A controller node therefore drives the graph
on sim time: it may take as long as it needs to decide (wall time) while the graph stands still.
The request goes out after the graph has caught up with the instant, so the observations published
for it were sent before the request (a subscriber sees them first in practice; DDS orders nothing
across topics, so a controller that must be sure compares their stamps with the request's).

The protocol, for a user's own rclpy node (:mod:`liftsim_ros.nodes.example_controller` is a
complete one):

1. subscribe to the observations it wants (``/building/sway/estimate``, ``/twin/risk/impact``,
   ``/drive/state``, ... with the contract's QoS);
2. on each ``/controller/step``: decide from the latest observations, publish the actions
   (``/drive/speed_limit``, ``/drive/command``), then ``/controller/answer`` with the request's
   stamp and the node's name as ``frame_id``. The gate re-sends a request it has no answer for
   every ``request_resend_s`` (the controller may not be discovered yet): answer every request,
   act once per stamp.

After the answers, the gate runs whatever callbacks are ready (the actions, when they arrived
with the answer) before it steps on: actions published before the answer are applied at the
control instant in practice; DDS orders nothing across topics, so an action delivered later is
applied a clock step or so later. No answer within ``answer_timeout_s`` (wall) raises
:class:`~liftsim_ros.nodes.graph.LockstepTimeout` naming the instant and the controllers heard.
``/clock`` is re-published while the gate waits (it is best-effort), for controllers on sim time.
"""

from __future__ import annotations

import threading
import time
from typing import Any

from rclpy.node import Node
from std_msgs.msg import Header

from liftsim_ros.errors import ConfigError
from liftsim_ros.io import messages as m
from liftsim_ros.nodes import ros_env
from liftsim_ros.nodes.graph import Graph, LockstepClock, LockstepTimeout

STEP, ANSWER = "/controller/step", "/controller/answer"


class ControllerGate(LockstepClock):
    """See the module docstring. Other keyword arguments go to :class:`LockstepClock`."""

    def __init__(
        self,
        graph: Graph,
        control_period_s: float = 1.0,
        controllers: int = 1,
        answer_timeout_s: float = 60.0,
        request_resend_s: float = 0.5,
        **kwargs: Any,
    ):
        super().__init__(graph, **kwargs)
        period_ns = m.s_to_ns(control_period_s) if control_period_s > 0 else 0
        if not (period_ns > 0 and period_ns % self.dt_ns == 0):
            raise ConfigError("control_period_s", control_period_s,
                              f"must be a positive multiple of the clock step {m.ns_to_s(self.dt_ns)} s")  # fmt: skip
        if isinstance(controllers, bool) or not isinstance(controllers, int) or controllers < 1:
            raise ConfigError("controllers", controllers, "must be an integer >= 1")
        for name, v in (("answer_timeout_s", answer_timeout_s), ("request_resend_s", request_resend_s)):
            if not v > 0:
                raise ConfigError(name, v, "must be > 0 s")
        self.period_ns, self.controllers = period_ns, controllers
        self.answer_timeout_s, self.request_resend_s = float(answer_timeout_s), float(request_resend_s)
        self.gate_node = Node("liftsim_controller_gate", context=graph.context, start_parameter_services=False)
        self._pub_step = self.gate_node.create_publisher(Header, STEP, ros_env.topic_qos(STEP))
        self.gate_node.create_subscription(Header, ANSWER, self._on_answer, ros_env.topic_qos(ANSWER))
        graph.add_node(self.gate_node)  # spun with the graph (in process: by this clock)
        self._lock = threading.Lock()
        self._answers: dict[int, set[str]] = {}  # control instant (ns) -> names that answered
        self.requests = 0  # /controller/step messages sent (re-sends included)
        self.periods = 0  # control periods answered
        self.wait_wall_s = 0.0  # wall time spent waiting for answers
        self.waiting_for_ns: int | None = None  # the instant the gate is waiting on, if any

    def _on_answer(self, msg: Header) -> None:
        t_ns = m.time_to_ns(msg.stamp)
        with self._lock:
            if t_ns >= self.t_ns - self.period_ns:  # the current or an upcoming instant; older ones are late
                self._answers.setdefault(t_ns, set()).add(msg.frame_id or "(unnamed)")

    def answered(self, t_ns: int) -> set[str]:
        with self._lock:
            return set(self._answers.get(t_ns, ()))

    def step(self) -> None:
        super().step()
        if self.t_ns % self.period_ns == 0:
            self._wait_for_answers()

    def _send_request(self) -> None:
        self._pub_step.publish(m.header(self.t_ns))
        self.requests += 1

    def _wait_for_answers(self) -> None:
        t_ns = self.t_ns
        self.waiting_for_ns = t_ns
        wall0 = time.monotonic()
        deadline = wall0 + self.answer_timeout_s
        self._send_request()
        last_send = wall0
        clock = m.clock_msg(t_ns)
        try:
            while len(self.answered(t_ns)) < self.controllers:
                now = time.monotonic()
                if now > deadline:
                    heard = sorted(self.answered(t_ns))
                    raise LockstepTimeout(
                        f"at t = {self.t_s:.3f} s: {self.controllers - len(heard)} controller(s) did not answer "
                        f"{STEP} in {self.answer_timeout_s:g} s (answered: {heard or 'none'})"
                    )
                if now - last_send > self.request_resend_s:
                    self._send_request()
                    self._pub.publish(clock)
                    last_send = now
                if self.in_process:
                    self.graph.spin_once(timeout_s=self.resend_s)
                else:
                    time.sleep(0.0005)
            if self.in_process:  # the actions that came with the answers, before the clock moves on
                for _ in range(1000):
                    if not self.graph.spin_once(timeout_s=0.0):
                        break
        finally:
            self.wait_wall_s += time.monotonic() - wall0
            self.waiting_for_ns = None
        self.periods += 1
        with self._lock:
            for k in [k for k in self._answers if k <= t_ns]:
                del self._answers[k]

    def close(self) -> None:
        if self.gate_node.get_name() in self.graph.nodes:
            self.graph.nodes.pop(self.gate_node.get_name(), None)
            if self.graph.executor is not None:
                self.graph.executor.remove_node(self.gate_node)
        self.gate_node.destroy_node()
        super().close()


__all__ = ["ANSWER", "STEP", "ControllerGate"]
